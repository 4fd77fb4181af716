"""The cutting-control bench: categories, paired trials, records, files, errors, engine."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.bench.engine import run
from robomodel.bench.studies import cutting_control
from robomodel.bench.studies.cutting_control import (
    DEEPMPC_GUARD,
    METRICS,
    CuttingControlSpec,
    CuttingControlStudy,
    fixed_saw_cut,
    haptic_categories,
    hardest_classes,
    run_cutting_control,
)
from robomodel.cli import app
from robomodel.control.stiffness import StiffnessParams
from robomodel.envs.cutting import CONTROL_CLASSES, sample_items
from robomodel.errors import ConfigError, RobomodelError

SMALL_GRID = {"cut_rate": (0.01, 0.015, 0.06), "saw_speed": (0.12,), "stiffness": (800.0,)}
FIVE = ["tofu", "butter", "tomato", "lemon", "potato"]
# One candidate: the tuning is quick, every setting is this one.
ONE = {"cut_rate": (0.015,), "saw_speed": (0.12,), "stiffness": (800.0,)}
TINY = CuttingControlSpec(trials=1, classes=tuple(FIVE), items_per_class=1, grid=ONE)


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


def _small_spec() -> CuttingControlSpec:
    return CuttingControlSpec(
        seed=0, trials=2, classes=tuple(FIVE), items_per_class=1, grid=SMALL_GRID
    )


def test_a_second_run_takes_every_cell_from_the_store(small_run):
    out, recs = small_run
    md, settings = (out / "results.md").read_bytes(), (out / "settings.json").read_bytes()
    study = CuttingControlStudy(_small_spec())
    again = run(study, out, show_progress=False)
    assert again.ran == [] and not again.failed
    assert again.skipped == [c.label for c in study.cells()]
    assert again.records == recs
    assert (out / "results.md").read_bytes() == md
    assert (out / "settings.json").read_bytes() == settings  # rebuilt from the cells' arrays
    assert study._memo == {}  # nothing was tuned again


def test_cells_are_paired_and_tune_each_setting_once():
    study = CuttingControlStudy(TINY)
    cells = study.cells()
    assert len(cells) == 4 * len(FIVE) and len(study.groups(cells)) == len(FIVE)
    assert study.cell_inputs(cells[0]) == study.cell_inputs(cells[1]) != {}
    # A saw-guarded cell of its own gives the records it gives after the stiffness cells
    # (its items and noise come from its class's generators, not from a shared stream).
    alone = CuttingControlStudy(TINY).run_cell(cutting_control.Cell("lemon", "saw-guarded"))
    for c in ("generic", "saw-guarded"):
        study.run_cell(cutting_control.Cell("lemon", c))
    after = study.run_cell(cutting_control.Cell("lemon", "saw-guarded"))
    assert after.records == alone.records
    assert set(study._memo) == {"generic"}
    assert alone.arrays["generic"].tolist() == [0.015, 0.12, 800.0, 800.0]
    # A model changes only the DeepMPC cells' keys: the others are reused.
    with_model = CuttingControlStudy(CuttingControlSpec(**{**TINY.to_dict(), "model": "x.npz"}))
    assert study.cell_inputs(cells[0]) == with_model.cell_inputs(cells[0])
    assert with_model.data_checksum(cells[0]) == ""


class _TwoClasses(CuttingControlStudy):
    """The cells of the first two classes only: two groups, so Ray runs two workers."""

    def cells(self):
        return [c for c in super().cells() if c.material in FIVE[:2]]


class _BrokenKnife(_TwoClasses):
    """Two classes of the study, with the sawing cut of the first class failing."""

    broken = True

    def _cut(self, controller, items, heights, ci, i, warmup):
        if ci == 0 and self.broken:
            raise RuntimeError("the knife broke")
        return super()._cut(controller, items, heights, ci, i, warmup)


def test_a_failing_cell_does_not_stop_the_others(tmp_path, monkeypatch):
    first = run(_BrokenKnife(TINY), tmp_path, show_progress=False)
    assert list(first.failed) == ["tofu/saw-guarded"]
    assert len(first.ran) == 4 * 2 - 1
    md = (tmp_path / "results.md").read_text()
    tofu = next(line for line in md.splitlines() if line.startswith("| tofu | "))
    assert tofu.endswith(" | - |") and tofu.count(" - ") == 1  # saw-guarded's column only
    again = run(_TwoClasses(TINY), tmp_path, show_progress=False)
    assert again.ran == ["tofu/saw-guarded"] and not again.failed
    assert len(again.records) == 4 * 2 * len(METRICS)

    def broken(*args, **kwargs):
        raise RuntimeError("the tuning broke")

    # Every cell tunes the generic setting first: here they all fail at once.
    monkeypatch.setattr(cutting_control.cells, "_tune_generic", broken)
    with pytest.raises(RobomodelError, match=r"20 cutting-control cells failed.*tuning broke"):
        run_cutting_control(tmp_path / "other", **TINY.to_dict())


def test_ray_gives_the_local_records(tmp_path, ray_runtime):
    local = run(_TwoClasses(TINY), tmp_path / "local", show_progress=False)
    ray = run(_TwoClasses(TINY), tmp_path / "ray", engine="ray", jobs=2,
              show_progress=False)  # fmt: skip
    assert ray.records == local.records and not ray.failed
    md = [(tmp_path / e / "results.md").read_text() for e in ("local", "ray")]
    assert md[0] == md[1]
    settings = [json.loads((tmp_path / e / "settings.json").read_text()) for e in ("local", "ray")]
    for s in settings:  # the tuning's wall time differs
        s.pop("tuning_seconds")
    assert settings[0] == settings[1]


def test_the_command_runs_on_the_engine(tmp_path, monkeypatch):
    monkeypatch.setattr(cutting_control.spec, "TUNING_GRID", ONE)  # the command has no --grid
    out = tmp_path / "cli"
    args = ["bench", "cutting-control", "--out", str(out), "--classes", ",".join(FIVE),
            "--trials", "1", "--tuning-items", "1", "--jobs", "1", "--engine", "local",
            "--fail-fast", "--quiet"]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "| potato |" in res.output
    spec = json.loads((out / "spec.json").read_text())
    assert spec["study"] == "cutting-control" and spec["spec"]["classes"] == FIVE
    assert spec["cells"]["ran"] == 4 * len(FIVE) and spec["machine"]["cores"]
    again = CliRunner().invoke(app, [*args, "--resume"])
    assert again.exit_code == 0
    assert json.loads((out / "spec.json").read_text())["cells"]["skipped"] == 4 * len(FIVE)


def test_a_bare_class_name_is_one_class_not_its_letters():
    with pytest.raises(ConfigError, match="at least 5 classes"):
        CuttingControlSpec(classes="tofu")
