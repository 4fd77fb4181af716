"""The trigonometric bases span each arm's rigid-body inverse dynamics exactly."""

import numpy as np
import pytest

from robomodel.control.dynamics_basis import DynamicsBasis
from robomodel.errors import ConfigError
from robomodel.robots import load


@pytest.mark.parametrize("arm", ["planar-2r", "planar-3r", "anthropomorphic-3r"])
def test_basis_fits_rnea_to_round_off(arm):
    robot, basis = load(arm), DynamicsBasis(arm)
    n = robot.n_joints
    rng = np.random.default_rng(0)
    q, dq, ddq = (rng.uniform(-2, 2, (200, n)) for _ in range(3))
    tau = robot.inverse_dynamics(q, dq, ddq)
    rows = [basis(*x) for x in zip(q, dq, ddq, strict=True)]
    for j in range(n):
        X = np.array([r[j] for r in rows])
        assert X.shape[1] == basis.sizes[j]
        w, *_ = np.linalg.lstsq(X, tau[:, j], rcond=None)
        assert np.max(np.abs(X @ w - tau[:, j])) < 1e-9 * np.max(np.abs(tau[:, j]))


def test_a_basis_without_gravity_terms_does_not_fit():
    # The test above can fail: drop joint 2's gravity features and the fit breaks.
    robot, basis = load("planar-2r"), DynamicsBasis("planar-2r")
    rng = np.random.default_rng(1)
    q, dq, ddq = (rng.uniform(-2, 2, (200, 2)) for _ in range(3))
    tau = robot.inverse_dynamics(q, dq, ddq)[:, 1]
    X = np.array([basis(*x)[1][:-3] for x in zip(q, dq, ddq, strict=True)])
    w, *_ = np.linalg.lstsq(X, tau, rcond=None)
    assert np.max(np.abs(X @ w - tau)) > 0.1


@pytest.mark.parametrize("arm", ["panda", "planar-0r", "planar-xr"])
def test_unknown_arm_raises(arm):
    with pytest.raises(ConfigError):
        DynamicsBasis(arm)
