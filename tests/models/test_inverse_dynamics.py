import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

import robomodel
from robomodel import collect
from robomodel.data.filters import acceleration, savgol_derivative
from robomodel.errors import ConfigError, DataError
from robomodel.eval.metrics import nmse
from robomodel.models import InverseDynamics, ResidualInverseDynamics, RigidBodyDynamics


@pytest.fixture(scope="module")
def sim():
    clean = collect.PlantOptions(viscous=0.4, coulomb=0.2, q_noise=0.0, dq_noise=0.0)
    return collect.babbling("planar-3r", 4, 100, seed=0, duration=6.0, span=0.5, plant=clean)


def test_rbd_identifies_the_rigid_body_and_friction_without_noise(sim):
    model = RigidBodyDynamics("planar-3r").fit(sim[1:])
    assert np.all(nmse(sim[0].tau, model.predict(sim[0])) < 1e-4)  # the prior shrinks a little
    n = 3
    b, c = model.parameters_[-2 * n : -n], model.parameters_[-n:]
    np.testing.assert_allclose(b, 0.4, rtol=1e-3)
    np.testing.assert_allclose(c, 0.2, rtol=1e-2)


def test_residual_learns_what_the_nominal_model_misses(sim):
    plain = InverseDynamics(LinearRegression()).fit(sim[1:])
    residual = ResidualInverseDynamics("planar-3r", LinearRegression()).fit(sim[1:])
    e_plain = nmse(sim[0].tau, plain.predict(sim[0])).mean()
    e_res = nmse(sim[0].tau, residual.predict(sim[0])).mean()
    assert e_res < 0.05 * e_plain


def test_savitzky_golay_acceleration_is_close_to_the_true_one(sim):
    traj = sim[0]
    dt = 1.0 / traj.rate_hz
    estimate = savgol_derivative(traj.dq, dt)
    inner = slice(10, -10)
    rel = np.linalg.norm(estimate[inner] - traj.ddq[inner]) / np.linalg.norm(traj.ddq[inner])
    assert rel < 0.05
    np.testing.assert_array_equal(acceleration(traj), traj.ddq)  # recorded wins
    with pytest.raises(ConfigError):
        savgol_derivative(traj.dq, dt, window=10)
    with pytest.raises(DataError):
        savgol_derivative(traj.dq[:5], dt)


def test_models_save_and_reload_with_their_robot(sim, tmp_path):
    for model in (
        RigidBodyDynamics("planar-3r").fit(sim[1:]),
        ResidualInverseDynamics("planar-3r", LinearRegression()).fit(sim[1:]),
        InverseDynamics(LinearRegression()).fit(sim[1:]),
    ):
        model.save(tmp_path / "m.npz")
        back = robomodel.load(tmp_path / "m.npz")
        np.testing.assert_array_equal(back.predict(sim[0]), model.predict(sim[0]))


@pytest.fixture(scope="module")
def ur10_data(tmp_path_factory):
    """Babbling on a copy of example-robot-data's UR10 URDF, which the registry does not name."""
    import shutil

    from robomodel import robots

    path = tmp_path_factory.mktemp("ur10") / "ur10_robot.urdf"
    shutil.copy(robots.urdf_path("ur_description/urdf/ur10_robot.urdf"), path)
    clean = collect.PlantOptions(viscous=0.4, coulomb=0.2, q_noise=0.0, dq_noise=0.0)
    return path, collect.babbling(str(path), 3, 100, seed=0, duration=3.0, span=0.3, plant=clean)


def test_physics_models_on_a_urdf_load_after_the_file_is_gone(ur10_data, tmp_path):
    import shutil

    source, data = ur10_data
    path = tmp_path / "ur10.urdf"
    shutil.copy(source, path)
    relabelled = data  # recorded on the fixture's copy; the models use this one
    rbd = RigidBodyDynamics(str(path)).fit(relabelled[1:])
    residual = ResidualInverseDynamics(str(path), LinearRegression()).fit(relabelled[1:])
    text = path.read_text()
    assert rbd.robot_.urdf == text
    assert np.all(nmse(data[0].tau, rbd.predict(relabelled[0])) < 1e-3)
    rbd.save(tmp_path / "rbd.npz")
    residual.save(tmp_path / "residual.npz")
    path.unlink()  # a loaded model never reads the URDF again
    for model, file in ((rbd, "rbd.npz"), (residual, "residual.npz")):
        loaded = robomodel.load(tmp_path / file)
        assert loaded.robot_.joint_names == model.robot_.joint_names
        np.testing.assert_array_equal(loaded.predict(relabelled[0]), model.predict(relabelled[0]))
        assert loaded.robot_urdf_ == text and loaded.robot_.urdf == text


def test_a_registry_robot_is_saved_by_name_only(sim, tmp_path):
    model = RigidBodyDynamics("planar-3r").fit(sim[1:])
    assert not hasattr(model, "robot_urdf_")
    model.save(tmp_path / "m.npz")
    assert robomodel.load(tmp_path / "m.npz").robot_ is model.robot_  # the shared robot


def test_a_malformed_robot_record_is_a_model_error():
    from robomodel.errors import ModelError
    from robomodel.models.inverse_dynamics import rebuild_robot

    class Loaded:
        robot_urdf_ = 3
        robot_end_effector_ = "tool0"

    with pytest.raises(ModelError, match="record of its robot"):
        rebuild_robot(Loaded(), "ur10.urdf", ("j1",))
    # A name without an embedded URDF is looked up in the registry, never opened as a file.
    with pytest.raises(ConfigError, match="unknown robot"):
        rebuild_robot(object(), "/etc/passwd", ("j1",))
