"""Test-suite settings.

pytest-xdist runs two workers on two cores: each gets one BLAS thread, or the
workers' threads fight over the cores (rank-1 updates slow down a
hundredfold on a loaded machine). Results do not depend on it: the engine
runs every cell with one thread too.

Hypothesis (the fuzz tests of readers, the model loader, the cell store and
the report) runs a fixed, fast profile by default: derandomised, so CI is
repeatable, and small enough for the whole suite to stay within minutes. The
long profile searches further on demand::

    HYPOTHESIS_PROFILE=long python -m pytest tests -k fuzz
"""

import os

import pytest
from hypothesis import HealthCheck, settings
from threadpoolctl import threadpool_limits

_LIMIT = threadpool_limits(limits=1)

settings.register_profile(
    "ci",
    max_examples=40,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "long",
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def ray_runtime():
    """One local Ray runtime for every test that runs a study on Ray.

    Starting Ray and warming its workers (each imports robomodel, torch and Pinocchio)
    costs tens of seconds on two cores; the engine joins a runtime that is already
    running and leaves it be, so the tests share this one and it stops at the end.
    """
    ray = pytest.importorskip("ray")
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()
