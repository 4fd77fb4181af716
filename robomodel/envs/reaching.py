"""Point-to-point reaching in the operational space, with an optional force field.

Each episode is one *trial*: the arm starts at rest at a home posture and must bring its hand
to a goal; trials are numbered from 0 across resets. The goals are ``n_targets`` points on a
circle of ``radius`` around the home hand position (the centre-out task of the
motor-adaptation studies; Shadmehr and Mussa-Ivaldi 1994 used 8 targets 10 cm away), visited
in a fresh random order every cycle, or a goal given to ``reset(options={"goal": ...})``.

The force field (a :class:`~robomodel.robots.ViscousForceField` such as the curl field, or a
:class:`~robomodel.robots.ConstantForce`) acts on the hand during the trials in
``field_trials`` (a range ``(first, stop)``: baseline trials before, after-effect trials
after), from the field's own ``start`` time within each trial (``start > 0`` switches it on
mid-movement). The plant has viscous and Coulomb friction and sensor noise that the
controller does not know.

Observation: ``[q, dq, goal]`` (2n + d,), q and dq as the (noisy) sensors read them. Action:
joint torques (n,), saturated at the robot's effort limits. Reward: minus the hand's distance
to the goal (m) per step. An episode ends (``truncated``) after ``duration`` seconds. ``info``:
the true hand position on the task axes, the goal, the distance, the trial, whether the field
is on, the time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from robomodel.errors import ConfigError
from robomodel.robots import ForceField, Plant, Robot
from robomodel.robots import load as load_robot

__all__ = ["HOME_POSTURES", "ReachingEnv"]

# Home postures (rad) with the elbow well bent, away from singularities.
HOME_POSTURES: dict[str, tuple[float, ...]] = {
    "planar-2r": (-0.6, 1.6),
    "planar-3r": (-0.6, 1.2, 0.9),
    "anthropomorphic-3r": (0.0, 0.3, -1.2),
    "icub-left-arm": (-0.6, 0.6, 0.3, 1.2),
}


def default_axes(robot: Robot) -> tuple[int, ...]:
    """(0, 1) for a planar arm (x, y in its plane), else (0, 1, 2)."""
    return (0, 1) if robot.name.startswith("planar") else (0, 1, 2)


class ReachingEnv(gym.Env):
    """Centre-out reaching on a Plant; see the module docstring.

    Parameters
    ----------
    arm : a robot name of :func:`robomodel.robots.load` or a Robot.
    dt : control and integration step (s); 1e-3 is a 1 kHz loop.
    duration : length of a trial (s).
    home : start posture (rad); default :data:`HOME_POSTURES` or the middle of the limits.
    n_targets, radius : the centre-out targets (m), on a circle in the plane of the first
        two task axes around the home hand position.
    goals : explicit goals (k, d) instead of the circle.
    axes : task axes of the hand position (default :func:`default_axes`).
    field : a force field on the hand, or None.
    field_trials : (first, stop) trials with the field on; None: every trial.
    viscous, coulomb : hidden friction (N m s/rad, N m).
    q_noise, dq_noise : sensor noise (rad, rad/s).
    torque_limit : ``"effort"`` (the robot's limits), per-joint limits (N m) or None.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        arm: str | Robot = "planar-2r",
        *,
        dt: float = 1e-3,
        duration: float = 1.5,
        home: Sequence[float] | None = None,
        n_targets: int = 8,
        radius: float = 0.1,
        goals: np.ndarray | None = None,
        axes: Sequence[int] | None = None,
        field: ForceField | None = None,
        field_trials: tuple[int, int] | None = None,
        viscous: float = 0.1,
        coulomb: float = 0.1,
        q_noise: float = 1e-4,
        dq_noise: float = 2e-3,
        torque_limit: str | Sequence[float] | None = "effort",
    ) -> None:
        self.robot = load_robot(arm) if isinstance(arm, str) else arm
        n = self.robot.n_joints
        if not np.isfinite(duration) or duration < dt:
            raise ConfigError(f"duration must be at least one step ({dt} s), got {duration}")
        self.duration = float(duration)
        self.axes = tuple(default_axes(self.robot) if axes is None else axes)
        if not self.axes or any(a not in (0, 1, 2) for a in self.axes):
            raise ConfigError(f"axes must be indices among 0, 1, 2, got {axes}")
        limits = self.robot.limits
        if home is None:
            mid = np.where(
                np.isfinite(limits.lower) & np.isfinite(limits.upper),
                (limits.lower + limits.upper) / 2,
                0.0,
            )
            home = HOME_POSTURES.get(self.robot.name, tuple(mid))
        self.home = np.asarray(home, dtype=np.float64)
        if self.home.shape != (n,) or not np.all(np.isfinite(self.home)):
            raise ConfigError(f"home must be {n} finite joint values, got {home}")
        self.centre = self.robot.position(self.home)[list(self.axes)]
        if goals is not None:
            self.goals = np.atleast_2d(np.asarray(goals, dtype=np.float64))
            if self.goals.shape[1] != len(self.axes) or not np.all(np.isfinite(self.goals)):
                raise ConfigError(f"goals must be (k, {len(self.axes)}) finite, got {goals}")
        else:
            if int(n_targets) < 1 or not np.isfinite(radius) or radius <= 0:
                raise ConfigError(f"need n_targets >= 1 and radius > 0, got {n_targets}, {radius}")
            angle = 2 * np.pi * np.arange(int(n_targets)) / int(n_targets)
            self.goals = np.tile(self.centre, (int(n_targets), 1))
            self.goals[:, 0] += radius * np.cos(angle)
            if len(self.axes) > 1:
                self.goals[:, 1] += radius * np.sin(angle)
        if field_trials is not None:
            first, stop = (int(v) for v in field_trials)
            if first < 0 or stop < first:
                raise ConfigError(
                    f"field_trials must be (first, stop), 0 <= first <= stop; got {field_trials}"
                )
            field_trials = (first, stop)
        if field is None and field_trials is not None:
            raise ConfigError("field_trials needs a field")
        self.field, self.field_trials = field, field_trials
        self.plant = Plant(
            self.robot,
            dt,
            viscous=viscous,
            coulomb=coulomb,
            q_noise=q_noise,
            dq_noise=dq_noise,
            torque_limit=torque_limit,  # type: ignore[arg-type]
        )
        self.dt = self.plant.dt
        limit = self.plant.torque_limit
        high = np.full(n, np.inf) if limit is None else limit
        self.action_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self.observation_space = gym.spaces.Box(
            -np.inf, np.inf, shape=(2 * n + len(self.axes),), dtype=np.float64
        )
        self.trial = -1
        self._seeded = False
        self._order: list[int] = []
        self.goal = self.goals[0].copy()

    def field_on(self, trial: int) -> bool:
        """Whether the field acts during ``trial``."""
        if self.field is None:
            return False
        return self.field_trials is None or self.field_trials[0] <= trial < self.field_trials[1]

    def hand(self) -> np.ndarray:
        """The true hand position on the task axes (m)."""
        return self.robot.position(self.plant.q)[list(self.axes)]

    def _next_goal(self) -> np.ndarray:
        if not self._order:
            self._order = list(self.np_random.permutation(len(self.goals)))
        return self.goals[self._order.pop(0)].copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the next trial (``options``: ``goal`` (d,), ``trial`` to renumber it)."""
        if seed is not None:
            self.trial, self._order = -1, []
        super().reset(seed=seed)
        if seed is not None or not self._seeded:
            # The sensor noise draws from the episode's generator: same seed, same trials.
            self.plant._rng = np.random.default_rng(self.np_random.integers(2**63))
            self._seeded = True
        options = options or {}
        self.trial = int(options.get("trial", self.trial + 1))
        if "goal" in options:
            goal = np.asarray(options["goal"], dtype=np.float64)
            if goal.shape != (len(self.axes),) or not np.all(np.isfinite(goal)):
                raise ConfigError(f"goal must be {len(self.axes)} finite numbers, got {goal}")
            self.goal = goal
        else:
            self.goal = self._next_goal()
        self.plant.force_field = self.field if self.field_on(self.trial) else None
        q, dq = self.plant.reset(self.home)
        return self._obs(q, dq), self._info()

    def _obs(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.concatenate([q, dq, self.goal])

    def _info(self) -> dict[str, Any]:
        hand = self.hand()
        return {
            "position": hand,
            "goal": self.goal.copy(),
            "distance": float(np.linalg.norm(hand - self.goal)),
            "trial": self.trial,
            "field_on": self.plant.force_field is not None,
            "t": self.plant.t,
            "applied_torque": self.plant.applied_tau.copy(),
        }

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.trial < 0:
            raise ConfigError("call reset() before step()")
        q, dq = self.plant.step(np.asarray(action, dtype=np.float64))
        info = self._info()
        truncated = self.plant.t >= self.duration - 1e-9
        return self._obs(q, dq), -info["distance"], False, truncated, info
