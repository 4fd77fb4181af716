"""The IK bench's cells: the solvers, their scores and :class:`IkBenchStudy`."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from robomodel import ik, robots
from robomodel.bench.engine import CellOutput
from robomodel.bench.specs import FromSettings
from robomodel.bench.studies.ik_bench.report import _error_figure, write_tables
from robomodel.bench.studies.ik_bench.spec import SOLVERS, IkBenchSpec
from robomodel.errors import ConfigError, RobomodelError
from robomodel.robots import Robot
from robomodel.robots import resolve as load_robot  # a registry name or a URDF path

# The link TRAC-IK's chain starts from, per robot (the parent of the first moving joint).
TRACIK_BASE = {
    "tiago-arm": "torso_lift_link",
    "panda": "panda_link0",
    "kuka-iiwa": "iiwa_link_0",
    "kuka-iiwa14": "iiwa_link_0",
    "ur5": "base_link",
}


def _tracik(robot: Robot, timeout: float = 0.005) -> Any:
    try:
        import pytracik
    except ImportError as err:
        raise ConfigError("the tracik solver needs pytracik: pip install pytracik") from err
    if robot.name not in TRACIK_BASE or not robot.source:
        raise ConfigError(f"no TRAC-IK chain known for {robot.name}; known: {sorted(TRACIK_BASE)}")
    base = TRACIK_BASE[robot.name]
    urdf = Path(robot.source).read_text()
    solver = pytracik.TRAC_IK(
        base, robot.end_effector, urdf, timeout, 1e-5, pytracik.SolveType.Speed
    )
    limits = robot.limits
    pytracik.set_joint_limits(solver, list(limits.lower), list(limits.upper))
    frame = robot.fk(robot.neutral(), frame=base)  # the chain's base in ours (fixed joints only)
    seed = np.asarray((limits.lower + limits.upper) / 2, dtype=np.float64)

    def solve(pose: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        out = np.tile(seed, (len(pose), 1))
        for i, (p, R) in enumerate(zip(pose[:, :3], rotations, strict=True)):
            local_p = frame.rotation.T @ (p - frame.position)
            quat = Rotation.from_matrix(frame.rotation.T @ R).as_quat()  # x, y, z, w
            solution = pytracik.ik(solver, seed, *local_p, *quat)
            if solution[0] >= 0:  # status first, then the joints
                out[i] = solution[1:]
        return out

    return solve


def _ikpy(robot: Robot) -> Any:
    try:
        import warnings

        from ikpy.chain import Chain
    except ImportError as err:
        raise ConfigError("the ikpy solver needs ikpy: pip install ikpy") from err
    if robot.name not in TRACIK_BASE or not robot.source:
        raise ConfigError(f"no ikpy chain known for {robot.name}; known: {sorted(TRACIK_BASE)}")
    base = TRACIK_BASE[robot.name]
    import pinocchio as pin

    first = robot.joint_names[0]
    jid = robot.model.getJointId(first)
    child = next(
        f.name for f in robot.model.frames if f.parentJoint == jid and f.type == pin.FrameType.BODY
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ikpy warns about every fixed link it meets
        full = Chain.from_urdf_file(robot.source, [base, first, child], symbolic=False)
    names = [link.name for link in full.links]
    # The chain follows first children past the end effector: cut it at the end effector's joint.
    tip_joint = robot.model.frames[robot.model.frames[robot._frame(None)].parentFrame].name
    if tip_joint not in names:
        raise ConfigError(f"ikpy's chain from {base} misses {tip_joint}: {names}")
    links = full.links[: names.index(tip_joint) + 1]
    mask = np.array([link.name in robot.joint_names for link in links])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = Chain(links, active_links_mask=mask)
    order = [robot.joint_names.index(link.name) for link in links if link.name in robot.joint_names]
    frame = robot.fk(robot.neutral(), frame=base)
    limits = robot.limits
    start = np.zeros(len(links))
    start[mask] = ((limits.lower + limits.upper) / 2)[order]

    def solve(pose: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        out = np.empty((len(pose), robot.n_joints))
        for i, (p, R) in enumerate(zip(pose[:, :3], rotations, strict=True)):
            local_p = frame.rotation.T @ (p - frame.position)
            x = chain.inverse_kinematics(
                local_p, frame.rotation.T @ R, orientation_mode="all", initial_position=start
            )
            out[i, order] = x[mask]
        return out

    return solve


def _one_by_one(solver: Any, robot: Robot, positions, rotations, seeds=None) -> np.ndarray:
    seeds = [None] * len(positions) if seeds is None else seeds
    return np.array(
        [solver(robot, p, R, q0).q for p, R, q0 in zip(positions, rotations, seeds, strict=True)]
    )


def _model(path: str, robot: Robot) -> Any:
    import robomodel

    model = robomodel.load(path)
    if model.robot != robot.name:
        raise ConfigError(f"{path} was trained for {model.robot}, not {robot.name}")
    return model


_POOL: dict[str, Any] = {}


def _pool_start(robot_name: str, name: str) -> None:
    import torch

    torch.set_num_threads(1)
    _POOL["solve"] = make_solver(name, load_robot(robot_name))


def _pool_solve(chunk: tuple[np.ndarray, np.ndarray, int]) -> np.ndarray:
    pose, rotations, seed = chunk
    return _POOL["solve"](pose, rotations, seed)


def _parallel(name: str, robot: str, workers: int) -> tuple[Any, Any]:
    """A solver that splits the poses across ``workers`` processes, and the pool to close.

    ``robot``: as the spec names it (a registry name or a URDF path), for the workers to load.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(
        workers, mp.get_context("spawn"), initializer=_pool_start, initargs=(robot, name)
    )
    list(pool.map(_pool_solve, [(np.zeros((0, 7)), np.zeros((0, 3, 3)), 0)] * workers))  # warm

    def solve(pose: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        chunks = np.array_split(np.arange(len(pose)), workers)
        jobs = [(pose[c], rotations[c], k) for k, c in enumerate(chunks)]
        return np.vstack(list(pool.map(_pool_solve, jobs)))

    return solve, pool


def make_solver(name: str, robot: Robot, tracik_timeout: float = 0.005) -> Any:
    """A function pose (N, 7), rotations (N, 3, 3)[, seed] -> q (N, n), by solver ``name``.

    Models are loaded here, so that loading is not timed. ``seed`` (default 0)
    seeds the random restarts of ``batch`` and ``hybrid``. ``tracik_timeout``:
    TRAC-IK's wall-clock budget a pose (s; 5 ms in its own benchmark), which a
    loaded machine eats into.
    """
    kind, _, path = name.partition(":")
    if name == "nr":
        return lambda pose, R, seed=0: _one_by_one(ik.newton_raphson, robot, pose[:, :3], R)
    if name == "lm":
        return lambda pose, R, seed=0: _one_by_one(ik.levenberg_marquardt, robot, pose[:, :3], R)
    if name == "batch":

        def batch(pose: np.ndarray, R: np.ndarray, seed: int = 0) -> np.ndarray:
            return ik.solve_batch(robot, pose[:, :3], R, seed=seed).q if len(pose) else pose[:, :0]

        return batch
    if name == "tracik":
        return _tracik(robot, tracik_timeout)
    if name == "ikpy":
        return _ikpy(robot)
    if kind in ("nr", "lm") and path.startswith("learned:") and len(path) > len("learned:"):
        model = _model(path.partition(":")[2], robot)
        method = ik.newton_raphson if kind == "nr" else ik.levenberg_marquardt
        return lambda pose, R, seed=0: _one_by_one(
            method, robot, pose[:, :3], R, model.predict(pose)
        )
    if kind in ("learned", "hybrid") and path:
        model = _model(path, robot)
        if kind == "learned":
            return lambda pose, R, seed=0: model.predict(pose)

        def hybrid(pose: np.ndarray, R: np.ndarray, seed: int = 0) -> np.ndarray:
            if not len(pose):
                return np.zeros((0, robot.n_joints))
            return ik.hybrid_solve(model, pose, seed=seed).q

        return hybrid
    raise ConfigError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}")


