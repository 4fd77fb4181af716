"""Tasks as Gymnasium environments: episodic, reproducible by seed, on robomodel's Plants."""

from robomodel.envs.reaching import HOME_POSTURES, ReachingEnv
from robomodel.envs.tracking import (
    ARMS,
    FAMILIES,
    DesiredTrajectory,
    Episode,
    TrackingEnv,
    desired_trajectory,
)

__all__ = [
    "ARMS",
    "FAMILIES",
    "HOME_POSTURES",
    "DesiredTrajectory",
    "Episode",
    "ReachingEnv",
    "TrackingEnv",
    "desired_trajectory",
]
