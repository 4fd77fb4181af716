"""A fitted model as an ONNX graph, to run where the controller runs (onnxruntime, C++).

:func:`to_onnx` writes the model's :meth:`~robomodel.models.base.Model.predict_arrays` as
a graph with one input per field (``q``, ``dq``, ``ddq``: float64, one row per sample)
and one output (``tau``, ``position`` or ``velocity``), in double precision throughout
except where the model itself computes in float32 (an MLP). The models that can be
written are those whose map is a closed form of arrays (:func:`why_not` says why another
cannot):

- inverse dynamics and forward and velocity kinematics, over a learner behind robomodel's
  standardisation, whose learner is
  - linear (``ls``, ``ridge``, ``rls``, ``blr``, ``linear``: ``W x + b``),
  - a weighted sum of Gaussian basis functions or of Gaussian-weighted local linear
    models, where robomodel's unified view of it is its prediction (``rbfn``, ``krr``,
    ``lwr``),
  - random Fourier features times weights (``issgpr``, ``irfrls``),
  - or an MLP (``mlp``; its float32 network as float32 in the graph).

Not written (:func:`why_not` says which and why): learners that search or weigh their
data at every call (``knn``, ``lwbr``), the GP (a GPyTorch model), the learners whose
unified view is a picture rather than the prediction (``lwpr``'s projections, ``xcsf``'s
rule mixing, ``gmr``'s mixture), the rigid-body models (their RNEA is a recursion over the
kinematic tree that ONNX has no operator for) and forward dynamics (a sequence model
keeps its state between calls) and learned IK (for now).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from robomodel.errors import ConfigError, ModelError
from robomodel.models.base import Model

__all__ = ["OPSET", "to_onnx", "why_not"]

OPSET = 17
_OUTPUT = {"inverse-dynamics": "tau", "forward-kinematics": "position"}
# Learners whose unified view (robomodel.learners.unified) is their prediction, to rounding.
_EXACT = ("RBFN", "KernelRidge", "LWR")
# Why the others are not written.
_OTHER = {
    "GaussianProcess": "a GPyTorch model (kernel, mean, likelihood) robomodel does not translate",
    "KNeighborsRegressor": "it searches its training data at every call",
    "LWBR": "it weighs its training data afresh at every call",
}
# Learners whose unified view is a picture, not the prediction: what it leaves out.
_APPROXIMATE = {
    "LWPR": "PLS projections inside each receptive field",
    "XCSF": "fitness-weighted mixing of its rules",
    "GMR": "the mixing weights and covariances of a Gaussian mixture",
}


def why_not(model: Model) -> str | None:
    """Why ``model`` cannot be written as an ONNX graph, or None when it can."""
    try:
        _core(model)
    except ConfigError as error:
        return str(error)
    return None


def to_onnx(model: Model, path: str | os.PathLike[str] | None = None) -> bytes:
    """The ONNX graph of ``model.predict_arrays`` (bytes, and written to ``path`` if given).

    ConfigError (:func:`why_not`'s reason) for a model that has no graph.
    """
    import onnx
    from onnx import TensorProto, helper

    kind, core, scalers = _core(model)
    graph = _Graph()
    n = model.n_joints_  # type: ignore[attr-defined]
    inputs = [
        helper.make_tensor_value_info(name, TensorProto.DOUBLE, ["N", n])
        for name in model.input_fields
    ]
    x = graph.op("Concat", list(model.input_fields), axis=1) if len(inputs) > 1 else "q"
    x_scaler, y_scaler = scalers
    x = graph.op(
        "Div", [graph.op("Sub", [x, graph.const(x_scaler.mean_)]), graph.const(x_scaler.scale_)]
    )
    y = _LAYERS[kind](graph, core, x, len(y_scaler.mean_))
    y = graph.op(
        "Add", [graph.op("Mul", [y, graph.const(y_scaler.scale_)]), graph.const(y_scaler.mean_)]
    )
    name = _OUTPUT.get(model.task, "velocity")
    graph.nodes.append(helper.make_node("Identity", [y], [name]))
    m = len(y_scaler.mean_)
    output = helper.make_tensor_value_info(name, TensorProto.DOUBLE, ["N", m])
    proto = helper.make_model(
        helper.make_graph(graph.nodes, f"robomodel-{model.task}", inputs, [output], graph.inits),
        opset_imports=[helper.make_opsetid("", OPSET)],
        producer_name="robomodel",
    )
    proto.ir_version = 8  # what onnxruntime releases of the last years all read
    onnx.checker.check_model(proto)
    data = proto.SerializeToString()
    if path is not None:
        from robomodel.files import atomic_write

        with atomic_write(path) as fh:
            fh.write(data)
    return data


# -- what a model is made of -----------------------------------------------------------------


def _core(model: Model) -> tuple[str, Any, tuple[Any, Any]]:
    """(layer kind, core learner, (input scaler, target scaler)), or ConfigError why not."""
    from sklearn.compose import TransformedTargetRegressor
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    if model.task not in ("inverse-dynamics", "forward-kinematics", "velocity-kinematics"):
        raise ConfigError(
            f"a {model.task} model has no ONNX graph here: "
            + (
                "a sequence model keeps its state between calls"
                if model.task == "forward-dynamics"
                else "its network is written by torch.onnx.export"
            )
        )
    if hasattr(model, "robot_") and model.task == "inverse-dynamics":
        raise ConfigError(
            f"{type(model).__name__} computes the URDF's rigid-body dynamics (RNEA), a "
            "recursion ONNX has no operator for"
        )
    learner = getattr(model, "learner_", None)
    if learner is None:
        raise ConfigError(f"the {type(model).__name__} is not fitted")
    regressor = getattr(learner, "regressor_", None)
    if not (
        type(learner) is TransformedTargetRegressor
        and type(regressor) is Pipeline
        and len(regressor.steps) == 2
        and type(regressor.steps[0][1]) is StandardScaler
        and type(learner.transformer_) is StandardScaler
    ):
        raise ConfigError("only a learner behind robomodel's standardisation is written")
    core = regressor.steps[1][1]
    kind = _kind(core, len(learner.transformer_.mean_))
    return kind, core, (regressor.steps[0][1], learner.transformer_)


def _kind(core: Any, outputs: int) -> str:
    from robomodel.learners.neural.mlp import MLP

    name = type(core).__name__
    if isinstance(core, MLP):
        return "mlp"
    if hasattr(core, "coef_") and hasattr(core, "intercept_"):
        return "linear"
    if name in ("IRFRLS", "ISSGPR"):
        return "fourier"
    if name in _APPROXIMATE:
        raise ConfigError(
            f"learner {name} has no ONNX graph here: its unified view draws it, but its "
            f"prediction also has {_APPROXIMATE[name]}"
        )
    if name not in _EXACT:
        why = _OTHER.get(name, "its prediction is not a closed form robomodel writes")
        raise ConfigError(f"learner {name} has no ONNX graph here: {why}")
    return "unified"


def _views(core: Any, outputs: int) -> list[Any]:
    """The learner's unified views: one, or one per output (LWPR's fields are per output)."""
    try:
        return [core.unified_model()]
    except ModelError:
        return [core.unified_model(output=k) for k in range(outputs)]


# -- the graph -----------------------------------------------------------------------------


class _Graph:
    """Nodes and constants of a graph being built, with fresh names."""

    def __init__(self) -> None:
        self.nodes: list[Any] = []
        self.inits: list[Any] = []
        self._count = 0

    def _name(self, stem: str) -> str:
        self._count += 1
        return f"{stem}_{self._count}"

    def const(self, value: Any, dtype: Any = np.float64) -> str:
        from onnx import numpy_helper

        name = self._name("c")
        self.inits.append(numpy_helper.from_array(np.asarray(value, dtype=dtype), name))
        return name

    def op(self, kind: str, inputs: list[str], **attributes: Any) -> str:
        from onnx import helper

        out = self._name(kind.lower())
        self.nodes.append(helper.make_node(kind, inputs, [out], **attributes))
        return out


def _linear(graph: _Graph, core: Any, x: str, outputs: int) -> str:
    coef = np.atleast_2d(np.asarray(core.coef_, dtype=np.float64))
    return graph.op(
        "Add",
        [graph.op("MatMul", [x, graph.const(coef.T)]), graph.const(np.ravel(core.intercept_))],
    )


def _unified(graph: _Graph, core: Any, x: str, outputs: int) -> str:
    """The learner's unified view(s), side by side (:func:`_view`)."""
    parts = [_view(graph, view, x) for view in _views(core, outputs)]
    return parts[0] if len(parts) == 1 else graph.op("Concat", parts, axis=1)


