"""The cutting-prediction study's cells: the cuts, the scores, :class:`CuttingPredictionStudy`."""

from __future__ import annotations

import hashlib
import inspect
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.specs import settings_from_dict
from robomodel.bench.studies.cutting_prediction.models import DEFAULT_MODELS, MODELS
from robomodel.bench.studies.cutting_prediction.report import _figure, _table
from robomodel.bench.studies.cutting_prediction.spec import CuttingPredictionSpec
from robomodel.errors import DataError, RobomodelError

TEST_STRIDE = 10
RATE = 100.0  # Hz, the cuts' observation rate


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


# -- the study on the engine --------------------------------------------------------------------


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
