"""ONNX export: every model that can be written agrees with onnxruntime to 1e-6 relative
on held-out inputs; every other one is refused with its reason."""

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel import collect
from robomodel.bench.studies.factory import make_model
from robomodel.cli import app
from robomodel.data import write
from robomodel.models import ForwardKinematics, Persistence, VelocityKinematics
from robomodel.models.onnx import to_onnx, why_not

ort = pytest.importorskip("onnxruntime")

WRITTEN = ("ls", "ridge", "rls", "blr", "linear", "rbfn", "krr", "lwr", "irfrls", "issgpr", "mlp")
REFUSED = {
    "knn": "searches its training data",
    "lwbr": "weighs its training data",
    "gp": "GPyTorch",
    "lwpr": "PLS projections",
    "gmr": "Gaussian mixture",
}


@pytest.fixture(scope="module")
def data():
    sets = collect.babbling("planar-3r", n_trajectories=3, rate_hz=100, duration=4.0, span=0.5)
    return list(sets)[:2], sets[2]


def _relative_gap(model, test):
    session = ort.InferenceSession(to_onnx(model), providers=["CPUExecutionProvider"])
    feeds = model.input_arrays(test)
    theirs = session.run(None, feeds)[0]
    ours = model.predict_arrays(**feeds)
    return np.max(np.abs(theirs - ours)) / np.max(np.abs(ours))


@pytest.mark.parametrize("learner", WRITTEN)
def test_inverse_dynamics_graphs_agree_with_onnxruntime(data, learner):
    train, test = data
    model = make_model("inverse-dynamics", learner, n_joints=3).fit(train)
    assert why_not(model) is None
    assert _relative_gap(model, test) <= 1e-6


@pytest.mark.parametrize("kind", [ForwardKinematics, VelocityKinematics])
def test_kinematics_graphs_agree_with_onnxruntime(data, kind):
    from robomodel.learners.pipeline import make

    train, test = data
    model = kind(make("rbfn"), robot="planar-3r").fit(train)
    assert _relative_gap(model, test) <= 1e-6


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
@pytest.mark.parametrize(("learner", "reason"), REFUSED.items())
def test_the_others_are_refused_with_their_reason(data, learner, reason):
    train, _ = data
    few = [train[0].slice(0, 60)]  # the reason does not depend on the fit: keep it quick
    model = make_model("inverse-dynamics", learner, n_joints=3).fit(few)
    assert reason in why_not(model)
    with pytest.raises(ValueError, match=reason):
        to_onnx(model)


def test_physics_and_sequence_models_are_refused(data):
    train, _ = data
    rigid = make_model("inverse-dynamics", "rbd", robot="planar-3r").fit(train)
    assert "RNEA" in why_not(rigid)
    assert "state between calls" in why_not(Persistence().fit(train))


def test_export_writes_the_graph_and_checks_it(data, tmp_path):
    train, test = data
    make_model("inverse-dynamics", "ridge", n_joints=3).fit(train).save(tmp_path / "m.npz")
    from robomodel.data import TrajectorySet

    write(TrajectorySet([test]), tmp_path / "test.npz")
    args = ["export", str(tmp_path / "m.npz"), "--data", str(tmp_path / "test.npz")]
    result = CliRunner().invoke(app, args, env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "onnxruntime agrees" in result.output
    assert (tmp_path / "m.onnx").stat().st_size > 0
