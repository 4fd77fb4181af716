"""robomodel.control.base: every joint-space controller refuses what it cannot act on.

The rule of the module: a NaN, inf or complex state or reference is a DataError naming it
(never a NaN torque), raised before a learning controller learns anything from it; gains
that are NaN, inf or out of range are a ConfigError naming the parameter.
"""

from __future__ import annotations

import numpy as np
import pytest

from robomodel.control import PD, ComputedTorque, Reference
from robomodel.control.actor_critic import ActorCritic
from robomodel.control.base import finite_inputs, per_joint, positive
from robomodel.control.evolution import NeuroEvolution
from robomodel.control.feedback_error import FeedbackErrorLearning, FeedbackErrorRegression
from robomodel.control.learned_computed_torque import LearnedComputedTorque
from robomodel.control.qlearning import QLearningGains
from robomodel.errors import ConfigError, DataError
from robomodel.learners import RecursiveLeastSquares
from robomodel.robots import load


class _Exact:
    """The true inverse dynamics of planar-2r behind ``predict_arrays``."""

    def __init__(self) -> None:
        self.robot = load("planar-2r")

    def predict_arrays(self, q, dq, ddq):
        return np.atleast_2d(self.robot.inverse_dynamics(q, dq, ddq))


CONTROLLERS = {
    "PD": lambda: PD(10.0, 1.0, n_joints=2),
    "PD+gravity": lambda: PD.tuned(load("planar-2r")),
    "ComputedTorque": lambda: ComputedTorque(load("planar-2r")),
    "LearnedComputedTorque": lambda: LearnedComputedTorque(_Exact(), 2),
    "FeedbackErrorLearning": lambda: FeedbackErrorLearning("planar-2r", 10.0, 1.0),
    "FeedbackErrorRegression": lambda: FeedbackErrorRegression(
        RecursiveLeastSquares(), 10.0, 1.0, 2, update_every=1
    ),
    "NeuroEvolution": lambda: NeuroEvolution(10.0, 1.0, 2),
    "QLearningGains": lambda: QLearningGains(10.0, 1.0, 2, batch_size=1, reward_every=1),
    "ActorCritic": lambda: ActorCritic(10.0, 1.0, 2, period=1),
}
BAD = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf, "complex": 0.1 + 0.1j}
FIELDS = ("state", "reference.q", "reference.dq", "reference.ddq")


def _inputs(field: str, bad: complex) -> tuple[np.ndarray, Reference]:
    state = np.array([0.1, -0.2, 0.0, 0.3])
    ref = Reference(np.array([0.2, 0.1]), np.zeros(2), np.array([0.5, -0.5]))
    arrays = {"state": state, **{f"reference.{k}": getattr(ref, k) for k in ref._fields}}
    target = arrays[field].astype(complex if isinstance(bad, complex) else float)
    target[1] = bad
    arrays[field] = target
    return arrays["state"], Reference(
        arrays["reference.q"], arrays["reference.dq"], arrays["reference.ddq"]
    )


def _learned_state(controller) -> list[np.ndarray]:
    """The arrays a controller learns (empty for one that learns nothing)."""
    names = ("weights", "critic", "actor", "best")
    out = []
    for name in names:
        value = getattr(controller, name, None)
        if isinstance(value, list):
            out.extend(np.array(v, copy=True) for v in value)
        elif value is not None:
            out.append(np.array(value, copy=True))
    net = getattr(controller, "q_network", None) or getattr(controller, "network", None)
    if net is not None:
        out.append(net.params.copy())
    return out


