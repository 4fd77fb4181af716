"""robomodel.control.guard: the 1 kHz safety limits on planned cutting forces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robomodel.control.guard import CuttingGuard, GuardSettings
from robomodel.envs.cutting import CuttingPhysics, sample_items
from robomodel.errors import ConfigError


class _FreeKnife:
    """A 1.2 kg knife in free air (arm damping 4 N s/m), semi-implicit Euler at 1 kHz."""

    def __init__(self, x: float = 0.0, z: float = 0.0) -> None:
        self.p = np.array([x, z])
        self.v = np.zeros(2)

    def step(self, f: tuple[float, float]) -> None:
        self.v = self.v + 1e-3 * (np.asarray(f) - 4.0 * self.v) / 1.2
        self.p = self.p + 1e-3 * self.v


def _run(guard: CuttingGuard | None, plan, n: int, knife: _FreeKnife) -> np.ndarray:
    path = np.zeros((n, 2))
    if guard is not None:
        guard.reset(*knife.p)
    for t in range(n):
        f = plan(t)
        if guard is not None:
            f = guard(f[0], f[1], knife.p[0], knife.p[1])
        knife.step(f)
        path[t] = knife.p
    return path


def test_sawing_range_guard_holds_the_blade_and_restores_it() -> None:
    s = GuardSettings(descent_max=math.inf, descent_ratio=math.inf)
    push = lambda t: (20.0, 0.0)  # noqa: E731 - an MPC plan that drives the blade out
    free = _run(None, push, 1000, _FreeKnife())
    held = _run(CuttingGuard(s, 0.0, -1.0), push, 1000, _FreeKnife())
    assert free[:, 0].max() > 0.5  # without the guard the blade leaves the range
    # braking ahead of the edge keeps it within a few mm of the 2 cm limit, pushed or not
    assert np.abs(held[:, 0]).max() < s.saw_limit + 0.003
    # a blade that starts outside is pushed back inside
    back = _run(CuttingGuard(s, 0.0, -1.0), lambda t: (0.0, 0.0), 1500, _FreeKnife(x=-0.04))
    assert abs(back[-1, 0]) <= s.saw_limit + 1e-3 and back[-1, 0] > -0.04 + 0.015
    # inside the range the plan passes unchanged
    g = CuttingGuard(s, 0.0, -1.0)
    g.reset(0.0, 0.0)
    assert g(7.5, -3.0, 1e-4, 0.0) == (7.5, -3.0)  # moving out at 0.1 m/s, far from the edge


def test_descent_is_limited_by_the_sliding_speed() -> None:
    s = GuardSettings(descent_base=0.005, descent_ratio=0.25, descent_max=0.03)
    down = lambda t: (0.0, -10.0)  # noqa: E731
    still = _run(CuttingGuard(s, 0.0, -1.0), down, 2000, _FreeKnife())
    v_still = -np.diff(still[-500:, 1]).mean() / 1e-3
    # a velocity loop: the speed settles at the limit plus at most F / c_v
    assert v_still <= s.descent_base + 10.0 / s.speed_damping + 1e-3
    assert _run(None, down, 2000, _FreeKnife())[-1, 1] < 10 * still[-1, 1]

    def sawing(t: int) -> tuple[float, float]:
        return (15.0 if (t // 80) % 2 == 0 else -15.0, -10.0)

    g = CuttingGuard(s, 0.0, -1.0)
    sliding = _run(g, sawing, 2000, _FreeKnife())
    v_slide = -np.diff(sliding[-500:, 1]).mean() / 1e-3
    assert v_slide > 2 * v_still  # sliding earns a faster descent
    assert v_slide <= s.descent_max + 10.0 / s.speed_damping + 1e-3
    assert g.slide > 0.05 and g.speed_limit(0.0) > s.descent_base


def test_board_approach_limits_the_impact_on_a_real_item() -> None:
    items = sample_items(["tofu"], np.random.default_rng(3))
    h = float(items["thickness"][0])
    s = GuardSettings()
    impacts = []
    for guarded in (False, True):
        ph = CuttingPhysics(items, np.array([[0.0, 0.005]]))
        g = CuttingGuard(s, 0.0, -h) if guarded else None
        if g is not None:
            g.reset(*ph.pos[0])
        for _ in range(3000):
            f = (0.0, -25.0)  # pushing hard all the way
            if g is not None:
                f = g(f[0], f[1], ph.pos[0, 0], ph.pos[0, 1])
            ph.step(np.array([f]))
            if not math.isnan(ph.impact_speed[0]):
                break
        impacts.append(float(ph.impact_speed[0]))
    assert impacts[0] > 0.1  # a slam without the guard
    assert impacts[1] <= s.approach_speed + 25.0 / s.speed_damping  # at most ~9 cm/s
    assert impacts[1] <= 0.1


def test_bad_settings_raise() -> None:
    with pytest.raises(ConfigError):
        GuardSettings(saw_limit=-0.01)
    with pytest.raises(ConfigError):
        GuardSettings(descent_max=float("nan"))
    with pytest.raises(ConfigError):
        GuardSettings(slide_filter=0.0)
    with pytest.raises(ConfigError):
        GuardSettings(wall_stiffness=True)
    with pytest.raises(ConfigError, match="unstable"):
        CuttingGuard(GuardSettings(speed_damping=5000.0), 0.0, -0.05)
    with pytest.raises(ConfigError):
        CuttingGuard(GuardSettings(), float("inf"), -0.05)
    with pytest.raises(ConfigError, match="force limit"):
        CuttingGuard(GuardSettings(brake_accel=20.0), 0.0, -0.05, force_limit=10.0)
    for name in ("dt", "force_limit", "mass"):
        for value in (math.nan, math.inf, -1.0):
            with pytest.raises(ConfigError, match=name):
                CuttingGuard(GuardSettings(), 0.0, -0.05, **{name: value})


_BAD = (math.nan, math.inf, -math.inf)


@pytest.mark.parametrize("bad", _BAD)
@pytest.mark.parametrize("slot", range(4))
def test_a_non_finite_input_commands_the_safe_force_and_flags_a_fault(slot, bad) -> None:
    """Never a NaN out and never an exception (the guard runs inside the 1 kHz loop)."""
    g = CuttingGuard(GuardSettings(), 0.0, -0.05)
    knife = _FreeKnife()
    g.reset(*knife.p)
    for _ in range(50):  # a normal cut first: sawing outward and pushing down
        f = g(20.0, -10.0, knife.p[0], knife.p[1])
        knife.step(f)
    assert not g.fault and g.fault_ticks == 0
    slide = g.slide
    args = [20.0, -10.0, float(knife.p[0]), float(knife.p[1])]
    args[slot] = bad
    fx, fz = g(*args)
    assert math.isfinite(fx) and math.isfinite(fz)
    assert abs(fx) <= g.force_limit and abs(fz) <= g.force_limit
    assert g.fault and g.fault_ticks == 1
    if slot >= 2:  # no position: no force at all, and the filter keeps its state
        assert (fx, fz) == (0.0, 0.0) and g.slide == slide
    else:  # a broken plan: nothing planned, the limits may still brake or restore
        assert fx * 20.0 <= 0.0 and fz <= g.s.speed_damping * 0.1
    # the next finite tick is guarded as before, the flag stays until reset
    fx, fz = g(20.0, -10.0, float(knife.p[0]), float(knife.p[1]))
    assert math.isfinite(fx) and math.isfinite(fz) and math.isfinite(g.slide)
    assert g.fault and g.fault_ticks == 1
    g.reset(*knife.p)
    assert not g.fault


def test_a_sensor_dropout_does_not_fake_a_velocity() -> None:
    # near the board the descent is limited to 5 cm/s; the knife sinks at 4 cm/s (0.04 mm a
    # tick). After three ticks without a position, the next one is 0.16 mm lower: that is 4 cm/s
    # over four periods (no braking), not 16 cm/s over one
    s = GuardSettings(descent_max=math.inf, descent_ratio=math.inf)
    g = CuttingGuard(s, 0.0, -0.005)
    g.reset(0.0, 0.0)
    assert g(0.0, 0.0, 0.0, -4e-5) == (0.0, 0.0)
    for _ in range(3):
        assert g(0.0, 0.0, math.nan, math.nan) == (0.0, 0.0)
    assert g(0.0, 0.0, 0.0, -2e-4) == (0.0, 0.0) and g.fault_ticks == 3
    # one tick later at 16 cm/s the guard brakes
    assert g(0.0, 0.0, 0.0, -3.6e-4)[1] > 0.0


def test_a_non_finite_start_waits_for_the_first_finite_position() -> None:
    g = CuttingGuard(GuardSettings(), 0.0, -0.05)
    g.reset(math.nan, 0.0)
    assert g.fault and not g.started
    assert g(5.0, 0.0, math.inf, 0.0) == (0.0, 0.0)
    fx, fz = g(5.0, 0.0, 0.001, 0.0)
    assert g.started and (fx, fz) == (5.0, 0.0) and g.fault
