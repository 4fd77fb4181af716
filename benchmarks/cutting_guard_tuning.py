"""Choose the settings of the guarded DeepMPC and of the guarded fixed sawing pattern on
tuning items (never the bench's test items).

    python benchmarks/cutting_guard_tuning.py --model deepmpc.npz --out out/guard-tuning

Every candidate setting cuts ``--items`` items of each of the 10 control classes, drawn from
``np.random.default_rng([seed + 3000, 31, class index])``; ``robomodel bench cutting-control``
draws its test items from ``[seed, 31, class index]`` and tunes its stiffness controllers on
items of other seeds, so none of these items is a test item. The warm-up is the bench's
class-generic stiffness setting (1.5 cm/s, 12 cm/s sawing, 800 N/m, as tuned by the bench at
seed 0). A setting is feasible when >= 90 % of its cuts succeed (the stiffness controllers'
criterion); the chosen one is the feasible setting of highest mean cutting rate over all
classes (the highest success when none is feasible). Writes ``tuning.json`` (one record per
setting and class) and ``tuning.md``; runs ``--workers`` processes (one thread each).
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing as mp
import time
from pathlib import Path
from typing import Any

import numpy as np

BASE_GUARD = {"descent_base": 0.005, "descent_ratio": 0.25}
STUDY_COST = {"fz_max": 0.0}
STIFF_COST = {"fz_max": 0.0, "beta": 2.0e5, "saw_margin": 0.01}


def candidates() -> list[dict[str, Any]]:
    """The settings compared: DeepMPC variants and fixed sawing patterns."""
    out: list[dict[str, Any]] = []
    for vmax, starts, (cname, cost) in itertools.product(
        (0.02, 0.03, 0.04), (True, False), (("study", STUDY_COST), ("beta2e5", STIFF_COST))
    ):
        guard = {**BASE_GUARD, "descent_max": vmax}
        out.append({"controller": "deepmpc", "cost_name": cname, "cost": cost, "guard": guard,
                    "saw_starts": starts})  # fmt: skip
    # trust regions on the forces (box and rate), with the guard of 3 cm/s
    for cname, extra in (("box15", {"fx_max": 15.0, "fz_min": -20.0}),
                         ("rate", {"rate_x": 3.0, "rate_z": 1.0})):  # fmt: skip
        out.append({"controller": "deepmpc", "cost_name": cname, "cost": {**STUDY_COST, **extra},
                    "guard": {**BASE_GUARD, "descent_max": 0.03}, "saw_starts": True})  # fmt: skip
    # no guard (the study's loop), for reference
    out.append({"controller": "deepmpc", "cost_name": "beta2e5", "cost": STIFF_COST,
                "guard": None, "saw_starts": False})  # fmt: skip
    for amp, fz, vmax in itertools.product((20.0, 25.0), (-10.0, -15.0, -20.0), (0.03, 0.04)):
        out.append({"controller": "saw-guarded", "amplitude": amp, "period": 16, "fz": fz,
                    "guard": {**BASE_GUARD, "descent_max": vmax}})  # fmt: skip
    return out


def _label(c: dict[str, Any]) -> str:
    g = c["guard"]
    guard = "no guard" if g is None else f"v_max {100 * g['descent_max']:g} cm/s"
    if c["controller"] == "deepmpc":
        return (f"deepmpc, cost {c['cost_name']}, {guard}, "
                f"sawing starts {'on' if c['saw_starts'] else 'off'}")  # fmt: skip
    return f"saw-guarded, {c['amplitude']:g} N / {c['period']} steps, Fz {c['fz']:g} N, {guard}"


def _run(job: tuple[int, dict[str, Any], str, int, int]) -> list[dict[str, Any]]:
    idx, cand, model_path, seed, n_items = job
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
    from robomodel import load
    from robomodel.bench.studies.cutting_control import fixed_saw_cut, mpc_cut
    from robomodel.control.guard import GuardSettings
    from robomodel.control.mpc import CuttingCost, SawingStarts
    from robomodel.control.stiffness import StiffnessParams
    from robomodel.envs.cutting import CONTROL_CLASSES, sample_items

    warmup = StiffnessParams(0.015, 0.12, 800.0, 800.0)
    guard = None if cand["guard"] is None else GuardSettings(**cand["guard"])
    model = load(model_path) if cand["controller"] == "deepmpc" else None
    recs = []
    for ci, c in enumerate(CONTROL_CLASSES):
        rng = np.random.default_rng([seed + 3000, 31, ci])
        items = sample_items([c] * n_items, rng)
        heights = rng.uniform(0.005, 0.02, n_items)
        for i in range(n_items):
            one = {k: v[i : i + 1] for k, v in items.items()}
            noise = np.random.default_rng([seed + 3000, 53, ci, i])
            if model is not None:
                fig = mpc_cut(
                    model, one, warmup, float(heights[i]), noise,
                    cost=CuttingCost(saw_center=0.0, **cand["cost"]), guard=guard,
                    saw_starts=SawingStarts() if cand["saw_starts"] else None,
                )  # fmt: skip
            else:
                fig = fixed_saw_cut(
                    one, warmup, float(heights[i]), noise, amplitude=cand["amplitude"],
                    period=cand["period"], fz=cand["fz"], guard=guard,
                )  # fmt: skip
            recs.append({"setting": idx, "class": c, "item": i, **fig})
    return recs


def summarise(
    cands: list[dict[str, Any]], recs: list[dict[str, Any]]
) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """Per-setting figures and the chosen setting of each controller: the fastest (mean rate
    over all classes) of those that succeed on >= 90 % of the tuning items of every class, the
    criterion the bench tunes its stiffness controllers by; the most successful when none
    does."""
    hard = ("carrot", "potato", "apple", "lemon")
    rows = []
    for i, c in enumerate(cands):
        mine = [r for r in recs if r["setting"] == i]
        h = [r for r in mine if r["class"] in hard]
        per_class = {}
        for r in mine:
            per_class.setdefault(r["class"], []).append(r["success"])
        rows.append({
            "setting": i, "label": _label(c), "candidate": c,
            "success": float(np.mean([r["success"] for r in mine])),
            "worst_class_success": float(min(np.mean(v) for v in per_class.values())),
            "rate": float(np.mean([r["cut_rate_cm_s"] for r in mine])),
            "hard_success": float(np.mean([r["success"] for r in h])),
            "hard_rate": float(np.mean([r["cut_rate_cm_s"] for r in h])),
            "split": int(sum(r["split"] for r in mine)),
        })  # fmt: skip
    chosen = {}
    for ctl in ("deepmpc", "saw-guarded"):
        mine = [r for r in rows if r["candidate"]["controller"] == ctl]
        feasible = [r for r in mine if r["worst_class_success"] >= 0.9]
        pick = max(feasible, key=lambda r: r["rate"]) if feasible else max(
            mine, key=lambda r: (r["success"], r["rate"]))  # fmt: skip
        chosen[ctl] = pick["setting"]
    return rows, chosen


def _write(out: Path, rows: list[dict[str, Any]], chosen: dict[str, int], note: str) -> str:
    lines = [
        note,
        "",
        "| setting | success (all) | worst class | rate (all, cm/s) | success (hard 4) "
        "| rate (hard 4, cm/s) | splits | chosen |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mark = "yes" if r["setting"] in chosen.values() else ""
        lines.append(
            f"| {r['label']} | {r['success']:.0%} | {r['worst_class_success']:.0%} "
            f"| {r['rate']:.2f} | {r['hard_success']:.0%} | {r['hard_rate']:.2f} "
            f"| {r['split']} | {mark} |"
        )
    text = "\n".join(lines) + "\n"
    (out / "tuning.md").write_text(text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="a saved DeepMPC (.npz)")
    parser.add_argument("--out", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--items", type=int, default=3, help="tuning items per class")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--rescore", action="store_true",
        help="recompute the table and the choice from OUT/tuning.json (no cutting)",
    )  # fmt: skip
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cands = candidates()
    if args.rescore:
        saved = json.loads((out / "tuning.json").read_text())
        recs, wall = saved["records"], saved["wall_seconds"]
        seed, items, workers = saved["seed"], saved["items_per_class"], saved.get("workers", 2)
    else:
        if args.model is None:
            parser.error("--model is required unless --rescore")
        jobs = [(i, c, args.model, args.seed, args.items) for i, c in enumerate(cands)]
        t0 = time.perf_counter()
        recs = []
        with (
            mp.get_context("fork").Pool(args.workers) as pool,
            open(out / "partial.jsonl", "w") as fh,
        ):
            for part in pool.imap_unordered(_run, jobs):  # kept as they come
                recs.extend(part)
                fh.write(json.dumps(part) + "\n")
                fh.flush()
        wall = time.perf_counter() - t0
        seed, items, workers = args.seed, args.items, args.workers
    rows, chosen = summarise(cands, recs)
    saved = {"rows": rows, "records": recs, "chosen": chosen, "seed": seed,
             "items_per_class": items, "workers": workers, "wall_seconds": wall}  # fmt: skip
    (out / "tuning.json").write_text(json.dumps(saved, indent=1) + "\n")
    note = (f"Tuning items: {items} per class of the 10 control classes, seed stream "
            f"[{seed} + 3000, 31, class]; {wall:.0f} s wall on {workers} workers.")  # fmt: skip
    print(_write(out, rows, chosen, note))


if __name__ == "__main__":
    main()
