"""The settings of the RMRC study (robomodel.bench.studies.rmrc): the arms' constants, the
controllers, goal sets and references it offers, and :class:`RMRCSettings` with its SCHEMA."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robomodel.bench.specs import (
    SEED,
    array,
    boolean,
    check,
    integer,
    number,
    record,
    string,
)
from robomodel.control import registry as controller_registry
from robomodel.control.rmrc import MinimumJerkReference, OperationalReference
from robomodel.errors import ConfigError
from robomodel.learners import registry
from robomodel.robots import Robot, require_dynamics, resolve

__all__ = [
    "ARMS",
    "ARM_CONSTANTS",
    "CONTROLLERS",
    "GOAL_SETS",
    "HOME_CANDIDATES",
    "REFERENCES",
    "SCHEMA",
    "ArmConstants",
    "RMRCSettings",
    "dynamics_learners",
    "jacobian_learners",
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
