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
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.engine import write_json_atomic
from robomodel.errors import ConfigError

__all__ = ["MODELS", "TEST_STRIDE", "run_cutting_prediction"]

TEST_STRIDE = 10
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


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
    """
    from robomodel.collect.cutting import collect_cuts, load_cuts
    from robomodel.models.sequence import cut_windows

    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise ConfigError(f"unknown models {unknown}; known: {', '.join(MODELS)}")
    if not models:
        raise ConfigError("no model given")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _msg: None)
    cache = out / "cuts.npz"
    if data is not None:
        cuts = load_cuts(data)
    elif cache.exists() and _cache_matches(cache, seed, cuts_per_class):
        cuts = load_cuts(cache)
    else:
        say("collecting cuts")
        cuts = collect_cuts(cuts_per_class, seed=seed)
        cuts.save(cache)
    X, U, _ = cuts.cuts("train")
    Xt, Ut, _ = cuts.cuts("test")
    test = cut_windows(Xt, Ut, stride=TEST_STRIDE)
    rate = 100.0
    records: list[dict[str, Any]] = []
    for name in models:
        say(f"fitting {name}")
        model = MODELS[name](seed)
        options = {}
        if "progress" in inspect.signature(model.fit).parameters:  # the long fits say how far
            options["progress"] = lambda msg, name=name: say(f"fitting {name}: {msg}")
        t0 = time.perf_counter()
        model.fit(X, U, **options)
        fit_s = time.perf_counter() - t0
        say(f"testing {name}")
        t0 = time.perf_counter()
        pred = model.predict(test.past_x, test.past_u, test.future_u)
        seconds = time.perf_counter() - t0
        err = errors_by_horizon(pred, test.future_x)
        records += _records(name, err, seconds, rate)
        records.append({"model": name, "horizon_s": None, "metric": "fit_seconds", "value": fit_s})
    write_json_atomic(out / "results.json", records)
    note = (
        f"{len(X)} training and {len(Xt)} test cuts (seed {seed}); {len(test)} test windows "
        f"(every {TEST_STRIDE} steps), 0.7 s past, 0.5 s future, 100 Hz."
    )
    (out / "results.md").write_text(_table(records, models, note))
    _figure(records, models, out / "error_vs_horizon.png")
    return records


def _cache_matches(path: Path, seed: int, cuts_per_class: int) -> bool:
    import json

    try:
        note = json.loads(path.with_suffix(".json").read_text())
    except (OSError, ValueError):
        return False
    return note.get("seed") == seed and note.get("cuts_per_class") == cuts_per_class
