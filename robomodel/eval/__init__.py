"""Metrics and evaluation protocols."""

from robomodel.eval.metrics import nmse, position_error
from robomodel.eval.protocols import horizons, one_step, refit_timing, rollout, update_timing

__all__ = [
    "horizons",
    "nmse",
    "one_step",
    "position_error",
    "refit_timing",
    "rollout",
    "update_timing",
]
