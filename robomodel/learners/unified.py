"""The unified view of the regression family (Stulp and Sigaud 2015).

Most regressors of robotics are one of two shapes, and every learner that has
the structure returns it from ``unified_model()`` so the family can be drawn
and compared in one picture:

- a weighted sum of basis functions (RBFN, KRR, GP, I-SSGPR, ...)::

      f(x) = sum_e phi_e(x) w_e

- a sum of local linear models, each weighted by its normalised receptive
  field (LWR, LWPR, XCSF, GMR)::

      f(x) = sum_e phi_e(x) (a_e . (x - c_e) + b_e) / sum_e' phi_e'(x)

with phi_e(x) = exp(-1/2 (x - c_e)^T D_e (x - c_e)) a Gaussian of centre c_e
and metric D_e (for features that are not Gaussians, e.g. random Fourier
features, ``kind`` says so and ``centres`` / ``metrics`` hold what plays
their part).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from robomodel.errors import ConfigError

__all__ = ["UnifiedModel"]


@dataclass(frozen=True)
class UnifiedModel:
    """E basis functions or local models over d inputs, m outputs.

    Attributes
    ----------
    kind : ``"basis"`` (weighted basis functions) or ``"local-linear"``.
    centres : (E, d) centres c_e, in the learner's input space.
    metrics : (E, d, d) metrics D_e of the receptive fields (inverse squared
        widths on the diagonal for axis-aligned ones).
    weights : (E, m) w_e for ``"basis"``; for ``"local-linear"`` the offsets b_e.
    slopes : (E, d, m) a_e for ``"local-linear"``; None for ``"basis"``.
    feature : what phi is: ``"gaussian"`` or another name (``"fourier"``,
        ``"kernel"``) when the centres only index the features.
    """

    kind: Literal["basis", "local-linear"]
    centres: np.ndarray
    metrics: np.ndarray
    weights: np.ndarray
    slopes: np.ndarray | None = None
    feature: str = "gaussian"

    def __post_init__(self) -> None:
        E, d = np.shape(self.centres)
        if np.shape(self.metrics) != (E, d, d) or np.shape(self.weights)[0] != E:
            raise ConfigError("unified model: centres (E, d), metrics (E, d, d), weights (E, m)")
        if self.kind == "local-linear" and (
            self.slopes is None or np.shape(self.slopes)[:2] != (E, d)
        ):
            raise ConfigError("unified model: a local-linear model needs slopes (E, d, m)")

    @property
    def n_units(self) -> int:
        return len(self.centres)

    @property
    def widths(self) -> np.ndarray:
        """(E, d) standard deviations along each input axis: 1 / sqrt(diag D_e).

        ``inf`` along an axis the field does not depend on (a zero metric).
        """
        with np.errstate(divide="ignore"):
            return 1.0 / np.sqrt(np.einsum("eii->ei", self.metrics))

    def activations(self, X: np.ndarray) -> np.ndarray:
        """(N, E) Gaussian activations phi_e(x) of the receptive fields."""
        diff = np.asarray(X)[:, None, :] - self.centres[None]
        return np.exp(-0.5 * np.einsum("nei,eij,nej->ne", diff, self.metrics, diff))

    def predict(self, X: np.ndarray) -> np.ndarray:
        """f(x) of the unified form (Gaussian features only), (N, m)."""
        if self.feature != "gaussian":
            raise ConfigError(f"the unified form of {self.feature!r} features has no closed form")
        X = np.asarray(X, dtype=np.float64)
        phi = self.activations(X)
        if self.kind == "basis":
            return phi @ self.weights
        diff = X[:, None, :] - self.centres[None]
        local = np.einsum("nei,eim->nem", diff, self.slopes) + self.weights[None]
        return np.einsum("ne,nem->nm", phi, local) / np.maximum(phi.sum(1, keepdims=True), 1e-300)
