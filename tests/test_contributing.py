"""CONTRIBUTING.md's recipes, run as they are written (the code blocks of the file itself).

The new-learner recipe's test lives beside the registry's contract test
(tests/learners/test_registry.py), which it extends.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from typer.testing import CliRunner

from robomodel import robots
from robomodel.cli import app
from robomodel.data import read

CONTRIBUTING = Path(__file__).parents[1] / "CONTRIBUTING.md"


def _python_block(recipe: str) -> str:
    """The first ```python block of the section ``## Recipe N`` that starts with ``recipe``."""
    text = CONTRIBUTING.read_text(encoding="utf-8")
    section = text.split(f"## Recipe {recipe}", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, f"CONTRIBUTING.md's recipe {recipe} has no Python block"
    return blocks[0]


def test_recipe_a_new_robot(tmp_path):
    assert "ur10" not in robots.available()
    try:
        exec(_python_block("2"), {})
        assert "ur10" in robots.available()
        # The name now works wherever a robot is named, as the registry's robots do.
        shown = CliRunner().invoke(app, ["robots", "show", "ur10"], env={"COLUMNS": "200"})
        assert shown.exit_code == 0 and "Universal Robots UR10" in shown.output
        data = tmp_path / "ur10.npz"
        args = "data generate babbling --robot ur10 --trajectories 2 --duration 0.5 --rate 50"
        made = CliRunner().invoke(app, [*args.split(), "--out", str(data), "--quiet"])
        assert made.exit_code == 0, made.output
        trajs = read(data)
        assert trajs.robot == "ur10" and trajs.n_joints == 6
    finally:
        if "ur10" in robots.available():
            robots.unregister("ur10")
    assert "ur10" not in robots.available()


def test_recipe_a_new_study(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(_python_block("3"), namespace)
    out = tmp_path / "results" / "my-study"
    records = json.loads((out / "results.json").read_text())
    assert records == [
        {"n": 10, "metric": "nmse", "value": 0.1},
        {"n": 100, "metric": "nmse", "value": 0.01},
    ]
    assert (out / "results.parquet").is_file()
    assert json.loads((out / "spec.json").read_text())["spec"] == {"sizes": [10, 100]}
    # Run again: every cell comes from the store, nothing runs.
    engine, study = namespace["engine"], namespace["MyStudy"]()
    again = engine.run(study, "results/my-study", show_progress=False)
    assert again.ran == [] and sorted(again.skipped) == ["n=10", "n=100"]
    assert again.records == records
