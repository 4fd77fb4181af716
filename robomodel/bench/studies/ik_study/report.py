"""The IK study's tables and figure, ours beside the study's numbers."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from robomodel.bench.report import first, fmt, pyplot, save_figure, write_markdown
from robomodel.bench.reported import IK_STUDY_REPORTED, IK_STUDY_SOURCE
from robomodel.bench.studies.ik_study.spec import (
    CURRICULA,
    ENCODINGS,
    NETWORKS,
    SCALERS,
    IkStudySpec,
)

_TITLES = {
    "encoding": "Table 2: orientation encodings (SimpleMlp, {small} samples, not normalised)",
    "scaler": "Table 3: normalisations (SimpleMlp, quaternions, {small} samples)",
    "network": "Table 4: the six networks ({n} samples, quaternions, robust scaling)",
    "curriculum": "Table 5: curricula (SimpleMlp, {parts} nested parts, {n} samples)",
}


# Four significant digits in g notation (0.008888, 2.756e+04), as the study's tables print.
_g4 = partial(fmt, digits=4, fixed_range=None)


def write_tables(records: list[dict], spec: IkStudySpec, path: Path) -> None:
    """results.md: each of the study's tables, ours beside the study's numbers."""
    lines = [
        "# The TIAGo deep-learning IK study, reproduced",
        "",
        f"Study: {IK_STUDY_SOURCE}. Ours: {spec.samples_small:,} / {spec.samples:,} samples "
        f"(the study: 10,000 / 100,000), at most {spec.max_epochs} epochs (the study: 500), "
        f"caps {spec.epoch_caps} epochs and {spec.train_caps} training samples; seed "
        f"{spec.seed}. MSE: ours over joints scaled to [-1, 1] by the limits, the study's "
        "over its normalised outputs (trends compare, values do not). Orientation: the "
        "quaternion pseudometric min(|q1 - q2|, |q1 + q2|).",
        "",
    ]
    variants = {
        "encoding": ENCODINGS,
        "scaler": SCALERS,
        "network": NETWORKS,
        "curriculum": CURRICULA,
    }
    for table, names in variants.items():
        if table not in spec.tables:
            continue
        title = _TITLES[table].format(
            small=f"{spec.samples_small:,}", n=f"{spec.samples:,}", parts=spec.curriculum_parts
        )
        lines += [
            f"## {title}",
            "",
            "| variant | MSE | study | position error (m) | study | orientation | study "
            "| angle (rad) | epochs | train s |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for v in names:
            ours = {
                m: first(records, table=table, variant=v, metric=m)
                for m in ("mse", "position_error_m", "orientation", "orientation_error_rad")
            }
            if ours["mse"] is None:
                continue
            study = IK_STUDY_REPORTED.get((table, v), {})
            r = ours["mse"]
            lines.append(
                f"| {v} | {_g4(r['value'])} | {_g4(study.get('mse'))} "
                f"| {_g4(ours['position_error_m']['value'])} "
                f"| {_g4(study.get('position_error_m'))} "
                f"| {_g4(ours['orientation']['value'])} | {_g4(study.get('orientation'))} "
                f"| {_g4(ours['orientation_error_rad']['value'])} | {r['epochs']} "
                f"| {r['train_seconds']:.0f} |"
            )
        lines.append("")
    if "classic" in spec.tables:
        lines += [
            f"## Table 6: networks against classic solvers ({spec.samples:,} samples; the test "
            "poses)",
            "",
            "NR and LM start at all joints 0 (clipped into the limits), as the study's KDL "
            "solvers; failures: poses not within 1e-5 m and 1e-5 rad (TRAC-IK's test). The "
            "study does not size its test set (its text says ~13 % failures, its table 9456).",
            "",
            "| method | joint MSE (rad^2) | study | failures | study | of poses | success 1 mm "
            "| position error (m) | seconds | study |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        methods = [r["method"] for r in records if r["table"] == "classic"]
        for m in dict.fromkeys(methods):
            row = {r["metric"]: r for r in records if r["table"] == "classic" and r["method"] == m}
            study = IK_STUDY_REPORTED.get(("classic", m), {})
            lines.append(
                f"| {m} | {_g4(row['joint_mse']['value'])} | {_g4(study.get('joint_mse'))} "
                f"| {row['failures']['value']} | {_g4(study.get('failures'))} "
                f"| {row['failures']['n_poses']} | {_g4(row['success_rate_1mm']['value'])} "
                f"| {_g4(row['position_error_m']['value'])} "
                f"| {_g4(row['seconds_total']['value'])} | {_g4(study.get('seconds_total'))} |"
            )
        lines.append("")
    write_markdown(path, lines)


def write_figure(records: list[dict], path: Path) -> None:
    """Mean position error per variant of Tables 2-5, ours beside the study's."""
    plt = pyplot()
    tables = [
        t
        for t in ("encoding", "scaler", "network", "curriculum")
        if t in {r["table"] for r in records}
    ]
    if not tables:
        return
    fig, axes = plt.subplots(1, len(tables), figsize=(4.2 * len(tables), 3.6), squeeze=False)
    for ax, table in zip(axes[0], tables, strict=True):
        rows = [r for r in records if r["table"] == table and r["metric"] == "position_error_m"]
        names = [r["variant"] for r in rows]
        x = np.arange(len(names))
        study = [
            IK_STUDY_REPORTED.get((table, n), {}).get("position_error_m", np.nan) for n in names
        ]
        ax.bar(x - 0.2, [r["value"] for r in rows], 0.4, label="ours")
        ax.bar(x + 0.2, study, 0.4, label="study")
        ax.set_xticks(x, names, rotation=40, ha="right", fontsize=8)
        ax.set_title(table)
        ax.set_ylabel("mean position error (m)")
    axes[0][0].legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
