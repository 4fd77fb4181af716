"""Resolved-motion-rate control with learned kinematics and dynamics, and redundancy.

The study (Sigaud, Salaün and Padois 2011, "On-line regression algorithms for learning
mechanical models of robots: a survey"; Stulp and Sigaud's regression tutorial): learn the
Jacobian (velocity kinematics, local linear models of XCSF or LWPR) and the inverse dynamics
of an arm from motor babbling, then reach operational goals by RMRC with them, and hold a
second task in the null space of the first.

Protocol (every number seeded):

1. **Training data**: :func:`robomodel.collect.babbling` on the arm (seed ``seed``): random
   joint goals in the central ``span`` of the limits, tracked by computed torque on a Plant
   with viscous and Coulomb friction and sensor noise. The last trajectory is held out to
   measure the models' accuracy. The learners never see a test goal.
2. **Models**: velocity kinematics on [q, dq] (``xcsf``: conditions on q, linear models on
   dq; ``lwpr``); one or more inverse-dynamics models on [q, dq, ddq] (``dynamics``):

   - a learner of the regression bench fitted on babbling and then frozen (``mlp``, ``lwpr``,
     ``issgpr``, ...; those that do not standardise their own columns behind
     :class:`~robomodel.learners.Standardised`);
   - ``rbd``: the rigid-body parameters and friction identified by least squares from babbling
     (:class:`~robomodel.models.RigidBodyDynamics`), with a *wrong* prior: every link's mass,
     centre of mass and inertia scaled by a seeded factor in [1 - ``prior_error``,
     1 + ``prior_error``], as a CAD model is wrong;
   - ``residual:NAME``: that wrong nominal model plus NAME on its error;
   - ``NAME+online``: NAME fitted on babbling, then refined online
     (:class:`~robomodel.control.rmrc.OnlineInverseDynamics`, 100 Hz updates) during
     ``practice`` reaching trials to practice goals (seed ``seed + 2``, never a test goal),
     and frozen for the test trials: learning where the controller acts.

   And forward kinematics q -> x (LWPR) for the fully learned variant.
3. **Test goals** (seed ``seed + 1``), in one or more goal sets: ``near``, hand positions of
   configurations drawn around the home posture, 5-25 cm (planar) or 2-8 cm (iCub) from the
   home hand; ``far``, configurations drawn anywhere in the babbling span (so the learned
   Jacobian has data there), 30-80 cm (planar) or 8-15 cm (iCub) away, which includes
   near-stretched, near-singular postures. Each goal is one trial of
   :class:`~robomodel.envs.ReachingEnv` from the home posture. The reference
   (``reference``) is by default a straight minimum-jerk path of the hand from the home hand
   position to the goal in ``movement_time`` s (1.5 s), its velocity fed forward
   (:class:`~robomodel.control.rmrc.MinimumJerkReference`), then the goal held to the end of
   the trial; ``step`` gives the goal at once (the attractor ``nu = Kp (x_goal - x)``, which
   asks for the attractor's top speed and large accelerations at the start).
4. **Controllers**: ``true`` (true J and inverse dynamics: the upper bound), ``constant-J``
   (the true Jacobian of the home posture, frozen: the trivial baseline), ``learned-J``
   (learned J, true dynamics), ``learned`` (learned J and each learned inverse dynamics, named
   ``learned:DYN``; the hand position measured, as a tracker gives it) and ``learned-fk``
   (also the learned forward kinematics in the loop, with the first frozen dynamics model).
   Every controller clips its torque at the motors' limits with conditional-integration
   anti-wind-up. With ``broyden`` (the default) every learned Jacobian is corrected online
   within each trial by Broyden's secant update from the measured hand motion
   (:class:`~robomodel.control.rmrc.BroydenKinematics`: alpha 0.5 every 10 ms, steps above
   2 mrad), reset at the start of every trial.
5. **Redundancy** (arms with more joints than task axes; goals of the first goal set): the
   ``true`` and every ``learned:DYN`` controller with no secondary task, a compatible one
   (``planar-3r``: the hand orientation of the configuration the goal came from; other arms:
   the joint with the largest null-space motion there, held at that configuration's value) and
   an incompatible one (a full posture, all joints to another random configuration: the null
   space cannot reach it).

On the benchmark engine (:mod:`robomodel.bench.engine`), a cell is one controller's trials
of one experiment (``reaching/NAME``, ``redundancy/NAME``, ``practice/NAME``) or the models'
accuracy (``models``): a controller is built once and reset for each of its trials, and every
trial is seeded on its own, so the cells give the same records in any order, in any process.
The cells that need the learned models form one group, which fits them once (and lets the
online models practise before any test trial); the true and constant-J controllers' cells run
alone. A rerun on the same folder runs only the cells it lacks.

Records: arm, controller, experiment (``reaching`` | ``redundancy`` | ``practice`` |
``models`` | ``timing``), goal_set, goal, task (``none`` | ``compatible`` | ``incompatible``),
metric, value. Metrics: ``final_error_m`` (hand to goal at the end of the trial),
``reached_1cm``, ``time_to_1cm_s``, ``secondary_error`` (rad), ``step_time_us_median`` /
``_p95`` (per controller), model accuracies on held-out babbling (``jacobian_relative_error``,
``id_nmse`` per dynamics model, before and after practice, ``fk_error_m``).
"""

from __future__ import annotations

import hashlib
import itertools
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from robomodel.bench.engine import CellOutput, run
from robomodel.bench.report import fmt, pyplot, save_figure, values, write_markdown
from robomodel.bench.specs import (
    SEED,
    array,
    boolean,
    check,
    integer,
    number,
    record,
    settings_from_dict,
    string,
)
from robomodel.collect import babbling
from robomodel.control import registry as controller_registry
from robomodel.control.rmrc import (
    RMRC,
    BroydenKinematics,
    JointTask,
    LearnedKinematics,
    MinimumJerkReference,
    OnlineInverseDynamics,
    OperationalReference,
    RobotKinematics,
    null_space_projector,
)
from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError, ModelError
from robomodel.learners import registry
from robomodel.models import (
    ForwardKinematics,
    InverseDynamics,
    ResidualInverseDynamics,
    RigidBodyDynamics,
    VelocityKinematics,
)
from robomodel.robots import Robot, is_registered, require_dynamics, resolve, urdf_digest

__all__ = [
    "ARMS",
    "ARM_CONSTANTS",
    "CONTROLLERS",
    "GOAL_SETS",
    "REFERENCES",
    "ArmConstants",
    "Cell",
    "RMRCSettings",
    "RMRCStudy",
    "jacobian_learner",
    "perturbed_robot",
    "run_rmrc_bench",
    "run_trial",
]


@dataclass(frozen=True)
class ArmConstants:
    """What the study needs to know of an arm: the babbling span (fraction of each joint's
    range), the spread (rad) of near goals' configurations about the home posture, and
    the distances (m) of near and far goals from the home hand."""

    span: float
    goal_spread: float
    near: tuple[float, float]
    far: tuple[float, float]

    @classmethod
    def derived(cls, robot: Robot, home: np.ndarray) -> ArmConstants:
        """The constants of an arm without its own, from its reach R at ``home``::

            R = sum_i |p_i+1(home) - p_i(home)|  (joint origins p_1..p_n, then the hand)
            near = (0.05 R, 0.25 R), far = (0.3 R, 0.8 R)

        (the planar arms' distances, whose R is 1-1.2 m), span 0.8 and spread 0.4 rad (the
        spatial arms').
        """
        points = [robot.position(home, frame=j) for j in robot.joint_names]
        points.append(robot.position(home))
        reach = float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))
        return cls(0.8, 0.4, (0.05 * reach, 0.25 * reach), (0.3 * reach, 0.8 * reach))


