"""Settings of the RMRC bench: names expand, bad options raise ConfigError."""

import numpy as np
import pytest

from robomodel.bench.rmrc import RMRCSettings, perturbed_robot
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
