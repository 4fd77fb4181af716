"""Trajectories of robot data, and the readers and writers of their files.

:class:`Trajectory` and :class:`TrajectorySet` are the currency of robomodel:
every reader returns a validated, immutable TrajectorySet, and every model and
protocol consumes one.
"""

from robomodel.data.io import (
    read,
    read_csv,
    read_mat_transitions,
    read_npz,
    write_csv,
    write_npz,
)
from robomodel.data.trajectory import Trajectory, TrajectorySet

__all__ = [
    "Trajectory",
    "TrajectorySet",
    "read",
    "read_csv",
    "read_mat_transitions",
    "read_npz",
    "write_csv",
    "write_npz",
]
