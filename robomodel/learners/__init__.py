"""Regression algorithms with the scikit-learn estimator API; they see arrays only.

``GaussianProcess`` (GPyTorch) and ``LWBR`` are imported on first use, so that
importing robomodel does not pay for torch.
"""

from __future__ import annotations

from typing import Any

from robomodel.learners.linear import BayesianLinearRegression
from robomodel.learners.reservoir import PCESN

__all__ = ["LWBR", "PCESN", "BayesianLinearRegression", "GaussianProcess"]

_LAZY = {"GaussianProcess": "robomodel.learners.gp", "LWBR": "robomodel.learners.local"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robomodel.learners' has no attribute {name!r}")
