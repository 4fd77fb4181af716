"""The cutting-control study's tables and figure, from its records and tuned settings."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.report import pyplot, save_figure, values
from robomodel.collect.cutting import SUCCESS


def hardest_classes(records: list[dict[str, Any]], n: int = 4) -> list[str]:
    """The ``n`` classes where the tuned stiffness controller's mean cutting rate is lowest
    (the study's "four materials for which stiffness control gave the weakest results")."""
    rates: dict[str, list[float]] = {}
    for r in records:
        if r["controller"] == "tuned" and r["metric"] == "cut_rate_cm_s":
            rates.setdefault(r["class"], []).append(r["value"])
    return sorted(rates, key=lambda c: float(np.mean(rates[c])))[:n]


def summarise(
    records: list[dict[str, Any]], controllers: Sequence[str], classes: Sequence[str]
) -> dict[str, dict[str, dict[str, float]]]:
    """controller -> class -> {mean, std of the rate, success fraction, n}."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for ctl in controllers:
        for c in classes:
            rate = values(records, controller=ctl, metric="cut_rate_cm_s", **{"class": c})
            succ = values(records, controller=ctl, metric="success", **{"class": c})
            if rate:
                out.setdefault(ctl, {})[c] = {
                    "mean": float(np.mean(rate)),
                    "std": float(np.std(rate)),
                    "success": float(np.mean(succ)),
                    "n": float(len(rate)),
                }
    return out


def _failure_table(records: list[dict[str, Any]], controllers: Sequence[str]) -> list[str]:
    """Why the trials failed, per controller (a trial may fail for several reasons)."""
    trials: dict[tuple[str, str, int], dict[str, float]] = {}
    for r in records:
        trials.setdefault((r["controller"], r["class"], r["trial"]), {})[r["metric"]] = r["value"]
    lines = [
        "Failures over all classes (a trial may count in several columns):",
        "",
        "| controller | trials | failed | not through in time | split | board hit > "
        f"{SUCCESS['max_impact_speed']:g} m/s | blade > {100 * SUCCESS['max_excursion']:g} cm "
        "off the sawing centre |",
        "|---|---|---|---|---|---|---|",
    ]
    for ctl in controllers:
        t = [v for k, v in trials.items() if k[0] == ctl]
        if not t:
            continue
        late = sum(v["through"] < 1 or v["seconds"] > SUCCESS["max_seconds"] for v in t)
        # No impact speed (NaN, or null as stored): the knife never hit the board.
        fast = sum(np.nan_to_num(_number(v["impact_speed_m_s"]), nan=0.0)
                   > SUCCESS["max_impact_speed"] for v in t)  # fmt: skip
        wide = sum(v["excursion_cm"] > 100 * SUCCESS["max_excursion"] for v in t)
        lines.append(
            f"| {ctl} | {len(t)} | {sum(v['success'] < 1 for v in t)} | {late} "
            f"| {sum(v['split'] > 0 for v in t)} | {fast} | {wide} |"
        )
    return lines


def _table(
    records: list[dict[str, Any]],
    controllers: Sequence[str],
    classes: Sequence[str],
    settings: dict[str, Any],
    note: str,
) -> str:
    s = summarise(records, controllers, classes)
    lines = [
        "# Cutting: cutting rate of stiffness controllers and DeepMPC",
        "",
        note,
        "",
        "Mean cutting rate in cm/s ± standard deviation over the trials (successful trials / "
        "trials).",
        "",
        "| class | " + " | ".join(controllers) + " |",
        "|---" * (len(controllers) + 1) + "|",
    ]
    for c in classes:
        cells = []
        for ctl in controllers:
            v = s.get(ctl, {}).get(c)
            if v is None:
                cells.append("-")
                continue
            n_ok = round(v["success"] * v["n"])
            cells.append(f"{v['mean']:.2f} ± {v['std']:.2f} ({n_ok}/{int(v['n'])})")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    hard = hardest_classes(records)
    if hard:
        lines += ["", f"Four hardest classes (lowest tuned-stiffness rate): {', '.join(hard)}.", ""]
        lines += ["| controller | mean rate on the four (cm/s) | success | × generic |",
                  "|---|---|---|---|"]  # fmt: skip
        g = np.mean([s["generic"][c]["mean"] for c in hard]) if "generic" in s else np.nan
        for ctl in controllers:
            if ctl not in s or not all(c in s[ctl] for c in hard):
                continue
            m = float(np.mean([s[ctl][c]["mean"] for c in hard]))
            ok = float(np.mean([s[ctl][c]["success"] for c in hard]))
            lines.append(f"| {ctl} | {m:.2f} | {ok:.0%} | {m / g:.2f} |")
    lines += ["", *_failure_table(records, controllers)]
    lines += ["", "Stiffness settings [cut rate m/s, sawing speed m/s, kx N/m, kz N/m]:", ""]
    lines.append(f"- generic: {_or_dash(settings['generic'])}")
    for c in classes:  # "-": the cell that tunes it failed
        lines.append(
            f"- {c}: tuned {_or_dash(settings['tuned'].get(c))}, category "
            f"{_or_dash(settings['categories'].get(c))} {_or_dash(settings['cluster'].get(c))}"
        )
    return "\n".join(lines) + "\n"


def _number(value: float | None) -> float:
    return np.nan if value is None else value


def _or_dash(value: Any) -> str:
    return "-" if value is None else str(value)


def _figure(
    records: list[dict[str, Any]], controllers: Sequence[str], classes: Sequence[str], path: Path
) -> Path:
    plt = pyplot()
    s = summarise(records, controllers, classes)
    colours = {"generic": "tab:red", "cluster": "tab:blue", "tuned": "tab:purple",
               "saw-guarded": "tab:gray", "deepmpc": "tab:green",
               "deepmpc-unguarded": "tab:olive"}  # fmt: skip
    fig, ax = plt.subplots(figsize=(10, 4.5))
    width = 0.8 / max(len(controllers), 1)
    x = np.arange(len(classes))
    for j, ctl in enumerate(controllers):
        mean = [s.get(ctl, {}).get(c, {}).get("mean", np.nan) for c in classes]
        std = [s.get(ctl, {}).get(c, {}).get("std", np.nan) for c in classes]
        ax.bar(x + (j - (len(controllers) - 1) / 2) * width, mean, width, yerr=std, capsize=2,
               label=ctl, color=colours.get(ctl))  # fmt: skip
    ax.set_xticks(x, classes, rotation=30, ha="right")
    ax.set_ylabel("cutting rate (cm/s)")
    ax.set_title("Cutting rate per class: mean ± std over trials")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)
