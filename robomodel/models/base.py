r"""The contract every trajectory model keeps, and the record of what it was fitted for.

A model learns one map of a robot's body from its trajectories and applies it sample by
sample: for each sample t of a trajectory, outputs y_t from inputs x_t,

.. math:: \hat y_t = f(x_t)

===================  ==========================  ================================
task                 inputs x_t                  outputs y_t
===================  ==========================  ================================
forward-dynamics     q_t, dq_t, tau_t            q_{t+1}, dq_{t+1} (T - 1 rows)
inverse-dynamics     q_t, dq_t, ddq_t            tau_t
forward-kinematics   q_t                         end-effector position (3)
velocity-kinematics  q_t, dq_t                   end-effector linear velocity (3)
inverse-kinematics   pose_t (position, quat.)    q_t
===================  ==========================  ================================

Every :class:`Model` offers the same members, so that a program (the command line's
``fit``, ``predict`` and ``evaluate``) can handle any kind without knowing which:

- ``fit(trajectories)`` learns from a Trajectory or an iterable of them and returns
  the model;
- ``predict(traj)`` gives the outputs for every sample of a trajectory, checked
  against the fitted-for record (below), and ``targets(traj)`` what they are scored
  against (same shape);
- ``predict_arrays(...)`` gives the same from the task's inputs as arrays, one row a
  sample, with no check of labels: the fast path a controller calls at its rate.
  ``input_arrays(traj)`` are a trajectory's inputs by name, so
  ``model.predict_arrays(**model.input_arrays(traj))`` equals ``model.predict(traj)``;
- ``inputs`` and ``outputs`` name the columns of those arrays (the CSV layout of
  :func:`robomodel.data.write_csv`: ``q_<joint>``, ``pose_x``, ...);
- ``fitted_for``: the robot, joint names and rate of the training data. ``predict``
  refuses data that do not match it with a ModelError naming both (``check_data``);
  ``predict(traj, allow_mismatch=True)`` relabels the data as the model's instead
  (``relabel``: the numbers are unchanged, only what they claim to be);
- ``save(path)``, and :func:`robomodel.load` to read it back.

The robot of the record is the trajectories' label: a registry name or the path of a
URDF. For a URDF the file's SHA-256 is kept beside it, so data labelled with another
path to the same URDF are taken as the same robot. Only a model whose map depends on
the sampling rate (forward dynamics: one step is one sample period) checks the rate.
"""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal, Self

import numpy as np

from robomodel.data import Trajectory
from robomodel.data.io import POSE_COLUMNS
from robomodel.errors import ModelError
from robomodel.robots import Robot, from_urdf_text, is_registered, resolve, urdf_digest
from robomodel.robots import load as load_robot

__all__ = [
    "RATE_TOLERANCE",
    "TASKS",
    "FittedFor",
    "Model",
    "Task",
    "as_trajectories",
    "check_data_record",
    "data_record",
    "keep_robot_record",
    "rebuild_robot",
    "robot_record",
    "sampling_rate",
]

Task = Literal[
    "forward-dynamics",
    "inverse-dynamics",
    "forward-kinematics",
    "velocity-kinematics",
    "inverse-kinematics",
]
TASKS: tuple[Task, ...] = (
    "forward-dynamics",
    "inverse-dynamics",
    "forward-kinematics",
    "velocity-kinematics",
    "inverse-kinematics",
)
"""The tasks a model learns; :data:`robomodel.models.tasks.TASK_TABLE` says what each predicts."""

# Relative difference of sampling rates beyond which data are not what a model was fitted
# on: a one-step model learns the increment over one period, so another rate is another map.
RATE_TOLERANCE = 0.01

# Columns of a layout field that is not one column per joint.
_FIXED_COLUMNS = {
    "pose": POSE_COLUMNS,
    "position": POSE_COLUMNS[:3],
    "velocity": ("velocity_x", "velocity_y", "velocity_z"),
}


