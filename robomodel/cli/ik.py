"""``robomodel ik``: the learned inverse-kinematics pipeline and the solvers.

generate (FK samples to CSV) -> preprocess (statistics, duplicates, scaler,
split, curricula) -> train (a network, saved as .npz) -> bench / solve.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import typer
from rich.table import Table

from robomodel.cli._common import (
    EngineChoice,
    console,
    err_console,
    fail,
    names,
    old_name,
    quiet_option,
    renamed,
    seed_option,
    split,
    status,
    writes,
)
from robomodel.cli._robot import check_robot, robot_option
from robomodel.cli._study import study_command
from robomodel.errors import ConfigError, DataError, RobomodelError

ik_app = typer.Typer(
    help=(
        "Inverse kinematics: generate FK samples, preprocess them, train the study's networks, "
        "compare solvers, solve poses.\n\n"
        "  robomodel ik generate --samples 100000 --out tiago.csv\n\n"
        "  robomodel ik preprocess tiago.csv --out tiago-data --curriculum 5\n\n"
        "  robomodel ik train --data tiago-data --save tiago-ik.npz\n\n"
        "  robomodel bench ik-bench --poses 10000 --solvers hybrid:tiago-ik.npz,tracik "
        "--out out/ik\n\n"
        "  robomodel ik solve --pose 0.6,0.1,0.8,0,0,0,1 --solver hybrid:tiago-ik.npz"
    ),
    no_args_is_help=True,
)

POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
# The study's filters for TIAGo: 0.3 m above the base, within 0.8 m of the shoulder.
_STUDY_FILTERS = {"tiago-arm": (0.3, 0.8, "arm_1_link")}


def _filters(
    robot: str, min_height: float | None, max_distance: float | None, distance_from: str | None
) -> tuple[float | None, float | None, str | None]:
    """The study's filters for its robot unless given; negative values switch one off."""
    height, distance, anchor = _STUDY_FILTERS.get(robot, (None, None, None))
    height = height if min_height is None else (None if min_height < 0 else min_height)
    distance = distance if max_distance is None else (None if max_distance < 0 else max_distance)
    return height, distance, distance_from or anchor


