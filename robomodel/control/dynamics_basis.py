"""Trigonometric basis functions in which an arm's inverse dynamics is linear.

Rigid-body dynamics are linear in the inertial parameters, tau_j = phi_j(q, dq, ddq)^T w_j,
with phi_j products of sines and cosines of the joint angles with velocities and
accelerations (Lewis-style neural adaptive control; the study's feedback-error network
starts with such a layer). The weights w_j are what a controller learns; the basis is the
structure of the arm's Lagrangian, not its parameters. Each joint also gets viscous and
Coulomb friction features dq_j and tanh(dq_j / v).

**Planar nR arms.** With absolute link angles phi_a = q_1 + ... + q_a the Lagrangian of
any planar chain of rigid links gives

    Q_a = sum_b m_ab [cos(phi_a - phi_b) ddphi_b + sin(phi_a - phi_b) dphi_b^2] + g_a cos phi_a,

for the generalised force on phi_a, and the joint torque is tau_i = sum_{a >= i} Q_a. So
joint i's basis is {cos(phi_a - phi_b) ddphi_b + sin(phi_a - phi_b) dphi_b^2 : a >= i, all b}
and {cos phi_a : a >= i} (gravity along -y): n (n - i + 1) + (n - i + 1) + 2 functions.

**Anthropomorphic 3R** (vertical base joint, two pitch joints, q_2 and q_3 from the
horizontal; c2 = cos q_2, c23 = cos(q_2 + q_3), ...): M_11 = a_0 + a_1 c2^2 + a_2 c23^2 +
a_3 c2 c23, the pitch pair is a planar 2R arm, and the base inertia's gradient couples them:

- joint 1: ddq1, c2^2 ddq1, c23^2 ddq1, c2 c23 ddq1, s2 c2 dq1 dq2, s23 c23 dq1 dq2,
  s23 c23 dq1 dq3, s2 c23 dq1 dq2, c2 s23 dq1 dq2, c2 s23 dq1 dq3;
- joint 2: ddq2, ddq3, c3 ddq2, c3 ddq3, s2 c2 dq1^2, s23 c23 dq1^2, s2 c23 dq1^2,
  c2 s23 dq1^2, s3 dq2 dq3, s3 dq3^2, c2, c23;
- joint 3: ddq2, ddq3, c3 ddq2, s3 dq2^2, s23 c23 dq1^2, c2 s23 dq1^2, c23;

the study's table (from Lewis et al.) in this arm's angle convention, with each product
kept as its own function. Both bases span the rigid-body dynamics exactly (a test fits
Pinocchio's RNEA with them to round-off).
"""

from __future__ import annotations

import numpy as np

from robomodel.errors import ConfigError

__all__ = ["DynamicsBasis"]


class DynamicsBasis:
    """phi_j(q, dq, ddq) per joint of ``arm``: ``planar-Nr`` or ``anthropomorphic-3r``.

    Parameters
    ----------
    arm : the arm whose Lagrangian gives the terms; ``planar-Nr`` for any N >= 1.
    friction_velocity : v (rad/s) of the Coulomb feature tanh(dq / v).

    Attributes
    ----------
    sizes : number of functions per joint.
    """

    def __init__(self, arm: str, friction_velocity: float = 0.05) -> None:
        if not friction_velocity > 0:
            raise ConfigError(f"friction_velocity must be positive, got {friction_velocity}")
        self.arm = arm
        self.friction_velocity = float(friction_velocity)
        if arm == "anthropomorphic-3r":
            self._kind = "anthropomorphic"
            self.n_joints = 3
            self.sizes = (12, 14, 9)
        elif arm.startswith("planar-") and arm.endswith("r") and arm[7:-1].isdigit():
            n = int(arm[7:-1])
            if n < 1:
                raise ConfigError(f"a planar arm needs at least one joint, got {arm!r}")
            self._kind = "planar"
            self.n_joints = n
            self.sizes = tuple(n * (n - i) + (n - i) + 2 for i in range(n))
        else:
            raise ConfigError(
                f"no dynamics basis for {arm!r}; known: planar-Nr, anthropomorphic-3r"
            )

    def __call__(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> list[np.ndarray]:
        """The functions of each joint at one state: a list of n arrays of ``sizes[j]``."""
        q, dq, ddq = (np.asarray(v, dtype=np.float64) for v in (q, dq, ddq))
        if q.shape != (self.n_joints,) or dq.shape != q.shape or ddq.shape != q.shape:
            raise ConfigError(f"{self.arm}: q, dq, ddq must each be ({self.n_joints},)")
        friction = [
            np.array([v, np.tanh(v / self.friction_velocity)], dtype=np.float64) for v in dq
        ]
        if self._kind == "planar":
            rigid = self._planar(q, dq, ddq)
        else:
            rigid = self._anthropomorphic(q, dq, ddq)
        return [np.concatenate([r, f]) for r, f in zip(rigid, friction, strict=True)]

    def _planar(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> list[np.ndarray]:
        n = self.n_joints
        phi, dphi, ddphi = np.cumsum(q), np.cumsum(dq), np.cumsum(ddq)
        diff = phi[:, None] - phi[None, :]  # phi_a - phi_b
        term = np.cos(diff) * ddphi[None, :] + np.sin(diff) * dphi[None, :] ** 2  # (a, b)
        gravity = np.cos(phi)
        return [np.concatenate([term[i:].ravel(), gravity[i:]]) for i in range(n)]

    @staticmethod
    def _anthropomorphic(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> list[np.ndarray]:
        s2, c2 = np.sin(q[1]), np.cos(q[1])
        s3, c3 = np.sin(q[2]), np.cos(q[2])
        s23, c23 = np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
        d1, d2, d3 = dq
        a1, a2, a3 = ddq
        d11 = d1 * d1
        joint1 = np.array(
            [
                a1,
                c2 * c2 * a1,
                c23 * c23 * a1,
                c2 * c23 * a1,
                s2 * c2 * d1 * d2,
                s23 * c23 * d1 * d2,
                s23 * c23 * d1 * d3,
                s2 * c23 * d1 * d2,
                c2 * s23 * d1 * d2,
                c2 * s23 * d1 * d3,
            ]
        )
        joint2 = np.array(
            [
                a2,
                a3,
                c3 * a2,
                c3 * a3,
                s2 * c2 * d11,
                s23 * c23 * d11,
                s2 * c23 * d11,
                c2 * s23 * d11,
                s3 * d2 * d3,
                s3 * d3 * d3,
                c2,
                c23,
            ]
        )
        joint3 = np.array([a2, a3, c3 * a2, s3 * d2 * d2, s23 * c23 * d11, c2 * s23 * d11, c23])
        return [joint1, joint2, joint3]
