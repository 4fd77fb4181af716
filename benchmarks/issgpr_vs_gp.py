"""ISSGPR (1000 features) vs an exact GP on 5000 samples of planar-3R inverse dynamics.

Data: robomodel.collect.babbling("planar-3r", n_trajectories=6, rate_hz=100, duration=10):
X = [q, dq, ddq] (9 inputs), Y = tau (3 outputs); a seeded random split of the 6006 rows:
5000 train, 1006 test. nMSE = MSE / var(test targets), per output and averaged.

Two problems:
  A  ddq = the simulator's true acceleration (as recorded);
  B  ddq = Savitzky-Golay derivative of the measured (noisy) dq, what a real robot gives
     (robomodel.data.filters.savgol_derivative, window 11, order 3).

Exact GP: robomodel.learners.gp.GaussianProcess(method="exact") (GPyTorch; independent GPs
per output with ARD kernels, hyperparameters by exact marginal likelihood on a seeded
1000-row subset, posterior on all 5000 rows; predict is NumPy on cached arrays).

Run: python benchmarks/issgpr_vs_gp.py [--n-frequencies 500 ...] [--seeds 0,1,2,3,4,5]
(default 500 frequencies: 1000 features). Writes benchmarks/results/issgpr_vs_gp.json.
With --gp-hyperparameters it runs only I-SSGPR given the exact GP's own hyperparameters (one
model per torque, no optimisation): what the feature approximation alone costs. Writes
benchmarks/results/issgpr_gp_hyperparameters.json.

ISSGPR: standardised inputs and targets (training statistics), hyperparameters by the SSGP
marginal likelihood (optimize=True, 1000 rows); "shared": one model for the 3 torques, for
each frequency sampling (independent Gaussian, orthogonal blocks) and each seed of the
frequencies; "per-output": one model per torque (Gaussian, seed 0). The seed changes the
features only: the split and the GP stay the same. Timings are of seed 0.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from robomodel import collect
from robomodel.data.filters import savgol_derivative
from robomodel.learners.basis import FREQUENCY_SAMPLINGS, ISSGPR
from robomodel.learners.gp import GaussianProcess


def nmse(pred: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return np.mean((pred - Y) ** 2, axis=0) / np.var(Y, axis=0)


def best_time(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def issgpr(
    D: int, Xs: np.ndarray, Ys: np.ndarray, sampling: str = "gaussian", seed: int = 0
) -> ISSGPR:
    return ISSGPR(
        n_frequencies=D,
        sampling=sampling,
        random_state=seed,
        length_scale=3.0,
        signal_std=1.0,
        noise_std=0.1,
        optimize=True,
        max_opt_samples=1000,
        max_opt_iter=200,
    ).fit(Xs, Ys)


def split(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, ...]:
    """The seeded random split: 5000 training rows, the rest to test."""
    perm = np.random.default_rng(0).permutation(len(X))
    tr, te = perm[:5000], perm[5000:]
    return X[tr], Y[tr], X[te], Y[te]


def exact_gp(Xtr: np.ndarray, Ytr: np.ndarray) -> GaussianProcess:
    return GaussianProcess(method="exact", max_exact=10_000, max_opt_samples=1000).fit(Xtr, Ytr)


def standardise(Xtr: np.ndarray, Ytr: np.ndarray, Xte: np.ndarray) -> tuple[np.ndarray, ...]:
    """(Xs, Ys, Xts, x_scale, y_mean, y_scale): both models' inputs, training statistics."""
    xm, xs = Xtr.mean(0), Xtr.std(0)
    ym, ys = Ytr.mean(0), Ytr.std(0)
    return (Xtr - xm) / xs, (Ytr - ym) / ys, (Xte - xm) / xs, xs, ym, ys


