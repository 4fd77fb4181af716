"""A robot arm as a reduced Pinocchio model: the joints in play, in a given order.

Pinocchio computes the kinematics; this class only fixes which joints move
(the others are locked at their neutral value), in which order a data set
lists them, and which frame is the end effector.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from robomodel.errors import ConfigError

__all__ = ["Robot"]


class Robot:
    """A kinematic chain reduced to ``joint_names``, in that order.

    Parameters
    ----------
    urdf : path to the URDF file.
    joint_names : the moving joints, in the order the data lists them.
    end_effector : the default frame of :meth:`fk`.
    name : a short name for tables and errors.
    """

    def __init__(
        self, urdf: str | Path, joint_names: Sequence[str], end_effector: str, name: str = ""
    ) -> None:
        full = pin.buildModelFromUrdf(str(urdf))
        missing = [j for j in joint_names if not full.existJointName(j)]
        if missing:
            raise ConfigError(f"URDF {urdf} has no joint(s) {missing}")
        keep = set(joint_names)
        lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full))
        self.data = self.model.createData()
        if not self.model.existFrame(end_effector):
            raise ConfigError(f"URDF {urdf} has no frame {end_effector!r}")
        self.name = name or Path(urdf).stem
        self.joint_names = tuple(joint_names)
        self.end_effector = end_effector
        # Column j of the data is joint joint_names[j]; Pinocchio orders joints by the tree.
        self._q_index = np.array(
            [self.model.joints[self.model.getJointId(j)].idx_q for j in joint_names]
        )
        self._frame_id = self.model.getFrameId(end_effector)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def _to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        q_pin = np.zeros(self.model.nq)
        q_pin[self._q_index] = q
        return q_pin

    def fk(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Position of the end effector (or ``frame``) in the base frame.

        q (n,) -> (3,); a batch (N, n) -> (N, 3).
        """
        q = np.asarray(q, dtype=np.float64)
        frame_id = self._frame_id if frame is None else self.model.getFrameId(frame)
        rows = np.atleast_2d(q)
        if rows.shape[1] != self.n_joints:
            raise ConfigError(f"{self.name}: fk expects {self.n_joints} joint values per row")
        out = np.empty((rows.shape[0], 3))
        for i, qi in enumerate(rows):
            pin.framesForwardKinematics(self.model, self.data, self._to_pinocchio(qi))
            out[i] = self.data.oMf[frame_id].translation
        return out[0] if q.ndim == 1 else out
