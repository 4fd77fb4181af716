"""Resolved-motion-rate control: null-space algebra, reaching with true and learned models."""

import numpy as np
import pytest

from robomodel.collect import babbling
from robomodel.control.rmrc import (
    RMRC,
    AdaptiveRMRC,
    JointTask,
    LearnedKinematics,
    OperationalReference,
    RobotKinematics,
    damped_pinv,
    null_space_projector,
    prioritised_velocity,
)
from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError, DataError
from robomodel.learners.linear import RecursiveLeastSquares, Ridge
from robomodel.learners.xcsf import XCSF
from robomodel.models import VelocityKinematics
from robomodel.robots import load


def _reach(env, ctrl, goal, seed=0):
    obs, info = env.reset(seed=seed, options={"goal": goal})
    ctrl.reset()
    n = env.robot.n_joints
    truncated = False
    while not truncated:
        obs, _, _, truncated, info = env.step(
            ctrl(env.plant.t, obs[: 2 * n], OperationalReference.goal(goal))
        )
    return info["distance"], env.plant.q.copy()


def test_null_space_term_leaves_the_primary_velocity_unchanged():
    rng = np.random.default_rng(0)
    robot = load("planar-3r")
    for _ in range(20):
        q = rng.uniform(-2, 2, 3)
        J1 = robot.jacobian(q)[:2]
        nu1, nu2 = rng.normal(size=2), rng.normal(size=1)
        J2 = np.ones((1, 3))
        primary = prioritised_velocity(J1, nu1, threshold=0.0)
        both = prioritised_velocity(J1, nu1, J2, nu2, threshold=0.0)
        np.testing.assert_allclose(J1 @ both, J1 @ primary, atol=1e-10)
        np.testing.assert_allclose(J1 @ both, nu1, atol=1e-10)
        assert np.abs(J1 @ null_space_projector(J1)).max() < 1e-12


def test_compatible_secondary_is_met_and_damping_bounds_a_singularity():
    robot = load("planar-3r")
    q = np.array([0.3, 0.8, -0.4])
    J1, J2 = robot.jacobian(q)[:2], np.ones((1, 3))
    qdot = prioritised_velocity(J1, np.array([0.1, 0.0]), J2, np.array([0.2]), threshold=0.0)
    assert J2 @ qdot == pytest.approx([0.2])  # one redundant DoF, one secondary: both met
    J_singular = robot.jacobian(np.zeros(3))[:2]  # stretched out: rank 1
    pinv, V = damped_pinv(J_singular, threshold=0.02, damping=0.05)
    assert V.shape == (3, 1)  # the rank
    assert np.abs(pinv @ np.array([1.0, 0.0])).max() < 1e3  # bounded along the lost direction


def test_true_model_reaches_within_a_millimetre_and_holds_a_secondary():
    env = ReachingEnv("planar-3r", duration=2.5)
    robot = env.robot
    q_goal = env.home + np.array([0.3, -0.4, 0.2])
    goal = robot.position(q_goal)[:2]
    dist, _ = _reach(env, RMRC(RobotKinematics(robot, (0, 1)), robot), goal)
    assert dist < 1e-3
    task = JointTask.planar_orientation(3, float(q_goal.sum()))
    ctrl = RMRC(RobotKinematics(robot, (0, 1)), robot, secondary=task)
    dist, q = _reach(env, ctrl, goal)
    assert dist < 1e-3 and abs(task.error(q)[0]) < 1e-2
    # Without it the orientation is wherever the null space left it.
    _, q_free = _reach(env, RMRC(RobotKinematics(robot, (0, 1)), robot), goal)
    assert abs(task.error(q_free)[0]) > 5 * abs(task.error(q)[0])


