import numpy as np
import pytest
import torch

from robomodel import collect
from robomodel.data.preprocess import curriculum, split
from robomodel.errors import ConfigError
from robomodel.models.inverse_kinematics import InverseKinematics, TrainingConfig
from robomodel.robots import load


def _mlp(n_inputs, n_outputs):
    return torch.nn.Sequential(
        torch.nn.Linear(n_inputs, 64),
        torch.nn.ReLU(),
        torch.nn.Linear(64, n_outputs),
        torch.nn.Tanh(),
    )


@pytest.fixture(scope="module")
def data():
    traj = collect.fk_samples(
        "tiago-arm", 3000, seed=0, min_height=0.3, max_distance=0.8, distance_from="arm_1_link"
    )[0]
    return split(np.asarray(traj.q), np.asarray(traj.pose), seed=0)


def test_training_lowers_the_pose_error_and_logs_every_epoch(data, tmp_path):
    (q, pose), (qv, posev) = data["train"], data["validation"]
    config = TrainingConfig(lr_start=1e-2, max_epochs=15, patience=3)
    model = InverseKinematics(network=_mlp, config=config).fit(
        q, pose, (qv, posev), log=tmp_path / "log.csv"
    )
    history = model.history_
    assert history[-1]["position_error_m"] < history[0]["position_error_m"]
    assert len((tmp_path / "log.csv").read_text().splitlines()) == len(history) + 1
    predicted = model.predict(posev)
    limits = load("tiago-arm").limits
    assert np.all(predicted >= limits.lower) and np.all(predicted <= limits.upper)
    position, angle = model.pose_errors(predicted, posev)
    assert position.shape == angle.shape == (len(posev),)


def test_a_threshold_curriculum_moves_through_its_parts(data):
    (q, pose), (qv, posev) = data["train"], data["validation"]
    anchor = load("tiago-arm").position(np.zeros(7), "arm_1_link")
    parts = curriculum(pose[:, :3], anchor, 3, mode="count")
    config = TrainingConfig(lr_start=1e-2, max_epochs=12, curriculum="threshold", threshold=10.0)
    model = InverseKinematics(network=_mlp, config=config).fit(q, pose, (qv, posev), parts=parts)
    assert {h["part"] for h in model.history_} == {0, 1, 2}


def test_bad_settings_are_config_errors():
    with pytest.raises(ConfigError):
        TrainingConfig(lr_min=1.0, lr_start=0.1)
    with pytest.raises(ConfigError):
        TrainingConfig(curriculum="sometimes")


def test_the_pose_loss_reaches_poses_that_the_joint_mse_averages_away(data):
    (q, pose), (qv, posev) = data["train"], data["validation"]
    errors = {}
    for loss in ("joint", "pose", "joint+pose"):
        config = TrainingConfig(lr_start=3e-3, max_epochs=25, patience=5, batch_size=128, loss=loss)
        model = InverseKinematics(network=_mlp, config=config, seed=0).fit(q, pose, (qv, posev))
        position, _ = model.pose_errors(model.predict(posev), posev)
        errors[loss] = position.mean()
        assert {"loss", "mse", "position_error_m"} <= set(model.history_[-1])
    assert errors["pose"] < 0.8 * errors["joint"]
    assert errors["joint+pose"] < 0.8 * errors["joint"]


def test_bad_loss_settings_are_config_errors():
    with pytest.raises(ConfigError):
        TrainingConfig(loss="cartesian")
    with pytest.raises(ConfigError):
        TrainingConfig(lr_factor=1.5)
    with pytest.raises(ConfigError):
        TrainingConfig(rho=-1.0)


def test_the_history_goes_to_tensorboard_when_it_is_installed(data, tmp_path):
    pytest.importorskip("torch.utils.tensorboard")
    (q, pose), (qv, posev) = data["train"], data["validation"]
    config = TrainingConfig(lr_start=1e-2, max_epochs=2)
    InverseKinematics(network=_mlp, config=config).fit(
        q[:500], pose[:500], (qv, posev), log=tmp_path / "log.csv"
    )
    assert any((tmp_path / "log.tensorboard").iterdir())
