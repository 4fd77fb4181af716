"""The DeepMPC study's prediction benchmark on simulated cuts: future knife positions, 0.01-0.5 s.

Every model of :data:`MODELS` is fitted on the training cuts of
:func:`robomodel.collect.cutting.collect_cuts` (70 % of each class) and asked,
on windows cut every ``TEST_STRIDE`` steps from the test cuts (20 % of each
class), to predict the 50 future positions (0.5 s) from 70 past steps (0.7 s)
of positions and forces and the 50 future forces. Per horizon step the
benchmark reports the mean L2 distance in mm between predicted and true
position, the 2.5 and 97.5 percentiles of that distance over the windows (the
study's "95 % interval" of the prediction error), and the prediction time per
window. The validation cuts (10 %) are left to models that tune on them; the
baselines here hold out a tenth of their training cuts for early stopping.

The benchmark is a :class:`CuttingPredictionStudy` on the engine
(:mod:`robomodel.bench.engine`): a cell is one model (its fit and its test),
so a killed run resumes with the models it had not finished, and the models
run in parallel (``--jobs``) or as Ray tasks. The cuts are collected once,
before the cells, into the results folder; every cell reads them from there.
"""

from __future__ import annotations

import hashlib
import inspect
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.specs import SEED, array, check, integer, record, settings_from_dict, string
from robomodel.errors import ConfigError, DataError, RobomodelError

__all__ = [
    "MODELS",
    "TEST_STRIDE",
    "CuttingPredictionSpec",
    "CuttingPredictionStudy",
    "prepare_cuts",
    "run_cutting_prediction",
]

TEST_STRIDE = 10
RATE = 100.0  # Hz, the cuts' observation rate
METRICS = ("mean_l2_mm", "ci95_low_mm", "ci95_high_mm", "predict_seconds")


def _deepmpc(**options: Any) -> Callable[[int], Any]:
    def make(seed: int) -> Any:
        try:
            from robomodel.learners.neural import deepmpc
        except ImportError as err:
            raise ConfigError(
                "the deepmpc models need robomodel.learners.neural.deepmpc, which is not "
                f"installed in this checkout ({err})"
            ) from err
        return deepmpc.DeepMPC(random_state=seed, **options)

    return make


@dataclass(frozen=True)
class OneStep:
    """A one-step model: registry learner ``learner`` (``params`` over its defaults) rolled out
    step by step on ``n_vel`` past velocities and ``n_force`` past forces, fitted on at most
    ``max_rows`` windows; ``standardise`` puts it behind a StandardScaler."""

    learner: str
    params: dict[str, Any]
    n_vel: int
    n_force: int
    max_rows: int
    standardise: bool = False


ONE_STEP = {
    # kNN measures distances between columns of different units: standardise them.
    "knn": OneStep("knn", {}, 3, 3, 100_000, standardise=True),
    "gmm-linear": OneStep("gmr", {"n_components": 20, "reg_covar": 1e-4}, 2, 2, 40_000),
    "gp": OneStep(
        "gp", {"method": "sparse", "n_inducing": 256, "max_opt_samples": 2000}, 2, 2, 20_000
    ),
}


def _one_step(kind: str) -> Callable[[int], Any]:
    def make(seed: int) -> Any:
        from robomodel.learners import registry
        from robomodel.models.sequence_baselines import OneStepRollout

        setting = ONE_STEP[kind]

        def learner() -> Any:
            core = registry.make(setting.learner, seed, **setting.params)
            if not setting.standardise:
                return core
            from sklearn.pipeline import make_pipeline
            from sklearn.preprocessing import StandardScaler

            return make_pipeline(StandardScaler(), core)

        return OneStepRollout(
            learner,
            n_vel=setting.n_vel,
            n_force=setting.n_force,
            max_rows=setting.max_rows,
            random_state=seed,
        )

    return make


def _baseline(name: str) -> Callable[[int], Any]:
    def make(seed: int) -> Any:
        from robomodel.models import sequence_baselines as sb

        return {
            "persistence": lambda: sb.Persistence(),
            "constant-velocity": lambda: sb.ConstantVelocity(),
            "linear-ss": lambda: sb.LinearStateSpace(),
            "armax": lambda: sb.ARMAX(),
            "mlp": lambda: sb.WindowMLP(random_state=seed),
            "rnn": lambda: sb.RecurrentSequence(random_state=seed),
            "rnn-elman": lambda: sb.RecurrentSequence(cell="elman", random_state=seed),
        }[name]()

    return make


