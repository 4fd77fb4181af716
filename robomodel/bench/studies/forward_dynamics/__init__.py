"""The forward-dynamics study: PC-ESN++ against GP, LWBR and the trivial baselines.

A study is a grid of independent cells (dataset, learner, protocol, fold);
each cell fits its own model (a per-process cache shares one fit between the
protocols of a fold) and returns its own records, so cells can run in any
order, in parallel, or on other machines.

A record is a flat dict: dataset, learner, protocol, fold, target
("position" | "velocity" | "operational"), metric ("nmse" | "error_m" |
"seconds_per_update"), value, and where they apply horizon, n_train and
joint (records without a joint are the mean over joints).

Two presets name a grid (:data:`PRESETS`, ``--preset``): ``full``, the whole study
(the committed tables; also what a spec that names no preset runs), and
``headline``, PC-ESN++ against the baselines and the GP in minutes.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import clone

from robomodel import datasets
from robomodel.bench.specs import (
    SEED,
    array,
    check,
    integer,
    load_spec,
    mapping,
    number,
    read_study_spec,
    record,
    string,
)
from robomodel.bench.studies.folds import leave_one_out_folds
from robomodel.data import TrajectorySet, read
from robomodel.data.rosbag import BAG_SUFFIXES
from robomodel.errors import ConfigError
from robomodel.eval import protocols
from robomodel.learners import registry
from robomodel.models import ForwardDynamics, Persistence

__all__ = [
    "DEFAULT_LEARNERS",
    "HEADLINE_LEARNERS",
    "LEARNER_TITLES",
    "PRESETS",
    "PROTOCOLS",
    "VARIANTS",
    "Cell",
    "ForwardDynamicsStudy",
    "StudySpec",
    "available_learners",
    "cells",
    "learners",
    "make_model",
    "preset_spec",
    "run_cell",
    "study_data",
]

PROTOCOLS = ("one-step", "rollout", "convergence", "horizons", "timing")
# As in the study, convergence and horizons use one fixed test trajectory (the first
# fold), and the cost of an update does not depend on which trajectory is held out.
SINGLE_FOLD_PROTOCOLS = ("convergence", "horizons", "timing")

# State noise of the simulator variants ("-sim"), as fractions of each state
# column's spread: each fit picks one by rolling out on two of its own training
# trajectories (ForwardDynamics' inner validation), so no test fold chooses it.
SIM_STATE_NOISE = (0.03, 0.1, 0.3)
# Chosen from 0-3 on the validation folds (reservoir seeds 0-3): against none, 3 lags lower
# the one-step position / velocity error by 5 % / 16 % on Baxter and 5 % / 5 % on KUKA.
READOUT_LAGS = 3


def _torque_columns(n_joints: int) -> list[int]:
    """Columns of tau in the learner's input [q, dq, tau]."""
    return list(range(2 * n_joints, 3 * n_joints))


@dataclass(frozen=True)
class Variant:
    """A study variant of a registry learner: the learner with some parameters set, in a
    ForwardDynamics with some model options (``params`` and ``model`` may depend on the
    number of joints; a spec's ``learner_params`` override them)."""

    learner: str
    title: str
    params: Callable[[int], dict[str, Any]] = lambda n: {}
    simulator: bool = False  # state-noise injection, chosen by inner validation


# The variants of the study, on registry learners. Any registry learner is also a learner of
# the study under its own name (static regressors and sequence learners alike: ForwardDynamics
# takes both).
VARIANTS: dict[str, Variant] = {
    # Ours: the readout also sees the last READOUT_LAGS inputs, whose differences are the
    # velocities and accelerations a linear readout can use.
    "pcesn-lags": Variant(
        "pcesn", "PC-ESN++, lagged readout (ours)", lambda n: {"readout_lags": READOUT_LAGS}
    ),
    # The ablation of PC-ESN++'s Hebbian layer: a plain leaky ESN with the same readout.
    "esn": Variant("pcesn", "ESN (no Hebbian layer)", lambda n: {"hebbian_rate": 0.0}),
    # Trained to be rolled out: the reservoir hears only the torques, which a rollout
    # knows exactly, and state-noise injection teaches the readout to steer back.
    "pcesn-sim": Variant(
        "pcesn",
        "PC-ESN++ simulator",
        lambda n: {"reservoir_inputs": _torque_columns(n)},
        simulator=True,
    ),
    "linear-sim": Variant("linear", "linear LS simulator", simulator=True),
}
MODELS = ("persistence",)  # models that learn nothing; and rbd, residual:NAME with a robot
# The study's comparison (PC-ESN++ against GP, LWBR and the trivial baselines), in its order.
STUDY_LEARNERS = (
    "pcesn",
    "pcesn-sim",
    "pcesn-lags",
    "esn",
    "gp",
    "lwbr",
    "persistence",
    "linear",
    "linear-sim",
    "reservoirpy",
)


