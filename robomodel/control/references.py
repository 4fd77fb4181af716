"""Desired trajectories: minimum-jerk segments and paths made of them.

Controllers follow them (the hand path of RMRC), data collection drives plants
along them (pick-and-place, babbling between random goals); they live with the
controllers, below collection, so that both can use them.

A minimum-jerk move from q0 to q1 in time T (Flash and Hogan 1985) is

    q(t) = q0 + (q1 - q0) (10 s^3 - 15 s^4 + 6 s^5),  s = t / T,

at rest at both ends, peak speed 1.875 |q1 - q0| / T at mid-move.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robomodel.errors import ConfigError
from robomodel.types import Reference

__all__ = ["PEAK_SPEED", "MinimumJerkPath", "minimum_jerk"]

PEAK_SPEED = 1.875  # peak speed of a minimum-jerk move, in units of distance / duration


def minimum_jerk(q0: np.ndarray, q1: np.ndarray, duration: float, t: float) -> Reference:
    """Position, velocity and acceleration of the move at time t (clamped to [0, T])."""
    s = min(max(t / duration, 0.0), 1.0)
    delta = np.asarray(q1) - np.asarray(q0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    speed = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    accel = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    return Reference(q0 + delta * shape, delta * speed, delta * accel)


class MinimumJerkPath:
    """Waypoints joined by minimum-jerk moves, with a dwell at each waypoint.

    ``waypoints`` (K, n); ``durations`` (K-1,) s of the moves; ``dwell`` s at
    rest at every waypoint (also before the first move and after the last).
    """

    def __init__(
        self, waypoints: np.ndarray, durations: Sequence[float], dwell: float = 0.0
    ) -> None:
        self.waypoints = np.asarray(waypoints, dtype=np.float64)
        self.durations = np.asarray(durations, dtype=np.float64)
        if self.waypoints.ndim != 2 or len(self.durations) != len(self.waypoints) - 1:
            raise ConfigError("a path needs K waypoints (K, n) and K - 1 move durations")
        if np.any(self.durations <= 0) or dwell < 0:
            raise ConfigError("move durations must be positive and the dwell >= 0")
        self.dwell = float(dwell)
        # Start time of each move: dwell, move, dwell, move, ..., dwell.
        self.starts = dwell + np.concatenate([[0.0], np.cumsum(self.durations + dwell)[:-1]])

    @property
    def duration(self) -> float:
        return float(self.dwell * len(self.waypoints) + self.durations.sum())

    def __call__(self, t: float, state: np.ndarray | None = None) -> Reference:
        k = int(np.searchsorted(self.starts, t, side="right")) - 1
        if k < 0:
            return minimum_jerk(self.waypoints[0], self.waypoints[0], 1.0, 0.0)
        return minimum_jerk(
            self.waypoints[k], self.waypoints[k + 1], self.durations[k], t - self.starts[k]
        )