MODELS: dict[str, Callable[[int], Any]] = {
    "persistence": _baseline("persistence"),
    "constant-velocity": _baseline("constant-velocity"),
    "linear-ss": _baseline("linear-ss"),
    "armax": _baseline("armax"),
    "knn": _one_step("knn"),
    "gmm-linear": _one_step("gmm-linear"),
    "gp": _one_step("gp"),
    "mlp": _baseline("mlp"),
    "rnn": _baseline("rnn"),
    "rnn-elman": _baseline("rnn-elman"),
    "deepmpc": _deepmpc(),
    "deepmpc-no-recurrence": _deepmpc(recurrent=False),
    "deepmpc-random-init": _deepmpc(pretrain=False),
}
"""Model name -> factory(seed) of a :class:`~robomodel.models.sequence.SequenceModel`."""
DEFAULT_MODELS = tuple(MODELS)


def errors_by_horizon(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """(N, H) L2 distance in mm between predicted and true positions (N, H, 2) in m."""
    return np.linalg.norm(pred - true, axis=2) * 1000.0


def _records(name: str, err: np.ndarray, seconds: float, rate: float) -> list[dict[str, Any]]:
    recs = []
    per_window = seconds / max(len(err), 1)
    for k in range(err.shape[1]):
        e = err[:, k]
        lo, hi = np.percentile(e, [2.5, 97.5])
        values = {
            "mean_l2_mm": float(e.mean()),
            "ci95_low_mm": float(lo),
            "ci95_high_mm": float(hi),
            "predict_seconds": per_window,
        }
        h = round((k + 1) / rate, 4)
        recs += [
            {"model": name, "horizon_s": h, "metric": m, "value": v} for m, v in values.items()
        ]
    return recs


def _table(records: list[dict[str, Any]], models: Sequence[str], note: str) -> str:
    def val(model: str, h: float, metric: str) -> float:
        for r in records:
            if r["model"] == model and abs(r["horizon_s"] - h) < 1e-9 and r["metric"] == metric:
                return r["value"]
        return float("nan")

    lines = [
        "# Cutting: prediction of future knife positions",
        "",
        note,
        "",
        "| model | 0.1 s (mm) | 0.25 s (mm) | 0.5 s (mm) | 95 % interval at 0.5 s (mm) "
        "| predict (ms / window) | fit (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in models:
        fit_s = next(
            (r["value"] for r in records if r["model"] == m and r["metric"] == "fit_seconds"),
            float("nan"),
        )
        lines.append(
            f"| {m} | {val(m, 0.1, 'mean_l2_mm'):.2f} | {val(m, 0.25, 'mean_l2_mm'):.2f} "
            f"| {val(m, 0.5, 'mean_l2_mm'):.2f} | {val(m, 0.5, 'ci95_low_mm'):.2f}-"
            f"{val(m, 0.5, 'ci95_high_mm'):.2f} | {1000 * val(m, 0.5, 'predict_seconds'):.3f} "
            f"| {fit_s:.1f} |"
        )
    lines += [
        "",
        "Mean L2 distance between predicted and true knife position; the 95 % interval is the "
        "2.5-97.5 percentile range of the distance over the test windows (as in the study).",
    ]
    return "\n".join(lines) + "\n"


def _figure(records: list[dict[str, Any]], models: Sequence[str], path: Path) -> Path:
    from robomodel.bench.report import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m in models:
        rs = sorted(
            (r for r in records if r["model"] == m and r["metric"] == "mean_l2_mm"),
            key=lambda r: r["horizon_s"],
        )
        ours = m.startswith("deepmpc")  # solid and thick; the baselines dashed (colours repeat)
        ax.plot(
            [r["horizon_s"] for r in rs],
            [r["value"] for r in rs],
            "-" if ours else "--",
            lw=2.2 if ours else 1.3,
            label=m,
        )
    ax.set_xlabel("prediction horizon (s)")
    ax.set_ylabel("mean L2 error (mm)")
    ax.set_xlim(0.0, 0.5)
    ax.set_title("Cutting: error of predicted knife position vs horizon")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)


# -- the study on the engine --------------------------------------------------------------------

SCHEMA = record(
    {
        "models": array(string()),
        "seed": SEED,
        "cuts_per_class": integer(4),
        "data": string(),
    }
)


@dataclass(frozen=True)
class CuttingPredictionSpec:
    """Everything a cutting-prediction run depends on.

    ``data`` is a cuts ``.npz`` of :meth:`~robomodel.collect.cutting.CuttingData.save`
    to use; None: the cuts collected with ``seed`` and ``cuts_per_class`` (kept in the
    results folder as ``cuts.npz``).
    """

    models: tuple[str, ...] = DEFAULT_MODELS
    seed: int = 0
    cuts_per_class: int = 75
    data: str | None = None

    def __post_init__(self) -> None:
        check(self.to_dict(), SCHEMA, "CuttingPredictionSpec")
        unknown = [m for m in self.models if m not in MODELS]
        if unknown:
            raise ConfigError(f"unknown models {unknown}; known: {', '.join(MODELS)}")
        if not self.models:
            raise ConfigError("no model given")
        if len(set(self.models)) != len(self.models):
            raise ConfigError(f"a model is named more than once in {list(self.models)}")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["models"] = list(self.models)
        if out["data"] is None:  # JSON Schema's string: leave the field out
            del out["data"]
        return out


@dataclass(frozen=True)
class _Cuts:
    """What every cell reads of the cuts: the training cuts and the test windows."""

    X: list[np.ndarray]
    U: list[np.ndarray]
    n_test_cuts: int
    test: Any  # robomodel.models.sequence.Windows
    digest: str


def _digest(data: Any) -> str:
    """SHA-256 of the arrays a cell reads (positions, forces, cut lengths, split)."""
    sha = hashlib.sha256()
    lengths = np.array([len(x) for x in data.X], dtype=np.int64)
    for a in (np.concatenate(data.X), np.concatenate(data.U), lengths, data.split):
        a = np.ascontiguousarray(a)
        sha.update(f"{a.dtype.str}{a.shape}".encode())
        sha.update(a.tobytes())
    return sha.hexdigest()


class CuttingPredictionStudy:
    """The benchmark as the engine sees it: one cell per model.

    A cell fits one model on the training cuts and scores it on the test
    windows. The models share no random stream (each is built by its factory
    from the seed), so a cell gives the records the one loop over the models
    gave. The cuts are read from ``cuts`` (a file every worker can read),
    once per process: the study keeps them while it lives and never sends
    them to a worker (nor ``progress``, which only an in-process run can call).
    """

    name = "cutting-prediction"

    def __init__(
        self,
        spec: CuttingPredictionSpec,
        cuts: Path,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        self.spec = spec
        self.cuts = Path(cuts).absolute()  # a Ray worker need not start in this folder
        self.progress = progress
        self._loaded: _Cuts | None = None
        self._digest: str | None = None  # the driver's, sent along: a worker checks its file

    def __getstate__(self) -> dict[str, Any]:
        return self.__dict__ | {"_loaded": None, "progress": None}

    def _data(self) -> _Cuts:
        if self._loaded is None:
            from robomodel.collect.cutting import load_cuts
            from robomodel.models.sequence import cut_windows

            data = load_cuts(self.cuts)
            digest = _digest(data)
            if self._digest is not None and digest != self._digest:
                # Another run rewrote the file: this cell's key names other data.
                raise DataError("the cuts changed while the run was going on", file=self.cuts)
            X, U, _ = data.cuts("train")
            Xt, Ut, _ = data.cuts("test")
            test = cut_windows(Xt, Ut, stride=TEST_STRIDE)
            self._loaded = _Cuts(X, U, len(Xt), test, digest)
            self._digest = digest
        return self._loaded

    @classmethod
    def from_spec(
        cls, settings: Mapping[str, Any], source: str, out: Path
    ) -> CuttingPredictionStudy:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        spec = settings_from_dict(CuttingPredictionSpec, settings, source)
        return cls(spec, prepare_cuts(out, spec))

    def spec_dict(self) -> dict[str, Any]:
        return self.spec.to_dict()

    def cells(self) -> list[str]:
        return list(self.spec.models)

    def groups(self, cells: Sequence[str]) -> list[list[str]]:
        return [[c] for c in cells]

    def cell_label(self, cell: str) -> str:
        return cell

    def cell_inputs(self, cell: str) -> dict[str, Any]:
        # The data's settings are in its checksum; the models read the seed only.
        return {"seed": self.spec.seed, "test_stride": TEST_STRIDE}

    def data_checksum(self, cell: str) -> str:
        return f"cuts:{self._data().digest}"

    def run_cell(self, cell: str) -> list[dict[str, Any]]:
        cuts = self._data()
        say = self.progress or (lambda _msg: None)
        say(f"fitting {cell}")
        model = MODELS[cell](self.spec.seed)
        options = {}
        if "progress" in inspect.signature(model.fit).parameters:  # the long fits say how far
            options["progress"] = lambda msg: say(f"fitting {cell}: {msg}")
        t0 = time.perf_counter()
        model.fit(cuts.X, cuts.U, **options)
        fit_s = time.perf_counter() - t0
        say(f"testing {cell}")
        test = cuts.test
        t0 = time.perf_counter()
        pred = model.predict(test.past_x, test.past_u, test.future_u)
        seconds = time.perf_counter() - t0
        err = errors_by_horizon(pred, test.future_x)
        records = _records(cell, err, seconds, RATE)
        records.append({"model": cell, "horizon_s": None, "metric": "fit_seconds", "value": fit_s})
        return records

    def write_outputs(
        self, records: list[dict[str, Any]], out: Path, arrays: dict[str, Any]
    ) -> None:
        from robomodel.bench.report import write_markdown

        cuts = self._data()
        done = {r["model"] for r in records}
        models = [m for m in self.spec.models if m in done]  # a failed cell has no row
        note = (
            f"{len(cuts.X)} training and {cuts.n_test_cuts} test cuts (seed {self.spec.seed}); "
            f"{len(cuts.test)} test windows (every {TEST_STRIDE} steps), 0.7 s past, 0.5 s "
            "future, 100 Hz."
        )
        write_markdown(out / "results.md", _table(records, models, note))
        _figure(records, models, out / "error_vs_horizon.png")


CUTS_FILE = "cuts.npz"


def prepare_cuts(
    out: Path, spec: CuttingPredictionSpec, progress: Callable[[str], None] | None = None
) -> Path:
    """The cuts file of a run: ``spec.data``, or ``out/cuts.npz`` collected if need be.

    The collected cuts are kept in ``out`` (with ``cuts.json``, their settings) and
    reused by a later run with the same seed and cuts per class. Collecting holds
    the folder's lock, as a run does.
    """
    from robomodel.bench.store import output_lock
    from robomodel.collect.cutting import collect_cuts

    if spec.data is not None:
        return Path(spec.data)
    cache = Path(out) / CUTS_FILE
    with output_lock(Path(out)):
        if not (cache.exists() and _cache_matches(cache, spec.seed, spec.cuts_per_class)):
            (progress or (lambda _msg: None))("collecting cuts")
            cuts = collect_cuts(spec.cuts_per_class, seed=spec.seed)
            # The note goes first: a run killed while saving leaves no note, so the
            # next run collects again instead of trusting half a file.
            cache.with_suffix(".json").unlink(missing_ok=True)
            cuts.save(cache)
    return cache


def run_cutting_prediction(
    out: Path,
    *,
    seed: int = 0,
    models: Sequence[str] = DEFAULT_MODELS,
    cuts_per_class: int = 75,
    data: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Collect (or load) cuts, fit and test every model; write results.json, results.md, figure.

    Runs :class:`CuttingPredictionStudy` in this process on the engine
    (:func:`robomodel.bench.engine.run`): a rerun on ``out`` takes the models it
    already holds from its store. The command line offers the other engines.

    Parameters
    ----------
    out
        Output folder; the collected cuts are cached there as ``cuts.npz`` (+ ``cuts.json``).
    seed
        Seed of the data (when collected) and of every model.
    models
        Names from :data:`MODELS`.
    cuts_per_class
        Cuts per class when collecting (75: 1,500 cuts).
    data
        A ``.npz`` of :func:`robomodel.collect.cutting.collect_cuts` to use instead.
    progress
        Called with a message before each stage (the command line's progress bar), and
        during the fit of each model whose ``fit`` takes a ``progress`` callback (DeepMPC,
        the recurrent nets).

    Returns
    -------
    list of dict
        The records of every model (``results.json``).

    Raises
    ------
    ConfigError
        On an unknown model.
    RobomodelError
        When a model's cell failed: its traceback is in ``out/cells``, and the other
        models' records are written.
    """
    from robomodel.bench.engine import machine_info, run

    spec = CuttingPredictionSpec(
        models=tuple(models),
        seed=seed,
        cuts_per_class=cuts_per_class,
        data=None if data is None else str(data),
    )
    study = CuttingPredictionStudy(spec, prepare_cuts(Path(out), spec, progress), progress)
    summary = run(study, Path(out), show_progress=False, machine=machine_info())
    if summary.failed:
        first = next(iter(summary.failed.values())).strip().splitlines()[-1]
        raise RobomodelError(
            f"{len(summary.failed)} models failed ({', '.join(summary.failed)}): {first}; "
            f"see {Path(out) / 'cells'}"
        )
    return summary.records


def _cache_matches(path: Path, seed: int, cuts_per_class: int) -> bool:
    import json

    try:
        note = json.loads(path.with_suffix(".json").read_text())
    except (OSError, ValueError):
        return False
    return note.get("seed") == seed and note.get("cuts_per_class") == cuts_per_class
