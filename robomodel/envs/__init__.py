"""Tasks as Gymnasium environments: episodic, reproducible by seed, on robomodel's Plants."""

from robomodel.envs.reaching import HOME_POSTURES, ReachingEnv

__all__ = ["HOME_POSTURES", "ReachingEnv"]
