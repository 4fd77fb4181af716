"""Neuro-evolution over seeds: how often Algorithm 1 halves PD's error within 70 episodes.

A (1+1) search of 70 trials over about 150 weights is a random variable: one seed says
little. For each seed, this runs the tracking bench's ``evolution`` (mirrored trials) and
``evolution-half`` (the study's rule) on train trajectory 0 of that seed's trajectory
family, and reports the best ratio to PD after 70 episodes (and after ``--episodes`` when
that is longer), the first episode at or below 0.5, and the frozen best weights on the
three unseen trajectories.

    PYTHONPATH=. python benchmarks/evolution_seeds.py --arm anthropomorphic-3r \
        --seeds 0,1,2,3,4,5,6 --out docs/control-tracking/evolution_seeds

Seeds 1-6 chose the settings (input scales, hidden step, the mirrored rule); seed 0 is
the bench's reported seed and was never used to choose.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from rich.progress import Progress

from robomodel.bench.studies.tracking import (
    EVOLUTION,
    GAINS,
    N_UNSEEN,
    make_controller,
    run_episode,
)
from robomodel.control import PD
from robomodel.envs import TrackingEnv

BUDGET = 70  # the episodes


def one_seed(arm: str, name: str, seed: int, episodes: int) -> dict:
    env = TrackingEnv(arm, trajectory_seed=seed)
    kp, kd = GAINS[arm]

    def error(controller, family="train", index=0, learn=True) -> float:
        log = run_episode(env, controller, family=family, index=index, learn=learn, seed=seed)
        return float(log.episode.metrics["integrated_error"])

    pd = error(PD(kp, kd))
    evo = make_controller(name, env, arm, seed)
    curve = [error(evo) / pd for _ in range(episodes)]
    evo.use_best()
    unseen = [
        error(evo, "unseen", i, learn=False) / error(PD(kp, kd), "unseen", i)
        for i in range(N_UNSEEN)
    ]
    return {
        "arm": arm,
        "controller": name,
        "seed": seed,
        "episodes": episodes,
        "best_ratio": float(min(curve[:BUDGET])),
        "best_ratio_end": float(min(curve)),
        "first_half": next((k for k, r in enumerate(curve) if r <= 0.5), None),
        "accepted": int(sum(t.accepted for t in evo.trials[1:])),
        "unseen_ratio": float(np.mean(unseen)),
    }


def report(rows: list[dict], arm: str, seeds: str, episodes: int) -> str:
    long = episodes > BUDGET
    head = f"best at {BUDGET} | best at {episodes} |" if long else f"best at {BUDGET} |"
    lines = [
        f"# Neuro-evolution on {arm}, {episodes} episodes, seeds {seeds}",
        "",
        f"| controller | seed | {head} first <= 0.5 | trials kept | unseen ratio |",
        "|---|---|---|" + ("---|" if long else "") + "---|---|---|",
    ]
    for r in rows:
        first = "-" if r["first_half"] is None else r["first_half"]
        end = f" {r['best_ratio_end']:.3f} |" if long else ""
        lines.append(
            f"| {r['controller']} | {r['seed']} | {r['best_ratio']:.3f} |{end} {first} | "
            f"{r['accepted']} | {r['unseen_ratio']:.3f} |"
        )
    lines.append("")
    for name in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == name]
        best = np.array([r["best_ratio"] for r in mine])
        unseen = np.array([r["unseen_ratio"] for r in mine])
        line = (
            f"- {name}: best ratio at {BUDGET} mean {best.mean():.3f}, median "
            f"{np.median(best):.3f} (range {best.min():.3f}-{best.max():.3f}), at most 0.5 on "
            f"{int((best <= 0.5).sum())} of {len(mine)} seeds; unseen mean {unseen.mean():.3f}"
        )
        if long:
            end = np.array([r["best_ratio_end"] for r in mine])
            firsts = [r["first_half"] for r in mine]
            reached = sum(f is not None for f in firsts)
            line += (
                f"; at {episodes}: mean {end.mean():.3f}, at most 0.5 on {reached} of "
                f"{len(mine)}; half of the runs at or below 0.5 by episode "
                f"{_by_episode(firsts, 0.5, episodes)}, nine in ten by "
                f"{_by_episode(firsts, 0.9, episodes)}"
            )
        lines.append(line)
    return "\n".join(lines) + "\n"


def _by_episode(firsts: list[int | None], fraction: float, episodes: int) -> str:
    """The episode by which at least ``fraction`` of the runs were at or below 0.5."""
    ranked = sorted(episodes if f is None else f for f in firsts)
    k = ranked[int(np.ceil(fraction * len(ranked))) - 1]
    return f"after {episodes}" if k >= episodes else str(k)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arm", default="anthropomorphic-3r")
    parser.add_argument("--seeds", default="0,1,2,3,4,5,6")
    parser.add_argument("--episodes", type=int, default=BUDGET)
    parser.add_argument("--controllers", default=",".join(EVOLUTION))
    parser.add_argument("--jobs", type=int, default=1, help="seeds run in parallel processes")
    parser.add_argument("--out", type=Path, default=Path("out/evolution_seeds"))
    args = parser.parse_args()
    if args.episodes < BUDGET:
        parser.error(f"--episodes must be at least {BUDGET}")
    runs = [(n, int(s)) for n in args.controllers.split(",") for s in args.seeds.split(",")]
    with Progress() as progress, ProcessPoolExecutor(args.jobs) as pool:
        task = progress.add_task(f"{args.arm} (runs)", total=len(runs))
        futures = [pool.submit(one_seed, args.arm, n, s, args.episodes) for n, s in runs]
        for _ in as_completed(futures):
            progress.advance(task)
    rows = [future.result() for future in futures]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.arm}.json").write_text(json.dumps(rows, indent=1) + "\n")
    text = report(rows, args.arm, args.seeds, args.episodes)
    (args.out / f"{args.arm}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