def test_learned_jacobian_reaches_within_a_centimetre():
    robot = load("planar-3r")
    data = babbling(robot, 3, rate_hz=50, seed=0, duration=20, span=0.5, speed=1.5)
    learner = XCSF(
        n_iterations=15000,
        population_size=400,
        epsilon0=0.01,
        cover_width_range=(0.5, 1.5),
        condition_columns=[0, 1, 2],
        prediction_columns=[3, 4, 5],
        random_state=0,
    )
    vk = VelocityKinematics(learner, robot="planar-3r").fit(data)
    kin = LearnedKinematics(vk, robot=robot, axes=(0, 1))
    q = np.array([-0.4, 1.0, 0.7])
    # The fast read-out of the classifiers is the model's own Jacobian.
    np.testing.assert_allclose(kin.jacobian(q), vk.jacobian(q)[:2], atol=1e-9)
    env = ReachingEnv("planar-3r", duration=2.5)
    goal = robot.position(env.home + np.array([0.3, -0.4, 0.2]))[:2]
    dist, _ = _reach(env, RMRC(kin, robot), goal)
    assert dist < 1e-2


def test_adaptive_residual_learns_a_constant_force():
    from robomodel.robots import ConstantForce

    env = ReachingEnv("planar-2r", duration=1.0, field=ConstantForce((0.0, -5.0, 0.0)))
    robot = env.robot
    kin = RobotKinematics(robot, (0, 1))
    ctrl = AdaptiveRMRC(
        kin, robot, RecursiveLeastSquares(forgetting=0.999), learn_every=5, kv=15, ki=0
    )
    goal = env.goals[0]
    errors = []
    for trial in range(4):
        obs, info = env.reset(seed=trial, options={"goal": goal})
        ctrl.reset()
        truncated = False
        while not truncated:
            state = obs[:4]
            tau = ctrl(env.plant.t, state, OperationalReference.goal(goal))
            t = env.plant.t
            obs, _, _, truncated, info = env.step(tau)
            ctrl.observe(t, state, info["applied_torque"])
        errors.append(info["distance"])
    # Without the integral term the fixed controller keeps an offset; the residual removes it.
    assert ctrl.n_updates > 0 and errors[-1] < 0.5 * errors[0]


def test_bad_options_raise_config_error():
    robot = load("planar-2r")
    kin = RobotKinematics(robot, (0, 1))
    for kwargs in ({"kp": -1.0}, {"kv": 0.0}, {"max_speed": np.nan}):
        with pytest.raises(ConfigError):
            RMRC(kin, robot, **kwargs)
    with pytest.raises(ConfigError):
        RobotKinematics(robot, (0, 5))
    with pytest.raises(ConfigError):
        RMRC(kin, "not a model")
    with pytest.raises(ConfigError):
        AdaptiveRMRC(kin, robot, object())
    with pytest.raises(ConfigError):
        JointTask.joints(2, [3], [0.0])


def _overshoot(anti_windup: bool):
    """A 15 cm reach of a gravity-free planar-2r whose motors saturate at 0.5 and 0.25 N m."""
    robot = load("planar-2r").with_gravity([0.0, 0.0, 0.0])  # a copy: the cached one is shared
    env = ReachingEnv(robot, duration=1.5, torque_limit=[0.5, 0.25])
    goal = env.centre + np.array([0.15, 0.0])
    ctrl = RMRC(
        RobotKinematics(robot, (0, 1)),
        robot,
        torque_limit=env.plant.torque_limit,
        anti_windup=anti_windup,
    )
    obs, info = env.reset(seed=0, options={"goal": goal})
    ctrl.reset()
    past, integral, truncated = [], 0.0, False
    while not truncated:
        tau = ctrl(env.plant.t, obs[:4], OperationalReference.goal(goal))
        assert np.all(np.abs(tau) <= env.plant.torque_limit)  # the controller clips its output
        obs, _, _, truncated, info = env.step(tau)
        past.append(info["position"][0] - goal[0])
        integral = max(integral, float(np.abs(ctrl._integral).max()))
    return max(past), integral, info["distance"]


