import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

import robomodel
from robomodel import collect
from robomodel.bench.studies.forward_dynamics import StudySpec, make_model
from robomodel.errors import ConfigError
from robomodel.eval import protocols
from robomodel.models import ForwardDynamics
from robomodel.models.physics import ResidualForwardDynamics, RigidBodyForwardDynamics


@pytest.fixture(scope="module")
def sim():
    return collect.babbling("planar-3r", 4, 100, seed=0, duration=6.0, span=0.5)


def _velocity(model, traj):
    return float(np.mean(protocols.one_step(model, traj)["velocity"]))


def test_identified_rigid_body_predicts_the_simulated_arm_better_than_ls(sim):
    ls = ForwardDynamics(LinearRegression()).fit(sim[1:])
    rbd = RigidBodyForwardDynamics("planar-3r").fit(sim[1:])
    assert _velocity(rbd, sim[0]) < 0.3 * _velocity(ls, sim[0])
    assert np.all(np.isfinite(rbd.rollout(sim[0], steps=50)))


def test_residual_model_adds_the_urdf_increment_and_reloads(sim, tmp_path):
    model = ResidualForwardDynamics("planar-3r", LinearRegression()).fit(sim[1:])
    x = np.hstack([sim[0].state, sim[0].tau])[:5]
    learned = model.learner_.predict(x)
    np.testing.assert_allclose(
        model.predict(sim[0])[:5], sim[0].state[:5] + model._nominal(x) + learned
    )
    model.save(tmp_path / "m.npz")
    back = robomodel.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.rollout(sim[0], steps=30), model.rollout(sim[0], steps=30))


def test_the_forward_dynamics_study_knows_the_physics_learners():
    StudySpec(learners=("rbd", "residual:linear", "residual:pcesn"))
    assert isinstance(make_model("rbd", robot="kuka-iiwa"), RigidBodyForwardDynamics)
    assert isinstance(make_model("residual:linear", robot="kuka-iiwa"), ResidualForwardDynamics)
    with pytest.raises(ConfigError, match="needs a robot"):
        make_model("rbd")
    with pytest.raises(ConfigError, match="unknown learner"):
        StudySpec(learners=("residual:magic",))


def test_residual_forward_dynamics_on_a_urdf_loads_without_it(tmp_path):
    import shutil

    from robomodel import robots

    path = tmp_path / "ur10.urdf"
    shutil.copy(robots.urdf_path("ur_description/urdf/ur10_robot.urdf"), path)
    data = collect.babbling(str(path), 2, 100, seed=0, duration=1.0, span=0.3)
    model = ResidualForwardDynamics(str(path), LinearRegression()).fit(data[1:])
    expected = model.predict(data[0])
    model.save(tmp_path / "m.npz")
    path.unlink()
    loaded = robomodel.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(loaded.predict(data[0]), expected)
    assert loaded.robot_.n_joints == 6
