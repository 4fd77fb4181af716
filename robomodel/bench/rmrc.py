"""Resolved-motion-rate control with learned kinematics and dynamics, and redundancy.

The study (Sigaud, Salaün and Padois 2011, "On-line regression algorithms for learning
mechanical models of robots: a survey"; Stulp and Sigaud's regression tutorial): learn the
Jacobian (velocity kinematics, local linear models of XCSF or LWPR) and the inverse dynamics
of an arm from motor babbling, then reach operational goals by RMRC with them, and hold a
second task in the null space of the first.

Protocol (every number seeded):

1. **Training data**: :func:`robomodel.collect.babbling` on the arm (seed ``seed``): random
   joint goals in the central ``span`` of the limits, tracked by computed torque on a Plant
   with viscous and Coulomb friction and sensor noise. The learners never see a test goal.
2. **Models**: velocity kinematics on [q, dq] (``xcsf``: conditions on q, linear models on
   dq; ``lwpr``), inverse dynamics on [q, dq, ddq] (LWPR by default, or any learner of the
   regression bench), forward kinematics q -> x (LWPR) for the fully learned variant.
3. **Test goals** (seed ``seed + 1``): hand positions of configurations drawn around the
   home posture, kept when they lie ``min_distance``-``max_distance`` from the home hand.
   Each goal is one trial of :class:`~robomodel.envs.ReachingEnv` from the home posture.
4. **Controllers**: ``true`` (true J and inverse dynamics: the upper bound), ``constant-J``
   (the true Jacobian of the home posture, frozen: the trivial baseline), ``learned-J``
   (learned J, true dynamics), ``learned`` (learned J and learned inverse dynamics; the hand
   position measured, as a tracker gives it) and ``learned-fk`` (also the learned forward
   kinematics in the loop: nothing true but the sensors).
5. **Redundancy** (arms with more joints than task axes): the ``true`` and ``learned``
   controllers with no secondary task, a compatible one (``planar-3r``: the hand orientation
   of the configuration the goal came from; other arms: the joint with the largest null-space
   motion there, held at that configuration's value) and an incompatible one (a full posture,
   all joints to another random configuration: the null space cannot reach it).

Records: arm, controller, experiment (``reaching`` | ``redundancy``), goal, task
(``none`` | ``compatible`` | ``incompatible``), metric, value. Metrics: ``final_error_m``
(hand to goal at the end of the trial), ``reached_1cm``, ``time_to_1cm_s``,
``secondary_error`` (rad), ``step_time_us_median`` / ``_p95`` (per controller), model
accuracies (``jacobian_relative_error``, ``id_nmse``, ``fk_error_m`` on held-out babbling).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from robomodel.bench.engine import write_json_atomic
from robomodel.collect import babbling
from robomodel.control.rmrc import (
    RMRC,
    JointTask,
    LearnedKinematics,
    OperationalReference,
    RobotKinematics,
    null_space_projector,
)
from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError
from robomodel.models import ForwardKinematics, InverseDynamics, VelocityKinematics
from robomodel.robots import Robot

__all__ = [
    "ARMS",
    "CONTROLLERS",
    "RMRCSettings",
    "jacobian_learner",
    "run_rmrc_bench",
    "run_trial",
]

ARMS = ("planar-2r", "planar-3r", "anthropomorphic-3r", "icub-left-arm")
CONTROLLERS = ("true", "constant-J", "learned-J", "learned", "learned-fk")
JACOBIAN_LEARNERS = ("xcsf", "lwpr")
SELF_SCALING = ("mlp", "gp", "lwr", "gmr")
Progress = Callable[[int, int], None]


class RMRCSettings:
    """Every setting of the study, with its default; ``to_dict`` goes into results.json."""

    def __init__(
        self,
        arm: str = "planar-3r",
        seed: int = 0,
        controllers: tuple[str, ...] = CONTROLLERS,
        jacobian: str = "xcsf",
        dynamics: str = "mlp",
        n_goals: int = 20,
        n_redundancy_goals: int = 5,
        trajectories: int = 8,
        trajectory_duration: float = 30.0,
        rate_hz: float = 50.0,
        duration: float = 3.0,
    ) -> None:
        if arm not in ARMS:
            raise ConfigError(f"unknown arm {arm!r}; choose from {', '.join(ARMS)}")
        bad = [c for c in controllers if c not in CONTROLLERS]
        if bad or not controllers:
            raise ConfigError(f"unknown controller(s) {bad}; choose from {', '.join(CONTROLLERS)}")
        if jacobian not in JACOBIAN_LEARNERS:
            raise ConfigError(
                f"unknown Jacobian learner {jacobian!r}; choose from {', '.join(JACOBIAN_LEARNERS)}"
            )
        from robomodel.bench.regression import LEARNERS

        if dynamics not in LEARNERS:
            raise ConfigError(
                f"unknown dynamics learner {dynamics!r}; choose from {', '.join(LEARNERS)}"
            )
        if n_goals < 1 or n_redundancy_goals < 0 or trajectories < 2:
            raise ConfigError("need n_goals >= 1, n_redundancy_goals >= 0 and trajectories >= 2")
        if duration <= 0 or trajectory_duration <= 0 or rate_hz <= 0:
            raise ConfigError("durations and the sampling rate must be positive")
        self.arm, self.seed, self.controllers = arm, seed, tuple(controllers)
        self.jacobian, self.dynamics = jacobian, dynamics
        self.n_goals, self.n_redundancy_goals = n_goals, n_redundancy_goals
        self.trajectories, self.trajectory_duration = trajectories, trajectory_duration
        self.rate_hz, self.duration = rate_hz, duration

    # Per arm: babbling span, test-goal sampling spread (rad) and distances (m).
    @property
    def span(self) -> float:
        return 0.5 if self.arm.startswith("planar") else 0.8

    @property
    def goal_spread(self) -> float:
        return 0.6 if self.arm.startswith("planar") else 0.4

    @property
    def goal_distance(self) -> tuple[float, float]:
        return (0.05, 0.25) if self.arm.startswith("planar") else (0.02, 0.08)

    def to_dict(self) -> dict[str, Any]:
        return {
            **{k: v for k, v in vars(self).items()},
            "span": self.span,
            "goal_spread_rad": self.goal_spread,
            "goal_distance_m": self.goal_distance,
        }


def jacobian_learner(name: str, n_joints: int, seed: int) -> Any:
    """The velocity-kinematics learner ``name`` (see the module for its settings)."""
    from robomodel.learners.lwpr import LWPR
    from robomodel.learners.xcsf import XCSF

    if name == "xcsf":
        # Conditions on q, linear models on dq: a classifier's slopes are J(q) in its field.
        return XCSF(
            n_iterations=60000,
            population_size=800,
            epsilon0=0.01,
            cover_width_range=(0.5, 1.5),
            condition_columns=list(range(n_joints)),
            prediction_columns=list(range(n_joints, 2 * n_joints)),
            random_state=seed,
        )
    if name == "lwpr":
        return LWPR(init_D=1.0, n_passes=3, random_state=seed)
    raise ConfigError(
        f"unknown Jacobian learner {name!r}; choose from {', '.join(JACOBIAN_LEARNERS)}"
    )


def _dynamics_learner(name: str, seed: int) -> Any:
    if name == "lwpr":
        # LWPR normalises its own inputs.
        from robomodel.learners.lwpr import LWPR

        return LWPR(init_D=1.0, n_passes=2, random_state=seed)
    from robomodel.bench.regression import LEARNERS
    from robomodel.learners import Standardised

    core = LEARNERS[name](seed)
    # MLP, GP, LWR and GMR standardise their own columns; the others get the shared wrapper.
    return core if name in SELF_SCALING else Standardised(core)


class _Models:
    """The learned models of one arm and their held-out accuracy."""

    def __init__(self, robot: Robot, settings: RMRCSettings) -> None:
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
        train, held_out = data[:-1], data[-1]
        n, s = robot.n_joints, settings.seed
        self.velocity = VelocityKinematics(
            jacobian_learner(settings.jacobian, n, s), robot=robot.name
        ).fit(train)
        self.dynamics = InverseDynamics(_dynamics_learner(settings.dynamics, s)).fit(train)
        self.forward = None
        if "learned-fk" in settings.controllers:
            from robomodel.learners.lwpr import LWPR

            self.forward = ForwardKinematics(
                LWPR(init_D=10.0, n_passes=3, random_state=s), robot=robot.name
            ).fit(train)
        q = held_out.q
        J, Jh = robot.jacobian(q)[:, :3], self.velocity.jacobian(q)
        tau, tau_hat = held_out.tau, self.dynamics.predict(held_out)
        self.accuracy = {
            "jacobian_relative_error": float(
                np.median(np.linalg.norm(Jh - J, axis=(1, 2)) / np.linalg.norm(J, axis=(1, 2)))
            ),
            "id_nmse": float(np.mean(np.mean((tau - tau_hat) ** 2, 0) / np.var(tau, 0))),
            "n_train_samples": float(sum(len(t.t) for t in train)),
        }
        if self.forward is not None:
            err = np.linalg.norm(self.forward.predict(q) - robot.position(q), axis=1)
            self.accuracy["fk_error_m"] = float(np.median(err))


class _ConstantJacobian(RobotKinematics):
    """The true Jacobian frozen at one posture (the measured position is true)."""

    def __init__(self, robot: Robot, axes: tuple[int, ...], q0: np.ndarray) -> None:
        super().__init__(robot, axes)
        self._J = super().jacobian(q0)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self._J


def _controller(
    name: str,
    robot: Robot,
    axes: tuple[int, ...],
    home: np.ndarray,
    models: _Models | None,
    secondary: JointTask | None = None,
) -> RMRC:
    if name == "true":
        return RMRC(RobotKinematics(robot, axes), robot, secondary=secondary)
    if name == "constant-J":
        return RMRC(_ConstantJacobian(robot, axes, home), robot, secondary=secondary)
    assert models is not None
    forward = models.forward if name == "learned-fk" else None
    kin = LearnedKinematics(models.velocity, forward=forward, robot=robot, axes=axes)
    dynamics = robot if name == "learned-J" else models.dynamics
    return RMRC(kin, dynamics, secondary=secondary)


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


def _goals(env: ReachingEnv, settings: RMRCSettings, count: int, rng: np.random.Generator):
    """(goal (d,), the configuration it came from (n,)) pairs, around the home posture."""
    robot, lo, hi = env.robot, *settings.goal_distance
    limits = robot.limits
    out = []
    for _ in range(1000 * count):
        q = env.home + rng.uniform(-settings.goal_spread, settings.goal_spread, robot.n_joints)
        if np.any(q < limits.lower + 0.05) or np.any(q > limits.upper - 0.05):
            continue
        x = robot.position(q)[list(env.axes)]
        if lo <= np.linalg.norm(x - env.centre) <= hi:
            out.append((x, q))
            if len(out) == count:
                return out
    raise ConfigError(f"{robot.name}: found only {len(out)} test goals around the home posture")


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


def run_rmrc_bench(
    settings: RMRCSettings, out: Path, progress: Progress | None = None
) -> list[dict[str, Any]]:
    """Run the study; write results.json, results.md and figures into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = ReachingEnv(settings.arm, duration=settings.duration)
    robot, axes = env.robot, env.axes
    learned = any(c.startswith("learned") for c in settings.controllers)
    redundant = robot.n_joints > len(axes) and settings.n_redundancy_goals > 0
    rng = np.random.default_rng(settings.seed + 1)
    goals = _goals(env, settings, settings.n_goals, rng)
    red_goals = _goals(env, settings, settings.n_redundancy_goals, rng) if redundant else []
    red_controllers = [c for c in ("true", "learned") if c in settings.controllers]
    total = (
        int(learned)
        + len(goals) * len(settings.controllers)
        + len(red_goals) * len(red_controllers) * 3
    )
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done, total)

    models = _Models(robot, settings) if learned else None
    if learned:
        tick()
    base = {"arm": settings.arm, "seed": settings.seed}
    records: list[dict[str, Any]] = []
    if models is not None:
        for metric, value in models.accuracy.items():
            records.append(
                {
                    **base,
                    "controller": "models",
                    "experiment": "models",
                    "metric": metric,
                    "value": value,
                    "jacobian": settings.jacobian,
                    "dynamics": settings.dynamics,
                }
            )
    step_times: dict[str, list[np.ndarray]] = {}
    paths: dict[str, list[np.ndarray]] = {}
    errors_t: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for name in settings.controllers:
        ctrl = _controller(name, robot, axes, env.home, models)
        for g, (goal, _) in enumerate(goals):
            log = run_trial(
                env,
                ctrl,
                lambda t, x=goal: OperationalReference.goal(x),
                goal=goal,
                seed=settings.seed + g,
            )
            dist = np.linalg.norm(log["hand"] - goal, axis=1)
            step_times.setdefault(name, []).append(log["step_s"])
            paths.setdefault(name, []).append(log["hand"])
            errors_t.setdefault(name, []).append((log["t"], dist))
            rec = {**base, "controller": name, "experiment": "reaching", "goal": g, "task": "none"}
            records += [
                {**rec, "metric": "final_error_m", "value": float(dist[-1])},
                {**rec, "metric": "reached_1cm", "value": float(dist[-1] < 0.01)},
                {**rec, "metric": "time_to_1cm_s", "value": _time_to(log["t"], dist, 0.01)},
                {**rec, "metric": "start_distance_m", "value": float(dist[0])},
            ]
            tick()
    red_logs: dict[tuple[str, str], list[dict]] = {}
    for name in red_controllers:
        for g, (goal, q_goal) in enumerate(red_goals):
            q_other = robot.limits.clip(
                env.home + rng.uniform(-settings.goal_spread, settings.goal_spread, robot.n_joints)
            )
            compatible = _compatible_task(robot, axes, q_goal)
            incompatible = JointTask(np.eye(robot.n_joints), q_other, "posture")
            for task_name, task in (
                ("none", None),
                ("compatible", compatible),
                ("incompatible", incompatible),
            ):
                ctrl = _controller(name, robot, axes, env.home, models, secondary=task)
                log = run_trial(
                    env,
                    ctrl,
                    lambda t, x=goal: OperationalReference.goal(x),
                    goal=goal,
                    seed=settings.seed + 100 + g,
                )
                step_times.setdefault(f"{name}+secondary", []).append(log["step_s"])
                dist = np.linalg.norm(log["hand"] - goal, axis=1)
                # The task the trial is judged on: the compatible one when none is given.
                judged = task if task is not None else compatible
                sec = np.linalg.norm(
                    (judged.goal[None] - log["q"] @ judged.matrix.T), axis=1
                ) / np.sqrt(len(judged.goal))
                red_logs.setdefault((name, task_name), []).append(
                    {"t": log["t"], "primary": dist, "secondary": sec, "q_end": log["q"][-1]}
                )
                rec = {
                    **base,
                    "controller": name,
                    "experiment": "redundancy",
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
                    q_end = red_logs[(name, "none")][g]["q_end"]
                    po = float(np.linalg.norm(q_other - q_end) / np.sqrt(robot.n_joints))
                    records.append({**rec, "metric": "secondary_error_primary_only", "value": po})
                tick()
    for name, chunks in step_times.items():
        us = np.concatenate(chunks) * 1e6
        rec = {**base, "controller": name, "experiment": "timing", "metric": ""}
        records += [
            {**rec, "metric": "step_time_us_median", "value": float(np.median(us))},
            {**rec, "metric": "step_time_us_p95", "value": float(np.percentile(us, 95))},
        ]
    # A goal never reached within 1 cm has no time to it: written as null (JSON has no NaN).
    write_json_atomic(
        out / "results.json",
        [{**r, "value": None} if r["value"] != r["value"] else r for r in records],
    )
    write_json_atomic(out / "spec.json", {"study": "rmrc", **settings.to_dict()})
    figures = _figures(out, settings, env, goals, paths, errors_t, red_logs)
    _write_markdown(out / "results.md", records, settings, figures)
    return records


def _figures(out, settings, env, goals, paths, errors_t, red_logs) -> list[str]:
    written = []
    d = len(env.axes)
    fig, ax = plt.subplots(figsize=(6, 5))
    for i, (name, runs) in enumerate(paths.items()):
        for k, path in enumerate(runs[:8]):
            ax.plot(path[:, 0], path[:, 1], color=f"C{i}", lw=1, label=name if k == 0 else None)
    g = np.array([x for x, _ in goals[:8]])
    ax.plot(g[:, 0], g[:, 1], "kx", ms=8, label="goals")
    ax.plot(*env.centre[:2], "ko", ms=5, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{settings.arm}: hand paths (first 8 goals{'' if d == 2 else ', x-y'})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "paths.png", dpi=120)
    plt.close(fig)
    written.append("paths.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (name, runs) in enumerate(errors_t.items()):
        t = runs[0][0]
        m = min(len(r[1]) for r in runs)
        med = np.median(np.array([r[1][:m] for r in runs]), axis=0)
        ax.semilogy(t[:m], np.maximum(med, 1e-6), color=f"C{i}", label=name)
    ax.axhline(0.01, color="k", ls="--", lw=0.8, label="1 cm")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("median distance to goal (m)")
    ax.set_title(f"{settings.arm}: task error over time ({len(goals)} goals)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "task_errors.png", dpi=120)
    plt.close(fig)
    written.append("task_errors.png")
    if red_logs:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        styles = {"none": ":", "compatible": "-", "incompatible": "--"}
        for (name, task), logs in red_logs.items():
            colour = "C0" if name == "true" else "C1"
            m = min(len(r["t"]) for r in logs)
            t = logs[0]["t"][:m]
            for ax, key in zip(axes, ("primary", "secondary"), strict=True):
                med = np.median(np.array([r[key][:m] for r in logs]), axis=0)
                ax.semilogy(
                    t,
                    np.maximum(med, 1e-6),
                    styles[task],
                    color=colour,
                    label=f"{name}, secondary {task}",
                )
        axes[0].set_ylabel("primary: distance to goal (m)")
        axes[1].set_ylabel("secondary task error (rad)")
        for ax in axes:
            ax.set_xlabel("time (s)")
            ax.grid(True, which="both", alpha=0.3)
        axes[1].legend(fontsize=7)
        fig.suptitle(
            f"{settings.arm}: redundancy (median over goals; 'none' judged on the compatible task)"
        )
        fig.tight_layout()
        fig.savefig(out / "redundancy.png", dpi=120)
        plt.close(fig)
        written.append("redundancy.png")
    return written


def _stat(records, **match) -> list[float]:
    return [r["value"] for r in records if all(r.get(k) == v for k, v in match.items())]


def _fmt(v: float) -> str:
    if v is None or not np.isfinite(v):
        return "-"
    return f"{v:.3g}" if 1e-2 <= abs(v) < 1e4 or v == 0 else f"{v:.2e}"


def _write_markdown(path: Path, records, settings: RMRCSettings, figures: list[str]) -> None:
    s = settings
    lines = [
        f"# RMRC on {s.arm} (seed {s.seed})",
        "",
        f"Models learned from {s.trajectories - 1} babbling trajectories of "
        f"{s.trajectory_duration:g} s at {s.rate_hz:g} Hz (one more held out); Jacobian by "
        f"{s.jacobian}, inverse dynamics by {s.dynamics}. {s.n_goals} test goals, "
        f"{s.duration:g} s trials at 1 kHz.",
        "",
    ]
    acc = {r["metric"]: r["value"] for r in records if r["experiment"] == "models"}
    if acc:
        lines += ["| model accuracy (held-out babbling) | value |", "|---|---|"]
        lines += [f"| {k} | {_fmt(v)} |" for k, v in acc.items()]
        lines.append("")
    lines += [
        "## Reaching",
        "",
        "| controller | final error median (mm) | max (mm) | reached < 1 cm | "
        "time to 1 cm median (s) | step median (us) | step p95 (us) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in s.controllers:
        m = dict(controller=name, experiment="reaching")
        err = np.array(_stat(records, metric="final_error_m", **m)) * 1e3
        reach = _stat(records, metric="reached_1cm", **m)
        ttr = np.array(_stat(records, metric="time_to_1cm_s", **m))
        med = _stat(records, controller=name, experiment="timing", metric="step_time_us_median")
        p95 = _stat(records, controller=name, experiment="timing", metric="step_time_us_p95")
        ttr_med = float(np.median(ttr[np.isfinite(ttr)])) if np.any(np.isfinite(ttr)) else None
        lines.append(
            f"| {name} | {_fmt(float(np.median(err)))} | {_fmt(float(err.max()))} "
            f"| {int(sum(reach))}/{len(reach)} | {_fmt(ttr_med)} | {_fmt(med[0])} "
            f"| {_fmt(p95[0])} |"
        )
    red = [r for r in records if r["experiment"] == "redundancy"]
    if red:
        lines += [
            "",
            "## Redundancy (secondary task in the null space)",
            "",
            "Compatible: "
            + ("the hand orientation" if s.arm.startswith("planar") else "one joint")
            + " of the configuration the goal came from; incompatible: a full posture of "
            "another configuration. 'none': no secondary task, judged on the compatible one.",
            "",
            "| controller | secondary task | primary final error median (mm) | max (mm) | "
            "secondary error start (rad) | end median (rad) | end max (rad) |",
            "|---|---|---|---|---|---|---|",
        ]
        for name in ("true", "learned"):
            for task in ("none", "compatible", "incompatible"):
                m = dict(controller=name, experiment="redundancy", task=task)
                err = np.array(_stat(red, metric="final_error_m", **m)) * 1e3
                if not err.size:
                    continue
                sec = np.array(_stat(red, metric="secondary_error", **m))
                sec0 = np.array(_stat(red, metric="secondary_error_start", **m))
                lines.append(
                    f"| {name} | {task} | {_fmt(float(np.median(err)))} | {_fmt(float(err.max()))} "
                    f"| {_fmt(float(np.median(sec0)))} | {_fmt(float(np.median(sec)))} "
                    f"| {_fmt(float(sec.max()))} |"
                )
                if task == "incompatible":
                    po = _stat(red, metric="secondary_error_primary_only", **m)
                    lines.append(
                        f"| {name} | (posture error, primary only) | | | | "
                        f"{_fmt(float(np.median(po)))} | {_fmt(float(np.max(po)))} |"
                    )
    timing = [r for r in records if r["experiment"] == "timing"]
    lines += [
        "",
        "## Compute time per control step (all trials)",
        "",
        "| controller | median (us) | p95 (us) |",
        "|---|---|---|",
    ]
    for name in dict.fromkeys(r["controller"] for r in timing):
        med = _stat(timing, controller=name, metric="step_time_us_median")[0]
        p95 = _stat(timing, controller=name, metric="step_time_us_p95")[0]
        lines.append(f"| {name} | {_fmt(med)} | {_fmt(p95)} |")
    lines += ["", *[f"![{f}]({f})" for f in figures], ""]
    path.write_text("\n".join(lines) + "\n")
