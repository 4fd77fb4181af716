"""Inverse kinematics of many poses at once: damped least squares with limits and restarts.

Every pose runs the Levenberg-Marquardt iteration of
:func:`robomodel.ik.levenberg_marquardt` side by side, as array operations
(:class:`~robomodel.robots.batch.BatchKinematics`), with its own damping:

    dq = (J^T J + lambda I)^-1 J^T e,   q <- clip(q + dq) if |e| drops, else lambda *= 10

(joints at a limit that dq pushes outward are held: their columns of J are dropped
and dq solved again, an active-set projection).

Poses still unsolved after ``max_iterations`` start again from seeded random
configurations (half of them near the pose's seed, when one is given),
``parallel`` candidates per pose at once (the first that meets
the tolerance wins, else the one nearest to it), until ``restarts`` random starts
per pose are spent. Starting candidates side by side rather than one after the
other keeps the number of (fixed-cost) vectorised iterations small when only a
few poses are left. Seeds (a learned network's guess, for the hybrid solver)
come in as ``seeds``; without them every pose starts at the middle of the
joint limits.

Cost: the arithmetic is a few microseconds a pose and iteration; each
iteration also has a fixed cost of some tens of numpy calls, which is why
solving thousands of poses at once is much faster per pose than one by one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from robomodel.errors import ConfigError
from robomodel.robots import Robot
from robomodel.robots.batch import BatchKinematics

__all__ = ["BatchIKResult", "solve_batch"]


@dataclass(frozen=True)
class BatchIKResult:
    """q (N, n); success (N,); position (m) and orientation (rad) errors (N,); restarts used."""

    q: np.ndarray
    success: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    restarts: np.ndarray


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) of rotation matrices (N, 3, 3): theta * axis, theta in [0, pi].

    With v = vee(R - R^T) / 2 = sin(theta) axis and cos(theta) = (tr R - 1) / 2,
    theta = atan2(|v|, cos theta) is accurate at both ends, and log R = theta v / |v|
    (-> v as theta -> 0). Within 1e-3 of pi, |v| carries no axis: those rows go to scipy.
    """
    v = 0.5 * np.stack(
        [R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1
    )
    sin = np.sqrt(np.einsum("ij,ij->i", v, v))
    cos = 0.5 * (R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0)
    theta = np.arctan2(sin, cos)
    factor = np.where(sin > 1e-12, theta / np.maximum(sin, 1e-300), 1.0)
    out = factor[:, None] * v
    far = theta > np.pi - 1e-3
    if far.any():
        out[far] = Rotation.from_matrix(R[far]).as_rotvec()
    return out


def _errors(kin: BatchKinematics, q, positions, rotations) -> tuple[np.ndarray, np.ndarray]:
    J, p, R = kin.jacobian(q)
    rotvec = rotation_log(rotations @ np.swapaxes(R, 1, 2))
    return np.hstack([positions - p, rotvec]), J


def _levenberg_marquardt(
    kin: BatchKinematics,
    q: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    tolerance: float,
    max_iterations: int,
    damping: float,
    groups: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Run the damped iteration on every row; returns the joints and the final errors (M, 6).

    ``groups`` (M,): candidates of one pose share a label, and all of them stop
    as soon as one meets the tolerance.
    """
    q = q.copy()
    e, J = _errors(kin, q, positions, rotations)
    cost = np.einsum("ij,ij->i", e, e)
    lam = np.full(len(q), damping)
    eye = np.eye(q.shape[1])
    active = np.ones(len(q), dtype=bool)
    tol2 = tolerance**2
    for _ in range(max_iterations):
        ok = (np.einsum("ij,ij->i", e[:, :3], e[:, :3]) <= tol2) & (
            np.einsum("ij,ij->i", e[:, 3:], e[:, 3:]) <= tol2
        )
        active &= ~ok
        if groups is not None and ok.any():
            solved = np.zeros(groups.max() + 1, dtype=bool)
            solved[groups[ok]] = True
            active &= ~solved[groups]
        a = np.flatnonzero(active)
        if a.size == 0:
            break
        Ja, qa, ea = J[a], q[a], e[a][..., None]
        JT = np.swapaxes(Ja, 1, 2)
        A = JT @ Ja + lam[a, None, None] * eye
        step = np.linalg.solve(A, JT @ ea)[..., 0]
        # A joint at a limit that the step pushes outward is held there (its column
        # dropped), and the step solved again, so the other joints move instead of the
        # clipped step stalling the iteration.
        blocked = ((qa <= bounds[0]) & (step < 0)) | ((qa >= bounds[1]) & (step > 0))
        again = np.flatnonzero(blocked.any(axis=1))
        if again.size:
            Jb = Ja[again] * ~blocked[again, None, :]
            JbT = np.swapaxes(Jb, 1, 2)
            Ab = JbT @ Jb + lam[a[again], None, None] * eye
            step[again] = np.linalg.solve(Ab, JbT @ ea[again])[..., 0]
        trial = np.clip(qa + step, *bounds)
        te, tJ = _errors(kin, trial, positions[a], rotations[a])
        tcost = np.einsum("ij,ij->i", te, te)
        better = tcost < cost[a]
        keep = a[better]
        q[keep], e[keep], J[keep], cost[keep] = trial[better], te[better], tJ[better], tcost[better]
        lam[keep] = np.maximum(lam[keep] / 10, 1e-9)
        worse = a[~better]
        lam[worse] = lam[worse] * 10
        active[worse[lam[worse] > 1e9]] = False  # stuck in a local minimum: restart
    return q, e


def _score(e: np.ndarray, tolerance: float) -> np.ndarray:
    """0 where both errors meet the tolerance, else the larger excess, in tolerances."""
    pos = np.linalg.norm(e[:, :3], axis=1)
    rot = np.linalg.norm(e[:, 3:], axis=1)
    return np.maximum(np.maximum(pos, rot) / tolerance - 1.0, 0.0)


def solve_batch(
    robot: Robot,
    positions: np.ndarray,
    rotations: np.ndarray,
    seeds: np.ndarray | None = None,
    *,
    tolerance: float = 1e-5,
    max_iterations: int = 60,
    restarts: int = 64,
    parallel: int = 8,
    damping: float = 1e-3,
    spread: float = 0.3,
    seed: int = 0,
) -> BatchIKResult:
    """Solve every pose (positions (N, 3), rotations (N, 3, 3)) to ``tolerance`` (m and rad).

    ``restarts``: random starts at most per unsolved pose, ``parallel`` of them
    at a time; with ``seeds``, half of them are the seed plus Gaussian noise of
    ``spread`` half-ranges of each joint (0: all uniform); ``seed`` seeds them.
    The result's ``restarts`` counts the random starts each pose used (0: solved
    from its seed).
    """
    positions = np.asarray(positions, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    N, n = len(positions), robot.n_joints
    if positions.shape != (N, 3) or rotations.shape != (N, 3, 3):
        raise ConfigError("solve_batch: positions (N, 3) and rotations (N, 3, 3)")
    if restarts < 0 or parallel < 1 or max_iterations < 1:
        raise ConfigError("solve_batch: restarts >= 0, parallel >= 1 and max_iterations >= 1")
    limits = robot.limits
    lower = np.where(np.isfinite(limits.lower), limits.lower, -np.pi)
    upper = np.where(np.isfinite(limits.upper), limits.upper, np.pi)
    kin = BatchKinematics(robot)
    rng = np.random.default_rng(seed)
    q = (
        np.broadcast_to((lower + upper) / 2, (N, n)).copy()
        if seeds is None
        else np.clip(np.asarray(seeds, dtype=np.float64), lower, upper)
    )
    if q.shape != (N, n):
        raise ConfigError(f"solve_batch: seeds must be ({N}, {n})")
    q0 = q.copy()
    options = ((lower, upper), tolerance, max_iterations, damping)
    q, e = _levenberg_marquardt(kin, q, positions, rotations, *options)
    score = _score(e, tolerance)
    used = np.zeros(N, dtype=int)
    while True:
        idx = np.flatnonzero((score > 0) & (used < restarts))
        if idx.size == 0:
            break
        k = min(parallel, restarts - int(used[idx].min()))
        rows = np.repeat(idx, k)
        start = rng.uniform(lower, upper, size=(rows.size, n))
        if seeds is not None and spread > 0:
            # Half the candidates near the seed (a learned guess is on the right branch more
            # often than a random start), half uniform within the limits.
            near = np.arange(rows.size) % 2 == 0
            noise = rng.normal(scale=spread, size=(int(near.sum()), n)) * (upper - lower) / 2
            start[near] = np.clip(q0[rows[near]] + noise, lower, upper)
        cq, ce = _levenberg_marquardt(
            kin,
            start,
            positions[rows],
            rotations[rows],
            *options,
            np.repeat(np.arange(idx.size), k),
        )
        cscore = _score(ce, tolerance).reshape(idx.size, k)
        best = np.argmin(cscore, axis=1)  # the first success, else the nearest miss
        pick = np.arange(idx.size) * k + best
        solved = cscore[np.arange(idx.size), best] == 0
        # A pose solved by candidate b has used b + 1 starts; otherwise all k.
        used[idx] += np.where(solved, best + 1, k)
        better = cscore[np.arange(idx.size), best] < score[idx]
        upd = idx[better]
        q[upd], e[upd], score[upd] = (
            cq[pick[better]],
            ce[pick[better]],
            cscore[better, best[better]],
        )
    pos_err, rot_err = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
    return BatchIKResult(
        q=q,
        success=(pos_err <= tolerance) & (rot_err <= tolerance),
        position_error=pos_err,
        orientation_error=rot_err,
        restarts=used,
    )
