"""The tracking task: families, reproducibility by seed, metrics, bad options."""

import numpy as np
import pytest

from robomodel.control import PD
from robomodel.envs import TrackingEnv, desired_trajectory
from robomodel.envs.tracking import ARMS, CENTRES, FRICTION, FRICTION_FRACTION, centre
from robomodel.errors import ConfigError


def _run(env: TrackingEnv, controller, **reset) -> dict[str, float]:
    env.reset(**reset)
    done = False
    while not done:
        _, _, _, done, _ = env.step(controller(env.time, env.state(), env.reference()))
    return env.metrics()


@pytest.mark.parametrize("family", ["train", "unseen"])
def test_family_is_smooth_and_consistent(family):
    traj = desired_trajectory("planar-3r", family, 3, duration=1.0)
    # dq and ddq are the derivatives of q (central differences agree).
    dt = traj.t[1] - traj.t[0]
    assert np.allclose(np.gradient(traj.q, dt, axis=0)[1:-1], traj.dq[1:-1], atol=1e-4)
    # (A cubic spline's jerk jumps at the via points: central differences see a step's worth.)
    assert np.allclose(np.gradient(traj.dq, dt, axis=0)[1:-1], traj.ddq[1:-1], atol=0.1)
    assert np.all(np.abs(traj.q0_error) >= 0.05)


def test_families_differ_and_members_are_fixed_by_seed():
    a = desired_trajectory("planar-2r", "train", 0, seed=1)
    b = desired_trajectory("planar-2r", "train", 0, seed=1)
    c = desired_trajectory("planar-2r", "unseen", 0, seed=1)
    d = desired_trajectory("planar-2r", "train", 1, seed=1)
    assert np.array_equal(a.q, b.q)
    assert not np.allclose(a.q, c.q) and not np.allclose(a.q, d.q)


def test_env_is_reproducible_by_seed():
    env = TrackingEnv("planar-2r", duration=0.2, q_noise=1e-3, dq_noise=1e-2)
    pd = PD((60, 30), (6, 3))
    first = _run(env, pd, seed=7)
    again = _run(TrackingEnv("planar-2r", duration=0.2, q_noise=1e-3, dq_noise=1e-2), pd, seed=7)
    other = _run(env, pd, seed=8)
    assert first == again
    assert first != other


def test_return_is_minus_the_integrated_error_and_limits_hold():
    env = TrackingEnv("anthropomorphic-3r", duration=0.3)
    env.reset(seed=0, options={"index": 0})
    total, done = 0.0, False
    while not done:
        _, reward, _, done, _ = env.step(np.full(3, 1e3))  # far past the limits
        total += reward
    metrics = env.metrics()
    # Rectangle sum against the trapezoid: equal to within a step's worth.
    assert -total == pytest.approx(metrics["integrated_error"], rel=0.02)
    assert metrics["peak_torque"] == pytest.approx(40.0)
    assert env.episode().applied.max() <= 40.0
    with pytest.raises(ConfigError):
        env.step(np.zeros(3))


def test_pd_error_grows_without_friction_knowledge():
    # Stiffer PD tracks better: the task measures what it should.
    env = TrackingEnv("planar-2r", duration=0.5)
    soft = _run(env, PD((30, 15), (3, 1.5)), options={"index": 0})
    stiff = _run(env, PD((120, 60), (12, 6)), options={"index": 0})
    assert stiff["integrated_error"] < soft["integrated_error"]
    assert stiff["rms_torque"] > 0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"arm": "no-such-robot"},
        {"arm": "planar-2r", "joints": ["joint9"]},
        {"family": "test"},
        {"duration": -1.0},
        {"dt": 0.0},
        {"viscous": -1.0},
    ],
)
def test_bad_options_raise(kwargs):
    with pytest.raises(ConfigError):
        TrackingEnv(**kwargs)


def test_bad_reset_option_raises():
    env = TrackingEnv("planar-2r", duration=0.1)
    with pytest.raises(ConfigError):
        env.reset(options={"trajectory": 0})
    with pytest.raises(ConfigError):
        TrackingEnv("planar-2r").metrics()


def test_the_study_arms_keep_their_constants():
    for arm in ARMS:
        env = TrackingEnv(arm, duration=0.01)
        assert env.arm == arm and centre(env.robot) == CENTRES[arm]
        b, c = FRICTION[arm]
        np.testing.assert_array_equal(env.plant.viscous, b)
        np.testing.assert_array_equal(env.plant.coulomb, c)


def test_any_robot_is_tracked_with_constants_derived_from_its_model(tmp_path):
    import shutil

    from robomodel.bench.studies.tracking import BANDWIDTH_HZ, DAMPING_RATIO, INERTIA_FLOOR, gains
    from robomodel.robots import urdf_path

    path = tmp_path / "ur10.urdf"
    shutil.copy(urdf_path("ur_description/urdf/ur10_robot.urdf"), path)
    env = TrackingEnv(str(path), duration=0.05)
    robot = env.robot
    assert env.arm == str(path) and env.n_joints == 6
    limits = robot.limits
    np.testing.assert_allclose(centre(robot), (limits.lower + limits.upper) / 2)
    np.testing.assert_allclose(env.plant.viscous, FRICTION_FRACTION * limits.effort)
    np.testing.assert_allclose(env.plant.coulomb, FRICTION_FRACTION * limits.effort)
    # The trajectories move about the centre, within the sines' amplitude and its jitter.
    d = env.trajectory_for("train", 0)
    assert np.all(np.abs(d.q - np.asarray(centre(robot))) < 0.2 + 2 * 0.3 + 1e-12)
    # PD gains: each joint a second-order system of the bandwidth and damping on its inertia.
    kp, kd = map(np.asarray, gains(robot))
    m = np.diag(robot.mass_matrix(np.asarray(centre(robot))))
    m = np.maximum(m, INERTIA_FLOOR * m.max())
    w = 2 * np.pi * BANDWIDTH_HZ
    np.testing.assert_allclose(kp, w**2 * m)
    np.testing.assert_allclose(kd / (2 * np.sqrt(kp * m)), DAMPING_RATIO)
    _run(env, PD(kp, kd), options={"index": 0})
    metrics = env.metrics()
    assert np.isfinite(metrics["integrated_error"]) and metrics["integrated_error"] > 0
