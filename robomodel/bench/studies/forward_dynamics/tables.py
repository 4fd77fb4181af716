"""Markdown tables of a study's records, in the layout of the PC-ESN++ paper."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from robomodel.bench.report import fmt, markdown_row, markdown_table, select, write_markdown
from robomodel.bench.reported import PCESN_STUDY_REPORTED, PCESN_STUDY_SOURCE

__all__ = ["render_tables", "summarise", "write_tables"]


class TableSpec(Protocol):
    """What the tables read of a study's spec (a forward-dynamics ``StudySpec``); also its
    ``preset``, ``folds``, ``segments`` and ``segment_seconds`` where it has them."""

    @property
    def datasets(self) -> Sequence[str]: ...

    @property
    def learners(self) -> Sequence[str]: ...


def _scope(spec: TableSpec) -> list[str]:
    """What part of the study ran, where it is not all of it: the preset, the test folds
    (a subset: the statistics are over those folds only), the segments."""
    lines = []
    preset = getattr(spec, "preset", None)
    if preset == "full":
        lines.append("Preset: full (`--preset full`, the whole study).")
    elif preset:
        lines.append(
            f"Preset: {preset} (`--preset {preset}`; `--preset full` runs the whole study)."
        )
    count, seconds = getattr(spec, "segments", None), getattr(spec, "segment_seconds", None)
    unit, units = "trajectory", "trajectories"
    if count is not None or seconds is not None:
        piece = f"pieces of {seconds:g} s" if count is None else f"{count} pieces of equal length"
        lines.append(
            f"Folds are segments: each recording is cut into {piece}, and each piece is "
            "held out in turn (leave-one-segment-out)."
        )
        unit, units = "segment", "segments"
    folds = getattr(spec, "folds", None)
    if folds is not None:
        lines.append(
            f"Test folds: {units if len(folds) > 1 else unit} {', '.join(map(str, folds))} of "
            f"each data set only, each trained on all the other {units}; means, standard "
            f"deviations and medians are over these folds, where the full study tests every "
            f"{unit}."
        )
    return lines


def summarise(records: Iterable[dict[str, Any]], **match: Any) -> dict[tuple, list[float]]:
    """Fold values of the joint-averaged records that match, keyed by the other fields."""
    groups: dict[tuple, list[float]] = defaultdict(list)
    for r in select(records, **{**match, "joint": None}):
        value = r["value"]
        value = float("inf") if value is None else value
        groups[
            (r["dataset"], r["learner"], r["target"], r.get("horizon"), r.get("n_train"))
        ].append(value)
    return groups


def _mean_std(values: list[float] | None) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        return float("inf"), float("inf")
    with np.errstate(over="ignore", invalid="ignore"):
        return float(arr.mean()), float(arr.std())


def _accuracy_table(
    records, spec: TableSpec, dataset: str, protocol: str, titles: Mapping[str, str]
) -> list[str]:
    stats = summarise(records, protocol=protocol, dataset=dataset, metric="nmse")
    lines = [
        "| learner | position mean | std | median | velocity mean | std | median "
        "| folds | reported position | reported velocity |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for learner in spec.learners:
        pos = stats.get((dataset, learner, "position", None, None))
        vel = stats.get((dataset, learner, "velocity", None, None))
        if pos is None and vel is None:
            continue
        pm, ps = _mean_std(pos)
        vm, vs = _mean_std(vel)
        pmed = float(np.median(pos)) if pos else None
        vmed = float(np.median(vel)) if vel else None
        # The study had one PC-ESN++ for both protocols; our simulator variant is compared to it.
        reported = PCESN_STUDY_REPORTED.get((dataset, learner.removesuffix("-sim"), protocol), {})
        lines.append(
            f"| {titles.get(learner, learner)} | {fmt(pm)} | {fmt(ps)} | {fmt(pmed)} "
            f"| {fmt(vm)} | {fmt(vs)} | {fmt(vmed)} | {len(pos or vel)} "
            f"| {fmt(reported.get('position'))} "
            f"| {fmt(reported.get('velocity'))} |"
        )
    return lines


def _by_column_table(
    records, spec, dataset, protocol, metric, column, target, titles, scale=1.0
) -> list[str]:
    stats = summarise(records, protocol=protocol, dataset=dataset, metric=metric)
    keys = sorted({k[3] if column == "horizon" else k[4] for k in stats if k[2] == target})
    if not keys:
        return []
    lines = markdown_table(["learner", *map(str, keys)], [])
    for learner in spec.learners:
        row = []
        for k in keys:
            key = (
                (dataset, learner, target, k, None)
                if column == "horizon"
                else (dataset, learner, target, None, k)
            )
            mean, _ = _mean_std(stats.get(key))
            row.append(fmt(None if mean is None else mean * scale))
        if any(v != "-" for v in row):
            lines.append(markdown_row([titles.get(learner, learner), *row]))
    return lines


def _timing_table(records, spec, dataset, titles) -> list[str]:
    rows = select(records, protocol="timing", dataset=dataset)
    if not rows:
        return []
    sizes = sorted({r["n_train"] for r in rows})
    lines = markdown_table(["learner", "update", *(f"n={n}" for n in sizes), "max/min"], [])
    per_learner: dict[str, dict[int, float]] = defaultdict(dict)
    mode: dict[str, str] = {}
    for r in rows:
        per_learner[r["learner"]][r["n_train"]] = r["value"]
        mode[r["learner"]] = r.get("update", "")
    for learner in spec.learners:
        if learner not in per_learner:
            continue
        values = per_learner[learner]
        cells_ = [fmt(values[n] * 1e6) if n in values else "-" for n in sizes]
        spread = max(values.values()) / min(values.values())
        lines.append(
            markdown_row([titles.get(learner, learner), mode[learner], *cells_, f"{spread:.2f}"])
        )
    online = {k: v for k, v in per_learner.items() if mode.get(k) == "online"}
    notes = []
    for learner, values in online.items():
        rate = 1.0 / float(np.mean(list(values.values())))
        notes.append(f"{titles.get(learner, learner)}: {rate:,.0f} updates/s")
    if "pcesn" in online and "reservoirpy" in online:
        ratio = np.mean(list(online["reservoirpy"].values())) / np.mean(
            list(online["pcesn"].values())
        )
        notes.append(f"PC-ESN++ is {ratio:.1f}x the speed of ReservoirPy's RLS readout")
    return [*lines, "", "Online updates: " + "; ".join(notes) + "." if notes else ""]


def render_tables(
    records: list[dict[str, Any]],
    spec: TableSpec,
    machine: str = "",
    titles: Mapping[str, str] | None = None,
) -> str:
    """The Markdown report of a study.

    ``titles`` maps a learner's name to the title its rows show (the name itself if absent).
    """
    titles = titles or {}
    out = [
        "# Forward dynamics: PC-ESN++ against GP, LWBR and the trivial baselines",
        "",
        "nMSE = MSE / variance of the test trajectory's target, per joint, averaged over "
        "joints; mean, standard deviation and median over leave-one-trajectory-out folds "
        "(a joint that barely moves in its test trajectory can make one fold's nMSE large); "
        "inf marks a rollout that overflowed. "
        f"Reported columns: {PCESN_STUDY_SOURCE}; they are the study's numbers, not ours.",
    ]
    if machine:
        out += ["", f"Machine: {machine}."]
    scope = _scope(spec)
    if scope:
        out += ["", " ".join(scope)]
    datasets = [d for d in spec.datasets if any(r["dataset"] == d for r in records)]
    for dataset in datasets:
        out += ["", f"## {dataset}"]
        for protocol, title in (
            ("one-step", "One-step prediction (Tables II-III)"),
            ("rollout", "Full-trajectory rollout from the first state (Tables IV-V)"),
        ):
            table = _accuracy_table(records, spec, dataset, protocol, titles)
            if len(table) > 2:
                out += ["", f"### {title}", "", *table]
        for target in ("position", "velocity"):
            for kind in ("one-step", "rollout"):
                table = _by_column_table(
                    records, spec, dataset, "convergence", f"nmse_{kind}", "n_train", target, titles
                )
                if table:
                    out += [
                        "",
                        f"### Convergence: {kind} {target} nMSE against training trajectories "
                        "(Figs. 4-5)",
                        "",
                        *table,
                    ]
        table = _by_column_table(
            records,
            spec,
            dataset,
            "horizons",
            "error_m",
            "horizon",
            "operational",
            titles,
            scale=1e3,
        )
        if table:
            out += [
                "",
                "### End-effector position error (mm) against prediction horizon (Fig. 6)",
                "",
                *table,
            ]
        table = _timing_table(records, spec, dataset, titles)
        if table:
            out += [
                "",
                "### Microseconds per model update against samples seen (Fig. 7)",
                "",
                "online: one `partial_fit` of one sample (the median of 500 timed in a row); "
                "refit: a memory-based learner refits on all n samples it has.",
                "",
                *table,
            ]
    return "\n".join(out) + "\n"


def write_tables(
    records: list[dict[str, Any]],
    spec: TableSpec,
    path: Path,
    titles: Mapping[str, str] | None = None,
) -> None:
    """Write :func:`render_tables` of the records, with the machine that runs this, to ``path``."""
    from robomodel.bench.engine import machine_info

    info = machine_info()
    machine = f"{info['cpu']}, {info['cores']} cores, Python {info['python']}"
    write_markdown(path, render_tables(records, spec, machine, titles))
