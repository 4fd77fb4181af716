"""What a DeepMPC fitted on stiffness-controlled cuts predicts for forces an MPC would choose.

    python benchmarks/deepmpc_model_probe.py --model deepmpc.npz [--json probe.json]

On tuning items of the four hardest classes (seed stream [3000, 31, class], never the
bench's test items), each cut by the class-generic stiffness setting (1.5 cm/s, 12 cm/s
sawing, 800 N/m) for 1.5 s, two probes from the last 0.7 s of context:

1. open loop: the predicted descent over the next 0.5 s for constant vertical forces of
   -5, -10 and -20 N, without sawing and with a +-12 N square wave of the sawing force
   (period 0.2 s), against the simulator's descent under the same forces;
2. closed loop: the stiffness controller continued with cutting rates of 1.5, 3, 4.5 and
   6 cm/s, in the simulator and through the model (each 10 ms step's force from the model's
   own predicted positions, three fixed-point passes per 0.1 s block).

A model that MPC can steer must at least predict that pushing down harder, or commanding a
faster descent, moves the knife down faster.
"""

from __future__ import annotations

import argparse
import copy
import json

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    from robomodel import load
    from robomodel.control.mpc import DeepMPCRollout
    from robomodel.control.stiffness import StiffnessCutter
    from robomodel.envs.cutting import SUBSTEPS, CuttingPhysics, sample_items

    rollout = DeepMPCRollout(load(args.model))
    out: dict[str, list] = {"open_loop": [], "closed_loop": []}
    t = np.arange(50)
    saw = 12.0 * np.sign(np.sin(2 * np.pi * (t + 0.5) / 20))
    for ci, cls in enumerate(("carrot", "potato", "apple", "lemon")):
        items = sample_items([cls], np.random.default_rng([3000, 31, ci]))

        def start(items=items) -> tuple[CuttingPhysics, StiffnessCutter, np.ndarray, np.ndarray]:
            ph = CuttingPhysics(items, np.array([[0.0, 0.01]]))
            cut = StiffnessCutter(
                np.array([[0.015, 0.12, 800.0, 800.0]]), ph.pos.copy(),
                -items["thickness"] - 0.05, saw_range=0.04,
            )  # fmt: skip
            X, U = np.zeros((150, 2)), np.zeros((150, 2))
            for k in range(150):
                fs = np.zeros(2)
                for _ in range(SUBSTEPS):
                    f, _ = cut.step(ph.pos, ph.vel)
                    ph.step(f)
                    fs += ph.force[0]
                X[k], U[k] = ph.pos[0], fs / SUBSTEPS
            return ph, cut, X, U

        ph0, cut0, X, U = start()
        rollout.set_context(X[-70:], U[-70:])
        for fz in (-5.0, -10.0, -20.0):
            for sawing in (False, True):
                Uf = np.zeros((50, 2))
                Uf[:, 1] = fz
                if sawing:
                    Uf[:, 0] = saw
                pred = rollout.predict(Uf)[-1, 1] - X[-1, 1]
                ph = copy.deepcopy(ph0)
                for k in range(50):
                    for _ in range(SUBSTEPS):
                        ph.step(Uf[k][None])
                real = ph.pos[0, 1] - X[-1, 1]
                out["open_loop"].append({"class": cls, "fz": fz, "sawing": sawing,
                                         "predicted_mm": 1e3 * pred, "simulated_mm": 1e3 * real,
                                         "split": bool(ph.split[0])})  # fmt: skip
        for rate in (0.015, 0.03, 0.045, 0.06):
            ph, cut = copy.deepcopy(ph0), copy.deepcopy(cut0)
            cut.params[:, 0] = rate
            model_cut = copy.deepcopy(cut)
            for _ in range(50 * SUBSTEPS):
                f, _ = cut.step(ph.pos, ph.vel)
                ph.step(f)
            real = ph.pos[0, 1] - X[-1, 1]
            pred = _model_loop(rollout, model_cut, X[-1], (X[-1] - X[-2]) / 0.01)[-1, 1]
            out["closed_loop"].append({"class": cls, "rate_cm_s": 100 * rate,
                                       "predicted_mm": 1e3 * (pred - X[-1, 1]),
                                       "simulated_mm": 1e3 * real,
                                       "split": bool(ph.split[0])})  # fmt: skip
    print("open loop, descent in 0.5 s (mm): class, Fz, sawing: predicted / simulated")
    for r in out["open_loop"]:
        print(f"  {r['class']:7s} {r['fz']:6.1f} N {'saw' if r['sawing'] else '   '}: "
              f"{r['predicted_mm']:7.1f} / {r['simulated_mm']:7.1f}"
              f"{'  (split)' if r['split'] else ''}")  # fmt: skip
    print("closed loop (stiffness, 12 cm/s sawing), descent in 0.5 s (mm): predicted / simulated")
    for r in out["closed_loop"]:
        print(f"  {r['class']:7s} {r['rate_cm_s']:4.1f} cm/s: {r['predicted_mm']:7.1f} / "
              f"{r['simulated_mm']:7.1f}{'  (split)' if r['split'] else ''}")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


def _model_loop(rollout, cutter, x_last: np.ndarray, v_last: np.ndarray) -> np.ndarray:
    """The stiffness controller's 0.5 s through the model: each block's forces from the
    model's own predictions of that block (three fixed-point passes)."""
    from robomodel.envs.cutting import SUBSTEPS

    U = np.zeros((0, 2))
    P = np.zeros((0, 2))
    for _ in range(5):
        guess = x_last + v_last * 0.01 * np.arange(1, 11)[:, None]
        for _ in range(3):
            c = copy.deepcopy(cutter)
            Ub = np.zeros((10, 2))
            for s in range(10):
                pos = x_last if s == 0 else guess[s - 1]
                prev = x_last if s <= 1 else guess[s - 2]
                vel = v_last if s == 0 else (pos - prev) / 0.01
                for _ in range(SUBSTEPS):
                    f, _ = c.step(pos[None], vel[None])
                    Ub[s] += f[0] / SUBSTEPS
            guess = rollout.predict(np.vstack([U, Ub]))[-10:]
        cutter = c
        U, P = np.vstack([U, Ub]), np.vstack([P, guess])
        v_last, x_last = (guess[-1] - guess[-2]) / 0.01, guess[-1]
    return P


if __name__ == "__main__":
    main()