# The study's own constants per arm; any other robot (a registry name or a URDF path) gets
# ArmConstants.derived.
_PLANAR = ArmConstants(0.5, 0.6, (0.05, 0.25), (0.3, 0.8))
_SPATIAL = ArmConstants(0.8, 0.4, (0.02, 0.08), (0.08, 0.15))
ARM_CONSTANTS: dict[str, ArmConstants] = {
    "planar-2r": _PLANAR,
    "planar-3r": _PLANAR,
    "anthropomorphic-3r": _SPATIAL,
    "icub-left-arm": _SPATIAL,
}
# The arms with the study's own constants (every robot can run the study).
ARMS = tuple(ARM_CONSTANTS)
# The home posture of an arm without one (envs.reaching.HOME_POSTURES): the most manipulable
# of this many configurations drawn (seeded) in the central babbling span of its limits.
HOME_CANDIDATES = 256
# The study's controllers: those of the controller registry that name it.
CONTROLLERS = controller_registry.names(study="rmrc")
GOAL_SETS = ("near", "far")
REFERENCES = ("minimum-jerk", "step")
# The study's settings of registry learners, over the registry's defaults (every other
# learner runs at its registry defaults). Jacobian learners on [q, dq], per number of joints:
# XCSF's conditions on q and linear models on dq (a classifier's slopes are J(q) in its
# field), at the learner's own delta_rls (1000); LWPR with three passes.
JACOBIAN_SETTINGS: dict[str, Callable[[int], dict[str, Any]]] = {
    "xcsf": lambda n: {
        "epsilon0": 0.01,
        "cover_width_range": (0.5, 1.5),
        "delta_rls": 1000.0,
        "condition_columns": list(range(n)),
        "prediction_columns": list(range(n, 2 * n)),
    },
    "lwpr": lambda n: {"n_passes": 3},
}
# Inverse-dynamics learners (frozen or +online); those whose registry tags do not say
# self_scaling get the shared Standardised wrapper.
DYNAMICS_SETTINGS: dict[str, dict[str, Any]] = {"lwpr": {"n_passes": 2}}
# Forward kinematics q -> x of the learned-fk variant.
FK_SETTINGS: dict[str, Any] = {"init_D": 10.0, "n_passes": 3}
Progress = Callable[[int, int], None]
# The arguments of RMRCSettings, their types and ranges (dynamics model names by name).
SCHEMA = record(
    {
        "arm": string(),
        "joints": array(string(), nullable=True),
        "end_effector": {"type": ["string", "null"]},
        "seed": SEED,
        "controllers": array(string(CONTROLLERS)),
        "jacobian": string(),
        "dynamics": array(string()),
        "n_goals": integer(1),
        "n_redundancy_goals": integer(0),
        "trajectories": integer(2),
        "trajectory_duration": number(exclusive_minimum=0),
        "rate_hz": number(exclusive_minimum=0),
        "duration": number(exclusive_minimum=0),
        "goal_sets": array(string(GOAL_SETS)),
        "practice": integer(0),
        "prior_error": number(0, exclusive_maximum=1),
        "reference": string(REFERENCES),
        "movement_time": number(exclusive_minimum=0),
        "broyden": boolean(),
    }
)


def _parse_dynamics(spec: str) -> tuple[str, bool]:
    """(model name, online) of ``NAME`` or ``NAME+online``; ConfigError if unknown."""
    name, online = (spec[: -len("+online")], True) if spec.endswith("+online") else (spec, False)
    base = name.split(":", 1)[1] if name.startswith("residual:") else name
    if name != "rbd" and base not in dynamics_learners():
        raise ConfigError(
            f"unknown dynamics model {spec!r}; choose rbd, a learner "
            f"({', '.join(dynamics_learners())}) or residual:LEARNER, optionally with +online"
        )
    if online and name == "rbd":
        raise ConfigError("rbd is identified in batch; +online needs a learner with partial_fit")
    if online and not registry.get(base).tags.online:
        raise ConfigError(
            f"{spec}: +online needs a learner with partial_fit; choose from "
            f"{', '.join(registry.names(online=True, sequence=False))}"
        )
    return name, online


def dynamics_learners() -> tuple[str, ...]:
    """The inverse-dynamics learners: every registered static regressor."""
    return registry.names(sequence=False)


def jacobian_learners() -> tuple[str, ...]:
    """The velocity-kinematics learners: every registered static regressor (the Jacobian is
    read from XCSF's population, else by differences of the learned velocity in dq)."""
    return registry.names(sequence=False)


