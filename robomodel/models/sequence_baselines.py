r"""Baseline cutting models of the DeepMPC study, each a ``SequenceModel``.

Two families:

- **one-step models, rolled out** (the study's "temporally local" models):
  a regressor maps the last ``n_lags`` velocities and forces to the next
  velocity,

  .. math::

      v_k = g\big(v_{k-1}, \dots, v_{k-n_a},\; u_k, \dots, u_{k-n_b+1}\big),
      \qquad v_k = x_k - x_{k-1},

  and the prediction feeds its own velocities back for the H future steps
  (positions are the running sum). ``linear-ss`` (a linear state-space model
  ``s_k = A s_{k-1} + B u_k + c`` on s = (P, v), least squares), ``armax``
  (ARX plus a moving average of past one-step residuals, Hannan-Rissanen
  two-stage least squares), ``knn`` (5 nearest neighbours), ``gmm-linear`` (a Gaussian
  mixture whose components are linear models: Gaussian mixture regression,
  the dynamics prior of Levine and Abbeel), ``gp`` (sparse GP, SGPR);
- **sequence networks** that see the whole window: ``mlp`` (a two-layer
  feed-forward net from the past block and all future forces to all future
  positions), ``rnn`` (a GRU encoder over the past and GRU decoder over the
  future forces, trained through time) and ``rnn-elman`` (the same with the
  study's standard tanh recurrent units).

Plus the trivial ``persistence`` (the knife stays where it is) and
``constant-velocity`` (it keeps its last velocity). Velocities are handled in
millimetres per step and forces in newtons inside; inputs and outputs of
``fit`` / ``predict`` are SI (m, N) as the contract says.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Self

import numpy as np
import torch

from robomodel.errors import ConfigError, ModelError
from robomodel.models.sequence import check_cuts, check_windows, cut_windows

__all__ = [
    "ARMAX",
    "ConstantVelocity",
    "LinearStateSpace",
    "OneStepRollout",
    "Persistence",
    "RecurrentSequence",
    "WindowMLP",
]

MM = 1000.0


def _velocities(x: np.ndarray) -> np.ndarray:
    """(..., T, 2) positions (m) -> (..., T-1, 2) velocities (mm per step)."""
    return np.diff(x, axis=-2) * MM


def _full_velocities(x: np.ndarray) -> np.ndarray:
    """(T, 2) positions (m) -> (T, 2) velocities v[k] = x[k] - x[k-1] (mm/step), v[0] = 0."""
    return np.concatenate([np.zeros((1, 2)), _velocities(x)])


def _full_velocities_batch(x: np.ndarray) -> np.ndarray:
    """(N, T, 2) positions -> (N, T, 2) velocities with v[:, 0] = 0."""
    return np.concatenate([np.zeros_like(x[:, :1]), _velocities(x)], axis=1)


def _check_int(name: str, value: Any, low: int) -> int:
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < low:
        raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


class Persistence:
    """The knife stays where it is: every future position is the last past one."""

    def fit(self, X: Sequence[np.ndarray], U: Sequence[np.ndarray]) -> Self:
        check_cuts(X, U)
        return self

    def predict(self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray) -> np.ndarray:
        px, _, fu = check_windows(past_x, past_u, future_u)
        return np.repeat(px[:, -1:, :], fu.shape[1], axis=1)


class ConstantVelocity:
    """The knife keeps the mean velocity of its last ``window`` steps."""

    def __init__(self, window: int = 3) -> None:
        self.window = window

    def fit(self, X: Sequence[np.ndarray], U: Sequence[np.ndarray]) -> Self:
        _check_int("window", self.window, 1)
        check_cuts(X, U)
        return self

    def predict(self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray) -> np.ndarray:
        px, _, fu = check_windows(past_x, past_u, future_u)
        w = min(self.window, px.shape[1] - 1)
        v = (px[:, -1] - px[:, -1 - w]) / w if w > 0 else np.zeros_like(px[:, -1])
        steps = np.arange(1, fu.shape[1] + 1)[None, :, None]
        return px[:, -1:, :] + steps * v[:, None, :]


class OneStepRollout:
    """A one-step regressor of the next velocity from lagged velocities and forces, rolled out.

    Features of step k: velocities v_{k-1..k-n_vel} (mm/step), forces u_{k..k-n_force+1} (N)
    and, with ``with_position``, the position x_{k-1} (mm); target: v_k (mm/step).

    Parameters
    ----------
    regressor
        A factory of a scikit-learn style regressor (``fit(F, y)``, ``predict(F)``) of
        2 outputs.
    n_vel, n_force
        Lags of velocities (>= 0) and forces (>= 1).
    with_position
        Include the absolute position among the features.
    max_rows
        Train on a seeded subsample of at most this many rows (None: all).
    random_state
        Seed of the subsample.
    """

    def __init__(
        self,
        regressor: Callable[[], Any],
        n_vel: int = 3,
        n_force: int = 3,
        *,
        with_position: bool = False,
        max_rows: int | None = None,
        random_state: int = 0,
    ) -> None:
        self.regressor = regressor
        self.n_vel = n_vel
        self.n_force = n_force
        self.with_position = with_position
        self.max_rows = max_rows
        self.random_state = random_state

    @property
    def lag(self) -> int:
        """Past steps the features need."""
        return max(self.n_vel + 1, self.n_force)

    def _features(self, v: np.ndarray, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Features for the next step from histories (N, >=n_vel, 2), (N, n_force, 2) with u[:, -1]
        the next force, and x (N, 2) the last position (mm)."""
        parts = [v[:, v.shape[1] - self.n_vel :].reshape(len(u), -1)] if self.n_vel else []
        parts.append(u[:, -self.n_force :].reshape(len(u), -1))
        if self.with_position:
            parts.append(x)
        return np.concatenate(parts, axis=1)

    def _rows(self, X: list[np.ndarray], U: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        feats, targets = [], []
        for x, u in zip(X, U, strict=True):
            if len(x) <= self.lag:
                continue
            vf = _full_velocities(x)
            ks = np.arange(self.lag, len(x))
            # Oldest first, as in _features.
            row = [vf[ks - i] for i in range(self.n_vel, 0, -1)]
            row += [u[ks - j] for j in range(self.n_force - 1, -1, -1)]
            if self.with_position:
                row.append(x[ks - 1] * MM)
            feats.append(np.concatenate(row, axis=1))
            targets.append(vf[ks])
        if not feats:
            raise ModelError(f"no cut is longer than the {self.lag} steps the lags need")
        return np.concatenate(feats), np.concatenate(targets)

    def fit(self, X: Sequence[np.ndarray], U: Sequence[np.ndarray]) -> Self:
        _check_int("n_vel", self.n_vel, 0)
        _check_int("n_force", self.n_force, 1)
        if self.max_rows is not None:
            _check_int("max_rows", self.max_rows, 1)
        xs, us = check_cuts(X, U)
        F, y = self._rows(xs, us)
        if self.max_rows is not None and len(F) > self.max_rows:
            idx = np.random.default_rng(self.random_state).choice(len(F), self.max_rows, False)
            F, y = F[idx], y[idx]
        self.model_ = self.regressor().fit(F, y)
        self.n_rows_ = len(F)
        return self

    def _predict_step(self, F: np.ndarray) -> np.ndarray:
        return np.asarray(self.model_.predict(F), dtype=np.float64).reshape(len(F), 2)

    def predict(self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray) -> np.ndarray:
        if not hasattr(self, "model_"):
            raise ModelError(f"{type(self).__name__} is not fitted: call fit first")
        px, pu, fu = check_windows(past_x, past_u, future_u)
        if px.shape[1] < self.lag:
            raise ModelError(f"needs at least {self.lag} past steps, got {px.shape[1]}")
        n, h = fu.shape[:2]
        v = _velocities(px[:, -(self.n_vel + 1) :]) if self.n_vel else np.zeros((n, 0, 2))
        u_hist = pu[:, px.shape[1] - self.n_force + 1 :] if self.n_force > 1 else pu[:, :0]
        x = px[:, -1] * MM
        out = np.empty((n, h, 2))
        for k in range(h):
            u = np.concatenate([u_hist, fu[:, k : k + 1]], axis=1)
            step = self._predict_step(self._features(v, u, x))
            x = x + step
            out[:, k] = x
            if self.n_vel:
                v = np.concatenate([v[:, 1:], step[:, None]], axis=1)
            u_hist = u[:, 1:]
        return out / MM


class LinearStateSpace(OneStepRollout):
    """Linear state-space model on s = (P, v) by least squares: v_k = A s_{k-1} + B u_k + c.

    (The position update P_k = P_{k-1} + v_k is exact, so only the velocity rows of A are fitted.)
    """

    def __init__(self, ridge: float = 1e-6) -> None:
        from sklearn.linear_model import Ridge

        self.ridge = ridge
        super().__init__(lambda: Ridge(alpha=ridge), n_vel=1, n_force=1, with_position=True)


class ARMAX:
    """ARMAX: v_k = sum_i a_i v_{k-i} + sum_j b_j u_{k-j} + sum_l c_l e_{k-l} + d.

    Fitted by the Hannan-Rissanen two-stage least squares: an ARX fit gives the
    one-step residuals e, then a least-squares fit with the lagged residuals as
    extra regressors gives all coefficients (no recursion through e, so an
    unstable noise polynomial cannot blow up the fit). Prediction computes the
    ARX residuals over the past window and sets the future ones to zero (their
    expectation).

    Parameters
    ----------
    n_vel, n_force, n_noise
        Orders n_a (velocities), n_b (forces, current included), n_c (residuals).
    ridge
        Tikhonov regularisation of the least squares (relative, standardised columns).
    """

    def __init__(
        self,
        n_vel: int = 2,
        n_force: int = 2,
        n_noise: int = 1,
        ridge: float = 1e-8,
    ) -> None:
        self.n_vel = n_vel
        self.n_force = n_force
        self.n_noise = n_noise
        self.ridge = ridge

    def _arx(self, vf: np.ndarray, u: np.ndarray, ks: np.ndarray) -> np.ndarray:
        """[v_{k-1..k-na}, u_{k..k-nb+1}, 1] for steps ``ks`` of (..., T, 2) arrays."""
        cols = [vf[..., ks - i, :] for i in range(1, self.n_vel + 1)]
        cols += [u[..., ks - j, :] for j in range(self.n_force)]
        cols.append(np.ones((*vf.shape[:-2], len(ks), 1)))
        return np.concatenate(cols, axis=-1)

    def _solve(self, F: np.ndarray, y: np.ndarray) -> np.ndarray:
        scale = np.maximum(F.std(axis=0), 1e-12)
        scale[self._d_arx - 1] = 1.0  # the intercept column
        Fs = F / scale
        G = Fs.T @ Fs + self.ridge * len(F) * np.eye(F.shape[1])
        return np.linalg.solve(G, Fs.T @ y) / scale[:, None]

    def fit(self, X: Sequence[np.ndarray], U: Sequence[np.ndarray]) -> Self:
        for name, low in (("n_vel", 0), ("n_force", 1), ("n_noise", 0)):
            _check_int(name, getattr(self, name), low)
        xs, us = check_cuts(X, U)
        self._d_arx = 2 * (self.n_vel + self.n_force) + 1
        self.base_ = max(self.n_vel + 1, self.n_force)
        per_cut = []
        for x, u in zip(xs, us, strict=True):
            if len(x) <= self.base_ + self.n_noise:
                continue
            vf = _full_velocities(x)
            ks = np.arange(self.base_, len(x))
            per_cut.append((self._arx(vf, u, ks), vf[ks]))
        if not per_cut:
            raise ModelError("no cut is long enough for the orders")
        F = np.concatenate([f for f, _ in per_cut])
        y = np.concatenate([t for _, t in per_cut])
        self.arx_coef_ = self._solve(F, y)
        coef = self.arx_coef_
        if self.n_noise:
            feats, targets = [], []
            for f, t in per_cut:
                e = t - f @ self.arx_coef_
                lagged = [np.roll(e, i, axis=0) for i in range(1, self.n_noise + 1)]
                feats.append(np.concatenate([f, *lagged], axis=1)[self.n_noise :])
                targets.append(t[self.n_noise :])
            coef = self._solve(np.concatenate(feats), np.concatenate(targets))
        self.coef_ = coef
        return self

    def predict(self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray) -> np.ndarray:
        if not hasattr(self, "coef_"):
            raise ModelError("ARMAX is not fitted: call fit first")
        px, pu, fu = check_windows(past_x, past_u, future_u)
        n, p = px.shape[:2]
        if p <= self.base_:
            raise ModelError(f"needs more than {self.base_} past steps, got {p}")
        h = fu.shape[1]
        vf = np.concatenate([_full_velocities_batch(px), np.zeros((n, h, 2))], axis=1)
        u = np.concatenate([pu, fu], axis=1)
        e = np.zeros((n, p + h, 2))
        x = px[:, -1] * MM
        out = np.empty((n, h, 2))
        for k in range(self.base_, p + h):
            f = self._arx(vf, u, np.array([k]))[:, 0]
            if k < p:  # past: the ARX residual, as in the fit
                e[:, k] = vf[:, k] - f @ self.arx_coef_
            else:
                lag = [e[:, k - i] for i in range(1, self.n_noise + 1)]
                step = np.concatenate([f, *lag], axis=1) @ self.coef_
                vf[:, k] = step
                x = x + step
                out[:, k - p] = x
        return out / MM


class WindowMLP:
    """Two-layer feed-forward net: past block and all future forces -> all future positions.

    Inputs: the last ``n_past`` velocities (mm/step) and forces (N) and the H future forces;
    outputs: the H future displacements from the last past position (mm). Trained with
    :class:`~robomodel.learners.neural.MLP` (Adam, early stopping on a seeded tenth of the
    windows) on windows cut every ``stride`` steps.
    """

    def __init__(
        self,
        hidden: tuple[int, int] = (128, 128),
        n_past: int = 10,
        horizon: int = 50,
        stride: int = 5,
        max_epochs: int = 60,
        random_state: int = 0,
    ) -> None:
        self.hidden = hidden
        self.n_past = n_past
        self.horizon = horizon
        self.stride = stride
        self.max_epochs = max_epochs
        self.random_state = random_state

    def _inputs(self, px: np.ndarray, pu: np.ndarray, fu: np.ndarray) -> np.ndarray:
        v = _velocities(px[:, -(self.n_past + 1) :])
        return np.concatenate(
            [
                v.reshape(len(v), -1),
                pu[:, -self.n_past :].reshape(len(v), -1),
                fu.reshape(len(v), -1),
            ],
            axis=1,
        )

    def fit(self, X: Sequence[np.ndarray], U: Sequence[np.ndarray]) -> Self:
        from robomodel.learners.neural import MLP

        _check_int("n_past", self.n_past, 1)
        _check_int("horizon", self.horizon, 1)
        w = cut_windows(X, U, past=self.n_past + 1, horizon=self.horizon, stride=self.stride)
        if len(w) == 0:
            raise ModelError("no cut is long enough for one window")
        F = self._inputs(w.past_x, w.past_u, w.future_u)
        y = ((w.future_x - w.past_x[:, -1:]) * MM).reshape(len(w), -1)
        self.net_ = MLP(
            hidden_layers=tuple(self.hidden),
            activation="tanh",
            batch_size=256,
            max_epochs=self.max_epochs,
            early_stopping=True,
            patience=6,
            random_state=self.random_state,
        ).fit(F, y)
        return self

    def predict(self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray) -> np.ndarray:
        if not hasattr(self, "net_"):
            raise ModelError("WindowMLP is not fitted: call fit first")
        px, pu, fu = check_windows(past_x, past_u, future_u)
        if fu.shape[1] != self.horizon or px.shape[1] < self.n_past + 1:
            raise ModelError(
                f"built for {self.horizon} future and >= {self.n_past + 1} past steps, "
                f"got {fu.shape[1]} and {px.shape[1]}"
            )
        d = self.net_.predict(self._inputs(px, pu, fu)).reshape(len(px), self.horizon, 2)
        return px[:, -1:] + d / MM


RECURRENT_CELLS = {"gru": torch.nn.GRU, "elman": torch.nn.RNN}


class _RecurrentNet(torch.nn.Module):
    def __init__(self, cell: str, hidden: int, layers: int) -> None:
        super().__init__()
        unit = RECURRENT_CELLS[cell]
        self.encoder = unit(4, hidden, num_layers=layers, batch_first=True)
        self.decoder = unit(2, hidden, num_layers=layers, batch_first=True)
        self.head = torch.nn.Linear(hidden, 2)

    def forward(self, past: torch.Tensor, future_u: torch.Tensor) -> torch.Tensor:
        _, state = self.encoder(past)
        out, _ = self.decoder(future_u, state)
        return self.head(out)  # velocities (scaled) per future step


class RecurrentSequence:
    """Recurrent baseline: an encoder over the past (velocity, force), a decoder over the
    future forces, a linear read-out of each future velocity; positions are their running sum.

    ``cell`` is ``"gru"`` (gated units, the stronger modern baseline: ``rnn`` in the bench) or
    ``"elman"`` (tanh units, h' = tanh(W x + U h + b), the study's "standard recurrent
    network": ``rnn-elman``). Trained by Adam on the mean squared error of the future positions
    (mm), through time, with gradient clipping, on windows cut every ``stride`` steps; a
    seeded tenth of the cuts is held out for early stopping (``patience`` epochs) and the best
    epoch's weights are kept. Float32, ``n_threads`` torch threads. ``max_epochs`` 100 leaves
    the stop to the held-out cuts: on the cutting bench's data the GRU's held-out loss was
    still falling at 30 epochs (3.3 mm^2) and was lowest at epoch 44 (2.8 mm^2). ``patience``
    12 was chosen on the held-out cuts too: the Elman net's held-out loss is noisy, and with
    patience 4 it stopped at epoch 27 (7.7 mm^2, against 5.7 at its best epoch, 81); the
    GRU's best epoch is the same with either.
    """

    def __init__(
        self,
        cell: str = "gru",
        hidden: int = 64,
        layers: int = 1,
        stride: int = 10,
        max_epochs: int = 100,
        patience: int = 12,
        batch_size: int = 128,
        learning_rate: float = 2e-3,
        n_threads: int = 1,
        random_state: int = 0,
    ) -> None:
        self.cell = cell
        self.hidden = hidden
        self.layers = layers
        self.stride = stride
        self.max_epochs = max_epochs
        self.patience = patience
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.n_threads = n_threads
        self.random_state = random_state

    def _tensors(self, px: np.ndarray, pu: np.ndarray, fu: np.ndarray) -> tuple[torch.Tensor, ...]:
        v = np.concatenate([np.zeros_like(px[:, :1]), _velocities(px)], axis=1)
        past = np.concatenate([v / self.v_scale_, pu / self.u_scale_], axis=2)
        return (
            torch.as_tensor(past, dtype=torch.float32),
            torch.as_tensor(fu / self.u_scale_, dtype=torch.float32),
        )

    def _loss(self, net: _RecurrentNet, past, fut, target) -> torch.Tensor:
        pos = torch.cumsum(net(past, fut) * self.v_scale_, dim=1)
        return torch.mean((pos - target) ** 2)

    def fit(
        self,
        X: Sequence[np.ndarray],
        U: Sequence[np.ndarray],
        *,
        progress: Callable[[str], None] | None = None,
    ) -> Self:
        """Train on cuts; ``progress``, if given, hears each epoch's losses (a line of text)."""
        for name, low in (("hidden", 1), ("layers", 1), ("stride", 1), ("max_epochs", 1)):
            _check_int(name, getattr(self, name), low)
        if self.cell not in RECURRENT_CELLS:
            raise ConfigError(
                f"cell must be one of {', '.join(RECURRENT_CELLS)}; got {self.cell!r}"
            )
        xs, us = check_cuts(X, U)
        rng = np.random.default_rng(self.random_state)
        order = rng.permutation(len(xs))
        n_val = max(1, len(xs) // 10) if len(xs) > 1 else 0
        val_idx, train_idx = order[:n_val], order[n_val:]
        tw = cut_windows([xs[i] for i in train_idx], [us[i] for i in train_idx], stride=self.stride)
        if len(tw) == 0:
            raise ModelError("no training cut is long enough for one window")
        self.past_, self.horizon_ = tw.past_x.shape[1], tw.future_x.shape[1]
        self.v_scale_ = float(np.std(_velocities(tw.past_x))) + 1e-9
        self.u_scale_ = float(np.std(tw.past_u)) + 1e-9
        threads = torch.get_num_threads()
        torch.set_num_threads(self.n_threads)
        try:
            gen = torch.Generator().manual_seed(int(self.random_state))
            torch.manual_seed(int(self.random_state))
            net = _RecurrentNet(self.cell, self.hidden, self.layers)
            opt = torch.optim.Adam(net.parameters(), lr=self.learning_rate)
            past, fut = self._tensors(tw.past_x, tw.past_u, tw.future_u)
            target = torch.as_tensor((tw.future_x - tw.past_x[:, -1:]) * MM, dtype=torch.float32)
            vw = None
            if n_val:
                vw = cut_windows(
                    [xs[i] for i in val_idx], [us[i] for i in val_idx], stride=self.stride
                )
                if len(vw) == 0:
                    vw = None
            if vw is not None:
                vpast, vfut = self._tensors(vw.past_x, vw.past_u, vw.future_u)
                vtarget = torch.as_tensor(
                    (vw.future_x - vw.past_x[:, -1:]) * MM, dtype=torch.float32
                )
            best, best_state, bad = np.inf, None, 0
            self.loss_curve_, self.validation_loss_curve_ = [], []
            for epoch in range(1, self.max_epochs + 1):
                perm = torch.randperm(len(past), generator=gen)
                total = 0.0
                net.train()
                for s in range(0, len(perm), self.batch_size):
                    b = perm[s : s + self.batch_size]
                    loss = self._loss(net, past[b], fut[b], target[b])
                    opt.zero_grad()
                    loss.backward()
                    torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
                    opt.step()
                    total += float(loss.detach()) * len(b)
                train_loss = total / len(past)
                self.loss_curve_.append(train_loss)
                if vw is None:
                    if progress is not None:
                        progress(f"epoch {epoch} of {self.max_epochs}, loss {train_loss:.3g} mm^2")
                    best_state = {k: t.clone() for k, t in net.state_dict().items()}
                    continue
                net.eval()
                with torch.no_grad():
                    vloss = float(self._loss(net, vpast, vfut, vtarget))
                self.validation_loss_curve_.append(vloss)
                if progress is not None:
                    progress(
                        f"epoch {epoch} of at most {self.max_epochs}, held-out loss "
                        f"{vloss:.3g} mm^2 (best {min(best, vloss):.3g})"
                    )
                if vloss < best:
                    best, bad = vloss, 0
                    best_state = {k: t.clone() for k, t in net.state_dict().items()}
                else:
                    bad += 1
                    if bad >= self.patience:
                        break
            net.load_state_dict(best_state)
            net.eval()
            self.net_ = net
        finally:
            torch.set_num_threads(threads)
        return self

    def predict(self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray) -> np.ndarray:
        if not hasattr(self, "net_"):
            raise ModelError("RecurrentSequence is not fitted: call fit first")
        px, pu, fu = check_windows(past_x, past_u, future_u)
        threads = torch.get_num_threads()
        torch.set_num_threads(self.n_threads)
        try:
            out = []
            with torch.no_grad():
                for s in range(0, len(px), 4096):
                    past, fut = self._tensors(px[s : s + 4096], pu[s : s + 4096], fu[s : s + 4096])
                    v = self.net_(past, fut).double().numpy() * self.v_scale_
                    out.append(np.cumsum(v, axis=1))
        finally:
            torch.set_num_threads(threads)
        d = np.concatenate(out) if out else np.zeros((0, fu.shape[1], 2))
        return px[:, -1:] + d / MM
