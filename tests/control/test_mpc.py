"""Tests of robomodel.control.mpc and robomodel.control.realtime on a small synthetic system.

A point mass in the plane (X sawing, Z vertical) pushed by forces, with a damping and a
stiffness drawn per sequence and never observed; a small DeepMPC is fitted on it once.
"""

from __future__ import annotations

import gc
import multiprocessing as mp

import numpy as np
import pytest
import torch

from robomodel.control.guard import CuttingGuard, GuardSettings
from robomodel.control.mpc import CuttingCost, DeepMPCRollout, MPCOptimizer, SawingStarts
from robomodel.control.realtime import harden_process, run_realtime
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners.neural.deepmpc import DeepMPC


class _Mass:
    """Point mass with hidden damping c and stiffness k on each axis, 1 ms substeps."""

    def __init__(self, c: float, k: float, n_axes: int = 2) -> None:
        self.c, self.k, self.n_axes = c, k, n_axes
        self.p, self.v = np.zeros(n_axes), np.zeros(n_axes)

    def substep(self, force: np.ndarray) -> np.ndarray:
        self.v = self.v + (force - self.c * self.v - self.k * self.p) * 1e-3
        self.p = self.p + self.v * 1e-3
        return self.p.copy()


def _cuts(n: int, seed: int, T: int = 240) -> tuple[list[np.ndarray], list[np.ndarray]]:
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 0.01
    X, U = [], []
    for _ in range(n):
        plant = _Mass(rng.uniform(10.0, 40.0), rng.uniform(0.0, 60.0))
        u = np.zeros((T, 2))
        for a in range(2):
            for f in rng.uniform(0.2, 3.0, 3):
                u[:, a] += rng.uniform(1.0, 4.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 7))
        x = np.array([[plant.substep(ui) for _ in range(10)][-1] for ui in u])
        X.append(x)
        U.append(u)
    return X, U


@pytest.fixture(scope="module")
def model() -> DeepMPC:
    torch.set_num_threads(1)
    X, U = _cuts(30, seed=0)
    small = {"n_output_hidden": 32, "n_latent": 16, "n_latent_hidden": 16}
    return DeepMPC(pretrain_iter=30, one_block_iter=80, recurrent_iter=60, **small).fit(X, U)


@pytest.fixture(scope="module")
def context() -> tuple[np.ndarray, np.ndarray]:
    X, U = _cuts(1, seed=5)
    return X[0][:70], U[0][:70]


def test_numpy_rollout_equals_the_torch_model(model, context) -> None:
    px, pu = context
    future = np.random.default_rng(1).normal(0.0, 3.0, (50, 2))
    r = DeepMPCRollout(model)
    r.set_context(px, pu)
    expected = model.predict(px[None], pu[None], future[None])[0]
    np.testing.assert_allclose(r.predict(future), expected, atol=1e-6 * np.abs(expected).max())


def test_gradient_matches_finite_differences(model, context) -> None:
    opt = MPCOptimizer(model, CuttingCost(saw_center=0.0, saw_range=0.004), horizon=40)
    opt.new_context(*context, elapsed=0)
    U = np.random.default_rng(2).normal(0.0, 5.0, (40, 2))
    _, g, _ = opt.cost_and_grad(U)
    num = np.zeros_like(U)
    for i in range(40):
        for j in range(2):
            d = np.zeros_like(U)
            d[i, j] = 1e-5
            num[i, j] = (opt.cost_and_grad(U + d)[0] - opt.cost_and_grad(U - d)[0]) / 2e-5
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-7 * np.abs(num).max())


def test_optimiser_lowers_the_cost_and_keeps_forces_within_limits(model, context) -> None:
    cost = CuttingCost(force_limit=4.0, saw_center=0.0)
    opt = MPCOptimizer(model, cost, horizon=100, learning_rate=0.5)
    opt.new_context(*context, elapsed=0)
    start, _, p0 = opt.cost_and_grad(opt.U)
    costs = [opt.step(1) for _ in range(300)]
    end, _, p1 = opt.cost_and_grad(opt.U)
    assert end < start - 0.2 * abs(start) and costs[-1] < costs[0]
    assert np.abs(opt.U).max() <= 4.0
    assert np.isclose(np.abs(opt.U[:, 1]).max(), 4.0)  # the limit binds: pushing down pays
    assert p1[-1, 1] < p0[-1, 1]  # the knife is predicted to end lower


def test_sawing_term_pulls_the_knife_into_its_range(model, context) -> None:
    px, pu = context
    center = float(px[-1, 0]) + 0.05  # the knife starts 5 cm from the range's centre
    cost = CuttingCost(saw_center=center, saw_range=0.01, saw_margin=0.0, beta=1e5, gamma=0.0)
    opt = MPCOptimizer(model, cost, horizon=50, learning_rate=0.5)
    opt.new_context(px, pu, elapsed=0)
    before = opt.cost_and_grad(opt.U)[2]
    opt.step(300)
    after = opt.cost_and_grad(opt.U)[2]
    assert np.abs(after[-10:, 0] - center).mean() < np.abs(before[-10:, 0] - center).mean() - 0.01
    assert opt.U[:, 0].mean() > 0


