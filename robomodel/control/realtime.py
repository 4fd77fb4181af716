"""The study's two-process online MPC: an optimiser loop and a 1 kHz control loop.

The **control process** runs a hard 1 kHz loop: each tick it reads the latest force plan from
shared memory, takes the force planned for the current 10 ms step, adds restoring stiffness on
the axes MPC does not control, clips every component to the force limit, applies it to the
plant for one 1 ms substep and, every 10 ticks, appends the 100 Hz sample (position at the
end of the step, mean force over it) to a ring in shared memory. Until the first plan exists
(and whenever the plan runs out) a fallback force is applied: the study lets a stiffness
controller make the initial inward motion while the optimiser warms up. A tick whose work
ends after its deadline counts as a deadline miss; the schedule does not slip (tick i's
deadline is t0 + (i + 1) ms).

The **optimiser process** (the caller's) loops continuously: when a new 10-sample block has
arrived it re-warms the model's latent state on the last 0.7 s and shifts its solution by the
elapsed steps; then it runs AdaGrad iterations and publishes the plan after each one. Plans
carry the index of the 100 Hz step their first force is for, so that a late plan is applied
from the right entry. The plan is written under a sequence lock (odd while writing), so the
control loop never reads a half-written plan.
"""

from __future__ import annotations

import gc
import math
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing import shared_memory
from typing import Any, Protocol

import numpy as np

from robomodel.errors import ConfigError

__all__ = ["Plant", "RealtimeResult", "run_realtime"]

_STEP_TICKS = 10  # 1 kHz ticks per 100 Hz sample