def test_conditional_integration_prevents_wind_up_when_torques_saturate():
    over_aw, integral_aw, final_aw = _overshoot(anti_windup=True)
    over, integral, _ = _overshoot(anti_windup=False)
    # Integrating through the saturated acceleration winds the integral up: the hand overshoots
    # by centimetres. Conditional integration keeps it small and the reach does not overshoot.
    assert over > 0.01 and over_aw < 0.002
    assert integral_aw < 0.1 * integral
    assert final_aw < 1e-3


def _sine_motion(robot, centre, amplitude, omega, seconds, dt=1e-3):
    t = np.arange(0.0, seconds, dt)[:, None]
    phase = omega * t + np.arange(len(centre))  # the joints out of phase
    q = centre + amplitude * np.sin(phase)
    dq = amplitude * omega * np.cos(phase)
    ddq = -amplitude * omega**2 * np.sin(phase)
    return t[:, 0], q, dq, ddq, robot.inverse_dynamics(q, dq, ddq)


def test_online_inverse_dynamics_learns_where_the_arm_moves_and_freezes():
    from robomodel.control.rmrc import OnlineInverseDynamics
    from robomodel.data import Trajectory
    from robomodel.learners import Standardised
    from robomodel.models import InverseDynamics

    robot = load("planar-2r")
    # Fitted on slow motions around one posture, asked about fast ones around another.
    t, q, dq, ddq, tau = _sine_motion(robot, np.array([-0.6, 1.6]), 0.3, 1.0, 4.0)
    traj = Trajectory(t=t, q=q, dq=dq, ddq=ddq, tau=tau, joint_names=robot.joint_names)
    model = InverseDynamics(Standardised(RecursiveLeastSquares())).fit(traj)
    online = OnlineInverseDynamics(model, learn_every=5)
    t, q, dq, ddq, tau = _sine_motion(robot, np.array([0.2, 0.8]), 0.2, 6.0, 2.0)
    before = np.abs(model.predict_arrays(q, dq, ddq) - tau).mean()
    state = np.hstack([q, dq])
    for k in range(len(t)):
        online.observe(t[k], state[k], tau[k])
    after = np.abs(model.predict_arrays(q, dq, ddq) - tau).mean()
    assert online.n_updates > 300 and after < 0.2 * before
    online.learning = False
    online.observe(t[0], state[0], tau[0])
    n = online.n_updates
    for k in range(50):
        online.observe(t[k], state[k], tau[k])
    assert online.n_updates == n
    np.testing.assert_allclose(online(q[0], dq[0], ddq[0]), model.predict_arrays(q, dq, ddq)[0])
    with pytest.raises(ConfigError):
        OnlineInverseDynamics(InverseDynamics(Standardised(Ridge())).fit(traj))


def test_minimum_jerk_reference_starts_at_rest_ends_at_the_goal_and_bounds_the_command():
    from robomodel.control.rmrc import MinimumJerkReference

    env = ReachingEnv("planar-3r", duration=2.0)
    robot = env.robot
    goal = robot.position(env.home + np.array([0.3, -0.4, 0.2]))[:2]
    path = MinimumJerkReference(env.centre, goal, 1.0)
    np.testing.assert_allclose(path(0.0).x, env.centre)
    np.testing.assert_allclose(path(0.0).dx, 0.0)
    np.testing.assert_allclose(path(1.5).x, goal)  # held after the movement
    speeds = [np.linalg.norm(path(t).dx) for t in np.linspace(0, 1, 101)]
    assert max(speeds) == pytest.approx(path.peak_speed, rel=1e-6)
    with pytest.raises(ConfigError):
        MinimumJerkReference(env.centre, goal, 0.0)

    def peak_command(reference):
        ctrl = RMRC(RobotKinematics(robot, (0, 1)), robot)
        obs, _ = env.reset(seed=0, options={"goal": goal})
        ctrl.reset()
        peak, truncated = 0.0, False
        while not truncated:
            t = env.plant.t
            ddq = ctrl.command(t, obs[:3], obs[3:6], reference(t))
            peak = max(peak, float(np.abs(ddq).max()))
            tau = ctrl.torque(obs[:3], obs[3:6], ddq)
            obs, _, _, truncated, info = env.step(tau)
        return peak, info["distance"]

    peak_path, dist_path = peak_command(path)
    peak_step, _ = peak_command(lambda t: OperationalReference.goal(goal))
    # The path reaches as well as the step and asks for far smaller accelerations.
    assert dist_path < 1e-3
    assert peak_path < 0.2 * peak_step


