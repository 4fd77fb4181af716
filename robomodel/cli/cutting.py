"""``robomodel bench cutting-prediction`` and ``cutting-control``: the DeepMPC benchmarks."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from robomodel.cli._common import console, names, status
from robomodel.cli._study import study_command
from robomodel.envs.cutting import CONTROL_CLASSES


@study_command("cutting-prediction", seed_help="Seed of the simulated cuts and of every model.")
def cutting_prediction_cmd(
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
    *,
    seed: int,
    out: Path,
    quiet: bool,
) -> Any:
    """Predict 0.5 s of future knife positions from 0.7 s of past and the future forces.

    Collects about 1,500 simulated cuts of 20 materials (split 70/10/20 by class), fits
    every model on the training cuts and reports the mean L2 error from 0.01 s to 0.5 s.
    Fitting takes seconds for the linear models and minutes for the networks; each DeepMPC
    variant with a recurrent phase takes about 50 min of one core.

    Each model is one cell of the results folder: a rerun skips the models it holds
    (--no-resume fits them all again), and --jobs or --engine ray fit several at once.

    Example: robomodel bench cutting-prediction --out out/cutting --models linear-ss,knn,rnn
    """
    from robomodel.bench.studies.cutting_prediction import (
        MODELS,
        CuttingPredictionSpec,
        CuttingPredictionStudy,
        prepare_cuts,
    )

    spec = CuttingPredictionSpec(
        models=names(models, "--models", tuple(MODELS), what="model"),
        seed=seed,
        cuts_per_class=cuts_per_class,
        data=None if data is None else str(data),
    )
    with status(quiet or data is not None, "preparing the cuts"):
        cuts = prepare_cuts(out, spec)
    return CuttingPredictionStudy(spec, cuts)


@study_command("cutting-control", seed_help="Seed of the tuning and test items.")
def cutting_control_cmd(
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
    *,
    seed: int,
) -> Any:
    """Cutting rate of stiffness controllers and DeepMPC on 10 simulated food classes.

    Tunes a class-generic stiffness setting (>= 90 % success on every class), one per haptic
    category (5 k-means categories of the classes' material properties) and one per class,
    then cuts --trials seeded items of each class with each, with a fixed sawing pattern
    through the 1 kHz guard (saw-guarded) and, when --model is given, with DeepMPC through the
    guard (deepmpc) and without it (deepmpc-unguarded, the study's loop). Rate = vertical
    distance cut / time from first contact to the board.

    Example: robomodel bench cutting-control --out out/control --trials 5 --model deepmpc.npz
    """
    from robomodel.bench.studies.cutting_control import CuttingControlSpec, CuttingControlStudy
    from robomodel.envs.cutting import MATERIALS

    if model is None:
        console.print("no --model given: DeepMPC is skipped (stiffness controllers only)")
    spec = CuttingControlSpec(
        seed=seed,
        trials=trials,
        classes=names(classes, "--classes", tuple(MATERIALS), what="material"),
        model=None if model is None else str(model),
        items_per_class=tuning_items,
        horizon=horizon,
        iterations_per_step=iterations,
    )
    return CuttingControlStudy(spec)
