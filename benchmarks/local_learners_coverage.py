"""How much data the local learners need to extrapolate to a new motion.

    python benchmarks/local_learners_coverage.py [--trajectories 8,24,40]

On simulated planar-3R inverse dynamics with a whole trajectory held out, the
local learners that tile all of (q, dq, ddq) (LWPR, GMR) beat least squares by
only about 2x with the benchmark's 8 babbling trajectories: a new motion visits
states between and beyond the training ones. Here the same protocol runs with
more trajectories. At every size each learner's setting is chosen again on
validation trajectories only (fit on 3 .. n-2, score on n-1; the grids of
validate_regression.py), never on the test folds 0-2, then the three folds
are scored. Results: benchmarks/results/local_learners_coverage.json (merged with
earlier runs' rows, so that runs of a few learners add up) and a Markdown table of
this run on stdout.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from validate_regression import candidates  # this script's folder is on sys.path

from robomodel.bench.studies.regression import RegressionSpec, _model, load_data
from robomodel.eval.metrics import nmse

GRIDS = {
    "ls": {},
    "lwr": {
        "n_fields": [30, 100, 300, 1000],
        "overlap": [0.3, 0.5, 0.8],
        "field_columns": [None, "q"],
    },
    "lwpr": {"init_D": [0.5, 1.0, 3.0]},
    "gmr": {"n_components": [10, 30, 60]},
    "xcsf": {"epsilon0": [0.05, 0.2, 0.5], "condition_columns": [None, "q"]},
}
TEST_FOLDS = (0, 1, 2)


def _score(name: str, params: dict, data, train: list, test) -> float:
    spec = RegressionSpec(learners=(name,), learner_params={name: params})
    model = _model(spec, name, data).fit(train)
    return float(np.mean(nmse(np.asarray(test.tau), model.predict(test))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", default="8,24,40")
    parser.add_argument("--learners", default=",".join(GRIDS))
    args = parser.parse_args()
    rows = []
    with threadpool_limits(1):
        for n in (int(v) for v in args.trajectories.split(",")):
            data = load_data("simulate:planar-3r", trajectories=n)
            pool = list(range(3, n - 1))
            for name in args.learners.split(","):
                grid = GRIDS[name]
                val = [
                    (_score(name, p, data, [data[i] for i in pool], data[n - 1]), p)
                    for p in candidates(grid, data[0].q.shape[1])
                ]
                best = min(val, key=lambda s: s[0])[1]
                folds = [
                    _score(name, best, data, [data[i] for i in range(n) if i != k], data[k])
                    for k in TEST_FOLDS
                ]
                rows.append(
                    {
                        "trajectories": n,
                        "learner": name,
                        "params": best,
                        "nmse": float(np.mean(folds)),
                        "folds": folds,
                    }
                )
                print(f"n={n} {name} {best}: {np.mean(folds):.4g}", flush=True)
    ls = {r["trajectories"]: r["nmse"] for r in rows if r["learner"] == "ls"}
    print(
        "\n| trajectories | learner | setting (validation) | nMSE | / LS |\n|---|---|---|---|---|"
    )
    for r in rows:
        ratio = r["nmse"] / ls[r["trajectories"]] if r["trajectories"] in ls else float("nan")
        print(
            f"| {r['trajectories']} | {r['learner']} | {r['params']} "
            f"| {r['nmse']:.3g} | {ratio:.3g} |"
        )
    # Merge into earlier runs' rows (a run may measure a few learners only); a
    # (trajectories, learner) pair measured again replaces its old row.
    path = Path(__file__).parent / "results" / "local_learners_coverage.json"
    path.parent.mkdir(exist_ok=True)
    fresh = {(r["trajectories"], r["learner"]) for r in rows}
    kept = json.loads(path.read_text()) if path.exists() else []
    merged = [r for r in kept if (r["trajectories"], r["learner"]) not in fresh] + rows
    merged.sort(key=lambda r: (r["trajectories"], r["learner"]))
    path.write_text(json.dumps(merged, indent=1))


if __name__ == "__main__":
    main()