class RMRCSettings:
    """Every setting of the study, with its default; ``to_dict`` goes into results.json."""

    def __init__(
        self,
        arm: str = "planar-3r",
        seed: int = 0,
        controllers: tuple[str, ...] = CONTROLLERS,
        jacobian: str = "xcsf",
        dynamics: tuple[str, ...] | str = ("mlp", "rbd", "lwpr+online"),
        n_goals: int = 20,
        n_redundancy_goals: int = 5,
        trajectories: int = 8,
        trajectory_duration: float = 30.0,
        rate_hz: float = 50.0,
        duration: float = 3.0,
        goal_sets: tuple[str, ...] | str = ("near",),
        practice: int = 10,
        prior_error: float = 0.5,
        reference: str = "minimum-jerk",
        movement_time: float = 1.5,
        broyden: bool = True,
        *,
        joints: tuple[str, ...] | None = None,
        end_effector: str | None = None,
    ) -> None:
        given = {k: v for k, v in locals().items() if k != "self"}  # the arguments, as passed
        for key in ("dynamics", "goal_sets"):  # one bare name is a list of one (the API's)
            if isinstance(given[key], str):
                given[key] = (given[key],)
        check(given, SCHEMA, "RMRCSettings")
        bad = [c for c in controllers if c not in CONTROLLERS]
        if bad or not controllers:
            raise ConfigError(f"unknown controller(s) {bad}; choose from {', '.join(CONTROLLERS)}")
        if jacobian not in jacobian_learners():
            raise ConfigError(
                f"unknown Jacobian learner {jacobian!r}; "
                f"choose from {', '.join(jacobian_learners())}"
            )
        dynamics = (dynamics,) if isinstance(dynamics, str) else tuple(dynamics)
        goal_sets = (goal_sets,) if isinstance(goal_sets, str) else tuple(goal_sets)
        if not dynamics or len(set(dynamics)) != len(dynamics):
            raise ConfigError(f"need one or more distinct dynamics models, got {dynamics}")
        for spec in dynamics:
            _parse_dynamics(spec)
        bad = [g for g in goal_sets if g not in GOAL_SETS]
        if bad or not goal_sets or len(set(goal_sets)) != len(goal_sets):
            raise ConfigError(f"goal sets must be distinct among {', '.join(GOAL_SETS)}: {bad}")
        if n_goals < 1 or n_redundancy_goals < 0 or trajectories < 2 or practice < 0:
            raise ConfigError(
                "need n_goals >= 1, n_redundancy_goals >= 0, trajectories >= 2, practice >= 0"
            )
        if duration <= 0 or trajectory_duration <= 0 or rate_hz <= 0:
            raise ConfigError("durations and the sampling rate must be positive")
        if reference not in REFERENCES:
            raise ConfigError(
                f"unknown reference {reference!r}; choose from {', '.join(REFERENCES)}"
            )
        if not 0 < movement_time <= duration:
            raise ConfigError(
                f"movement_time must be in (0, duration = {duration:g}] s, got {movement_time}"
            )
        if not 0 <= prior_error < 1:
            raise ConfigError(f"prior_error must be in [0, 1), got {prior_error}")
        self.arm, self.seed, self.controllers = arm, seed, tuple(controllers)
        self.jacobian, self.dynamics = jacobian, dynamics
        self.n_goals, self.n_redundancy_goals = n_goals, n_redundancy_goals
        self.trajectories, self.trajectory_duration = trajectories, trajectory_duration
        self.rate_hz, self.duration = rate_hz, duration
        self.goal_sets, self.practice, self.prior_error = goal_sets, practice, prior_error
        self.reference, self.movement_time = reference, float(movement_time)
        self.broyden = bool(broyden)
        self.joints = None if joints is None else tuple(joints)
        self.end_effector = end_effector
        # The arm (a registry name or a URDF path), resolved once: a ConfigError here names a
        # robot that cannot run the study.
        self._robot = require_dynamics(resolve(arm, self.joints, end_effector), "RMRCSettings")
        self._constants = ARM_CONSTANTS.get(arm) or ArmConstants.derived(self._robot, self.home())

    @property
    def robot(self) -> Robot:
        """The arm."""
        return self._robot

    def home(self) -> np.ndarray:
        """The arm's home posture: :data:`~robomodel.envs.reaching.HOME_POSTURES`, else the
        most manipulable of :data:`HOME_CANDIDATES` configurations drawn (seed 0) in the
        central babbling span of the limits, by Yoshikawa's w(q) = sqrt(det(J_p J_p^T)) with
        J_p the hand's position Jacobian on the task axes."""
        from robomodel.envs.reaching import HOME_POSTURES, default_axes

        robot = self._robot
        if robot.name in HOME_POSTURES:
            return np.asarray(HOME_POSTURES[robot.name], dtype=np.float64)
        limits = robot.limits
        centre = np.where(
            np.isfinite(limits.lower) & np.isfinite(limits.upper),
            (limits.lower + limits.upper) / 2,
            0,
        )
        rng = np.random.default_rng(0)
        candidates = centre + 0.8 * (limits.sample(rng, HOME_CANDIDATES, 0.2) - centre)
        axes = list(default_axes(robot))
        J = robot.jacobian(candidates)[:, axes]
        w = np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, 1, 2)), 0.0))
        return candidates[int(np.argmax(w))]

    def reference_for(
        self, start: np.ndarray, goal: np.ndarray
    ) -> Callable[[float], OperationalReference]:
        """The operational reference of a trial from ``start`` to ``goal``: a minimum-jerk path
        of ``movement_time`` s with its velocity fed forward, or the step goal."""
        if self.reference == "step":
            step = OperationalReference.goal(goal)
            return lambda t: step
        return MinimumJerkReference(start, goal, self.movement_time)

    @property
    def planar(self) -> bool:
        return self.arm.startswith("planar")

    # Per arm (ARM_CONSTANTS or derived): babbling span, test-goal sampling spread (rad) and
    # distances (m) per goal set.
    @property
    def span(self) -> float:
        return self._constants.span

    @property
    def goal_spread(self) -> float:
        return self._constants.goal_spread

    def goal_distance(self, goal_set: str) -> tuple[float, float]:
        return self._constants.far if goal_set == "far" else self._constants.near

    def controller_names(self) -> list[str]:
        """The controllers run, with ``learned`` expanded to one per dynamics model."""
        names = []
        for c in self.controllers:
            if c == "learned":
                names += [f"learned:{d}" for d in self.dynamics]
            elif c == "learned-fk":
                names.append(f"learned-fk:{self.fk_dynamics}")
            else:
                names.append(c)
        return names

    @property
    def fk_dynamics(self) -> str:
        """The dynamics of learned-fk: the first frozen model (else the first)."""
        frozen = [d for d in self.dynamics if not d.endswith("+online")]
        return (frozen or list(self.dynamics))[0]

    def to_dict(self) -> dict[str, Any]:
        # The robot is named by arm (and joints, end_effector where given): the settings as
        # before for a registry arm.
        unset = {k for k in ("joints", "end_effector") if getattr(self, k) is None}
        return {
            **{k: v for k, v in vars(self).items() if not k.startswith("_") and k not in unset},
            "span": self.span,
            "goal_spread_rad": self.goal_spread,
            "goal_distance_m": {g: self.goal_distance(g) for g in self.goal_sets},
            "controller_names": self.controller_names(),
        }


def jacobian_learner(name: str, n_joints: int, seed: int) -> Any:
    """The velocity-kinematics learner ``name`` on [q, dq] (:data:`JACOBIAN_SETTINGS` over the
    registry's defaults; a learner with receptive fields gets them on q)."""
    if name not in jacobian_learners():
        raise ConfigError(
            f"unknown Jacobian learner {name!r}; choose from {', '.join(jacobian_learners())}"
        )
    on_q = registry.get(name).tags.field_columns
    params = {on_q: list(range(n_joints))} if on_q else {}
    if name in JACOBIAN_SETTINGS:
        params.update(JACOBIAN_SETTINGS[name](n_joints))
    return registry.make(name, seed, **params)


def perturbed_robot(robot: Robot, spread: float, seed: int) -> Robot:
    """``robot`` with every link's mass, centre of mass and inertia (about the centre of mass)
    each scaled by its own seeded factor in [1 - spread, 1 + spread]: a wrong nominal model."""
    model = pin.Model(robot.model)
    rng = np.random.default_rng(seed)
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        f_mass, f_lever, f_inertia = rng.uniform(1 - spread, 1 + spread, 3)
        model.inertias[j] = pin.Inertia(
            inertia.mass * f_mass, inertia.lever * f_lever, inertia.inertia * f_inertia
        )
    return Robot(model, robot.joint_names, robot.end_effector, robot.name, robot.source)


def _learner(name: str, seed: int) -> Any:
    from robomodel.learners import Standardised

    core = registry.make(name, seed, **DYNAMICS_SETTINGS.get(name, {}))
    return core if registry.get(name).tags.self_scaling else Standardised(core)


def dynamics_model(spec: str, robot: Robot, settings: RMRCSettings) -> Any:
    """The unfitted inverse-dynamics model of ``spec`` (without its +online suffix)."""
    name, _ = _parse_dynamics(spec)
    seed = settings.seed
    if name == "rbd":
        return RigidBodyDynamics(perturbed_robot(robot, settings.prior_error, seed))
    if name.startswith("residual:"):
        nominal = perturbed_robot(robot, settings.prior_error, seed)
        return ResidualInverseDynamics(nominal, _learner(name.split(":", 1)[1], seed))
    return InverseDynamics(_learner(name, seed))