def test_broyden_correction_makes_a_wrong_jacobian_hold_a_compatible_task():
    from robomodel.control.rmrc import BroydenKinematics

    env = ReachingEnv("planar-3r", duration=3.0)
    robot = env.robot

    class Skewed(RobotKinematics):
        # The true Jacobian with joint 3 leaking into joint 2: 50 % off, full rank.
        def jacobian(self, q):
            return super().jacobian(q) @ np.array([[1, 0, 0], [0, 1, 0.8], [0, 0, 1]])

    q_goal = env.home + np.array([0.25, -0.35, 0.3])
    goal = robot.position(q_goal)[:2]
    task = JointTask.planar_orientation(3, float(q_goal.sum()))
    home = Skewed(robot, (0, 1))
    gain = robot.jacobian(env.home)[:2] @ np.linalg.inv(
        np.vstack([home.jacobian(env.home), task.matrix])
    )
    assert np.linalg.eigvals(gain[:2, :2]).real.min() < 0  # the extended loop is unstable
    dist, _ = _reach(env, RMRC(Skewed(robot, (0, 1)), robot, secondary=task), goal)
    assert dist > 0.05
    kin = BroydenKinematics(Skewed(robot, (0, 1)))
    dist, q = _reach(env, RMRC(kin, robot, secondary=task), goal)
    assert dist < 1e-2 and abs(task.error(q)[0]) < 1e-2 and kin.n_updates > 10
    with pytest.raises(ConfigError):
        BroydenKinematics(home, alpha=0.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf, 0.1 + 0.1j])
def test_non_finite_inputs_are_named_errors_before_the_integral_or_the_learner_take_them(bad):
    robot = load("planar-2r")
    kin = RobotKinematics(robot, (0, 1))
    ctrl = AdaptiveRMRC(kin, robot, RecursiveLeastSquares(), learn_every=1, window=5)
    state, goal = np.array([0.3, 0.4, 0.0, 0.0]), OperationalReference.goal([0.5, 0.5])
    for k in range(8):
        tau = ctrl(k * 1e-3, state, goal)
        ctrl.observe(k * 1e-3, state, tau)
    integral, updates = ctrl._integral.copy(), ctrl.n_updates
    for field, call in (
        ("state", lambda b: ctrl(0.01, np.where([1, 0, 0, 0], b, state), goal)),
        ("reference.x", lambda b: ctrl(0.01, state, OperationalReference(np.array([b, 0.5]),
                                                                          np.zeros(2)))),
        ("reference.dx", lambda b: ctrl(0.01, state, OperationalReference(np.array([0.5, 0.5]),
                                                                           np.array([0.0, b])))),
        ("t", lambda b: ctrl(np.real(b) * np.nan, state, goal)),
        ("state", lambda b: ctrl.observe(0.01, np.where([0, 0, 1, 0], b, state), np.zeros(2))),
        ("tau", lambda b: ctrl.observe(0.01, state, np.array([b, 0.0]))),
    ):  # fmt: skip
        with pytest.raises(DataError) as err:
            call(bad)
        assert err.value.field == field
    np.testing.assert_array_equal(ctrl._integral, integral)
    assert ctrl.n_updates == updates