def as_trajectories(trajectories: Trajectory | Iterable[Trajectory], who: str) -> list[Trajectory]:
    """``trajectories`` (one Trajectory or an iterable of them) as a list; ModelError if empty.

    ``who`` (the model's class) starts the message.
    """
    if isinstance(trajectories, Trajectory):
        return [trajectories]
    if isinstance(trajectories, np.ndarray) or not isinstance(trajectories, Iterable):
        raise ModelError(
            f"{who}.fit takes a Trajectory or an iterable of them, got "
            f"{type(trajectories).__name__}"
        )
    out = list(trajectories)
    if not out:
        raise ModelError(f"{who}.fit needs at least one trajectory")
    return out


def sampling_rate(traj: Trajectory) -> float:
    """The trajectory's rate in Hz: its stated ``rate_hz``, else 1 / median sample interval."""
    if traj.rate_hz is not None:
        return float(traj.rate_hz)
    return float(1.0 / np.median(np.diff(traj.t)))


def _where(traj: Trajectory) -> str:
    """How an error names a trajectory: its name and the file it came from."""
    where = f"trajectory {traj.name!r}" if traj.name else "the trajectory"
    return f"{where} (file {traj.source!r})" if traj.source else where


def data_record(trajs: Sequence[Trajectory], *, rate_matters: bool = True) -> dict[str, Any]:
    """What a model records at fit about its data: robot, joint names, rate (Hz).

    Returns ``{"data_robot_": str | None, "data_urdf_digest_": str | None,
    "joint_names_": tuple, "rate_hz_": float | None}``: the robot label of the data, the
    SHA-256 of the URDF file it names (None for a registry name or a label that is no
    file), the joint names and the rate. Raises ModelError if the trajectories disagree
    (other joints or robots; other rates where ``rate_matters``), since one model cannot
    be fitted for both. Where the rate does not matter, the rate the trajectories state
    is recorded if they agree on it, else None.
    """
    names = {t.joint_names for t in trajs}
    if len(names) != 1:
        raise ModelError(f"trajectories have different joint names: {sorted(names)}")
    robots = {t.robot for t in trajs}
    if len(robots) != 1:
        raise ModelError(
            f"trajectories of different robots: {sorted(robots, key=str)} (None: not named)"
        )
    robot = robots.pop()
    if rate_matters:
        rates = [sampling_rate(t) for t in trajs]
        low, high = min(rates), max(rates)
        if high - low > RATE_TOLERANCE * low:
            raise ModelError(f"trajectories have different sampling rates: {low:g} to {high:g} Hz")
        rate: float | None = rates[0]
    else:
        stated = {t.rate_hz for t in trajs}
        rate = stated.pop() if len(stated) == 1 else None
    return {
        "data_robot_": robot,
        "data_urdf_digest_": urdf_digest(robot),
        "joint_names_": names.pop(),
        "rate_hz_": rate,
    }


def _is_rate(value: object) -> bool:
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value > 0
    )


def _same_robot(fitted: str, digest: object, label: str | None) -> bool:
    """Whether data labelled ``label`` are of the robot a model was fitted on: the same label,
    or another path to a URDF of the same content."""
    if label == fitted:
        return True
    return isinstance(digest, str) and label is not None and urdf_digest(label) == digest


