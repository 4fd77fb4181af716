"""The cutting-control bench: categories, paired trials, records, files, errors."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.bench.cutting_control import (
    METRICS,
    haptic_categories,
    hardest_classes,
    run_cutting_control,
)
from robomodel.cli import app
from robomodel.envs.cutting import CONTROL_CLASSES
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
    assert {r["controller"] for r in recs} == {"generic", "cluster", "tuned"}
    assert {r["metric"] for r in recs} == set(METRICS)
    assert len(recs) == 3 * len(FIVE) * 2 * len(METRICS)
    assert json.loads((out / "results.json").read_text()) == recs
    assert (out / "cutting_rate.png").stat().st_size > 0
    md = (out / "results.md").read_text()
    assert "DeepMPC skipped" in md and "| potato |" in md
    settings = json.loads((out / "settings.json").read_text())
    assert set(settings["tuned"]) == set(FIVE) and len(settings["generic"]) == 4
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
