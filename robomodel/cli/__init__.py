"""The ``robomodel`` command: learn robot models from data and compare learners.

Thin by design: it parses, calls the library, prints. Exit codes: 0 success,
1 a robomodel error (bad data, bad option), 2 a usage error (Typer's own).
"""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
import typer
from rich.table import Table

from robomodel.cli._common import (
    EngineChoice,
    address_option,
    console,
    engine_option,
    folds_option,
    jobs_option,
    progress,
    quiet_option,
    seed_option,
    spec_option,
    status,
    writes,
)
from robomodel.cli._common import fail as _fail
from robomodel.cli._common import indices as _indices
from robomodel.cli._common import names as _names
from robomodel.cli._robot import (
    ROBOT_HELP,
    check_robot,
    end_effector_option,
    joints_option,
    parse_joints,
    robot_option,
)
from robomodel.cli._study import commands as study_commands
from robomodel.cli._study import study_command
from robomodel.errors import ConfigError, RobomodelError

app = typer.Typer(
    help=(
        "robomodel: learn the forward and inverse dynamics and kinematics of a robot arm "
        "from its own data, compare learners on fair protocols, and control with what was "
        "learned.\n\n"
        "Start with the bundled real data:\n\n"
        "  robomodel datasets                         list the bundled data sets\n\n"
        "  robomodel bench forward-dynamics --out out/fd    the PC-ESN++ study\n\n"
        "  robomodel robots list                      the robot models\n\n"
        "  robomodel data generate pick-and-place --robot baxter-left-arm --out sim.npz"
    ),
    no_args_is_help=True,
    rich_markup_mode="rich",
)
bench_app = typer.Typer(
    help="Reproduce a study: run its grid of cells and write tables and figures."
)
app.add_typer(bench_app, name="bench")
robots_app = typer.Typer(
    help="The robot models (Pinocchio, on example-robot-data's URDFs and planar arms).",
    no_args_is_help=True,
)
app.add_typer(robots_app, name="robots")
data_app = typer.Typer(
    help="Make data: generate it in simulation, or import a robot's logs (CSV, ROS bags).",
    no_args_is_help=True,
)
app.add_typer(data_app, name="data")

__all__ = ["EngineChoice", "app", "main"]


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        console.print(f"robomodel {version('robomodel')}", highlight=False)
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False,
        "--version",
        is_eager=True,
        callback=_print_version,
        help="Print robomodel's version and exit.",
    ),
) -> None:
    # No docstring: the app's help above is what `robomodel --help` shows.
    pass


class DatasetChoice(StrEnum):
    baxter = "baxter"
    kuka = "kuka"
    all = "all"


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


class _LiveHelp(typer.core.TyperCommand):
    """A command whose help text is rendered when it is shown, so that it lists the learners
    registered then (a user's own included)."""

    @staticmethod
    def render() -> str:
        return ""

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self.help = self.render()
        super().format_help(ctx, formatter)


def _live_help(render: Any) -> type[_LiveHelp]:
    """A command class whose help is ``render()`` at the time it is shown."""
    return type("LiveHelp", (_LiveHelp,), {"render": staticmethod(render)})


def _fd_learners() -> str:
    from robomodel.bench.studies.forward_dynamics import LEARNER_TITLES, VARIANTS
    from robomodel.learners import registry

    variants = ", ".join(f"{n} ({LEARNER_TITLES[n]})" for n in VARIANTS)
    return (
        f"Learners: every registered learner ({', '.join(registry.names())}), the study's "
        f"variants {variants} and persistence; rbd (rigid-body parameters identified on the "
        "URDF's regressor) and residual:NAME (NAME learns what the URDF's dynamics miss) use "
        "the data's robot model. Default: the study's comparison, those installed."
    )


def _fd_help() -> str:
    return _FD_HELP.replace("\n\nExample:", f"\n\n{_fd_learners()}\n\nExample:")