@pytest.mark.parametrize("bad", sorted(BAD))
@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_a_non_finite_input_is_a_named_error_never_a_nan_torque(name, field, bad):
    controller = CONTROLLERS[name]()
    controller.reset()
    good_state, good_ref = _inputs("state", 0.0)
    # a few good steps first, so that a learning controller has something to lose
    for k in range(3):
        controller(k * 1e-3, good_state, good_ref)
        if hasattr(controller, "observe"):
            controller.observe(k * 1e-3, good_state, good_ref)
    learned = _learned_state(controller)
    state, ref = _inputs(field, BAD[bad])
    try:
        tau = controller(3e-3, state, ref)
    except DataError as err:
        assert err.field == field
    else:
        # only an input the controller does not use may pass (PD ignores ddq): a valid step
        assert np.isrealobj(tau) and np.isfinite(tau).all()
        assert field == "reference.ddq"
        return
    if hasattr(controller, "observe"):
        try:
            controller.observe(3e-3, state, ref)
        except DataError as err:
            assert err.field == field
    for before, after in zip(learned, _learned_state(controller), strict=True):
        np.testing.assert_array_equal(before, after)  # nothing learned from the bad input


def _bad_gains():
    planar = load("planar-2r")
    for value in (np.nan, np.inf, -1.0):
        yield "kp", lambda v=value: PD(v, 1.0, n_joints=2)
        yield "kd", lambda v=value: PD([1.0, 1.0], [1.0, v])
        yield "bandwidth_hz", lambda v=value: PD.tuned(planar, bandwidth_hz=v)
        yield "bandwidth_hz", lambda v=value: ComputedTorque(planar, bandwidth_hz=v)
        yield "damping", lambda v=value: ComputedTorque(planar, damping=v)
        yield "bandwidth_hz", lambda v=value: LearnedComputedTorque(_Exact(), 2, bandwidth_hz=v)
        yield "kp", lambda v=value: QLearningGains(v, 1.0, 2)
        yield "learning_rate", lambda v=value: QLearningGains(1.0, 1.0, 2, learning_rate=v)
        yield "torque_scale", lambda v=value: QLearningGains(1.0, 1.0, 2, torque_scale=v)
        yield "exploration", lambda v=value: ActorCritic(1.0, 1.0, 2, exploration=v)
        yield "max_action", lambda v=value: ActorCritic(1.0, 1.0, 2, max_action=v)
        yield "torque_scale", lambda v=value: NeuroEvolution(1.0, 1.0, 2, torque_scale=v)
        yield (
            "gain",
            lambda v=value: FeedbackErrorRegression(RecursiveLeastSquares(), 1.0, 1.0, 2, gain=v),
        )
    yield "kp", lambda: PD(1j, 1.0, n_joints=2)
    yield "kp", lambda: PD([1.0, 2.0, 3.0], 1.0, n_joints=2)
    yield "bandwidth_hz", lambda: ComputedTorque(planar, bandwidth_hz=0.0)
    yield "rates", lambda: ActorCritic(1.0, 1.0, 2, critic_rate=np.nan)
    yield "step", lambda: NeuroEvolution(1.0, 1.0, 2, step=np.inf)
    yield "epsilon", lambda: FeedbackErrorLearning("planar-2r", 1.0, 1.0, epsilon=np.nan)
    yield (
        "learning_rate",
        lambda: FeedbackErrorLearning("planar-2r", 1.0, 1.0, learning_rate=np.nan),
    )


@pytest.mark.parametrize("case", list(enumerate(_bad_gains())), ids=lambda c: f"{c[0]}-{c[1][0]}")
def test_bad_gains_are_config_errors_naming_the_parameter(case):
    _, (name, build) = case
    with pytest.raises(ConfigError, match=name):
        build()


def test_the_helpers_name_what_they_refuse():
    ref = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    state, q = finite_inputs("X", [0, 1, 2, 3], ref, ("q",))
    assert state.dtype == np.float64 and q.shape == (2,)
    with pytest.raises(DataError, match="X: the reference has no 'x'"):
        finite_inputs("X", np.zeros(4), ref, ("x",))
    assert positive("a", 2) == 2.0 and positive("a", 0.0, allow_zero=True) == 0.0
    for bad in (True, "1", 1j, np.nan, 0.0):
        with pytest.raises(ConfigError, match="a must"):
            positive("a", bad)
    np.testing.assert_array_equal(per_joint(2.0, "b", 3), [2.0, 2.0, 2.0])
    with pytest.raises(ConfigError, match="b must"):
        per_joint([1.0, 2.0], "b", 3)
