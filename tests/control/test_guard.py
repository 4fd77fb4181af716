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