_FD_HELP = (
    "Learn forward dynamics, s(t+1) = f(s(t), tau(t)), and compare learners (the PC-ESN++ "
    "study).\n\n"
    "Leave-one-trajectory-out cross-validation on the real Baxter and KUKA data: nMSE of "
    "positions and velocities for one-step prediction and full-trajectory rollout, "
    "convergence with the number of training trajectories, end-effector error against the "
    "prediction horizon (Baxter), and seconds per model update. Writes results.json, "
    "results.md (the paper's tables beside ours), spec.json and PNG figures to --out.\n\n"
    "Presets: --preset headline runs PC-ESN++ (and pcesn-sim) against persistence, linear LS, "
    "ReservoirPy's ESN and the GP on one-step prediction, rollout and update timing, on the "
    "first three folds (about 4 minutes on 2 cores); --preset full, like no preset, runs the "
    "whole study (about 36 minutes on 2 cores, most of it the GP's).\n\n"
    "Example: robomodel bench forward-dynamics --dataset baxter --learners pcesn,linear "
    "--out out/fd"
)


class PresetChoice(StrEnum):
    headline = "headline"
    full = "full"


@study_command(
    "forward-dynamics",
    help=_fd_help(),
    cls=_live_help(_fd_help),
    seed_help="Seed of every random choice (reservoir, GP); default: the spec's, or 0.",
    seed_default=None,
    spec_help="A spec: the spec.json of a results folder, or a YAML (e.g. written by "
    "`robomodel tune`); the options given here override its settings.",
)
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
        help="Comma-separated learner names (listed above), rbd or residual:NAME "
        "(default: the study's comparison, those installed).",
    ),
    protocols: str = typer.Option(
        "",
        "--protocols",
        help="Comma-separated: one-step, rollout, convergence, horizons, timing (default: all).",
    ),
    folds: int | None = folds_option(None),
    preset: PresetChoice | None = typer.Option(
        None,
        "--preset",
        help="The grid to run: headline (PC-ESN++ and pcesn-sim, persistence, linear LS, "
        "ReservoirPy's ESN and the GP; one-step, rollout and timing; the first three folds; "
        "refits timed up to 500 samples, online updates up to 10,000) or full (the whole "
        "study, the committed tables). Default: the whole study, or the --spec file's grid. "
        "--learners, --protocols and --folds given override the preset's; spec.json "
        "records it.",
    ),
    segments: int | None = typer.Option(
        None,
        "--segments",
        min=2,
        help="Cut each recording into K contiguous pieces of equal length and leave one "
        "piece out (the honest protocol for one long log).",
    ),
    segment_seconds: float | None = typer.Option(
        None,
        "--segment",
        help="Cut each recording into pieces of SECONDS instead (a last piece under 2 "
        "samples joins the one before).",
    ),
    *,
    seed: int | None,
    spec_file: Path | None,
) -> Any:
    from dataclasses import replace

    from robomodel.bench.studies.forward_dynamics import (
        PROTOCOLS,
        ForwardDynamicsStudy,
        StudySpec,
        check_learner,
        preset_spec,
        study_data,
    )
    from robomodel.bench.studies.forward_dynamics import learners as fd_learners

    chosen = _names(
        learners,
        "--learners",
        (*fd_learners(), "rbd", "residual:NAME"),
        what="learner",
        check=check_learner,
    )
    chosen_protocols = _names(protocols, "--protocols", PROTOCOLS, what="protocol")
    base = StudySpec.from_yaml(spec_file) if spec_file else StudySpec()
    if preset is not None:
        base = preset_spec(preset.value, base)
    if segments is not None and segment_seconds is not None:
        raise ConfigError("give --segments or --segment, not both")
    if segments is not None or segment_seconds is not None:
        base = replace(base, segments=segments, segment_seconds=segment_seconds)
    if rate is not None and not data:
        raise ConfigError(
            "--rate applies to a --data file that carries no timing (a .mat); the "
            "bundled data sets have their own rates"
        )
    if data:
        names: tuple[str, ...] = (str(data),)
    elif spec_file and dataset is DatasetChoice.all:
        names = base.datasets
    else:
        names = ("baxter", "kuka") if dataset is DatasetChoice.all else (dataset.value,)
    fold_ids = base.folds
    if folds is None and preset is not None and fold_ids is not None:
        folds = len(fold_ids)  # the preset's first K folds, of data that may have fewer
    if folds == 0:  # every fold, whatever the spec says
        fold_ids = None
    elif folds is not None:
        sized = replace(base, data_rate_hz=rate if data else base.data_rate_hz)
        shortest = min(len(study_data(sized, n)) for n in names)
        fold_ids = tuple(range(min(folds, shortest)))
    spec = replace(
        base,
        datasets=names,
        learners=chosen or base.learners,
        protocols=chosen_protocols or base.protocols,
        folds=fold_ids,
        seed=seed if seed is not None else base.seed,
        data_rate_hz=rate if data else base.data_rate_hz,
    )
    return ForwardDynamicsStudy(spec)


