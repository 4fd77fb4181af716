"""Settings of the RMRC bench: names expand, bad options raise ConfigError."""

import itertools

import numpy as np
import pytest

from robomodel.bench.studies.rmrc import RMRCSettings, perturbed_robot
from robomodel.errors import ConfigError
from robomodel.robots import load


def test_learned_expands_to_one_controller_per_dynamics_model():
    s = RMRCSettings(
        "planar-3r",
        controllers=("true", "learned", "learned-fk"),
        dynamics=("lwpr+online", "rbd"),
        goal_sets=("near", "far"),
    )
    assert s.controller_names() == [
        "true",
        "learned:lwpr+online",
        "learned:rbd",
        "learned-fk:rbd",  # the first frozen model
    ]
    assert s.goal_distance("far")[0] > s.goal_distance("near")[1]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"dynamics": ("nope",)},
        {"dynamics": ("rbd+online",)},
        {"dynamics": ("mlp", "mlp")},
        {"goal_sets": ("farther",)},
        {"prior_error": 1.0},
        {"practice": -1},
        {"reference": "ramp"},
        {"movement_time": 5.0},  # longer than the 3 s trial
    ],
)
def test_bad_settings_raise_config_error(kwargs):
    with pytest.raises(ConfigError):
        RMRCSettings("planar-3r", **kwargs)


def test_the_wrong_prior_is_wrong_and_seeded():
    robot = load("planar-3r")
    a, b = perturbed_robot(robot, 0.5, 0), perturbed_robot(robot, 0.5, 0)
    q, dq, ddq = np.array([0.1, 0.5, -0.3]), np.ones(3), np.ones(3)
    tau, tau_a = robot.inverse_dynamics(q, dq, ddq), a.inverse_dynamics(q, dq, ddq)
    np.testing.assert_array_equal(tau_a, b.inverse_dynamics(q, dq, ddq))
    assert np.linalg.norm(tau_a - tau) > 0.05 * np.linalg.norm(tau)
    # The original is untouched.
    np.testing.assert_array_equal(tau, load("planar-3r").inverse_dynamics(q, dq, ddq))


def test_the_study_arms_keep_their_constants_and_settings():
    s = RMRCSettings("icub-left-arm", goal_sets=("near", "far"))
    assert (s.span, s.goal_spread) == (0.8, 0.4)
    assert s.goal_distance("near") == (0.02, 0.08) and s.goal_distance("far") == (0.08, 0.15)
    assert s.robot is load("icub-left-arm")
    assert "joints" not in s.to_dict() and "end_effector" not in s.to_dict()
    planar = RMRCSettings("planar-2r")
    assert (planar.span, planar.goal_spread, planar.goal_distance("near")) == (
        0.5,
        0.6,
        (0.05, 0.25),
    )
    np.testing.assert_array_equal(planar.home(), (-0.6, 1.6))


def test_any_robot_gets_constants_derived_from_its_model(tmp_path):
    import shutil

    from robomodel.bench.studies.rmrc import HOME_CANDIDATES
    from robomodel.robots import urdf_path

    path = tmp_path / "ur10.urdf"
    shutil.copy(urdf_path("ur_description/urdf/ur10_robot.urdf"), path)
    s = RMRCSettings(str(path), joints=None, end_effector="tool0")
    robot, home = s.robot, s.home()
    assert robot.n_joints == 6 and s.to_dict()["end_effector"] == "tool0"
    assert "joints" not in s.to_dict()
    # The home posture is the most manipulable of the seeded candidates, inside the span.
    J = robot.jacobian(home)[:3]
    w = np.sqrt(np.linalg.det(J @ J.T))
    rng = np.random.default_rng(1)
    others = robot.limits.sample(rng, 20, 0.2) * 0.8
    assert all(w >= 0.5 * np.sqrt(np.linalg.det(j[:3] @ j[:3].T)) for j in robot.jacobian(others))
    assert HOME_CANDIDATES > 1 and np.all(np.abs(home) <= 0.8 * 2 * np.pi)
    # Distances scale with the reach: the chain of joint origins and the hand at home.
    points = [robot.position(home, frame=j) for j in robot.joint_names] + [robot.position(home)]
    reach = sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points))
    assert 1.0 < reach < 2.5  # a UR10 reaches about 1.3 m; joint offsets add to the chain
    np.testing.assert_allclose(s.goal_distance("near"), (0.05 * reach, 0.25 * reach))
    np.testing.assert_allclose(s.goal_distance("far"), (0.3 * reach, 0.8 * reach))
    with pytest.raises(ConfigError, match="no-such-arm"):
        RMRCSettings("no-such-arm")