class Plant(Protocol):
    """What the control process drives: one 1 ms ``substep(force) -> position`` per tick.

    ``force`` and the returned position have one entry per axis of the plant.
    """

    def substep(self, force: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class RealtimeResult:
    """What an online run recorded.

    Attributes
    ----------
    positions, forces : ndarray of shape (n, 2)
        The 100 Hz samples of the MPC axes: position at the end of each 10 ms step and the
        mean force applied over it (after limits).
    n_ticks, n_misses : int
        Control ticks run and ticks whose work ended after their deadline.
    max_tick_s : float
        Longest work of one tick (s), plan read, force and plant substep included.
    max_late_s : float
        Largest overrun of a deadline (s); 0 when none was missed.
    optimiser_iterations : int
        AdaGrad iterations the optimiser ran.
    optimiser_seconds : float
        Wall time of the optimiser loop (s).
    first_plan_step : int
        100 Hz step from which MPC forces were applied (-1: never).
    realtime_priority : bool
        Whether the control process ran under SCHED_FIFO (see ``run_realtime``).
    """

    positions: np.ndarray
    forces: np.ndarray
    n_ticks: int
    n_misses: int
    max_tick_s: float
    max_late_s: float
    optimiser_iterations: int
    optimiser_seconds: float
    first_plan_step: int
    realtime_priority: bool

    @property
    def miss_rate(self) -> float:
        """Fraction of ticks that missed their deadline."""
        return self.n_misses / max(1, self.n_ticks)

    @property
    def optimiser_rate_hz(self) -> float:
        """AdaGrad iterations per second of the optimiser loop."""
        return self.optimiser_iterations / max(1e-12, self.optimiser_seconds)


class _Shared:
    """Named float64 arrays laid out in one shared-memory block."""

    def __init__(self, horizon: int, n_steps: int, name: str | None = None) -> None:
        self.layout = {
            "plan_seq": (1,),
            "plan_start": (1,),
            "plan": (horizon, 2),
            "pos": (n_steps, 2),
            "force": (n_steps, 2),
            "count": (1,),
            "stats": (5,),  # n_ticks, n_misses, max_tick_s, max_late_s, real-time priority
            "flags": (2,),  # stop, done
        }
        size = 8 * sum(math.prod(s) for s in self.layout.values())
        if name is None:
            self.shm = shared_memory.SharedMemory(create=True, size=size)
        else:
            self.shm = shared_memory.SharedMemory(name=name)
        self.arrays: dict[str, np.ndarray] = {}
        offset = 0
        for key, shape in self.layout.items():
            n = math.prod(shape)
            self.arrays[key] = np.ndarray(
                shape, dtype=np.float64, buffer=self.shm.buf, offset=offset
            )
            offset += 8 * n
        if name is None:
            for a in self.arrays.values():
                a[...] = 0.0
            self.arrays["plan_start"][0] = -1.0

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def close(self) -> None:
        self.arrays.clear()
        self.shm.close()


def _control_loop(
    shm_name: str,
    horizon: int,
    n_steps: int,
    plant_factory: Callable[[], Plant],
    mpc_axes: tuple[int, int],
    fallback: Callable[[int, np.ndarray], np.ndarray],
    restoring: tuple[float, float],
    force_limit: float,
    rt_priority: int,
) -> None:
    """The 1 kHz control process (runs in a child process)."""
    sh = _Shared(horizon, n_steps, name=shm_name)
    got_rt = 0.0
    if rt_priority > 0 and hasattr(os, "sched_setscheduler"):
        try:  # a robot's control loop runs under a real-time scheduler; use one if permitted
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            got_rt = 1.0
        except (PermissionError, OSError):
            pass
    try:
        plant = plant_factory()
        pos = np.asarray(plant.substep(np.zeros(plant_axes(plant))), dtype=np.float64)
        n_axes = pos.shape[0]
        mpc = np.array(mpc_axes)
        others = np.array([i for i in range(n_axes) if i not in mpc_axes], dtype=np.intp)
        hold = pos[others].copy()
        prev = pos.copy()
        kp, kd = restoring
        plan_local = np.zeros((horizon, 2))
        plan_start = -1
        seen_seq = -1.0
        seq_arr, start_arr, plan_arr = sh["plan_seq"], sh["plan_start"], sh["plan"]
        pos_ring, force_ring, count = sh["pos"], sh["force"], sh["count"]
        stop = sh["flags"]
        force = np.zeros(n_axes)
        force_sum = np.zeros(2)
        n_ticks = n_misses = 0
        max_tick = max_late = 0.0
        period = 1e-3
        gc.disable()  # a collection pause would cost a deadline; the loop allocates little
        t0 = time.perf_counter()
        for tick in range(n_steps * _STEP_TICKS):
            if stop[0]:
                break
            start = time.perf_counter()
            step = tick // _STEP_TICKS
            # the latest complete plan (sequence lock: even and unchanged across the copy)
            s1 = seq_arr[0]
            if s1 != seen_seq and int(s1) % 2 == 0:
                candidate = plan_arr.copy()
                c_start = int(start_arr[0])
                if seq_arr[0] == s1:
                    plan_local, plan_start, seen_seq = candidate, c_start, s1
            j = step - plan_start
            f_mpc = plan_local[j] if plan_start >= 0 and 0 <= j < horizon else fallback(step, pos)
            force[mpc] = f_mpc
            if len(others):
                force[others] = (
                    kp * (hold - pos[others]) - kd * (pos[others] - prev[others]) / period
                )
            np.clip(force, -force_limit, force_limit, out=force)
            prev = pos
            pos = np.asarray(plant.substep(force), dtype=np.float64)
            force_sum += force[mpc]
            if tick % _STEP_TICKS == _STEP_TICKS - 1:
                pos_ring[step] = pos[mpc]
                force_ring[step] = force_sum / _STEP_TICKS
                force_sum[:] = 0.0
                count[0] = step + 1  # published after the sample is written
            end = time.perf_counter()
            deadline = t0 + (tick + 1) * period
            n_ticks += 1
            max_tick = max(max_tick, end - start)
            if end > deadline:
                n_misses += 1
                max_late = max(max_late, end - deadline)
            else:
                remaining = deadline - time.perf_counter()
                if remaining > 3e-4:
                    time.sleep(remaining - 2.5e-4)
                while time.perf_counter() < deadline:
                    pass
        gc.enable()
        sh["stats"][:] = (n_ticks, n_misses, max_tick, max_late, got_rt)
    finally:
        sh["flags"][1] = 1.0
        sh.close()


def plant_axes(plant: Any) -> int:
    """Number of axes of a plant (its ``n_axes`` attribute, else 2)."""
    return int(getattr(plant, "n_axes", 2))


def run_realtime(
    optimizer: Any,
    plant_factory: Callable[[], Plant],
    duration_s: float,
    fallback: Callable[[int, np.ndarray], np.ndarray],
    *,
    past_steps: int = 70,
    mpc_axes: tuple[int, int] = (0, 1),
    restoring: tuple[float, float] = (2000.0, 40.0),
    start_method: str = "fork",
    rt_priority: int = 50,
) -> RealtimeResult:
    """Run the optimiser here and the 1 kHz control loop in a child process.

    Parameters
    ----------
    optimizer : robomodel.control.mpc.MPCOptimizer
        The optimiser (its cost's force limit is the limit the control loop enforces).
    plant_factory : callable
        Builds the plant inside the control process (a simulator here, a robot there).
    duration_s : float
        Length of the run (s).
    fallback : callable (step, position) -> (2,) force
        Force on the MPC axes before the first plan (the stiffness controller's inward
        motion) and whenever a plan runs out.
    past_steps : int, default=70
        100 Hz samples the model's context holds (0.7 s); MPC starts once they exist.
    mpc_axes : (int, int), default=(0, 1)
        The plant axes of (X, Z).
    restoring : (float, float), default=(2000, 40)
        Stiffness (N/m) and damping (N s/m) holding the other axes where they started.
    start_method : str, default="fork"
        Multiprocessing start method for the control process.
    rt_priority : int, default=50
        SCHED_FIFO priority of the control process (Linux, where permitted; 0: the normal
        scheduler). A robot's 1 kHz loop runs under a real-time scheduler; on a machine
        shared with other work, without one, its deadlines depend on the other work.
    """
    if not duration_s > 0:
        raise ConfigError(f"duration_s must be > 0; got {duration_s!r}")
    horizon = int(optimizer.horizon)
    B = int(optimizer.rollout.B)
    n_steps = round(duration_s * 100)
    if n_steps <= past_steps:
        raise ConfigError(f"duration_s must exceed the context ({past_steps / 100:.2f} s)")
    sh = _Shared(horizon, n_steps)
    ctx = mp.get_context(start_method)
    proc = ctx.Process(
        target=_control_loop,
        args=(
            sh.shm.name, horizon, n_steps, plant_factory, tuple(mpc_axes), fallback,
            tuple(restoring), float(optimizer.cost.force_limit), int(rt_priority),
        ),
        daemon=True,
    )  # fmt: skip
    iterations = 0
    first_plan = -1
    last_context = -1
    seq = 0.0
    try:
        proc.start()
        t_start = time.perf_counter()
        while not sh["flags"][1]:
            count = int(sh["count"][0])
            if count < past_steps:
                time.sleep(1e-4)
                continue
            block_end = count - count % B
            if block_end != last_context:
                # a new block: warm the latent on the last 0.7 s, shift the plan to start
                # at the step after the newest sample
                elapsed = 0 if last_context < 0 else block_end - last_context
                optimizer.new_context(
                    sh["pos"][block_end - past_steps : block_end].copy(),
                    sh["force"][block_end - past_steps : block_end].copy(),
                    elapsed=elapsed,
                )
                last_context = block_end
            optimizer.step(1)
            iterations += 1
            seq += 1.0
            sh["plan_seq"][0] = seq  # odd: writing
            sh["plan"][:] = optimizer.U
            sh["plan_start"][0] = float(last_context)
            seq += 1.0
            sh["plan_seq"][0] = seq
            if first_plan < 0:
                first_plan = last_context
        t_opt = time.perf_counter() - t_start
        proc.join(timeout=5.0)
        count = int(sh["count"][0])
        stats = sh["stats"].copy()
        return RealtimeResult(
            positions=sh["pos"][:count].copy(),
            forces=sh["force"][:count].copy(),
            n_ticks=int(stats[0]),
            n_misses=int(stats[1]),
            max_tick_s=float(stats[2]),
            max_late_s=float(stats[3]),
            optimiser_iterations=iterations,
            optimiser_seconds=t_opt,
            first_plan_step=first_plan,
            realtime_priority=bool(stats[4]),
        )
    finally:
        sh["flags"][0] = 1.0
        if proc.is_alive():
            proc.join(timeout=2.0)
        if proc.is_alive():
            proc.terminate()
        sh.close()
        sh.shm.unlink()