def with_gp_hyperparameters(
    name: str, X: np.ndarray, Y: np.ndarray, D: int, seeds: list[int]
) -> dict:
    """I-SSGPR given the exact GP's hyperparameters: what the approximation alone costs.

    One I-SSGPR per torque, with that torque's ARD length scales, signal and noise from the
    GP's marginal likelihood (converted to the same standardised units), no optimisation.
    """
    Xtr, Ytr, Xte, Yte = split(X, Y)
    gp = exact_gp(Xtr, Ytr)
    gp_nmse = float(np.mean(nmse(gp.predict(Xte), Yte)))
    Xs, Ys, Xts, xs, ym, ys = standardise(Xtr, Ytr, Xte)
    ratios = []
    for seed in seeds:
        columns = []
        for j in range(Y.shape[1]):
            y_units = gp.y_scale_[j] / ys[j]
            model = ISSGPR(
                n_frequencies=D,
                length_scale=gp.lengthscale_[j] * gp.x_scale_ / xs,
                signal_std=float(np.sqrt(gp.outputscale_[j]) * y_units),
                noise_std=float(np.sqrt(gp.noise_[j]) * y_units),
                random_state=seed,
            ).fit(Xs, Ys[:, j])
            columns.append(model.predict(Xts))
        pred = np.column_stack(columns) * ys + ym
        ratios.append(float(np.mean(nmse(pred, Yte))) / gp_nmse)
        print(name, "GP hyperparameters, seed", seed, f"ratio {ratios[-1]:.3f}", flush=True)
    return {"problem": name, "gp_nmse_mean": gp_nmse, "seeds": seeds, "ratio_per_seed": ratios}


