"""``robomodel bench cutting-prediction`` and ``cutting-control``: the DeepMPC benchmarks."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.progress import SpinnerColumn, TextColumn, TimeElapsedColumn

from robomodel.cli._common import (
    console,
    fail,
    names,
    progress,
    quiet_option,
    results_option,
    seed_option,
    writes,
)
from robomodel.envs.cutting import CONTROL_CLASSES
from robomodel.errors import RobomodelError

# What the long runs show while they work: the step and the time so far.
_SPINNER = (SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn())


@writes(out="folder")
def cutting_prediction_cmd(
    out: Path = results_option("cutting-prediction"),
    seed: int = seed_option(help="Seed of the simulated cuts and of every model."),
    models: str = typer.Option(
        "persistence,constant-velocity,linear-ss,armax,knn,gmm-linear,gp,mlp,rnn,rnn-elman,"
        "deepmpc,deepmpc-no-recurrence,deepmpc-random-init",
        "--models",
        help="Comma-separated models: persistence, constant-velocity, linear-ss, armax, knn, "
        "gmm-linear, gp, mlp, rnn (GRU), rnn-elman (tanh units, the study's), deepmpc, "
        "deepmpc-no-recurrence, deepmpc-random-init.",
    ),
    cuts_per_class: int = typer.Option(
        75, "--cuts-per-class", min=4, help="Cuts per material class (20 classes)."
    ),
    data: Path | None = typer.Option(
        None,
        "--data",
        exists=True,
        dir_okay=False,
        help="A cuts .npz of an earlier run instead of collecting.",
    ),
    quiet: bool = quiet_option(),
) -> None:
    """Predict 0.5 s of future knife positions from 0.7 s of past and the future forces.

    Collects about 1,500 simulated cuts of 20 materials (split 70/10/20 by class), fits
    every model on the training cuts and reports the mean L2 error from 0.01 s to 0.5 s.
    Fitting takes seconds for the linear models and minutes for the networks; each DeepMPC
    variant with a recurrent phase takes about 50 min of one core.

    Example: robomodel bench cutting-prediction --out out/cutting --models linear-ss,knn,rnn
    """
    from robomodel.bench.cutting import MODELS, run_cutting_prediction

    try:
        with progress(quiet, *_SPINNER) as bar:
            task = bar.add_task("cutting-prediction", total=None)
            run_cutting_prediction(
                out,
                seed=seed,
                models=list(names(models, "--models", tuple(MODELS), what="model")),
                cuts_per_class=cuts_per_class,
                data=data,
                progress=lambda msg: bar.update(task, description=msg),
            )
    except RobomodelError as error:
        fail(error)
    console.print((out / "results.md").read_text(), markup=False, highlight=False)


@writes(out="folder")
def cutting_control_cmd(
    out: Path = results_option("cutting-control"),
    seed: int = seed_option(help="Seed of the tuning and test items."),
    trials: int = typer.Option(5, "--trials", min=1, help="Items cut per class and controller."),
    classes: str = typer.Option(
        ",".join(CONTROL_CLASSES), "--classes", help="Comma-separated material classes (>= 5)."
    ),
    model: Path | None = typer.Option(
        None,
        "--model",
        exists=True,
        dir_okay=False,
        help="A saved DeepMPC (.npz); without it the deepmpc row is skipped.",
    ),
    horizon: int = typer.Option(50, "--horizon", min=1, help="MPC horizon in 10 ms steps."),
    iterations: int = typer.Option(
        12, "--iterations-per-step", min=1, help="AdaGrad iterations per 10 ms step."
    ),
    tuning_items: int = typer.Option(
        5, "--tuning-items", min=1, help="Items per class the stiffness settings are tuned on."
    ),
    quiet: bool = quiet_option(),
) -> None:
    """Cutting rate of stiffness controllers and DeepMPC on 10 simulated food classes.

    Tunes a class-generic stiffness setting (>= 90 % success on every class), one per haptic
    category (5 k-means categories of the classes' material properties) and one per class,
    then cuts --trials seeded items of each class with each, with a fixed sawing pattern
    through the 1 kHz guard (saw-guarded) and, when --model is given, with DeepMPC through the
    guard (deepmpc) and without it (deepmpc-unguarded, the study's loop). Rate = vertical
    distance cut / time from first contact to the board.

    Example: robomodel bench cutting-control --out out/control --trials 5 --model deepmpc.npz
    """
    from robomodel.bench.cutting_control import run_cutting_control
    from robomodel.envs.cutting import MATERIALS

    if model is None:
        console.print("no --model given: DeepMPC is skipped (stiffness controllers only)")
    try:
        with progress(quiet, *_SPINNER) as bar:
            task = bar.add_task("cutting-control", total=None)
            run_cutting_control(
                out,
                seed=seed,
                trials=trials,
                classes=list(names(classes, "--classes", tuple(MATERIALS), what="material")),
                model=model,
                items_per_class=tuning_items,
                horizon=horizon,
                iterations_per_step=iterations,
                progress=lambda msg: bar.update(task, description=msg),
            )
    except RobomodelError as error:
        fail(error)
    console.print((out / "results.md").read_text(), markup=False, highlight=False)
