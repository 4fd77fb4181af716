"""Motor adaptation to a force field: deviation, its decay over trials, and the after-effect.

The protocol of Shadmehr and Mussa-Ivaldi (1994), on a simulated arm: centre-out reaches to
``n_targets`` targets ``radius`` away, each along a minimum-jerk straight path of
``movement_time`` s, tracked by RMRC (true Jacobian, nominal rigid-body inverse dynamics; the
friction and the field are hidden). ``baseline`` trials without the field, ``field`` trials
with a curl field ``F = B dx`` at the hand (``strength`` N s/m), then ``after`` trials without
it again.

Controllers:

- ``fixed``: RMRC alone; its velocity loop (compliant gains, ``kv``, ``ki``) rejects the field
  only as feedback, so the hand deviates on every field trial;
- ``adaptive``: :class:`~robomodel.control.rmrc.AdaptiveRMRC`, whose residual torque model
  (I-SSGPR by default, ``partial_fit`` at ``learn_rate_hz``) learns online what the nominal
  model misses; the deviation decays over the field trials, and when the field is switched
  off the learned compensation pushes the hand the other way (the after-effect), which then
  washes out.

Per trial: ``peak_deviation_m`` (the signed largest distance of the hand from the straight
start-goal line during the movement; positive to the left of the motion), ``final_error_m``,
``field_on``; per controller the compute time of a step and of a learning update.

On the benchmark engine (:mod:`robomodel.bench.engine`) a cell is one controller's whole
protocol (:class:`AdaptationStudy`): its trials stay in one cell because the adaptive
controller learns from one trial to the next. The two cells share no random stream: the
target order comes from a generator seeded with ``seed`` alone and every trial reseeds the
environment (``seed * 10_000 + trial``), so each cell rebuilds exactly the targets and the
sensor noise that the other sees. A cell gives its records and, as arrays, the hand paths of
the trials the path figure shows.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.engine import CellOutput, run
from robomodel.bench.report import pyplot, save_figure, select, write_markdown
from robomodel.bench.specs import SEED, check, integer, number, record, settings_from_dict, string
from robomodel.bench.studies.rmrc import Progress, run_trial
from robomodel.control import registry as controller_registry
from robomodel.control.rmrc import RMRC, MinimumJerkReference, RobotKinematics
from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError
from robomodel.learners import registry
from robomodel.robots import ViscousForceField

__all__ = [
    "CONTROLLERS",
    "RESIDUAL_SETTINGS",
    "AdaptationSettings",
    "AdaptationStudy",
    "adaptation_learners",
    "residual_learner",
    "run_adaptation_bench",
]

# The study's settings of its online residual learners on [q, dq] (rad, rad/s), over the
# registry's defaults: raw units (no input normalisation for LWPR), a forgetting RLS, a
# small ISSGPR. Every other online learner runs at its registry defaults.
RESIDUAL_SETTINGS: dict[str, dict[str, Any]] = {
    "issgpr": {"n_frequencies": 100, "length_scale": 1.0, "signal_std": 1.0, "noise_std": 0.2},
    "lwpr": {"init_D": 1.0, "norm_in": 1.0, "norm_out": 1.0},
    "rls": {"forgetting": 0.999, "delta": 100.0},
}


def adaptation_learners() -> tuple[str, ...]:
    """The learners the study can adapt with: registered online static regressors."""
    return registry.names(online=True, sequence=False)


_GAIN = number(0)
# The arguments of AdaptationSettings, their types and ranges.
SCHEMA = record(
    {
        "arm": string(),
        "seed": SEED,
        "learner": string(),
        "baseline": integer(1),
        "field": integer(1),
        "after": integer(1),
        "strength": number(),
        "n_targets": integer(1),
        "radius": number(exclusive_minimum=0),
        "movement_time": number(exclusive_minimum=0),
        "duration": number(exclusive_minimum=0),
        "kp": _GAIN,
        "kv": _GAIN,
        "ki": _GAIN,
        "learn_rate_hz": number(exclusive_minimum=0, maximum=1000),
    }
)


class AdaptationSettings:
    """Every setting of the adaptation study; ``to_dict`` goes into results.json."""

    def __init__(
        self,
        arm: str = "planar-2r",
        seed: int = 0,
        learner: str = "issgpr",
        baseline: int = 16,
        field: int = 48,
        after: int = 24,
        strength: float = 13.0,
        n_targets: int = 8,
        radius: float = 0.1,
        movement_time: float = 0.6,
        duration: float = 1.0,
        kp: float = 5.0,
        kv: float = 15.0,
        ki: float = 50.0,
        learn_rate_hz: float = 100.0,
    ) -> None:
        check({k: v for k, v in locals().items() if k != "self"}, SCHEMA, "AdaptationSettings")
        if not arm.startswith("planar"):
            raise ConfigError(f"the adaptation study runs on a planar arm, not {arm!r}")
        if learner not in adaptation_learners():
            raise ConfigError(
                f"unknown learner {learner!r}; choose an online learner from "
                f"{', '.join(adaptation_learners())}"
            )
        if min(baseline, field, after) < 1:
            raise ConfigError("baseline, field and after need at least one trial each")
        if movement_time <= 0 or duration < movement_time:
            raise ConfigError("need 0 < movement_time <= duration")
        if not 0 < learn_rate_hz <= 1000:
            raise ConfigError(f"learn_rate_hz must be in (0, 1000], got {learn_rate_hz}")
        self.arm, self.seed, self.learner = arm, seed, learner
        self.baseline, self.field, self.after = int(baseline), int(field), int(after)
        self.strength, self.n_targets, self.radius = strength, n_targets, radius
        self.movement_time, self.duration = movement_time, duration
        self.kp, self.kv, self.ki, self.learn_rate_hz = kp, kv, ki, learn_rate_hz

    def to_dict(self) -> dict[str, Any]:
        return dict(vars(self))


def residual_learner(name: str, n_joints: int, seed: int) -> Any:
    """The online residual-torque learner on [q, dq] (rad, rad/s): the registry's defaults,
    then :data:`RESIDUAL_SETTINGS`."""
    if name not in adaptation_learners():
        raise ConfigError(
            f"unknown learner {name!r}; choose an online learner from "
            f"{', '.join(adaptation_learners())}"
        )
    return registry.make(name, seed, **RESIDUAL_SETTINGS.get(name, {}))


def _signed_deviation(path: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """The largest distance from the start-goal line, signed (+ left of the motion)."""
    u = (goal - start) / np.linalg.norm(goal - start)
    rel = path[:, :2] - start[:2]
    cross = u[0] * rel[:, 1] - u[1] * rel[:, 0]
    return float(cross[np.argmax(np.abs(cross))])


# The study's controllers: those of the controller registry that name it.
CONTROLLERS = controller_registry.names(study="adaptation")


@dataclass(frozen=True)
class Cell:
    """One controller's whole protocol: baseline, field and after-effect trials in order."""

    controller: str


