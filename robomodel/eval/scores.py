"""The score of a fitted model on a test trajectory, by its task (``robomodel evaluate``).

Every model is scored against its own targets (:meth:`Model.targets`) by the nMSE of each
output column, 1 being the error of predicting the test mean,

    nMSE_k = mean_t (y_tk - y_hat_tk)^2 / var_t(y_tk),

and by the measure of its task in the task's units:

==================== ==========================================================
forward dynamics     one-step and rollout nMSE of positions and velocities
inverse dynamics     RMS torque error (N m)
forward kinematics   end-effector position error (m): mean and largest
velocity kinematics  RMS end-effector velocity error (m/s)
inverse kinematics   position (m) and orientation (rad) error of FK(q_hat), and
                     the success rate at 1 mm and 0.01 rad
==================== ==========================================================

A column whose truth is constant (a locked joint) has no nMSE: it is NaN here and left
out of the mean ``nmse``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robomodel.data import Trajectory
from robomodel.eval.metrics import nmse_where_defined, position_error
from robomodel.models.base import Model

__all__ = ["IK_SUCCESS", "Score", "mean_metrics", "score"]

IK_SUCCESS = (1e-3, 0.01)
"""An IK solution succeeds within 1 mm and 0.01 rad of the target pose."""


@dataclass(frozen=True)
class Score:
    """A model's score on one trajectory.

    Attributes
    ----------
    samples : the rows scored.
    metrics : the task's measures by name (see the module); NaN where undefined, inf
        where a prediction diverged.
    nmse : the nMSE of each output column (:attr:`Model.outputs`), NaN where undefined.
    """

    samples: int
    metrics: dict[str, float]
    nmse: dict[str, float]


def _nmse(truth: np.ndarray, pred: np.ndarray) -> tuple[np.ndarray, float]:
    err, defined = nmse_where_defined(truth, pred)
    return err, float(np.mean(err[defined])) if defined.any() else float("nan")


def score(model: Model, traj: Trajectory, *, allow_mismatch: bool = False) -> Score:
    """The score of ``model`` on ``traj`` (checked against the model's record, as predict)."""
    pred = np.asarray(model.predict(traj, allow_mismatch=allow_mismatch), dtype=np.float64)
    truth = np.asarray(model.targets(traj), dtype=np.float64)
    err, mean = _nmse(truth, pred)
    metrics: dict[str, float] = {"nmse": mean}
    metrics.update(_task_metrics(model, traj, truth, pred, allow_mismatch))
    return Score(len(truth), metrics, dict(zip(model.outputs, map(float, err), strict=True)))


def _task_metrics(
    model: Model, traj: Trajectory, truth: np.ndarray, pred: np.ndarray, allow_mismatch: bool
) -> dict[str, float]:
    task = model.task
    if task == "forward-dynamics":
        n = traj.n_joints
        out = {}
        rollout = np.asarray(model.rollout(model.relabel(traj) if allow_mismatch else traj))  # type: ignore[attr-defined]
        for label, values in (("one_step", pred), ("rollout", rollout)):
            for part, cols in (("position", slice(0, n)), ("velocity", slice(n, 2 * n))):
                out[f"{label}_nmse_{part}"] = _nmse(truth[:, cols], values[:, cols])[1]
        return out
    if task == "inverse-dynamics":
        return {"torque_rms_nm": float(np.sqrt(np.mean((truth - pred) ** 2)))}
    if task == "forward-kinematics":
        distance = position_error(truth, pred)
        return {
            "position_error_m_mean": float(distance.mean()),
            "position_error_m_max": float(distance.max()),
        }
    if task == "velocity-kinematics":
        return {"velocity_rms_m_s": float(np.sqrt(np.mean(np.sum((truth - pred) ** 2, axis=1))))}
    pose = model.input_arrays(traj)["pose"]
    distance, angle = model.pose_errors(pred, pose)  # type: ignore[attr-defined]
    ok = (distance <= IK_SUCCESS[0]) & (angle <= IK_SUCCESS[1])
    return {
        "position_error_m_mean": float(distance.mean()),
        "position_error_m_median": float(np.median(distance)),
        "orientation_error_rad_mean": float(angle.mean()),
        "success_rate": float(ok.mean()),
    }


def mean_metrics(scores: Sequence[Score]) -> dict[str, Any]:
    """Each measure averaged over the trajectories, weighted by their samples (NaN left out)."""
    out: dict[str, Any] = {}
    for name in scores[0].metrics if scores else ():
        values = np.array([s.metrics[name] for s in scores])
        weights = np.array([s.samples for s in scores], dtype=np.float64)
        keep = ~np.isnan(values)
        if not keep.any():
            out[name] = float("nan")
        elif np.isinf(values[keep]).any():
            out[name] = float("inf")
        else:
            out[name] = float(np.average(values[keep], weights=weights[keep]))
    return out