def test_new_context_shifts_the_warm_start(model, context) -> None:
    opt = MPCOptimizer(model, horizon=30)
    opt.new_context(*context, elapsed=0)
    U = np.arange(60, dtype=np.float64).reshape(30, 2) / 10
    opt.initialise(U)
    opt.new_context(*context, elapsed=10)
    np.testing.assert_array_equal(opt.U[:20], U[10:])
    np.testing.assert_array_equal(opt.U[20:], np.repeat(U[-1:], 10, axis=0))
    assert not opt.G.any()


def test_bad_configuration_and_input_raise(model, context) -> None:
    with pytest.raises(ConfigError, match="horizon"):
        MPCOptimizer(model, horizon=95)
    with pytest.raises(ConfigError, match="force_limit"):
        CuttingCost(force_limit=0.0)
    with pytest.raises(ConfigError, match="beta"):
        CuttingCost(beta=-1.0)
    r = DeepMPCRollout(model)
    with pytest.raises(ModelError, match="set_context"):
        r.predict(np.zeros((20, 2)))
    with pytest.raises(DataError, match="two blocks"):
        r.set_context(context[0][:15], context[1][:15])
    r.set_context(*context)
    with pytest.raises(DataError, match="multiple"):
        r.predict(np.zeros((25, 2)))


def test_two_process_run_applies_plans_within_limits(model) -> None:
    cost = CuttingCost(force_limit=5.0, saw_center=0.0)
    opt = MPCOptimizer(model, cost, horizon=50, learning_rate=0.5)

    def fallback(step: int, pos: np.ndarray) -> np.ndarray:
        return np.array([2.0 * np.sin(step / 10), -1.0])

    res = run_realtime(opt, lambda: _Mass(20.0, 30.0, n_axes=3), 1.2, fallback, mpc_axes=(0, 2))
    assert res.positions.shape == res.forces.shape == (120, 2)
    assert res.n_ticks == 1200
    assert 70 <= res.first_plan_step < 120 and res.optimiser_iterations > 0
    assert np.abs(res.forces).max() <= 5.0 + 1e-12
    # MPC drives Z down: its forces after the first plan average below the fallback's -1 N
    assert res.forces[res.first_plan_step + 5 :, 1].mean() < -1.0
    assert 0.0 <= res.miss_rate <= 1.0


def test_vertical_bound_forbids_lifting(model, context) -> None:
    # with fz_max = 0 neither an initial plan nor any AdaGrad step may point the force up
    opt = MPCOptimizer(model, CuttingCost(fz_max=0.0, force_limit=6.0), horizon=30)
    opt.new_context(*context, elapsed=0)
    opt.initialise(np.full((30, 2), 5.0))
    assert np.abs(opt.U[:, 0] - 5.0).max() == 0 and opt.U[:, 1].max() == 0.0
    opt.step(50)
    assert opt.U[:, 1].max() <= 0.0 and opt.U.min() >= -6.0
    with pytest.raises(ConfigError, match="fz_max"):
        CuttingCost(fz_max=40.0)


def test_rate_trust_region_gradient_and_effect(model, context) -> None:
    cost = CuttingCost(saw_center=0.0, rate_x=1.0, rate_z=0.5, w_rate=0.3)
    opt = MPCOptimizer(model, cost, horizon=30)
    opt.new_context(*context, elapsed=0)
    U = np.random.default_rng(4).normal(0.0, 5.0, (30, 2))  # steps far above the rates
    c, g, _ = opt.cost_and_grad(U)
    base = MPCOptimizer(model, CuttingCost(saw_center=0.0), horizon=30)
    base.new_context(*context, elapsed=0)
    assert c > base.cost_and_grad(U, grad=False)[0] + 1.0  # the rate penalty is active
    num = np.zeros_like(U)
    for i in range(30):
        for j in range(2):
            d = np.zeros_like(U)
            d[i, j] = 1e-5
            num[i, j] = (opt.cost_and_grad(U + d)[0] - opt.cost_and_grad(U - d)[0]) / 2e-5
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-7 * np.abs(num).max())
    # the penalty smooths the optimised plan: its steps shrink against the unpenalised one
    free = MPCOptimizer(model, CuttingCost(saw_center=0.0), horizon=30)
    for o in (opt, free):
        o.new_context(*context, elapsed=0)
        o.initialise(U)
        o.step(200)
    assert np.abs(np.diff(opt.U, axis=0)).mean() < 0.5 * np.abs(np.diff(free.U, axis=0)).mean()
    assert cost.bounds()[0].tolist() == [-30.0, -30.0]
    box = CuttingCost(fx_max=12.0, fz_min=-20.0, fz_max=0.0)
    assert box.bounds()[0].tolist() == [-12.0, -20.0] and box.bounds()[1].tolist() == [12.0, 0.0]
    with pytest.raises(ConfigError, match="empty"):
        CuttingCost(fz_min=5.0, fz_max=0.0)
    with pytest.raises(ConfigError):
        CuttingCost(rate_x=-1.0)