class AdaptationStudy:
    """The adaptation study as the engine sees it: one cell per controller (see the module).

    ``progress(done, total)``, if given, is called after every trial of a cell run in this
    process (it does not travel to worker processes or Ray tasks).
    """

    name = "adaptation"

    def __init__(self, settings: AdaptationSettings, progress: Progress | None = None) -> None:
        self.settings = settings
        self.progress = progress
        self._done = 0

    def __getstate__(self) -> dict[str, Any]:
        # A worker reports nothing back: a callback (often a lambda) need not pickle.
        return {**self.__dict__, "progress": None}

    @classmethod
    def from_spec(cls, settings: Mapping[str, Any], source: str, out: Path) -> AdaptationStudy:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        return cls(settings_from_dict(AdaptationSettings, settings, source))

    def spec_dict(self) -> dict[str, Any]:
        return self.settings.to_dict()

    def cells(self) -> list[Cell]:
        return [Cell(name) for name in CONTROLLERS]

    def groups(self, cells: Sequence[Cell]) -> list[list[Cell]]:
        # Nothing expensive is shared: each cell builds its own (cheap) environment.
        return [[c] for c in cells]

    def cell_label(self, cell: Cell) -> str:
        return cell.controller

    def cell_inputs(self, cell: Cell) -> dict[str, Any]:
        # Every setting: the fixed controller's records carry the learner's name too.
        return self.settings.to_dict()

    def data_checksum(self, cell: Cell) -> str:
        return ""  # everything is simulated from the settings

    def run_cell(self, cell: Cell) -> CellOutput:
        s = self.settings
        n_trials = s.baseline + s.field + s.after
        env = _environment(s)
        ctrl = _controller(cell.controller, env, s)
        learn = cell.controller == "adaptive"
        update_times: list[float] = []
        if learn:
            # Time the learning updates: wrap observe once, outside the trial loop.
            observe = ctrl.observe

            def timed(t, state, tau):
                before = ctrl.n_updates
                start = time.perf_counter()
                observe(t, state, tau)
                if ctrl.n_updates > before:
                    update_times.append(time.perf_counter() - start)

            ctrl.observe = timed
        base = {"arm": s.arm, "seed": s.seed, "learner": s.learner}
        records: list[dict[str, Any]] = []
        arrays: dict[str, np.ndarray] = {}
        step_times: list[np.ndarray] = []
        shown = _shown_trials(s)
        for k, goal in enumerate(_goals(env, s)):
            log = run_trial(
                env,
                ctrl,
                MinimumJerkReference(env.centre, goal, s.movement_time),
                goal=goal,
                trial=k,
                learn=learn,
                seed=s.seed * 10_000 + k,
            )
            start = env.centre
            dev = _signed_deviation(log["hand"][log["t"] <= s.movement_time], start, goal)
            rec = {**base, "controller": cell.controller, "trial": k, "field_on": env.field_on(k)}
            records += [
                {**rec, "metric": "peak_deviation_m", "value": dev},
                {
                    **rec,
                    "metric": "final_error_m",
                    "value": float(np.linalg.norm(log["hand"][-1] - goal)),
                },
            ]
            if k in shown:
                arrays[f"path_{k}"] = log["hand"] - start
            step_times.append(log["step_s"])
            self._done += 1
            if self.progress:
                self.progress(self._done, len(CONTROLLERS) * n_trials)
        us = np.concatenate(step_times) * 1e6
        rec = {**base, "controller": cell.controller, "trial": None, "field_on": None}
        records += [
            {**rec, "metric": "step_time_us_median", "value": float(np.median(us))},
            {**rec, "metric": "step_time_us_p95", "value": float(np.percentile(us, 95))},
        ]
        if update_times:
            records.append(
                {
                    **rec,
                    "metric": "update_time_us_median",
                    "value": float(np.median(update_times) * 1e6),
                }
            )
        return CellOutput(records, arrays)

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None:
        s = self.settings
        paths = {
            name: {int(key.removeprefix("path_")): path for key, path in cell.items()}
            for name, cell in arrays.items()
        }
        figures = _figures(out, s, records, paths)
        write_markdown(out / "results.md", _results_md(s, records), figures)


