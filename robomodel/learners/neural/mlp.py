"""A multilayer perceptron regressor trained by Adam on mini-batches (PyTorch, CPU).

Inputs and targets are standardised inside; the network computes in float32 (about twice the
speed of float64 on CPU and half the memory, and the optimiser's noise is far above float32
rounding), while ``fit``, ``partial_fit`` and ``predict`` take and return float64.
"""

from __future__ import annotations

import copy
import math
from typing import Any, ClassVar

import numpy as np
import torch
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError, ModelError
from robomodel.learners._columns import standardisation
from robomodel.learners._params import (
    RANDOM_STATE,
    Boolean,
    Constraints,
    Integer,
    Options,
    Real,
    Sequence,
    check_params,
)
from robomodel.learners._validation import (
    checked_predictions,
    checked_xy,
    validated_x,
    validated_xy,
)
from robomodel.saving import Saveable
from robomodel.threads import torch_threads

__all__ = ["MLP"]

_ACTIVATIONS = {
    "relu": torch.nn.ReLU,
    "tanh": torch.nn.Tanh,
    "elu": torch.nn.ELU,
    "silu": torch.nn.SiLU,
}
# Rows per forward pass in predict (bounds the hidden activations' memory).
_PREDICT_CHUNK = 65536


class MLP(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Multilayer perceptron regressor: fully connected layers, Adam on the mean squared error.

    On standardised inputs :math:`\tilde x` and targets :math:`\tilde y`, the network
    :math:`f_\theta = W_L \circ \sigma \circ W_{L-1} \circ \dots \circ \sigma \circ W_1`
    (affine layers :math:`W_l`, activation :math:`\sigma`) is trained by Adam on mini-batches:

    .. math::

        \theta^\ast \approx \arg\min_\theta \frac{1}{N m}\sum_{i=1}^N
        \lVert \tilde y_i - f_\theta(\tilde x_i) \rVert^2
        + \frac{\text{weight\_decay}}{2}\lVert\theta\rVert^2

    (torch's ``Adam(weight_decay=...)``: the L2 term's gradient is added to every parameter's,
    biases included). Weights start at PyTorch's default initialisation drawn from a generator
    seeded by ``random_state``, with the global torch RNG left untouched; each epoch visits the
    training rows in a fresh seeded order. With ``early_stopping`` a seeded
    ``validation_fraction`` of the rows is held out, training stops once the validation MSE has
    not improved for ``patience`` epochs, and the parameters of the best epoch are kept.

    ``partial_fit(X, y)`` runs ``partial_fit_epochs`` epochs of Adam on the given rows only. The
    first call (or one after ``fit`` was never called) builds the network and takes the
    standardisation statistics from that first batch, which then stay fixed; later calls keep
    the network, the statistics and Adam's moment estimates. It never early-stops.

    Computation is float32 on the CPU, inside a block that sets ``n_threads`` torch threads and
    restores the previous count afterwards; the same seed and thread count give the same
    numbers bit for bit.

    Parameters
    ----------
    hidden_layers : tuple of int, default=(64, 64)
        Widths of the hidden layers; ``()`` is a linear model.
    activation : {"relu", "tanh", "elu", "silu"}, default="relu"
        Activation after every hidden layer.
    learning_rate : float, default=1e-3
        Adam's step size.
    weight_decay : float, default=0.0
        L2 coefficient of Adam (see above).
    batch_size : int, default=64
        Rows per step (capped at the number of training rows).
    max_epochs : int, default=200
        Passes over the training rows in ``fit``.
    early_stopping : bool, default=False
        Hold out ``validation_fraction`` of the rows and stop on their MSE.
    validation_fraction : float, default=0.1
        Fraction of rows held out with ``early_stopping`` (at least one row).
    patience : int, default=10
        Epochs without a validation improvement before stopping.
    partial_fit_epochs : int, default=1
        Epochs over the new rows per ``partial_fit`` call.
    n_threads : int or None, default=1
        Torch intra-op threads during fit and predict; ``None`` leaves torch's setting. One
        thread is usually fastest for networks this small (thread hand-off costs more than a
        64-wide matrix product) and keeps runs reproducible across machines.
    random_state : int, numpy.random.Generator or None, default=0
        Seeds initialisation, shuffling and the validation split (the only randomness).

    Attributes
    ----------
    net_ : torch.nn.Sequential
        The trained network (float32).
    optimizer_ : torch.optim.Adam
        Its optimiser, whose state ``partial_fit`` continues.
    n_epochs_ : int
        Epochs run so far (``fit`` resets it).
    loss_curve_ : ndarray of shape (n_epochs_,)
        Mean training MSE of each epoch, standardised units.
    validation_loss_curve_ : ndarray of shape (n_epochs_,) or None
        Validation MSE of each epoch with ``early_stopping``, standardised units.
    best_epoch_ : int or None
        0-based epoch whose parameters were kept with ``early_stopping``.
    x_mean_, x_scale_ : ndarray of shape (n_features,)
        Input standardisation.
    y_mean_, y_scale_ : ndarray of shape (n_outputs,)
        Target standardisation.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2: dimensionality of the fitted targets, which ``predict`` returns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.neural import MLP
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-2, 2, size=(500, 2))
    >>> y = np.sin(X[:, 0]) * X[:, 1]
    >>> model = MLP(hidden_layers=(32, 32), activation="tanh", max_epochs=100).fit(X, y)
    >>> bool(np.mean((model.predict(X) - y) ** 2) < 0.01)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "hidden_layers": [Sequence(Integer(1, None))],
        "activation": [Options(*_ACTIVATIONS)],
        "learning_rate": [Real(0, None, closed="neither")],
        "weight_decay": [Real(0, None, closed="left")],
        "batch_size": [Integer(1, None)],
        "max_epochs": [Integer(1, None)],
        "early_stopping": [Boolean()],
        "validation_fraction": [Real(0, 1, closed="neither")],
        "patience": [Integer(1, None)],
        "partial_fit_epochs": [Integer(1, None)],
        "n_threads": [None, Integer(1, None)],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        hidden_layers: tuple[int, ...] = (64, 64),
        *,
        activation: str = "relu",
        learning_rate: float = 1e-3,
        weight_decay: float = 0.0,
        batch_size: int = 64,
        max_epochs: int = 200,
        early_stopping: bool = False,
        validation_fraction: float = 0.1,
        patience: int = 10,
        partial_fit_epochs: int = 1,
        n_threads: int | None = 1,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.hidden_layers = hidden_layers
        self.activation = activation
        self.learning_rate = learning_rate
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.early_stopping = early_stopping
        self.validation_fraction = validation_fraction
        self.patience = patience
        self.partial_fit_epochs = partial_fit_epochs
        self.n_threads = n_threads
        self.random_state = random_state

    # ------------------------------------------------------------------ saving
    def _state_to_save(self) -> dict[str, Any]:
        """Everything but the torch objects, plus their tensors as arrays (no pickle)."""
        state = {k: v for k, v in vars(self).items() if k not in ("net_", "optimizer_")}
        if "net_" in vars(self):
            state["net_weights_"] = [
                t.detach().numpy().copy() for t in self.net_.state_dict().values()
            ]
            adam = self.optimizer_.state_dict()["state"]
            state["adam_moments_"] = [
                {k: (v.detach().numpy().copy() if torch.is_tensor(v) else v) for k, v in s.items()}
                for _, s in sorted(adam.items())
            ]
        return state

    def _after_load(self) -> None:
        weights = self.__dict__.pop("net_weights_", None)
        moments = self.__dict__.pop("adam_moments_", None)
        if weights is None:
            return
        self.net_ = self._build(int(self.n_features_in_), int(np.size(self.y_mean_)), 0)
        keys = list(self.net_.state_dict())
        self.net_.load_state_dict(
            {k: torch.from_numpy(np.array(w)) for k, w in zip(keys, weights, strict=True)}
        )
        self.optimizer_ = torch.optim.Adam(
            self.net_.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay
        )
        if moments:
            state = self.optimizer_.state_dict()
            state["state"] = {
                i: {k: torch.as_tensor(np.array(v)) for k, v in m.items()}
                for i, m in enumerate(moments)
            }
            self.optimizer_.load_state_dict(state)

    # ------------------------------------------------------------------ building blocks
    def _build(self, d: int, m: int, seed: int) -> torch.nn.Sequential:
        layers: list[torch.nn.Module] = []
        width = d
        # fork_rng: seed PyTorch's default initialisation without touching the caller's RNG.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            for h in self.hidden_layers:
                layers += [torch.nn.Linear(width, int(h)), _ACTIVATIONS[self.activation]()]
                width = int(h)
            layers.append(torch.nn.Linear(width, m))
        return torch.nn.Sequential(*layers).to(torch.float32)

    def _epoch(self, x: torch.Tensor, y: torch.Tensor) -> float:
        """One pass of Adam over the rows of (x, y) in a seeded order; mean batch loss."""
        n = len(x)
        bs = min(int(self.batch_size), n)
        order = torch.from_numpy(self._rng.permutation(n))
        self.net_.train()
        total = torch.zeros((), dtype=torch.float64)
        for s in range(0, n, bs):
            idx = order[s : s + bs]
            self.optimizer_.zero_grad(set_to_none=True)
            loss = torch.nn.functional.mse_loss(self.net_(x[idx]), y[idx])
            loss.backward()
            self.optimizer_.step()
            total += loss.detach() * len(idx)
        return float(total) / n

    def _tensors(self, X: np.ndarray, Y: np.ndarray | None) -> tuple[torch.Tensor, ...]:
        """Standardise in float64, then hand torch float32 copies."""
        x = torch.from_numpy(((X - self.x_mean_) / self.x_scale_).astype(np.float32))
        if Y is None:
            return (x,)
        y = torch.from_numpy(((Y - self.y_mean_) / self.y_scale_).astype(np.float32))
        return x, y

    def _start(self, X: np.ndarray, Y: np.ndarray, y_ndim: int) -> None:
        """Fresh statistics, network, optimiser and RNG from the rows (X, Y)."""
        x_mean, x_scale = standardisation(X)
        y_mean, y_scale = standardisation(Y)
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.y_ndim_ = y_ndim
        self._rng = np.random.default_rng(self.random_state)
        seed = int(self._rng.integers(2**63 - 1))
        self.net_ = self._build(X.shape[1], Y.shape[1], seed)
        self.optimizer_ = torch.optim.Adam(
            self.net_.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay
        )
        self.n_epochs_ = 0
        self.loss_curve_ = np.empty(0)
        self.validation_loss_curve_ = None
        self.best_epoch_ = None

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> MLP:
        """Train a fresh network for up to ``max_epochs`` epochs.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : MLP
            The fitted estimator.
        """
        check_params(self)
        X_checked, _ = checked_xy(X, y)
        n = len(X_checked)
        n_val = max(1, round(self.validation_fraction * n)) if self.early_stopping else 0
        if n_val and n - n_val < 1:
            raise ConfigError(
                f"early_stopping holds out {n_val} rows and leaves none to train on; "
                f"got n_samples = {n}"
            )
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = y.reshape(len(y), -1)
        with torch_threads(self.n_threads):
            self._start(X, Y, y.ndim)
            x, t = self._tensors(X, Y)
            if not n_val:
                self.loss_curve_ = np.array([self._epoch(x, t) for _ in range(self.max_epochs)])
                self.n_epochs_ = int(self.max_epochs)
                return self
            perm = torch.from_numpy(self._rng.permutation(n))
            val, train = perm[:n_val], perm[n_val:]
            x_tr, t_tr, x_val, t_val = x[train], t[train], x[val], t[val]
            losses, val_losses = [], []
            best, best_state, bad = math.inf, None, 0
            for epoch in range(self.max_epochs):
                losses.append(self._epoch(x_tr, t_tr))
                self.net_.eval()
                with torch.inference_mode():
                    v = float(torch.nn.functional.mse_loss(self.net_(x_val), t_val))
                val_losses.append(v)
                if v < best:
                    best, bad, self.best_epoch_ = v, 0, epoch
                    best_state = copy.deepcopy(self.net_.state_dict())
                else:
                    bad += 1
                    if bad >= self.patience:
                        break
            if best_state is not None:
                self.net_.load_state_dict(best_state)
            self.loss_curve_ = np.array(losses)
            self.validation_loss_curve_ = np.array(val_losses)
            self.n_epochs_ = len(losses)
        return self

    def partial_fit(self, X: Any, y: Any) -> MLP:
        """Run ``partial_fit_epochs`` epochs of Adam on these rows (building the net if new).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            New inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            New targets.

        Returns
        -------
        self : MLP
            The updated estimator.
        """
        first = not hasattr(self, "net_")
        if first:
            check_params(self)
        X, y = validated_xy(self, X, y, reset=first)
        Y = y.reshape(len(y), -1)
        with torch_threads(self.n_threads):
            if first:
                self._start(X, Y, y.ndim)
            elif Y.shape[1] != len(self.y_mean_):
                raise ModelError(
                    f"partial_fit got {Y.shape[1]} outputs, the model has {len(self.y_mean_)}"
                )
            x, t = self._tensors(X, Y)
            new = [self._epoch(x, t) for _ in range(self.partial_fit_epochs)]
        self.loss_curve_ = np.concatenate([self.loss_curve_, new])
        self.n_epochs_ += len(new)
        return self

    # ------------------------------------------------------------------ prediction
    def predict(self, X: Any) -> np.ndarray:
        """Network output at each row, in the targets' units (float64).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Same dimensionality as the fitted targets.
        """
        check_is_fitted(self, "net_")
        X = validated_x(self, X)
        (x,) = self._tensors(X, None)
        self.net_.eval()
        with torch_threads(self.n_threads), torch.inference_mode():
            parts = [self.net_(x[s : s + _PREDICT_CHUNK]) for s in range(0, len(x), _PREDICT_CHUNK)]
            out = torch.cat(parts).numpy().astype(np.float64)
        out = checked_predictions(out * self.y_scale_ + self.y_mean_, "MLP (float32)")
        return out[:, 0] if self.y_ndim_ == 1 else out
