import numpy as np
import pytest

from robomodel.errors import ConfigError, DataError
from robomodel.robots import ConstantForce, Payload, Plant, ViscousForceField, load


def _energy(plant):
    return float(np.sum(plant.body(plant.t).energy(plant.q, plant.dq)))


@pytest.mark.parametrize("name", ["planar-2r", "anthropomorphic-3r", "panda"])
@pytest.mark.parametrize("gravity", [False, True])
def test_without_torque_or_friction_energy_is_conserved(name, gravity):
    robot = load(name)
    robot = robot if gravity else robot.with_gravity([0.0, 0.0, 0.0])
    plant = Plant(robot, dt=1e-3, torque_limit=None)
    rng = np.random.default_rng(0)
    plant.reset(
        robot.limits.sample(rng, 1, margin=0.3)[0], rng.normal(scale=1.0, size=robot.n_joints)
    )
    start = _energy(plant)
    for _ in range(1000):  # one second
        plant.step(np.zeros(robot.n_joints))
    scale = max(abs(start), float(np.sum(robot.energy(plant.q, plant.dq)[0])), 1.0)
    assert abs(_energy(plant) - start) < 1e-6 * scale


def test_semi_implicit_euler_drifts_more_than_rk4_but_stays_bounded():
    robot = load("planar-2r").with_gravity([0.0, 0.0, 0.0])
    drift = {}
    for integrator in ("rk4", "semi-implicit-euler"):
        plant = Plant(robot, dt=1e-3, integrator=integrator, torque_limit=None)
        plant.reset([0.3, 0.5], [1.0, -2.0])
        start = _energy(plant)
        for _ in range(1000):
            plant.step([0.0, 0.0])
        drift[integrator] = abs(_energy(plant) - start) / start
    assert drift["rk4"] < drift["semi-implicit-euler"] < 0.05


def test_friction_dissipates_energy():
    robot = load("planar-2r").with_gravity([0.0, 0.0, 0.0])
    plant = Plant(robot, viscous=0.5, coulomb=0.2, torque_limit=None)
    plant.reset([0.0, 0.0], [2.0, 1.0])
    energies = [_energy(plant)]
    for _ in range(500):
        plant.step([0.0, 0.0])
        energies.append(_energy(plant))
    assert np.all(np.diff(energies) <= 1e-12)
    assert energies[-1] < 0.5 * energies[0]


def test_gravity_compensation_holds_the_arm_still_until_the_payload_arrives():
    robot = load("planar-2r")
    plant = Plant(robot, payload=Payload(mass=0.5, start=0.1))
    q0 = np.array([0.4, -0.3])
    plant.reset(q0)
    for _ in range(100):
        plant.step(robot.gravity(q0))  # the controller knows only the nominal robot
    np.testing.assert_allclose(plant.q, q0, atol=1e-9)
    for _ in range(100):
        plant.step(robot.gravity(q0))
    assert np.linalg.norm(plant.q - q0) > 1e-3  # the unseen payload pulls the arm down
    assert plant.robot.position(plant.q)[1] < robot.position(q0)[1]


def test_a_constant_force_pushes_the_end_effector():
    robot = load("planar-2r").with_gravity([0.0, 0.0, 0.0])
    plant = Plant(robot, force_field=ConstantForce([5.0, 0.0, 0.0], start=0.05))
    plant.reset([0.5, 1.0])
    x0 = robot.position(plant.q)
    for _ in range(50):
        plant.step([0.0, 0.0])
    np.testing.assert_allclose(robot.position(plant.q), x0, atol=1e-12)
    for _ in range(100):
        plant.step([0.0, 0.0])
    assert robot.position(plant.q)[0] > x0[0] + 1e-3


def test_a_curl_field_does_no_work():
    # F = B v with B antisymmetric is orthogonal to v: it bends the path, energy stays.
    robot = load("planar-2r").with_gravity([0.0, 0.0, 0.0])
    field = ViscousForceField.curl(13.0)
    plant = Plant(robot, force_field=field, torque_limit=None)
    plant.reset([0.3, 1.2], [1.0, -0.5])
    start = _energy(plant)
    free = Plant(robot, torque_limit=None)
    free.reset([0.3, 1.2], [1.0, -0.5])
    for _ in range(300):
        plant.step([0.0, 0.0])
        free.step([0.0, 0.0])
    assert abs(_energy(plant) - start) < 1e-6 * start
    assert np.linalg.norm(plant.q - free.q) > 1e-3


def test_torque_limits_saturate_the_command():
    robot = load("planar-2r")
    plant = Plant(robot, torque_limit=[1.0, 2.0])
    plant.reset()
    plant.step([10.0, -10.0])
    np.testing.assert_allclose(plant.applied_tau, [1.0, -2.0])
    default = Plant(robot)
    np.testing.assert_allclose(default.torque_limit, robot.limits.effort)


def test_sensor_noise_is_seeded_and_hides_the_true_state():
    robot = load("planar-2r")
    a, b = (Plant(robot, q_noise=1e-3, dq_noise=1e-2, seed=7) for _ in range(2))
    qa, dqa = a.reset([0.1, 0.2])
    qb, dqb = b.reset([0.1, 0.2])
    np.testing.assert_array_equal(qa, qb)
    np.testing.assert_array_equal(dqa, dqb)
    assert not np.allclose(qa, a.q)
    np.testing.assert_array_equal(a.q, [0.1, 0.2])


def test_bad_arguments_are_config_errors():
    robot = load("planar-2r")
    with pytest.raises(ConfigError, match="dt"):
        Plant(robot, dt=0.0)
    with pytest.raises(ConfigError, match="integrator"):
        Plant(robot, integrator="euler")
    with pytest.raises(ConfigError, match="viscous"):
        Plant(robot, viscous=-1.0)
    plant = Plant(robot)
    with pytest.raises(ConfigError, match="coulomb_velocity"):
        Plant(robot, coulomb_velocity=np.nan)
    # a command the simulator cannot apply is refused, naming it, and the state is kept
    for tau in ([np.nan, 0.0], [0.0, np.inf], [1.0 + 1.0j, 0.0], ["a", "b"]):
        with pytest.raises(DataError) as err:
            plant.step(tau)
        assert err.value.field == "tau"
    np.testing.assert_array_equal(plant.q, robot.neutral())
    assert plant.t == 0.0
    with pytest.raises(DataError) as err:
        plant.reset([0.0, np.nan])
    assert err.value.field == "q"
    with pytest.raises(DataError):
        plant.reset(t=np.nan)
    with pytest.raises(ConfigError, match="q must be"):
        plant.reset([0.0, 0.0, 0.0])
