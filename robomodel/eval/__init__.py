"""Metrics and evaluation protocols."""

from robomodel.eval.metrics import nmse, position_error
from robomodel.eval.protocols import horizons, one_step, rollout, update_timing

__all__ = ["horizons", "nmse", "one_step", "position_error", "rollout", "update_timing"]
