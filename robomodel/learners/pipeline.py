"""The scaler pipeline of ``robomodel fit`` and the regression study, and its fast predict.

Every static regressor of inverse dynamics and kinematics is fitted on standardised
inputs and targets (the statistics of its own training set), so that its hyperparameters
mean the same on every data set:

    y_hat(x) = sigma_y * f((x - mu_x) / sigma_x) + mu_y.

:func:`make` builds it from scikit-learn's parts (a ``TransformedTargetRegressor`` over a
``StandardScaler`` pipeline), as every saved model and committed table has it. Their
checks cost about 0.6 ms a call, ten times the learner itself, and a 1 kHz controller has
1 ms for everything: :func:`predict` computes the same numbers, to the last bit, with the
learner's own call alone (which still refuses a NaN or a wrong width).
:class:`~robomodel.learners.Standardised` is the same map in one object, for learners
updated online in a loop (its statistics frozen at the first update); it agrees with the
pipeline to rounding, not to the bit, which is why the pipeline stays where results were
committed with it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.compose import TransformedTargetRegressor
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler

from robomodel.errors import ConfigError
from robomodel.learners import registry

__all__ = ["learners", "make", "predict"]


def learners() -> tuple[str, ...]:
    """The static regressors: every registered learner but the reservoirs, which take
    sequences (the learners of inverse dynamics and forward and velocity kinematics)."""
    return registry.names(sequence=False)


def make(name: str, seed: int = 0, params: dict[str, Any] | None = None) -> Any:
    """A fresh static regressor ``name`` (registry defaults, then ``params``) behind input and
    target standardisation."""
    if name not in learners():
        raise ConfigError(f"unknown learner {name!r}; choose from {', '.join(learners())}")
    core = registry.make(name, seed, **(params or {}))
    return TransformedTargetRegressor(
        regressor=make_pipeline(StandardScaler(), core), transformer=StandardScaler()
    )


def _scaler(step: Any) -> bool:
    return (
        type(step) is StandardScaler
        and getattr(step, "mean_", None) is not None
        and getattr(step, "scale_", None) is not None
    )


def predict(estimator: Any, X: np.ndarray) -> np.ndarray:
    """``estimator.predict(X)``: for a fitted pipeline of :func:`make` the same numbers
    without scikit-learn's per-call overhead; any other estimator as it is."""
    if type(estimator) is TransformedTargetRegressor and hasattr(estimator, "regressor_"):
        regressor, target = estimator.regressor_, estimator.transformer_
        if (
            type(regressor) is Pipeline
            and len(regressor.steps) == 2
            and _scaler(regressor.steps[0][1])
            and _scaler(target)
        ):
            inputs, core = regressor.steps[0][1], regressor.steps[1][1]
            # As StandardScaler.transform and inverse_transform do it: subtract, divide;
            # multiply, add (the same operations, so the same rounding).
            pred = np.asarray(
                core.predict((np.asarray(X, np.float64) - inputs.mean_) / inputs.scale_)
            )
            if pred.ndim == 1:
                pred = pred.reshape(-1, 1)
            out = pred * target.scale_ + target.mean_
            if estimator._training_dim == 1 and out.shape[1] == 1:
                out = out.squeeze(axis=1)
            return out
    return np.asarray(estimator.predict(X))
