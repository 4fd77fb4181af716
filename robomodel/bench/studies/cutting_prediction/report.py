"""The cutting-prediction study's table and figure, from its records."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _table(records: list[dict[str, Any]], models: Sequence[str], note: str) -> str:
    def val(model: str, h: float, metric: str) -> float:
        for r in records:
            if r["model"] == model and abs(r["horizon_s"] - h) < 1e-9 and r["metric"] == metric:
                return r["value"]
        return float("nan")

    lines = [
        "# Cutting: prediction of future knife positions",
        "",
        note,
        "",
        "| model | 0.1 s (mm) | 0.25 s (mm) | 0.5 s (mm) | 95 % interval at 0.5 s (mm) "
        "| predict (ms / window) | fit (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in models:
        fit_s = next(
            (r["value"] for r in records if r["model"] == m and r["metric"] == "fit_seconds"),
            float("nan"),
        )
        lines.append(
            f"| {m} | {val(m, 0.1, 'mean_l2_mm'):.2f} | {val(m, 0.25, 'mean_l2_mm'):.2f} "
            f"| {val(m, 0.5, 'mean_l2_mm'):.2f} | {val(m, 0.5, 'ci95_low_mm'):.2f}-"
            f"{val(m, 0.5, 'ci95_high_mm'):.2f} | {1000 * val(m, 0.5, 'predict_seconds'):.3f} "
            f"| {fit_s:.1f} |"
        )
    lines += [
        "",
        "Mean L2 distance between predicted and true knife position; the 95 % interval is the "
        "2.5-97.5 percentile range of the distance over the test windows (as in the study).",
    ]
    return "\n".join(lines) + "\n"


def _figure(records: list[dict[str, Any]], models: Sequence[str], path: Path) -> Path:
    from robomodel.bench.report import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m in models:
        rs = sorted(
            (r for r in records if r["model"] == m and r["metric"] == "mean_l2_mm"),
            key=lambda r: r["horizon_s"],
        )
        ours = m.startswith("deepmpc")  # solid and thick; the baselines dashed (colours repeat)
        ax.plot(
            [r["horizon_s"] for r in rs],
            [r["value"] for r in rs],
            "-" if ours else "--",
            lw=2.2 if ours else 1.3,
            label=m,
        )
    ax.set_xlabel("prediction horizon (s)")
    ax.set_ylabel("mean L2 error (mm)")
    ax.set_xlim(0.0, 0.5)
    ax.set_title("Cutting: error of predicted knife position vs horizon")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)
