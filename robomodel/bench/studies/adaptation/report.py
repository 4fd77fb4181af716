"""Tables and figures of the adaptation study (robomodel.bench.studies.adaptation).

Both read what the study's cells give: the records, and per controller the hand paths
(relative to the start) of the trials :func:`shown_trials` names.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robomodel.bench.report import pyplot, save_figure, select
from robomodel.bench.studies.adaptation.spec import CONTROLLERS, AdaptationSettings

__all__ = ["results_md", "shown_trials", "write_figures"]


def shown_trials(s: AdaptationSettings) -> dict[int, str]:
    """The trials whose hand paths the path figure shows, with what each one is."""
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


def write_figures(out: Path, s: AdaptationSettings, records, paths) -> list[str]:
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
    shown = shown_trials(s)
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


def results_md(s: AdaptationSettings, records) -> list[str]:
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
