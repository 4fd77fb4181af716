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

A model meant to simulate (to be rolled out on its own predictions) can be
trained with state-noise injection, as learned simulators are (Sanchez-Gonzalez
et al., ICML 2020): copies of each trajectory whose states are perturbed,
s~_t = s_t + e_t with e_t ~ N(0, (sigma std(s))^2), with the target
s_{t+1} - s~_t. The learner then sees states off the data and learns to steer
back to it, which is what keeps a rollout from drifting away; the price is a
less precise one-step prediction from clean states.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Literal, Self

import numpy as np
from sklearn.base import clone

from robomodel.data import Trajectory
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.models.base import (
    RATE_TOLERANCE,
    Model,
    as_trajectories,
    check_data_record,
    data_record,
    sampling_rate,
)
from robomodel.saving import Saveable
from robomodel.types import Learner

__all__ = [
    "RATE_TOLERANCE",
    "ForwardDynamics",
    "Persistence",
    "check_data_record",
    "data_record",
    "is_sequence_learner",
    "sampling_rate",
    "split_state",
]

Target = Literal["delta", "absolute"]


def is_sequence_learner(learner: object) -> bool:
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


def _rollout_nmse(model: ForwardDynamics, traj: Trajectory) -> float:
    """Mean over state columns of a full rollout's MSE / variance (inf if it diverged)."""
    truth = traj.state[1:]
    var = truth.var(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.mean((model.rollout(traj) - truth) ** 2, axis=0)[var > 0] / var[var > 0]
    return float(np.mean(err)) if np.all(np.isfinite(err)) else float("inf")


class ForwardDynamics(Saveable, Model):
    """A learned one-step model s_{t+1} = f(s_t, tau_t) of a robot arm.

    The task ``forward-dynamics`` of :class:`~robomodel.models.base.Model`: inputs
    ``q, dq, tau`` (n columns each), outputs the next state ``next_q, next_dq``;
    :meth:`predict` gives one row fewer than the trajectory (the last sample has no
    successor) and :meth:`targets` are ``traj.state[1:]``.

    Parameters
    ----------
    learner : a scikit-learn style regressor, or a sequence learner.
        It is cloned on :meth:`fit`, so one instance can seed many models. None only
        in the subclasses that learn no regressor (:class:`Persistence`, the
        identified rigid body).
    target : {"delta", "absolute"}, default="delta"
        Whether the learner predicts s_{t+1} - s_t or s_{t+1}.
    state_noise : float or sequence of float, default=0.0
        Standard deviation of the injected state noise, as a fraction of each
        state column's standard deviation over the training data (0: none).
        A sequence is a grid: :meth:`fit` picks the value whose model rolls
        out best on the last ``noise_validation`` training trajectories (never
        on anything it is later tested on), then refits on all of them.
    noise_validation : int, default=2
        Training trajectories held out to choose ``state_noise`` from a grid.
    noise_copies : int, default=1
        Noisy copies of each training trajectory, added to the clean one.
    noise_correlation : float in [0, 1), default=0.0
        The noise is an AR(1) process e_t = rho e_{t-1} + sqrt(1 - rho^2) w_t
        of the same stationary spread: 0 is white noise; close to 1 it drifts
        slowly, as a rollout's error does.
    random_state : int, default=0
        Seed of the injected noise.

    Attributes
    ----------
    learner_ : the fitted learner.
    n_joints_ : int.
    data_robot_, data_urdf_digest_, joint_names_, rate_hz_ : the robot (or None), the
        SHA-256 of its URDF (or None), joint names and sampling rate (Hz) of the training
        data (:attr:`~robomodel.models.base.Model.fitted_for`); :meth:`predict` and
        :meth:`rollout` refuse data that do not match them
        (:meth:`~robomodel.models.base.Model.check_data`), and
        :meth:`~robomodel.models.base.Model.relabel` is the deliberate way past that.
    """

    task = "forward-dynamics"
    input_fields = ("q", "dq", "tau")
    output_fields = ("next_q", "next_dq")
    rate_matters = True

    def __init__(
        self,
        learner: Learner | None,
        target: Target = "delta",
        state_noise: float | Sequence[float] = 0.0,
        noise_validation: int = 2,
        noise_copies: int = 1,
        noise_correlation: float = 0.0,
        random_state: int = 0,
    ) -> None:
        if target not in ("delta", "absolute"):
            raise ConfigError(f"target must be 'delta' or 'absolute', got {target!r}")
        grid = np.atleast_1d(np.asarray(state_noise, dtype=float))
        if grid.size == 0 or not np.all(np.isfinite(grid) & (grid >= 0)):
            raise ConfigError(f"state_noise must be non-negative numbers, got {state_noise!r}")
        if not 0 <= noise_correlation < 1:
            raise ConfigError(f"noise_correlation must be in [0, 1), got {noise_correlation!r}")
        if noise_copies < 1:
            raise ConfigError(f"noise_copies must be at least 1, got {noise_copies!r}")
        self.learner = learner
        self.target = target
        self.state_noise = state_noise
        self.noise_validation = noise_validation
        self.noise_copies = noise_copies
        self.noise_correlation = noise_correlation
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def _noise(self, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        """Unit-variance AR(1) noise along the rows (time) of an array."""
        white = rng.normal(size=shape)
        rho = self.noise_correlation
        if rho == 0:
            return white
        e = np.empty(shape)
        e[0] = white[0]
        for t in range(1, shape[0]):
            e[t] = rho * e[t - 1] + np.sqrt(1 - rho**2) * white[t]
        return e

    def _pairs(
        self, trajs: list[Trajectory], noise: float
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Learner inputs [s_t, tau_t] and targets of every trajectory, with noisy copies."""
        inputs, targets = [], []
        copies = [0.0] + [noise] * (self.noise_copies if noise > 0 else 0)
        scale = np.vstack([t.state for t in trajs]).std(axis=0)
        rng = np.random.default_rng(self.random_state)
        for sigma in copies:
            for traj in trajs:
                s_next = traj.state[1:]
                s = traj.state[:-1]
                if sigma > 0:
                    s = s + self._noise(rng, s.shape) * (sigma * scale)
                x = np.hstack([s, traj.tau[:-1]])
                inputs.append(x)
                targets.append(s_next - s - self._nominal(x) if self.target == "delta" else s_next)
        return inputs, targets

    def fit(self, trajectories: Trajectory | Iterable[Trajectory]) -> Self:
        """Learn from the transitions of every trajectory."""
        trajs = as_trajectories(trajectories, type(self).__name__)
        widths = {t.n_joints for t in trajs}
        if len(widths) != 1:
            raise ModelError(f"trajectories have different joint counts: {sorted(widths)}")
        self.n_joints_ = widths.pop()
        self._record_data(trajs)
        if np.ndim(self.state_noise) == 0:
            self.state_noise_ = float(self.state_noise)
        else:
            self.state_noise_ = self._select_noise(trajs, [float(v) for v in self.state_noise])
        self._fit_learner(trajs, self.state_noise_)
        return self

    def _fit_learner(self, trajs: list[Trajectory], noise: float) -> None:
        inputs, targets = self._pairs(trajs, noise)
        self.learner_ = clone(self.learner)
        if is_sequence_learner(self.learner_):
            self.learner_.fit(inputs, targets)
        else:
            self.learner_.fit(np.vstack(inputs), np.vstack(targets))

    def _select_noise(self, trajs: list[Trajectory], grid: list[float]) -> float:
        """The grid value whose model rolls out best on held-out training trajectories."""
        k = min(self.noise_validation, len(trajs) - 1)
        self.noise_scores_: dict[float, float] = {}
        if k < 1:  # one trajectory: nothing to validate on, take the middle of the grid
            return grid[len(grid) // 2]
        for sigma in grid:
            self._fit_learner(trajs[:-k], sigma)
            self.noise_scores_[sigma] = float(np.mean([_rollout_nmse(self, t) for t in trajs[-k:]]))
        return min(self.noise_scores_, key=self.noise_scores_.get)

    def _check_fitted(self, traj: Trajectory) -> None:
        self._require_fitted()
        self.check_data(traj)

    def _nominal(self, x: np.ndarray) -> np.ndarray:
        """The increment a known model predicts from rows x = [s, tau]; the learner fits the
        rest. None here (0); :class:`~robomodel.models.physics.ResidualForwardDynamics`
        integrates the URDF's dynamics."""
        return np.zeros((len(x), 2 * self.n_joints_))

    def _to_state(self, output: np.ndarray, state: np.ndarray) -> np.ndarray:
        return state + output if self.target == "delta" else output

    # --------------------------------------------------------------- prediction
    def predict(self, traj: Trajectory, *, allow_mismatch: bool = False) -> np.ndarray:
        """One-step predictions of s_1 .. s_{T-1} from the true s_t, tau_t: (T-1, 2n).

        ModelError for data of another robot, other joints or another rate than the
        training data, unless ``allow_mismatch``
        (:meth:`~robomodel.models.base.Model.relabel`).
        """
        return super().predict(traj, allow_mismatch=allow_mismatch)

    def _predict(self, traj: Trajectory) -> np.ndarray:
        return self._one_step(_inputs(traj)[:-1], traj.state[:-1])

    def _one_step(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The next states (N, 2n) from rows x = [s, tau] (N, 3n) and their states s."""
        output = np.asarray(self.learner_.predict(x)) + self._nominal(x)
        return self._to_state(output, state)

    def predict_arrays(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The next state [q, dq] (N, 2n) of every row of q, dq, tau (N, n), no labels checked.

        For a sequence learner the rows are one sequence in time order, its state reset
        at the first (as :meth:`predict` runs a trajectory).
        """
        self._require_fitted()
        q, dq, tau = self._rows(q, dq, tau)
        state = np.hstack([q, dq])
        return self._one_step(np.hstack([state, tau]), state)

    def input_arrays(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """q, dq, tau of every sample that has a successor: (T-1, n) each."""
        return {"q": traj.q[:-1], "dq": traj.dq[:-1], "tau": traj.tau[:-1]}

    def targets(self, traj: Trajectory) -> np.ndarray:
        """The true next states s_1 .. s_{T-1}: (T-1, 2n)."""
        return traj.state[1:]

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
            # Overflow is how a rollout diverges: it is caught below, not warned about. A
            # learner refuses a state past its arithmetic's range (DataError): the state is
            # the model's own, so that too is divergence, not bad data.
            try:
                with np.errstate(over="ignore", invalid="ignore"):
                    state = self._to_state(predict_one(x) + self._nominal(x[None, :])[0], state)
            except DataError:
                state = np.full_like(state, np.inf)
            if not np.all(np.isfinite(state)):
                # A diverged rollout stays diverged; mark it rather than overflow.
                out[i:] = np.inf
                break
            out[i] = state
        return out


class Persistence(ForwardDynamics):
    """The trivial baseline s_{t+1} = s_t; any learner must beat it."""

    _fitted_by = "n_joints_"

    def __init__(self) -> None:
        super().__init__(learner=None, target="delta")

    def fit(self, trajectories: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajectories, type(self).__name__)
        self.n_joints_ = trajs[0].n_joints
        self._record_data(trajs)
        self.learner_ = None
        return self

    def _predict(self, traj: Trajectory) -> np.ndarray:
        return traj.state[:-1].copy()

    def _one_step(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        return state.copy()

    def rollout(
        self, traj: Trajectory, start: int = 0, steps: int | None = None, warmup: int = 0
    ) -> np.ndarray:
        self._check_fitted(traj)
        steps = _window(traj, start, steps)
        return np.repeat(traj.state[start][None, :], steps, axis=0)


def split_state(values: np.ndarray, n_joints: int) -> dict[str, np.ndarray]:
    """Columns of (T, 2n) states as {"position": (T, n), "velocity": (T, n)}."""
    return {"position": values[:, :n_joints], "velocity": values[:, n_joints:]}
