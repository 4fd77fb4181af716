"""The benchmark engine: a study's cells as independent tasks, run anywhere, resumable.

A :class:`Study` is a grid of cells. Each cell has a stable key, a hash of
what its result depends on: the cell, the spec settings it reads, the code
(robomodel's version and a hash of its source files) and the checksum of its
data. The engine runs the cells
that the output folder's store does not already hold, in-process, in a pool
of processes or as Ray tasks, and writes each cell's records to the store as
soon as it finishes (one file per cell, written then renamed). A rerun of the
same command therefore finishes only what is missing, and a killed run loses
at most the cells in flight. A cell file that is not the cell it claims to be
(copied over another, edited, truncated, malformed) is not used: the cell
runs again and :attr:`RunSummary.rejected` says why (:mod:`robomodel.bench.store`).
One run at a time writes a folder: the second stops with a ``ConfigError``.
Every cell runs with one BLAS and one torch thread, in-process as in a
worker, so its records do not depend on the engine to the last bit.
The warnings a cell raises (a library's numerical notes, robomodel's own) are
collected with the cell instead of streaming over the progress bar, then told
once per kind at the end (:meth:`RunSummary.warnings`) and kept in spec.json.

Output folder::

    cells/<key>.json     one finished cell: its key, label, study, records, seconds,
                         status, traceback and checksum
    .robomodel.lock      the lock of the run writing the folder
    results.json         every record of the study's cells (compatibility)
    results.parquet      the same records, one row each
    spec.json            the spec, the machine, the engine, the wall time, the seconds
                         of each cell and the warnings the cells raised
    (tables and figures, written by the study)
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Hashable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

import robomodel
from robomodel.bench.store import (
    LOCK_NAME,
    CellResult,
    Rejected,
    ResultStore,
    check_arrays,
    check_records,
    jsonable,
    output_lock,
    write_json_atomic,
)
from robomodel.errors import ConfigError, RobomodelError
from robomodel.files import atomic_write
from robomodel.threads import torch_threads

__all__ = [
    "CellOutput",
    "CellResult",
    "CellWarning",
    "Engine",
    "Rejected",
    "ResultStore",
    "RunSummary",
    "Study",
    "cell_key",
    "machine_info",
    "run",
    "write_json_atomic",
]

Engine = Literal["local", "ray"]


class Study(Protocol):
    """What a benchmark gives the engine.

    ``cells()`` lists the grid; ``groups(cells)`` batches cells that share
    work (one fit for several protocols); ``run_cell(cell)`` returns the
    cell's records, or a :class:`CellOutput` with the arrays its figures need
    besides; ``cell_inputs(cell)`` is everything besides the cell that its
    result depends on (JSON-able); ``data_checksum(cell)`` identifies its data;
    ``write_outputs(records, out, arrays)`` writes tables and figures, with
    ``arrays`` the cells' arrays by cell label (only cells that have any).
    """

    name: str

    def spec_dict(self) -> dict[str, Any]: ...

    def cells(self) -> list[Any]: ...

    def groups(self, cells: Sequence[Any]) -> list[list[Any]]: ...

    def cell_label(self, cell: Any) -> str: ...

    def cell_inputs(self, cell: Any) -> dict[str, Any]: ...

    def data_checksum(self, cell: Any) -> str: ...

    def run_cell(self, cell: Any) -> list[dict[str, Any]] | CellOutput: ...

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None: ...


@dataclass
class CellOutput:
    """What a cell gives besides its records: named arrays for the study's figures.

    The records are the results (``results.json``); ``arrays`` are what a figure
    draws and a table does not hold (a path, a learning curve, an error
    distribution): float, integer or bool arrays by name, kept in the cell's file
    to the last bit so a resumed run draws the same figures.
    """

    records: list[dict[str, Any]]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


@cache
def code_version() -> str:
    """SHA-256 of robomodel's source files: a changed default or algorithm reruns the cells."""
    root = Path(robomodel.__file__).parent
    sha = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        sha.update(str(path.relative_to(root)).encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()


def cell_key(study: Study, cell: Any) -> str:
    """A stable key: SHA-256 of the cell, what it depends on, the code version and the data."""
    payload = {
        "study": study.name,
        "cell": study.cell_label(cell),
        "inputs": study.cell_inputs(cell),
        "robomodel": robomodel.__version__,
        "code": code_version(),
        "data": study.data_checksum(cell),
    }
    blob = json.dumps(payload, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def machine_info() -> dict[str, Any]:
    """What runs a study: CPU, cores, Python and the versions of the packages that matter."""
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


def _one_thread_per_worker() -> None:
    """Workers share the cores: BLAS and torch get one thread each."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass


@dataclass(frozen=True)
class CellWarning:
    """One kind of warning a cell raised: its category, the first line of its message, and
    how many times the cell raised it (as Python shows warnings: under the filters in force,
    the same text from the same line counts once per cell)."""

    category: str  # the class's name, with its module unless a built-in warning
    message: str
    count: int = 1
    robomodel: bool = False  # raised by robomodel (it points into robomodel's code)


@dataclass
class RanCell(CellResult):
    """A cell that ran in this run: its :class:`CellResult` and the warnings it raised
    (``warnings``, not kept in its cell file: the run's spec.json keeps them)."""

    warnings: tuple[CellWarning, ...] = ()


def _category(cls: type) -> str:
    module = cls.__module__
    return cls.__qualname__ if module == "builtins" else f"{module}.{cls.__qualname__}"


def _in_robomodel(filename: str) -> bool:
    """Whether a warning points into robomodel's code: robomodel's own warnings name the
    robomodel code that called for them (their stacklevel), a library's its own line."""
    root = Path(robomodel.__file__).parent.resolve()
    try:
        return Path(filename).resolve().is_relative_to(root)
    except (OSError, ValueError):
        return False


def _kinds(caught: list[warnings.WarningMessage]) -> tuple[CellWarning, ...]:
    """Caught warnings counted by kind (category, first line of the message), in order."""
    counts: dict[tuple[str, str, bool], int] = {}
    for w in caught:
        lines = str(w.message).strip().splitlines()
        kind = (_category(w.category), lines[0] if lines else "", _in_robomodel(w.filename))
        counts[kind] = counts.get(kind, 0) + 1
    return tuple(CellWarning(c, m, n, ours) for (c, m, ours), n in counts.items())


def run_group(study: Study, group: list[Any], keys: list[str]) -> list[CellResult]:
    """Run the cells of a group in order; a failing cell records its traceback.

    Each result is a :class:`RanCell` that holds the warnings its cell raised: they are
    caught under the filters in force (a warning filtered out stays out, an error stays
    an error), not printed.
    """
    out: list[CellResult] = []
    for cell, key in zip(group, keys, strict=True):
        start = time.perf_counter()
        label = study.cell_label(cell)
        with warnings.catch_warnings(record=True) as caught:
            try:
                output = study.run_cell(cell)
                records, arrays = (
                    (output.records, check_arrays(output.arrays))
                    if isinstance(output, CellOutput)
                    else (output, {})
                )
                check_records(records)  # here, so a record the store cannot hold fails its cell
                seconds = time.perf_counter() - start
                result = RanCell(key, label, records, seconds, study=study.name, arrays=arrays)
            except Exception:  # a cell's failure is data: it must not stop the others
                seconds = time.perf_counter() - start
                error = traceback.format_exc()
                result = RanCell(key, label, [], seconds, "error", error, study=study.name)
        result.warnings = _kinds(caught)
        out.append(result)
    return out


@contextmanager
def ray_session(jobs: int, address: str | None) -> Iterator[Any]:
    """Ray, joined to the cluster at ``address`` or started locally with ``jobs`` CPUs.

    A session this call started is shut down at the end; one already running is left be.
    """
    try:
        import ray
    except ImportError as err:
        raise ConfigError("--engine ray needs Ray: pip install 'robomodel[ray]'") from err
    started_here = not ray.is_initialized()
    if started_here:
        kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": jobs}
        try:
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        except ConnectionError as err:
            raise ConfigError(f"cannot reach the Ray cluster at {address!r}: {err}") from err
    try:
        yield ray
    finally:
        if started_here:
            ray.shutdown()


def _ray_group(study: Study, group: list[Any], keys: list[str]) -> list[CellResult]:
    _one_thread_per_worker()
    return run_group(study, group, keys)


@dataclass
class RunSummary:
    """What a run did: records of every cell of the study, and what happened to the cells.

    ``rejected`` maps the label of each cell whose stored file was not used
    to the reason (the cell ran again, unless ``fail_fast`` stopped first).
    ``cell_warnings`` maps the label of each cell that ran and raised warnings to them
    (cells skipped as already done raise none: they did not run). ``outputs`` are the
    files the study wrote into the folder (its tables and figures), by name.
    """

    records: list[dict[str, Any]]
    arrays: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    wall_seconds: float = 0.0
    rejected: dict[str, str] = field(default_factory=dict)
    cell_warnings: dict[str, tuple[CellWarning, ...]] = field(default_factory=dict)
    outputs: list[str] = field(default_factory=list)

    def warning_kinds(self) -> list[dict[str, Any]]:
        """The cells' warnings by kind: category, message, count (over all cells) and the
        labels of the cells that raised it; robomodel's own first, then by count."""
        kinds: dict[tuple[str, str, bool], dict[str, Any]] = {}
        for label, raised in self.cell_warnings.items():
            for w in raised:
                kind = kinds.setdefault(
                    (w.category, w.message, w.robomodel),
                    {
                        "category": w.category,
                        "message": w.message,
                        "robomodel": w.robomodel,
                        "count": 0,
                        "cells": [],
                    },
                )
                kind["count"] += w.count
                kind["cells"].append(label)
        return sorted(kinds.values(), key=lambda k: (not k["robomodel"], -k["count"]))

    def warnings(self) -> list[str]:
        """One line per rejected cell file, then one per kind of warning the cells raised
        (category, first line of the message, how many times, in which cells), for the
        command line to print."""
        lines = []
        for label, reason in self.rejected.items():
            outcome = (
                "it ran again"
                if label in self.ran
                else "it ran again and failed"
                if label in self.failed
                else "it did not run again (the run stopped first)"
            )
            lines.append(f"cell {label}: its stored file was not used ({reason}); {outcome}")
        for kind in self.warning_kinds():
            cells = kind["cells"]
            shown = ", ".join(cells[:3]) + (f" and {len(cells) - 3} more" if len(cells) > 3 else "")
            times = "once" if kind["count"] == 1 else f"{kind['count']} times"
            where = "cell" if len(cells) == 1 else f"{len(cells)} cells:"
            by = ", raised by robomodel" if kind["robomodel"] else ""
            lines.append(f"{kind['category']}{by}: {kind['message']} ({times}, in {where} {shown})")
        return lines


def _execute(
    study: Study,
    pending: list[tuple[list[Any], list[str]]],
    engine: Engine,
    jobs: int,
    address: str | None,
    on_result: Callable[[CellResult], None],
) -> None:
    """Run the pending groups with ``jobs`` workers (already capped at their number)."""
    if engine == "ray":
        with ray_session(jobs, address) as ray:
            remote = ray.remote(num_cpus=1)(_ray_group)
            futures = [remote.remote(study, group, keys) for group, keys in pending]
            while futures:
                ready, futures = ray.wait(futures, num_returns=1)
                for result in ray.get(ready[0]):
                    on_result(result)
    elif jobs <= 1:
        from threadpoolctl import threadpool_limits

        # One BLAS thread, as in every worker: a sum's order, hence its last bit, must not
        # depend on the engine.
        with threadpool_limits(limits=1), torch_threads(1):
            for group, keys in pending:
                for result in run_group(study, group, keys):
                    on_result(result)
    else:
        with ProcessPoolExecutor(max_workers=jobs, initializer=_one_thread_per_worker) as pool:
            futures = [pool.submit(run_group, study, g, k) for g, k in pending]
            try:
                for future in as_completed(futures):
                    for result in future.result():
                        on_result(result)
            except BaseException:
                for future in futures:  # --fail-fast or Ctrl-C: start nothing more
                    future.cancel()
                raise


class _FailFast(RobomodelError):
    pass


def run(
    study: Study,
    out: Path,
    *,
    engine: Engine = "local",
    jobs: int = 1,
    address: str | None = None,
    resume: bool = True,
    fail_fast: bool = False,
    show_progress: bool = True,
    machine: dict[str, Any] | None = None,
) -> RunSummary:
    """Run the cells of ``study`` that ``out`` does not hold yet, then write the folder.

    ``engine="local"`` runs in this process (``jobs=1``) or a process pool;
    ``engine="ray"`` submits one Ray task per group of cells, to the cluster
    at ``address`` or to a local one of ``jobs`` CPUs. Either way at most one
    worker per pending group starts. The records are the same either way.
    ``resume=False`` discards what the store holds. The run holds the
    folder's lock (:func:`~robomodel.bench.store.output_lock`) throughout: a
    second run on ``out`` raises :class:`~robomodel.errors.ConfigError`.
    """
    if engine not in ("local", "ray"):
        raise ConfigError(f"engine must be 'local' or 'ray', not {engine!r}")
    if jobs < 1:
        raise ConfigError(f"jobs must be >= 1, got {jobs}")
    out = Path(out)
    try:
        with output_lock(out):
            return _run_locked(
                study, out, engine, jobs, address, resume, fail_fast, show_progress, machine
            )
    except OSError as err:  # the folder, a table or a figure could not be written
        where = f" ({err.filename})" if err.filename else ""
        raise ConfigError(f"the run writing {out} stopped: {err.strerror or err}{where}") from err


def _plan(
    study: Study, store: ResultStore, keys: dict[str, str], summary: RunSummary
) -> tuple[list[tuple[list[Any], list[str]]], dict[str, CellResult]]:
    """The groups of cells to run, and the finished cells the store holds (checked)."""
    pending, done = [], {}
    for group in study.groups(study.cells()):
        todo = []
        for cell in group:
            label = study.cell_label(cell)
            stored = store.read(keys[label], label=label, study=study.name)
            if isinstance(stored, Rejected):
                summary.rejected[label] = stored.reason
                store.ensure_writable(keys[label])  # before any work, not after it
            if isinstance(stored, CellResult) and stored.status == "ok":
                done[label] = stored
                summary.skipped.append(label)
            else:
                todo.append(cell)
        if todo:
            pending.append((todo, [keys[study.cell_label(c)] for c in todo]))
    return pending, done


def _run_locked(
    study: Study,
    out: Path,
    engine: Engine,
    jobs: int,
    address: str | None,
    resume: bool,
    fail_fast: bool,
    show_progress: bool,
    machine: dict[str, Any] | None,
) -> RunSummary:
    """:func:`run`'s work, with the folder's lock held."""
    store = ResultStore(out)
    store.remove_partial_writes()  # no other run writes here: these are a killed run's
    if not resume:
        store.clear()
    keys = {study.cell_label(c): cell_key(study, c) for c in study.cells()}
    summary = RunSummary(records=[])
    pending, done = _plan(study, store, keys, summary)
    # One worker per pending group at most: --jobs 24 for one cell forks nothing.
    workers = max(1, min(jobs, len(pending)))
    started = time.perf_counter()
    base_spec = {"study": study.name, "spec": study.spec_dict(), "machine": machine or {}}
    base_spec |= {"engine": engine, "jobs": jobs, "workers": workers}
    write_json_atomic(out / "spec.json", base_spec)

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, disable=not show_progress, transient=False) as progress:
        n_todo = sum(len(g) for g, _ in pending)
        task = progress.add_task(f"{study.name}: {n_todo} cells to run", total=n_todo)

        def on_result(result: CellResult) -> None:
            stored = store.put(result)  # as a later run reads it: records to the last bit
            if getattr(result, "warnings", ()):
                summary.cell_warnings[result.label] = result.warnings
            progress.advance(task)
            if result.status == "ok":
                done[result.label] = stored
                summary.ran.append(result.label)
                progress.update(task, description=f"done {result.label}")
            else:
                summary.failed[result.label] = result.error or ""
                progress.console.print(f"[red]cell {escape(result.label)} failed[/]:")
                progress.console.print(result.error or "", markup=False, highlight=False)
                if fail_fast:
                    raise _FailFast(f"cell {result.label} failed (--fail-fast)")

        try:
            if pending:
                _execute(study, pending, engine, workers, address, on_result)
        except _FailFast:
            pass
    summary.wall_seconds = time.perf_counter() - started

    cell_seconds, records, arrays = {}, [], {}
    for label in keys:  # the study's order, whatever order the cells finished in
        if label in done:
            records.extend(done[label].records)
            cell_seconds[label] = done[label].seconds
            if done[label].arrays:
                arrays[label] = done[label].arrays
    summary.records, summary.arrays = records, arrays
    write_records(records, out)
    cells = {"ran": len(summary.ran), "skipped": len(summary.skipped)}
    cells |= {"failed": sorted(summary.failed), "rejected": dict(sorted(summary.rejected.items()))}
    finished = {
        **base_spec,
        "wall_seconds": summary.wall_seconds,
        "cells": cells,
        "cell_seconds": cell_seconds,
    }
    if summary.cell_warnings:  # only where there are any: a quiet run's spec.json is as before
        finished["warnings"] = summary.warning_kinds()
    write_json_atomic(out / "spec.json", finished)
    before = _listing(out)
    study.write_outputs(records, out, arrays)
    after = _listing(out)
    summary.outputs = sorted(name for name, stat in after.items() if before.get(name) != stat)
    return summary


def _listing(out: Path) -> dict[str, tuple[int, int, int]]:
    """The plain files directly in ``out`` (not the engine's own): name -> (inode, size,
    mtime), to tell which files the study's tables and figures are."""
    engine_files = {"results.json", "results.parquet", "spec.json", LOCK_NAME}
    listing = {}
    for path in out.iterdir():
        if path.name in engine_files or path.name.endswith(".tmp") or not path.is_file():
            continue
        info = path.stat()
        listing[path.name] = (info.st_ino, info.st_size, info.st_mtime_ns)
    return listing


def write_records(records: list[dict[str, Any]], out: Path) -> None:
    """``results.json`` and ``results.parquet`` (columns: the union of the records' keys)."""
    rows = [jsonable(r) for r in records]
    write_json_atomic(out / "results.json", rows)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - pyarrow is a dependency
        return
    names: dict[Hashable, None] = {}
    for r in rows:
        names.update(dict.fromkeys(r))
    table = pa.table({str(n): [r.get(n) for r in rows] for n in names})
    with atomic_write(out / "results.parquet") as fh:
        pq.write_table(table, fh)
