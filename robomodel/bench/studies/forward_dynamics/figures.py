"""PNG figures of a study: convergence, horizons and timing (Figs. 4-7 of the study)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.report import file_stem, pyplot, save_figure, select

__all__ = ["write_figures"]

plt = pyplot()


def _series(records, dataset, protocol, metric, target, x_field):
    """{learner: (x, mean over folds, std over folds)} of joint-averaged records."""
    acc: dict[str, dict[float, list[float]]] = {}
    rows = select(
        records, dataset=dataset, protocol=protocol, metric=metric, target=target, joint=None
    )
    for r in rows:
        value = np.inf if r["value"] is None else r["value"]
        acc.setdefault(r["learner"], {}).setdefault(r[x_field], []).append(value)
    out = {}
    for learner, by_x in acc.items():
        xs = sorted(by_x)
        vals = [np.asarray(by_x[x], dtype=float) for x in xs]
        out[learner] = (
            np.array(xs),
            np.array([v.mean() for v in vals]),
            np.array([v.std() for v in vals]),
        )
    return out


# Values above this are drawn at the top edge: a diverged rollout (1e100 or inf)
# would otherwise squash every other curve, or overflow the log axis.
_CEILING = 1e4


def _plot(ax, series, titles, scale=1.0):
    for learner, (x, mean, std) in series.items():
        label = titles.get(learner, learner)
        y = np.minimum(np.nan_to_num(mean * scale, nan=_CEILING, posinf=_CEILING), _CEILING)
        if np.any(y >= _CEILING):
            label += " (capped: diverged)"
        ax.plot(x, y, marker="o", ms=3, label=label)
        ok = np.isfinite(mean) & np.isfinite(std) & (mean * scale < _CEILING)
        # The band is the spread over folds, clipped positive for the log axis.
        low = np.maximum((mean - std) * scale, y / 10)
        high = np.minimum((mean + std) * scale, _CEILING)
        ax.fill_between(x[ok], low[ok], high[ok], alpha=0.15)


def _line_figure(series, path, titles, title, xlabel, ylabel, scale=1.0, logx=False) -> Path:
    """One log-y panel of learner curves, saved as PNG."""
    fig, ax = plt.subplots(figsize=(6, 4))
    _plot(ax, series, titles, scale=scale)
    if logx:
        ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)


def write_figures(
    records: list[dict[str, Any]], out: Path, titles: Mapping[str, str] | None = None
) -> list[Path]:
    """Write every figure the records allow into ``out``; return their paths.

    ``titles`` maps a learner's name to its legend entry (the name itself if absent).
    """
    titles = titles or {}
    written = []
    datasets = sorted({r["dataset"] for r in records})
    for dataset in datasets:
        conv = {
            (kind, target): _series(
                records, dataset, "convergence", f"nmse_{kind}", target, "n_train"
            )
            for kind in ("one-step", "rollout")
            for target in ("position", "velocity")
        }
        if any(conv.values()):
            fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
            for ax, ((kind, target), series) in zip(axes.flat, conv.items(), strict=True):
                _plot(ax, series, titles)
                ax.set_yscale("log")
                ax.set_title(f"{kind}, {target}")
                ax.set_ylabel("nMSE")
                ax.grid(True, which="both", alpha=0.3)
            for ax in axes[1]:
                ax.set_xlabel("training trajectories")
            axes[0, 0].legend(fontsize=8)
            fig.suptitle(f"{dataset}: convergence on one fixed test trajectory")
            fig.tight_layout()
            path = out / f"{file_stem(dataset)}_convergence.png"
            written.append(save_figure(fig, path, dpi=120))
        hor = _series(records, dataset, "horizons", "error_m", "operational", "horizon")
        if hor:
            written.append(
                _line_figure(
                    hor,
                    out / f"{file_stem(dataset)}_horizons.png",
                    titles,
                    title=f"{dataset}: operational-space error against horizon",
                    xlabel="prediction horizon (steps)",
                    ylabel="end-effector position error (mm)",
                    scale=1e3,
                )
            )
        tim = _series(records, dataset, "timing", "seconds_per_update", "model", "n_train")
        if tim:
            written.append(
                _line_figure(
                    tim,
                    out / f"{file_stem(dataset)}_timing.png",
                    titles,
                    title=f"{dataset}: cost of one update",
                    xlabel="training samples seen",
                    ylabel="seconds per model update",
                    logx=True,
                )
            )
    return written