def _limit(value: float) -> str:
    return "-" if not np.isfinite(value) else f"{value:.3f}"


@robots_app.command("list")
def robots_list_cmd() -> None:
    """List the robots: joints, end-effector frame, total mass, origin."""
    from robomodel import robots

    table = Table(title="robots")
    for col in ("name", "joints", "end effector", "mass (kg)", "description"):
        table.add_column(col)
    try:
        for name in robots.available():
            robot = robots.load(name)
            mass = sum(robot.link_masses.values())
            table.add_row(
                name,
                str(robot.n_joints),
                robot.end_effector,
                f"{mass:.2f}",
                robots.spec(name).description,
            )
    except RobomodelError as error:
        _fail(error)
    console.print(table)


@robots_app.command("show")
def robots_show_cmd(
    name: str = typer.Argument(..., help=ROBOT_HELP),
    frames: bool = typer.Option(False, "--frames", help="Also list every frame of the model."),
    joints: str | None = joints_option(),
    end_effector: str | None = end_effector_option(),
) -> None:
    """Show a robot: its joints with limits and masses, its frames, where it comes from."""
    from robomodel import robots

    try:
        robot = robots.resolve(name, parse_joints(joints), end_effector)
    except RobomodelError as error:
        _fail(error)
    limits = robot.limits
    about = robots.spec(name).description if robots.is_registered(name) else "a URDF file"
    table = Table(title=f"{name}: {about}")
    table.add_column("joint", no_wrap=True)  # a name a user copies into --joints
    for col in (
        "lower (rad)",
        "upper (rad)",
        "velocity (rad/s)",
        "effort (N m)",
        "mass moved (kg)",
    ):
        table.add_column(col)
    masses = robot.link_masses
    for j, joint in enumerate(robot.joint_names):
        table.add_row(
            joint,
            _limit(limits.lower[j]),
            _limit(limits.upper[j]),
            _limit(limits.velocity[j]),
            _limit(limits.effort[j]),
            f"{masses[joint]:.3f}",
        )
    console.print(table)
    console.print(
        f"end effector: [bold]{robot.end_effector}[/]   "
        f"gravity: {robot.gravity_vector.round(3).tolist()} m/s^2"
    )
    console.print(f"model: {robot.source or 'built in robomodel.robots.planar'}", highlight=False)
    console.print(
        f"{len(robot.frames)} frames"
        + (": " + ", ".join(robot.frames) if frames else " (--frames lists them)")
    )


class KindChoice(StrEnum):
    pick_and_place = "pick-and-place"
    babbling = "babbling"
    sines = "sines"
    fk_samples = "fk-samples"


_GENERATE_HELP = (
    "Generate trajectories in simulation, on a Plant with friction and sensor noise.\n\n"
    "pick-and-place: the PC-ESN++ study's protocol (two 50 x 50 cm areas, minimum-jerk moves "
    "through IK, computed torque + PD). babbling: random joint goals. sines: sums of "
    "sinusoids tracked by PD. fk-samples: static poses with the end-effector pose, filtered "
    "by --min-height and --max-distance from --distance-from (the TIAGo IK study's data).\n\n"
    "The format follows --out: .npz (every field), .csv, or .mat (the 35-column transition "
    "layout of the bundled data).\n\n"
    "Example: robomodel data generate pick-and-place --robot baxter-left-arm "
    "--trajectories 10 --rate 100 --out sim.npz; then robomodel bench forward-dynamics "
    "--data sim.npz --out out/sim"
)


