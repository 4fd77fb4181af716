"""robomodel.control.realtime: the 1 kHz loop applies no force it cannot trust, and never raises.

An optimiser stub stands in for DeepMPC (the loop needs only its horizon, block size, force
limit, ``new_context``, ``step`` and plan ``U``), so that these runs take a fraction of a second.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np
import pytest

from robomodel.control.guard import CuttingGuard, GuardSettings
from robomodel.control.realtime import run_realtime

LIMIT = 5.0
POISONED = 99.0  # what the plant reports for ever after it is handed a bad force


class _Optimiser:
    """A fixed plan ``U`` (10, 2) published as often as the loop asks."""

    def __init__(self, plan: np.ndarray) -> None:
        self.horizon = len(plan)
        self.rollout = SimpleNamespace(B=5)
        self.cost = SimpleNamespace(force_limit=LIMIT)
        self.U = plan

    def new_context(self, past_x, past_u, elapsed=0) -> None:
        pass

    def step(self, n_iter: int = 1) -> float:
        time.sleep(5e-4)
        return 0.0


class _Knife:
    """A damped 1 kg mass on three axes; reports NaN positions on ``dropout`` ticks, and
    ``POISONED`` for ever once it is handed a NaN, inf or over-limit force."""

    n_axes = 3

    def __init__(self, dropout: range = range(0)) -> None:
        self.p, self.v = np.zeros(3), np.zeros(3)
        self.tick, self.dropout, self.poisoned = 0, dropout, False

    def substep(self, force: np.ndarray) -> np.ndarray:
        if not (np.isfinite(force).all() and np.abs(force).max() <= LIMIT):
            self.poisoned = True
        self.v = self.v + (force - 5.0 * self.v) * 1e-3
        self.p = self.p + self.v * 1e-3
        self.tick += 1
        if self.poisoned:
            return np.full(3, POISONED)
        return np.full(3, np.nan) if self.tick in self.dropout else self.p.copy()


def _run(plan: np.ndarray, plant=_Knife, fallback=None, guard=None):
    return run_realtime(
        _Optimiser(plan), plant, 0.3, fallback or (lambda step, pos: np.array([1.0, -1.0])),
        past_steps=5, mpc_axes=(0, 2), rt_priority=0, pin=False, lock_memory=False,
        guard_factory=guard,
    )  # fmt: skip


def _guard() -> CuttingGuard:
    return CuttingGuard(GuardSettings(brake_accel=3.0), 0.0, -1.0, force_limit=LIMIT, mass=1.0)


@pytest.mark.parametrize("guarded", [False, True])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_broken_plan_applies_no_force_and_is_counted(bad, guarded) -> None:
    plan = np.full((10, 2), bad)
    res = _run(plan, guard=_guard if guarded else None)
    assert res.n_ticks == 300 and res.first_plan_step >= 0
    assert np.isfinite(res.positions).all() and (res.positions != POISONED).all()
    assert np.isfinite(res.forces).all() and np.abs(res.forces).max() <= LIMIT
    # every tick after the first plan had a bad force; none of it reached the plant
    assert res.n_faults >= 10 * (res.n_ticks // 10 - res.first_plan_step - 1)
    after = res.forces[res.first_plan_step + 1 :]
    if not guarded:
        assert (after == 0.0).all()


def test_a_broken_fallback_and_a_sensor_dropout_are_faults_not_pushes() -> None:
    good = _run(np.ones((10, 2)))
    assert good.n_faults == 0

    res = _run(np.ones((10, 2)), fallback=lambda step, pos: np.array([np.nan, 0.0]))
    assert res.n_faults > 0 and (res.positions != POISONED).all()
    assert (res.forces[: res.first_plan_step] == 0.0).all()  # no fallback force was usable

    # NaN positions on ticks 100-119: the restoring force of the third axis would have been
    # a full push the wrong way (max(-limit, nan) is -limit)
    res = _run(np.ones((10, 2)), plant=lambda: _Knife(dropout=range(100, 120)))
    assert 20 <= res.n_faults <= 22
    assert np.isfinite(res.forces).all() and (res.positions[12:] != POISONED).all()
    assert np.isfinite(res.positions[12:]).all()  # the knife is read again after the dropout
