"""The study's two-process online MPC: an optimiser loop and a 1 kHz control loop.

The **control process** runs a hard 1 kHz loop: each tick it reads the latest force plan from
shared memory, takes the force planned for the current 10 ms step, passes it through an
optional :class:`~robomodel.control.guard.CuttingGuard` (sawing range, descent speed, board
approach), adds restoring stiffness on the axes MPC does not control, clips every component to
the force limit, applies it to the plant for one 1 ms substep and, every 10 ticks, appends the
100 Hz sample (position at the end of the step, mean force over it) to a ring in shared
memory. Until the first plan exists (and whenever the plan runs out) a fallback force is
applied: the study lets a stiffness controller make the initial inward motion while the
optimiser warms up.

**Non-finite values: stop safely, flagged, never raise in the loop.** A NaN passes every
comparison of a clip and an infinite force would be clipped to a full push, so each tick checks
what it is about to apply: a NaN or infinite planned (or fallback, or guarded) force on the MPC
axes is replaced by no force on both, a NaN or infinite restoring force (a NaN position) by
none on its axis, and a tick with any non-finite input or force counts in
:attr:`RealtimeResult.n_faults`. The optimiser process, offline, raises a
:class:`~robomodel.errors.DataError` on a context with non-finite positions.

**Deadlines.** Tick i is released at t0 + i ms and its deadline is t0 + (i + 1) ms; a tick
whose work (plan read, force, plant substep, sample) ends after its deadline is a deadline
miss. The schedule never slips: after an overrun the next ticks start at once, and each is
still measured against its own deadline, so a stall of d ms costs about d misses.

**Real-time hardening** of the control process, as on a robot's Linux controller (each where
the system permits it; :class:`RealtimeResult` says which took effect):

- pinned to one CPU and the optimiser to another (``os.sched_setaffinity``), so that neither
  migrates nor competes with the other;
- ``SCHED_FIFO`` at priority 80: it preempts every normal task on its CPU;
- ``mlockall(MCL_CURRENT | MCL_FUTURE)`` (through ``ctypes``): no page fault in the loop;
- the garbage collector frozen (``gc.freeze``) and disabled before the loop;
- no array allocation in the loop: the plan is copied into preallocated buffers
  (``np.copyto``), forces and restoring terms are written in place or computed on Python
  floats (the plant, a simulator here and the robot's I/O there, is outside this rule);
- absolute-time waits: ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` to the next release
  minus a margin (``spin_s``), then a busy-wait to the release, so that neither the sleep's
  wake-up latency nor drift accumulates.

The **optimiser process** (the caller's) loops continuously: when a new 10-sample block has
arrived it re-warms the model's latent state on the last 0.7 s and shifts its solution by the
elapsed steps; then it runs AdaGrad iterations and publishes the plan after each one. Plans
carry the index of the 100 Hz step their first force is for, so that a late plan is applied
from the right entry. The plan is written under a sequence lock (odd while writing), so the
control loop never reads a half-written plan.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import math
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing import shared_memory
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from robomodel.errors import ConfigError

if TYPE_CHECKING:
    from robomodel.control.mpc import MPCOptimizer

__all__ = ["Plant", "RealtimeResult", "harden_process", "run_realtime"]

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
        Control ticks run and ticks whose work ended after their deadline (release + 1 ms).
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
    control_cpu, optimiser_cpu : int
        CPUs the two processes were pinned to (-1: not pinned).
    memory_locked : bool
        Whether ``mlockall(MCL_CURRENT | MCL_FUTURE)`` succeeded in the control process.
    n_long_ticks : int
        Ticks whose work alone took longer than the 1 ms period (the other misses are ticks
        that started late, after a stall of the process or an earlier overrun).
    tick_p50_s, tick_p999_s : float
        Median and 99.9th percentile of the work of one tick (s).
    max_wakeup_late_s : float
        Largest delay of a tick's start after its release (s): the wake-up latency plus any
        time the control process did not run.
    n_miss_episodes : int
        Runs of consecutive missed ticks: a stall of d ms shows as one episode of about d
        misses.
    n_faults : int
        Ticks with a NaN or infinite position or force, on which no force was applied on the
        bad axes (see the module); a non-zero count means the run is not to be trusted.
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
    control_cpu: int = -1
    optimiser_cpu: int = -1
    memory_locked: bool = False
    n_long_ticks: int = 0
    tick_p50_s: float = math.nan
    tick_p999_s: float = math.nan
    max_wakeup_late_s: float = math.nan
    n_miss_episodes: int = 0
    n_faults: int = 0

    @property
    def miss_rate(self) -> float:
        """Fraction of ticks that missed their deadline."""
        return self.n_misses / max(1, self.n_ticks)

    @property
    def optimiser_rate_hz(self) -> float:
        """AdaGrad iterations per second of the optimiser loop."""
        return self.optimiser_iterations / max(1e-12, self.optimiser_seconds)


_STATS = (
    "n_ticks", "n_misses", "max_tick", "max_late", "fifo", "cpu", "mlocked", "n_long",
    "p50", "p999", "max_wake", "episodes", "faults",
)  # fmt: skip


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
            "stats": (len(_STATS),),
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
            self.arrays["stats"][_STATS.index("cpu")] = -1.0

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def close(self) -> None:
        self.arrays.clear()
        self.shm.close()


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_CLOCK_MONOTONIC = 1  # Linux's clockid; time.perf_counter_ns reads the same clock
_TIMER_ABSTIME = 1
_MCL_CURRENT, _MCL_FUTURE = 1, 2


def _libc() -> Any:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        libc.clock_nanosleep.argtypes = [
            ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec), ctypes.c_void_p,
        ]  # fmt: skip
        libc.clock_nanosleep.restype = ctypes.c_int
        return libc
    except (OSError, AttributeError):  # not Linux: waits fall back to time.sleep
        return None


def harden_process(cpu: int | None, rt_priority: int, lock_memory: bool) -> dict[str, Any]:
    """Make the calling process a real-time one, as far as the system permits.

    Pins it to ``cpu`` (None: leave the affinity), switches it to SCHED_FIFO at
    ``rt_priority`` (0: leave the scheduler), locks its memory with
    ``mlockall(MCL_CURRENT | MCL_FUTURE)`` when ``lock_memory`` and freezes and disables the
    garbage collector. Returns what took effect: ``{"cpu": int (-1: not pinned), "fifo":
    bool, "mlocked": bool}``; ``gc.enable()`` undoes the last step.
    """
    got = {"cpu": -1, "fifo": False, "mlocked": False}
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {int(cpu)})
            got["cpu"] = int(cpu)
        except OSError:
            pass
    if rt_priority > 0 and hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(rt_priority)))
            got["fifo"] = True
        except (PermissionError, OSError):
            pass
    if lock_memory:
        libc = _libc()
        if libc is not None and hasattr(libc, "mlockall"):
            got["mlocked"] = libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0
    gc.collect()
    gc.freeze()  # what exists now is never scanned again
    gc.disable()  # a collection pause would cost deadlines; the loop allocates no arrays
    return got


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
    cpu: int | None,
    lock_memory: bool,
    spin_s: float,
    guard_factory: Callable[[], Any] | None,
) -> None:
    """The 1 kHz control process (runs in a child process)."""
    sh = _Shared(horizon, n_steps, name=shm_name)
    stats = sh["stats"]
    try:
        plant = plant_factory()
        guard = guard_factory() if guard_factory is not None else None
        pos = np.asarray(plant.substep(np.zeros(plant_axes(plant))), dtype=np.float64)
        n_axes = pos.shape[0]
        mx, mz = int(mpc_axes[0]), int(mpc_axes[1])
        others = [i for i in range(n_axes) if i not in mpc_axes]
        hold = [float(pos[i]) for i in others]
        prev = [float(pos[i]) for i in others]
        kp, kd = float(restoring[0]), float(restoring[1])
        # double-buffered plan: copy into the spare, verify the sequence, swap references
        plan_local, plan_spare = np.zeros((horizon, 2)), np.zeros((horizon, 2))
        plan_start = -1
        seen_seq = -1.0
        seq_arr, start_arr, plan_arr = sh["plan_seq"], sh["plan_start"], sh["plan"]
        pos_ring, force_ring, count = sh["pos"], sh["force"], sh["count"]
        stop = sh["flags"]
        force = np.zeros(n_axes)
        n_total = n_steps * _STEP_TICKS
        work = np.zeros(n_total)
        libc = _libc()
        ts = _Timespec()
        ts_ptr = ctypes.pointer(ts)
        clock = time.perf_counter_ns
        period_ns = 1_000_000
        spin_ns = int(spin_s * 1e9)
        got = harden_process(cpu, rt_priority, lock_memory)
        stats[_STATS.index("fifo")] = float(got["fifo"])
        stats[_STATS.index("cpu")] = float(got["cpu"])
        stats[_STATS.index("mlocked")] = float(got["mlocked"])
        if guard is not None:
            guard.reset(float(pos[mx]), float(pos[mz]))
        n_ticks = n_misses = n_long = episodes = n_faults = 0
        isfinite = math.isfinite
        missed_last = False
        max_tick = max_late = max_wake = 0
        sum_x = sum_z = 0.0
        t0 = clock() + period_ns  # the first release, after the set-up above
        for tick in range(n_total):
            if stop[0]:
                break
            release = t0 + tick * period_ns
            # absolute-time wait: sleep to the release minus the margin, then spin
            wake_at = release - spin_ns
            if libc is not None:
                while clock() < wake_at:
                    ts.tv_sec, ts.tv_nsec = divmod(wake_at, 1_000_000_000)
                    libc.clock_nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ts_ptr, None)
            else:
                remaining = wake_at - clock()
                if remaining > 0:
                    time.sleep(remaining * 1e-9)
            start = clock()
            while start < release:
                start = clock()
            step = tick // _STEP_TICKS
            # the latest complete plan (sequence lock: even and unchanged across the copy)
            s1 = seq_arr[0]
            if s1 != seen_seq and int(s1) % 2 == 0:
                np.copyto(plan_spare, plan_arr)
                c_start = int(start_arr[0])
                if seq_arr[0] == s1:
                    plan_local, plan_spare = plan_spare, plan_local
                    plan_start, seen_seq = c_start, s1
            j = step - plan_start
            if plan_start >= 0 and 0 <= j < horizon:
                fx, fz = plan_local.item(j, 0), plan_local.item(j, 1)
            else:
                fb = fallback(step, pos)
                fx, fz = float(fb[0]), float(fb[1])
            x_m, z_m = pos.item(mx), pos.item(mz)
            # NaN and inf survive a sum: one test per tick finds a bad input or force
            fault = not isfinite(fx + fz + x_m + z_m)
            if guard is not None:
                fx, fz = guard(fx, fz, x_m, z_m)
            if not isfinite(fx + fz):  # NaN would pass the clip, inf be clipped to a full push
                fx = fz = 0.0
                fault = True
            fx = force_limit if fx > force_limit else (-force_limit if fx < -force_limit else fx)
            fz = force_limit if fz > force_limit else (-force_limit if fz < -force_limit else fz)
            force[mx] = fx
            force[mz] = fz
            for n, i in enumerate(others):
                p_i = pos.item(i)
                f_i = kp * (hold[n] - p_i) - kd * (p_i - prev[n]) * 1e3
                if isfinite(f_i):
                    prev[n] = p_i
                    force[i] = min(force_limit, max(-force_limit, f_i))
                else:  # a NaN position: max(-limit, nan) would be a full push the wrong way
                    force[i] = 0.0
                    fault = True
            if fault:
                n_faults += 1
            pos = plant.substep(force)
            sum_x += fx
            sum_z += fz
            if tick % _STEP_TICKS == _STEP_TICKS - 1:
                pos_ring[step, 0] = pos[mx]
                pos_ring[step, 1] = pos[mz]
                force_ring[step, 0] = sum_x / _STEP_TICKS
                force_ring[step, 1] = sum_z / _STEP_TICKS
                sum_x = sum_z = 0.0
                count[0] = step + 1  # published after the sample is written
            end = clock()
            took = end - start
            work[tick] = took
            n_ticks += 1
            if took > max_tick:
                max_tick = took
            if start - release > max_wake:
                max_wake = start - release
            if took > period_ns:
                n_long += 1
            late = end - (release + period_ns)
            if late > 0:
                n_misses += 1
                if not missed_last:
                    episodes += 1
                if late > max_late:
                    max_late = late
            missed_last = late > 0
        gc.enable()
        done = work[:n_ticks]
        p50, p999 = (np.percentile(done, [50.0, 99.9]) * 1e-9) if n_ticks else (0.0, 0.0)
        for key, value in (("n_ticks", n_ticks), ("n_misses", n_misses),
                           ("max_tick", max_tick * 1e-9), ("max_late", max_late * 1e-9),
                           ("n_long", n_long), ("p50", p50), ("p999", p999),
                           ("max_wake", max_wake * 1e-9), ("episodes", episodes),
                           ("faults", n_faults)):  # fmt: skip
            stats[_STATS.index(key)] = value
    finally:
        sh["flags"][1] = 1.0
        sh.close()


def plant_axes(plant: Plant) -> int:
    """Number of axes of a plant (its ``n_axes`` attribute, else 2)."""
    return int(getattr(plant, "n_axes", 2))


def _pick_cpus(cpus: tuple[int, int] | None) -> tuple[int | None, int | None]:
    if cpus is not None:
        return int(cpus[0]), int(cpus[1])
    if not hasattr(os, "sched_getaffinity"):
        return None, None
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) < 2:
        return None, None
    return allowed[-1], allowed[-2]  # control on the last CPU, the optimiser beside it


def run_realtime(
    optimizer: MPCOptimizer,
    plant_factory: Callable[[], Plant],
    duration_s: float,
    fallback: Callable[[int, np.ndarray], np.ndarray],
    *,
    past_steps: int = 70,
    mpc_axes: tuple[int, int] = (0, 1),
    restoring: tuple[float, float] = (2000.0, 40.0),
    start_method: str = "fork",
    rt_priority: int = 80,
    pin: bool = True,
    cpus: tuple[int, int] | None = None,
    lock_memory: bool = True,
    spin_s: float = 2e-4,
    guard_factory: Callable[[], Any] | None = None,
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
    rt_priority : int, default=80
        SCHED_FIFO priority of the control process (Linux, where permitted; 0: the normal
        scheduler). A robot's 1 kHz loop runs under a real-time scheduler; on a machine
        shared with other work, without one, its deadlines depend on the other work.
    pin : bool, default=True
        Pin the control process and this (optimiser) process to two different CPUs.
    cpus : (int, int) or None, default=None
        (control CPU, optimiser CPU); None: the last two CPUs this process may run on
        (no pinning when it may run on only one).
    lock_memory : bool, default=True
        ``mlockall(MCL_CURRENT | MCL_FUTURE)`` in the control process (it then holds its own
        copy of every page it inherited: about the parent's resident size).
    spin_s : float, default=2e-4
        Margin (s) before each release at which the loop stops sleeping and busy-waits.
    guard_factory : callable or None, default=None
        Builds a :class:`~robomodel.control.guard.CuttingGuard` (or any callable
        ``(fx, fz, x, z) -> (fx, fz)`` with ``reset(x, z)``) in the control process; it filters
        every force on the MPC axes, the fallback's included.
    """
    if not duration_s > 0:
        raise ConfigError(f"duration_s must be > 0; got {duration_s!r}")
    if not 0.0 <= spin_s < 1e-3:
        raise ConfigError(f"spin_s must be in [0, 1 ms); got {spin_s!r}")
    horizon = int(optimizer.horizon)
    B = int(optimizer.rollout.B)
    n_steps = round(duration_s * 100)
    if n_steps <= past_steps:
        raise ConfigError(f"duration_s must exceed the context ({past_steps / 100:.2f} s)")
    control_cpu, optimiser_cpu = _pick_cpus(cpus) if pin else (None, None)
    sh = _Shared(horizon, n_steps)
    ctx = mp.get_context(start_method)
    proc = ctx.Process(
        target=_control_loop,
        args=(
            sh.shm.name, horizon, n_steps, plant_factory, tuple(mpc_axes), fallback,
            tuple(restoring), float(optimizer.cost.force_limit), int(rt_priority),
            control_cpu, bool(lock_memory), float(spin_s), guard_factory,
        ),
        daemon=True,
    )  # fmt: skip
    iterations = 0
    first_plan = -1
    last_context = -1
    seq = 0.0
    old_affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    pinned_here = -1
    try:
        proc.start()
        if optimiser_cpu is not None:
            try:
                os.sched_setaffinity(0, {optimiser_cpu})
                pinned_here = optimiser_cpu
            except OSError:
                pass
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
        st = dict(zip(_STATS, sh["stats"].tolist(), strict=True))
        return RealtimeResult(
            positions=sh["pos"][:count].copy(),
            forces=sh["force"][:count].copy(),
            n_ticks=int(st["n_ticks"]),
            n_misses=int(st["n_misses"]),
            max_tick_s=float(st["max_tick"]),
            max_late_s=float(st["max_late"]),
            optimiser_iterations=iterations,
            optimiser_seconds=t_opt,
            first_plan_step=first_plan,
            realtime_priority=bool(st["fifo"]),
            control_cpu=int(st["cpu"]),
            optimiser_cpu=pinned_here,
            memory_locked=bool(st["mlocked"]),
            n_long_ticks=int(st["n_long"]),
            tick_p50_s=float(st["p50"]),
            tick_p999_s=float(st["p999"]),
            max_wakeup_late_s=float(st["max_wake"]),
            n_miss_episodes=int(st["episodes"]),
            n_faults=int(st["faults"]),
        )
    finally:
        sh["flags"][0] = 1.0
        if old_affinity is not None and pinned_here >= 0:
            os.sched_setaffinity(0, old_affinity)
        if proc.is_alive():
            proc.join(timeout=2.0)
        if proc.is_alive():
            proc.terminate()
        sh.close()
        sh.shm.unlink()