def _named(robot: Robot) -> Robot | str:
    """How the kinematics models are told the robot: a registry robot by name, any other
    as the Robot (its URDF file is read once, with the joints and tool frame chosen)."""
    return robot.name if is_registered(robot.name) else robot


def _nmse(model: Any, traj: Any) -> float:
    tau, tau_hat = np.asarray(traj.tau), model.predict(traj)
    return float(np.mean(np.mean((tau - tau_hat) ** 2, 0) / np.var(tau, 0)))


class _Models:
    """The learned models of one arm and their held-out accuracy."""

    def __init__(self, robot: Robot, settings: RMRCSettings, data: list | None = None) -> None:
        if data is None:
            data = list(
                babbling(
                    robot,
                    settings.trajectories,
                    rate_hz=settings.rate_hz,
                    seed=settings.seed,
                    duration=settings.trajectory_duration,
                    span=settings.span,
                    speed=1.5,
                )
            )
        train, self.held_out = data[:-1], data[-1]
        n, s = robot.n_joints, settings.seed
        self.velocity = VelocityKinematics(
            jacobian_learner(settings.jacobian, n, s), robot=_named(robot)
        ).fit(train)
        needed = set(settings.dynamics) if "learned" in settings.controllers else set()
        if "learned-fk" in settings.controllers:
            needed.add(settings.fk_dynamics)
        self.dynamics: dict[str, Any] = {}
        self.accuracy: list[tuple[str, str, float]] = []  # (model, metric, value)
        for spec in settings.dynamics:
            if spec not in needed:
                continue
            model = dynamics_model(spec, robot, settings).fit(train)
            if _parse_dynamics(spec)[1]:
                model = OnlineInverseDynamics(model)
            self.dynamics[spec] = model
            self.accuracy.append((spec, "id_nmse", self.id_nmse(spec)))
        nominal = perturbed_robot(robot, settings.prior_error, s)
        self.accuracy.append(
            ("nominal (wrong prior)", "id_nmse", _nmse(_RobotModel(nominal), self.held_out))
        )
        self.forward = None
        if "learned-fk" in settings.controllers:
            self.forward = ForwardKinematics(
                registry.make("lwpr", s, **FK_SETTINGS), robot=_named(robot)
            ).fit(train)
        q = self.held_out.q
        J, Jh = robot.jacobian(q)[:, :3], self.velocity.jacobian(q)
        rel = np.linalg.norm(Jh - J, axis=(1, 2)) / np.linalg.norm(J, axis=(1, 2))
        self.accuracy.append((settings.jacobian, "jacobian_relative_error", float(np.median(rel))))
        self.accuracy.append(("babbling", "n_train_samples", float(sum(len(t.t) for t in train))))
        if self.forward is not None:
            err = np.linalg.norm(self.forward.predict(q) - robot.position(q), axis=1)
            self.accuracy.append(("lwpr", "fk_error_m", float(np.median(err))))

    def id_nmse(self, spec: str) -> float:
        model = self.dynamics[spec]
        return _nmse(
            model.model if isinstance(model, OnlineInverseDynamics) else model, self.held_out
        )


