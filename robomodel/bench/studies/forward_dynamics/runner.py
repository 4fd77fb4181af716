"""Run the forward-dynamics study through the engine and write its output folder.

The folder holds ``results.json`` and ``results.parquet`` (the records),
``results.md`` (the tables), ``spec.json`` (the exact spec, the machine, the
engine and the wall time), PNG figures, and ``cells/`` (the engine's store:
a rerun skips the cells it holds).
"""

from __future__ import annotations

from pathlib import Path

from robomodel.bench.engine import Engine, RunSummary, machine_info, run, write_json_atomic
from robomodel.bench.studies.forward_dynamics import ForwardDynamicsStudy, StudySpec

# machine_info lives in the engine (the tables read it too); it stays importable from here.
__all__ = ["machine_info", "run_study", "write_json_atomic"]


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
