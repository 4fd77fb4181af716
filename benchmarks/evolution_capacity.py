"""Is it the network or the search? What evolution's network reaches when it is taught.

Neuro-evolution (Algorithm 1) halves PD's error on anthropomorphic-3r in about one run of
two. This asks whether its tanh network (the same sizes, input scales, torque scale and
random hidden initialisation) could do better at all: it is trained by imitation, with
Adam on the squared error, to output tau_ct - tau_PD, the torque the true-model computed
torque (the bench's ``ct-true``, an oracle) adds to PD on train trajectory 0. Imitation
alone visits only the oracle's states, so it is iterated as DAgger (Ross et al. 2011):
each round runs the network, labels the states it visited with the oracle, adds them to
the data and refits. The ratio to PD after each round is printed beside the oracle's.

    PYTHONPATH=. python benchmarks/evolution_capacity.py --arm anthropomorphic-3r \
        --seeds 0,1,2,8 --out docs/control-tracking/evolution_capacity

A ratio well below evolution's says the network can represent a much better controller,
and the limit is the search (70 episodes of a (1+1) search in 167 dimensions).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from rich.progress import Progress

from robomodel.bench.studies.tracking import (
    GAINS,
    TrueComputedTorque,
    make_controller,
    run_episode,
)
from robomodel.control import PD
from robomodel.control.evolution import NeuroEvolution
from robomodel.envs import TrackingEnv


class _Labelled:
    """Runs ``actor`` and records the network's input and the oracle's residual label."""

    def __init__(self, actor, net: NeuroEvolution, oracle, pd: PD) -> None:
        self.actor, self.net, self.oracle, self.pd = actor, net, oracle, pd
        self.inputs: list[np.ndarray] = []
        self.labels: list[np.ndarray] = []

    def reset(self) -> None:
        """Nothing to reset: the recorded rows accumulate."""

    def __call__(self, t, state, reference):
        residual = self.oracle(t, state, reference) - self.pd(t, state, reference)
        self.inputs.append(self.net.network_input(state, reference))
        self.labels.append(residual / self.net.torque_scale)
        return self.actor(t, state, reference)


def _fit(net: NeuroEvolution, X: np.ndarray, Y: np.ndarray, steps: int = 4000) -> float:
    """Adam on the mean squared error from the network's current weights; relative residual."""
    network = net.network
    p = network.params.copy()
    m, v = np.zeros_like(p), np.zeros_like(p)
    for k in range(1, steps + 1):
        network.params = p
        g = network.gradient(X, 2.0 * (network.forward(X) - Y) / len(X))
        m, v = 0.9 * m + 0.1 * g, 0.999 * v + 0.001 * g * g
        p = p - 1e-2 * (m / (1 - 0.9**k)) / (np.sqrt(v / (1 - 0.999**k)) + 1e-8)
    network.params = p
    net.best = p.copy()
    return float(np.mean((network.forward(X) - Y) ** 2) / np.mean(Y**2))


def one_seed(arm: str, seed: int, rounds: int, tick) -> dict:
    env = TrackingEnv(arm, trajectory_seed=seed)
    kp, kd = GAINS[arm]

    def error(controller) -> float:
        log = run_episode(env, controller, learn=False, seed=seed)
        return float(log.episode.metrics["integrated_error"])

    pd_error = error(PD(kp, kd))
    oracle = TrueComputedTorque(env)
    net = make_controller("evolution", env, arm, seed)
    net.learning = False
    teacher = _Labelled(oracle, net, oracle, PD(kp, kd))
    oracle_ratio = error(teacher) / pd_error
    ratios, residuals = [], []
    for _ in range(rounds):
        residuals.append(_fit(net, np.array(teacher.inputs), np.array(teacher.labels)))
        student = _Labelled(net, net, oracle, PD(kp, kd))
        ratios.append(error(student) / pd_error)
        teacher.inputs += student.inputs
        teacher.labels += student.labels
        tick()
    return {
        "arm": arm,
        "seed": seed,
        "oracle_ratio": oracle_ratio,
        "imitation_ratio": ratios,
        "fit_residual": residuals,
        "best_ratio": float(min(ratios)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arm", default="anthropomorphic-3r")
    parser.add_argument("--seeds", default="0,1,2,8")
    parser.add_argument("--rounds", type=int, default=4, help="DAgger rounds (default 4)")
    parser.add_argument("--out", type=Path, default=Path("out/evolution_capacity"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    with Progress() as progress:
        task = progress.add_task(args.arm, total=len(seeds) * args.rounds)
        for seed in seeds:
            rows.append(one_seed(args.arm, seed, args.rounds, lambda: progress.advance(task)))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.arm}.json").write_text(json.dumps(rows, indent=1) + "\n")
    lines = [
        f"# Evolution's network taught by DAgger on {args.arm}, train trajectory 0",
        "",
        "| seed | ct-true / PD | network after each round / PD | best |",
        "|---|---|---|---|",
    ]
    for r in rows:
        path = ", ".join(f"{x:.3f}" for x in r["imitation_ratio"])
        lines.append(f"| {r['seed']} | {r['oracle_ratio']:.3f} | {path} | {r['best_ratio']:.3f} |")
    (args.out / f"{args.arm}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