@data_app.command("generate", help=_GENERATE_HELP)
@writes(out="file")
def data_generate_cmd(
    kind: KindChoice = typer.Argument(..., help="What to generate."),
    robot: str = robot_option(required=True),
    joints: str | None = joints_option(),
    end_effector: str | None = end_effector_option(),
    out: Path = typer.Option(..., "--out", help="Output file: .npz, .csv or .mat."),
    trajectories: int = typer.Option(10, "--trajectories", min=1, help="How many trajectories."),
    rate: float = typer.Option(100.0, "--rate", min=1.0, help="Sampling rate (Hz)."),
    duration: float = typer.Option(20.0, "--duration", min=0.1, help="Seconds per trajectory."),
    samples: int = typer.Option(10_000, "--samples", min=1, help="fk-samples: how many poses."),
    margin: float = typer.Option(0.2, "--margin", min=0.0, help="Keep this far (rad) from limits."),
    min_height: float | None = typer.Option(
        None, "--min-height", help="fk-samples: lowest end-effector z (m)."
    ),
    max_distance: float | None = typer.Option(
        None, "--max-distance", help="fk-samples: farthest end-effector distance (m)."
    ),
    distance_from: str | None = typer.Option(
        None, "--distance-from", help="fk-samples: the frame of --max-distance."
    ),
    seed: int = seed_option(),
    quiet: bool = quiet_option(),
) -> None:
    from robomodel import collect, robots
    from robomodel.data import write

    try:
        model = robots.resolve(robot, parse_joints(joints), end_effector)
        if kind is KindChoice.fk_samples:
            result = collect.fk_samples(
                model,
                samples,
                seed,
                margin=margin,
                min_height=min_height,
                max_distance=max_distance,
                distance_from=distance_from,
            )
        else:
            options = {
                "n_trajectories": trajectories,
                "rate_hz": rate,
                "seed": seed,
                "duration": duration,
            }
            if kind is not KindChoice.pick_and_place:
                options["margin"] = margin
            with progress(quiet) as bar:
                task = bar.add_task(f"{kind.value} on {robot}", total=trajectories)
                result = collect.generate(
                    kind.value,
                    model,
                    **options,
                    progress=lambda done, total: bar.update(task, completed=done),
                )
        write(result, out)
    except RobomodelError as error:
        _fail(error)
    console.print(
        f"[green]wrote[/] {out}: {len(result)} trajectories, {result.n_samples} samples of "
        f"{result.n_joints} joints ({result.provenance})",
        highlight=False,
    )


_IMPORT_HELP = (
    "Import a robot's logs into robomodel's format.\n\n"
    "Reads a CSV with a header (columns t, q_<joint>, dq_<joint>, tau_<joint>; or map your "
    "own headers with --column FIELD=HEADER) or a ROS 1 / ROS 2 bag (.bag, .mcap, .db3 or a "
    "bag folder) whose sensor_msgs/JointState topic gives q, dq and effort as tau, resampled "
    "onto a uniform grid at --rate. Writes --out as .npz, .csv or .mat.\n\n"
    "Example: robomodel data import run.bag --topic /joint_states --rate 100 --out run.npz"
)


