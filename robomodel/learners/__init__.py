"""Regression algorithms with the scikit-learn estimator API; they see arrays only.

Heavier learners are imported on first use, so that importing robomodel does
not pay for torch or scikit-learn's clustering:

- linear: ``LeastSquares``, ``Ridge``, ``RecursiveLeastSquares``, ``BayesianLinearRegression``
- basis functions: ``RBFN``, ``KernelRidge``, ``IRFRLS``, ``ISSGPR``, ``GaussianProcess``
- locally weighted: ``LWR``, ``LWBR``, ``LWPR``, ``XCSF``
- mixture: ``GMR``; neural: ``MLP``; reservoir: ``PCESN``
- ``Standardised``: any of them on standardised inputs and targets, with a cheap one-row predict

:mod:`robomodel.learners.registry` knows them all by name (``registry.make("lwpr", seed=0)``),
with the defaults, tags and search spaces that the studies and ``robomodel tune`` use.
"""

from __future__ import annotations

from typing import Any

from robomodel.learners.linear import (
    BayesianLinearRegression,
    LeastSquares,
    RecursiveLeastSquares,
    Ridge,
)
from robomodel.learners.reservoir import PCESN

_LAZY = {
    "GaussianProcess": "robomodel.learners.gp",
    "LWBR": "robomodel.learners.local",
    "LWR": "robomodel.learners.local",
    "LWPR": "robomodel.learners.lwpr",
    "XCSF": "robomodel.learners.xcsf",
    "GMR": "robomodel.learners.mixture",
    "MLP": "robomodel.learners.neural",
    "RBFN": "robomodel.learners.basis",
    "KernelRidge": "robomodel.learners.basis",
    "IRFRLS": "robomodel.learners.basis",
    "ISSGPR": "robomodel.learners.basis",
    "Standardised": "robomodel.learners._columns",
}

__all__ = [
    "PCESN",
    "BayesianLinearRegression",
    "LeastSquares",
    "RecursiveLeastSquares",
    "Ridge",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robomodel.learners' has no attribute {name!r}")
