"""The six network designs of the TIAGo inverse-kinematics study, as PyTorch modules.

Each network maps a batch of target-pose encodings ``(B, n_inputs)`` (``n_inputs`` is 3, 7, 9
or 12 depending on the orientation encoding) to ``(B, n_outputs)`` joint values scaled to
``[-1, 1]``. The defaults are the study's hyperparameters (its text, and where the text is
silent the configuration files of the authors' public code, release v1.0.0); ``build`` makes
one from its registry name.

Examples
--------
>>> import torch
>>> net = build("simple-mlp", 7)
>>> net(torch.zeros(4, 7)).shape
torch.Size([4, 7])
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from numbers import Integral, Real
from typing import Any

import torch
from torch import nn

from robomodel.errors import ConfigError, ModelError

__all__ = [
    "NETWORKS",
    "Cnn",
    "DeepMlp",
    "Lstm",
    "SimpleMlp",
    "SimpleRnn",
    "SubnetMlp",
    "build",
    "default_params",
]

_ACTIVATIONS: dict[str, type[nn.Module]] = {
    "linear": nn.Identity,
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "sigmoid": nn.Sigmoid,
    "elu": nn.ELU,
    "silu": nn.SiLU,
    "swish": nn.SiLU,  # Keras' name for x * sigmoid(x)
}


def _int(name: str, value: Any, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < low:
        raise ConfigError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


def _ints(name: str, value: Any, length: int | None = None, low: int = 1) -> tuple[int, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) == 0:
        raise ConfigError(
            f"{name} must be a non-empty sequence of integers >= {low}; got {value!r}"
        )
    out = tuple(_int(f"{name}[{i}]", v, low) for i, v in enumerate(value))
    if length is not None and len(out) != length:
        raise ConfigError(f"{name} must have {length} entries; got {len(out)}")
    return out


def _rate(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0.0 <= float(value) < 1.0:
        raise ConfigError(f"{name} must be a number in [0, 1); got {value!r}")
    return float(value)


def _act(name: str, value: Any) -> nn.Module:
    if not isinstance(value, str) or value not in _ACTIVATIONS:
        raise ConfigError(f"{name} must be one of {sorted(_ACTIVATIONS)}; got {value!r}")
    return _ACTIVATIONS[value]()


def _dense_stack(
    n_in: int, widths: Sequence[int], activation: str, dropout: float = 0.0
) -> tuple[nn.Sequential, int]:
    """Affine + activation (+ dropout) per width; returns the stack and its output width."""
    layers: list[nn.Module] = []
    for w in widths:
        layers += [nn.Linear(n_in, w), _act("activation", activation)]
        if dropout > 0.0:
            layers.append(nn.Dropout(dropout))
        n_in = w
    return nn.Sequential(*layers), n_in


class _IkNetwork(nn.Module):
    """Common checks: ``n_inputs`` and ``n_outputs`` positive integers; 2-D float input."""

    def __init__(self, n_inputs: int, n_outputs: int) -> None:
        super().__init__()
        self.n_inputs = _int("n_inputs", n_inputs)
        self.n_outputs = _int("n_outputs", n_outputs)

    def _check(self, x: torch.Tensor) -> None:
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ModelError(
                f"{type(self).__name__} expects input of shape (B, {self.n_inputs}); "
                f"got {tuple(x.shape)}"
            )


class SimpleMlp(_IkNetwork):
    r"""One hidden layer: :math:`q = \tanh(W_2\,\mathrm{relu}(W_1 x + b_1) + b_2)`.

    Parameters
    ----------
    n_inputs, n_outputs
        Width of the pose encoding and number of joints.
    units
        Hidden width (the study's tuner chose 160).
    activation, output_activation
        Names from ``relu, tanh, sigmoid, elu, silu (swish), linear``.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int = 7,
        *,
        units: int = 160,
        activation: str = "relu",
        output_activation: str = "tanh",
    ) -> None:
        super().__init__(n_inputs, n_outputs)
        hidden, width = _dense_stack(self.n_inputs, [_int("units", units)], activation)
        self.net = nn.Sequential(
            *hidden, nn.Linear(width, self.n_outputs), _act("output_activation", output_activation)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self._check(x)
        return self.net(x)


class DeepMlp(_IkNetwork):
    r"""MLP :math:`q = \tanh(W_{L+1} h_L + c)`, :math:`h_l = \mathrm{relu}(W_l h_{l-1} + b_l)`.

    Parameters
    ----------
    n_inputs, n_outputs
        Width of the pose encoding and number of joints.
    num_layers, units
        Blocks of ``num_layers[i]`` hidden layers of ``units[i]`` each; the study's 80 layers
        are ``(20, 40, 20)`` of ``(128, 256, 128)``.
    activation, output_activation
        Activation names.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int = 7,
        *,
        num_layers: Sequence[int] = (20, 40, 20),
        units: Sequence[int] = (128, 256, 128),
        activation: str = "relu",
        output_activation: str = "tanh",
    ) -> None:
        super().__init__(n_inputs, n_outputs)
        counts = _ints("num_layers", num_layers)
        widths = _ints("units", units, length=len(counts))
        self.widths = tuple(w for c, w in zip(counts, widths, strict=True) for _ in range(c))
        hidden, width = _dense_stack(self.n_inputs, self.widths, activation)
        self.net = nn.Sequential(
            *hidden, nn.Linear(width, self.n_outputs), _act("output_activation", output_activation)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self._check(x)
        return self.net(x)


class SubnetMlp(_IkNetwork):
    r"""Chained subnets, :math:`q_j = g(V_j\,\sigma(W_j [x; q_1..q_{j-1}] + b_j) + c_j)`.

    Subnet ``j`` (1-based) reads the pose ``x`` and the outputs of subnets ``1..j-1`` and
    writes joint ``j``, so joint ``j`` never depends on later subnets.

    With the study's ``activation="linear"`` (its text: "all layers use a linear activation
    function") the whole network is affine in ``x``; ``activation="relu"`` is the nonlinear
    variant. The study's text has no tanh in the subnets, so ``output_activation`` defaults to
    ``"linear"``; ``"tanh"`` bounds each joint to (-1, 1). The chained inputs are the joints'
    final (post-``output_activation``) values.

    Parameters
    ----------
    n_inputs, n_outputs
        Width of the pose encoding and number of joints (one subnet each).
    units
        Hidden width per subnet; ``len(units) == n_outputs``.
    activation, output_activation
        Activation names of the hidden layers and of each joint's output.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int = 7,
        *,
        units: Sequence[int] = (16, 272, 496, 496, 496, 496, 272),
        activation: str = "linear",
        output_activation: str = "linear",
    ) -> None:
        super().__init__(n_inputs, n_outputs)
        widths = _ints("units", units, length=self.n_outputs)
        _act("activation", activation)
        self.out_act = _act("output_activation", output_activation)
        self.subnets = nn.ModuleList(
            nn.Sequential(
                nn.Linear(self.n_inputs + j, w), _act("activation", activation), nn.Linear(w, 1)
            )
            for j, w in enumerate(widths)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self._check(x)
        joints: list[torch.Tensor] = []
        for subnet in self.subnets:
            joints.append(self.out_act(subnet(torch.cat([x, *joints], dim=1))))
        return torch.cat(joints, dim=1)


class Cnn(_IkNetwork):
    r"""Two 1-D convolutions over the pose as a 1-channel sequence, optional max-pool, dense head.

    :math:`q = \tanh(D_6\,\mathrm{elu}(D_5 \cdots \mathrm{elu}(D_1\,\mathrm{drop}(\mathrm{pool}(
    \mathrm{elu}(C_2\,\mathrm{elu}(C_1 x))))))`, convolutions without padding.

    The sequence has length ``L = n_inputs - sum(kernel_sizes) + len(kernel_sizes)`` after the
    convolutions; max-pooling (window and stride ``pool_size``) is added only when
    ``L >= pool_size``, so with the defaults it is absent for position-only input
    (``n_inputs=3``, ``L=1``), as in the study, and present for 7, 9 and 12 inputs.

    Parameters
    ----------
    n_inputs, n_outputs
        Width of the pose encoding and number of joints.
    filters, kernel_sizes
        Channels and kernel widths of the two convolutions (authors' code: 1000 / 800, 1 / 3).
    pool_size
        Max-pool window; 0 never pools.
    dropout
        Dropout rate after the convolutions (authors' code: 0.5).
    units
        Widths of the five hidden dense layers (authors' code: 800, 600, 400, 200, 100).
    activation, output_activation
        Activation names (study: ELU; tanh output as our targets are in [-1, 1]).
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int = 7,
        *,
        filters: Sequence[int] = (1000, 800),
        kernel_sizes: Sequence[int] = (1, 3),
        pool_size: int = 3,
        dropout: float = 0.5,
        units: Sequence[int] = (800, 600, 400, 200, 100),
        activation: str = "elu",
        output_activation: str = "tanh",
    ) -> None:
        super().__init__(n_inputs, n_outputs)
        chans = _ints("filters", filters, length=2)
        kernels = _ints("kernel_sizes", kernel_sizes, length=2)
        pool = _int("pool_size", pool_size, low=0)
        length = self.n_inputs - sum(k - 1 for k in kernels)
        if length < 1:
            raise ConfigError(
                f"kernel_sizes {kernels} are too wide for n_inputs={self.n_inputs}; "
                "the convolutions would leave no output"
            )
        layers: list[nn.Module] = []
        c_in = 1
        for c, k in zip(chans, kernels, strict=True):
            layers += [nn.Conv1d(c_in, c, k), _act("activation", activation)]
            c_in = c
        self.pooled = pool >= 1 and length >= pool
        if self.pooled:
            layers.append(nn.MaxPool1d(pool))
            length //= pool
        layers += [nn.Flatten(), nn.Dropout(_rate("dropout", dropout))]
        head, width = _dense_stack(c_in * length, _ints("units", units), activation)
        self.net = nn.Sequential(
            *layers,
            *head,
            nn.Linear(width, self.n_outputs),
            _act("output_activation", output_activation),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self._check(x)
        return self.net(x.unsqueeze(1))  # (B, 1 channel, n_inputs)


class SimpleRnn(_IkNetwork):
    r"""Elman RNN over the pose read as a sequence, then :math:`q = \tanh(W h_{n} + b)`.

    :math:`h_t = \tanh(A x_t + B h_{t-1} + c)` for :math:`t = 1..n` over the ``n_inputs``
    scalars of the pose (one feature per step, as the authors' code feeds shape
    ``(n_inputs, 1)``); the last state :math:`h_n` feeds the output layer.

    Parameters
    ----------
    n_inputs, n_outputs
        Width of the pose encoding and number of joints.
    units
        Recurrent state size (study: 12).
    output_activation
        Activation of the output layer.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int = 7,
        *,
        units: int = 12,
        output_activation: str = "tanh",
    ) -> None:
        super().__init__(n_inputs, n_outputs)
        hidden = _int("units", units)
        self.rnn = nn.RNN(1, hidden, batch_first=True, nonlinearity="tanh")
        self.head = nn.Sequential(
            nn.Linear(hidden, self.n_outputs), _act("output_activation", output_activation)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self._check(x)
        _, h = self.rnn(x.unsqueeze(2))  # (B, n_inputs steps, 1 feature)
        return self.head(h[-1])


class Lstm(_IkNetwork):
    r"""Stacked LSTMs over the pose read as a sequence, then a dense SiLU head with dropout.

    Five LSTM layers (one feature per step) run over the ``n_inputs`` scalars; the last
    layer's final state :math:`h_n` goes through the hidden dense layers
    :math:`h \mapsto \mathrm{drop}(\mathrm{silu}(W h + b))` and a linear output layer
    (six dense layers in all with the defaults).

    The widths are the authors' code's (LSTM 1000, 800, 600, 400, 100; dense 1000, 800, 600,
    400, 100). That code interleaves a dense layer after each LSTM; here, as the study's text
    describes, all LSTMs come first and the dense layers after, with dropout after every
    hidden dense layer.

    Parameters
    ----------
    n_inputs, n_outputs
        Width of the pose encoding and number of joints.
    lstm_units
        State size of each stacked LSTM layer.
    dense_units
        Widths of the hidden dense layers.
    dropout
        Dropout rate after each hidden dense layer.
    activation, output_activation
        Activation names of the dense layers and of the output.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int = 7,
        *,
        lstm_units: Sequence[int] = (1000, 800, 600, 400, 100),
        dense_units: Sequence[int] = (1000, 800, 600, 400, 100),
        dropout: float = 0.2,
        activation: str = "silu",
        output_activation: str = "linear",
    ) -> None:
        super().__init__(n_inputs, n_outputs)
        sizes = _ints("lstm_units", lstm_units)
        self.lstms = nn.ModuleList()
        n_in = 1
        for s in sizes:
            self.lstms.append(nn.LSTM(n_in, s, batch_first=True))
            n_in = s
        head, width = _dense_stack(
            n_in, _ints("dense_units", dense_units), activation, _rate("dropout", dropout)
        )
        self.head = nn.Sequential(
            *head, nn.Linear(width, self.n_outputs), _act("output_activation", output_activation)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self._check(x)
        seq = x.unsqueeze(2)  # (B, n_inputs steps, 1 feature)
        for lstm in self.lstms:
            seq, _ = lstm(seq)
        return self.head(seq[:, -1])


NETWORKS: dict[str, type[_IkNetwork]] = {
    "simple-mlp": SimpleMlp,
    "deep-mlp": DeepMlp,
    "subnet-mlp": SubnetMlp,
    "cnn": Cnn,
    "simple-rnn": SimpleRnn,
    "lstm": Lstm,
}


def default_params(name: str) -> dict[str, Any]:
    """The hyperparameters ``build(name, ...)`` uses when given none (the study's), by keyword.

    ``robomodel ik configs`` writes them as one YAML file per network, to edit and
    pass back with ``robomodel ik train --params FILE``.
    """
    if name not in NETWORKS:
        raise ConfigError(f"unknown network {name!r}; known: {sorted(NETWORKS)}")
    signature = inspect.signature(NETWORKS[name].__init__)
    return {
        key: list(p.default) if isinstance(p.default, tuple) else p.default
        for key, p in signature.parameters.items()
        if key not in ("self", "n_inputs", "n_outputs") and p.default is not inspect.Parameter.empty
    }


def build(name: str, n_inputs: int, n_outputs: int = 7, **params: Any) -> nn.Module:
    """Construct the network registered as ``name`` with hyperparameters ``params``.

    Raises
    ------
    ConfigError
        ``name`` is not in ``NETWORKS``, a parameter is unknown, or a value is invalid.
    """
    if name not in NETWORKS:
        raise ConfigError(f"unknown network {name!r}; known: {sorted(NETWORKS)}")
    try:
        return NETWORKS[name](n_inputs, n_outputs, **params)
    except TypeError as exc:  # an unknown keyword
        raise ConfigError(f"bad parameters for network {name!r}: {exc}") from exc
