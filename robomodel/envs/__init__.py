"""Tasks as Gymnasium environments: episodic, reproducible by seed, on robomodel's Plants."""

from robomodel.envs.tracking import (
    ARMS,
    FAMILIES,
    DesiredTrajectory,
    Episode,
    TrackingEnv,
    desired_trajectory,
)

__all__ = ["ARMS", "FAMILIES", "DesiredTrajectory", "Episode", "TrackingEnv", "desired_trajectory"]