def run(name: str, X: np.ndarray, Y: np.ndarray, sizes: list[int], seeds: list[int]) -> dict:
    Xtr, Ytr, Xte, Yte = split(X, Y)
    out: dict = {"problem": name, "n_train": len(Xtr), "n_test": len(Xte)}
    t = time.perf_counter()
    gp = exact_gp(Xtr, Ytr)
    out["gp_fit_s"] = time.perf_counter() - t
    out["gp_nmse"] = nmse(gp.predict(Xte), Yte).tolist()
    out["gp_nmse_mean"] = float(np.mean(out["gp_nmse"]))
    out["gp_predict_mean_s"] = best_time(lambda: gp.predict(Xte))
    out["gp_predict_std_s"] = best_time(lambda: gp.predict(Xte, return_std=True), repeats=3)
    one = Xte[:1]
    out["gp_one_mean_s"] = best_time(lambda: [gp.predict(one) for _ in range(200)]) / 200
    out["gp_one_std_s"] = best_time(lambda: [gp.predict(one, True) for _ in range(20)]) / 20
    print(name, "GP", json.dumps(out), flush=True)

    Xs, Ys, Xts, _, ym, ys = standardise(Xtr, Ytr, Xte)
    one = Xts[:1]
    runs = []
    for D in sizes:
        for sampling in FREQUENCY_SAMPLINGS:
            seeds_nmse = []
            for seed in seeds:
                t = time.perf_counter()
                ss = issgpr(D, Xs, Ys, sampling, seed)
                fit_s = time.perf_counter() - t
                seeds_nmse.append(nmse(ss.predict(Xts) * ys + ym, Yte).tolist())
                print(name, sampling, D, seed, np.mean(seeds_nmse[-1]), flush=True)
                if seed == seeds[0]:
                    first, first_fit_s = ss, fit_s
            ss = first
            r = {"model": "shared", "sampling": sampling, "n_frequencies": D, "features": 2 * D}
            r["seeds"] = seeds
            r["nmse_per_seed"] = [float(np.mean(v)) for v in seeds_nmse]
            r["fit_s"] = first_fit_s
            r["nmse"] = seeds_nmse[0]
            r["hyper"] = [ss.length_scale_.round(3).tolist(), ss.signal_std_, ss.noise_std_]
            r["predict_mean_s"] = best_time(lambda ss=ss: ss.predict(Xts))
            r["predict_std_s"] = best_time(lambda ss=ss: ss.predict(Xts, return_std=True))
            r["one_mean_s"] = best_time(lambda ss=ss: [ss.predict(one) for _ in range(200)]) / 200
            r["one_std_s"] = (
                best_time(lambda ss=ss: [ss.predict(one, True) for _ in range(200)]) / 200
            )
            # Online: 300 more rows one at a time; then the recursive state against a batch
            # fit with the same hyperparameters and features.
            extra = (Xts[:300], (Yte[:300] - ym) / ys)
            t = time.perf_counter()
            ss.partial_fit(*extra)
            r["update_s"] = (time.perf_counter() - t) / 300
            ref = ISSGPR(
                n_frequencies=D,
                length_scale=ss.length_scale_,
                signal_std=ss.signal_std_,
                noise_std=ss.noise_std_,
                sampling=sampling,
                random_state=seeds[0],
            ).fit(np.vstack([Xs, extra[0]]), np.vstack([Ys, extra[1]]))
            r["recursive_vs_batch_rel_weight_diff"] = float(
                np.abs(ref.weights_ - ss.weights_).max() / np.abs(ref.weights_).max()
            )
            runs.append(r)
            print(name, json.dumps(r), flush=True)
    # One model per torque, D = 500 (its own hyperparameters, as the exact GP has).
    t = time.perf_counter()
    models = [issgpr(500, Xs, Ys[:, j]) for j in range(Ys.shape[1])]
    r = {"model": "per-output", "n_frequencies": 500, "features": 1000}
    r["fit_s"] = time.perf_counter() - t
    pred = np.column_stack([m.predict(Xts) for m in models]) * ys + ym
    r["nmse"] = nmse(pred, Yte).tolist()
    r["predict_mean_s"] = best_time(lambda: [m.predict(Xts) for m in models])
    r["predict_std_s"] = best_time(lambda: [m.predict(Xts, return_std=True) for m in models])
    r["one_mean_s"] = (
        best_time(lambda: [[m.predict(one) for m in models] for _ in range(200)]) / 200
    )
    runs.append(r)
    print(name, json.dumps(r), flush=True)
    for r in runs:
        r["nmse_mean"] = float(np.mean(r["nmse"]))
        r["nmse_ratio"] = r["nmse_mean"] / out["gp_nmse_mean"]
        if "nmse_per_seed" in r:
            r["nmse_ratio_per_seed"] = [v / out["gp_nmse_mean"] for v in r["nmse_per_seed"]]
        r["speedup_batch_mean"] = out["gp_predict_mean_s"] / r["predict_mean_s"]
        r["speedup_batch_std"] = out["gp_predict_std_s"] / r["predict_std_s"]
        r["speedup_one_mean"] = out["gp_one_mean_s"] / r["one_mean_s"]
        if "one_std_s" in r:
            r["speedup_one_std"] = out["gp_one_std_s"] / r["one_std_s"]
    out["issgpr"] = runs
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n-frequencies", type=int, nargs="+", default=[500])
    parser.add_argument("--seeds", default="0,1,2,3,4,5", help="frequency seeds, comma-separated")
    parser.add_argument(
        "--gp-hyperparameters",
        action="store_true",
        help="only I-SSGPR with the exact GP's hyperparameters, per torque (first size)",
    )
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    data = collect.babbling("planar-3r", n_trajectories=6, rate_hz=100, duration=10.0)
    trajs = list(data)
    Y = np.vstack([tr.tau for tr in trajs])
    XA = np.vstack([np.hstack([tr.q, tr.dq, tr.ddq]) for tr in trajs])
    XB = np.vstack(
        [np.hstack([tr.q, tr.dq, savgol_derivative(tr.dq, 1.0 / tr.rate_hz)]) for tr in trajs]
    )
    sizes = args.n_frequencies
    if args.gp_hyperparameters:
        problems = (("A-true-ddq", XA), ("B-savgol-ddq", XB))
        rows = [with_gp_hyperparameters(name, X, Y, sizes[0], seeds) for name, X in problems]
        out = Path(__file__).parent / "results" / "issgpr_gp_hyperparameters.json"
        out.parent.mkdir(exist_ok=True)
        out.write_text(json.dumps(rows, indent=1))
        return
    results = [run("A-true-ddq", XA, Y, sizes, seeds), run("B-savgol-ddq", XB, Y, sizes, seeds)]
    out = Path(__file__).parent / "results" / "issgpr_vs_gp.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1))
    for res in results:
        print(res["problem"], "GP nMSE", res["gp_nmse_mean"])
        for r in res["issgpr"]:
            ratios = r.get("nmse_ratio_per_seed", [r["nmse_ratio"]])
            print(
                f"  {r['model']:10s} {r.get('sampling', 'gaussian'):10s} "
                f"features={r['features']:5d} ratio seed {seeds[0]}={r['nmse_ratio']:.3f} "
                f"over seeds mean={np.mean(ratios):.3f} "
                f"range={min(ratios):.3f}-{max(ratios):.3f} "
                f"speedup batch mean={r['speedup_batch_mean']:.1f} "
                f"batch std={r['speedup_batch_std']:.1f} one-row mean={r['speedup_one_mean']:.1f} "
                f"one-row std={r.get('speedup_one_std', float('nan')):.1f}"
            )


if __name__ == "__main__":
    main()
