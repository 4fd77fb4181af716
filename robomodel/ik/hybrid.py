"""The hybrid solver: a learned network's guess, refined by batched damped least squares.

The network (:class:`~robomodel.models.InverseKinematics`) maps every target
pose to joint values in one forward pass; :func:`~robomodel.ik.solve_batch`
refines them to TRAC-IK's tolerance within the joint limits, and poses it
cannot finish from the learned seed restart from seeded random ones, so a
reachable pose is not given up on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial.transform import Rotation

from robomodel.ik.batched import BatchIKResult, solve_batch

if TYPE_CHECKING:
    from robomodel.models import InverseKinematics

__all__ = ["hybrid_solve"]


def hybrid_solve(model: InverseKinematics, pose: np.ndarray, **options: Any) -> BatchIKResult:
    """Solve target poses (N, 7: position, quaternion x y z w) with ``model``'s seeds.

    ``options`` go to :func:`~robomodel.ik.solve_batch` (tolerance, restarts, ...).
    Its defaults here differ in two ways, chosen on 10,000 poses of seed 1 (the
    bench's are seed 0): restarts are uniform within the limits (``spread=0``),
    because a pose the learned seed does not solve mostly ends with a joint
    held at a limit on the wrong branch, where starts near the seed fail again;
    and 40 iterations a start (``max_iterations=40``), since from a seed within
    about a centimetre those that converge do so early. Together they cut the
    work by about a third at the same success rate.
    """
    pose = np.asarray(pose, dtype=np.float64)
    seeds = model.predict(pose)
    rotations = Rotation.from_quat(pose[:, 3:7]).as_matrix()
    options = {"spread": 0.0, "max_iterations": 40, **options}
    return solve_batch(model.robot_, pose[:, :3], rotations, seeds, **options)
