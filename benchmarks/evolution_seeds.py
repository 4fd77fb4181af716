"""Neuro-evolution over seeds: how often Algorithm 1 halves PD's error within 70 episodes.

A (1+1) search of 70 trials over about 150 weights is a random variable: one seed says
little. For each seed, this runs the tracking bench's ``evolution`` (mirrored trials) and
``evolution-half`` (the study's rule) on train trajectory 0 of that seed's trajectory
family, and reports the best ratio to PD after 70 episodes, the first episode at or
below 0.5, and the frozen best weights on the three unseen trajectories.

    PYTHONPATH=. python benchmarks/evolution_seeds.py --arm anthropomorphic-3r \
        --seeds 0,1,2,3,4,5,6 --out docs/control-tracking/evolution_seeds

Seeds 1-6 chose the settings (input scales, hidden step, the mirrored rule); seed 0 is
the bench's reported seed and was never used to choose.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from rich.progress import Progress

from robomodel.bench.tracking import (
    EVOLUTION,
    GAINS,
    N_UNSEEN,
    make_controller,
    run_episode,
)
from robomodel.control import PD
from robomodel.envs import TrackingEnv


def one_seed(arm: str, name: str, seed: int, episodes: int, tick) -> dict:
    env = TrackingEnv(arm, trajectory_seed=seed)
    kp, kd = GAINS[arm]

    def error(controller, family="train", index=0, learn=True) -> float:
        log = run_episode(env, controller, family=family, index=index, learn=learn, seed=seed)
        return float(log.episode.metrics["integrated_error"])

    pd = error(PD(kp, kd))
    evo = make_controller(name, env, arm, seed)
    curve = []
    for _ in range(episodes):
        curve.append(error(evo) / pd)
        tick()
    evo.use_best()
    unseen = [
        error(evo, "unseen", i, learn=False) / error(PD(kp, kd), "unseen", i)
        for i in range(N_UNSEEN)
    ]
    first = next((k for k, r in enumerate(curve) if r <= 0.5), None)
    return {
        "arm": arm,
        "controller": name,
        "seed": seed,
        "best_ratio": float(min(curve)),
        "first_half": first,
        "accepted": int(sum(t.accepted for t in evo.trials[1:])),
        "unseen_ratio": float(np.mean(unseen)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arm", default="anthropomorphic-3r")
    parser.add_argument("--seeds", default="0,1,2,3,4,5,6")
    parser.add_argument("--episodes", type=int, default=70)
    parser.add_argument("--controllers", default=",".join(EVOLUTION))
    parser.add_argument("--out", type=Path, default=Path("out/evolution_seeds"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    names = args.controllers.split(",")
    rows = []
    with Progress() as progress:
        task = progress.add_task(args.arm, total=len(seeds) * len(names) * args.episodes)
        for name in names:
            for seed in seeds:
                rows.append(
                    one_seed(args.arm, name, seed, args.episodes, lambda: progress.advance(task))
                )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.arm}.json").write_text(json.dumps(rows, indent=1) + "\n")
    lines = [
        f"# Neuro-evolution on {args.arm}, {args.episodes} episodes, seeds {args.seeds}",
        "",
        "| controller | seed | best ratio to PD | first <= 0.5 | trials kept | unseen ratio |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        first = "-" if r["first_half"] is None else r["first_half"]
        lines.append(
            f"| {r['controller']} | {r['seed']} | {r['best_ratio']:.3f} | {first} | "
            f"{r['accepted']} | {r['unseen_ratio']:.3f} |"
        )
    lines.append("")
    for name in names:
        mine = [r for r in rows if r["controller"] == name]
        best = np.array([r["best_ratio"] for r in mine])
        unseen = np.array([r["unseen_ratio"] for r in mine])
        lines.append(
            f"- {name}: best ratio mean {best.mean():.3f} (range {best.min():.3f}-"
            f"{best.max():.3f}), at most 0.5 on {int((best <= 0.5).sum())} of {len(mine)} "
            f"seeds; unseen mean {unseen.mean():.3f}"
        )
    (args.out / f"{args.arm}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