@data_app.command("import", help=_IMPORT_HELP)
@writes(out="file")
def data_import_cmd(
    file: Path = typer.Argument(..., exists=True, help="The log: .csv, .bag, .mcap, .db3, dir."),
    out: Path = typer.Option(..., "--out", help="Output file: .npz, .csv or .mat."),
    topic: str | None = typer.Option(None, "--topic", help="Bags: the JointState topic."),
    joints: str = typer.Option("", "--joints", help="Comma-separated joints to keep, in order."),
    rate: float | None = typer.Option(
        None,
        "--rate",
        min=0.0,
        help="Bags: the rate (Hz) to resample to. CSV: the rate of a log without a time "
        "column (refused for one with a time column, which has its own).",
    ),
    robot: str | None = typer.Option(
        None,
        "--robot",
        help="Which robot the log comes from, recorded in the data (rbd and residual models "
        "use it): a registry name (robomodel robots list) or a path to a URDF.",
    ),
    column: list[str] = typer.Option(
        [],
        "--column",
        help="CSV: FIELD=HEADER[;HEADER...] maps a field (t, trajectory, q, dq, tau, ddq, "
        "pose) to the log's headers, one per joint in joint order; repeat per field. "
        "Example: --column t=stamp --column q=pos1;pos2 --column dq=vel1;vel2 "
        "--column tau=eff1;eff2",
    ),
) -> None:
    from robomodel import robots
    from robomodel.data import read_bag, read_csv, write

    try:
        if robot is not None:  # the label must name a robot the models can load, now
            robots.resolve(robot, any_tip=True)
        if file.suffix.lower() == ".csv":
            columns: dict[str, Any] = {}
            for item in column:
                field, sep, names = item.partition("=")
                if not sep or not field or not names:
                    raise ConfigError(f"--column {item!r}: expected FIELD=HEADER[;HEADER...]")
                parts = names.split(";")
                columns[field.strip()] = parts[0] if field in ("t", "trajectory") else parts
            if rate is not None:
                from robomodel.bench.studies.forward_dynamics import _csv_has_time

                if "t" in columns or _csv_has_time(file):
                    raise ConfigError(
                        f"--rate gives the timing of a CSV without a time column; {file.name} "
                        "has its own time column (it is not resampled): drop --rate"
                    )
            result = read_csv(
                file,
                columns=columns or None,
                rate_hz=rate,
                joint_names=_names(joints, "--joints", what="joint"),
                robot=robot,
            )
        else:
            result = read_bag(
                file,
                topic=topic,
                joint_names=_names(joints, "--joints", what="joint") or None,
                rate_hz=rate,
                robot=robot,
            )
        write(result, out)
    except RobomodelError as error:
        _fail(error)
    console.print(
        f"[green]wrote[/] {out}: {len(result)} trajectories, {result.n_samples} samples, "
        f"joints {', '.join(result.joint_names)}",
        highlight=False,
    )


@app.command("report")
@writes(out="file")
def report_cmd(
    folders: list[Path] = typer.Argument(
        ..., exists=True, file_okay=False, help="One or more results folders."
    ),
    out: Path | None = typer.Option(
        None, "--out", help="The HTML file (default: FOLDER/report.html)."
    ),
    title: str | None = typer.Option(None, "--title", help="The page's title."),
) -> None:
    """Turn results folders into one static HTML page: tables, figures, spec, machine.

    The page is self-contained and runs no script. A folder's files are not
    trusted: links leading out of it, special files, oversized files and
    figures that are not PNG are skipped, each with a note here and on the page.

    Example: robomodel report results/forward-dynamics   (then open its report.html)
    """
    from rich.markup import escape

    from robomodel.bench.report import build_report

    skipped: list[str] = []
    try:
        path = build_report(list(folders), out or folders[0] / "report.html", title, skipped)
    except RobomodelError as error:
        _fail(error)
    for note in skipped:
        console.print(f"[yellow]skipped[/] {escape(note)}")
    console.print(f"[green]wrote[/] {escape(str(path))}")


_TUNE_HELP = (
    "Search a learner's hyperparameters with Optuna, on validation trajectories only.\n\n"
    "The spec's data set is split into a tuning pool (--pool, default the last four "
    "trajectories) and the rest. Each trial scores leave-one-out inside the pool "
    "(log10 nMSE of positions + of velocities, one step). The best parameters are written "
    "to --out as a spec whose test folds are the trajectories outside the pool, for "
    "`robomodel bench forward-dynamics --spec`.\n\n"
    "Parallel trials (--jobs above 1) share --storage (an RDB URL); with --engine ray they "
    "run as Ray tasks, and several machines may point at one storage URL.\n\n"
    "Example: robomodel tune --spec fd.yaml --learner pcesn --trials 40 "
    "--storage sqlite:///study.db --out tuned.yaml"
)