def _view(graph: _Graph, view: Any, x: str) -> str:
    """f(x) of a unified view: sum_e phi_e w_e, or sum_e phi_e (a_e.(x - c_e) + b_e) /
    sum_e phi_e, with phi_e = exp(-1/2 (x - c_e)^T D_e (x - c_e)) (ReduceMax takes its axes
    as an attribute up to opset 17)."""
    at = graph.const([1], np.int64)
    diff = graph.op("Sub", [graph.op("Unsqueeze", [x, at]), graph.const(view.centres)])
    metrics = np.asarray(view.metrics)
    diagonal = np.einsum("eii->ei", metrics)
    if np.array_equal(metrics, diagonal[:, :, None] * np.eye(metrics.shape[1])):  # axis-aligned
        squared = graph.op("Mul", [graph.op("Mul", [diff, diff]), graph.const(diagonal)])
        quad = graph.op("ReduceSum", [squared, graph.const([2], np.int64)], keepdims=0)
    else:
        quad = graph.op("Einsum", [diff, graph.const(metrics), diff], equation="nei,eij,nej->ne")
    log_phi = graph.op("Mul", [quad, graph.const(-0.5)])
    if view.kind == "basis":
        return graph.op("MatMul", [graph.op("Exp", [log_phi]), graph.const(view.weights)])
    # Normalised in log space, as the learners do: the largest activation is 1, so that a
    # query far from every field gets the nearest one's extrapolation, not 0 / 0.
    top = graph.op("ReduceMax", [log_phi], axes=[1], keepdims=1)
    phi = graph.op("Exp", [graph.op("Sub", [log_phi, top])])
    slopes = graph.op("Einsum", [diff, graph.const(view.slopes)], equation="nei,eim->nem")
    local = graph.op("Add", [slopes, graph.const(view.weights)])
    num = graph.op("Einsum", [phi, local], equation="ne,nem->nm")
    total = graph.op("ReduceSum", [phi, at], keepdims=1)
    return graph.op("Div", [num, total])