def _environment(s: AdaptationSettings) -> ReachingEnv:
    """The reaching task: the field on from trial ``baseline`` to ``baseline + field``."""
    return ReachingEnv(
        s.arm,
        duration=s.duration,
        n_targets=s.n_targets,
        radius=s.radius,
        field=ViscousForceField.curl(s.strength),
        field_trials=(s.baseline, s.baseline + s.field),
    )


def _controller(name: str, env: ReachingEnv, s: AdaptationSettings) -> RMRC:
    """A fresh controller ``name`` (of :data:`CONTROLLERS`) for ``env``: the true Jacobian and
    the arm's rigid body, the study's gains, and the adaptive one's residual learner, learning
    at ``learn_rate_hz``."""
    entry, _ = controller_registry.parse(name, study="adaptation")
    robot = env.robot
    params: dict[str, Any] = {"kinematics": RobotKinematics(robot, env.axes), "dynamics": robot}
    params |= {"kp": s.kp, "kv": s.kv, "ki": s.ki}
    if entry.tags.learns == "online":
        params["learner"] = residual_learner(s.learner, robot.n_joints, s.seed)
        params["dt"] = env.dt
        params["learn_every"] = max(1, round(1.0 / (s.learn_rate_hz * env.dt)))
    return controller_registry.make(name, **params)


