"""The ``robomodel`` command: learn robot models from data and compare learners.

Thin by design: it parses, calls the library, prints. Exit codes: 0 success,
1 a robomodel error (bad data, bad option), 2 a usage error (Typer's own).
"""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from robomodel.errors import RobomodelError

app = typer.Typer(
    help=(
        "robomodel: learn the forward and inverse dynamics and kinematics of a robot arm "
        "from its own data, compare learners on fair protocols, and control with what was "
        "learned.\n\n"
        "Start with the bundled real data:\n\n"
        "  robomodel datasets                         list the bundled data sets\n\n"
        "  robomodel bench forward-dynamics --out out/fd    the PC-ESN++ study"
    ),
    no_args_is_help=True,
    rich_markup_mode="rich",
)
bench_app = typer.Typer(
    help="Reproduce a study: run its grid of cells and write tables and figures."
)
app.add_typer(bench_app, name="bench")
console = Console()
err_console = Console(stderr=True)


class DatasetChoice(StrEnum):
    baxter = "baxter"
    kuka = "kuka"
    all = "all"


def _fail(error: Exception) -> None:
    err_console.print(f"[bold red]error:[/] {error}")
    raise typer.Exit(code=1)


def _split(value: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in value.split(",") if v.strip())


@app.command("datasets")
def datasets_cmd() -> None:
    """List the bundled real data sets: robot, rate, trajectories, transitions."""
    from robomodel import datasets

    table = Table(title="bundled data sets")
    for col in ("name", "robot", "rate (Hz)", "trajectories", "transitions", "description"):
        table.add_column(col)
    for name, info in datasets.available().items():
        table.add_row(
            name,
            info.robot,
            f"{info.rate_hz:g}",
            str(info.n_trajectories),
            str(info.n_transitions),
            info.description,
        )
    console.print(table)


_FD_HELP = (
    "Learn forward dynamics, s(t+1) = f(s(t), tau(t)), and compare learners (the PC-ESN++ "
    "study).\n\n"
    "Leave-one-trajectory-out cross-validation on the real Baxter and KUKA data: nMSE of "
    "positions and velocities for one-step prediction and full-trajectory rollout, "
    "convergence with the number of training trajectories, end-effector error against the "
    "prediction horizon (Baxter), and seconds per model update. Writes results.json, "
    "results.md (the paper's tables beside ours), spec.json and PNG figures to --out.\n\n"
    "Example: robomodel bench forward-dynamics --dataset baxter --learners pcesn,linear "
    "--out out/fd"
)


@bench_app.command("forward-dynamics", help=_FD_HELP)
def forward_dynamics_cmd(
    dataset: DatasetChoice = typer.Option(
        DatasetChoice.all, "--dataset", help="Bundled data set, or all of them."
    ),
    data: Path | None = typer.Option(
        None,
        "--data",
        help="Your own trajectories (.mat in the 35-column layout, .csv or .npz) instead of "
        "--dataset; each trajectory is a leave-one-out fold.",
        exists=True,
        dir_okay=False,
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        min=0.0,
        help="Sampling rate (Hz) of a --data .mat file, which stores no time.",
    ),
    learners: str = typer.Option(
        "",
        "--learners",
        help="Comma-separated: pcesn (PC-ESN++), pcesn-sim (PC-ESN++ trained to be rolled "
        "out), esn (PC-ESN++ without its Hebbian layer), gp, lwbr, reservoirpy, linear, "
        "linear-sim, persistence (default: every one installed).",
    ),
    protocols: str = typer.Option(
        "one-step,rollout,convergence,horizons,timing",
        "--protocols",
        help="Comma-separated: one-step, rollout, convergence, horizons, timing.",
    ),
    out: Path = typer.Option(
        ..., "--out", help="Output folder for results.json, results.md, PNGs."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of every random choice (reservoir, GP)."),
    folds: int | None = typer.Option(
        None, "--folds", min=1, help="Run only the first K leave-one-out folds (default: all)."
    ),
    jobs: int = typer.Option(1, "--jobs", min=1, help="Worker processes for the cells."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
) -> None:
    from robomodel.bench.forward_dynamics import DEFAULT_LEARNERS, StudySpec, load_dataset
    from robomodel.bench.runner import run_study

    try:
        names = (
            (str(data),)
            if data
            else (("baxter", "kuka") if dataset is DatasetChoice.all else (dataset.value,))
        )
        fold_ids = None
        if folds is not None:
            shortest = min(len(load_dataset(n, rate if data else None)) for n in names)
            fold_ids = tuple(range(min(folds, shortest)))
        spec = StudySpec(
            datasets=names,
            learners=_split(learners) or DEFAULT_LEARNERS,
            protocols=_split(protocols),
            folds=fold_ids,
            seed=seed,
            data_rate_hz=rate if data else None,
        )
        run_study(spec, out, jobs=jobs, show_progress=not quiet)
    except RobomodelError as error:
        _fail(error)
    console.print((out / "results.md").read_text(), markup=False, highlight=False)
    console.print(f"[green]wrote[/] {out}/results.json, results.md, spec.json and figures")


def main() -> None:  # pragma: no cover - console entry point
    sys.exit(app())