def learners() -> tuple[str, ...]:
    """Every learner name of the study: its variants, its models and every registry learner."""
    return (*dict.fromkeys([*STUDY_LEARNERS, *VARIANTS, *MODELS, *registry.names()]),)


def _base(name: str) -> str | None:
    """The registry learner under ``name`` (None for a model that learns nothing)."""
    if name in VARIANTS:
        return VARIANTS[name].learner
    return None if name in MODELS else name


def available_learners() -> tuple[str, ...]:
    """Learner names whose code and dependencies are installed."""
    return tuple(
        name for name in learners() if _base(name) is None or registry.available(_base(name))
    )


def _titles() -> dict[str, str]:
    titles = {name: registry.get(name).title for name in registry.names()}
    titles.update({name: v.title for name, v in VARIANTS.items()})
    return {**titles, "persistence": "persistence"}


class _Titles(Mapping[str, str]):
    """Display names of the study's learners, read from the registry when asked (so a learner
    registered later has its title)."""

    def __getitem__(self, name: str) -> str:
        return _titles()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(_titles())

    def __len__(self) -> int:
        return len(_titles())


LEARNER_TITLES: Mapping[str, str] = _Titles()
DEFAULT_LEARNERS = tuple(n for n in STUDY_LEARNERS if n in available_learners())
# The headline comparison: PC-ESN++ (and its simulator variant, whose rollout the README
# quotes) against the trivial baselines, ReservoirPy's ESN (the peer learner, where
# installed) and the GP, in the study's order.
HEADLINE_LEARNERS = tuple(
    n
    for n in STUDY_LEARNERS
    if n in ("pcesn", "pcesn-sim", "gp", "persistence", "linear", "reservoirpy")
)


def check_learner(name: str) -> None:
    """ConfigError unless ``name`` is a learner, ``rbd`` or ``residual:LEARNER``."""
    base = name.split(":", 1)[1] if name.startswith("residual:") else name
    if name != "rbd" and base not in learners():
        raise ConfigError(
            f"unknown learner {name!r}; choose from {', '.join(learners())}, rbd or residual:NAME"
        )
    if base != "rbd" and base not in available_learners():
        requires = registry.get(_base(base)).tags.requires or "its dependencies"
        raise ConfigError(f"learner {base!r} is not installed here (pip install {requires})")


def _learned(name: str, seed: int, n_joints: int, params: dict[str, Any]) -> ForwardDynamics:
    """The ForwardDynamics of learner or variant ``name``."""
    if name in MODELS:
        return Persistence()
    variant = VARIANTS.get(name)
    if variant is None:
        return ForwardDynamics(registry.make(name, seed, **params))
    learner = registry.make(variant.learner, seed, **{**variant.params(n_joints), **params})
    if variant.simulator:
        return ForwardDynamics(learner, state_noise=SIM_STATE_NOISE, random_state=seed)
    return ForwardDynamics(learner)