@app.command("tune", help=_TUNE_HELP)
@writes(out="file")
def tune_cmd(
    learner: str = typer.Option(..., "--learner", help="The learner to tune."),
    trials: int = typer.Option(20, "--trials", min=1, help="How many trials to run."),
    spec_file: Path | None = spec_option("The study spec (YAML) whose data set is tuned on."),
    dataset: str | None = typer.Option(None, "--dataset", help="Override the spec's data set."),
    storage: str | None = typer.Option(
        None, "--storage", help="Optuna storage URL, e.g. sqlite:///study.db (resumable)."
    ),
    pool: str = typer.Option("", "--pool", help="Comma-separated tuning trajectories."),
    out: Path = typer.Option(Path("tuned.yaml"), "--out", help="Where to write the tuned spec."),
    engine: EngineChoice = engine_option(),
    jobs: int = jobs_option(),
    address: str | None = address_option(),
    quiet: bool = quiet_option(),
) -> None:
    from dataclasses import replace

    from robomodel.bench.studies.forward_dynamics import StudySpec
    from robomodel.bench.tune import tune

    try:
        spec = StudySpec.from_yaml(spec_file) if spec_file else StudySpec(datasets=("kuka",))
        if dataset:
            spec = replace(spec, datasets=(dataset,))
        with status(quiet, f"tuning {learner}: {trials} trials"):
            tuned, summary = tune(
                spec,
                learner,
                trials,
                storage=storage,
                pool=_indices(pool, "--pool") or None,
                engine=engine.value,
                jobs=jobs,
                address=address,
            )
        tuned.to_yaml(out)
    except RobomodelError as error:
        _fail(error)
    table = Table(title=f"best of {summary['trials_total']} trials of {learner}")
    table.add_column("parameter")
    table.add_column("value")
    for name, value in summary["best_params"].items():
        table.add_row(name, f"{value:.4g}" if isinstance(value, float) else str(value))
    console.print(table)
    console.print(
        f"objective {summary['best_value']:.3f} on pool {list(summary['pool'])}; "
        f"[green]wrote[/] {out} (test folds {list(summary['test_folds'])})"
    )


class TaskChoice(StrEnum):
    inverse_dynamics = "inverse-dynamics"
    forward_kinematics = "forward-kinematics"
    velocity_kinematics = "velocity-kinematics"


class ProtocolChoice(StrEnum):
    batch = "batch"
    online = "online"


class SplitChoice(StrEnum):
    trajectory = "trajectory"
    random = "random"


def _regression_help() -> str:
    from robomodel.bench.studies.regression import learners

    return _REGRESSION_HELP.replace("Learners: ", f"Learners: {', '.join(learners())}; ", 1)


_REGRESSION_HELP = (
    "Compare the regression family on a robot model: inverse dynamics, forward or velocity "
    "kinematics.\n\n"
    "Learners: for "
    "inverse dynamics also rbd (rigid-body parameters identified on the URDF's regressor) "
    "and residual:NAME (NAME learns what the URDF model misses).\n\n"
    "Data: --dataset baxter|kuka (real; ddq by a Savitzky-Golay filter), --data FILE with q, "
    "dq, tau (ddq) columns, or else the robot of --robot (a registry name or a URDF path) "
    "simulated (babbling on a Plant with friction). With --dataset or --data, --robot is the "
    "nominal model of rbd and residual:NAME in place of the robot the data name.\n\n"
    "batch: leave-one-trajectory-out, fit then score; online: one pass through partial_fit, "
    "a learning curve on the held-out trajectory.\n\n"
    "Example: robomodel bench regression --robot planar-3r --learners ls,rbfn,lwpr,rbd "
    "--out out/reg"
)


