"""A fresh model of any task from a learner's name: what ``robomodel fit`` builds.

One factory for every task of :mod:`robomodel.models.tasks`, so that the command line,
a script and the studies build the same model from the same words:

>>> from robomodel.bench.studies.factory import make_model
>>> make_model("inverse-dynamics", "ridge").task
'inverse-dynamics'
>>> type(make_model("inverse-dynamics", "residual:ridge", robot="planar-3r")).__name__
'ResidualInverseDynamics'

The learners of each task (:func:`learner_names`):

- forward dynamics: the forward-dynamics study's learners (every registered learner, the
  study's variants such as ``pcesn-sim``, ``persistence``);
- inverse dynamics, forward and velocity kinematics: every registered static regressor,
  behind input and target standardisation (as the regression study runs them);
- inverse kinematics: the IK study's networks (``simple-mlp``, ``deep-mlp``, ...);

and, for the dynamics tasks with a robot, ``rbd`` (the rigid body identified on the URDF's
regressor) and ``residual:NAME`` (NAME learning what the URDF's dynamics miss).
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from robomodel.errors import ConfigError
from robomodel.learners.pipeline import learners
from robomodel.learners.pipeline import make as make_learner
from robomodel.models.base import Model
from robomodel.models.tasks import task as task_entry
from robomodel.robots import Robot

__all__ = [
    "PHYSICS_TASKS",
    "check_learner",
    "learner_names",
    "learners",
    "make_learner",
    "make_model",
]

PHYSICS_TASKS = ("forward-dynamics", "inverse-dynamics")
"""The tasks whose models may be physics-informed (``rbd``, ``residual:NAME``)."""

# The arguments of InverseKinematics itself; its other parameters are the network's or
# TrainingConfig's.
_IK_OWN = ("encoding", "scaler")


def learner_names(task: str) -> tuple[str, ...]:
    """The learner names of ``task`` (``rbd`` and ``residual:NAME`` not included)."""
    task_entry(task)  # ConfigError on an unknown task
    if task == "forward-dynamics":
        from robomodel.bench.studies import forward_dynamics

        return forward_dynamics.learners()
    if task == "inverse-kinematics":
        from robomodel.learners.neural.ik_networks import NETWORKS

        return tuple(NETWORKS)
    return learners()


def check_learner(task: str, learner: str) -> None:
    """ConfigError unless ``learner`` is one of ``task`` (:func:`learner_names`), or ``rbd``
    or ``residual:NAME`` on a task of :data:`PHYSICS_TASKS`."""
    physics = task in PHYSICS_TASKS
    base = learner.removeprefix("residual:") if physics else learner
    if physics and learner == "rbd":
        return
    known = learner_names(task)
    if base not in known:
        extra = ", rbd or residual:NAME" if physics else ""
        raise ConfigError(f"unknown learner {learner!r}; choose from {', '.join(known)}{extra}")


def make_model(
    task: str,
    learner: str,
    *,
    robot: str | Robot | None = None,
    seed: int = 0,
    params: dict[str, Any] | None = None,
    n_joints: int | None = None,
) -> Model:
    """A fresh, unfitted model of ``task`` learned by ``learner``.

    Parameters
    ----------
    task : a task name (:func:`robomodel.models.tasks.names`).
    learner : a name of :func:`learner_names` (``rbd``, ``residual:NAME`` for dynamics).
    robot : a registry name, a URDF path or a Robot. The nominal model of ``rbd`` and
        ``residual:NAME``; the kinematics that give the targets of forward and velocity
        kinematics where the data record no pose; the robot of inverse kinematics.
    seed : the seed of the learner's random choices.
    params : the learner's hyperparameters (for inverse kinematics, the network's, the
        training's (:class:`~robomodel.models.TrainingConfig`), ``encoding`` and ``scaler``).
    n_joints : the joints of the data (forward dynamics' variants size by it; local
        learners of the other tasks place their receptive fields on the joint positions).
    """
    check_learner(task, learner)
    params = dict(params or {})
    physics = learner == "rbd" or learner.startswith("residual:")
    if physics and robot is None:
        raise ConfigError(f"{learner} needs a robot model: give a robot (these data name none)")
    if task == "forward-dynamics":
        from robomodel.bench.studies.forward_dynamics import make_model as forward_model

        return forward_model(learner, seed, params, n_joints or 7, robot)  # type: ignore[arg-type]
    if task == "inverse-kinematics":
        return _inverse_kinematics(learner, robot, seed, params)
    return _regression(task, learner, robot, seed, params, n_joints)


def _regression(
    task: str,
    learner: str,
    robot: str | Robot | None,
    seed: int,
    params: dict[str, Any],
    n_joints: int | None,
) -> Model:
    """A model of inverse dynamics or forward/velocity kinematics."""
    from robomodel.learners import registry

    entry = task_entry(task)
    if learner == "rbd":
        return entry.rigid_body(robot, **params)  # type: ignore[misc]
    base = learner.removeprefix("residual:")
    # A local learner's receptive fields see the joint positions only (registry tag
    # field_columns): every task's inputs start with q, and given q the targets are (nearly)
    # linear in the rest; its own setting, if given, wins.
    on_q = registry.get(base).tags.field_columns
    if on_q and n_joints is not None:
        params = {on_q: tuple(range(n_joints)), **params}
    estimator = make_learner(base, seed, params)
    if base != learner:
        return entry.residual(robot, estimator)  # type: ignore[misc]
    if task == "inverse-dynamics":
        return entry.model(estimator)  # type: ignore[call-arg]
    return entry.model(estimator, robot=robot)  # type: ignore[call-arg]


def _inverse_kinematics(
    network: str, robot: str | Robot | None, seed: int, params: dict[str, Any]
) -> Model:
    """A learned IK of ``robot``: the network ``network``, trained as ``params`` say."""
    from robomodel.models.inverse_kinematics import InverseKinematics, TrainingConfig

    if robot is None:
        raise ConfigError("inverse kinematics needs a robot: give a registry name or a URDF")
    if isinstance(robot, Robot):
        robot = robot.name  # a model saves its robot by name (and a URDF's text)
    training = {f.name for f in fields(TrainingConfig)}
    config = TrainingConfig(**{k: v for k, v in params.items() if k in training})
    own = {k: v for k, v in params.items() if k in _IK_OWN}
    network_params = {k: v for k, v in params.items() if k not in training and k not in _IK_OWN}
    return InverseKinematics(
        robot, network, network_params=network_params, config=config, seed=seed, **own
    )
