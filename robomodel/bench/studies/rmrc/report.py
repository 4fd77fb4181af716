"""Tables and figures of the RMRC study (robomodel.bench.studies.rmrc).

Both read what the study's cells give: the records, and per cell its arrays
(``reaching/NAME``: ``t_SET``, ``distance_SET``, the median distance to the goal over the
goal set's trials, and ``hand_SET_K``, the hand paths of the first :data:`SHOWN_PATHS`
goals; ``redundancy/NAME``: ``t_TASK``, ``primary_TASK``, ``secondary_TASK``, the median
errors with each secondary task).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.report import fmt, pyplot, save_figure, values
from robomodel.bench.studies.rmrc.spec import RMRCSettings
from robomodel.envs import ReachingEnv

__all__ = ["SHOWN_PATHS", "results_md", "write_figures"]

# Figures draw the hand paths of this many goals per goal set.
SHOWN_PATHS = 8


def write_figures(
    out: Path,
    settings: RMRCSettings,
    env: ReachingEnv,
    goals: dict[str, list[tuple[np.ndarray, np.ndarray]]],
    records: list[dict[str, Any]],
    arrays: dict[str, dict[str, np.ndarray]],
) -> list[str]:
    """Every figure of the finished cells; the names of the files written. ``env``: the
    reaching task of the run; ``goals``: its test goals, (goal, configuration) per goal set."""
    written = []
    for goal_set in settings.goal_sets:
        suffix = "" if goal_set == settings.goal_sets[0] else f"_{goal_set}"
        reaching = {
            name: arrays[f"reaching/{name}"]
            for name in settings.controller_names()
            if f"t_{goal_set}" in arrays.get(f"reaching/{name}", {})
        }
        if reaching:
            written += _reaching_figures(
                out, settings, env, goals[goal_set], goal_set, suffix, reaching
            )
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
    env: ReachingEnv,
    goals: list[tuple[np.ndarray, np.ndarray]],
    goal_set: str,
    suffix: str,
    reaching: dict[str, dict[str, np.ndarray]],
) -> list[str]:
    """The hand paths and the median task error over time of one goal set."""
    plt = pyplot()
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


def results_md(records, settings: RMRCSettings) -> list[str]:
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
