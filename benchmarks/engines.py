"""The same forward-dynamics study on each engine: equal records, and wall times side by side.

    python benchmarks/engines.py [--learners pcesn,linear,persistence,lwbr] [--dataset kuka]

Runs local with 1 process, local with 2 processes and Ray with 2 CPUs (a local
cluster started by the run), each into a fresh folder under
benchmarks/results/engines/, checks that the three give identical records,
and prints the wall times and their ratios. Ray's start-up (a few seconds)
is part of its wall time, as a user sees it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from robomodel.bench.studies.forward_dynamics import StudySpec
from robomodel.bench.studies.forward_dynamics.runner import machine_info, run_study


def _canonical(records):
    return sorted(json.dumps(r, sort_keys=True) for r in records)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="kuka")
    parser.add_argument("--learners", default="pcesn,linear,persistence,lwbr")
    parser.add_argument("--protocols", default="one-step,rollout")
    args = parser.parse_args()
    spec = StudySpec(
        datasets=(args.dataset,),
        learners=tuple(args.learners.split(",")),
        protocols=tuple(args.protocols.split(",")),
    )
    root = Path(__file__).parent / "results" / "engines"
    shutil.rmtree(root, ignore_errors=True)
    runs = {}
    for label, engine, jobs in (
        ("local x1", "local", 1),
        ("local x2", "local", 2),
        ("ray x2", "ray", 2),
    ):
        start = time.perf_counter()
        summary = run_study(
            spec, root / label.replace(" ", ""), jobs=jobs, engine=engine, show_progress=False
        )
        runs[label] = (time.perf_counter() - start, _canonical(summary.records), len(summary.ran))
    reference = runs["local x1"][1]
    table = Table(title=f"{args.dataset}: {len(reference)} records, {runs['local x1'][2]} cells")
    for col in ("engine", "wall (s)", "speed-up vs local x1", "records equal"):
        table.add_column(col)
    for label, (wall, records, _) in runs.items():
        table.add_row(
            label, f"{wall:.1f}", f"{runs['local x1'][0] / wall:.2f}", str(records == reference)
        )
    Console().print(table)
    out = {
        "machine": machine_info(),
        "spec": spec.to_dict(),
        "runs": {
            k: {"wall_seconds": w, "records_equal": r == reference, "cells": c}
            for k, (w, r, c) in runs.items()
        },
    }
    (root / "engines.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
