"""The kinds of data robomodel generates in simulation.

- ``pick-and-place``: the PC-ESN++ study's protocol. Pick and place locations
  are drawn from two non-overlapping square areas (50 x 50 cm, horizontal) in
  the robot's workspace; each trajectory starts at a home posture, moves to
  the pick location, then to the place location and back home, with a dwell
  at each. Moves are minimum-jerk in joint space between numerical-IK
  solutions, tracked by computed torque (nominal model) + PD on a Plant with
  friction and sensor noise that the controller does not know.
- ``babbling``: random joint-space goals within the limits, each reached by a
  minimum-jerk move and held until the arm is close, then the next goal.
- ``sines``: per joint, a random sum of sinusoids around a centre posture,
  tracked by PD with gravity compensation.
- ``fk-samples``: static configurations uniform within the limits (shrunk by a
  margin), kept if the end effector is above a height and within a distance
  of a named link; dq = 0 and tau = g(q), the torque that holds the pose.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from robomodel import ik
from robomodel.collect.record import record
from robomodel.control import PD, ComputedTorque, Reference
from robomodel.control.references import PEAK_SPEED, MinimumJerkPath, minimum_jerk
from robomodel.data import Trajectory, TrajectorySet
from robomodel.errors import ConfigError
from robomodel.robots import Plant, Robot, require_dynamics, resolve

Progress = Callable[[int, int], None]  # called with (done, total) after each trajectory

__all__ = [
    "KINDS",
    "LAYOUTS",
    "SINES_BANDWIDTH_HZ",
    "PickAndPlaceLayout",
    "PlantOptions",
    "babbling",
    "fk_samples",
    "generate",
    "pick_and_place",
    "reference_sines",
    "sines",
]


@dataclass(frozen=True)
class PlantOptions:
    """What the simulated robot hides from its controller (see :class:`Plant`).

    ``torque_limit`` is off by default: URDF effort limits are rated motor
    torques, and some arms lean on what no URDF models (Baxter's shoulder
    s1 has a gravity-assist spring: its real torque stays within 30 N m where
    the URDF's gravity load reaches 55 N m, beyond the 50 N m limit).
    ``"effort"`` saturates at the URDF's limits.
    """

    dt: float = 1e-3
    integrator: str = "rk4"
    viscous: float = 0.1
    coulomb: float = 0.1
    q_noise: float = 1e-4
    dq_noise: float = 2e-3
    torque_limit: str | None = None

    def plant(self, robot: Robot, seed: np.random.Generator) -> Plant:
        return Plant(
            robot,
            self.dt,
            integrator=self.integrator,  # type: ignore[arg-type]
            viscous=self.viscous,
            coulomb=self.coulomb,
            q_noise=self.q_noise,
            dq_noise=self.dq_noise,
            torque_limit=self.torque_limit,  # type: ignore[arg-type]
            seed=seed,
        )


def _robot(robot: Robot | str, dynamics: bool = True) -> Robot:
    """``robot`` as a Robot: a registry name or a URDF path (:func:`robomodel.robots.resolve`).

    ``dynamics``: the generator simulates it, so its URDF must have masses.
    """
    robot = resolve(robot)
    return require_dynamics(robot, "simulation") if dynamics else robot


def _check_counts(n: int, rate_hz: float, duration: float | None = None) -> None:
    if n < 1:
        raise ConfigError(f"need at least one trajectory or sample, got {n}")
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise ConfigError(f"rate must be positive, got {rate_hz}")
    if duration is not None and (not np.isfinite(duration) or duration * rate_hz < 1):
        raise ConfigError(f"duration {duration} s gives no samples at {rate_hz} Hz")


def _set(trajs: list[Trajectory], kind: str, robot: Robot, seed: int, **meta: Any) -> TrajectorySet:
    return TrajectorySet(
        trajs, name=f"{kind}-{robot.name}", provenance=_provenance(kind, seed, meta)
    )


def _provenance(kind: str, seed: int, meta: dict[str, Any]) -> str:
    settings = ", ".join(f"{k}={v}" for k, v in meta.items())
    return f"robomodel.collect {kind}, seed {seed}; {settings}"


# -- pick and place --------------------------------------------------------------------------


@dataclass(frozen=True)
class PickAndPlaceLayout:
    """Where a pick-and-place task happens: a home posture and the centres of the two areas.

    ``home`` in the robot's joint order (rad); centres in the base frame (m).
    """

    home: tuple[float, ...]
    pick_centre: tuple[float, float, float]
    place_centre: tuple[float, float, float]


# Measured on the bundled real data (left-arm forward kinematics of the 10 trajectories):
# every task starts and ends at this raised posture, picks near (0.27, 0.78, -0.29) m and
# places near (0.43, 0.04, -0.51) m.
LAYOUTS = {
    "baxter-left-arm": PickAndPlaceLayout(
        home=(-0.17, -1.66, 0.08, -0.05, 0.10, 0.89, 0.52),
        pick_centre=(0.27, 0.78, -0.29),
        place_centre=(0.43, 0.04, -0.51),
    ),
}


def _random_layout(robot: Robot, rng: np.random.Generator, size: float) -> PickAndPlaceLayout:
    """Two horizontal size x size areas that do not overlap, for a robot with no known layout.

    The centres are end-effector positions of random postures at 40-80 % of
    the arm's reach (from the first joint), at the same height within 10 cm;
    home is the joint-space midpoint of those postures.
    """
    tries = 2000
    q = robot.limits.sample(rng, tries, margin=0.3)
    p = robot.position(q)
    reach = np.linalg.norm(p - _shoulder(robot), axis=1)
    comfortable = np.flatnonzero((reach > 0.4 * reach.max()) & (reach < 0.8 * reach.max()))
    for i in rng.permutation(comfortable):
        gap = np.abs(p[comfortable, :2] - p[i, :2])
        apart = comfortable[
            (np.maximum(gap[:, 0], gap[:, 1]) >= size + 0.05)
            & (np.abs(p[comfortable, 2] - p[i, 2]) < 0.1)
        ]
        if apart.size:
            j = apart[rng.integers(apart.size)]
            home = robot.limits.clip((q[i] + q[j]) / 2)
            return PickAndPlaceLayout(tuple(home), tuple(p[i]), tuple(p[j]))
    raise ConfigError(f"{robot.name}: found no two {size} m areas in the workspace")


def _shoulder(robot: Robot) -> np.ndarray:
    """Position of the first moving joint at the neutral posture."""
    frame = robot.model.names[1]
    return robot.fk(robot.neutral(), frame).position


def _reach(robot: Robot, target: np.ndarray, seed_q: np.ndarray) -> np.ndarray | None:
    result = ik.solve(robot, target, seed_q, rest=seed_q, tolerance=1e-3, max_iterations=300)
    return result.q if result.success else None


def pick_and_place(
    robot: Robot | str,
    n_trajectories: int = 10,
    rate_hz: float = 100.0,
    seed: int = 0,
    *,
    duration: float = 20.0,
    area_size: float = 0.5,
    dwell: float = 1.5,
    control_rate_hz: float = 1000.0,
    bandwidth_hz: float = 5.0,
    layout: PickAndPlaceLayout | None = None,
    plant: PlantOptions | None = None,
    progress: Progress | None = None,
) -> TrajectorySet:
    """``n_trajectories`` pick-and-place tasks of ``duration`` s sampled at ``rate_hz``.

    ``layout`` defaults to the one measured on the real data for the robots of
    :data:`LAYOUTS`, else to two random areas of the workspace (seeded).
    """
    robot = _robot(robot)
    _check_counts(n_trajectories, rate_hz, duration)
    plant = plant or PlantOptions()
    rng = np.random.default_rng(seed)
    layout = layout or LAYOUTS.get(robot.name) or _random_layout(robot, rng, area_size)
    home = np.array(layout.home, dtype=np.float64)
    if home.shape != (robot.n_joints,):
        raise ConfigError(f"layout home has {home.size} joints, {robot.name} {robot.n_joints}")
    pick_centre, place_centre = np.array(layout.pick_centre), np.array(layout.place_centre)
    moves = duration - 4 * dwell
    if moves <= 0:
        raise ConfigError(f"duration {duration} s leaves no time to move with dwell {dwell} s")
    trajs = []
    for k in range(n_trajectories):
        pick = place = None
        for _ in range(100):  # a drawn location may be out of reach: draw again
            half = area_size / 2
            a = pick_centre + np.r_[rng.uniform(-half, half, 2), 0.0]
            b = place_centre + np.r_[rng.uniform(-half, half, 2), 0.0]
            pick, place = _reach(robot, a, home), _reach(robot, b, home)
            if pick is not None and place is not None:
                break
        else:
            raise ConfigError(f"{robot.name}: IK reached no pick and place pair in 100 draws")
        waypoints = np.stack([home, pick, place, home])
        # Time each move in proportion to its largest joint travel.
        travel = np.max(np.abs(np.diff(waypoints, axis=0)), axis=1) + 1e-3
        path = MinimumJerkPath(waypoints, moves * travel / travel.sum(), dwell)
        trajs.append(
            record(
                plant.plant(robot, rng),
                ComputedTorque(robot, bandwidth_hz),
                path,
                duration,
                rate_hz,
                control_rate_hz=control_rate_hz,
                name=f"pick-and-place-{k + 1}",
                meta={"pick": a.tolist(), "place": b.tolist()},
            )
        )
        if progress:
            progress(k + 1, n_trajectories)
    return _set(
        trajs,
        "pick-and-place",
        robot,
        seed,
        pick_area_centre=np.round(pick_centre, 3).tolist(),
        place_area_centre=np.round(place_centre, 3).tolist(),
        area_size=area_size,
        duration=duration,
        plant=asdict(plant),
    )


# -- babbling --------------------------------------------------------------------------------


class _Babble:
    """Goals drawn one after another; a new one once the arm is within ``tolerance``."""

    def __init__(
        self,
        robot: Robot,
        rng: np.random.Generator,
        margin: float,
        speed: float,
        tolerance: float,
        span: float = 1.0,
    ) -> None:
        self.robot, self.rng, self.margin, self.span = robot, rng, margin, span
        self.speed = np.minimum(speed, robot.limits.velocity)
        self.tolerance = tolerance
        self.goals = 0
        limits = robot.limits
        self._centre = np.where(
            np.isfinite(limits.lower) & np.isfinite(limits.upper),
            (limits.lower + limits.upper) / 2,
            0.0,
        )
        self._start_q = self._sample()
        self._move(0.0, self._start_q)

    def _sample(self) -> np.ndarray:
        """A goal within the central ``span`` of the limits (shrunk by the margin)."""
        q = self.robot.limits.sample(self.rng, 1, self.margin)[0]
        return self._centre + self.span * (q - self._centre)

    def _move(self, t: float, q_from: np.ndarray) -> None:
        self.q_from, self.t_from = q_from, t
        self.goal = self._sample()
        self.move_time = max(
            0.5, float(np.max(PEAK_SPEED * np.abs(self.goal - q_from) / self.speed))
        )
        self.goals += 1

    def __call__(self, t: float, state: np.ndarray) -> Reference:
        if t == 0.0 and self.goals == 1:
            return minimum_jerk(self._start_q, self._start_q, 1.0, 0.0)
        n = self.robot.n_joints
        done = t - self.t_from >= self.move_time
        if done and np.max(np.abs(state[:n] - self.goal)) < self.tolerance:
            self._move(t, self.goal)
        return minimum_jerk(self.q_from, self.goal, self.move_time, t - self.t_from)


def babbling(
    robot: Robot | str,
    n_trajectories: int = 10,
    rate_hz: float = 100.0,
    seed: int = 0,
    *,
    duration: float = 20.0,
    margin: float = 0.2,
    span: float = 1.0,
    speed: float = 1.0,
    tolerance: float = 0.05,
    control_rate_hz: float = 1000.0,
    bandwidth_hz: float = 5.0,
    plant: PlantOptions | None = None,
    progress: Progress | None = None,
) -> TrajectorySet:
    """Motor babbling: random goals within the limits, ``speed`` rad/s at most per joint.

    ``span`` in (0, 1] keeps the goals in the central fraction of each joint's range.
    """
    robot = _robot(robot)
    _check_counts(n_trajectories, rate_hz, duration)
    if not 0 < span <= 1:
        raise ConfigError(f"span must be in (0, 1], got {span}")
    plant = plant or PlantOptions()
    rng = np.random.default_rng(seed)
    trajs = []
    for k in range(n_trajectories):
        reference = _Babble(robot, rng, margin, speed, tolerance, span)
        traj = record(
            plant.plant(robot, rng),
            ComputedTorque(robot, bandwidth_hz),
            reference,
            duration,
            rate_hz,
            control_rate_hz=control_rate_hz,
            name=f"babbling-{k + 1}",
        )
        trajs.append(traj)
        if progress:
            progress(k + 1, n_trajectories)
    return _set(trajs, "babbling", robot, seed, duration=duration, plant=asdict(plant))


# -- sines -----------------------------------------------------------------------------------


class _Sines:
    """q_d(t) = c + sum_k a_k sin(2 pi f_k t + phi_k), per joint."""

    def __init__(
        self,
        robot: Robot,
        rng: np.random.Generator,
        margin: float,
        n_components: int,
        frequency: tuple[float, float],
    ) -> None:
        limits = robot.limits
        lower = np.where(np.isfinite(limits.lower), limits.lower, -np.pi) + margin
        upper = np.where(np.isfinite(limits.upper), limits.upper, np.pi) - margin
        n = robot.n_joints
        self.centre = rng.uniform(lower + 0.25 * (upper - lower), upper - 0.25 * (upper - lower))
        room = np.minimum(self.centre - lower, upper - self.centre)
        weights = rng.dirichlet(np.ones(n_components), size=n)  # (n, K), rows sum to 1
        self.amplitude = room[:, None] * weights * rng.uniform(0.3, 1.0, size=(n, 1))
        self.frequency = rng.uniform(*frequency, size=(n, n_components))
        self.phase = rng.uniform(0, 2 * np.pi, size=(n, n_components))

    def __call__(self, t: float, state: np.ndarray | None = None) -> Reference:
        w = 2 * np.pi * self.frequency
        arg = w * t + self.phase
        q = self.centre + np.sum(self.amplitude * np.sin(arg), axis=1)
        dq = np.sum(self.amplitude * w * np.cos(arg), axis=1)
        ddq = -np.sum(self.amplitude * w**2 * np.sin(arg), axis=1)
        return Reference(q, dq, ddq)


SINES_BANDWIDTH_HZ = 3.0
"""The bandwidth of the PD (plus gravity compensation) that tracks :func:`sines`."""


def reference_sines(
    robot: Robot,
    rng: np.random.Generator,
    *,
    margin: float = 0.2,
    n_components: int = 3,
    frequency: tuple[float, float] = (0.05, 0.4),
) -> Callable[..., Reference]:
    """One random reference of :func:`sines`' family: ``reference(t)`` gives q, dq, ddq."""
    return _Sines(robot, rng, margin, n_components, frequency)


def sines(
    robot: Robot | str,
    n_trajectories: int = 10,
    rate_hz: float = 100.0,
    seed: int = 0,
    *,
    duration: float = 20.0,
    margin: float = 0.2,
    n_components: int = 3,
    frequency: tuple[float, float] = (0.05, 0.4),
    control_rate_hz: float = 1000.0,
    bandwidth_hz: float = SINES_BANDWIDTH_HZ,
    plant: PlantOptions | None = None,
    progress: Progress | None = None,
) -> TrajectorySet:
    """Random sums of sinusoids (``frequency`` range in Hz) tracked by PD + gravity compensation."""
    robot = _robot(robot)
    _check_counts(n_trajectories, rate_hz, duration)
    if frequency[0] <= 0 or frequency[1] < frequency[0]:
        raise ConfigError(f"frequency range must be positive and ordered, got {frequency}")
    plant = plant or PlantOptions()
    rng = np.random.default_rng(seed)
    trajs = []
    for k in range(n_trajectories):
        reference = _Sines(robot, rng, margin, n_components, frequency)
        trajs.append(
            record(
                plant.plant(robot, rng),
                PD.tuned(robot, bandwidth_hz),
                reference,
                duration,
                rate_hz,
                control_rate_hz=control_rate_hz,
                name=f"sines-{k + 1}",
            )
        )
        if progress:
            progress(k + 1, n_trajectories)
    return _set(trajs, "sines", robot, seed, duration=duration, plant=asdict(plant))


# -- static FK samples -----------------------------------------------------------------------


def fk_samples(
    robot: Robot | str,
    n_samples: int = 10_000,
    seed: int = 0,
    *,
    margin: float = 0.2,
    min_height: float | None = None,
    max_distance: float | None = None,
    distance_from: str | None = None,
    max_draws: int | None = None,
) -> TrajectorySet:
    """``n_samples`` static poses that pass the filters, as one Trajectory (t = index).

    ``min_height`` (m): the end effector's z in the base frame must not be
    lower; ``max_distance`` (m): its distance from the frame ``distance_from``
    (default: the first moving joint) must not be larger.
    """
    robot = _robot(robot, dynamics=False)  # tau = g(q): zero where a URDF has no masses
    _check_counts(n_samples, 1.0)
    rng = np.random.default_rng(seed)
    anchor_frame = distance_from or robot.model.names[1]
    max_draws = max_draws or 100 * n_samples
    kept_q, kept_pose, drawn = [], [], 0
    while sum(len(q) for q in kept_q) < n_samples:
        if drawn >= max_draws:
            raise ConfigError(
                f"{robot.name}: only {sum(len(q) for q in kept_q)} of {drawn} samples pass the "
                f"filters; relax min_height / max_distance"
            )
        batch = min(max(1024, 2 * n_samples), max_draws - drawn)
        q = robot.limits.sample(rng, batch, margin)
        drawn += batch
        pose = robot.fk(q)
        keep = np.ones(batch, dtype=bool)
        if min_height is not None:
            keep &= pose.position[:, 2] >= min_height
        if max_distance is not None:
            anchor = robot.position(q, anchor_frame)
            keep &= np.linalg.norm(pose.position - anchor, axis=1) <= max_distance
        kept_q.append(q[keep])
        kept_pose.append(pose.as_array()[keep])
    q = np.concatenate(kept_q)[:n_samples]
    pose = np.concatenate(kept_pose)[:n_samples]
    traj = Trajectory(
        t=np.arange(n_samples, dtype=np.float64),
        q=q,
        dq=np.zeros_like(q),
        tau=robot.gravity(q),
        pose=pose,
        joint_names=robot.joint_names,
        robot=robot.name,
        name="fk-samples",
        meta={
            "drawn": drawn,
            "margin": margin,
            "min_height": min_height,
            "max_distance": max_distance,
            "distance_from": anchor_frame,
        },
    )
    return _set(
        [traj],
        "fk-samples",
        robot,
        seed,
        margin=margin,
        min_height=min_height,
        max_distance=max_distance,
        distance_from=anchor_frame,
    )


Generator = Callable[..., TrajectorySet]

KINDS: dict[str, Generator] = {
    "pick-and-place": pick_and_place,
    "babbling": babbling,
    "sines": sines,
    "fk-samples": fk_samples,
}


def generate(
    kind: str,
    robot: Robot | str,
    *,
    joints: Sequence[str] | None = None,
    end_effector: str | None = None,
    **options: Any,
) -> TrajectorySet:
    """Run the generator ``kind`` (a key of :data:`KINDS`) with its keyword options.

    ``robot`` is a Robot, a registry name or a URDF path; ``joints`` and ``end_effector``
    choose the moving joints and the tool frame (:func:`robomodel.robots.resolve`).
    """
    if kind not in KINDS:
        raise ConfigError(f"unknown kind {kind!r}; choose from {', '.join(KINDS)}")
    return KINDS[kind](resolve(robot, joints, end_effector), **options)