def model_path(name: str) -> str | None:
    """The MODEL file of solver ``name`` (``hybrid:MODEL``, ``nr:learned:MODEL`` ...), or None."""
    kind, _, path = name.partition(":")
    if kind in ("nr", "lm"):
        return path.partition(":")[2] or None
    return path if kind in ("learned", "hybrid") else None


def _split_across_processes(name: str) -> bool:
    """Whether solver ``name`` can split its poses across processes (batch and hybrid)."""
    return name == "batch" or name.startswith("hybrid:")


def _records(
    name: str, robot: Robot, q_true, q, pose, rotations, seconds, workers: int = 1
) -> list[dict]:
    reached = robot.fk(q)
    position = np.linalg.norm(reached.position - pose[:, :3], axis=1)
    angle = Rotation.from_matrix(rotations @ np.swapaxes(reached.rotation, 1, 2)).magnitude()
    base = {"solver": name, "robot": robot.name, "n_poses": len(pose), "workers": workers}
    solved = (position <= 1e-5) & (angle <= 1e-5)
    values = {
        "success_rate": float(np.mean(solved)),
        "failures": int(np.sum(~solved)),
        "success_rate_1mm": float(np.mean((position <= 1e-3) & (angle <= 1e-2))),
        "position_error_m_mean": float(np.mean(position)),
        "position_error_m_median": float(np.median(position)),
        "position_error_m_p95": float(np.percentile(position, 95)),
        "orientation_error_rad_mean": float(np.mean(angle)),
        "joint_mse": float(np.mean((q - q_true) ** 2)),
        "seconds_total": seconds,
        "solves_per_second": len(pose) / seconds,
    }
    return [{**base, "metric": k, "value": v} for k, v in values.items()]