def _samples(
    robot: str,
    n: int,
    seed: int,
    margin: float,
    min_height: float | None,
    max_distance: float | None,
    distance_from: str | None,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    from robomodel import collect

    height, distance, anchor = _filters(robot, min_height, max_distance, distance_from)
    traj = collect.fk_samples(
        robot,
        n,
        seed,
        margin=margin,
        min_height=height,
        max_distance=distance,
        distance_from=anchor,
    )[0]
    return np.asarray(traj.q), np.asarray(traj.pose), tuple(traj.joint_names)


def read_samples(path: Path) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Joints (N, n), poses (N, 7) and joint names of a CSV of ``robomodel ik generate``."""
    try:
        header = path.read_text().split("\n", 1)[0].strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as error:
        raise DataError(f"not a CSV of numbers with a header: {error}", file=path) from None
    missing = [c for c in POSE_COLUMNS if c not in header]
    if missing:
        raise DataError(f"missing pose columns {missing}", file=path)
    joints = tuple(c for c in header if c not in POSE_COLUMNS)
    pose = data[:, [header.index(c) for c in POSE_COLUMNS]]
    q = data[:, [header.index(c) for c in joints]]
    return q, pose, joints


_GENERATE_HELP = (
    "Sample joint values uniformly within the limits shrunk by --margin, keep the poses that "
    "pass the filters (end effector at least --min-height above the base, at most "
    "--max-distance from --distance-from; for tiago-arm the study's 0.3 m and 0.8 m from "
    "arm_1_link by default, a negative value switches a filter off), and write joints and "
    "poses (x, y, z, qx, qy, qz, qw) as a CSV with a header.\n\n"
    "Example: robomodel ik generate --samples 100000 --seed 0 --out tiago.csv"
)


@ik_app.command("generate", help=_GENERATE_HELP)
@writes(out="file")
def generate_cmd(
    out: Path = typer.Option(..., "--out", help="The CSV file to write."),
    robot: str = robot_option("tiago-arm"),
    samples: int = typer.Option(100_000, "--samples", min=1, help="How many poses to keep."),
    margin: float = typer.Option(0.2, "--margin", min=0.0, help="Keep this far (rad) from limits."),
    min_height: float | None = typer.Option(None, "--min-height", help="Lowest z (m)."),
    max_distance: float | None = typer.Option(None, "--max-distance", help="Farthest reach (m)."),
    distance_from: str | None = typer.Option(None, "--distance-from", help="Frame of the reach."),
    seed: int = seed_option(help="Seed of the samples."),
    quiet: bool = quiet_option(),
) -> None:
    import time

    try:
        start = time.perf_counter()
        with status(quiet, f"sampling {samples} poses of {robot}"):
            q, pose, joints = _samples(
                robot, samples, seed, margin, min_height, max_distance, distance_from
            )
        out.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(
            out,
            np.hstack([q, pose]),
            delimiter=",",
            header=",".join(joints + POSE_COLUMNS),
            comments="",
            fmt="%.17g",
        )
    except RobomodelError as error:
        fail(error)
    console.print(f"[green]wrote[/] {out}: {len(q)} poses in {time.perf_counter() - start:.1f} s")


_PREPROCESS_HELP = (
    "Prepare a CSV of `robomodel ik generate` for training, as the study does: remove input "
    "duplicates, encode the orientation (none, quaternion, matrix, 6d), split 70/20/10 "
    "(seeded), fit the scaler (none, standard, minmax, maxabs, robust) on the training part, "
    "and cut the training part into --curriculum K nested parts by distance from the "
    "shoulder.\n\n"
    "Writes to --out: statistics.yaml (min, max, abs max, mean, median, std, quartiles of every "
    "column of the training part, so the scaling can be inverted), X_{train,validation,test}.npy "
    "(scaled inputs), Y_*.npy (joints, rad), pose_*.npy (raw poses), curriculum_K.npy (index "
    "arrays into the training part) and preprocess.json (the settings and counts).\n\n"
    "Example: robomodel ik preprocess tiago.csv --scaler robust --curriculum 5 --out tiago-data"
)


@ik_app.command("preprocess", help=_PREPROCESS_HELP)
@writes(out="folder")
def preprocess_cmd(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="A CSV of ik generate."),
    out: Path = typer.Option(..., "--out", help="Output folder."),
    encoding: str = typer.Option("quaternion", "--encoding", help="none, quaternion, matrix, 6d."),
    scaler: str = typer.Option(
        "robust", "--scaler", help="none, standard, minmax, maxabs, robust."
    ),
    curriculum: int = typer.Option(0, "--curriculum", min=0, help="K nested parts (0: none)."),
    curriculum_mode: str = typer.Option(
        "distance", "--curriculum-mode", help="distance (equal steps) or count (equal counts)."
    ),
    robot: str = robot_option("tiago-arm", "Its shoulder anchors the curriculum."),
    seed: int = seed_option(help="Seed of the split."),
) -> None:
    from robomodel.data import preprocess as pp
    from robomodel.data.encodings import encode
    from robomodel.robots import resolve

    try:
        q, pose, joints = read_samples(file)
        if len(joints) == 0:
            raise DataError("no joint columns", file=file)
        kept_pose, kept_q, removed = pp.remove_input_duplicates(pose, q)
        parts = pp.split(kept_pose, kept_q, seed=seed)
        width = encode(kept_pose[:1], encoding).shape[1]
        names = [f"in_{i}" for i in range(width)]
        train_x = encode(parts["train"][0], encoding)
        stats = pp.column_statistics(np.hstack([train_x, parts["train"][1]]), names + list(joints))
        center, scale = pp.affine_from_statistics(scaler, stats, names)
        out.mkdir(parents=True, exist_ok=True)
        pp.write_statistics(stats, out / "statistics.yaml")
        pp.save_split(
            {k: ((encode(p, encoding) - center) / scale, y) for k, (p, y) in parts.items()}, out
        )
        for name, (p, _) in parts.items():
            np.save(out / f"pose_{name}.npy", p)
        n_parts = 0
        if curriculum:
            model = resolve(robot)
            frame = _filters(robot, None, None, None)[2] or model.model.names[1]
            anchor = model.position(model.neutral(), frame)
            for i, idx in enumerate(
                pp.curriculum(parts["train"][0], anchor, curriculum, curriculum_mode)
            ):
                np.save(out / f"curriculum_{i}.npy", idx)
            n_parts = curriculum
        settings = {
            "source": str(file),
            "encoding": encoding,
            "scaler": scaler,
            "input_columns": names,
            "joints": list(joints),
            "seed": seed,
            "rows": len(q),
            "duplicates_removed": removed,
            "sizes": {k: len(v[0]) for k, v in parts.items()},
            "curriculum": n_parts,
            "curriculum_mode": curriculum_mode if n_parts else None,
        }
        (out / "preprocess.json").write_text(json.dumps(settings, indent=2) + "\n")
    except RobomodelError as error:
        fail(error)
    sizes = settings["sizes"]
    console.print(
        f"[green]wrote[/] {out}: {removed} duplicates removed; train {sizes['train']}, "
        f"validation {sizes['validation']}, test {sizes['test']}"
        + (f"; {n_parts} curriculum parts" if n_parts else "")
    )


def _load_prepared(folder: Path) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], list, dict]:
    """The split (q, pose) of a preprocess folder, its curriculum parts and settings."""
    from robomodel.data import preprocess as pp

    settings_file = folder / "preprocess.json"
    if not settings_file.exists():
        raise DataError("not a folder of `robomodel ik preprocess`", file=settings_file)
    try:
        settings = json.loads(settings_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:
        raise DataError(f"not readable JSON: {error}", file=settings_file) from None
    n_parts = settings.get("curriculum") if isinstance(settings, dict) else None
    if not (isinstance(n_parts, int) and not isinstance(n_parts, bool) and 0 <= n_parts <= 1000):
        raise DataError("expected an object with 'curriculum': 0 to 1000", file=settings_file)
    for key in ("encoding", "scaler"):
        if not isinstance(settings.get(key), str):
            raise DataError("expected a string", file=settings_file, field=key)
    parts = {}
    for name in ("train", "validation", "test"):
        parts[name] = (
            pp.read_split_array(folder / f"Y_{name}.npy"),
            pp.read_split_array(folder / f"pose_{name}.npy"),
        )
    n_train = len(parts["train"][0])
    curricula = [
        pp.read_index_array(folder / f"curriculum_{i}.npy", n_train) for i in range(n_parts)
    ]
    return parts, curricula, settings


def _params(value: str | None) -> dict[str, Any]:
    """Network hyperparameters: a YAML file, or inline YAML / JSON."""
    from robomodel.cli.models import parse_params

    return parse_params(value)


@ik_app.command("configs")
@writes(out="folder")
def ik_configs_cmd(
    out: Path = typer.Option(..., "--out", help="Folder for one YAML file per network."),
) -> None:
    """Write each network's hyperparameters (the study's) as NAME.yaml, to edit and train with.

    Example: robomodel ik configs --out configs && robomodel ik train --network simple-mlp
    --params configs/simple-mlp.yaml --save simple.npz
    """
    import yaml

    from robomodel.learners.neural.ik_networks import NETWORKS, default_params

    out.mkdir(parents=True, exist_ok=True)
    for name in NETWORKS:
        path = out / f"{name}.yaml"
        path.write_text(
            f"# {name}: hyperparameters of the TIAGo IK study's network "
            "(robomodel ik train --params this file)\n"
            + yaml.safe_dump(default_params(name), sort_keys=False)
        )
        console.print(f"wrote {path}")


_TRAIN_HELP = (
    "Train a network from target poses to joints, and save it (.npz, no pickle).\n\n"
    "Data: --data DIR (a folder of `robomodel ik preprocess`, with its encoding, scaler and "
    "curriculum), or FK samples generated here (--samples, --margin, filters as in "
    "`ik generate`), split 70/20/10.\n\n"
    "--loss joint is the study's joint-space MSE; pose trains through a differentiable forward "
    "kinematics on the pose distance (what a redundant arm needs); joint+pose adds a small "
    "joint term. --params sets the network's hyperparameters (YAML file or inline).\n\n"
    "Example (the study): robomodel ik train --samples 100000 --network simple-mlp "
    "--save simple.npz\n\n"
    "Example (ours): robomodel ik train --samples 400000 --network deep-mlp "
    "--params '{num_layers: [4], units: [256], activation: silu}' --loss pose --lr 1e-3 "
    "--lr-min 1e-6 --lr-factor 0.3 --patience 3 --batch-size 512 --scaler standard "
    "--epochs 60 --save tiago-ik.npz"
)


@ik_app.command("train", help=_TRAIN_HELP)
@writes(save="file", log="file")
def train_cmd(
    save: Path = typer.Option(..., "--save", help="Where to write the trained model (.npz)."),
    data: Path | None = typer.Option(None, "--data", help="A folder of `ik preprocess`."),
    robot: str = robot_option("tiago-arm"),
    samples: int = typer.Option(100_000, "--samples", min=10, help="FK samples to learn from."),
    margin: float = typer.Option(0.2, "--margin", min=0.0, help="Samples: margin (rad)."),
    min_height: float | None = typer.Option(None, "--min-height", help="Samples: lowest z."),
    max_distance: float | None = typer.Option(None, "--max-distance", help="Samples: reach."),
    network: str = typer.Option(
        "simple-mlp", "--network", help="simple-mlp, deep-mlp, subnet-mlp, cnn, simple-rnn or lstm."
    ),
    params: str | None = typer.Option(None, "--params", help="Network hyperparameters (YAML)."),
    encoding: str = typer.Option("quaternion", "--encoding", help="none, quaternion, matrix, 6d."),
    scaler: str = typer.Option(
        "robust", "--scaler", help="none, standard, minmax, maxabs, robust."
    ),
    loss: str = typer.Option("joint", "--loss", help="joint (the study), pose or joint+pose."),
    epochs: int = typer.Option(500, "--epochs", min=1, help="At most this many epochs."),
    lr: float = typer.Option(0.1, "--lr", min=0.0, help="Starting learning rate."),
    lr_min: float = typer.Option(1e-4, "--lr-min", min=0.0, help="Smallest learning rate."),
    lr_factor: float = typer.Option(0.1, "--lr-factor", help="Rate factor at each stall."),
    patience: int = typer.Option(10, "--patience", min=1, help="Epochs of stall before a drop."),
    batch_size: int = typer.Option(256, "--batch-size", min=1, help="Minibatch size."),
    curriculum: str = typer.Option(
        "none", "--curriculum", help="With --data: none, plateau or threshold."
    ),
    threads: int = typer.Option(1, "--threads", min=1, help="Torch CPU threads."),
    log: Path | None = typer.Option(None, "--log", help="A CSV of the per-epoch history."),
    seed: int = seed_option(help="Seed of the samples, split and network."),
    quiet: bool = quiet_option(),
) -> None:
    import time

    import torch
    from rich.progress import Progress

    from robomodel.data.preprocess import split as split_data
    from robomodel.models.inverse_kinematics import InverseKinematics, TrainingConfig

    torch.set_num_threads(threads)
    try:
        curricula: list = []
        if data is not None:
            parts, curricula, settings = _load_prepared(data)
            encoding, scaler = settings["encoding"], settings["scaler"]
        else:
            with status(quiet, f"sampling {samples} poses of {robot}"):
                q, pose, _ = _samples(robot, samples, seed, margin, min_height, max_distance, None)
            parts = {k: (y, x) for k, (x, y) in split_data(pose, q, seed=seed).items()}
        config = TrainingConfig(
            lr_start=lr,
            lr_min=min(lr_min, lr),
            lr_factor=lr_factor,
            patience=patience,
            max_epochs=epochs,
            batch_size=batch_size,
            loss=loss,
            curriculum=curriculum if curricula else "none",
        )
        model = InverseKinematics(
            robot, network, encoding, scaler, _params(params), config=config, seed=seed
        )
        start = time.perf_counter()
        with Progress(console=err_console, disable=quiet, transient=True) as bar:
            task = bar.add_task(
                f"training {network} on {len(parts['train'][0])} poses", total=epochs
            )

            def show(row: dict[str, float]) -> None:
                bar.update(
                    task,
                    completed=row["epoch"] + 1,
                    description=f"epoch {row['epoch'] + 1}: {row['position_error_m']:.4f} m, "
                    f"{row['orientation_error_rad']:.3f} rad",
                )

            model.fit(*parts["train"], parts["validation"], curricula or None, log, show)
        seconds = time.perf_counter() - start
        _, pose_test = parts["test"]
        position, angle = model.pose_errors(model.predict(pose_test), pose_test)
        meta = {
            "samples": len(parts["train"][0]) + len(parts["validation"][0]) + len(pose_test),
            "seed": seed,
            "epochs_run": len(model.history_),
            "train_seconds": seconds,
            "test_position_error_m_mean": float(np.mean(position)),
            "test_orientation_error_rad_mean": float(np.mean(angle)),
        }
        model.save(save, meta=meta)
    except RobomodelError as error:
        fail(error)
    console.print(
        f"[green]saved[/] {save}: test ({len(pose_test)} poses) mean position error "
        f"{np.mean(position):.4f} m (median {np.median(position):.4f}), orientation "
        f"{np.mean(angle):.3f} rad after {len(model.history_)} epochs, {seconds:.0f} s"
    )


_BENCH_HELP = (
    "Compare IK solvers on the same random reachable poses (joints uniform within the "
    "limits; success at TRAC-IK's 1e-5 m and 1e-5 rad, and at 1 mm / 0.01 rad).\n\n"
    "Solvers: nr, lm (KDL's, from all joints 0), nr:learned:MODEL, lm:learned:MODEL (from the "
    "network's guess), batch, learned:MODEL, hybrid:MODEL (MODEL: a file of `ik train`), "
    "tracik (pytracik), ikpy.\n\n"
    "Each solver is a cell of the benchmark engine: cells are stored as they finish, so a "
    "rerun resumes, and --engine ray runs them on Ray. This bench measures speed: by default "
    "the cells run one at a time; --jobs above 1 (or Ray) runs solvers side by side, and "
    "their timings then compete for the cores. --solver-processes splits the poses of batch "
    "and hybrid:MODEL across that many processes inside their cell (a setting of the solver "
    "measured: the table's workers column; the other solvers run in one process).\n\n"
    "Writes results.json, results.parquet, results.md, ik_errors.png and spec.json to --out.\n\n"
    "Example: robomodel bench ik-bench --poses 10000 --solvers hybrid:tiago-ik.npz,tracik "
    "--solver-processes 2 --out out/ik"
)


@study_command("ik-bench", help=_BENCH_HELP, seed_help="Seed of the poses.")
def bench_cmd(
    robot: str = robot_option("tiago-arm"),
    poses: int = typer.Option(1000, "--poses", min=1, help="Random reachable poses."),
    solvers: str = typer.Option("nr,lm,batch", "--solvers", help="Comma-separated solvers."),
    solver_processes: int = typer.Option(
        1,
        "--solver-processes",
        min=1,
        help="batch and hybrid:MODEL: processes each splits its poses across, in its cell.",
    ),
    workers: int | None = old_name("--workers", "--solver-processes", min=1),
    *,
    seed: int,
    jobs: int,
    engine: EngineChoice,
) -> Any:
    from robomodel.bench.studies.ik_bench import SOLVERS, IkBenchSpec, IkBenchStudy

    check_robot(robot)
    solver_processes = renamed(
        solver_processes, workers, new="--solver-processes", old="--workers", default=1
    )
    chosen = names(solvers, "--solvers", SOLVERS, what="solver")
    spec = IkBenchSpec(
        robot=robot,
        n_poses=poses,
        seed=seed,
        solvers=chosen or IkBenchSpec.solvers,
        solver_processes=solver_processes,
    )
    if len(spec.solvers) > 1 and (jobs > 1 or engine is EngineChoice.ray):
        # A speed study: say so where the timings of one run are not comparable.
        err_console.print(
            "note: solvers run side by side: their timings compete for the cores "
            "(--jobs 1 and --engine local run them one at a time)",
            style="yellow",
            markup=False,
            soft_wrap=True,
        )
    return IkBenchStudy(spec)


_SOLVE_HELP = (
    "Joint values for one target pose (--pose x,y,z,qx,qy,qz,qw; m, unit quaternion) or for "
    "every row of a CSV (--poses FILE with columns x, y, z, qx, qy, qz, qw), by --solver "
    "(hybrid:MODEL, learned:MODEL, batch, nr, lm, nr:learned:MODEL, lm:learned:MODEL, tracik, "
    "ikpy). Prints the joints with the position and orientation errors reached; --out writes "
    "them as a CSV.\n\n"
    "Example: robomodel ik solve --pose 0.6,0.1,0.8,0,0,0,1 --solver hybrid:tiago-ik.npz"
)


def _check_poses(target: np.ndarray, file: Path | None) -> None:
    """Refuse a NaN or infinite target pose, naming its column and row (a solver would
    return some joints for it and the command exit 0)."""
    bad = ~np.isfinite(target)
    if bad.any():
        row, column = (int(i) for i in np.argwhere(bad)[0])
        where = "" if file is not None else " in --pose"
        raise DataError(
            f"pose {POSE_COLUMNS[column]} is {target[row, column]}{where}: poses must be finite",
            file=file,
            field=POSE_COLUMNS[column],
            row=row,
        )


@ik_app.command("solve", help=_SOLVE_HELP)
@writes(out="file")
def solve_cmd(
    pose: str | None = typer.Option(None, "--pose", help="x,y,z,qx,qy,qz,qw"),
    poses: Path | None = typer.Option(None, "--poses", exists=True, help="A CSV of poses."),
    solver: str = typer.Option("batch", "--solver", help="Which solver."),
    robot: str = robot_option("tiago-arm"),
    out: Path | None = typer.Option(None, "--out", help="A CSV of the joints and errors."),
) -> None:
    from scipy.spatial.transform import Rotation

    from robomodel.bench.studies.ik_bench import make_solver
    from robomodel.robots import resolve

    try:
        if (pose is None) == (poses is None):
            raise ConfigError("give one of --pose and --poses")
        if pose is not None:
            try:
                values = [float(v) for v in split(pose)]
            except ValueError:
                raise ConfigError(f"--pose {pose!r}: not 7 numbers x,y,z,qx,qy,qz,qw") from None
            if len(values) != 7:
                raise ConfigError(f"--pose needs 7 numbers x,y,z,qx,qy,qz,qw, got {len(values)}")
            target = np.array([values])
        else:
            header = poses.read_text().split("\n", 1)[0].strip().split(",")
            missing = [c for c in POSE_COLUMNS if c not in header]
            if missing:
                raise DataError(f"missing pose columns {missing}", file=poses)
            table_data = np.loadtxt(poses, delimiter=",", skiprows=1, ndmin=2)
            target = table_data[:, [header.index(c) for c in POSE_COLUMNS]]
        _check_poses(target, None if pose is not None else poses)
        norm = np.linalg.norm(target[:, 3:], axis=1)
        if np.any(norm < 1e-9):
            raise DataError("a quaternion of zero norm", row=int(np.argmin(norm)))
        target[:, 3:] /= norm[:, None]
        model = resolve(robot)
        rotations = Rotation.from_quat(target[:, 3:]).as_matrix()
        q = make_solver(solver, model)(target, rotations)
        reached = model.fk(q)
        position = np.linalg.norm(reached.position - target[:, :3], axis=1)
        angle = Rotation.from_matrix(rotations @ np.swapaxes(reached.rotation, 1, 2)).magnitude()
    except (RobomodelError, ValueError) as error:
        fail(error if isinstance(error, RobomodelError) else DataError(str(error)))
    if out is not None:
        names = ",".join((*model.joint_names, "position_error_m", "orientation_error_rad"))
        np.savetxt(
            out, np.hstack([q, position[:, None], angle[:, None]]), delimiter=",",
            header=names, comments="", fmt="%.12g",
        )  # fmt: skip
        console.print(f"[green]wrote[/] {out}: {len(q)} solutions")
    if len(q) <= 20:
        table = Table(title=f"{solver} on {len(q)} pose(s)")
        for name in (*model.joint_names, "pos err (m)", "rot err (rad)"):
            table.add_column(name, justify="right")
        for row, p, a in zip(q, position, angle, strict=True):
            table.add_row(*(f"{v:.5f}" for v in row), f"{p:.2e}", f"{a:.2e}")
        console.print(table)
    else:
        console.print(
            f"{len(q)} poses: {np.mean((position <= 1e-5) & (angle <= 1e-5)):.2%} within "
            f"1e-5 m / 1e-5 rad; mean position error {position.mean():.2e} m"
        )


_STUDY_HELP = (
    "Reproduce the TIAGo deep-learning IK study's tables: orientation encodings (Table 2), "
    "normalisations (3), the six networks (4), curricula (5), and networks against Newton-"
    "Raphson and Levenberg-Marquardt (6, with ours beside them: a pose-loss MLP, NR/LM from "
    "its guess, the hybrid solver), the study's numbers in a column beside ours.\n\n"
    "Scale (defaults): 10,000 samples for Tables 2-3 (as the study), 20,000 for 4-6 (the "
    "study: 100,000), at most 200 epochs (the study: 500), DeepMlp and CNN 10 epochs, the "
    "LSTM (15 M weights) 2 epochs on 1,000 samples. Cells "
    "are stored as they finish: a rerun resumes.\n\n"
    "Writes results.json, results.parquet, results.md, ik_study.png and spec.json to --out.\n\n"
    "Example: robomodel bench ik-study --jobs 2 --out out/ik-study"
)


@study_command("ik-study", help=_STUDY_HELP, seed_help="Seed of the samples, splits and networks.")
def ik_study_cmd(
    samples: int = typer.Option(20_000, "--samples", min=100, help="Tables 4-6: FK samples."),
    samples_small: int = typer.Option(
        10_000, "--samples-small", min=100, help="Tables 2-3: FK samples."
    ),
    epochs: int = typer.Option(200, "--epochs", min=1, help="At most this many epochs."),
    max_epochs: int | None = old_name("--max-epochs", "--epochs", min=1),
    tables: str = typer.Option(
        "encoding,scaler,network,curriculum,classic", "--tables", help="Which tables to run."
    ),
    *,
    seed: int,
) -> Any:
    from robomodel.bench.studies.ik_study import TABLES, IkStudy, IkStudySpec

    epochs = renamed(epochs, max_epochs, new="--epochs", old="--max-epochs", default=200)
    spec = IkStudySpec(
        samples=samples,
        samples_small=samples_small,
        max_epochs=epochs,
        seed=seed,
        tables=names(tables, "--tables", TABLES, what="table"),
    )
    return IkStudy(spec)