def make_model(
    name: str,
    seed: int = 0,
    params: dict[str, Any] | None = None,
    n_joints: int = 7,
    robot: str | None = None,
) -> ForwardDynamics:
    """A fresh, unfitted model for the learner called ``name``, for an arm of ``n_joints``.

    ``rbd`` (the identified rigid body) and ``residual:NAME`` (NAME learning
    what the URDF's dynamics miss) need the data's ``robot``.
    """
    from robomodel.models.physics import ResidualForwardDynamics, RigidBodyForwardDynamics

    check_learner(name)
    if name == "rbd" or name.startswith("residual:"):
        if not robot:
            raise ConfigError(f"{name} needs a robot model: these data name no robot")
        if name == "rbd":
            return RigidBodyForwardDynamics(robot, **(params or {}))
        inner = make_model(name.split(":", 1)[1], seed, params, n_joints)
        return ResidualForwardDynamics(
            robot,
            inner.learner,
            state_noise=inner.state_noise,
            random_state=inner.random_state,
        )
    return _learned(name, seed, n_joints, dict(params or {}))


# ---------------------------------------------------------------------- the grid
_SIZE = integer(1)
# The settings of a study and their types and ranges (learner names are checked by name, as
# they include residual:NAME); a spec file is validated against it field by field.
SCHEMA = record(
    {
        "datasets": array(string()),
        "learners": array(string()),
        "protocols": array(string(PROTOCOLS)),
        "folds": array(integer(0), nullable=True),
        "seed": SEED,
        "horizons": array(_SIZE),
        "horizon_warmup": integer(0),
        "convergence_sizes": array(_SIZE),
        "timing_checkpoints": array(_SIZE),
        "timing_refit_sizes": array(_SIZE),
        "learner_params": mapping(mapping(), nullable=True),  # null: an empty section, none
        "data_rate_hz": {**number(exclusive_minimum=0), "type": ["number", "null"]},
        "tuning": mapping(nullable=True),
        "preset": string(("headline", "full")),
        "segments": integer(2),
        "segment_seconds": number(exclusive_minimum=0),
    }
)
# Settings written only when set, so a spec (and the cell keys) of a run that sets none of
# them is as before they existed.
_OPTIONAL = ("preset", "segments", "segment_seconds")


@dataclass(frozen=True)
class StudySpec:
    """Everything a study run depends on; written beside its results."""

    datasets: tuple[str, ...] = ("baxter", "kuka")
    learners: tuple[str, ...] = DEFAULT_LEARNERS
    protocols: tuple[str, ...] = ("one-step", "rollout", "convergence", "horizons", "timing")
    folds: tuple[int, ...] | None = None  # None: every trajectory is a test fold once
    seed: int = 0
    horizons: tuple[int, ...] = (100, 200, 300, 400, 500, 600, 700, 800, 900, 1000)
    horizon_warmup: int = 100
    convergence_sizes: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8, 9)
    timing_checkpoints: tuple[int, ...] = (1_000, 3_000, 10_000, 30_000, 100_000)
    timing_refit_sizes: tuple[int, ...] = (250, 500, 1_000, 2_000, 4_000, 8_000, 16_000)
    learner_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    data_rate_hz: float | None = None  # sampling rate of a --data file that stores no time
    tuning: dict[str, Any] | None = None  # how `robomodel tune` chose learner_params, if it did
    # The preset the grid came from (:func:`preset_spec`), a label: the settings above are
    # what runs. None: none named (the full grid unless the settings say otherwise).
    preset: str | None = None
    # Each recording cut into this many contiguous pieces, or pieces of this many seconds
    # (TrajectorySet.segments): leave-one-segment-out on one long log. None: as recorded.
    segments: int | None = None
    segment_seconds: float | None = None

    def __post_init__(self) -> None:
        if self.learner_params is None:  # as in a file: an empty section means none
            object.__setattr__(self, "learner_params", {})
        self._check("StudySpec")
        if self.segments is not None and self.segment_seconds is not None:
            raise ConfigError("StudySpec: give segments or segment_seconds, not both")

    def _check(self, source: str) -> None:
        """Types and ranges by :data:`SCHEMA`, then the names: learners (also those of
        ``learner_params``, so a misspelt one is not ignored) must be known."""
        check(self.to_dict(), SCHEMA, source)
        for i, name in enumerate(self.learners):
            try:
                check_learner(name)
            except ConfigError as err:
                raise ConfigError(f"{source}: field 'learners[{i}]': {err}") from None
        for name in self.learner_params:
            base = name.split(":", 1)[1] if name.startswith("residual:") else name
            if name != "rbd" and base not in learners():
                raise ConfigError(
                    f"{source}: field 'learner_params': no learner {name!r}; "
                    f"choose from {', '.join(learners())}, rbd or residual:NAME"
                )

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for key in _OPTIONAL:
            if out[key] is None:
                del out[key]
        return out

    @classmethod
    def from_dict(cls, payload: dict[str, Any], source: str = "spec") -> StudySpec:
        """A spec from plain data (a YAML or JSON file), validated by :data:`SCHEMA`:
        wrong types, out-of-range values and unknown settings are refused, naming the field.
        """
        if not isinstance(payload, Mapping):
            raise ConfigError(f"{source}: a study spec is a mapping of settings")
        body = load_spec(payload, SCHEMA, name=source)
        kwargs = {
            k: tuple(v) if isinstance(v, list) else v
            for k, v in body.items()
            if k not in ("learner_params", "tuning")
        }
        kwargs["tuning"] = body.get("tuning")
        try:
            return cls(**kwargs, learner_params=body.get("learner_params") or {})
        except ConfigError as err:  # a name the schema cannot know: say which file
            message = str(err).removeprefix("StudySpec: ")
            raise ConfigError(f"{source}: {message}") from None

    @classmethod
    def from_yaml(cls, path: str | Path) -> StudySpec:
        """Read a spec written by :meth:`to_yaml` (or by hand, or the spec.json of a results
        folder), safely (see :func:`robomodel.bench.specs.read_study_spec`)."""
        settings, _ = read_study_spec(path, "forward-dynamics")
        return cls.from_dict(settings, source=str(path))

    def to_yaml(self, path: str | Path) -> None:
        """Write the spec as YAML, under the study's name."""
        import yaml

        payload = {"forward-dynamics": json.loads(json.dumps(self.to_dict()))}
        Path(path).write_text(yaml.safe_dump(payload, sort_keys=False))


