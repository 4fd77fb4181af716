"""How low can one-step position nMSE go on these data? Floors from models that cheat.

The issue's target for Baxter's one-step position error (2.40e-6, the study's figure)
is normalised, as the issue states, by each test trajectory's own variance. This
script measures, per test trajectory k, what models that are *given the test
trajectory* reach under that normalisation:

- ``pcesn-lags, LOO``: the honest figure (trained on the other nine trajectories);
  beside it the same predictions normalised by the variance of all ten trajectories;
- ``pcesn-lags, on k``: the same learner fitted on trajectory k itself and scored on it;
- ``causal LS, on k``: least squares fitted on trajectory k itself, from q, dq and tau
  at t, t-1, .., t-L (21 (L + 1) features for 7 joints; an in-sample fit only flatters it);
- ``non-causal LS, on k``: the same from q at t-L .. t+F except t+1, dq at t-L .. t+F
  and tau at t: it sees the future, so no model can be held to it.

    PYTHONPATH=. python benchmarks/one_step_floor.py --dataset baxter \
        --out docs/forward-dynamics/floor

A target below the in-sample figures is out of reach of any causal model we know.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from rich.progress import Progress

from robomodel.bench.studies.forward_dynamics import load_dataset, make_model
from robomodel.data import Trajectory
from robomodel.eval import one_step
from robomodel.eval.metrics import nmse

COLUMNS = (
    "pcesn-lags, LOO",
    "pcesn-lags, LOO, pooled variance",
    "pcesn-lags, on k",
    "causal LS, on k",
    "non-causal LS, on k",
)


def _in_sample_ls(traj: Trajectory, past: int, future: int) -> float:
    """Mean position nMSE of least squares fitted and scored on one trajectory."""
    rows = np.arange(past, traj.n_samples - max(future, 1))
    target = traj.q[rows + 1]
    offsets = range(-past, future + 1)
    q = [traj.q[rows + s] for s in offsets if s != 1]  # q_{t+1} is the target
    features = np.hstack([*q, *(traj.dq[rows + s] for s in offsets)])
    if future == 0:
        features = np.hstack([features, *(traj.tau[rows + s] for s in offsets)])
    else:
        features = np.hstack([features, traj.tau[rows]])
    design = np.hstack([features, np.ones((len(rows), 1))])
    weights, *_ = np.linalg.lstsq(design, target, rcond=None)
    return float(np.mean(nmse(target, design @ weights)))


def fold_row(dataset: str, k: int, past: int, future: int) -> dict[str, float]:
    data = load_dataset(dataset)
    test = data[k]
    n = data.n_joints
    loo = make_model("pcesn-lags", 0, None, n).fit([data[i] for i in range(len(data)) if i != k])
    pooled = np.vstack([t.q[1:] for t in data]).var(axis=0)
    error = ((loo.predict(test)[:, :n] - test.q[1:]) ** 2).mean(axis=0)
    own = make_model("pcesn-lags", 0, None, n).fit([test])
    return {
        COLUMNS[0]: float(one_step(loo, test)["position"].mean()),
        COLUMNS[1]: float(np.mean(error / pooled)),
        COLUMNS[2]: float(one_step(own, test)["position"].mean()),
        COLUMNS[3]: _in_sample_ls(test, past, 0),
        COLUMNS[4]: _in_sample_ls(test, past, future),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dataset", choices=["baxter", "kuka"], default="baxter")
    parser.add_argument("--past", type=int, default=6, help="L: past samples seen (default 6)")
    parser.add_argument("--future", type=int, default=7, help="F: future samples (default 7)")
    parser.add_argument("--out", type=Path, default=Path("out/one_step_floor"))
    args = parser.parse_args()
    n_folds = len(load_dataset(args.dataset))
    rows = []
    with Progress() as progress:
        task = progress.add_task(f"{args.dataset} folds", total=n_folds)
        for k in range(n_folds):
            rows.append({"fold": k, **fold_row(args.dataset, k, args.past, args.future)})
            progress.advance(task)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.dataset}.json").write_text(json.dumps(rows, indent=1) + "\n")
    lines = [
        f"# One-step position nMSE on {args.dataset}: honest, and given the test trajectory",
        "",
        f"L = {args.past} past samples, F = {args.future} future ones.",
        "",
        "| fold | " + " | ".join(COLUMNS) + " |",
        "|---|" + "---|" * len(COLUMNS),
    ]
    lines += [f"| {r['fold']} | " + " | ".join(f"{r[c]:.3g}" for c in COLUMNS) + " |" for r in rows]
    means = [np.mean([r[c] for r in rows]) for c in COLUMNS]
    lines.append("| mean | " + " | ".join(f"**{m:.3g}**" for m in means) + " |")
    (args.out / f"{args.dataset}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
