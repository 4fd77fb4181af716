"""The cutting simulator: reproducible, force-limited, harder classes slower, sawing helps."""

import numpy as np
import pytest

from robomodel.collect.cutting import FIXED, run_stiffness
from robomodel.envs.cutting import (
    MATERIALS,
    PROPERTY_NAMES,
    CuttingEnv,
    CuttingPhysics,
    material_table,
    sample_items,
)
from robomodel.errors import ConfigError, DataError


def _rollout(seed: int, steps: int = 60) -> np.ndarray:
    env = CuttingEnv("lemon")
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for k in range(steps):
        obs, *_ = env.step(np.array([10.0 * np.sin(k / 5), -12.0]))
        out.append(obs)
    return np.array(out)


def test_reproducible_by_seed():
    a, b, c = _rollout(3), _rollout(3), _rollout(4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_force_limits_enforced():
    env = CuttingEnv("potato")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([100.0, -250.0]))
    np.testing.assert_allclose(info["force"], [30.0, -30.0])
    assert env.action_space.high[0] == 30.0
    physics = env.physics
    physics.step(np.array([[-1e6, 1e6]]))
    np.testing.assert_allclose(physics.force, [[-30.0, 30.0]])


def test_env_api_and_termination():
    env = CuttingEnv("tofu", start_height=0.0)
    obs, info = env.reset(seed=1)
    assert obs.shape == (2,) and info["material"] == "tofu"
    terminated = False
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, -20.0]))
        assert reward >= 0.0
        if terminated or truncated:
            break
    assert terminated, "a 20 N push should cut through tofu"
    assert info["depth"] == pytest.approx(info["thickness"])


def test_harder_classes_cut_slower_under_the_same_controller():
    rng = np.random.default_rng(0)
    names = ["butter"] * 6 + ["potato"] * 6
    items = sample_items(names, rng)
    res = run_stiffness(items, np.tile(FIXED.as_array(), (12, 1)), rng, record=False)
    rate = res.cut_rate.reshape(2, 6)
    assert res.done.all()
    # Butter keeps up with the commanded 1.5 cm/s; potato lags it.
    assert rate[0].min() > 1.2 * rate[1].max()


def test_sawing_lowers_vertical_resistance():
    rng = np.random.default_rng(1)
    items = sample_items(["potato"] * 5, rng)
    depth = {}
    for saw in (False, True):
        p = CuttingPhysics(items, np.zeros((5, 2)))
        for k in range(1000):
            fx = 20.0 * np.sign(np.sin(2 * np.pi * 2.0 * k / 1000)) if saw else 0.0
            p.step(np.tile([fx, -15.0], (5, 1)))
        depth[saw] = -p.front
    # The same vertical push cuts deeper when the blade saws.
    assert np.all(depth[True] >= depth[False])
    assert depth[True].mean() > 1.5 * depth[False].mean()


def test_properties_drawn_in_class_ranges():
    items = sample_items(["apple"] * 50, np.random.default_rng(2))
    for prop in PROPERTY_NAMES:
        lo, hi = getattr(MATERIALS["apple"], prop)
        assert np.all((items[prop] >= lo) & (items[prop] <= hi))
    assert len(MATERIALS) == 20 and material_table().count("\n") == 21


def test_bad_options_raise():
    with pytest.raises(ConfigError, match="unknown material"):
        CuttingEnv("granite")
    with pytest.raises(ConfigError):
        CuttingEnv("lemon", max_seconds=0)
    with pytest.raises(ConfigError, match="reset"):
        CuttingEnv("lemon").step(np.zeros(2))


def _stiffness(names, setting, seed=0):
    items = sample_items(names, np.random.default_rng(seed))
    params = np.tile(np.asarray(setting, dtype=np.float64), (len(names), 1))
    return run_stiffness(items, params, np.random.default_rng(seed + 1), record=False)


def test_fast_stiffness_cutting_splits_dense_items_but_not_soft_ones():
    fastest = (0.06, 0.12, 800.0, 800.0)  # the tuning grid's fastest point
    potato = _stiffness(["potato"] * 6, fastest)
    tofu = _stiffness(["tofu"] * 6, fastest)
    assert potato.split.all() and not potato.success().any()
    assert tofu.success().all() and not tofu.split.any()
    # Slowly, with the same sawing and stiffness, the potato is cut cleanly.
    slow = _stiffness(["potato"] * 6, (0.015, 0.12, 800.0, 800.0))
    assert slow.success().mean() >= 5 / 6


def test_kerf_clamp_grows_with_descent_speed_and_sawing_clears_it():
    items = sample_items(["potato"] * 3, np.random.default_rng(3))
    items["strength"][:] = np.inf  # measure the clamp, do not let the item split
    peak = {}
    for name, vz, vx in (("slow", -0.01, 0.0), ("fast", -0.04, 0.0), ("fast-saw", -0.04, 0.1)):
        p = CuttingPhysics(items, np.zeros((3, 2)))
        top = np.zeros(3)
        for _ in range(400):  # prescribe the knife's velocity: the clamp's kinematics alone
            p.vel[:] = (vx, vz)
            p.step(np.zeros((3, 2)))
            top = np.maximum(top, p.clamp)
        peak[name] = top
    assert np.all(peak["fast"] > 2 * peak["slow"])
    assert np.all(peak["fast-saw"] < 0.5 * peak["fast"])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_substep_force_stops_the_knife_safely_and_flags_it(bad):
    env, clean = CuttingEnv("potato"), CuttingEnv("potato")
    env.reset(seed=0)
    clean.reset(seed=0)
    for _ in range(30):
        env.substep(np.array([5.0, -10.0]))
        clean.substep(np.array([5.0, -10.0]))
    assert not env.fault
    pos = env.substep(np.array([bad, -10.0]))  # never raises: the 1 kHz plant
    expected = clean.substep(np.zeros(2))  # the same as no force on that substep
    np.testing.assert_array_equal(pos, expected)
    np.testing.assert_array_equal(env.physics.force, [[0.0, 0.0]])
    assert env.fault
    for _ in range(50):  # the state stays finite and the knife responds to good forces again
        pos = env.substep(np.array([5.0, -10.0]))
    assert np.isfinite(pos).all() and np.isfinite(env.physics.vel).all()
    assert env._info(np.zeros(2))["fault"]
    env.reset(seed=1)
    assert not env.fault  # a new episode


def test_batched_physics_flags_only_the_cut_with_a_bad_force():
    items = sample_items(["tofu", "apple", "lemon"], np.random.default_rng(0))
    ph = CuttingPhysics(items, np.zeros((3, 2)))
    ph.step(np.array([[1.0, -5.0], [np.nan, -5.0], [1.0, -5.0]]))
    np.testing.assert_array_equal(ph.fault, [False, True, False])
    np.testing.assert_array_equal(ph.force, [[1.0, -5.0], [0.0, 0.0], [1.0, -5.0]])
    assert np.isfinite(ph.pos).all() and np.isfinite(ph.vel).all()


@pytest.mark.parametrize("action", [[np.nan, 0.0], [0.0, np.inf], [1j, 0.0], ["a", "b"]])
def test_a_non_finite_step_action_is_a_data_error_and_changes_nothing(action):
    env = CuttingEnv("lemon")
    env.reset(seed=0)
    before = env.physics.pos.copy(), env.physics.time
    with pytest.raises(DataError) as err:
        env.step(action)
    assert err.value.field == "action"
    np.testing.assert_array_equal(env.physics.pos, before[0])
    assert env.physics.time == before[1]
    with pytest.raises(ConfigError, match="two forces"):
        env.step([1.0, 2.0, 3.0])
