"""``robomodel bench cutting-prediction``: the DeepMPC prediction benchmark on simulated cuts."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

from robomodel.cli._common import console, fail, split
from robomodel.errors import RobomodelError


def cutting_prediction_cmd(
    out: Path = typer.Option(..., "--out", help="Output folder (results.json, results.md, PNG)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulated cuts and of every model."),
    models: str = typer.Option(
        "persistence,constant-velocity,linear-ss,armax,knn,gmm-linear,gp,mlp,rnn,"
        "deepmpc,deepmpc-no-recurrence,deepmpc-random-init",
        "--models",
        help="Comma-separated models: persistence, constant-velocity, linear-ss, armax, knn, "
        "gmm-linear, gp, mlp, rnn, deepmpc, deepmpc-no-recurrence, deepmpc-random-init.",
    ),
    cuts_per_class: int = typer.Option(
        75, "--cuts-per-class", min=4, help="Cuts per material class (20 classes)."
    ),
    data: Path | None = typer.Option(
        None, "--data", help="A cuts .npz of an earlier run instead of collecting."
    ),
) -> None:
    """Predict 0.5 s of future knife positions from 0.7 s of past and the future forces.

    Collects about 1,500 simulated cuts of 20 materials (split 70/10/20 by class), fits
    every model on the training cuts and reports the mean L2 error from 0.01 s to 0.5 s.

    Example: robomodel bench cutting-prediction --out out/cutting --models linear-ss,knn,rnn
    """
    from robomodel.bench.cutting import run_cutting_prediction

    try:
        with Progress(
            SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console
        ) as bar:
            task = bar.add_task("cutting-prediction", total=None)
            run_cutting_prediction(
                out,
                seed=seed,
                models=list(split(models)),
                cuts_per_class=cuts_per_class,
                data=data,
                progress=lambda msg: bar.update(task, description=msg),
            )
    except RobomodelError as error:
        fail(error)
    console.print((out / "results.md").read_text(), markup=False, highlight=False)