def check_data_record(model: object, traj: Trajectory) -> None:
    """Refuse ``traj`` with ModelError unless it is data of the kind ``model`` was fitted on.

    Compares the trajectory's robot, joint names and (where the model's ``rate_matters``)
    sampling rate with what :func:`data_record` stored at fit. Data that name no robot are
    refused by a model fitted on a named robot (say which, or relabel them); a model that
    records no robot accepts any. A model loaded from a file that predates these records
    has nothing to compare and accepts the data.
    """
    fitted_names = getattr(model, "joint_names_", None)
    if fitted_names is None:
        return
    kind = type(model).__name__
    robot = getattr(model, "data_robot_", None)
    digest = getattr(model, "data_urdf_digest_", None)
    fitted_rate = getattr(model, "rate_hz_", None)
    # A loaded model's record comes from its file: check its types before comparing.
    if not (
        isinstance(fitted_names, tuple | list)
        and all(isinstance(n, str) for n in fitted_names)
        and (robot is None or isinstance(robot, str))
        and (digest is None or isinstance(digest, str))
        and (fitted_rate is None or _is_rate(fitted_rate))
    ):
        raise ModelError(
            f"the {kind}'s record of its training data (robot, joint names, rate) is malformed: "
            "a damaged or forged model file"
        )
    if robot is not None and not _same_robot(robot, digest, traj.robot):
        got = "names no robot" if traj.robot is None else f"is of robot {traj.robot!r}"
        raise ModelError(
            f"{_where(traj)} {got}; the {kind} was fitted on {robot!r} data "
            "(expected the same robot)"
        )
    if tuple(traj.joint_names) != tuple(fitted_names):
        raise ModelError(
            f"{_where(traj)} has joints {list(traj.joint_names)}; the {kind} was fitted on "
            f"{list(fitted_names)} (expected the same joints, in the same order)"
        )
    if fitted_rate is not None and getattr(model, "rate_matters", True):
        rate = sampling_rate(traj)
        if abs(rate - fitted_rate) > RATE_TOLERANCE * fitted_rate:
            raise ModelError(
                f"{_where(traj)} is sampled at {rate:g} Hz; the {kind} was fitted at "
                f"{fitted_rate:g} Hz (expected within {RATE_TOLERANCE:.0%})"
            )


# -- the nominal robot a model holds (physics-informed models, learned IK) ------------------


def robot_record(robot: Robot) -> dict[str, Any]:
    """What a saved model keeps to rebuild ``robot`` without any file (see rebuild_robot).

    A registry robot is rebuilt by name (and its end effector, where it is not the
    registry's). A robot of a URDF file keeps the file's text and its end effector, so
    that a loaded model never opens a path named in a model file.
    """
    if is_registered(robot.name):
        if robot.end_effector == load_robot(robot.name).end_effector:
            return {}
        return {"robot_end_effector_": robot.end_effector}
    if not robot.urdf:
        return {}
    return {"robot_urdf_": robot.urdf, "robot_end_effector_": robot.end_effector}


def keep_robot_record(model: object, robot: Robot) -> None:
    """Set (or clear, on a refit) ``model``'s :func:`robot_record` of ``robot``."""
    for key in ("robot_urdf_", "robot_end_effector_"):
        if hasattr(model, key):
            delattr(model, key)
    for key, value in robot_record(robot).items():
        setattr(model, key, value)


def rebuild_robot(model: object, name: object, joints: object) -> Robot:
    """The Robot a loaded ``model`` was fitted on: from its embedded URDF, else by name.

    ``joints``: the joint order (None: the robot's own). Everything comes from a file that
    may be a stranger's: the types are checked, and a name without an embedded URDF is
    looked up in the registry only, never opened.
    """
    urdf = getattr(model, "robot_urdf_", None)
    end_effector = getattr(model, "robot_end_effector_", None)
    if not (
        isinstance(name, str)
        and (joints is None or isinstance(joints, tuple | list))
        and all(isinstance(j, str) for j in joints or ())
        and (urdf is None or isinstance(urdf, str))
        and (end_effector is None or isinstance(end_effector, str))
        and (urdf is None or end_effector is not None)
    ):
        raise ModelError(
            f"the {type(model).__name__}'s record of its robot (name, joints, URDF) is "
            "malformed: the file is damaged or not robomodel's"
        )
    order = None if joints is None else tuple(joints)
    if urdf is not None:
        return from_urdf_text(urdf, order, end_effector, name=name)
    if end_effector is not None and is_registered(name):  # a registry robot, another tool
        return resolve(name, order, end_effector)
    return load_robot(name, order)


