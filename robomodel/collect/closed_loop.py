"""A learned inverse-dynamics model scored by the control it gives, not only offline.

An offline nMSE says how well a model predicts the torques of logged motions; a
controller asks it about the states its own errors lead to. :func:`tracking` runs
computed-torque control through the model,

    tau = f_hat(q, dq, ddq_d + Kp (q_d - q) + Kd (dq_d - dq)),   Kp = w^2, Kd = 2 w,

on the simulated plant of the robot (its rigid body, the viscous and Coulomb friction and
the sensor noise of :class:`~robomodel.collect.PlantOptions`, as ``robomodel data generate``
records), along random sums of sinusoids (the family of ``data generate sines``, from a
seed of its own), beside two references on the same motions: plain PD with the gains of
``data generate`` (no model) and computed torque through the URDF's rigid body alone
(the model a user has without learning).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robomodel.collect.record import record
from robomodel.collect.tasks import SINES_BANDWIDTH_HZ, PlantOptions, reference_sines
from robomodel.control import PD, ComputedTorque
from robomodel.control.learned_computed_torque import LearnedComputedTorque
from robomodel.errors import RobomodelError
from robomodel.robots import Robot
from robomodel.types import InverseDynamicsLike

__all__ = ["CONTROLLERS", "TrackingScore", "tracking"]

CONTROLLERS = ("learned", "urdf", "pd")
"""Computed torque through the model, through the URDF's rigid body, and plain PD."""


@dataclass(frozen=True)
class TrackingScore:
    """How one controller tracked the references.

    Attributes
    ----------
    controller : a name of :data:`CONTROLLERS`.
    joint_rms_rad : RMS joint error over every joint and sample (rad).
    end_effector_rms_m : RMS distance of the end effector from where the reference puts
        it (m), through the robot's forward kinematics.
    torque_max_nm : the largest torque commanded (N m).
    failed : why the controller stopped (a non-finite torque, say), or None; its errors
        are then inf.
    """

    controller: str
    joint_rms_rad: float
    end_effector_rms_m: float
    torque_max_nm: float
    failed: str | None = None


def tracking(
    model: InverseDynamicsLike,
    robot: Robot,
    *,
    references: int = 3,
    duration: float = 5.0,
    seed: int = 0,
    bandwidth_hz: float = 5.0,
    plant: PlantOptions | None = None,
    rate_hz: float = 100.0,
    controllers: Sequence[str] = CONTROLLERS,
) -> list[TrackingScore]:
    """Track ``references`` random sinusoids for ``duration`` s each with each controller.

    ``robot`` is the plant's rigid body, its joints in the model's order; the controllers
    run at the plant's rate (1 kHz) and the errors are sampled at ``rate_hz``. Every
    controller tracks the same references on plants with the same noise (``seed``).
    """
    plant = plant or PlantOptions()
    made = {
        "learned": lambda: LearnedComputedTorque(model, robot.n_joints, bandwidth_hz),
        "urdf": lambda: ComputedTorque(robot, bandwidth_hz),
        "pd": lambda: _plain_pd(robot),
    }
    out = []
    for name in controllers:
        rng = np.random.default_rng(seed)
        errors, distances, peak, failed = [], [], 0.0, None
        for _ in range(references):
            reference = reference_sines(robot, rng)
            try:
                traj = record(plant.plant(robot, rng), made[name](), reference, duration, rate_hz)
            except RobomodelError as error:
                failed = str(error)
                break
            wanted = np.array([reference(t).q for t in traj.t])
            errors.append(traj.q - wanted)
            distances.append(np.linalg.norm(traj.pose[:, :3] - robot.position(wanted), axis=1))
            peak = max(peak, float(np.max(np.abs(traj.tau))))
        if failed is None and not all(np.isfinite(e).all() for e in errors):
            failed = "the state diverged"
        if failed is not None:
            out.append(TrackingScore(name, np.inf, np.inf, peak, failed))
            continue
        out.append(
            TrackingScore(
                name,
                float(np.sqrt(np.mean(np.concatenate(errors) ** 2))),
                float(np.sqrt(np.mean(np.concatenate(distances) ** 2))),
                peak,
            )
        )
    return out


def _plain_pd(robot: Robot) -> PD:
    """PD with the gains ``data generate`` tracks with, without its gravity compensation:
    the controller of a robot with no model at all."""
    tuned = PD.tuned(robot, SINES_BANDWIDTH_HZ)
    return PD(tuned.kp, tuned.kd, n_joints=robot.n_joints)
