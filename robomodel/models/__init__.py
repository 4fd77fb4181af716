"""What is learned: models that wrap a learner and know the robot's state layout.

Every model keeps one contract (:class:`~robomodel.models.base.Model`); the task table
(:mod:`robomodel.models.tasks`) names the model of each task.
"""

from robomodel.models.base import TASKS, FittedFor, Model, Task
from robomodel.models.forward_dynamics import (
    ForwardDynamics,
    Persistence,
    is_sequence_learner,
    split_state,
)
from robomodel.models.inverse_dynamics import (
    InverseDynamics,
    ResidualInverseDynamics,
    RigidBodyDynamics,
)
from robomodel.models.inverse_kinematics import InverseKinematics, TrainingConfig
from robomodel.models.kinematics import ForwardKinematics, VelocityKinematics
from robomodel.models.physics import ResidualForwardDynamics, RigidBodyForwardDynamics
from robomodel.models.tasks import TASK_TABLE, TaskEntry, task

__all__ = [
    "TASKS",
    "TASK_TABLE",
    "FittedFor",
    "ForwardDynamics",
    "ForwardKinematics",
    "InverseDynamics",
    "InverseKinematics",
    "Model",
    "Persistence",
    "ResidualForwardDynamics",
    "ResidualInverseDynamics",
    "RigidBodyDynamics",
    "RigidBodyForwardDynamics",
    "Task",
    "TaskEntry",
    "TrainingConfig",
    "VelocityKinematics",
    "is_sequence_learner",
    "split_state",
    "task",
]
