import numpy as np
import pytest

from robomodel.errors import ConfigError
from robomodel.ik.batched import solve_batch
from robomodel.robots import load


@pytest.fixture(scope="module")
def tiago_poses():
    robot = load("tiago-arm")
    q = robot.limits.sample(np.random.default_rng(0), 300, margin=0.0)
    return robot, q, robot.fk(q)


def test_random_reachable_poses_are_solved_within_the_limits(tiago_poses):
    robot, _, pose = tiago_poses
    result = solve_batch(robot, pose.position, pose.rotation)
    assert result.success.mean() >= 0.93
    reached = robot.fk(result.q[result.success])
    assert np.all(np.linalg.norm(reached.position - pose.position[result.success], axis=1) <= 1e-5)
    assert np.all(result.q >= robot.limits.lower) and np.all(result.q <= robot.limits.upper)


def test_a_good_seed_needs_no_restart(tiago_poses):
    robot, q, pose = tiago_poses
    seeds = q + np.random.default_rng(1).normal(scale=0.05, size=q.shape)
    result = solve_batch(robot, pose.position, pose.rotation, seeds, restarts=0)
    assert result.success.mean() >= 0.99
    assert np.all(result.restarts == 0)


def test_shapes_are_checked(tiago_poses):
    robot, _, pose = tiago_poses
    with pytest.raises(ConfigError):
        solve_batch(robot, pose.position[:, :2], pose.rotation)
    with pytest.raises(ConfigError):
        solve_batch(robot, pose.position, pose.rotation, seeds=np.zeros((2, 7)))


def test_restart_candidates_finish_what_bad_seeds_start(tiago_poses):
    robot, q, pose = tiago_poses
    bad = robot.limits.sample(np.random.default_rng(7), len(q), margin=0.0)  # unrelated seeds
    alone = solve_batch(robot, pose.position, pose.rotation, bad, restarts=0)
    result = solve_batch(robot, pose.position, pose.rotation, bad, restarts=16, parallel=4)
    assert result.success.mean() >= 0.99 > alone.success.mean()
    assert result.restarts.max() <= 16 and np.all(result.restarts[alone.success] == 0)
    again = solve_batch(robot, pose.position, pose.rotation, bad, restarts=16, parallel=4)
    np.testing.assert_array_equal(result.q, again.q)  # seeded


def test_bad_restart_options_are_config_errors(tiago_poses):
    robot, _, pose = tiago_poses
    with pytest.raises(ConfigError):
        solve_batch(robot, pose.position, pose.rotation, restarts=-1)
    with pytest.raises(ConfigError):
        solve_batch(robot, pose.position, pose.rotation, parallel=0)
