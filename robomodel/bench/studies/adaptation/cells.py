"""The adaptation study on the benchmark engine (robomodel.bench.studies.adaptation): one
cell per controller, the reaching task, the controllers and the trials they run."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.engine import CellOutput, run
from robomodel.bench.report import write_markdown
from robomodel.bench.specs import FromSettings
from robomodel.bench.studies.adaptation.report import results_md, shown_trials, write_figures
from robomodel.bench.studies.adaptation.spec import (
    CONTROLLERS,
    AdaptationSettings,
    adaptation_learners,
)
from robomodel.bench.studies.rmrc import Progress, run_trial
from robomodel.control import registry as controller_registry
from robomodel.control.rmrc import RMRC, MinimumJerkReference, RobotKinematics
from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError
from robomodel.learners import registry
from robomodel.robots import ViscousForceField

__all__ = [
    "RESIDUAL_SETTINGS",
    "AdaptationStudy",
    "Cell",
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


@dataclass(frozen=True)
class Cell:
    """One controller's whole protocol: baseline, field and after-effect trials in order."""

    controller: str


class AdaptationStudy(FromSettings):
    """The adaptation study as the engine sees it: one cell per controller (see the module).

    ``progress(done, total)``, if given, is called after every trial of a cell run in this
    process (it does not travel to worker processes or Ray tasks).
    """

    settings_class = AdaptationSettings

    name = "adaptation"

    def __init__(self, settings: AdaptationSettings, progress: Progress | None = None) -> None:
        self.settings = settings
        self.progress = progress
        self._done = 0

    def __getstate__(self) -> dict[str, Any]:
        # A worker reports nothing back: a callback (often a lambda) need not pickle.
        return {**self.__dict__, "progress": None}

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
        shown = shown_trials(s)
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
        figures = write_figures(out, s, records, paths)
        write_markdown(out / "results.md", results_md(s, records), figures)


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