def _fourier(graph: _Graph, core: Any, x: str, outputs: int) -> str:
    """Random Fourier features times their weights: I-SSGPR's s / sqrt(D) [cos(W x),
    sin(W x)], IRFRLS's sqrt(2 / D) cos(W x + b)."""
    z = graph.op("MatMul", [x, graph.const(core.frequencies_.T)])
    D = len(core.frequencies_)
    if type(core).__name__ == "ISSGPR":
        both = graph.op("Concat", [graph.op("Cos", [z]), graph.op("Sin", [z])], axis=1)
        phi = graph.op("Mul", [graph.const(core.signal_std_ / math.sqrt(D)), both])
        weights = core.weights_
    else:
        cos = graph.op("Cos", [graph.op("Add", [z, graph.const(core.phases_)])])
        phi = graph.op("Mul", [graph.const(math.sqrt(2.0 / D)), cos])
        weights = core.state_.coef
    return graph.op("MatMul", [phi, graph.const(np.reshape(weights, (len(weights), -1)))])


_ACTIVATIONS = {"relu": "Relu", "tanh": "Tanh", "elu": "Elu"}


def _mlp(graph: _Graph, core: Any, x: str, outputs: int) -> str:
    """The MLP's own scaling in double, its float32 network in float32, as it computes."""
    from onnx import TensorProto

    x = graph.op(
        "Div", [graph.op("Sub", [x, graph.const(core.x_mean_)]), graph.const(core.x_scale_)]
    )
    h = graph.op("Cast", [x], to=TensorProto.FLOAT)
    for layer in core.net_:
        kind = type(layer).__name__
        if kind == "Linear":
            w = layer.weight.detach().numpy().astype(np.float32)
            b = layer.bias.detach().numpy().astype(np.float32)
            h = graph.op(
                "Gemm", [h, graph.const(w, np.float32), graph.const(b, np.float32)], transB=1
            )
        elif kind == "SiLU":
            h = graph.op("Mul", [h, graph.op("Sigmoid", [h])])
        else:
            h = graph.op(_ACTIVATIONS[kind.lower()], [h])
    out = graph.op("Cast", [h], to=TensorProto.DOUBLE)
    return graph.op(
        "Add", [graph.op("Mul", [out, graph.const(core.y_scale_)]), graph.const(core.y_mean_)]
    )


_LAYERS = {"linear": _linear, "unified": _unified, "fourier": _fourier, "mlp": _mlp}
