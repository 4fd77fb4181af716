"""Forward dynamics learned from trajectories: s_{t+1} = f(s_t, u_t).

The state is s = [q, dq] (2n), the input u = tau (n). A
:class:`ForwardDynamics` wraps any learner: a static regressor (scikit-learn
API) sees the rows x_t = [q_t, dq_t, tau_t] of all trajectories stacked; a
sequence learner (one with ``reset`` and ``step``, such as PC-ESN++) sees
each trajectory as a sequence and keeps its state along it.

By default the learner is trained on the increment s_{t+1} - s_t rather than
on s_{t+1}: at 100 Hz the state barely moves in one step, so the increment is
what there is to learn, and a learner that shrinks its output towards zero
(any Bayesian or regularised one) then shrinks towards persistence rather
than towards the origin of joint space.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Literal

import numpy as np
from sklearn.base import clone

from robomodel.data import Trajectory
from robomodel.errors import ConfigError, ModelError

__all__ = ["ForwardDynamics", "Persistence", "is_sequence_learner", "split_state"]

Target = Literal["delta", "absolute"]


def is_sequence_learner(learner: Any) -> bool:
    """Whether a learner keeps a state along a sequence (has ``reset`` and ``step``)."""
    return callable(getattr(learner, "reset", None)) and callable(getattr(learner, "step", None))


def _inputs(traj: Trajectory) -> np.ndarray:
    """x_t = [q_t, dq_t, tau_t] for every sample, (T, 3n)."""
    return np.hstack([traj.q, traj.dq, traj.tau])


def _window(traj: Trajectory, start: int, steps: int | None) -> int:
    """The number of steps of a rollout window, checked against the trajectory."""
    last = traj.n_samples - 1
    steps = last - start if steps is None else steps
    if not 0 <= start < last or not 1 <= steps <= last - start:
        raise ModelError(f"rollout window start={start}, steps={steps} outside 0..{last}")
    return steps


class ForwardDynamics:
    """A learned one-step model s_{t+1} = f(s_t, tau_t) of a robot arm.

    Parameters
    ----------
    learner : a scikit-learn style regressor, or a sequence learner.
        It is cloned on :meth:`fit`, so one instance can seed many models.
    target : {"delta", "absolute"}, default="delta"
        Whether the learner predicts s_{t+1} - s_t or s_{t+1}.

    Attributes
    ----------
    learner_ : the fitted learner.
    n_joints_ : int.
    """

    def __init__(self, learner: Any, target: Target = "delta") -> None:
        if target not in ("delta", "absolute"):
            raise ConfigError(f"target must be 'delta' or 'absolute', got {target!r}")
        self.learner = learner
        self.target = target

    # ------------------------------------------------------------------ fitting
    def _targets(self, traj: Trajectory) -> np.ndarray:
        s = traj.state
        return s[1:] - s[:-1] if self.target == "delta" else s[1:]

    def fit(self, trajectories: Iterable[Trajectory]) -> ForwardDynamics:
        """Learn from the transitions of every trajectory."""
        trajs = list(trajectories)
        if not trajs:
            raise ModelError("ForwardDynamics.fit needs at least one trajectory")
        widths = {t.n_joints for t in trajs}
        if len(widths) != 1:
            raise ModelError(f"trajectories have different joint counts: {sorted(widths)}")
        self.n_joints_ = widths.pop()
        inputs = [_inputs(t)[:-1] for t in trajs]
        targets = [self._targets(t) for t in trajs]
        self.learner_ = clone(self.learner)
        if is_sequence_learner(self.learner_):
            self.learner_.fit(inputs, targets)
        else:
            self.learner_.fit(np.vstack(inputs), np.vstack(targets))
        return self

    def _check_fitted(self, traj: Trajectory) -> None:
        if not hasattr(self, "learner_"):
            raise ModelError("ForwardDynamics is not fitted; call fit(trajectories) first")
        if traj.n_joints != self.n_joints_:
            raise ModelError(
                f"trajectory has {traj.n_joints} joints, the model was fitted on {self.n_joints_}"
            )

    def _to_state(self, output: np.ndarray, state: np.ndarray) -> np.ndarray:
        return state + output if self.target == "delta" else output

    # --------------------------------------------------------------- prediction
    def predict(self, traj: Trajectory) -> np.ndarray:
        """One-step predictions of s_1 .. s_{T-1} from the true s_t, tau_t: (T-1, 2n)."""
        self._check_fitted(traj)
        x = _inputs(traj)[:-1]
        return self._to_state(np.asarray(self.learner_.predict(x)), traj.state[:-1])

    def rollout(
        self, traj: Trajectory, start: int = 0, steps: int | None = None, warmup: int = 0
    ) -> np.ndarray:
        """Free-running prediction of s_{start+1} .. s_{start+steps}: (steps, 2n).

        From the true state at ``start`` the model is fed its own predictions
        and the recorded torques. A sequence learner first runs ``warmup``
        true samples before ``start`` (teacher forcing), so its memory holds
        the true past as it would on the robot.
        """
        self._check_fitted(traj)
        steps = _window(traj, start, steps)
        n = self.n_joints_
        tau = traj.tau
        state = traj.state[start].copy()
        out = np.empty((steps, 2 * n))
        learner = self.learner_
        if is_sequence_learner(learner):
            learner.reset()
            x_true = _inputs(traj)
            for t in range(max(0, start - warmup), start):
                learner.step(x_true[t])
            predict_one = learner.step
        else:

            def predict_one(x: np.ndarray) -> np.ndarray:
                return np.asarray(learner.predict(x[None, :]))[0]

        for i in range(steps):
            x = np.concatenate([state, tau[start + i]])
            state = self._to_state(predict_one(x), state)
            if not np.all(np.isfinite(state)):
                # A diverged rollout stays diverged; mark it rather than overflow.
                out[i:] = np.inf
                break
            out[i] = state
        return out


class Persistence(ForwardDynamics):
    """The trivial baseline s_{t+1} = s_t; any learner must beat it."""

    def __init__(self) -> None:
        super().__init__(learner=None, target="delta")

    def fit(self, trajectories: Iterable[Trajectory]) -> Persistence:
        trajs = list(trajectories)
        if not trajs:
            raise ModelError("Persistence.fit needs at least one trajectory")
        self.n_joints_ = trajs[0].n_joints
        self.learner_ = None
        return self

    def _check_fitted(self, traj: Trajectory) -> None:
        if not hasattr(self, "n_joints_"):
            raise ModelError("Persistence is not fitted; call fit(trajectories) first")

    def predict(self, traj: Trajectory) -> np.ndarray:
        self._check_fitted(traj)
        return traj.state[:-1].copy()

    def rollout(
        self, traj: Trajectory, start: int = 0, steps: int | None = None, warmup: int = 0
    ) -> np.ndarray:
        self._check_fitted(traj)
        steps = _window(traj, start, steps)
        return np.repeat(traj.state[start][None, :], steps, axis=0)


def split_state(values: np.ndarray, n_joints: int) -> dict[str, np.ndarray]:
    """Columns of (T, 2n) states as {"position": (T, n), "velocity": (T, n)}."""
    return {"position": values[:, :n_joints], "velocity": values[:, n_joints:]}
