"""Run a study's cells and write its output folder.

The folder holds ``results.json`` (the records), ``results.md`` (the tables),
``spec.json`` (the exact spec and the machine it ran on) and PNG figures.
Records are written after every finished group of cells, atomically, so an
interrupted run keeps what it finished.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from importlib import metadata
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from robomodel.bench.forward_dynamics import Cell, StudySpec, cells, iter_groups, run_cell

__all__ = ["machine_info", "run_study", "write_json_atomic"]


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON to a temporary file beside ``path``, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide results from other users
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(payload, fh, indent=1, allow_nan=False)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _jsonable(record: dict[str, Any]) -> dict[str, Any]:
    """JSON has no infinity: a diverged value is written as null with ``diverged``."""
    value = record["value"]
    if isinstance(value, float) and not math.isfinite(value):
        return {**record, "value": None, "diverged": True}
    return record


def machine_info() -> dict[str, Any]:
    """What ran the study: CPU, cores, Python and the versions that matter."""
    versions = {}
    for pkg in ("robomodel", "numpy", "scipy", "scikit-learn", "torch", "gpytorch", "pin"):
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


def _one_thread_per_worker() -> None:
    """Worker processes share the cores: BLAS and torch get one thread each."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass


def _run_group(group: list[Cell], spec: StudySpec) -> list[tuple[Cell, list[dict], float]]:
    out = []
    for cell in group:
        start = time.perf_counter()
        records = run_cell(cell, spec)
        out.append((cell, records, time.perf_counter() - start))
    return out


def run_study(
    spec: StudySpec,
    out: Path,
    jobs: int = 1,
    show_progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every cell of ``spec``, write the output folder, return the records."""
    from robomodel.bench.figures import write_figures
    from robomodel.bench.tables import write_tables

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = cells(spec)
    groups = list(iter_groups(todo))
    records: list[dict[str, Any]] = []
    cell_seconds: dict[str, float] = {}
    started = time.time()
    write_json_atomic(
        out / "spec.json", {"spec": spec.to_dict(), "machine": machine_info(), "jobs": jobs}
    )

    def absorb(results: list[tuple[Cell, list[dict], float]]) -> None:
        for cell, recs, seconds in results:
            records.extend(recs)
            cell_seconds[cell.key] = seconds
            progress.advance(task)
            progress.update(task, description=f"done {cell.key}")
        write_json_atomic(out / "results.json", [_jsonable(r) for r in records])

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, disable=not show_progress, transient=False) as progress:
        task = progress.add_task("starting", total=len(todo))
        if jobs <= 1:
            for group in groups:
                progress.update(task, description=f"running {group[0].key}")
                absorb(_run_group(group, spec))
        else:
            with ProcessPoolExecutor(max_workers=jobs, initializer=_one_thread_per_worker) as pool:
                futures = [pool.submit(_run_group, g, spec) for g in groups]
                for future in as_completed(futures):
                    absorb(future.result())

    write_json_atomic(out / "results.json", [_jsonable(r) for r in records])
    write_json_atomic(
        out / "spec.json",
        {
            "spec": spec.to_dict(),
            "machine": machine_info(),
            "jobs": jobs,
            "wall_seconds": time.time() - started,
            "cell_seconds": cell_seconds,
        },
    )
    write_tables(records, spec, out / "results.md")
    write_figures(records, out)
    return records
