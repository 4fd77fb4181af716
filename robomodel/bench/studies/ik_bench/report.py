"""The IK bench's table and figure, from its records and the cells' errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.report import pyplot, save_figure, select, write_markdown
from robomodel.bench.studies.ik_bench.spec import IkBenchSpec


def write_tables(records: list[dict[str, Any]], spec: IkBenchSpec, path: Path) -> None:
    """results.md: one row a solver (a dash where its cell failed), and what the columns mean."""
    columns = (
        "n_poses",
        "success_rate",
        "failures",
        "success_rate_1mm",
        "position_error_m_median",
        "orientation_error_rad_mean",
        "joint_mse",
        "solves_per_second",
        "solves_per_cpu_second",
    )
    lines = [
        f"# IK solvers on {spec.n_poses} random reachable {spec.robot} poses (seed {spec.seed})",
        "",
        "| solver | workers | " + " | ".join(columns) + " |",
        "|---" * (len(columns) + 2) + "|",
    ]
    missing = []
    for name in spec.solvers:
        rows = select(records, solver=name)
        if not rows:  # its cell failed: the others still have their rows
            missing.append(name)
            continue
        row = {r["metric"]: r["value"] for r in rows} | {"n_poses": rows[0]["n_poses"]}
        lines.append(
            f"| {name} | {rows[0]['workers']} | "
            + " | ".join(f"{row[c]:.4g}" if c in row else "-" for c in columns)
            + " |"
        )
    lines += [
        "",
        "Success: position error <= 1e-5 m and rotation angle <= 1e-5 rad (TRAC-IK's "
        "test); success_rate_1mm: 1 mm and 0.01 rad. Poses: joints uniform within the "
        "limits. solves_per_second: wall clock; solves_per_cpu_second: per second of this "
        "process's CPU time (in-process solvers only), which a loaded machine does not "
        "inflate.",
    ]
    if missing:
        lines += ["", f"No result (the cell failed, see cells/): {', '.join(missing)}."]
    write_markdown(path, lines)


def _error_figure(errors: dict[str, np.ndarray], path: Path, robot_name: str) -> None:
    """Fraction of poses solved against the tolerance (max of m and rad), per solver."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    grid = np.logspace(-9, 0, 200)
    for name, err in errors.items():
        label = ":".join(part.rsplit("/", 1)[-1] for part in name.split(":"))  # no folders
        ax.plot(grid, [np.mean(err <= g) for g in grid], label=f"{label} ({len(err)})")
    ax.axvline(1e-5, color="grey", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("tolerance: max(position error (m), rotation angle (rad))")
    ax.set_ylabel("fraction of poses within")
    ax.set_title(f"IK solvers on random reachable {robot_name} poses")
    if errors:  # none when every solver's cell failed
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
