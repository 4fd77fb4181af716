"""Run the forward-dynamics study through the engine and write its output folder.

The folder holds ``results.json`` and ``results.parquet`` (the records),
``results.md`` (the tables), ``spec.json`` (the exact spec, the machine, the
engine and the wall time), PNG figures, and ``cells/`` (the engine's store:
a rerun skips the cells it holds).
"""

from __future__ import annotations

import os
import platform
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from robomodel.bench.engine import Engine, RunSummary, run, write_json_atomic
from robomodel.bench.forward_dynamics import ForwardDynamicsStudy, StudySpec

__all__ = ["machine_info", "run_study", "write_json_atomic"]


def machine_info() -> dict[str, Any]:
    """What ran the study: CPU, cores, Python and the versions that matter."""
    versions = {}
    packages = "robomodel numpy scipy numba scikit-learn torch gpytorch pin ray".split()
    for pkg in packages:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "versions": versions,
    }


def run_study(
    spec: StudySpec,
    out: Path,
    jobs: int = 1,
    show_progress: bool = True,
    *,
    engine: Engine = "local",
    address: str | None = None,
    resume: bool = True,
    fail_fast: bool = False,
) -> RunSummary:
    """Run every cell of ``spec`` that ``out`` does not hold yet; write the output folder."""
    return run(
        ForwardDynamicsStudy(spec),
        Path(out),
        engine=engine,
        jobs=jobs,
        address=address,
        resume=resume,
        fail_fast=fail_fast,
        show_progress=show_progress,
        machine=machine_info(),
    )