@study_command(
    "regression",
    help=_regression_help(),
    cls=_live_help(_regression_help),
    seed_help="Seed of the simulated data, the folds and every learner.",
)
def regression_cmd(
    task: TaskChoice = typer.Option(TaskChoice.inverse_dynamics, "--task", help="What to learn."),
    dataset: str | None = typer.Option(None, "--dataset", help="baxter or kuka."),
    simulate: str | None = typer.Option(
        None, "--simulate", hidden=True, help="Old name of --robot without --dataset or --data."
    ),
    data: Path | None = typer.Option(
        None, "--data", exists=True, dir_okay=False, help="Your trajectories (.npz, .csv)."
    ),
    robot: str | None = robot_option(
        None,
        "Without --dataset or --data: the robot simulated (default planar-3r). With them: "
        "the nominal model of rbd and residual:NAME, in place of the robot the data name "
        "(with the data's joints, in their order).",
    ),
    learners: str = typer.Option(
        "", "--learners", help="Comma-separated learner names (listed above)."
    ),
    protocol: ProtocolChoice = typer.Option(
        ProtocolChoice.batch,
        "--protocol",
        help="batch (fit, then score each held-out fold) or online (one pass of partial_fit).",
    ),
    split: SplitChoice = typer.Option(
        SplitChoice.trajectory,
        "--split",
        help="trajectory: leave one trajectory out (extrapolation); random: test on a random "
        "20 % of all samples (interpolation, the SARCOS protocol).",
    ),
    segments: int | None = typer.Option(
        None,
        "--segments",
        min=2,
        help="Cut each recording into K contiguous pieces of equal length: with the "
        "trajectory split, leave one piece out (the honest protocol for one long log).",
    ),
    segment_seconds: float | None = typer.Option(
        None,
        "--segment",
        help="Cut each recording into pieces of SECONDS instead (a last piece under 2 "
        "samples joins the one before).",
    ),
    folds: int = folds_option(3),
    *,
    seed: int,
) -> Any:
    from robomodel.bench.studies.regression import (
        PHYSICS,
        RegressionSpec,
        RegressionStudy,
        check_learner_name,
        study_data,
    )
    from robomodel.bench.studies.regression import learners as regression_learners

    chosen = _names(
        learners,
        "--learners",
        (*regression_learners(), *PHYSICS, "residual:NAME"),
        what="learner",
        check=check_learner_name,
    )
    if simulate is not None and robot is not None:
        raise ConfigError("--simulate is the old name of --robot: give --robot only")
    sources = [s for s in (dataset, simulate and f"simulate:{simulate}", data) if s]
    if len(sources) > 1:
        raise ConfigError("give one of --dataset, --data and --robot (--simulate)")
    if not sources:  # the robot simulated: it names itself, no override
        sources, robot = [f"simulate:{robot or 'planar-3r'}"], None
    name = str(sources[0])
    check_robot(robot)
    if segments is not None and segment_seconds is not None:
        raise ConfigError("give --segments or --segment, not both")
    base = RegressionSpec(
        split=split.value, seed=seed, segments=segments, segment_seconds=segment_seconds
    )
    n = len(study_data(base, name))
    spec = RegressionSpec(
        task=task.value,
        datasets=(name,),
        learners=chosen or base.learners,
        protocol=protocol.value,
        split=split.value,
        folds=None
        if not folds
        else tuple(range(min(folds, n if split is SplitChoice.trajectory else 5))),
        seed=seed,
        robot=robot,
        segments=segments,
        segment_seconds=segment_seconds,
    )
    return RegressionStudy(spec)


# Command groups that live in their own modules (importing them defines their studies).
from robomodel.cli import cutting as _cutting  # noqa: E402, F401
from robomodel.cli import models as _models  # noqa: E402
from robomodel.cli.control import control_app, control_bench_app  # noqa: E402
from robomodel.cli.ik import ik_app  # noqa: E402

app.command("fit", help=_models._FIT_HELP)(_models.fit_cmd)
app.command("predict")(_models.predict_cmd)
app.command("evaluate", help=_models._EVALUATE_HELP)(_models.evaluate_cmd)
app.command("export", help=_models._EXPORT_HELP)(_models.export_cmd)
app.add_typer(control_app, name="control")
app.add_typer(ik_app, name="ik")


def _add_studies() -> None:
    """``robomodel bench NAME`` for every study of the registry, in its order, and the older
    commands that run the same study (``control bench rmrc``, ``ik bench``)."""
    from robomodel.bench import registry

    groups = {"control bench": control_bench_app, "ik": ik_app}
    defined = study_commands()
    missing = [name for name in registry.names() if name not in defined]
    if missing:  # a registered study needs its command: a contributor's mistake, said at once
        raise RuntimeError(f"no command defines the studies {missing}")
    for name in registry.names():
        entry, command = registry.get(name), defined[name]
        # A benchmark run bare prints its help: it would otherwise start hours of work in
        # results/<study>; any option runs it.
        options = {"help": command.help, "no_args_is_help": True}
        if command.cls is not None:
            options["cls"] = command.cls
        bench_app.command(name, **options)(command.function)
        for alias in entry.aliases:
            group, _, sub = alias.rpartition(" ")
            groups[group].command(sub, **options)(command.function)


_add_studies()


def main() -> None:  # pragma: no cover - console entry point
    sys.exit(app())


if __name__ == "__main__":  # pragma: no cover
    main()
