"""Score forward-dynamics configurations on validation folds only (run on demand).

For outer fold k (test trajectory k, never touched here) the model is trained
on the eight trajectories other than k and v = (k + 1) mod 10, and scored on
v. This is how the defaults behind our tables were chosen; a configuration is
shared by all folds, so every trajectory served as some fold's validation
trajectory (the nested, per-fold search is `robomodel tune`'s job).

The reservoir's random draw matters as much as most settings (KUKA's one-step
velocity error spans 0.038-0.052 over seeds 0-3 of one configuration), so
``--seeds`` averages each score over several draws.

    python benchmarks/validate_forward_dynamics.py baxter --seeds 0,1,2,3 \
        '{"learner": "pcesn", "params": {"leak_rate": 0.3}, "model": {"state_noise": 0.05}}' ...
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from robomodel.bench.studies.forward_dynamics import load_dataset, make_model
from robomodel.eval import one_step, rollout


def score(dataset: str, config: dict, fold: int, seed: int) -> list[float]:
    data = load_dataset(dataset)
    val = (fold + 1) % len(data)
    train = [data[i] for i in range(len(data)) if i not in (fold, val)]
    model = make_model(config["learner"], seed, config.get("params"), data.n_joints)
    for key, value in config.get("model", {}).items():
        setattr(model, key, value)
    model.fit(train)
    a, b = one_step(model, data[val]), rollout(model, data[val])
    return [a["position"].mean(), a["velocity"].mean(), b["position"].mean(), b["velocity"].mean()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("dataset", choices=["baxter", "kuka"])
    parser.add_argument("configs", nargs="+", type=json.loads, metavar="CONFIG")
    parser.add_argument("--seeds", default="0", help="comma-separated seeds (default: 0)")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    dataset, n = args.dataset, len(load_dataset(args.dataset))
    with ProcessPoolExecutor(2) as pool:
        for config in args.configs:
            jobs = [(fold, seed) for seed in seeds for fold in range(n)]
            scores = pool.map(
                score, [dataset] * len(jobs), [config] * len(jobs), *zip(*jobs, strict=True)
            )
            # (seed, fold, score) -> the mean over seeds of each fold's scores
            rows = np.array(list(scores)).reshape(len(seeds), n, 4).mean(axis=0)
            mean, median = rows.mean(axis=0), np.median(rows, axis=0)
            print(
                f"{dataset} {json.dumps(config)} seeds {args.seeds}\n"
                f"  one-step pos {mean[0]:.3g} vel {mean[1]:.3g}"
                f" | rollout pos {mean[2]:.3g} vel {mean[3]:.3g}"
                f" (median {median[2]:.3g} / {median[3]:.3g})",
                flush=True,
            )
            print("  one-step velocity per fold:", " ".join(f"{v:.3g}" for v in rows[:, 1]))


if __name__ == "__main__":
    main()
