"""The centre-out reaching env: Gymnasium API, reproducible by seed, the field protocol."""

import numpy as np
import pytest

from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError
from robomodel.robots import ViscousForceField


def _rollout(env: ReachingEnv, seed: int | None, steps: int = 50) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(env.robot.n_joints))
        out.append(obs)
    return np.array(out)


def test_same_seed_same_trials_other_seed_other_noise():
    a, b = ReachingEnv("planar-2r"), ReachingEnv("planar-2r")
    ra, rb = _rollout(a, 3), _rollout(b, 3)
    np.testing.assert_array_equal(ra, rb)
    goals_a = [a.reset()[1]["goal"] for _ in range(8)]
    goals_b = [b.reset()[1]["goal"] for _ in range(8)]
    np.testing.assert_array_equal(goals_a, goals_b)
    assert not np.array_equal(_rollout(a, 4), _rollout(b, 5))


def test_spaces_goals_on_the_circle_and_truncation():
    env = ReachingEnv("planar-3r", duration=0.01, radius=0.12)
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == obs.shape == (2 * 3 + 2,)
    assert env.action_space.shape == (3,)
    np.testing.assert_allclose(np.linalg.norm(env.goals - env.centre, axis=1), 0.12)
    assert info["distance"] == pytest.approx(0.12, abs=1e-6)  # starts at the centre
    truncated = False
    for _ in range(10):
        *_, truncated, info = env.step(np.zeros(3))
    assert truncated and info["t"] == pytest.approx(0.01)


def test_field_only_on_its_trials_and_it_pushes_the_hand():
    field = ViscousForceField.curl(20.0)
    env = ReachingEnv("planar-2r", field=field, field_trials=(2, 4), q_noise=0, dq_noise=0)
    on = [env.reset(seed=0 if k == 0 else None)[1]["field_on"] for k in range(6)]
    assert on == [False, False, True, True, False, False]
    # The same torque from the same state: the field changes where the hand goes.
    paths = []
    for trial in (1, 2):
        env.reset(options={"trial": trial, "goal": env.goals[0]})
        env.plant.dq[:] = [1.0, -1.0]
        for _ in range(100):
            *_, info = env.step(env.robot.gravity(env.plant.q))
        paths.append(info["position"])
    assert np.linalg.norm(paths[0] - paths[1]) > 1e-4


@pytest.mark.parametrize(
    "kwargs",
    [
        {"duration": 0.0},
        {"radius": -0.1},
        {"n_targets": 0},
        {"home": [0.0]},
        {"axes": (0, 3)},
        {"field_trials": (1, 2)},  # no field
        {"field": ViscousForceField.curl(), "field_trials": (3, 1)},
        {"goals": np.zeros((2, 3))},  # planar task space is 2-D
    ],
)
def test_bad_options_raise_config_error(kwargs):
    with pytest.raises(ConfigError):
        ReachingEnv("planar-2r", **kwargs)


def test_bad_goal_and_step_before_reset():
    env = ReachingEnv("planar-2r")
    with pytest.raises(ConfigError):
        env.step(np.zeros(2))
    with pytest.raises(ConfigError):
        env.reset(seed=0, options={"goal": [0.1, 0.2, 0.3]})
