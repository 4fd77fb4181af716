"""DeepMPC's lead from pre-training against the length of phase 3.

The study finds its pre-trained model 36 % below the same model from a random start. This
asks whether the lead is a better optimum or a head start: fit ``deepmpc`` or
``deepmpc-random-init`` with the cutting bench's defaults (2,000 recurrent L-BFGS iterations
on every training window), score the cutting bench's windows of the validation and test
cuts, then continue phase 3 (``warm_start``) for ``--more`` iterations and score again.

    PYTHONPATH=. python benchmarks/deepmpc_training_budget.py --cuts cuts.npz \\
        --model deepmpc-random-init --out docs/deepmpc/training_budget
    # --from MODEL.npz continues a model already fitted with the defaults

``cuts.npz``: ``robomodel.collect.cutting.collect_cuts(75, seed=0).save(...)``, the bench's
cuts. One model per process (one torch thread each); the two variants take about 50 min
and then about 37 min each on one core of the development machine. Writes
``{model}.json`` and, once both variants are there, ``training_budget.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import robomodel
from robomodel.bench.studies.cutting_prediction import MODELS, TEST_STRIDE, errors_by_horizon
from robomodel.collect.cutting import load_cuts
from robomodel.models.sequence import cut_windows

VARIANTS = ("deepmpc", "deepmpc-random-init")


def score(model, cuts) -> dict:
    """Mean L2 error (mm) at 0.1, 0.25 and 0.5 s and the 95 % range at 0.5 s, per split."""
    out = {}
    for split in ("val", "test"):
        X, U, _ = cuts.cuts(split)
        w = cut_windows(X, U, stride=TEST_STRIDE)
        err = errors_by_horizon(model.predict(w.past_x, w.past_u, w.future_u), w.future_x)
        out[split] = {
            "0.1": float(err[:, 9].mean()),
            "0.25": float(err[:, 24].mean()),
            "0.5": float(err[:, 49].mean()),
            "ci95_0.5": [float(v) for v in np.percentile(err[:, 49], [2.5, 97.5])],
        }
    return out


def stage(model, cuts, seconds: float | None) -> dict:
    curve = model.loss_curves_["recurrent"]
    return {
        "loss_evaluations": len(curve),
        "train_loss": float(curve[-1]),
        "fit_s": seconds,
        **score(model, cuts),
    }


def summary(out: Path) -> None:
    rows = {v: json.loads((out / f"{v}.json").read_text()) for v in VARIANTS}
    lines = [
        "# DeepMPC: pre-training's lead against phase 3's length",
        "",
        "Mean L2 error at 0.5 s (mm); lead = 1 - deepmpc / deepmpc-random-init.",
        "",
        "| phase-3 iterations | split | deepmpc | deepmpc-random-init | lead | train loss, "
        "deepmpc / random-init |",
        "|---|---|---|---|---|---|",
    ]
    for i, (a, b) in enumerate(
        zip(rows["deepmpc"]["stages"], rows["deepmpc-random-init"]["stages"], strict=True)
    ):
        iters = rows["deepmpc"]["iterations"][i]
        for split in ("val", "test"):
            ea, eb = a[split]["0.5"], b[split]["0.5"]
            lines.append(
                f"| {iters} | {split} | {ea:.3f} | {eb:.3f} | {1 - ea / eb:.1%} | "
                f"{a['train_loss']:.3f} / {b['train_loss']:.3f} |"
            )
    (out / "training_budget.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cuts", type=Path, required=True, help="the bench's cuts (.npz)")
    parser.add_argument("--model", choices=VARIANTS, required=True)
    parser.add_argument("--more", type=int, default=2000, help="extra phase-3 iterations")
    parser.add_argument("--from", dest="start", type=Path, help="a model fitted with defaults")
    parser.add_argument("--out", type=Path, default=Path("out/deepmpc_training_budget"))
    args = parser.parse_args()
    cuts = load_cuts(args.cuts)
    X, U, _ = cuts.cuts("train")

    def log(msg: str) -> None:
        print(f"{args.model}: {msg}", flush=True)

    t = time.perf_counter()
    if args.start:
        model = robomodel.load(args.start)
        seconds = None  # fitted elsewhere
    else:
        model = MODELS[args.model](0).fit(X, U, progress=log)
        seconds = time.perf_counter() - t
    first_iters = int(model.recurrent_iter)
    stages = [stage(model, cuts, seconds)]
    log(json.dumps(stages[-1]))
    model.warm_start, model.recurrent_iter = True, args.more
    t = time.perf_counter()
    model.fit(X, U, progress=log)
    stages.append(stage(model, cuts, time.perf_counter() - t))
    log(json.dumps(stages[-1]))
    args.out.mkdir(parents=True, exist_ok=True)
    result = {
        "model": args.model,
        "iterations": [first_iters, first_iters + args.more],
        "stages": stages,
    }
    (args.out / f"{args.model}.json").write_text(json.dumps(result, indent=1) + "\n")
    if all((args.out / f"{v}.json").exists() for v in VARIANTS):
        summary(args.out)


if __name__ == "__main__":
    main()
