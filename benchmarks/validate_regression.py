"""How the regression benchmark's learner settings were chosen: on validation trajectories only.

    python benchmarks/validate_regression.py [--dataset simulate:planar-3r|baxter|kuka]

The benchmark tests on folds 0-2 (leave-one-trajectory-out). Here every
candidate setting is fitted on trajectories 3-6 and scored (inverse-dynamics
nMSE) on trajectory 7, so no test trajectory takes part in the choice. The
best setting per learner is printed and written to
benchmarks/results/validate_regression.json; the benchmark's defaults
(robomodel/bench/studies/regression/__init__.py) are these.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from robomodel.bench.studies.regression import RegressionSpec, _model, load_data
from robomodel.eval.metrics import nmse

GRIDS = {
    "rbfn": {"n_centres": [200, 500], "overlap": [0.5, 1.0, 2.0]},
    "krr": {"length_scale": [1.0, 2.0, 4.0], "alpha": [1e-3, 1e-2, 1e-1]},
    "irfrls": {"n_features": [1000], "length_scale": [1.0, 2.0, 4.0], "alpha": [1e-3, 1e-1]},
    "issgpr": {"n_frequencies": [500], "optimize": [True]},
    "lwr": {
        "n_fields": [30, 100, 300],
        "overlap": [0.3, 0.5, 0.8],
        "field_columns": [None, "q"],
        "ridge": [1e-6, 1e-3, 1e-2, 1e-1, 1.0],
    },
    "lwpr": {"init_D": [0.5, 1.0, 3.0], "n_passes": [1, 3]},
    "xcsf": {
        "n_iterations": [60000],
        "population_size": [800],
        "epsilon0": [0.02, 0.05, 0.1, 0.2, 0.5],
        "cover_width_range": [(0.5, 2.0)],
        "condition_columns": [None, "q"],
        "delta_rls": [1000.0, 1.0, 0.1],
    },
    "gmr": {"n_components": [10, 30, 60], "reg_covar": [1e-6, 1e-3, 1e-2, 1e-1, 1.0]},
}
TRAIN, VALIDATION = (3, 4, 5, 6), 7


def candidates(grid: dict, n_joints: int) -> list[dict]:
    """Every setting of a grid; the value "q" stands for the joint-position columns."""
    q = tuple(range(n_joints))
    return [
        {k: q if v == "q" else v for k, v in zip(grid, values, strict=True)}
        for values in itertools.product(*grid.values())
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="simulate:planar-3r")
    parser.add_argument("--learners", default=",".join(GRIDS))
    args = parser.parse_args()
    base = RegressionSpec(datasets=(args.dataset,))
    data = load_data(args.dataset, base.simulate_trajectories, base.simulate_duration, base.seed)
    train, val = [data[i] for i in TRAIN], data[VALIDATION]
    out = {}
    with threadpool_limits(1):
        for name in args.learners.split(","):
            grid = GRIDS[name]
            scores = []
            for params in candidates(grid, data[0].q.shape[1]):
                spec = RegressionSpec(
                    datasets=(args.dataset,), learners=(name,), learner_params={name: params}
                )
                model = _model(spec, name, data).fit(train)
                score = float(np.mean(nmse(np.asarray(val.tau), model.predict(val))))
                scores.append((score, params))
                print(f"{name} {params}: {score:.4g}", flush=True)
            best = min(scores, key=lambda s: s[0])
            out[name] = {
                "best": best[1],
                "nmse": best[0],
                "all": [{"params": p, "nmse": s} for s, p in scores],
            }
            print(f"--> {name}: {best[1]} ({best[0]:.4g})", flush=True)
    path = Path(__file__).parent / "results" / "validate_regression.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main()