# The grid of each preset, over the spec it starts from (seed, learner_params, data kept).
# headline: the GP's cells are the study's cost (84 % of the full grid's CPU time, one GP fit
# 0.5-3 min on these data), so three test folds of each data set (each still trained on the
# other nine trajectories: the numbers of those folds are the full grid's), refit timings up
# to 500 samples (the GP's exact refit on 1,000 samples alone takes 2.5-6 min) and online
# updates timed up to 10,000 samples (ReservoirPy's 100,000 updates take 40 s). The tables
# say which folds ran; their columns which sizes.
PRESETS: dict[str, dict[str, Any]] = {
    "full": {
        "learners": DEFAULT_LEARNERS,
        "protocols": PROTOCOLS,
        "folds": None,
        "timing_refit_sizes": StudySpec.timing_refit_sizes,
        "timing_checkpoints": StudySpec.timing_checkpoints,
    },
    "headline": {
        "learners": HEADLINE_LEARNERS,
        "protocols": ("one-step", "rollout", "timing"),
        "folds": (0, 1, 2),
        "timing_refit_sizes": (250, 500),
        "timing_checkpoints": (1_000, 3_000, 10_000),
    },
}


def preset_spec(name: str, base: StudySpec | None = None) -> StudySpec:
    """``base`` (default: the default spec) with the grid of preset ``name``, which the spec
    records (``preset``).

    ``full`` is the whole study: every learner of the comparison that is installed, every
    protocol, every fold (the committed tables). ``headline`` is PC-ESN++ (and its simulator
    variant) against persistence, linear least squares, ReservoirPy's ESN (where installed)
    and the GP, on one-step prediction, rollout and update timing, on the first three
    folds, with refits timed up to 500 samples and online updates up to 10,000: a few
    minutes on two cores.
    """
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    settings = dict(PRESETS[name])
    settings["learners"] = tuple(n for n in settings["learners"] if n in available_learners())
    return replace(base or StudySpec(), preset=name, **settings)


@dataclass(frozen=True)
class Cell:
    """One independent task of a study."""

    dataset: str
    learner: str
    protocol: str
    fold: int

    @property
    def key(self) -> str:
        return f"{self.dataset}/{self.learner}/{self.protocol}/fold{self.fold}"