def _goals(env: ReachingEnv, s: AdaptationSettings) -> np.ndarray:
    """The goal of every trial: a fresh permutation of the targets every cycle, from a
    generator of its own, so that every controller reaches the same targets in the same order."""
    n_trials = s.baseline + s.field + s.after
    rng = np.random.default_rng(s.seed)
    cycles = -(-n_trials // len(env.goals))
    order = np.concatenate([rng.permutation(len(env.goals)) for _ in range(cycles)])[:n_trials]
    return env.goals[order]


def run_adaptation_bench(
    settings: AdaptationSettings, out: Path, progress: Progress | None = None
) -> list[dict[str, Any]]:
    """Run the protocol for the fixed and the adaptive controller; write results to ``out``.

    The study on the engine, in this process: the cells ``out`` already holds are not run
    again (see :func:`robomodel.bench.engine.run` for the other engines and options).
    Returns the records of every cell that finished.
    """
    summary = run(AdaptationStudy(settings, progress), Path(out), show_progress=False)
    return summary.records


def _shown_trials(s: AdaptationSettings) -> dict[int, str]:
    b, f = s.baseline, s.baseline + s.field
    return {
        b - 1: "last baseline",
        b: "first field",
        f - 1: "last field",
        f: "first after-effect",
    }


def _curve(records, name: str, metric: str = "peak_deviation_m") -> tuple[np.ndarray, np.ndarray]:
    rows = select(records, controller=name, metric=metric)
    return np.array([r["trial"] for r in rows]), np.array([r["value"] for r in rows])


def _phases(s: AdaptationSettings) -> dict[str, range]:
    b, f = s.baseline, s.baseline + s.field
    n = f + s.after
    return {
        "baseline (last 8)": range(max(0, b - 8), b),
        "field, first 8": range(b, min(f, b + 8)),
        "field, last 8": range(max(b, f - 8), f),
        "after-effect, first 8": range(f, min(n, f + 8)),
        "after, last 8": range(max(f, n - 8), n),
    }


def _figures(out: Path, s: AdaptationSettings, records, paths) -> list[str]:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, name in enumerate(CONTROLLERS):
        trials, dev = _curve(records, name)
        ax.plot(trials, np.abs(dev) * 100, "o-", ms=3, color=f"C{i}", label=name)
    ax.axvspan(s.baseline - 0.5, s.baseline + s.field - 0.5, color="0.9", label="field on")
    ax.set_xlabel("trial")
    ax.set_ylabel("|peak deviation from the straight line| (cm)")
    ax.set_title(f"{s.arm}: curl field {s.strength:g} N s/m, residual learner {s.learner}")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out / "adaptation.png", dpi=120)
    shown = _shown_trials(s)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), sharex=True, sharey=True)
    for ax, name in zip(axes, CONTROLLERS, strict=True):
        for j, (k, label) in enumerate(shown.items()):
            if k in paths.get(name, {}):
                p = paths[name][k] * 100
                ax.plot(p[:, 0], p[:, 1], color=f"C{j}", label=f"trial {k}: {label}")
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("x (cm, from the start)")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("y (cm)")
    if axes[1].get_legend_handles_labels()[0]:  # none when the adaptive cell failed
        axes[1].legend(fontsize=7)
    fig.suptitle("hand paths (the target of each shown trial is drawn by the env's order)")
    fig.tight_layout()
    save_figure(fig, out / "adaptation_paths.png", dpi=120)
    return ["adaptation.png", "adaptation_paths.png"]


def _results_md(s: AdaptationSettings, records) -> list[str]:
    """The lines of results.md (the figures' links follow them)."""
    lines = [
        f"# Force-field adaptation on {s.arm} (seed {s.seed})",
        "",
        f"{s.baseline} baseline, {s.field} field ({s.strength:g} N s/m curl) and {s.after} "
        f"after-effect trials; {s.n_targets} targets {s.radius * 100:g} cm away, minimum-jerk "
        f"paths of {s.movement_time:g} s; gains kp {s.kp:g} 1/s, kv {s.kv:g} 1/s, "
        f"ki {s.ki:g} 1/s^2; residual learner {s.learner} at {s.learn_rate_hz:g} Hz.",
        "",
        "| phase | fixed: mean signed peak deviation (cm) | adaptive (cm) |",
        "|---|---|---|",
    ]
    curves = {name: dict(zip(*_curve(records, name), strict=True)) for name in CONTROLLERS}

    def mean_cm(name: str, trials: range) -> str:
        if not all(k in curves[name] for k in trials):
            return "-"  # its cell failed: no value
        return f"{np.mean([curves[name][k] for k in trials]) * 100:+.2f}"

    for phase, trials in _phases(s).items():
        lines.append(f"| {phase} | {mean_cm('fixed', trials)} | {mean_cm('adaptive', trials)} |")
    lines += ["", "| controller | metric | value |", "|---|---|---|"]
    for r in records:
        if r["trial"] is None:
            lines.append(f"| {r['controller']} | {r['metric']} | {r['value']:.3g} |")
    return lines