class IkBenchStudy(FromSettings):
    """The IK bench as the engine sees it: one cell per solver.

    A cell is one solver on every pose: the poses are drawn from the spec's
    seed alone, so each cell rebuilds the same ones and the cells are
    independent. Each cell is its own group (the shared work, sampling the
    poses, is cheap and is memoised on the study for the cells of a process).
    The solver's setup (a model loaded, a pool started) is outside its clock.
    """

    settings_class = IkBenchSpec

    name = "ik-bench"

    def __init__(self, spec: IkBenchSpec) -> None:
        self.spec = spec
        self._setup: tuple[Robot, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __getstate__(self) -> dict[str, Any]:
        # A worker rebuilds the robot and the poses: a Pinocchio model does not travel.
        return {"spec": self.spec, "_setup": None}

    def spec_dict(self) -> dict[str, Any]:
        return self.spec.to_dict()

    def cells(self) -> list[str]:
        return list(self.spec.solvers)

    def groups(self, cells: Sequence[str]) -> list[list[str]]:
        return [[c] for c in cells]

    def cell_label(self, cell: str) -> str:
        return cell

    def _processes(self, cell: str) -> int:
        return self.spec.solver_processes if _split_across_processes(cell) else 1

    def cell_inputs(self, cell: str) -> dict[str, Any]:
        s = self.spec
        inputs: dict[str, Any] = {"robot": s.robot, "n_poses": s.n_poses, "seed": s.seed}
        inputs["workers"] = self._processes(cell)  # the split changes the restarts' seeds
        if cell == "ikpy":
            inputs["ikpy_poses"] = min(s.n_poses, s.ikpy_poses)
        if cell == "tracik":
            inputs["tracik_timeout"] = s.tracik_timeout
        digest = robots.urdf_digest(s.robot)
        if digest:
            inputs["robot_sha256"] = digest
        return inputs

    def data_checksum(self, cell: str) -> str:
        path = model_path(cell)
        if path is None:
            return ""  # the poses come from the settings in cell_inputs
        if not Path(path).is_file():
            raise ConfigError(f"solver {cell!r}: no model file {path}")
        with open(path, "rb") as fh:
            return hashlib.file_digest(fh, "sha256").hexdigest()

    def poses(self) -> tuple[Robot, np.ndarray, np.ndarray, np.ndarray]:
        """The robot, and the joints (N, n), poses (N, 7) and rotations (N, 3, 3) to reach."""
        if self._setup is None:
            robot = load_robot(self.spec.robot)
            rng = np.random.default_rng(self.spec.seed)
            q_true = robot.limits.sample(rng, self.spec.n_poses, margin=0.0)
            pose = robot.fk(q_true).as_array()
            rotations = Rotation.from_quat(pose[:, 3:7]).as_matrix()
            self._setup = robot, q_true, pose, rotations
        return self._setup

    def run_cell(self, cell: str) -> CellOutput:
        robot, q_true, pose, rotations = self.poses()
        n = min(self.spec.n_poses, self.spec.ikpy_poses) if cell == "ikpy" else self.spec.n_poses
        workers = self._processes(cell)
        pool = None
        if workers > 1:
            solve, pool = _parallel(cell, self.spec.robot, workers)
        else:
            solve = make_solver(cell, robot, self.spec.tracik_timeout)
        try:
            start, cpu = time.perf_counter(), time.process_time()
            q = solve(pose[:n], rotations[:n])
            seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        finally:
            if pool is not None:
                pool.shutdown()
        records = _records(cell, robot, q_true[:n], q, pose[:n], rotations[:n], seconds, workers)
        reached = robot.fk(q)
        angle = Rotation.from_matrix(rotations[:n] @ np.swapaxes(reached.rotation, 1, 2))
        error = np.maximum(
            np.linalg.norm(reached.position - pose[:n, :3], axis=1), angle.magnitude()
        )
        if workers == 1:  # in-process: the CPU time is this process's, whatever else runs
            base = {k: v for k, v in records[-1].items() if k not in ("metric", "value")}
            records += [
                {**base, "metric": "cpu_seconds", "value": cpu},
                {**base, "metric": "solves_per_cpu_second", "value": n / max(cpu, 1e-9)},
            ]
        return CellOutput(records, {"error": error})

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None:
        s = self.spec
        write_tables(records, s, out / "results.md")
        errors = {name: arrays[name]["error"] for name in s.solvers if name in arrays}
        _error_figure(errors, out / "ik_errors.png", s.robot)


def run_ik_bench(
    robot_name: str,
    n_poses: int,
    seed: int,
    solvers: list[str],
    out: Path,
    *,
    workers: int = 1,
    ikpy_poses: int = 500,
    tracik_timeout: float = 0.005,
) -> list[dict[str, Any]]:
    """Run every solver on the same poses, one at a time; write the results folder ``out``.

    The cells of :class:`IkBenchSpec` run in this process through
    :func:`robomodel.bench.engine.run` (cells that ``out`` holds from an
    earlier run of the same settings and code are not measured again).
    ``workers``: processes for ``batch`` and ``hybrid:MODEL`` (the spec's
    ``solver_processes``); ``ikpy_poses``: how many of the poses ikpy gets;
    ``tracik_timeout``: TRAC-IK's budget a pose (s). Returns the records.

    Raises
    ------
    ConfigError
        A setting is out of range or a solver unknown.
    RobomodelError
        A solver's cell failed (its traceback is in ``out/cells``).
    """
    from robomodel.bench.engine import machine_info, run

    if n_poses < 1:
        raise ConfigError("need at least one pose")
    if workers < 1 or ikpy_poses < 1:
        raise ConfigError("workers and ikpy_poses must be >= 1")
    spec = IkBenchSpec(
        robot=robot_name,
        n_poses=n_poses,
        seed=seed,
        solvers=tuple(solvers),
        solver_processes=workers,
        ikpy_poses=ikpy_poses,
        tracik_timeout=tracik_timeout,
    )
    summary = run(
        IkBenchStudy(spec), Path(out), fail_fast=True, show_progress=False, machine=machine_info()
    )
    if summary.failed:
        label, error = next(iter(summary.failed.items()))
        last = error.strip().splitlines()[-1] if error.strip() else "no traceback"
        raise RobomodelError(f"ik bench: solver {label} failed: {last} (see {out}/cells)")
    return summary.records