@lru_cache(maxsize=8)
def _csv_has_time(path: Path) -> bool:
    """Whether a CSV file's header has the time column ``t`` (unreadable: no, and the reader
    then says why)."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            header = next(csv.reader(fh), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return False
    return "t" in (name.strip() for name in header)


def _plain_npz_without_time(path: Path) -> bool:
    """Whether a .npz is a plain NumPy log with no ``t`` array (from its zip directory only;
    a damaged file is left to the reader, which names what is wrong)."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            members = set(archive.namelist())
    except (OSError, zipfile.BadZipFile):
        return False
    return "__header__.npy" not in members and "t.npy" not in members


def _check_rate_applies(path: Path) -> None:
    """Refuse a rate for a file that has its own timing, where it could only contradict it.

    A .mat transition file, a CSV without a ``t`` column and a plain NumPy log
    without ``t`` store no time: the rate gives it. A ROS bag is resampled onto the
    rate (:func:`robomodel.data.read_bag`). Other .npz files and a CSV with ``t`` are
    refused.
    """
    suffix = path.suffix.lower()
    if suffix == ".mat" or suffix in BAG_SUFFIXES or path.is_dir() or path.name == "metadata.yaml":
        return
    if suffix == ".csv" and not _csv_has_time(path):
        return
    if suffix == ".npz" and _plain_npz_without_time(path):
        return
    what = "its own time column 't'" if suffix == ".csv" else "its own timing"
    raise ConfigError(
        f"--rate (rate_hz) applies to .mat files and CSV files without a 't' column, which "
        f"carry no timing, and resamples ROS bags; {path.name} has {what}: drop --rate"
    )


def load_dataset(name: str, rate_hz: float | None = None) -> TrajectorySet:
    """A bundled data set by name, or any file :func:`robomodel.data.read` reads.

    ``rate_hz`` is the sampling rate of a file that stores no time (a .mat, a CSV
    without ``t``) or the rate a ROS bag is resampled to; a .npz or a CSV with
    ``t`` has its own timing and is refused with ConfigError rather than
    relabelled. A bundled data set keeps its own rate (a spec's ``data_rate_hz``
    is for its files).
    """
    if name in datasets.available():
        return datasets.load(name)
    path = Path(name)
    if path.exists():
        if rate_hz is None:
            return read(path)
        _check_rate_applies(path)
        return read(path, rate_hz=rate_hz)
    raise ConfigError(
        f"dataset {name!r} is neither bundled ({', '.join(datasets.available())}) nor a file"
    )


def _has_robot(data: TrajectorySet) -> bool:
    """Whether we have a kinematic model of the data set's robot."""
    from robomodel import robots

    return data.robot in robots.available()


def _fk_for(data: TrajectorySet) -> Callable[[np.ndarray], np.ndarray]:
    """Forward kinematics of the data set's robot, in the data set's joint order."""
    from robomodel import robots

    return robots.load(data.robot, tuple(data.joint_names)).position


def study_data(spec: StudySpec, name: str) -> TrajectorySet:
    """Data set ``name`` as the study sees it: loaded (:func:`load_dataset`), then cut into
    the spec's segments, each a leave-one-out fold.

    Leave-one-out needs two trajectories at least: one recording is refused here, before
    any cell runs, with what to do instead.
    """
    data = load_dataset(name, spec.data_rate_hz)
    return leave_one_out_folds(data, name, spec.segments, spec.segment_seconds)


def cells(spec: StudySpec) -> list[Cell]:
    """The cells of a study, in a stable order."""
    out = []
    for name in spec.datasets:
        data = study_data(spec, name)
        folds = range(len(data)) if spec.folds is None else spec.folds
        for fold in folds:
            if not 0 <= fold < len(data):
                raise ConfigError(f"fold {fold} out of range: {name} has {len(data)} trajectories")
        for learner in spec.learners:
            for protocol in spec.protocols:
                if protocol == "horizons" and not _has_robot(data):
                    continue  # no kinematic model of this robot: no operational-space error
                if protocol in SINGLE_FOLD_PROTOCOLS:
                    out.append(Cell(name, learner, protocol, next(iter(folds))))
                    continue
                out.extend(Cell(name, learner, protocol, f) for f in folds)
    return out


