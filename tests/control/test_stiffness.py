"""robomodel.control.stiffness: a cut with a bad measurement stops safely, flagged, never raises."""

from __future__ import annotations

import numpy as np
import pytest

from robomodel.control.stiffness import StiffnessCutter, StiffnessParams
from robomodel.errors import ConfigError


def _cutter(b: int = 3) -> StiffnessCutter:
    return StiffnessCutter(StiffnessParams(), np.zeros((b, 2)), np.full(b, -0.05))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", ["pos", "vel"])
def test_a_non_finite_measurement_gets_no_force_and_a_fault(where, bad) -> None:
    cutter, clean = _cutter(), _cutter()
    pos, vel = np.zeros((3, 2)), np.zeros((3, 2))
    for _ in range(20):
        force, _ = cutter.step(pos, vel)
        clean.step(pos, vel)
    arrays = {"pos": pos.copy(), "vel": vel.copy()}
    arrays[where][1, 0] = bad
    force, _ = cutter.step(arrays["pos"], arrays["vel"])
    expected, _ = clean.step(pos, vel)
    assert np.isfinite(force).all()
    np.testing.assert_array_equal(force[1], [0.0, 0.0])  # inf is not clipped to a full push
    np.testing.assert_array_equal(force[[0, 2]], expected[[0, 2]])  # the other cuts go on
    np.testing.assert_array_equal(cutter.fault, [False, True, False])
    force, _ = cutter.step(pos, vel)  # the next good measurement is controlled again
    np.testing.assert_array_equal(force, clean.step(pos, vel)[0])
    assert cutter.fault[1]  # the flag stays for the caller to read


@pytest.mark.parametrize(
    "kwargs",
    [{"mass": np.nan}, {"dt": np.inf}, {"max_stroke": 0.0}, {"saw_range": np.nan},
     {"force_limit": -1.0}, {"damping_ratio": np.inf}],
)  # fmt: skip
def test_bad_settings_are_config_errors_naming_them(kwargs) -> None:
    (name,) = kwargs
    with pytest.raises(ConfigError, match=name):
        StiffnessCutter(StiffnessParams(), np.zeros((1, 2)), np.zeros(1), **kwargs)
    with pytest.raises(ConfigError, match="start"):
        StiffnessCutter(StiffnessParams(), [[np.nan, 0.0]], np.zeros(1))
