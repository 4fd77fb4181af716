"""Evaluation protocols of a forward-dynamics model on one test trajectory.

Each function takes a fitted model and returns plain numbers, so a benchmark
cell can turn them into records. The protocols of the PC-ESN++ study:

- :func:`one_step`: predict s_{t+1} from the true s_t (Tables II-III);
- :func:`rollout`: predict the whole trajectory from its first state,
  feeding predictions back (Tables IV-V);
- :func:`horizons`: free-running windows of H steps, error of the end
  effector's position through forward kinematics (Fig. 6);
- :func:`update_timing` and :func:`refit_timing`: seconds per model update
  against samples seen, online or by refitting (Fig. 7).
Convergence (Figs. 4-5) is one-step and rollout against the training size,
which the benchmark runs by refitting.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from robomodel.data import Trajectory
from robomodel.eval.metrics import nmse, position_error
from robomodel.models import ForwardDynamics, split_state

__all__ = ["horizons", "one_step", "refit_timing", "rollout", "update_timing"]


def _per_target(truth: np.ndarray, pred: np.ndarray, n: int) -> dict[str, np.ndarray]:
    t, p = split_state(truth, n), split_state(pred, n)
    return {key: nmse(t[key], p[key]) for key in ("position", "velocity")}


def one_step(model: ForwardDynamics, traj: Trajectory) -> dict[str, np.ndarray]:
    """Per-joint nMSE of one-step predictions: {"position": (n,), "velocity": (n,)}."""
    return _per_target(traj.state[1:], model.predict(traj), traj.n_joints)


def rollout(model: ForwardDynamics, traj: Trajectory) -> dict[str, np.ndarray]:
    """Per-joint nMSE of the free-running prediction of the whole trajectory."""
    return _per_target(traj.state[1:], model.rollout(traj), traj.n_joints)


def horizons(
    model: ForwardDynamics,
    traj: Trajectory,
    fk: Callable[[np.ndarray], np.ndarray],
    steps: Sequence[int],
    warmup: int = 100,
) -> dict[int, float]:
    """Mean end-effector position error (m) of free-running windows of each length.

    For horizon H the trajectory is cut into consecutive windows of H steps;
    each is predicted from the true state at its start (a sequence learner
    first sees ``warmup`` true samples), and the distance between the
    end-effector positions of the true and predicted joint states, through
    ``fk`` ((N, n) -> (N, 3)), is averaged over every predicted step.
    """
    n = traj.n_joints
    p_true = fk(traj.q)
    out = {}
    for H in steps:
        errors = []
        for start in range(0, traj.n_samples - 1 - H + 1, H):
            pred = model.rollout(traj, start=start, steps=H, warmup=warmup)
            if not np.all(np.isfinite(pred)):
                errors.append(np.full(H, np.inf))
                continue
            errors.append(position_error(p_true[start + 1 : start + 1 + H], fk(pred[:, :n])))
        out[int(H)] = float(np.mean(np.concatenate(errors))) if errors else float("nan")
    return out


def update_timing(
    update: Callable[[int], None], checkpoints: Sequence[int], window: int = 500
) -> dict[int, float]:
    """Seconds per call of ``update(i)`` on one core, around each number of samples seen.

    ``update(i)`` absorbs sample i. Between checkpoints the updates run
    untimed; at each checkpoint the next ``window`` updates are timed one by
    one and their median is reported, so the figure is the cost of one update
    after that many samples, not of the shared machine's occasional stall. BLAS
    is held to one thread: a control loop owns one core, and for matrices this
    small threads cost more than they give.
    """
    out: dict[int, float] = {}
    seen = 0
    with threadpool_limits(limits=1):
        for checkpoint in sorted(checkpoints):
            while seen < checkpoint:
                update(seen)
                seen += 1
            seconds = np.empty(window)
            for k in range(window):
                start = time.perf_counter()
                update(seen)
                seconds[k] = time.perf_counter() - start
                seen += 1
            out[int(checkpoint)] = float(np.median(seconds))
    return out


def refit_timing(fit: Callable[[int], object], sizes: Sequence[int]) -> dict[int, float]:
    """Seconds of ``fit(n)``, a refit on n samples, for each n, on one core."""
    out: dict[int, float] = {}
    with threadpool_limits(limits=1):
        for n in sizes:
            start = time.perf_counter()
            fit(n)
            out[int(n)] = time.perf_counter() - start
    return out
