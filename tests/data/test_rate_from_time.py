"""A log with a time column states its rate: uniform stamps give it, irregular ones none."""

import numpy as np
import pytest

from robomodel.data import Trajectory, TrajectorySet, read, write
from robomodel.data.io import rate_of


def _log(t):
    n = len(t)
    rng = np.random.default_rng(0)
    q, dq, tau = (rng.normal(size=(n, 2)) for _ in range(3))
    return TrajectorySet([Trajectory(t=t, q=q, dq=dq, tau=tau)])


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_uniform_time_stamps_give_the_rate_and_irregular_ones_none(tmp_path, suffix):
    uniform = np.arange(50) / 100.0
    irregular = np.cumsum(np.r_[0.0, np.full(49, 0.01)] * np.r_[1.0, 1.0, 1.5, np.ones(47)])
    for t, expected in ((uniform, 100.0), (irregular, None)):
        path = tmp_path / f"log{suffix}"
        if suffix == ".npz":  # a plain NumPy log, as np.savez writes one
            traj = _log(t)[0]
            np.savez(path, t=traj.t, q=traj.q, dq=traj.dq, tau=traj.tau)
        else:
            write(_log(t), path)
        assert read(path)[0].rate_hz == expected


def test_rate_of_rounds_decimal_stamps_and_refuses_too_few():
    assert rate_of(np.array([0.0, 0.01, 0.02, 0.03])) == 100.0
    assert rate_of(np.array([0.0])) is None
    assert rate_of(np.array([0.0, 0.0, 0.0])) is None