class _RobotModel:
    """A Robot seen as an inverse-dynamics model of trajectories (for its held-out error)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def predict(self, traj: Any) -> np.ndarray:
        from robomodel.data.filters import acceleration

        return self.robot.inverse_dynamics(
            np.asarray(traj.q), np.asarray(traj.dq), acceleration(traj, 11, 3)
        )


class _ConstantJacobian(RobotKinematics):
    """The true Jacobian frozen at one posture (the measured position is true)."""

    def __init__(self, robot: Robot, axes: tuple[int, ...], q0: np.ndarray) -> None:
        super().__init__(robot, axes)
        self._J = super().jacobian(q0)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self._J


def _controller(
    name: str,
    env: ReachingEnv,
    models: _Models | None,
    secondary: JointTask | None = None,
    broyden: bool = False,
) -> RMRC:
    """The controller ``name`` of :meth:`RMRCSettings.controller_names` (``learned:MODEL``:
    the registry's ``learned`` with the dynamics model MODEL) for ``env``: the kinematics and
    dynamics it acts through, the secondary task, and the motors' torque limits."""
    robot, axes = env.robot, env.axes
    kind, _, spec = name.partition(":")  # learned:MODEL, learned-fk:MODEL
    tags = controller_registry.parse(kind, study="rmrc")[0].tags
    if tags.kinematics == "true":
        kin: Any = RobotKinematics(robot, axes)
    elif tags.kinematics == "frozen":
        kin = _ConstantJacobian(robot, axes, env.home)
    else:
        assert models is not None
        forward = models.forward if kind == "learned-fk" else None
        kin = LearnedKinematics(models.velocity, forward=forward, robot=robot, axes=axes)
        if broyden:
            kin = BroydenKinematics(kin)
    if tags.dynamics == "true":
        dynamics: Any = robot
    else:
        assert models is not None
        dynamics = models.dynamics[spec]
    return controller_registry.make(
        kind,
        kinematics=kin,
        dynamics=dynamics,
        secondary=secondary,
        torque_limit=env.plant.torque_limit,
    )


def run_trial(
    env: ReachingEnv,
    controller: Any,
    reference: Callable[[float], OperationalReference],
    *,
    goal: np.ndarray | None = None,
    trial: int | None = None,
    learn: bool = False,
    seed: int | None = None,
) -> dict[str, np.ndarray]:
    """One trial of ``env`` under ``controller``; returns t, hand path, q, step times.

    ``reference(t)`` gives the operational reference; ``learn`` calls
    ``controller.observe(t, state, applied_torque)`` after every step.
    """
    options: dict[str, Any] = {} if goal is None else {"goal": goal}
    if trial is not None:
        options["trial"] = trial
    obs, info = env.reset(seed=seed, options=options)
    controller.reset()
    n = env.robot.n_joints
    steps = round(env.duration / env.dt)
    t_log, hand, qs, times = np.empty(steps + 1), np.empty((steps + 1, len(env.axes))), [], []
    t_log[0], hand[0] = 0.0, info["position"]
    qs.append(env.plant.q.copy())
    for k in range(steps):
        t = env.plant.t
        state = obs[: 2 * n]
        start = time.perf_counter()
        tau = controller(t, state, reference(t))
        times.append(time.perf_counter() - start)
        obs, _, _, truncated, info = env.step(tau)
        if learn:
            controller.observe(t, state, info["applied_torque"])
        t_log[k + 1], hand[k + 1] = info["t"], info["position"]
        qs.append(env.plant.q.copy())
        if truncated:
            t_log, hand = t_log[: k + 2], hand[: k + 2]
            break
    return {"t": t_log, "hand": hand, "q": np.array(qs), "step_s": np.array(times)}


def _goals(
    env: ReachingEnv,
    settings: RMRCSettings,
    goal_set: str,
    count: int,
    rng: np.random.Generator,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(goal (d,), the configuration it came from (n,)) pairs of ``goal_set`` (see the module)."""
    robot, (lo, hi) = env.robot, settings.goal_distance(goal_set)
    limits = robot.limits
    centre = np.where(
        np.isfinite(limits.lower) & np.isfinite(limits.upper), (limits.lower + limits.upper) / 2, 0
    )
    out = []
    for _ in range(2000 * count):
        if goal_set == "far":
            # Anywhere babbling went: the central span of the limits, shrunk by its margin.
            q = centre + settings.span * (limits.sample(rng, 1, 0.2)[0] - centre)
        else:
            q = env.home + rng.uniform(-settings.goal_spread, settings.goal_spread, robot.n_joints)
        if np.any(q < limits.lower + 0.05) or np.any(q > limits.upper - 0.05):
            continue
        x = robot.position(q)[list(env.axes)]
        if lo <= np.linalg.norm(x - env.centre) <= hi:
            out.append((x, q))
            if len(out) == count:
                return out
    raise ConfigError(f"{robot.name}: found only {len(out)} {goal_set} goals for the study")


def _compatible_task(robot: Robot, axes: tuple[int, ...], q: np.ndarray) -> JointTask:
    n = robot.n_joints
    if robot.name.startswith("planar"):
        return JointTask.planar_orientation(n, float(np.sum(q)))
    P = null_space_projector(robot.jacobian(q)[list(axes)])
    j = int(np.argmax(np.diag(P)))
    return JointTask.joints(n, [j], [q[j]])


def _time_to(t: np.ndarray, dist: np.ndarray, tol: float) -> float:
    """First time after which the distance stays below ``tol`` (nan if it never does)."""
    above = np.flatnonzero(dist >= tol)
    if above.size == 0:
        return 0.0
    if above[-1] == len(dist) - 1:
        return float("nan")
    return float(t[above[-1] + 1])


def _min_singular(robot: Robot, axes: tuple[int, ...], q: np.ndarray) -> float:
    return float(np.linalg.svd(robot.jacobian(q)[list(axes)], compute_uv=False)[-1])


@dataclass(frozen=True)
class Cell:
    """One unit of the study: ``kind`` (``models``, ``practice``, ``reaching`` or
    ``redundancy``) of one controller (``models`` for the models' accuracy)."""

    kind: str
    controller: str = "models"

    @property
    def label(self) -> str:
        return self.kind if self.kind == "models" else f"{self.kind}/{self.controller}"

    @property
    def needs_models(self) -> bool:
        return self.kind in ("models", "practice") or self.controller.startswith("learned")


@dataclass
class _Setup:
    """What every cell of a run shares and builds cheaply from the settings: the reaching
    environment and the goals (test, redundancy and practice goals, each from its own
    seeded stream, drawn in the order the study always drew them)."""

    env: ReachingEnv
    goals: dict[str, list[tuple[np.ndarray, np.ndarray]]]
    red_goals: list[tuple[np.ndarray, np.ndarray]]
    practice_goals: list[tuple[np.ndarray, np.ndarray]]

    @classmethod
    def build(cls, settings: RMRCSettings) -> _Setup:
        env = ReachingEnv(settings.robot, duration=settings.duration, home=settings.home())
        rng = np.random.default_rng(settings.seed + 1)
        goals = {g: _goals(env, settings, g, settings.n_goals, rng) for g in settings.goal_sets}
        red_goals = (
            _goals(env, settings, settings.goal_sets[0], settings.n_redundancy_goals, rng)
            if _redundant(settings, env)
            else []
        )
        practice_goals: list[tuple[np.ndarray, np.ndarray]] = []
        per_set = -(-settings.practice // len(settings.goal_sets)) if _online(settings) else 0
        if per_set:
            # Alternating between the goal sets, so a short practice sees every one.
            practice_rng = np.random.default_rng(settings.seed + 2)
            per_goal_set = [_goals(env, settings, g, per_set, practice_rng) for g in goals]
            practice_goals = [item for pair in zip(*per_goal_set, strict=True) for item in pair][
                : settings.practice
            ]
        return cls(env, goals, red_goals, practice_goals)


def _redundant(settings: RMRCSettings, env: ReachingEnv) -> bool:
    return env.robot.n_joints > len(env.axes) and settings.n_redundancy_goals > 0


def _online(settings: RMRCSettings) -> list[str]:
    """The controllers whose dynamics learn during the practice trials."""
    return [
        n for n in settings.controller_names() if n.startswith("learned:") and n.endswith("+online")
    ]


# Settings that only the learned models read: a cell of the true or constant-J controller
# does not depend on them (adding a dynamics model does not rerun it).
_LEARNING_SETTINGS = frozenset(
    {
        "controllers",
        "controller_names",
        "jacobian",
        "dynamics",
        "trajectories",
        "trajectory_duration",
        "rate_hz",
        "practice",
        "prior_error",
        "broyden",
    }
)
# Figures draw the hand paths of this many goals per goal set.
SHOWN_PATHS = 8


def _finite(record: dict[str, Any]) -> dict[str, Any]:
    """A goal never reached within 1 cm has no time to it: null (JSON has no NaN)."""
    value = record["value"]
    return {**record, "value": None} if isinstance(value, float) and value != value else record


def _timing_records(base: dict[str, Any], name: str, step_s: list[np.ndarray]) -> list[dict]:
    us = np.concatenate(step_s) * 1e6
    rec = {**base, "controller": name, "experiment": "timing"}
    return [
        {**rec, "metric": "step_time_us_median", "value": float(np.median(us))},
        {**rec, "metric": "step_time_us_p95", "value": float(np.percentile(us, 95))},
    ]


def _median_curve(t: list[np.ndarray], y: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The first trial's times and the median over trials, both cut to the shortest trial."""
    m = min(len(v) for v in y)
    return t[0][:m], np.median(np.array([v[:m] for v in y]), axis=0)


class RMRCStudy:
    """The study as the engine sees it.

    A cell is one controller's trials of one experiment: ``reaching/NAME`` (every test goal
    of every goal set), ``redundancy/NAME`` (every redundancy goal with no, a compatible and
    an incompatible secondary task), ``practice/NAME`` (an online model's practice trials and
    its accuracy after them), and ``models`` (the learned models' held-out accuracy). A
    controller is one cell because it is built once and reset for each of its trials, and its
    step times are summarised over all of them. Every trial is seeded on its own, so a cell
    gives the records the one loop gave, whichever cells run before it.

    The cells that need the learned models (``models``, ``practice`` and every learned
    controller) are one group: the models are fitted once in the group's worker, and the
    online models practise before any test trial, as the practice changes them. The true
    and constant-J controllers need no model: each of their cells is a group of its own.
    """

    name = "rmrc"

    def __init__(
        self, settings: RMRCSettings, data: list | None = None, progress: Progress | None = None
    ) -> None:
        self.settings = settings
        self.data = data
        self.progress = progress
        self._done = 0
        self._memo: dict[str, Any] = {}

    def __getstate__(self) -> dict[str, Any]:
        # A worker builds its own models and reports nothing back: neither the memo nor a
        # callback (often a lambda) travels.
        return {**self.__dict__, "progress": None, "_memo": {}}

    @classmethod
    def from_spec(cls, settings: Mapping[str, Any], source: str, out: Path) -> RMRCStudy:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        return cls(settings_from_dict(RMRCSettings, settings, source))

    def spec_dict(self) -> dict[str, Any]:
        return self.settings.to_dict()

    def cells(self) -> list[Cell]:
        s = self.settings
        names = s.controller_names()
        cells = [Cell("models")] if any(c.startswith("learned") for c in s.controllers) else []
        cells += [Cell("practice", n) for n in _online(s)]
        cells += [Cell("reaching", n) for n in names]
        if _redundant(s, self._setup().env):
            red = [n for n in names if n == "true" or n.startswith("learned:")]
            cells += [Cell("redundancy", n) for n in red]
        return cells

    def groups(self, cells: Sequence[Cell]) -> list[list[Cell]]:
        learned = [c for c in cells if c.needs_models]
        return ([learned] if learned else []) + [[c] for c in cells if not c.needs_models]

    def cell_label(self, cell: Cell) -> str:
        return cell.label

    def cell_inputs(self, cell: Cell) -> dict[str, Any]:
        inputs = self.settings.to_dict()
        if not cell.needs_models:
            inputs = {k: v for k, v in inputs.items() if k not in _LEARNING_SETTINGS}
        digest = urdf_digest(self.settings.arm)
        if digest:
            inputs["robot_sha256"] = digest
        return inputs

    def data_checksum(self, cell: Cell) -> str:
        if self.data is None or not cell.needs_models:
            return ""  # babbling is simulated from the settings
        sha = hashlib.sha256()
        for traj in self.data:
            for name in ("t", "q", "dq", "tau", "ddq"):
                value = getattr(traj, name, None)
                if value is not None:
                    sha.update(np.ascontiguousarray(value, dtype=np.float64).tobytes())
        return sha.hexdigest()

    def run_cell(self, cell: Cell) -> list[dict[str, Any]] | CellOutput:
        if cell.kind == "models":
            out: list[dict[str, Any]] | CellOutput = self._models_cell()
        elif cell.kind == "practice":
            out = self._practice_cell(cell.controller)
        elif cell.kind == "reaching":
            out = self._reaching_cell(cell.controller)
        else:
            out = self._redundancy_cell(cell.controller)
        if self.progress is not None:  # in this process only (a worker has no callback)
            self._done += 1
            self.progress(self._done, len(self.cells()))
        return out

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None:
        figures = _figures(out, self.settings, self._setup(), records, arrays)
        write_markdown(out / "results.md", _results_md(records, self.settings), figures)
        self._memo.clear()  # the run is over: its models need not stay in memory

    # -- shared work, memoised on the study for the run's duration ----------------------------

    def _setup(self) -> _Setup:
        if "setup" not in self._memo:
            self._memo["setup"] = _Setup.build(self.settings)
        return self._memo["setup"]

    def _base(self) -> dict[str, Any]:
        return {"arm": self.settings.arm, "seed": self.settings.seed}

    def _models(self) -> _Models:
        """The learned models, fitted once (a failed fit fails every cell that needs them)."""
        if "models" not in self._memo:
            try:
                models: Any = _Models(self._setup().env.robot, self.settings, self.data)
            except Exception as err:  # each cell of the group reports it, none refits
                models = err
            self._memo["models"] = (models, self._models_records(models))
        models, _ = self._memo["models"]
        if isinstance(models, Exception):
            raise models
        return models

    def _models_records(self, models: _Models | Exception) -> list[dict[str, Any]]:
        if isinstance(models, Exception):
            return []
        return [self._model_record(*acc) for acc in models.accuracy]  # before any practice

    def _model_record(self, model: str, metric: str, value: float) -> dict[str, Any]:
        return {
            **self._base(),
            "controller": "models",
            "experiment": "models",
            "model": model,
            "metric": metric,
            "value": value,
        }

    def _models_cell(self) -> list[dict[str, Any]]:
        self._models()
        return self._memo["models"][1]

    def _practised(self) -> dict[str, list[dict[str, Any]] | Exception]:
        """The practice of every online model, before any test trial uses the models: each
        one's records (or the error that stopped it), by controller."""
        models = self._models()
        if "practice" not in self._memo:
            # Memoised before it runs: a failed practice is not run again on a changed model.
            done = self._memo["practice"] = {}
            for name in _online(self.settings):
                try:
                    done[name] = self._practice(name, models)
                except Exception as err:  # that model's cells fail; the others go on
                    done[name] = err
        return self._memo["practice"]

    def _practice_cell(self, name: str) -> list[dict[str, Any]]:
        result = self._practised()[name]
        if isinstance(result, Exception):
            raise result
        return result

    def _practice(self, name: str, models: _Models) -> list[dict[str, Any]]:
        """The online model of ``name`` learns on its own reaches to practice goals, then
        freezes."""
        s, setup = self.settings, self._setup()
        env, spec = setup.env, name.partition(":")[2]
        ctrl = _controller(name, env, models, broyden=s.broyden)
        records = []
        rec = {**self._base(), "controller": name, "experiment": "practice", "task": "none"}
        for k, (goal, _) in enumerate(setup.practice_goals):
            reference = s.reference_for(env.centre, goal)
            log = run_trial(env, ctrl, reference, goal=goal, learn=True, seed=s.seed + 1000 + k)
            err = float(np.linalg.norm(log["hand"][-1] - goal))
            records.append({**rec, "goal": k, "metric": "final_error_m", "value": err})
        online = models.dynamics[spec]
        online.learning = False
        after = f"{spec} (after practice)"
        records.append(self._model_record(after, "id_nmse", models.id_nmse(spec)))
        records.append(self._model_record(after, "n_updates", online.n_updates))
        return records

    def _trial_models(self, name: str) -> _Models | None:
        """The models a controller's test trials use: after practice, for a learned one."""
        if not name.startswith("learned"):
            return None
        practised = self._practised()
        spec = name.partition(":")[2]
        failed = practised.get(f"learned:{spec}")
        if isinstance(failed, Exception):
            raise ModelError(f"{name}: the practice of {spec} failed") from failed
        return self._models()

    # -- the test trials -----------------------------------------------------------------------

    def _reaching_cell(self, name: str) -> CellOutput:
        """Every test goal of every goal set, reached by ``name`` from the home posture."""
        s, setup = self.settings, self._setup()
        env = setup.env
        ctrl = _controller(name, env, self._trial_models(name), broyden=s.broyden)
        records: list[dict[str, Any]] = []
        arrays: dict[str, np.ndarray] = {}
        step_s: list[np.ndarray] = []
        for goal_set, set_goals in setup.goals.items():
            ts, dists = [], []
            for g, (goal, q_goal) in enumerate(set_goals):
                reference = s.reference_for(env.centre, goal)
                log = run_trial(env, ctrl, reference, goal=goal, seed=s.seed + g)
                dist = np.linalg.norm(log["hand"] - goal, axis=1)
                step_s.append(log["step_s"])
                ts.append(log["t"])
                dists.append(dist)
                if g < SHOWN_PATHS:
                    arrays[f"hand_{goal_set}_{g}"] = log["hand"]
                rec = {
                    **self._base(),
                    "controller": name,
                    "experiment": "reaching",
                    "goal_set": goal_set,
                    "goal": g,
                    "task": "none",
                }
                records += self._reaching_records(rec, log["t"], dist, q_goal)
            arrays[f"t_{goal_set}"], arrays[f"distance_{goal_set}"] = _median_curve(ts, dists)
        records += _timing_records(self._base(), name, step_s)
        return CellOutput([_finite(r) for r in records], arrays)

    def _reaching_records(
        self, rec: dict[str, Any], t: np.ndarray, dist: np.ndarray, q_goal: np.ndarray
    ) -> list[dict[str, Any]]:
        """The records of one reaching trial (``rec``: what names it)."""
        env = self._setup().env
        singular = _min_singular(env.robot, env.axes, q_goal)
        return [
            {**rec, "metric": "final_error_m", "value": float(dist[-1])},
            {**rec, "metric": "reached_1cm", "value": float(dist[-1] < 0.01)},
            {**rec, "metric": "time_to_1cm_s", "value": _time_to(t, dist, 0.01)},
            {**rec, "metric": "start_distance_m", "value": float(dist[0])},
            {**rec, "metric": "goal_min_singular_value", "value": singular},
        ]

    def _redundancy_cell(self, name: str) -> CellOutput:
        """Every redundancy goal reached by ``name`` with no, a compatible and an
        incompatible secondary task."""
        s, setup = self.settings, self._setup()
        env, robot = setup.env, setup.env.robot
        models = self._trial_models(name)
        task_rng = np.random.default_rng(s.seed + 3)
        records: list[dict[str, Any]] = []
        logs: dict[str, list[dict[str, np.ndarray]]] = {}
        step_s: list[np.ndarray] = []
        for g, (goal, q_goal) in enumerate(setup.red_goals):
            q_other = robot.limits.clip(
                env.home + task_rng.uniform(-s.goal_spread, s.goal_spread, robot.n_joints)
            )
            compatible = _compatible_task(robot, env.axes, q_goal)
            incompatible = JointTask(np.eye(robot.n_joints), q_other, "posture")
            tasks = (("none", None), ("compatible", compatible), ("incompatible", incompatible))
            for task_name, task in tasks:
                ctrl = _controller(name, env, models, secondary=task, broyden=s.broyden)
                reference = s.reference_for(env.centre, goal)
                log = run_trial(env, ctrl, reference, goal=goal, seed=s.seed + 100 + g)
                step_s.append(log["step_s"])
                dist = np.linalg.norm(log["hand"] - goal, axis=1)
                # The task the trial is judged on: the compatible one when none is given.
                judged = task if task is not None else compatible
                sec = np.linalg.norm(
                    (judged.goal[None] - log["q"] @ judged.matrix.T), axis=1
                ) / np.sqrt(len(judged.goal))
                logs.setdefault(task_name, []).append(
                    {"t": log["t"], "primary": dist, "secondary": sec, "q_end": log["q"][-1]}
                )
                rec = {
                    **self._base(),
                    "controller": name,
                    "experiment": "redundancy",
                    "goal_set": s.goal_sets[0],
                    "goal": g,
                    "task": task_name,
                    "secondary_task": judged.name,
                }
                records += [
                    {**rec, "metric": "final_error_m", "value": float(dist[-1])},
                    {**rec, "metric": "secondary_error", "value": float(sec[-1])},
                    {**rec, "metric": "secondary_error_start", "value": float(sec[0])},
                ]
                if task_name == "incompatible":
                    # The posture error of the primary-only trial, against the same posture.
                    q_end = logs["none"][g]["q_end"]
                    po = float(np.linalg.norm(q_other - q_end) / np.sqrt(robot.n_joints))
                    records.append({**rec, "metric": "secondary_error_primary_only", "value": po})
        records += _timing_records(self._base(), f"{name} +secondary", step_s)
        arrays = {}
        for task_name, task_logs in logs.items():
            t = [r["t"] for r in task_logs]
            for key in ("primary", "secondary"):
                arrays[f"t_{task_name}"], arrays[f"{key}_{task_name}"] = _median_curve(
                    t, [r[key] for r in task_logs]
                )
        return CellOutput([_finite(r) for r in records], arrays)


def run_rmrc_bench(
    settings: RMRCSettings, out: Path, progress: Progress | None = None, data: list | None = None
) -> list[dict[str, Any]]:
    """Run the study; write results.json, results.md and figures into ``out``.

    ``data``: babbling trajectories to use instead of collecting them (the last is held out).
    The study on the engine, in this process: the cells ``out`` already holds are not run
    again (see :func:`robomodel.bench.engine.run` for the other engines and options).
    Returns the records of every cell that finished, a goal never reached within 1 cm with
    a NaN time to it (null in results.json).
    """
    summary = run(RMRCStudy(settings, data, progress), Path(out), show_progress=False)
    return [{**r, "value": float("nan")} if r["value"] is None else r for r in summary.records]


def _figures(
    out: Path,
    settings: RMRCSettings,
    setup: _Setup,
    records: list[dict[str, Any]],
    arrays: dict[str, dict[str, np.ndarray]],
) -> list[str]:
    """Every figure of the finished cells; the names of the files written."""
    written = []
    for goal_set in settings.goal_sets:
        suffix = "" if goal_set == settings.goal_sets[0] else f"_{goal_set}"
        reaching = {
            name: arrays[f"reaching/{name}"]
            for name in settings.controller_names()
            if f"t_{goal_set}" in arrays.get(f"reaching/{name}", {})
        }
        if reaching:
            written += _reaching_figures(out, settings, setup, goal_set, suffix, reaching)
    practice = [r for r in records if r["experiment"] == "practice"]
    if practice:
        curves = {
            name: values(practice, controller=name)
            for name in dict.fromkeys(r["controller"] for r in practice)
        }
        written.append(_practice_figure(out, settings, curves))
    redundancy = {
        label.partition("/")[2]: a for label, a in arrays.items() if label.startswith("redundancy/")
    }
    if redundancy:
        written.append(_redundancy_figure(out, settings, redundancy))
    return written


def _reaching_figures(
    out: Path,
    settings: RMRCSettings,
    setup: _Setup,
    goal_set: str,
    suffix: str,
    reaching: dict[str, dict[str, np.ndarray]],
) -> list[str]:
    """The hand paths and the median task error over time of one goal set."""
    plt = pyplot()
    env, goals = setup.env, setup.goals[goal_set]
    fig, ax = plt.subplots(figsize=(6, 5))
    for i, (name, a) in enumerate(reaching.items()):
        for k in range(min(SHOWN_PATHS, len(goals))):
            path = a[f"hand_{goal_set}_{k}"]
            ax.plot(path[:, 0], path[:, 1], color=f"C{i}", lw=1, label=name if k == 0 else None)
    g = np.array([x for x, _ in goals[:SHOWN_PATHS]])
    ax.plot(g[:, 0], g[:, 1], "kx", ms=8, label="goals")
    ax.plot(*env.centre[:2], "ko", ms=5, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    plane = "" if len(env.axes) == 2 else ", x-y"
    ax.set_title(f"{settings.arm}, {goal_set} goals: hand paths (first {SHOWN_PATHS}{plane})")
    ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, out / f"paths{suffix}.png", dpi=120)
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (name, a) in enumerate(reaching.items()):
        t, med = a[f"t_{goal_set}"], a[f"distance_{goal_set}"]
        ax.semilogy(t, np.maximum(med, 1e-6), color=f"C{i}", label=name)
    ax.axhline(0.01, color="k", ls="--", lw=0.8, label="1 cm")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("median distance to goal (m)")
    ax.set_title(f"{settings.arm}, {goal_set} goals: task error ({len(goals)} goals)")
    ax.legend(fontsize=6)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out / f"task_errors{suffix}.png", dpi=120)
    return [f"paths{suffix}.png", f"task_errors{suffix}.png"]


def _practice_figure(out: Path, settings: RMRCSettings, curves: dict[str, list[float]]) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (name, errs) in enumerate(curves.items()):
        ax.semilogy(np.arange(1, len(errs) + 1), errs, "o-", color=f"C{i}", label=name)
    ax.axhline(0.01, color="k", ls="--", lw=0.8, label="1 cm")
    ax.set_xlabel("practice trial")
    ax.set_ylabel("final distance to goal (m)")
    ax.set_title(f"{settings.arm}: online inverse dynamics during practice")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out / "practice.png", dpi=120)
    return "practice.png"


def _redundancy_figure(
    out: Path, settings: RMRCSettings, redundancy: dict[str, dict[str, np.ndarray]]
) -> str:
    """Median primary and secondary errors over time, per controller and secondary task."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    styles = {"none": ":", "compatible": "-", "incompatible": "--"}
    for i, (name, a) in enumerate(redundancy.items()):
        for task, style in styles.items():
            if f"t_{task}" not in a:
                continue
            for ax, key in zip(axes, ("primary", "secondary"), strict=True):
                ax.semilogy(
                    a[f"t_{task}"],
                    np.maximum(a[f"{key}_{task}"], 1e-6),
                    style,
                    color=f"C{i}",
                    label=f"{name}, {task}",
                )
    axes[0].set_ylabel("primary: distance to goal (m)")
    axes[1].set_ylabel("secondary task error (rad)")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=6)
    fig.suptitle(
        f"{settings.arm}: redundancy (median over goals; 'none' judged on the compatible task)"
    )
    fig.tight_layout()
    save_figure(fig, out / "redundancy.png", dpi=120)
    return "redundancy.png"


def _results_md(records, settings: RMRCSettings) -> list[str]:
    """The lines of results.md (the figures' links follow them)."""
    lines = _intro_md(settings) + _models_md(records)
    for goal_set in settings.goal_sets:
        lines += _reaching_md(records, settings, goal_set)
    return lines + _redundancy_md(records, settings) + _timing_md(records)


def _intro_md(s: RMRCSettings) -> list[str]:
    return [
        f"# RMRC on {s.arm} (seed {s.seed})",
        "",
        f"Models learned from {s.trajectories - 1} babbling trajectories of "
        f"{s.trajectory_duration:g} s at {s.rate_hz:g} Hz (one more held out); Jacobian by "
        f"{s.jacobian}; inverse dynamics: {', '.join(s.dynamics)} (rbd and residual priors "
        f"wrong by up to {s.prior_error:.0%}; +online: refined during {s.practice} practice "
        f"trials, then frozen). {s.n_goals} test goals per goal set ({', '.join(s.goal_sets)}), "
        f"{s.duration:g} s trials at 1 kHz. Reference: "
        + (
            "step goal"
            if s.reference == "step"
            else f"minimum-jerk hand path of {s.movement_time:g} s, velocity fed forward"
        )
        + "; learned Jacobians "
        + ("corrected online by Broyden's update." if s.broyden else "used as learned."),
        "",
    ]


def _models_md(records) -> list[str]:
    """The models' accuracy, then each online model's practice."""
    lines: list[str] = []
    acc = [r for r in records if r["experiment"] == "models"]
    if acc:
        lines += ["| model | metric (held-out babbling) | value |", "|---|---|---|"]
        lines += [f"| {r['model']} | {r['metric']} | {fmt(r['value'])} |" for r in acc]
        lines.append("")
    practice = [r for r in records if r["experiment"] == "practice"]
    if practice:
        lines += ["## Practice (online models learning, final error per trial in mm)", ""]
        for name in dict.fromkeys(r["controller"] for r in practice):
            errs = [fmt(1e3 * v) for v in values(practice, controller=name)]
            lines.append(f"- {name}: {', '.join(errs)}")
        lines.append("")
    return lines


def _reaching_md(records, s: RMRCSettings, goal_set: str) -> list[str]:
    """The reaching table of one goal set."""
    lines = [
        f"## Reaching, {goal_set} goals {s.goal_distance(goal_set)} m away",
        "",
        "| controller | final error median (mm) | max (mm) | reached < 1 cm | "
        "time to 1 cm median (s) |",
        "|---|---|---|---|---|",
    ]
    for name in s.controller_names():
        m = dict(controller=name, experiment="reaching", goal_set=goal_set)
        err = np.array(values(records, metric="final_error_m", **m)) * 1e3
        if not err.size:  # the controller's cell failed
            continue
        reach = values(records, metric="reached_1cm", **m)
        ttr = np.array(
            [np.nan if v is None else v for v in values(records, metric="time_to_1cm_s", **m)]
        )
        ttr_med = float(np.median(ttr[np.isfinite(ttr)])) if np.any(np.isfinite(ttr)) else None
        lines.append(
            f"| {name} | {fmt(float(np.median(err)))} | {fmt(float(err.max()))} "
            f"| {int(sum(reach))}/{len(reach)} | {fmt(ttr_med)} |"
        )
    sv = values(records, metric="goal_min_singular_value", controller="true", goal_set=goal_set)
    if sv:
        lines += [
            "",
            f"Smallest singular value of the task Jacobian at the goals: median "
            f"{fmt(float(np.median(sv)))}, min {fmt(float(np.min(sv)))} (m/rad).",
        ]
    lines.append("")
    return lines


def _redundancy_md(records, s: RMRCSettings) -> list[str]:
    red = [r for r in records if r["experiment"] == "redundancy"]
    if not red:
        return []
    lines = [
        "## Redundancy (secondary task in the null space)",
        "",
        "Compatible: "
        + ("the hand orientation" if s.planar else "one joint")
        + " of the configuration the goal came from; incompatible: a full posture of "
        "another configuration. 'none': no secondary task, judged on the compatible one.",
        "",
        "| controller | secondary task | primary final error median (mm) | max (mm) | "
        "secondary error start (rad) | end median (rad) | end max (rad) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in dict.fromkeys(r["controller"] for r in red):
        for task in ("none", "compatible", "incompatible"):
            m = dict(controller=name, experiment="redundancy", task=task)
            err = np.array(values(red, metric="final_error_m", **m)) * 1e3
            if not err.size:
                continue
            sec = np.array(values(red, metric="secondary_error", **m))
            sec0 = np.array(values(red, metric="secondary_error_start", **m))
            lines.append(
                f"| {name} | {task} | {fmt(float(np.median(err)))} | {fmt(float(err.max()))} "
                f"| {fmt(float(np.median(sec0)))} | {fmt(float(np.median(sec)))} "
                f"| {fmt(float(sec.max()))} |"
            )
            if task == "incompatible":
                po = values(red, metric="secondary_error_primary_only", **m)
                lines.append(
                    f"| {name} | (posture error, primary only) | | | | "
                    f"{fmt(float(np.median(po)))} | {fmt(float(np.max(po)))} |"
                )
    lines.append("")
    return lines


def _timing_md(records) -> list[str]:
    timing = [r for r in records if r["experiment"] == "timing"]
    lines = [
        "## Compute time per control step (all test trials)",
        "",
        "| controller | median (us) | p95 (us) |",
        "|---|---|---|",
    ]
    for name in dict.fromkeys(r["controller"] for r in timing):
        med = values(timing, controller=name, metric="step_time_us_median")[0]
        p95 = values(timing, controller=name, metric="step_time_us_p95")[0]
        lines.append(f"| {name} | {fmt(med)} | {fmt(p95)} |")
    return lines
