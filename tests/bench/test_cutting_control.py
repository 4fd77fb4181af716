"""The cutting-control bench: categories, paired trials, records, files, errors."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.bench.cutting_control import (
    DEEPMPC_GUARD,
    METRICS,
    fixed_saw_cut,
    haptic_categories,
    hardest_classes,
    run_cutting_control,
)
from robomodel.cli import app
from robomodel.control.stiffness import StiffnessParams
from robomodel.envs.cutting import CONTROL_CLASSES, sample_items
from robomodel.errors import ConfigError

SMALL_GRID = {"cut_rate": (0.01, 0.015, 0.06), "saw_speed": (0.12,), "stiffness": (800.0,)}
FIVE = ["tofu", "butter", "tomato", "lemon", "potato"]


def test_five_haptic_categories_separate_soft_from_dense():
    cats = haptic_categories(CONTROL_CLASSES, seed=0)
    assert set(cats) == set(CONTROL_CLASSES)
    assert sorted(set(cats.values())) == [0, 1, 2, 3, 4]
    assert cats["tofu"] != cats["potato"] and cats["butter"] != cats["carrot"]
    assert cats == haptic_categories(CONTROL_CLASSES, seed=0)
    with pytest.raises(ConfigError):
        haptic_categories(["tofu", "butter"], n_categories=5)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("control")
    recs = run_cutting_control(
        out, seed=0, trials=2, classes=FIVE, items_per_class=1, grid=SMALL_GRID
    )
    return out, recs


def test_records_files_and_settings(small_run):
    out, recs = small_run
    assert {r["controller"] for r in recs} == {"generic", "cluster", "tuned", "saw-guarded"}
    assert {r["metric"] for r in recs} == set(METRICS)
    assert len(recs) == 4 * len(FIVE) * 2 * len(METRICS)
    assert json.loads((out / "results.json").read_text()) == recs
    assert (out / "cutting_rate.png").stat().st_size > 0
    md = (out / "results.md").read_text()
    assert "DeepMPC skipped" in md and "| potato |" in md
    settings = json.loads((out / "settings.json").read_text())
    assert set(settings["tuned"]) == set(FIVE) and len(settings["generic"]) == 4
    assert settings["guard"]["saw_limit"] == DEEPMPC_GUARD.saw_limit
    for r in recs:
        if r["metric"] == "cut_rate_cm_s":
            assert np.isfinite(r["value"]) and r["value"] >= 0


def test_generic_is_never_faster_to_tune_than_per_class(small_run):
    # The generic setting must be feasible for every class, so its commanded rate can be no
    # higher than the fastest class's tuned rate.
    out, recs = small_run
    s = json.loads((out / "settings.json").read_text())
    assert s["generic"][0] <= max(p[0] for p in s["tuned"].values())
    # Per-class tuning matters: tofu takes the grid's fastest rate, potato (which splits) not.
    assert s["tuned"]["tofu"][0] == 0.06 and s["tuned"]["potato"][0] < 0.06
    assert s["generic"][0] <= s["tuned"]["potato"][0]
    assert len(hardest_classes(recs)) == 4


def test_bad_options():
    with pytest.raises(ConfigError):
        run_cutting_control("/tmp/unused", classes=["tofu", "granite"])
    with pytest.raises(ConfigError):
        run_cutting_control("/tmp/unused", classes=["tofu", "butter"])
    res = CliRunner().invoke(app, ["bench", "cutting-control", "--out", "/tmp/x", "--classes",
                                   "tofu,granite"])  # fmt: skip
    assert res.exit_code == 1 and "granite" in res.output
    assert CliRunner().invoke(app, ["bench", "cutting-control"]).exit_code == 2


def test_the_guard_turns_a_splitting_slamming_push_into_a_clean_cut():
    # a hard fixed sawing-and-pushing pattern on potatoes: without the 1 kHz guard the items
    # split or the board is slammed; through it every cut succeeds
    items = sample_items(["potato"] * 2, np.random.default_rng(11))
    warmup = StiffnessParams(0.015, 0.12, 800.0, 800.0)
    res = {}
    for name, guard in (("free", None), ("guarded", DEEPMPC_GUARD)):
        one = [{k: v[i : i + 1] for k, v in items.items()} for i in range(2)]
        kw = {"amplitude": 20.0, "period": 16, "fz": -25.0, "guard": guard}
        res[name] = [
            fixed_saw_cut(one[i], warmup, 0.01, np.random.default_rng(i), **kw) for i in range(2)
        ]
    for r in res["free"]:
        assert r["success"] == 0.0
        assert r["split"] == 1.0 or r["impact_speed_m_s"] > 0.1 or r["excursion_cm"] > 3.0
    for r in res["guarded"]:
        assert r["success"] == 1.0 and r["excursion_cm"] <= 2.1
        assert r["impact_speed_m_s"] <= 0.1 and r["cut_rate_cm_s"] > 1.0
