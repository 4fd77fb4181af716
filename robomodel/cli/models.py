"""``robomodel fit``, ``predict`` and ``evaluate``: one model of any task, from a log to a file.

Every task of :mod:`robomodel.models.tasks` (``--task``), any robot (a registry name or
a URDF path: ``--robot``, ``--joints``, ``--end-effector``) and any log
:func:`robomodel.data.read` reads (``--data``, with ``--rate`` and ``--topic`` where the
file needs them) or a bundled data set (``--dataset``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import typer
from rich.markup import escape
from rich.table import Table

from robomodel.cli._common import (
    console,
    fail,
    indices,
    quiet_option,
    seed_option,
    spec_option,
    status,
    writes,
)
from robomodel.cli._robot import (
    check_robot,
    end_effector_option,
    joints_option,
    parse_joints,
    robot_option,
)
from robomodel.errors import ConfigError, ModelError, RobomodelError

__all__ = ["evaluate_cmd", "export_cmd", "fit_cmd", "predict_cmd"]

RATE_HELP = (
    "Sampling rate (Hz) of a --data file that stores no time: a .mat, or a CSV or a plain "
    "NumPy .npz without 't' (a ROS bag is resampled to it). Refused for a file with its "
    "own time (robomodel's .npz, a CSV or NumPy log with 't') and a bundled data set."
)
_TASKS = (
    "forward-dynamics",
    "inverse-dynamics",
    "forward-kinematics",
    "velocity-kinematics",
    "inverse-kinematics",
)


# -- the options every model command shares -------------------------------------------------


def _dataset_option() -> Any:
    return typer.Option(None, "--dataset", help="A bundled data set (robomodel datasets).")


def _data_option(what: str) -> Any:
    return typer.Option(
        None,
        "--data",
        exists=True,
        help=f"{what}: a .csv, .npz (robomodel's or plain NumPy), .mat, or a ROS 1/2 bag or "
        ".mcap (with --topic).",
    )


def _topic_option() -> Any:
    return typer.Option(None, "--topic", help="A bag's sensor_msgs/JointState topic.")


def _rate_option() -> Any:
    return typer.Option(None, "--rate", min=0.0, help=RATE_HELP)


def load_data(
    dataset: str | None, data: Path | None, rate: float | None, topic: str | None = None
) -> Any:
    """The trajectories of ``--dataset`` or ``--data`` (exactly one), read as given."""
    from robomodel.bench.studies.forward_dynamics import load_dataset
    from robomodel.data import read

    if (dataset is None) == (data is None):
        raise ConfigError("give exactly one of --dataset and --data")
    if dataset is not None and (rate is not None or topic is not None):
        raise ConfigError(
            f"--rate and --topic apply to a --data file; the bundled data set {dataset!r} has "
            "its own rate and fields"
        )
    if topic is not None:
        return read(data, topic=topic, rate_hz=rate)
    # load_dataset refuses a rate for a file with its own timing (.npz, a CSV with 't').
    return load_dataset(str(data) if data else dataset, rate)


def _labelled(trajs: Any, robot: str | None, joints: tuple[str, ...] | None) -> Any:
    """The data as ``--robot`` and ``--joints`` name them.

    ``--joints`` names the data's joint columns, in order, by the URDF's joints (a log's
    ``q_0, q_1, ...`` are no URDF's names); ``--robot`` labels data that name no robot
    (data that name another keep their label: the robot is then the nominal model only).
    """
    from robomodel.data import TrajectorySet

    if joints is not None and len(joints) != trajs.n_joints:
        raise ConfigError(
            f"--joints names {len(joints)} joints, the data have {trajs.n_joints} "
            f"({', '.join(trajs.joint_names)})"
        )
    changes: dict[str, Any] = {}
    if joints is not None:
        changes["joint_names"] = joints
    if robot is not None and trajs.robot is None:
        changes["robot"] = robot
    if not changes:
        return trajs
    return TrajectorySet(
        [replace(t, **changes) for t in trajs], name=trajs.name, provenance=trajs.provenance
    )


def _robot_of(
    robot: str | None, data_robot: str | None, joints: Any, end_effector: str | None
) -> Any:
    """The robot the model uses: ``--robot``, else the data's; a Robot where ``--joints`` or
    ``--end-effector`` choose its chain, else the name (the model orders it as the data)."""
    from robomodel import robots

    chosen = robot or data_robot
    if chosen is None:
        if end_effector is not None:
            raise ConfigError("--end-effector needs a robot: give --robot")
        return None
    if end_effector is None and joints is None:
        return chosen
    return robots.resolve(chosen, joints, end_effector, any_tip=end_effector is None)


# -- fit ------------------------------------------------------------------------------------

_FIT_HELP = (
    "Fit a model of one task on trajectories and save it (.npz, no pickle).\n\n"
    "Tasks (--task): forward-dynamics (the next state (q, dq) from the state and the "
    "torque; default), inverse-dynamics (tau from q, dq, ddq), forward-kinematics (the "
    "end-effector position from q), velocity-kinematics (its velocity from q, dq), "
    "inverse-kinematics (q from an end-effector pose).\n\n"
    "Learners (--learner): forward dynamics takes the learners of `bench forward-dynamics`; "
    "inverse dynamics and the kinematics take every static regressor (`bench regression`); "
    "inverse kinematics a network of `ik train` (simple-mlp, deep-mlp, ...). On the two "
    "dynamics tasks, rbd (the rigid body identified on the URDF) and residual:NAME (NAME "
    "learns what the URDF's dynamics miss) need a robot: --robot, or the robot the data "
    "name.\n\n"
    "The model keeps the robot it was fitted for (a URDF's text, not its path), the joint "
    "names and the rate, so it reloads on any machine and refuses data of another robot.\n\n"
    "Example: robomodel fit --task inverse-dynamics --data log.csv --robot ur10.urdf "
    "--learner residual:ridge --save ur10-id.npz"
)


@writes(save="file")
def fit_cmd(
    learner: str = typer.Option(..., "--learner", help="A learner of the task (see above)."),
    save: Path = typer.Option(..., "--save", help="Where to write the fitted model (.npz)."),
    task: str = typer.Option(
        "forward-dynamics", "--task", help=f"What the model learns: {', '.join(_TASKS)}."
    ),
    dataset: str | None = _dataset_option(),
    data: Path | None = _data_option("Your trajectories"),
    rate: float | None = _rate_option(),
    topic: str | None = _topic_option(),
    robot: str | None = robot_option(
        extra="Labels data that name none; the nominal model of rbd and residual:NAME; the "
        "kinematics of the targets where the data record no pose."
    ),
    joints: str | None = joints_option(),
    end_effector: str | None = end_effector_option(),
    exclude: str = typer.Option(
        "", "--exclude", help="Comma-separated trajectory indices to hold out."
    ),
    params: str | None = typer.Option(
        None,
        "--params",
        help="The learner's hyperparameters: a YAML file or inline YAML, e.g. "
        "'{alpha: 0.1}'. Inverse kinematics: the network's, and max_epochs, batch_size, "
        "lr_start, loss, encoding, scaler.",
    ),
    spec_file: Path | None = spec_option(
        "Forward dynamics: take the learner's parameters from this spec."
    ),
    seed: int = seed_option(help="Seed of the learner's random choices."),
    quiet: bool = quiet_option(),
) -> None:
    from robomodel.bench.studies.factory import make_model
    from robomodel.bench.studies.forward_dynamics import StudySpec, data_checksum
    from robomodel.models.tasks import task as task_entry

    try:
        entry = task_entry(task)
        check_robot(robot)
        if spec_file is not None and task != "forward-dynamics":
            raise ConfigError("--spec gives forward-dynamics parameters; use --params")
        if spec_file is not None and params is not None:
            raise ConfigError("give --spec or --params, not both")
        order = parse_joints(joints)
        trajs = _labelled(load_data(dataset, data, rate, topic), robot, order)
        held = set(indices(exclude, "--exclude", len(trajs)))
        settings = (
            StudySpec.from_yaml(spec_file).learner_params.get(learner, {})
            if spec_file
            else parse_params(params)
        )
        model = make_model(
            task,
            learner,
            robot=_robot_of(robot, trajs.robot, order, end_effector),
            seed=seed,
            params=settings,
            n_joints=trajs.n_joints,
        )
        train = [t for i, t in enumerate(trajs) if i not in held]
        if not train:
            raise ConfigError("--exclude leaves no trajectory to fit")
        with status(quiet, f"fitting {learner} ({task}) on {len(train)} trajectories"):
            model.fit(train)
        source = str(data) if data else dataset
        model.save(
            save,
            meta={
                "task": task,
                "learner": learner,
                "params": settings,
                "seed": seed,
                "data": source,
                "data_sha256": data_checksum(source),
                "excluded": sorted(held),
                "joint_names": list(trajs.joint_names),
                "rate_hz": trajs.rate_hz,
                "robot": trajs.robot,
                "inputs": ", ".join(model.inputs),
                "outputs": ", ".join(model.outputs),
            },
        )
    except (RobomodelError, ValueError) as error:
        fail(error)
    console.print(
        f"[green]saved[/] {escape(str(save))}: {escape(learner)} ({entry.predicts}) fitted on "
        f"{len(train)} trajectories",
        soft_wrap=True,
    )


def parse_params(value: str | None) -> dict[str, Any]:
    """``--params``: a YAML file or inline YAML mapping (safe_load: no tags, no code)."""
    import yaml

    if not value:
        return {}
    path = Path(value)
    text = path.read_text(encoding="utf-8") if path.is_file() else value
    try:
        params = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        reason = getattr(error, "problem", None) or type(error).__name__
        raise ConfigError(f"--params is neither a YAML file nor YAML: {reason}{where}") from None
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise ConfigError("--params must be a mapping of names to values, e.g. '{alpha: 0.1}'")
    return params


# -- loading a model ------------------------------------------------------------------------


def _load_model(path: Path) -> Any:
    import robomodel
    from robomodel.models.base import Model

    model = robomodel.load(path)
    if not isinstance(model, Model):
        raise ModelError(
            f"{path} holds a {type(model).__name__}, a learner alone: predict and evaluate "
            "take a model written by `robomodel fit` (or a model's save())"
        )
    return model


def _model_data(model: Any, trajs: Any, allow_mismatch: bool) -> list[Any]:
    """The trajectories as the model takes them, every one checked before any work."""
    inputs = [model.relabel(t) for t in trajs] if allow_mismatch else list(trajs)
    for traj in inputs:
        try:
            model.check_data(traj)
        except ModelError as error:
            raise ModelError(f"{error}; --allow-mismatch predicts anyway") from error
    return inputs


def _allow_mismatch_option() -> Any:
    return typer.Option(
        False,
        "--allow-mismatch",
        help="Go on where the data's robot, joint names or rate differ from the model's (the "
        "data are taken as the model's; the joint count must match).",
    )


def _model_option() -> Any:
    return typer.Option(
        ..., "--model", exists=True, dir_okay=False, help="A model written by `robomodel fit`."
    )


# -- predict --------------------------------------------------------------------------------


def _left_out(traj: Any, defined: np.ndarray) -> tuple[str, str]:
    """The joints whose nMSE is undefined: the table's 'left out' cell, and the reason
    (empty strings when every joint has one)."""
    if traj.n_samples == 2:
        return "all", "one transition: nMSE undefined for every joint"
    n = traj.n_joints
    parts = [
        f"{label} {', '.join(traj.joint_names[j] for j in np.flatnonzero(~mask))}"
        for label, mask in (("q", defined[:n]), ("dq", defined[n:]))
        if not mask.all()
    ]
    if not parts:
        return "", ""
    cell = "; ".join(parts)
    return cell, f"{cell}: constant in the data, nMSE undefined (left out of the mean)"


def _score(err: np.ndarray, defined: np.ndarray, stopped: str | None) -> str:
    """One nMSE cell: the mean over the joints where it is defined, or why there is none."""
    if stopped:
        return stopped
    return f"{np.mean(err[defined]):.3g}" if defined.any() else "undefined"


def _first_bad_row(states: np.ndarray) -> int | None:
    """The first predicted row with a non-finite value (a diverged rollout), or None."""
    bad = ~np.isfinite(states).all(axis=1)
    return int(np.argmax(bad)) if bad.any() else None


@writes(out="file")
def predict_cmd(
    model_path: Path = _model_option(),
    dataset: str | None = _dataset_option(),
    data: Path | None = _data_option("Trajectories to predict"),
    rate: float | None = _rate_option(),
    topic: str | None = _topic_option(),
    joints: str | None = joints_option(),
    rollout: bool = typer.Option(
        False,
        "--rollout",
        help="Forward dynamics: free-running from the first state instead of one step.",
    ),
    out: Path | None = typer.Option(
        None,
        "--out",
        help="Write the predictions: forward dynamics as trajectories (.npz or .csv); "
        "other tasks as a table of t, trajectory and the outputs (.csv or .npz).",
    ),
    allow_mismatch: bool = _allow_mismatch_option(),
) -> None:
    """Predict with a saved model and print the nMSE of each trajectory.

    The model refuses data of another robot, other joints or another rate (beyond 1 %)
    than it was fitted on, unless --allow-mismatch. A joint that is constant in the data
    (a locked joint; a trajectory of one transition) has no nMSE: the table names it and
    averages the other joints. A rollout that diverges is reported as 'diverged at step
    k' (the k-th predicted sample) and --out gets its finite part.

    Example: robomodel predict --model kuka.npz --dataset kuka --out pred.npz
    """
    from robomodel.models import ForwardDynamics

    try:
        model = _load_model(model_path)
        trajs = _labelled(load_data(dataset, data, rate, topic), None, parse_joints(joints))
        inputs = _model_data(model, trajs, allow_mismatch)
        if isinstance(model, ForwardDynamics):
            _predict_states(model, model_path, trajs, inputs, rollout, out)
            return
        if rollout:
            raise ConfigError(f"--rollout is for forward dynamics; this model is {model.task}")
        _predict_outputs(model, model_path, trajs, inputs, out)
    except RobomodelError as error:
        fail(error)


def _predict_outputs(model: Any, model_path: Path, trajs: Any, inputs: list, out: Any) -> None:
    """predict for a model of any task but forward dynamics: table, and --out."""
    from robomodel.eval.metrics import nmse_where_defined

    table = Table(title=escape(f"{model_path.name}: {model.task} nMSE"))
    for col in ("trajectory", "samples", "nMSE (mean)", "left out"):
        table.add_column(col)
    rows, names = [], []
    for i, (traj, given) in enumerate(zip(trajs, inputs, strict=True)):
        pred = np.asarray(model.predict(given), dtype=np.float64)
        err, defined = nmse_where_defined(np.asarray(model.targets(given)), pred)
        left = ", ".join(c for c, d in zip(model.outputs, defined, strict=True) if not d)
        table.add_row(str(i), str(len(pred)), _score(err, defined, None), escape(left))
        rows.append(np.column_stack([traj.t[: len(pred)], np.full(len(pred), i), pred]))
        names.append(traj.name or str(i))
    console.print(table)
    if out is not None:
        _write_outputs(out, np.vstack(rows), ("t", "trajectory", *model.outputs), names)
        console.print(f"[green]wrote[/] {escape(str(out))}: {sum(map(len, rows))} rows")


def _write_outputs(path: Path, table: np.ndarray, columns: tuple[str, ...], names: list) -> None:
    """A table of predictions: a CSV with a header, or a .npz of one array per column."""
    from robomodel.files import atomic_write

    suffix = path.suffix.lower()
    if suffix == ".npz":
        arrays = {c: table[:, k] for k, c in enumerate(columns)}
        arrays["trajectory"] = arrays["trajectory"].astype(np.int64)
        arrays["trajectory_names"] = np.array(names)
        with atomic_write(path) as fh:
            np.savez(fh, **arrays)
        return
    if suffix != ".csv":
        raise ConfigError(f"--out {path}: predictions are written as .csv or .npz")
    with atomic_write(path, binary=False) as fh:
        fh.write(",".join(columns) + "\n")
        for row in table:
            values = [format(float(v), ".17g") for v in row]
            values[1] = str(int(row[1]))
            fh.write(",".join(values) + "\n")


def _predict_states(
    model: Any, model_path: Path, trajs: Any, inputs: list, rollout: bool, out: Any
) -> None:
    """predict for forward dynamics: one-step or rollout states, their nMSE, --out."""
    from robomodel.data import Trajectory, TrajectorySet, write
    from robomodel.eval.metrics import nmse_where_defined

    mode = "rollout" if rollout else "one-step"
    notes: list[str] = []
    table = Table(title=escape(f"{model_path.name}: {mode} nMSE"))
    for col in ("trajectory", "position", "velocity", "left out"):
        table.add_column(col)
    predicted = []
    for i, (traj, given) in enumerate(zip(trajs, inputs, strict=True)):
        states = model.rollout(given) if rollout else model.predict(given)
        n = traj.n_joints
        err, defined = nmse_where_defined(traj.state[1:], states)
        bad = _first_bad_row(states)
        stopped = None
        if bad is not None:
            what = "diverged" if rollout else "non-finite"
            stopped = f"{what} at step {bad + 1}"
            kept = f"its first {bad} predicted samples" if bad >= 2 else "nothing for it"
            notes.append(
                f"trajectory {i}: {mode} {stopped} of {len(states)}"
                + (f"; --out gets {kept}" if out else "")
            )
        rows = states if bad is None else states[:bad]
        left_out, why = _left_out(traj, defined)
        if why:
            notes.append(f"trajectory {i}: {why}")
        table.add_row(
            str(i),
            _score(err[:n], defined[:n], stopped),
            _score(err[n:], defined[n:], stopped),
            escape(left_out),
        )
        if len(rows) < 2:
            if bad is None and out:
                notes.append(f"trajectory {i}: one predicted sample, not written to --out")
            continue
        predicted.append(
            Trajectory(
                t=traj.t[1 : 1 + len(rows)],
                q=rows[:, :n],
                dq=rows[:, n:],
                tau=traj.tau[1 : 1 + len(rows)],
                joint_names=traj.joint_names,
                rate_hz=traj.rate_hz,
                robot=traj.robot,
                name=f"{traj.name or i}-predicted",
            )
        )
    if out and predicted:
        write(TrajectorySet(predicted, name="predicted"), out)
    console.print(table)
    for note in notes:
        console.print(f"[yellow]note[/] {escape(note)}", soft_wrap=True)
    if out and predicted:
        console.print(
            f"[green]wrote[/] {escape(str(out))}: {len(predicted)} trajectories", soft_wrap=True
        )
    elif out:
        console.print(
            f"[yellow]nothing written[/] to {escape(str(out))}: no trajectory has "
            "two finite predicted samples",
            soft_wrap=True,
        )


# -- evaluate -------------------------------------------------------------------------------

_EVALUATE_HELP = (
    "Score a saved model on test trajectories, by the measures of its task, and write them "
    "(--out, JSON).\n\n"
    "Every model: the nMSE of each output (1 is the error of predicting the test mean). "
    "Forward dynamics: one-step and rollout nMSE of positions and velocities. Inverse "
    "dynamics: RMS torque error (N m). Forward kinematics: end-effector position error (m). "
    "Velocity kinematics: RMS velocity error (m/s). Inverse kinematics: position and "
    "orientation error of FK of the predicted joints, and the success rate within 1 mm and "
    "0.01 rad.\n\n"
    "--control tracking (inverse dynamics) also scores the model by the control it gives: "
    "computed-torque tracking through it on the simulated plant of the robot (the rigid "
    "body, friction and sensor noise `data generate` simulates), along random sinusoids, "
    "beside plain PD and computed torque through the URDF alone; RMS joint and "
    "end-effector errors. A model that predicts well offline can still track badly.\n\n"
    "Example: robomodel evaluate --model ur10-id.npz --data test.npz --control tracking"
)


@writes(out="file")
def evaluate_cmd(
    model_path: Path = _model_option(),
    dataset: str | None = _dataset_option(),
    data: Path | None = _data_option("Test trajectories"),
    rate: float | None = _rate_option(),
    topic: str | None = _topic_option(),
    joints: str | None = joints_option(),
    control: str | None = typer.Option(
        None,
        "--control",
        help="tracking: also score an inverse-dynamics model in closed loop (see above).",
    ),
    robot: str | None = robot_option(
        extra="--control: the plant's robot (default: the model's own robot, or the data's "
        "registry robot)."
    ),
    references: int = typer.Option(
        3, "--references", min=1, help="--control: how many random references to track."
    ),
    duration: float = typer.Option(
        5.0, "--duration", min=0.1, help="--control: seconds per reference."
    ),
    out: Path | None = typer.Option(None, "--out", help="Write the scores (.json)."),
    allow_mismatch: bool = _allow_mismatch_option(),
    seed: int = seed_option(help="--control: seed of the references and the sensor noise."),
    quiet: bool = quiet_option(),
) -> None:
    from robomodel.eval.scores import mean_metrics, score

    try:
        if control not in (None, "tracking"):
            raise ConfigError(f"--control {control!r}: the closed-loop test is 'tracking'")
        if out is not None and out.suffix.lower() != ".json":
            raise ConfigError(f"--out {out}: the scores are written as .json")
        check_robot(robot)
        model = _load_model(model_path)
        if control and model.task != "inverse-dynamics":
            raise ConfigError(
                f"--control tracking needs an inverse-dynamics model, not {model.task}"
            )
        trajs = _labelled(load_data(dataset, data, rate, topic), None, parse_joints(joints))
        inputs = _model_data(model, trajs, allow_mismatch)
        with status(quiet, f"scoring {model_path.name} on {len(inputs)} trajectories"):
            scores = [score(model, traj) for traj in inputs]
        report: dict[str, Any] = {
            "model": str(model_path),
            "task": model.task,
            "data": str(data) if data else dataset,
            "mean": mean_metrics(scores),
            "trajectories": [
                {
                    "index": i,
                    "name": t.name,
                    "samples": s.samples,
                    **s.metrics,
                    "nmse_per_output": s.nmse,
                }
                for i, (t, s) in enumerate(zip(trajs, scores, strict=True))
            ],
        }
        if control:
            plant = _plant_robot(model, robot, trajs)
            with status(
                quiet, f"tracking {references} references of {duration:g} s on {plant.name}"
            ):
                report["tracking"] = _tracking(model, plant, references, duration, seed)
        _print_scores(model_path, model.task, scores, report)
        if out is not None:
            from robomodel.bench.store import write_json_atomic

            write_json_atomic(out, _finite(report))
            console.print(f"[green]wrote[/] {escape(str(out))}", soft_wrap=True)
    except RobomodelError as error:
        fail(error)


def _plant_robot(model: Any, robot: str | None, trajs: Any) -> Any:
    """The robot of the closed-loop test, its joints in the model's order.

    ``--robot``; else the robot a physics-informed model carries (rebuilt from its own
    URDF text); else the data's label if it is a registry name. A path named in a model
    file or a data file is never opened.
    """
    from robomodel import robots

    order = model.fitted_for.joint_names
    if robot is not None:
        return robots.resolve(robot, order, any_tip=True)
    carried = getattr(model, "robot_", None)
    if carried is not None:
        return robots.resolve(carried, order)
    label = trajs.robot or model.fitted_for.robot
    if label and robots.is_registered(label):
        return robots.resolve(label, order)
    raise ConfigError(
        "--control tracking needs the plant's robot: give --robot (a registry name or the "
        "URDF); this model does not carry one"
    )


def _tracking(model: Any, robot: Any, references: int, duration: float, seed: int) -> list:
    from robomodel.collect.closed_loop import tracking

    return [
        {
            "controller": s.controller,
            "joint_rms_rad": s.joint_rms_rad,
            "end_effector_rms_m": s.end_effector_rms_m,
            "torque_max_nm": s.torque_max_nm,
            "failed": s.failed,
        }
        for s in tracking(model, robot, references=references, duration=duration, seed=seed)
    ]


_LABELS = {
    "nmse": "nMSE",
    "one_step_nmse_position": "one-step nMSE q",
    "one_step_nmse_velocity": "one-step nMSE dq",
    "rollout_nmse_position": "rollout nMSE q",
    "rollout_nmse_velocity": "rollout nMSE dq",
    "torque_rms_nm": "torque RMS (N m)",
    "position_error_m_mean": "position error (m)",
    "position_error_m_max": "largest (m)",
    "position_error_m_median": "median (m)",
    "velocity_rms_m_s": "velocity RMS (m/s)",
    "orientation_error_rad_mean": "orientation error (rad)",
    "success_rate": "success (1 mm, 0.01 rad)",
}
_TRACKING_TITLES = {
    "learned": "computed torque, this model",
    "urdf": "computed torque, URDF only",
    "pd": "PD, no model",
}


def _print_scores(model_path: Path, task: str, scores: list, report: dict) -> None:
    names = list(report["mean"])
    table = Table(title=escape(f"{model_path.name}: {task}"))
    table.add_column("trajectory")
    for name in names:
        table.add_column(_LABELS.get(name, name.replace("_", " ")), justify="right")
    for row in report["trajectories"]:
        table.add_row(str(row["index"]), *(_cell(row[n]) for n in names))
    if len(scores) > 1:
        table.add_row("all", *(_cell(report["mean"][n]) for n in names), style="bold")
    console.print(table)
    if "tracking" not in report:
        return
    loop = Table(title="closed loop: tracking on the simulated plant")
    for col in ("controller", "joint RMS (mrad)", "end effector RMS (mm)", "max torque (N m)"):
        loop.add_column(col, justify="left" if col == "controller" else "right")
    for row in report["tracking"]:
        failed = row["failed"]
        loop.add_row(
            _TRACKING_TITLES[row["controller"]],
            "failed" if failed else f"{row['joint_rms_rad'] * 1e3:.3g}",
            "failed" if failed else f"{row['end_effector_rms_m'] * 1e3:.3g}",
            "failed" if failed else f"{row['torque_max_nm']:.3g}",
        )
    console.print(loop)
    for row in report["tracking"]:
        if row["failed"]:
            console.print(
                f"[yellow]note[/] {_TRACKING_TITLES[row['controller']]}: {escape(row['failed'])}",
                soft_wrap=True,
            )


def _cell(value: float) -> str:
    return "undefined" if math.isnan(value) else f"{value:.3g}"


def _finite(value: Any) -> Any:
    """The report as strict JSON: NaN (undefined) as null, inf (diverged) as a string."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


# -- export ---------------------------------------------------------------------------------

_EXPORT_HELP = (
    "Write a saved model as an ONNX graph, to run it where the controller runs "
    "(onnxruntime in C++, Python or on a robot's computer).\n\n"
    "Written: inverse dynamics and forward and velocity kinematics over a linear learner "
    "(ls, ridge, rls, blr, linear), Gaussian basis functions (rbfn, krr, lwr), random "
    "Fourier features (issgpr, irfrls) or an MLP. Refused, with the reason: the others "
    "(a search of the data, a GP, a rigid-body recursion, a sequence model).\n\n"
    "--data checks the graph against the model with onnxruntime on those trajectories "
    "(the largest difference, relative to the largest output) and times one prediction of "
    "one sample by each (median of 1,000 calls, one thread).\n\n"
    "Example: robomodel export id-ridge.npz --out id-ridge.onnx --data test.npz"
)


@writes(out="file")
def export_cmd(
    model_path: Path = typer.Argument(
        ..., exists=True, dir_okay=False, help="A model written by `robomodel fit`."
    ),
    fmt: str = typer.Option("onnx", "--format", help="The format: onnx."),
    out: Path | None = typer.Option(None, "--out", help="The file (default: MODEL.onnx)."),
    dataset: str | None = _dataset_option(),
    data: Path | None = _data_option("Trajectories to check the graph on"),
    rate: float | None = _rate_option(),
) -> None:
    from robomodel.models.onnx import to_onnx

    target = out or model_path.with_suffix(".onnx")
    try:
        if fmt != "onnx":
            raise ConfigError(f"--format {fmt!r}: the format is onnx")
        model = _load_model(model_path)
        graph = to_onnx(model)
        check = None
        if dataset is not None or data is not None:
            trajs = _model_data(model, load_data(dataset, data, rate), False)
            check = _check_graph(model, graph, trajs)
        from robomodel.files import atomic_write

        with atomic_write(target) as fh:
            fh.write(graph)
    except RobomodelError as error:
        fail(error)
    console.print(f"[green]wrote[/] {escape(str(target))} ({len(graph):,} bytes)", soft_wrap=True)
    if check is not None:
        rel, ours, theirs = check
        console.print(
            f"onnxruntime agrees to {rel:.1e} of the largest output; one prediction: "
            f"{theirs:.0f} us in onnxruntime, {ours:.0f} us in robomodel (median, one thread)",
            soft_wrap=True,
        )


def _check_graph(model: Any, graph: bytes, trajs: list) -> tuple[float, float, float]:
    """(largest difference / largest output, our and onnxruntime's median us per sample)."""
    import time

    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    session = onnxruntime.InferenceSession(graph, options, providers=["CPUExecutionProvider"])
    inputs = [model.input_arrays(t) for t in trajs]
    feeds = {k: np.vstack([a[k] for a in inputs]) for k in model.input_fields}
    ours = model.predict_arrays(**feeds)
    theirs = session.run(None, feeds)[0]
    rel = float(np.max(np.abs(theirs - ours)) / max(float(np.max(np.abs(ours))), 1e-300))
    if rel > 1e-6:
        raise ModelError(f"the ONNX graph differs from the model by {rel:.1e} (relative)")
    rows = [{k: v[i : i + 1] for k, v in feeds.items()} for i in range(min(1000, len(ours)))]

    def median_us(call: Any) -> float:
        times = []
        for row in rows * 2:
            start = time.perf_counter_ns()
            call(row)
            times.append(time.perf_counter_ns() - start)
        return float(np.median(times[len(rows) :])) / 1e3  # the second pass: warm

    return (
        rel,
        median_us(lambda row: model.predict_arrays(**row)),
        median_us(lambda row: session.run(None, row)),
    )