def test_sawing_starts_never_start_worse_than_the_shifted_plan(model, context) -> None:
    starts = SawingStarts(amplitudes=(3.0, 6.0), periods=(10, 20), phases=2)
    waves = starts.waves(30)
    assert waves.shape == (8, 30) and set(np.abs(waves).max(axis=1)) == {3.0, 6.0}
    opt = MPCOptimizer(model, CuttingCost(saw_center=0.0), horizon=30, saw_starts=starts)
    plain = MPCOptimizer(model, CuttingCost(saw_center=0.0), horizon=30)
    for o in (opt, plain):
        o.new_context(*context, elapsed=0)
    c_start = opt.cost_and_grad(opt.U, grad=False)[0]
    c_plain = plain.cost_and_grad(plain.U, grad=False)[0]
    assert c_start <= c_plain
    if opt.start_choice >= 0:  # a wave won: the plan saws with it, the vertical forces kept
        np.testing.assert_array_equal(opt.U[:, 0], waves[opt.start_choice])
        np.testing.assert_array_equal(opt.U[:, 1], plain.U[:, 1])
    with pytest.raises(ConfigError):
        SawingStarts(periods=(1,))
    with pytest.raises(ConfigError):
        SawingStarts(amplitudes=())


def test_hardened_loop_with_a_guard_keeps_the_blade_in_range(model) -> None:
    # a plan that pushes X out with 5 N; the guard in the 1 kHz loop holds the blade at 2 cm
    opt = MPCOptimizer(model, CuttingCost(force_limit=5.0, saw_center=0.0), horizon=50)
    opt.initialise(np.tile([5.0, 0.0], (50, 1)))
    opt.learning_rate = 1e-9  # keep the plan as it is

    def guard() -> CuttingGuard:
        # the test's mass is 1 kg and its force limit 5 N: brake at 3 m/s^2
        return CuttingGuard(GuardSettings(brake_accel=3.0), 0.0, -1.0, force_limit=5.0, mass=1.0)

    res = run_realtime(
        opt, lambda: _Mass(0.5, 0.0, n_axes=3), 2.0, lambda step, pos: np.array([5.0, 0.0]),
        mpc_axes=(0, 2), guard_factory=guard,
    )  # fmt: skip
    assert np.abs(res.positions[:, 0]).max() < 0.023
    free = run_realtime(
        opt, lambda: _Mass(0.5, 0.0, n_axes=3), 1.0, lambda step, pos: np.array([5.0, 0.0]),
        mpc_axes=(0, 2), pin=False, lock_memory=False, rt_priority=0,
    )  # fmt: skip
    assert np.abs(free.positions[:, 0]).max() > 0.05
    # what the hardening reports is consistent with what was asked
    assert res.n_ticks == 2000 and 0 <= res.n_long_ticks <= res.n_ticks
    assert res.tick_p50_s <= res.tick_p999_s <= res.max_tick_s
    assert res.max_wakeup_late_s >= 0.0
    if res.control_cpu >= 0 and res.optimiser_cpu >= 0:
        assert res.control_cpu != res.optimiser_cpu
    assert free.control_cpu == -1 and free.optimiser_cpu == -1 and not free.memory_locked
    assert not free.realtime_priority


def _harden_child(conn) -> None:
    got = harden_process(None, 0, lock_memory=False)
    conn.send((got, gc.isenabled(), gc.get_freeze_count()))


def test_harden_process_disables_and_freezes_the_collector() -> None:
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe()
    p = ctx.Process(target=_harden_child, args=(child,))
    p.start()
    got, enabled, frozen = parent.recv()
    p.join(5)
    assert got == {"cpu": -1, "fifo": False, "mlocked": False}
    assert not enabled and frozen > 0
    assert gc.isenabled()  # the test process itself is untouched


def test_a_non_finite_initial_plan_is_a_data_error(model) -> None:
    opt = MPCOptimizer(model, CuttingCost(force_limit=5.0), horizon=50)
    before = opt.U.copy()
    for bad in (np.nan, np.inf):
        plan = np.zeros((50, 2))
        plan[7, 1] = bad
        with pytest.raises(DataError) as err:
            opt.initialise(plan)  # the clip would pass NaN on and turn inf into a full push
        assert (err.value.field, err.value.row) == ("U", 7)
    np.testing.assert_array_equal(opt.U, before)
