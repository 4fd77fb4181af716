"""DeepMPC controlling the cutting simulator, against the class-generic stiffness controller.

    python benchmarks/deepmpc_cutting_control.py --model deepmpc.npz [--items 3]
        [--classes lemon,potato,carrot,apple] [--iterations-per-step 12]

A synchronous stand-in for the two-process system (``robomodel.control.realtime``): every
10 ms step the optimiser runs ``--iterations-per-step`` AdaGrad iterations (12: the study's
1.2 kHz optimiser beside a 100 Hz model), the latent state is re-warmed on the last 0.7 s at
every block (0.1 s), and the planned force of the current step is applied for its 10
substeps at 1 kHz. As in the study, the class-generic stiffness controller makes the first
0.7 s of inward motion while the optimiser warms up. The generic controller is the fastest
setting of the tuning grid that succeeds on 90 % of items of every one of ``--tune-classes``
(:func:`robomodel.collect.cutting.tune_stiffness`). Cutting rate = depth cut / time from
first contact to the board (or to the end), as :class:`~robomodel.collect.cutting.CutResult`.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from robomodel import load
from robomodel.collect.cutting import SAW_RANGE, SUCCESS, run_stiffness, tune_stiffness
from robomodel.control.mpc import CuttingCost, MPCOptimizer
from robomodel.control.stiffness import StiffnessCutter
from robomodel.envs.cutting import CONSTANTS, SUBSTEPS, CuttingPhysics, sample_items

TEN = "tofu,butter,cheddar,tomato,cucumber,onion,lemon,potato,carrot,apple"


def mpc_cut(model, items, params, start_height, rng, *, iters, max_seconds, cost, horizon=100):
    physics = CuttingPhysics(items, np.array([[0.0, start_height]]))
    cutter = StiffnessCutter(
        params[None], physics.pos.copy(), -items["thickness"] - 0.05, saw_range=SAW_RANGE,
        mass=CONSTANTS["mass"],
    )  # fmt: skip
    opt = MPCOptimizer(model, cost, horizon=horizon)
    n_obs = round(max_seconds * 100)
    X, U = np.zeros((n_obs, 2)), np.zeros((n_obs, 2))
    contact = done_at = None
    ctx = -1
    excursion = 0.0
    end = n_obs
    for k in range(n_obs):
        f_sum = np.zeros(2)
        if k >= 70:
            if k % 10 == 0:
                opt.new_context(X[k - 70 : k], U[k - 70 : k], elapsed=0 if ctx < 0 else k - ctx)
                ctx = k
            opt.step(iters)
            f = opt.U[k - ctx][None]
            for _ in range(SUBSTEPS):
                physics.step(f)
                f_sum += physics.force[0]
        else:
            for _ in range(SUBSTEPS):
                force, _ = cutter.step(physics.pos, physics.vel)
                physics.step(force)
                f_sum += physics.force[0]
        t = (k + 1) / 100
        pos = physics.pos[0]
        X[k] = pos + CONSTANTS["position_noise"] * rng.standard_normal(2)
        U[k] = f_sum / SUBSTEPS
        excursion = max(excursion, abs(pos[0]))
        if contact is None and pos[1] < 0:
            contact = t
        if done_at is None and physics.done[0]:
            done_at = t
            end = min(n_obs, k + 1 + 30)
        if k + 1 >= end:
            break
    seconds = done_at if done_at is not None else (k + 1) / 100
    contact = contact if contact is not None else seconds
    depth = float(-physics.front[0])
    impact = float(physics.impact_speed[0])
    ok = (
        done_at is not None
        and seconds <= SUCCESS["max_seconds"]
        and np.nan_to_num(impact, nan=np.inf) <= SUCCESS["max_impact_speed"]
        and excursion <= SUCCESS["max_excursion"]
    )
    info = {
        "seconds": seconds, "contact": contact, "impact_speed": impact, "excursion": excursion,
        "mean_force": U[70 : k + 1].mean(axis=0).tolist(), "depth": depth,
    }  # fmt: skip
    return depth / max(seconds - contact, 1e-9), bool(ok), done_at is not None, info


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--classes", default="lemon,potato,carrot,apple")
    parser.add_argument("--tune-classes", default=TEN)
    parser.add_argument("--items", type=int, default=3)
    parser.add_argument("--iterations-per-step", type=int, default=12)
    parser.add_argument("--max-seconds", type=float, default=15.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None)
    parser.add_argument("--verbose", action="store_true")
    parser.add_argument("--horizon", type=int, default=100, help="MPC horizon (steps)")
    parser.add_argument("--cost", default="{}", help="CuttingCost fields as JSON")
    args = parser.parse_args()
    torch.set_num_threads(1)
    threadpool_limits(1)
    model = load(args.model)
    t0 = time.time()
    generic, _ = tune_stiffness(args.tune_classes.split(","), items_per_class=5, seed=args.seed)
    print(f"generic stiffness setting {generic} ({time.time() - t0:.0f} s)")
    cost = CuttingCost(**{"saw_center": 0.0, **json.loads(args.cost)})
    out = {"generic": generic.as_array().tolist(), "classes": {}}
    for c in args.classes.split(","):
        rng = np.random.default_rng([args.seed, len(c)])
        items = sample_items([c] * args.items, rng)
        heights = rng.uniform(0.005, 0.02, args.items)
        stiff = run_stiffness(
            items, np.tile(generic.as_array(), (args.items, 1)), np.random.default_rng(1),
            start_height=heights, max_seconds=args.max_seconds, record=False,
        )  # fmt: skip
        rates, oks, dones = [], [], []
        for i in range(args.items):
            one = {k: v[i : i + 1] for k, v in items.items()}
            r, ok, done, info = mpc_cut(
                model, one, generic.as_array(), heights[i], np.random.default_rng(i),
                iters=args.iterations_per_step, max_seconds=args.max_seconds, cost=cost,
                horizon=args.horizon,
            )  # fmt: skip
            rates.append(r)
            if args.verbose:
                print(c, i, json.dumps(info))
            oks.append(ok)
            dones.append(done)
        row = {
            "stiffness_rate_cm_s": 100 * float(stiff.cut_rate.mean()),
            "stiffness_success": float(stiff.success().mean()),
            "deepmpc_rate_cm_s": 100 * float(np.mean(rates)),
            "deepmpc_success": float(np.mean(oks)),
            "deepmpc_through": float(np.mean(dones)),
        }
        out["classes"][c] = row
        print(c, json.dumps(row))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
