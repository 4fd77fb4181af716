"""A small tanh network in NumPy: fast enough to call once per 1 kHz control step."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["TanhNetwork"]


class TanhNetwork:
    """y = W_L tanh(... tanh(W_1 x + b_1) ...) + b_L, weights held in one flat vector.

    Hidden weights are drawn N(0, 1 / fan_in) from ``rng``; the output layer starts at
    ``output_scale`` times that (0: the network starts at y = 0).
    """

    def __init__(
        self,
        sizes: Sequence[int],
        rng: np.random.Generator,
        output_scale: float = 1.0,
    ) -> None:
        self.sizes = tuple(int(s) for s in sizes)
        self.shapes = [(o, i) for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True)]
        parts = []
        for k, (o, i) in enumerate(self.shapes):
            scale = (1.0 / np.sqrt(i)) * (output_scale if k == len(self.shapes) - 1 else 1.0)
            parts += [scale * rng.standard_normal(o * i), np.zeros(o)]
        self.params = np.concatenate(parts)

    @property
    def n_params(self) -> int:
        return self.params.size

    def layers(self, params: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
        """(W, b) per layer, views into ``params`` (default: the network's own)."""
        p = self.params if params is None else params
        out, at = [], 0
        for o, i in self.shapes:
            W = p[at : at + o * i].reshape(o, i)
            at += o * i
            out.append((W, p[at : at + o]))
            at += o
        return out

    def forward(self, x: np.ndarray, params: np.ndarray | None = None) -> np.ndarray:
        """y for x (d,) or (N, d)."""
        layers = self.layers(params)
        h = x
        for W, b in layers[:-1]:
            h = np.tanh(h @ W.T + b)
        W, b = layers[-1]
        return h @ W.T + b

    def gradient(self, x: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """d(sum dy * y)/d params for a batch x (N, d), dy (N, out): backpropagation."""
        layers = self.layers()
        acts = [x]
        for W, b in layers[:-1]:
            acts.append(np.tanh(acts[-1] @ W.T + b))
        grads = []
        delta = dy
        for k in range(len(layers) - 1, -1, -1):
            W, _ = layers[k]
            grads.append((delta.T @ acts[k], delta.sum(axis=0)))
            if k:
                delta = (delta @ W) * (1.0 - acts[k] ** 2)
        flat = []
        for gW, gb in reversed(grads):
            flat += [gW.ravel(), gb]
        return np.concatenate(flat)