# ------------------------------------------------------------------------ cells
_FIT_CACHE: dict[tuple, ForwardDynamics] = {}


def _fitted(spec: StudySpec, dataset: str, learner: str, train: tuple[int, ...]) -> ForwardDynamics:
    """A model fitted on the given training trajectories, shared by a fold's protocols."""
    params = spec.learner_params.get(learner, {})
    key = (
        dataset,
        spec.data_rate_hz,
        spec.segments,
        spec.segment_seconds,
        learner,
        train,
        spec.seed,
        json.dumps(params, sort_keys=True),
    )
    if key not in _FIT_CACHE:
        if len(_FIT_CACHE) >= 4:
            _FIT_CACHE.pop(next(iter(_FIT_CACHE)))
        data = study_data(spec, dataset)
        model = make_model(learner, spec.seed, params, data.n_joints, data.robot)
        _FIT_CACHE[key] = model.fit([data[i] for i in train])
    return _FIT_CACHE[key]


def _nmse_records(base: dict[str, Any], per_target: dict[str, np.ndarray], joints) -> list[dict]:
    records = []
    for target, values in per_target.items():
        records.append(
            {**base, "target": target, "metric": "nmse", "value": float(np.mean(values))}
        )
        records.extend(
            {**base, "target": target, "metric": "nmse", "joint": j, "value": float(v)}
            for j, v in zip(joints, values, strict=True)
        )
    return records


def run_cell(cell: Cell, spec: StudySpec) -> list[dict[str, Any]]:
    """Run one cell and return its records."""
    data = study_data(spec, cell.dataset)
    test = data[cell.fold]
    train_all = tuple(i for i in range(len(data)) if i != cell.fold)
    base = {
        "dataset": cell.dataset,
        "learner": cell.learner,
        "protocol": cell.protocol,
        "fold": cell.fold,
    }
    joints = data.joint_names
    if cell.protocol in ("one-step", "rollout"):
        model = _fitted(spec, cell.dataset, cell.learner, train_all)
        measure = protocols.one_step if cell.protocol == "one-step" else protocols.rollout
        if np.ndim(getattr(model, "state_noise", 0.0)) > 0:
            base["state_noise"] = model.state_noise_  # what the inner validation chose
        return _nmse_records(base, measure(model, test), joints)
    if cell.protocol == "convergence":
        records = []
        # The first n of the other trajectories in a fixed rotation after the test one.
        order = [(cell.fold + k) % len(data) for k in range(1, len(data))]
        for n in spec.convergence_sizes:
            if n > len(order):
                continue
            model = _fitted(spec, cell.dataset, cell.learner, tuple(sorted(order[:n])))
            for kind, measure in (("one-step", protocols.one_step), ("rollout", protocols.rollout)):
                per_target = measure(model, test)
                for target, values in per_target.items():
                    records.append(
                        {
                            **base,
                            "target": target,
                            "metric": f"nmse_{kind}",
                            "n_train": n,
                            "value": float(np.mean(values)),
                        }
                    )
        return records
    if cell.protocol == "horizons":
        model = _fitted(spec, cell.dataset, cell.learner, train_all)
        fk = _fk_for(data)
        steps = [h for h in spec.horizons if h <= test.n_samples - 1]
        errors = protocols.horizons(model, test, fk, steps, warmup=spec.horizon_warmup)
        return [
            {**base, "target": "operational", "metric": "error_m", "horizon": h, "value": v}
            for h, v in errors.items()
        ]
    if cell.protocol == "timing":
        return _timing_records(base, spec, data, train_all)
    raise ConfigError(f"unknown protocol {cell.protocol!r}")


