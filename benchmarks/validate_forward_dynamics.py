"""Score forward-dynamics configurations on validation folds only (run on demand).

For outer fold k (test trajectory k, never touched here) the model is trained
on the eight trajectories other than k and v = (k + 1) mod 10, and scored on
v. This is how the defaults behind our tables were chosen; a configuration is
shared by all folds, so every trajectory served as some fold's validation
trajectory (the nested, per-fold search is `robomodel tune`'s job).

    python benchmarks/validate_forward_dynamics.py baxter \
        '{"learner": "pcesn", "params": {"leak_rate": 0.3}, "model": {"state_noise": 0.05}}' ...
"""

from __future__ import annotations

import json
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from robomodel.bench.forward_dynamics import load_dataset, make_model
from robomodel.eval import one_step, rollout


def score(dataset: str, config: dict, fold: int) -> list[float]:
    data = load_dataset(dataset)
    val = (fold + 1) % len(data)
    train = [data[i] for i in range(len(data)) if i not in (fold, val)]
    model = make_model(config["learner"], 0, config.get("params"), data.n_joints)
    for key, value in config.get("model", {}).items():
        setattr(model, key, value)
    model.fit(train)
    a, b = one_step(model, data[val]), rollout(model, data[val])
    return [a["position"].mean(), a["velocity"].mean(), b["position"].mean(), b["velocity"].mean()]


def main() -> None:
    dataset, configs = sys.argv[1], [json.loads(c) for c in sys.argv[2:]]
    with ProcessPoolExecutor(2) as pool:
        for config in configs:
            n = len(load_dataset(dataset))
            rows = np.array(list(pool.map(score, [dataset] * n, [config] * n, range(n))))
            mean, median = rows.mean(axis=0), np.median(rows, axis=0)
            print(
                f"{dataset} {json.dumps(config)}\n  one-step pos {mean[0]:.3g} vel {mean[1]:.3g}"
                f" | rollout pos {mean[2]:.3g} vel {mean[3]:.3g}"
                f" (median {median[2]:.3g} / {median[3]:.3g})",
                flush=True,
            )


if __name__ == "__main__":
    main()