# -- the contract -------------------------------------------------------------------------


@dataclass(frozen=True)
class FittedFor:
    """The data a model was fitted for (see :func:`data_record`).

    Attributes
    ----------
    robot : the robot label of the training data (a registry name or a URDF path), or
        None where they named none (the model then takes data of any robot).
    urdf_digest : SHA-256 of the URDF file ``robot`` names, or None.
    joint_names : the joints, in the order of the model's columns.
    rate_hz : the sampling rate (Hz), or None where it was not recorded.
    """

    robot: str | None
    urdf_digest: str | None
    joint_names: tuple[str, ...]
    rate_hz: float | None


class Model(ABC):
    """A model of one task, fitted on trajectories (see the module for the contract).

    A model kind derives from :class:`~robomodel.saving.Saveable` and from this class
    (``class MyModel(Saveable, Model)``): Saveable gives :meth:`save` and puts the class
    on the loader's registry; this abstract base is never saved itself, so it needs no
    place there.

    A kind sets :attr:`task`, the fields of its layout (:attr:`input_fields`, the names
    of ``predict_arrays``'s arguments, and :attr:`output_fields`), the attribute that
    exists once it is fitted (``_fitted_by``) and whether its map depends on the
    sampling rate (:attr:`rate_matters`); it implements :meth:`fit` (which calls
    :meth:`_record_data`), :meth:`predict_arrays`, :meth:`input_arrays` and
    :meth:`targets`. A field named ``q``, ``dq``, ``tau``, ``ddq`` (or ``next_q``,
    ``next_dq``) is one column per joint; ``pose``, ``position`` and ``velocity`` are
    the end effector's.

    It is a base class rather than a Protocol because the record, its checks and the
    layout are shared code, written once here for every kind; code that only calls a
    model may type it by what it calls (:class:`robomodel.types.InverseDynamicsLike`).
    """

    task: ClassVar[Task]
    input_fields: ClassVar[tuple[str, ...]]
    output_fields: ClassVar[tuple[str, ...]]
    rate_matters: ClassVar[bool] = False
    _fitted_by: ClassVar[str] = "learner_"

    @abstractmethod
    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None) -> None:
        """Write the model to ``path`` (.npz); :func:`robomodel.load` reads it back."""

    @abstractmethod
    def fit(self, trajectories: Trajectory | Iterable[Trajectory]) -> Self:
        """Learn from a Trajectory or an iterable of them; returns the model."""

    @abstractmethod
    def predict_arrays(self, *arrays: np.ndarray) -> np.ndarray:
        """The outputs (N, k) for inputs given as arrays (N, ...) named by :attr:`input_fields`."""

    @abstractmethod
    def input_arrays(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """The inputs of every sample of ``traj`` that :meth:`predict` uses, by field name."""

    @abstractmethod
    def targets(self, traj: Trajectory) -> np.ndarray:
        """What :meth:`predict` on ``traj`` is scored against: the true outputs, same shape."""

    # ---------------------------------------------------------------- prediction
    def predict(self, traj: Trajectory, *, allow_mismatch: bool = False) -> np.ndarray:
        """The outputs for every sample of ``traj`` (the rows of :meth:`targets`).

        ModelError if the model is not fitted, or ``traj`` is of another robot, other
        joints or (where :attr:`rate_matters`) another rate than it was fitted for;
        ``allow_mismatch`` takes ``traj`` as the model's data instead (:meth:`relabel`).
        """
        return self._predict(self._checked(traj, allow_mismatch))

    def _predict(self, traj: Trajectory) -> np.ndarray:
        """The outputs for a checked trajectory."""
        return self.predict_arrays(**self.input_arrays(traj))

    def _checked(self, traj: Trajectory, allow_mismatch: bool) -> Trajectory:
        if not isinstance(traj, Trajectory):
            raise ModelError(
                f"{type(self).__name__}.predict takes a Trajectory, got {type(traj).__name__}; "
                f"predict_arrays({', '.join(self.input_fields)}) takes arrays"
            )
        self._require_fitted()
        if allow_mismatch:
            traj = self.relabel(traj)
        self.check_data(traj)
        return traj

    def _require_fitted(self) -> None:
        if not hasattr(self, self._fitted_by):
            raise ModelError(f"{type(self).__name__} is not fitted; call fit(trajectories) first")

    def _rows(self, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per-joint inputs of :meth:`predict_arrays` as (N, n) arrays, their width checked."""
        n = self.n_joints_
        rows = tuple(np.atleast_2d(a) for a in arrays)
        for name, a in zip(self.input_fields, rows, strict=True):
            if a.shape[-1] != n:
                raise ModelError(
                    f"the {type(self).__name__} was fitted on {n} joints, got {a.shape[-1]} "
                    f"columns of {name}"
                )
        return rows

    # --------------------------------------------------------------- the record
    def _record_data(self, trajs: Sequence[Trajectory]) -> None:
        """Remember the robot, joints and rate of the training data (see data_record)."""
        for name, value in data_record(trajs, rate_matters=self.rate_matters).items():
            setattr(self, name, value)

    @property
    def fitted_for(self) -> FittedFor:
        """The robot, joint names and rate of the data the model was fitted on."""
        self._require_fitted()
        return FittedFor(
            getattr(self, "data_robot_", None),
            getattr(self, "data_urdf_digest_", None),
            self._layout_joints(),
            getattr(self, "rate_hz_", None),
        )

    def check_data(self, traj: Trajectory) -> None:
        """Raise ModelError unless ``traj`` has the joint count, robot, joint names and (where
        the rate matters) rate this model was fitted on: a model of one arm predicts nothing
        else."""
        n = getattr(self, "n_joints_", None)
        if n is not None and traj.n_joints != n:
            raise ModelError(
                f"{_where(traj)} has {traj.n_joints} joints, the model was fitted on {n}"
            )
        check_data_record(self, traj)

    def relabel(self, traj: Trajectory) -> Trajectory:
        """``traj`` labelled with the robot, joint names and rate this model was fitted on.

        The deliberate override of :meth:`check_data` (``robomodel predict
        --allow-mismatch``): the numbers are unchanged, only what they claim to be.
        The joint count must still match.
        """
        if not hasattr(self, "joint_names_") or traj.n_joints != len(self.joint_names_):
            return traj  # nothing recorded, or a count no label fixes: check_data says so
        rate = getattr(self, "rate_hz_", None)
        # The rate only where the map depends on it: elsewhere it sets how ddq or a velocity
        # is estimated from the data, which a label must not change.
        keep_rate = rate is None or not self.rate_matters
        return replace(
            traj,
            robot=getattr(self, "data_robot_", None),
            joint_names=tuple(self.joint_names_),
            rate_hz=traj.rate_hz if keep_rate else rate,
        )

    # --------------------------------------------------------------- the layout
    def _layout_joints(self) -> tuple[str, ...]:
        """The joints of the per-joint columns: recorded at fit (``joint_names_``), else
        Trajectory's default names for a model from a file that predates the record."""
        names = getattr(self, "joint_names_", None)
        if names is not None:
            return tuple(names)
        self._require_fitted()
        return tuple(f"joint_{i}" for i in range(self.n_joints_))

    def _columns(self, fields: tuple[str, ...]) -> tuple[str, ...]:
        joints = self._layout_joints()
        columns: list[str] = []
        for name in fields:
            columns.extend(_FIXED_COLUMNS.get(name) or (f"{name}_{j}" for j in joints))
        return tuple(columns)

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the input columns, in the order of :meth:`predict_arrays`'s arrays."""
        return self._columns(self.input_fields)

    @property
    def outputs(self) -> tuple[str, ...]:
        """Names of the output columns of :meth:`predict` and :meth:`predict_arrays`."""
        return self._columns(self.output_fields)