def _timing_records(base, spec: StudySpec, data: TrajectorySet, train) -> list[dict[str, Any]]:
    """Seconds per model update against the samples seen (Fig. 7 of the study).

    An incremental learner (``partial_fit``) absorbs one sample per update,
    cycling through the training transitions; a memory-based one must refit
    on everything it has seen, so its update is a fit on n samples.
    """
    name = base["learner"]
    model = make_model(name, spec.seed, spec.learner_params.get(name), data.n_joints, data.robot)
    learner = model.learner
    if learner is None:  # persistence learns nothing
        return []
    X, Y = [], []
    for i in train:
        s, tau = data[i].state, data[i].tau
        X.append(np.hstack([s[:-1], tau[:-1]]))
        Y.append(s[1:] - s[:-1])
    X, Y = np.vstack(X), np.vstack(Y)
    n = len(X)
    if hasattr(learner, "partial_fit"):
        learner.partial_fit(X[:1], Y[:1])

        def update(i: int) -> None:
            j = i % n
            learner.partial_fit(X[j : j + 1], Y[j : j + 1])

        seconds = protocols.update_timing(update, spec.timing_checkpoints)
        mode = "online"
    else:
        sizes = [m for m in spec.timing_refit_sizes if m <= n]
        seconds = protocols.refit_timing(lambda m: clone(learner).fit(X[:m], Y[:m]), sizes)
        mode = "refit"
    return [
        {
            **base,
            "target": "model",
            "metric": "seconds_per_update",
            "n_train": size,
            "value": value,
            "update": mode,
        }
        for size, value in seconds.items()
    ]


def data_checksum(name: str) -> str:
    """SHA-256 of a data set: the recorded digest of a bundled one, else of the file."""
    if name in datasets.available():
        return datasets.checksum(name)
    return _file_digest(str(Path(name).resolve()))


@lru_cache(maxsize=16)
def _file_digest(path: str) -> str:
    import hashlib

    sha = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            sha.update(chunk)
    return sha.hexdigest()


# Not inputs of a cell: the grid, and the labels of where it came from.
_GRID_AXES = ("datasets", "learners", "protocols", "folds", "tuning", "preset")


class ForwardDynamicsStudy:
    """The study as the engine sees it (:class:`robomodel.bench.engine.Study`)."""

    name = "forward-dynamics"

    def __init__(self, spec: StudySpec) -> None:
        self.spec = spec

    @classmethod
    def from_spec(cls, settings: Mapping[str, Any], source: str, out: Path) -> ForwardDynamicsStudy:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        return cls(StudySpec.from_dict(dict(settings), source))

    def spec_dict(self) -> dict[str, Any]:
        return self.spec.to_dict()

    def cells(self) -> list[Cell]:
        return cells(self.spec)

    def groups(self, all_cells: Sequence[Cell]) -> list[list[Cell]]:
        return list(iter_groups(all_cells))

    def cell_label(self, cell: Cell) -> str:
        return cell.key

    def cell_inputs(self, cell: Cell) -> dict[str, Any]:
        # What the cell reads from the spec: not the grid, and only its own learner's
        # parameters, so that adding a learner or a fold leaves the other cells' keys alone.
        settings = {k: v for k, v in self.spec.to_dict().items() if k not in _GRID_AXES}
        settings["learner_params"] = self.spec.learner_params.get(cell.learner, {})
        if cell.protocol == "convergence":
            settings["n_trajectories"] = len(study_data(self.spec, cell.dataset))
        return settings

    def data_checksum(self, cell: Cell) -> str:
        return data_checksum(cell.dataset)

    def run_cell(self, cell: Cell) -> list[dict[str, Any]]:
        return run_cell(cell, self.spec)

    def write_outputs(
        self, records: list[dict[str, Any]], out: Path, arrays: dict[str, Any]
    ) -> None:
        from robomodel.bench.studies.forward_dynamics.figures import write_figures
        from robomodel.bench.studies.forward_dynamics.tables import write_tables

        # The report modules take the titles: they never import this module (no cycle).
        titles = dict(LEARNER_TITLES)
        write_tables(records, self.spec, out / "results.md", titles)
        write_figures(records, out, titles)


def iter_groups(all_cells: Iterable[Cell]) -> Iterator[list[Cell]]:
    """Cells grouped by (dataset, learner, fold), so a group can share one fit."""
    groups: dict[tuple, list[Cell]] = {}
    for c in all_cells:
        groups.setdefault((c.dataset, c.learner, c.fold), []).append(c)
    yield from groups.values()
