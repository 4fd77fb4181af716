"""The regression family on robot models: inverse dynamics and kinematics, learner by learner.

A cell is (dataset, learner, fold). ``batch``: fit on every trajectory but the
fold, score the fold. ``online``: feed the training samples one pass in
their recorded order through ``partial_fit`` and score the fold at
checkpoints (a learning curve; learners without ``partial_fit`` refit on the
first n samples). Every learner sees standardised inputs and targets (the
statistics of its own training set), so their hyperparameters mean the same
on every data set.

Data sets: ``baxter`` and ``kuka`` (the bundled real data; ddq by a
Savitzky-Golay filter), ``simulate:ROBOT`` (babbling over the central half of
each joint's range on a Plant with viscous and Coulomb friction, from
:mod:`robomodel.collect`: true ddq, sensor noise on q and dq), or a file with
q, dq, tau (and ddq) that :func:`robomodel.data.read` reads.

Records: dataset, learner, task, protocol, fold, metric (``nmse``,
``fit_seconds``, ``predict_seconds_per_sample``, ``update_seconds``,
``model_size``), value, and ``joint`` / ``n_train`` where they apply.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import clone
from sklearn.preprocessing import StandardScaler

from robomodel import datasets, robots
from robomodel.bench.specs import (
    SEED,
    FromSettings,
    array,
    check,
    integer,
    mapping,
    number,
    record,
    string,
)
from robomodel.bench.studies.factory import check_learner, learners, make_learner, make_model
from robomodel.bench.studies.folds import leave_one_out_folds
from robomodel.data import TrajectorySet, read
from robomodel.errors import ConfigError
from robomodel.eval.metrics import nmse
from robomodel.learners import registry

__all__ = [
    "TASKS",
    "RegressionSpec",
    "RegressionStudy",
    "learners",
    "make_learner",
    "study_data",
]

TASKS = ("inverse-dynamics", "forward-kinematics", "velocity-kinematics")
PROTOCOLS = ("batch", "online")


PHYSICS = ("rbd",)  # and residual:NAME, on inverse dynamics with a robot


def check_learner_name(name: str, physics: bool = True) -> None:
    """ConfigError unless ``name`` is a learner of :func:`learners` or, with ``physics``, a
    physics model (``rbd``) or ``residual:LEARNER``."""
    check_learner("inverse-dynamics" if physics else "forward-kinematics", name)


# The settings of a regression run, their types and ranges (learner names by name, below).
SCHEMA = record(
    {
        "task": string(TASKS),
        "datasets": array(string()),
        "learners": array(string()),
        "protocol": string(PROTOCOLS),
        "split": string(("trajectory", "random")),
        "folds": array(integer(0), nullable=True),
        "seed": SEED,
        "online_checkpoints": array(integer(1)),
        "simulate_trajectories": integer(2),  # leave-one-out needs two
        "simulate_duration": number(exclusive_minimum=0),
        "learner_params": mapping(mapping()),
        "robot": string(),
        "segments": integer(2),
        "segment_seconds": number(exclusive_minimum=0),
    }
)


@dataclass(frozen=True)
class RegressionSpec:
    """Everything a regression-benchmark run depends on."""

    task: str = "inverse-dynamics"
    datasets: tuple[str, ...] = ("simulate:planar-3r",)
    learners: tuple[str, ...] = ("ls", "ridge", "rls", "rbfn", "lwr", "gmr", "mlp")
    protocol: str = "batch"
    split: str = "trajectory"  # or "random": test on a random 20 % of all samples
    folds: tuple[int, ...] | None = (0, 1, 2)
    seed: int = 0
    online_checkpoints: tuple[int, ...] = (100, 300, 1000, 3000, 10000, 30000)
    simulate_trajectories: int = 8
    simulate_duration: float = 20.0
    learner_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    # The nominal robot of rbd and residual:NAME (a registry name or a URDF path), in place
    # of the robot the data name; None: the data's.
    robot: str | None = None
    # Each recording cut into this many contiguous pieces, or pieces of this many seconds
    # (TrajectorySet.segments): leave-one-segment-out on one long log. None: as recorded.
    segments: int | None = None
    segment_seconds: float | None = None

    def __post_init__(self) -> None:
        check(self.to_dict(), SCHEMA, "RegressionSpec")
        if self.segments is not None and self.segment_seconds is not None:
            raise ConfigError("RegressionSpec: give segments or segment_seconds, not both")
        if self.robot is not None and not self.robot:
            raise ConfigError("RegressionSpec: robot must be a registry name or a URDF path")
        for name in self.learner_params:
            check_learner_name(name)
        if self.task not in TASKS:
            raise ConfigError(f"unknown task {self.task!r}; choose from {', '.join(TASKS)}")
        if self.split not in ("trajectory", "random"):
            raise ConfigError(f"split must be trajectory or random, not {self.split!r}")
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"protocol must be batch or online, not {self.protocol!r}")
        for name in self.learners:
            check_learner_name(name)
            if (name in PHYSICS or name.startswith("residual:")) and (
                self.task != "inverse-dynamics"
            ):
                raise ConfigError(f"{name} is a physics model of inverse dynamics only")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for key in ("robot", "segments", "segment_seconds"):  # unset: the spec (and cell
            if out[key] is None:  # keys) as before these settings existed
                del out[key]
        return out


def study_data(spec: RegressionSpec, name: str) -> TrajectorySet:
    """Data set ``name`` as the study sees it: loaded, then cut into the spec's segments.

    With the trajectory split, leave-one-trajectory-out needs two trajectories at least: one
    recording is refused here, before any cell runs, with what to do instead.
    """
    data = load_data(name, spec.simulate_trajectories, spec.simulate_duration, spec.seed)
    return leave_one_out_folds(
        data,
        name,
        spec.segments,
        spec.segment_seconds,
        leave_one_out=spec.split == "trajectory",
        alternative=" or test on random samples (--split random)",
    )


@lru_cache(maxsize=8)
def load_data(name: str, trajectories: int = 8, duration: float = 20.0, seed: int = 0):
    """A data set by name: bundled, ``simulate:ROBOT``, or a file."""
    if name in datasets.available():
        return datasets.load(name)
    if name.startswith("simulate:"):
        from robomodel import collect

        robot = name.split(":", 1)[1]
        # Goals within the central half of each joint's range: a workspace a task would use,
        # covered densely enough by a few trajectories for the test one to lie inside it.
        return collect.babbling(
            robot,
            trajectories,
            100.0,
            seed=seed,
            duration=duration,
            span=0.5,
            plant=collect.PlantOptions(viscous=0.5, coulomb=0.3),
        )
    if Path(name).exists():
        return read(name)
    raise ConfigError(f"dataset {name!r} is neither bundled, simulate:ROBOT, nor a file")


def _content_digest(data: TrajectorySet) -> str:
    """SHA-256 of a data set's arrays: a simulator's settings or code change it."""

    sha = hashlib.sha256()
    for traj in data:
        for name in ("t", "q", "dq", "tau", "ddq"):
            value = getattr(traj, name)
            if value is not None:
                sha.update(np.ascontiguousarray(value).tobytes())
    return sha.hexdigest()


def _robot_of(data: TrajectorySet, override: str | None = None) -> str:
    """The nominal robot of rbd and residual models: ``override`` (the spec's), else the
    data's (a registry name or a URDF path)."""
    robot = override or data.robot
    if not robot:
        raise ConfigError(
            "this data set names no robot: rbd and residual models need one (give --robot)"
        )
    return robot


def _model(spec: RegressionSpec, learner: str, data: TrajectorySet) -> Any:
    """The model object of a cell: a learned, identified or residual model of the task."""
    physics = learner in PHYSICS or learner.startswith("residual:")
    return make_model(
        spec.task,
        learner,
        robot=_robot_of(data, spec.robot) if physics else data.robot or None,
        seed=spec.seed,
        params=spec.learner_params.get(learner, {}),
        n_joints=data[0].q.shape[1],
    )


def _max_train(name: str) -> int | None:
    return registry.get(name).tags.max_train


def _subsample(trajs: list, limit: int | None) -> list:
    """Every k-th sample of each trajectory so that at most ``limit`` remain in all."""
    total = sum(t.n_samples for t in trajs)
    if limit is None or total <= limit:
        return trajs
    step = int(np.ceil(total / limit))
    return [_select(t, slice(None, None, step)) for t in trajs]


def _random_split(data: TrajectorySet, fold: int, seed: int) -> tuple[list, Any]:
    """Fold k: a seeded random 20 % of every trajectory's samples to test, the rest to train.

    The SARCOS-style protocol: test samples come from the same motions as the
    training ones (interpolation), unlike leave-one-trajectory-out.
    """
    rng = np.random.default_rng([seed, fold])
    train, test = [], []
    for traj in data:
        held = np.zeros(traj.n_samples, dtype=bool)
        held[rng.choice(traj.n_samples, traj.n_samples // 5, replace=False)] = True
        train.append(_select(traj, ~held))
        test.append(_select(traj, held))
    return train, _concatenate(test)


def _select(traj: Any, rows: np.ndarray | slice) -> Any:
    """The samples ``rows`` (a mask or a slice) of ``traj``; ddq filtered first, at full rate."""
    from robomodel.data.filters import acceleration

    fields = {
        k: (None if getattr(traj, k) is None else np.asarray(getattr(traj, k))[rows])
        for k in ("t", "q", "dq", "tau", "pose")
    }
    fields["ddq"] = acceleration(traj)[rows]
    return replace(traj, **fields, rate_hz=None)


def _concatenate(trajs: list) -> Any:
    """One pseudo-trajectory of several trajectories' samples (for scoring only)."""
    first = trajs[0]
    stack = {
        k: None if getattr(first, k) is None else np.vstack([getattr(t, k) for t in trajs])
        for k in ("q", "dq", "tau", "ddq", "pose")
    }
    n = len(stack["q"])
    return replace(first, t=np.arange(n, dtype=np.float64), **stack, name="random-test")


def _model_size(model: Any) -> int | None:
    """Units of the fitted learner (receptive fields, centres, classifiers), if it says."""
    learner = getattr(model, "learner_", None)
    core = getattr(getattr(learner, "regressor_", None), "steps", [[None, None]])[-1][1]
    if core is not None and hasattr(core, "unified_model"):
        try:
            return int(core.unified_model().n_units)
        except Exception:  # a learner whose unified view needs more than it has
            return None
    return None


@dataclass(frozen=True)
class Cell:
    dataset: str
    learner: str
    fold: int

    @property
    def key(self) -> str:
        return f"{self.dataset}/{self.learner}/fold{self.fold}"


class RegressionStudy(FromSettings):
    """The benchmark as the engine sees it."""

    settings_class = RegressionSpec

    name = "regression"

    def __init__(self, spec: RegressionSpec) -> None:
        self.spec = spec

    def spec_dict(self) -> dict[str, Any]:
        return self.spec.to_dict()

    def data(self, name: str) -> TrajectorySet:
        return study_data(self.spec, name)

    def cells(self) -> list[Cell]:
        out = []
        for name in self.spec.datasets:
            n = len(self.data(name)) if self.spec.split == "trajectory" else 5
            folds = range(n) if self.spec.folds is None else self.spec.folds
            for fold in folds:
                if not 0 <= fold < n:
                    raise ConfigError(f"fold {fold} out of range: {name} has {n} trajectories")
            out += [Cell(name, learner, f) for learner in self.spec.learners for f in folds]
        return out

    def groups(self, cells: Sequence[Cell]) -> list[list[Cell]]:
        return [[c] for c in cells]

    def cell_label(self, cell: Cell) -> str:
        return cell.key

    def cell_inputs(self, cell: Cell) -> dict[str, Any]:
        settings = {
            k: v
            for k, v in self.spec.to_dict().items()
            if k not in ("datasets", "learners", "folds")
        }
        settings["learner_params"] = self.spec.learner_params.get(cell.learner, {})
        digest = robots.urdf_digest(self.spec.robot)
        if digest:
            settings["robot_sha256"] = digest
        return settings

    def data_checksum(self, cell: Cell) -> str:
        if cell.dataset in datasets.available():
            return datasets.checksum(cell.dataset)
        if cell.dataset.startswith("simulate:"):
            return _content_digest(self.data(cell.dataset))  # what was simulated, exactly
        from robomodel.bench.studies.forward_dynamics import data_checksum

        return data_checksum(cell.dataset)

    def run_cell(self, cell: Cell) -> list[dict[str, Any]]:
        data = self.data(cell.dataset)
        if self.spec.split == "random":
            train, test = _random_split(data, cell.fold, self.spec.seed)
        else:
            test = data[cell.fold]
            train = [t for i, t in enumerate(data) if i != cell.fold]
        base = {
            "dataset": cell.dataset,
            "learner": cell.learner,
            "task": self.spec.task,
            "protocol": self.spec.protocol,
            "split": self.spec.split,
            "fold": cell.fold,
        }
        model = _model(self.spec, cell.learner, data)
        # Memory-based learners (registry tag max_train) see at most that many samples.
        limit = None if cell.learner in PHYSICS else _max_train(cell.learner.split(":")[-1])
        if self.spec.protocol == "online":
            return self._online(model, train, test, base, limit)
        fit_on = _subsample(train, limit)
        start = time.perf_counter()
        model.fit(fit_on)
        fit_seconds = time.perf_counter() - start
        truth = model.targets(test)
        start = time.perf_counter()
        pred = model.predict(test)
        per_sample = (time.perf_counter() - start) / len(truth)
        columns = test.joint_names if self.spec.task == "inverse-dynamics" else ("x", "y", "z")
        # A planar arm's hand never leaves its plane: a constant column has no nMSE.
        moving = np.var(truth, axis=0) > 0
        err = nmse(truth[:, moving], pred[:, moving])
        columns = tuple(c for c, m in zip(columns, moving, strict=True) if m)
        n_fit = sum(t.n_samples for t in fit_on)
        records = [{**base, "metric": "nmse", "value": float(np.mean(err)), "n_train": n_fit}]
        records += [
            {**base, "metric": "nmse", "joint": j, "value": float(v)}
            for j, v in zip(columns, err, strict=True)
        ]
        records += [
            {**base, "metric": "fit_seconds", "value": fit_seconds, "n_train": n_fit},
            {**base, "metric": "predict_seconds_per_sample", "value": per_sample},
        ]
        size = _model_size(model)
        if size is not None:
            records.append({**base, "metric": "model_size", "value": float(size)})
        return records

    def _online(self, model: Any, train: list, test: Any, base: dict, limit: int | None):
        """Learning curve: one pass in recorded order, scored at the checkpoints."""
        from robomodel.models import InverseDynamics

        if not isinstance(model, InverseDynamics) or type(model) is not InverseDynamics:
            raise ConfigError("the online protocol runs learned inverse-dynamics models only")
        q, dq, ddq = zip(*(model.features(t) for t in train), strict=True)
        X = np.hstack([np.vstack(q), np.vstack(dq), np.vstack(ddq)])
        Y = np.vstack([np.asarray(t.tau) for t in train])
        tq, tdq, tddq = model.features(test)
        Xt, Yt = np.hstack([tq, tdq, tddq]), np.asarray(test.tau)
        # Standardise with the statistics of the whole pass, as a robot would from a warm-up.
        xs, ys = StandardScaler().fit(X), StandardScaler().fit(Y)
        Xs, Ys, Xts = xs.transform(X), ys.transform(Y), xs.transform(Xt)
        est = clone(model.learner.regressor.steps[-1][1])
        records, seen = [], 0
        checkpoints = [c for c in self.spec.online_checkpoints if c <= len(X)]
        incremental = hasattr(est, "partial_fit")
        for n in checkpoints:
            start = time.perf_counter()
            if incremental:
                for i in range(seen, n):
                    est.partial_fit(Xs[i : i + 1], Ys[i : i + 1])
                seconds = (time.perf_counter() - start) / max(1, n - seen)
            else:
                idx = np.linspace(0, n - 1, min(n, limit or n)).astype(int)
                est = clone(est).fit(Xs[idx], Ys[idx])
                seconds = time.perf_counter() - start
            seen = n
            pred = ys.inverse_transform(np.asarray(est.predict(Xts)).reshape(len(Xt), -1))
            records.append(
                {**base, "metric": "nmse", "n_train": n, "value": float(np.mean(nmse(Yt, pred)))}
            )
            records.append(
                {
                    **base,
                    "metric": "update_seconds",
                    "n_train": n,
                    "value": seconds,
                    "update": "online" if incremental else "refit",
                }
            )
        return records

    def write_outputs(
        self, records: list[dict[str, Any]], out: Path, arrays: dict[str, Any]
    ) -> None:
        from robomodel.bench.studies.regression.report import write_figures, write_tables

        write_tables(records, self.spec, out / "results.md")
        write_figures(records, self.spec, out)
