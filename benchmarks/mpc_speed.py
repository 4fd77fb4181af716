"""DeepMPC's online optimiser: iterations per second and the 1 kHz loop's deadline misses.

    python benchmarks/mpc_speed.py [--model deepmpc.npz] [--iterations 5000] [--realtime-s 10]
        [--cutting potato] [--no-guard] [--no-pin] [--no-mlock] [--rt-priority 80]
        [--spin-us 200] [--cpus 1,0] [--probe-s 10] [--json out.json]

1. Optimiser speed: projected AdaGrad iterations (model forward, cost, gradient through the
   model, step) with a 1 s (100-step) horizon, in one process with one BLAS and one torch
   thread. Prints iterations per wall-second and per CPU-second of the process: on a shared
   machine the second is what one core gives.
2. The two-process run (``robomodel.control.realtime``): the optimiser here, the 1 kHz control
   loop in a child process, for ``--realtime-s`` seconds; prints deadline misses (a tick
   whose work ends after release + 1 ms), the tick-time percentiles, the worst wake-up delay,
   which hardening took effect (CPU pinning, SCHED_FIFO, mlockall), the load average before
   the run and the CPU time the hypervisor stole from this machine during it (from
   ``/proc/stat``; on a virtual machine a stolen vCPU stalls every process on it).
   ``--probe-s`` first runs an empty SCHED_FIFO loop on the control CPU and counts its gaps:
   the stalls of the machine itself, which no control loop on it can avoid.

Without ``--model`` it fits a full-size DeepMPC (N_lh = 50, N_l = 50, N_oh = 100) for a few
iterations on a synthetic damped mass: speed depends on the sizes, not on the weights. With
``--cutting`` the realtime run drives the cutting simulator (``robomodel.envs.cutting``)
through the bench's guard (``robomodel.control.guard``; ``--no-guard`` leaves it out).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from robomodel import load
from robomodel.control.mpc import CuttingCost, MPCOptimizer
from robomodel.control.realtime import run_realtime
from robomodel.learners.neural.deepmpc import DeepMPC


class _Mass:
    n_axes = 3

    def __init__(self) -> None:
        self.p, self.v = np.zeros(3), np.zeros(3)

    def substep(self, force: np.ndarray) -> np.ndarray:
        self.v = self.v + (force - 20.0 * self.v - 30.0 * self.p) * 1e-3
        self.p = self.p + self.v * 1e-3
        return self.p.copy()


def _synthetic(n: int = 20, T: int = 240) -> tuple[list[np.ndarray], list[np.ndarray]]:
    rng = np.random.default_rng(0)
    X, U = [], []
    for _ in range(n):
        u = rng.normal(0.0, 3.0, (T, 2)).cumsum(axis=0) * 0.1
        p, v, x = np.zeros(2), np.zeros(2), np.zeros((T, 2))
        for i in range(T):
            for _ in range(10):
                v = v + (u[i] - 20.0 * v - 30.0 * p) * 1e-3
                p = p + v * 1e-3
            x[i] = p
        X.append(x)
        U.append(u)
    return X, U


def _cpu_times(cpu: int | None = None) -> list[float]:
    """(user, nice, system, idle, iowait, irq, softirq, steal) seconds of the machine, or of
    one CPU."""
    name = "cpu" if cpu is None else f"cpu{cpu}"
    try:
        with open("/proc/stat") as fh:
            for line in fh:
                parts = line.split()
                if parts and parts[0] == name:
                    tick = os.sysconf("SC_CLK_TCK")
                    return [int(f) / tick for f in parts[1:9]]
    except OSError:
        pass
    return [float("nan")] * 8


def _probe(cpu: int, seconds: float, priority: int) -> dict[str, float]:
    """The machine's own stalls: a do-nothing SCHED_FIFO loop pinned to ``cpu`` reads the clock
    for ``seconds`` (with a 0.4 ms sleep every 0.6 ms, under the real-time throttle) and counts
    the gaps above 0.3 ms between two readings; no loop on this machine can do better."""
    import multiprocessing as mp

    def child(conn) -> None:
        from robomodel.control.realtime import harden_process

        harden_process(cpu, priority, lock_memory=True)
        clock = time.perf_counter_ns
        gaps = []
        last = clock()
        end = last + int(seconds * 1e9)
        nxt = last + 600_000
        while last < end:
            now = clock()
            if now - last > 300_000:
                gaps.append(now - last)
            last = now
            if now >= nxt:
                time.sleep(4e-4)
                last = clock()
                nxt = last + 600_000
        conn.send(gaps)

    parent, kid = mp.get_context("fork").Pipe()
    p = mp.get_context("fork").Process(target=child, args=(kid,))
    p.start()
    gaps = sorted(parent.recv())
    p.join()
    return {"probe_s": seconds, "gaps_over_0_3ms": len(gaps), "gaps_total_ms": sum(gaps) / 1e6,
            "largest_gap_ms": (gaps[-1] / 1e6) if gaps else 0.0}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="a saved DeepMPC (.npz)")
    parser.add_argument("--iterations", type=int, default=5000)
    parser.add_argument("--realtime-s", type=float, default=10.0)
    parser.add_argument("--cutting", default=None, help="material class for the realtime run")
    parser.add_argument("--json", default=None, help="write the figures to this file")
    parser.add_argument("--no-guard", action="store_true", help="cutting run without the guard")
    parser.add_argument("--no-pin", action="store_true", help="do not pin the two processes")
    parser.add_argument("--no-mlock", action="store_true", help="no mlockall in the loop")
    parser.add_argument("--rt-priority", type=int, default=80, help="SCHED_FIFO priority (0: off)")
    parser.add_argument("--spin-us", type=float, default=200.0, help="busy-wait margin (us)")
    parser.add_argument("--probe-s", type=float, default=0.0,
                        help="first probe the machine's stalls for this long (s)")  # fmt: skip
    parser.add_argument("--cpus", default=None,
                        help="CONTROL,OPTIMISER CPUs (default: the last two CPUs)")  # fmt: skip
    args = parser.parse_args()
    torch.set_num_threads(1)
    threadpool_limits(1)
    if args.model:
        model = load(args.model)
    else:
        model = DeepMPC(pretrain_iter=3, one_block_iter=3, recurrent_iter=3, max_windows=200)
        model.fit(*_synthetic())
    X, U = _synthetic(1)
    opt = MPCOptimizer(model, CuttingCost(), horizon=100)
    opt.new_context(X[0][:70], U[0][:70], elapsed=0)
    opt.step(200)  # warm caches
    wall, cpu = time.perf_counter(), time.process_time()
    opt.step(args.iterations)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    out = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "horizon_steps": 100,
        "sizes": [model.n_latent_hidden, model.n_latent, model.n_output_hidden],
        "iterations": args.iterations,
        "iterations_per_wall_s": args.iterations / wall,
        "iterations_per_cpu_s": args.iterations / cpu,
    }
    print(f"optimiser: {out['iterations_per_wall_s']:.0f} it/s wall, "
          f"{out['iterations_per_cpu_s']:.0f} it/s per CPU-second (100-step horizon)")  # fmt: skip

    if args.probe_s > 0:
        ctl_cpu = int(args.cpus.split(",")[0]) if args.cpus else max(os.sched_getaffinity(0))
        out["probe"] = _probe(ctl_cpu, args.probe_s, args.rt_priority)
        pr = out["probe"]
        print(f"machine probe ({args.probe_s:g} s, empty SCHED_FIFO loop on CPU {ctl_cpu}): "
              f"{pr['gaps_over_0_3ms']} gaps over 0.3 ms, {pr['gaps_total_ms']:.1f} ms in all, "
              f"largest {pr['largest_gap_ms']:.2f} ms")  # fmt: skip
    guard_factory = None
    if args.cutting:
        from robomodel.envs.cutting import CuttingEnv

        def factory() -> object:
            env = CuttingEnv(material=args.cutting)
            env.reset(seed=0)
            return env

        axes = (0, 1)
        if not args.no_guard:
            from robomodel.bench.studies.cutting_control import DEEPMPC_GUARD
            from robomodel.control.guard import CuttingGuard

            def guard_factory() -> CuttingGuard:  # the item of seed 0, as the plant's
                env = CuttingEnv(material=args.cutting)
                env.reset(seed=0)
                return CuttingGuard(DEEPMPC_GUARD, 0.0, -env.physics.items["thickness"][0])
    else:
        factory, axes = _Mass, (0, 2)
    opt = MPCOptimizer(model, CuttingCost(), horizon=100)
    loadavg = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    cpu0 = _cpu_times()
    per0 = [_cpu_times(c) for c in range(os.cpu_count() or 1)]
    res = run_realtime(
        opt, factory, args.realtime_s, lambda step, pos: np.array([0.0, -2.0]), mpc_axes=axes,
        rt_priority=args.rt_priority, pin=not args.no_pin, lock_memory=not args.no_mlock,
        spin_s=args.spin_us * 1e-6, guard_factory=guard_factory,
        cpus=tuple(int(c) for c in args.cpus.split(",")) if args.cpus else None,
    )  # fmt: skip
    cpu1 = _cpu_times()
    per1 = [_cpu_times(c) for c in range(os.cpu_count() or 1)]
    steal = cpu1[7] - cpu0[7]
    steal_ctl = (
        per1[res.control_cpu][7] - per0[res.control_cpu][7]
        if 0 <= res.control_cpu < len(per0)
        else float("nan")
    )
    busy = sum(cpu1[i] - cpu0[i] for i in (0, 1, 2, 5, 6))
    out.update(
        load_average_before=list(loadavg),
        steal_s=steal,
        steal_control_cpu_s=None if steal_ctl != steal_ctl else steal_ctl,  # NaN: not pinned
        machine_busy_cpu_s=busy,
        guard=bool(guard_factory),
        control_cpu=res.control_cpu,
        optimiser_cpu=res.optimiser_cpu,
        memory_locked=res.memory_locked,
        long_ticks=res.n_long_ticks,
        tick_p50_us=1e6 * res.tick_p50_s,
        tick_p999_us=1e6 * res.tick_p999_s,
        max_wakeup_late_ms=1e3 * res.max_wakeup_late_s,
        miss_episodes=res.n_miss_episodes,
        realtime_s=args.realtime_s,
        ticks=res.n_ticks,
        deadline_misses=res.n_misses,
        miss_rate=res.miss_rate,
        max_tick_ms=1e3 * res.max_tick_s,
        max_late_ms=1e3 * res.max_late_s,
        realtime_priority=res.realtime_priority,
        online_iterations_per_s=res.optimiser_rate_hz,
    )
    print(f"control loop: {res.n_misses} of {res.n_ticks} deadlines missed "
          f"({100 * res.miss_rate:.3f} %), longest tick {1e3 * res.max_tick_s:.3f} ms, "
          f"worst overrun {1e3 * res.max_late_s:.3f} ms; optimiser online "
          f"{res.optimiser_rate_hz:.0f} it/s; SCHED_FIFO: {res.realtime_priority}")  # fmt: skip
    print(f"  miss episodes (runs of consecutive misses): {res.n_miss_episodes}; "
          f"ticks longer than 1 ms: {res.n_long_ticks}; tick work median "
          f"{1e6 * res.tick_p50_s:.0f} us, 99.9 % {1e6 * res.tick_p999_s:.0f} us; worst start "
          f"after release {1e3 * res.max_wakeup_late_s:.3f} ms; CPUs control/optimiser "
          f"{res.control_cpu}/{res.optimiser_cpu}; mlockall: {res.memory_locked}; guard: "
          f"{bool(guard_factory)}")  # fmt: skip
    la = " ".join(f"{v:.2f}" for v in loadavg)
    print(f"  load average before the run {la}; CPU time stolen by the hypervisor during it "
          f"{steal:.2f} s ({steal_ctl:.2f} s of the control CPU); machine busy "
          f"{busy:.1f} CPU-s")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
