"""The tasks a model learns, by name: the model class of each and what it predicts.

One table for everything that chooses a model by its task (the command line's
``--task``, its help text, the docs): a new model kind is one entry here.

>>> from robomodel.models.tasks import task
>>> task("inverse-dynamics").model.__name__
'InverseDynamics'
>>> task("inverse-dynamics").residual.__name__
'ResidualInverseDynamics'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from robomodel.errors import ConfigError
from robomodel.models.base import Model, Task
from robomodel.models.forward_dynamics import ForwardDynamics
from robomodel.models.inverse_dynamics import (
    InverseDynamics,
    ResidualInverseDynamics,
    RigidBodyDynamics,
)
from robomodel.models.inverse_kinematics import InverseKinematics
from robomodel.models.kinematics import ForwardKinematics, VelocityKinematics
from robomodel.models.physics import ResidualForwardDynamics, RigidBodyForwardDynamics

__all__ = ["TASK_TABLE", "TaskEntry", "names", "task"]


@dataclass(frozen=True)
class TaskEntry:
    """One task: the models that learn it and what they predict.

    Attributes
    ----------
    name : the task's name (``--task``).
    model : the model class; built from a learner (``model(learner, ...)``), except
        :class:`InverseKinematics`, which trains its own network (``model(robot=...)``).
    rigid_body : the identified rigid body of the robot (learner ``rbd``:
        ``rigid_body(robot)``), or None where the task has none.
    residual : a learner on what the robot's URDF misses (learner ``residual:NAME``:
        ``residual(robot, learner)``), or None.
    predicts : what the outputs are, in a few words (for help text and docs).
    """

    name: Task
    model: type[Model]
    rigid_body: type[Model] | None
    residual: type[Model] | None
    predicts: str

    @property
    def inputs(self) -> tuple[str, ...]:
        """The fields of the inputs (:attr:`Model.input_fields`)."""
        return self.model.input_fields

    @property
    def outputs(self) -> tuple[str, ...]:
        """The fields of the outputs (:attr:`Model.output_fields`)."""
        return self.model.output_fields


TASK_TABLE: Mapping[Task, TaskEntry] = MappingProxyType(
    {
        "forward-dynamics": TaskEntry(
            "forward-dynamics",
            ForwardDynamics,
            RigidBodyForwardDynamics,
            ResidualForwardDynamics,
            "the next state (q, dq) from the state and the torque",
        ),
        "inverse-dynamics": TaskEntry(
            "inverse-dynamics",
            InverseDynamics,
            RigidBodyDynamics,
            ResidualInverseDynamics,
            "the joint torques from q, dq and ddq",
        ),
        "forward-kinematics": TaskEntry(
            "forward-kinematics",
            ForwardKinematics,
            None,
            None,
            "the end-effector position from q",
        ),
        "velocity-kinematics": TaskEntry(
            "velocity-kinematics",
            VelocityKinematics,
            None,
            None,
            "the end-effector linear velocity from q and dq",
        ),
        "inverse-kinematics": TaskEntry(
            "inverse-kinematics",
            InverseKinematics,
            None,
            None,
            "the joints q from an end-effector pose",
        ),
    }
)


def names() -> tuple[Task, ...]:
    """The task names, in the table's order."""
    return tuple(TASK_TABLE)


def task(name: str) -> TaskEntry:
    """The entry of task ``name``; ConfigError naming the known tasks if there is none."""
    try:
        return TASK_TABLE[name]  # type: ignore[index]
    except KeyError:
        raise ConfigError(f"unknown task {name!r}; choose from {', '.join(TASK_TABLE)}") from None
