"""The study registry's generated page (docs/studies.md is current, links real pages, and
the generator replaces only what lies between its markers), and CONTRIBUTING.md's recipe
for a new study: its registry entry and its command, run as written.

That every registered study has its command, and its older commands run the same study, is
tested with the commands (tests/cli/test_study_commands.py).
"""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from robomodel.bench import registry
from robomodel.cli import _study
from robomodel.errors import ConfigError

DOCS = Path(__file__).parents[2] / "docs"


def test_the_docs_table_is_current() -> None:
    assert registry.markdown_table() in (DOCS / "studies.md").read_text(), (
        "docs/studies.md is stale: run `python -m robomodel.bench.registry --update "
        "docs/studies.md`"
    )


def test_the_table_names_every_study_its_older_commands_and_a_page_that_exists() -> None:
    table = registry.markdown_table()
    rows = table.splitlines()[2:]
    assert len(rows) == len(registry.names())
    for name, row in zip(registry.names(), rows, strict=True):
        entry = registry.get(name)
        assert row.startswith(f"| `robomodel bench {name}`")
        for alias in entry.aliases:
            assert f"`robomodel {alias}`" in row
        assert f"]({entry.docs})" in row and (DOCS / entry.docs).is_file()


def test_update_replaces_only_the_generated_table(tmp_path: Path) -> None:
    page = tmp_path / "studies.md"
    page.write_text(
        f"# Intro kept\n\n{registry._BEGIN}\n| an old | table |\n{registry._END}\n\nTail kept.\n"
    )
    registry._update(str(page))
    text = page.read_text()
    assert text == (
        f"# Intro kept\n\n{registry._BEGIN}\n{registry.markdown_table()}{registry._END}"
        "\n\nTail kept.\n"
    )
    registry._update(str(page))  # a second run changes nothing
    assert page.read_text() == text


def test_update_refuses_a_page_without_the_markers(tmp_path: Path) -> None:
    page = tmp_path / "studies.md"
    page.write_text("# No markers\n")
    with pytest.raises(ConfigError, match="no generated-table markers"):
        registry._update(str(page))
    assert page.read_text() == "# No markers\n"


# ------------------------------------------------------------------ the new-study recipe
CONTRIBUTING = Path(__file__).parents[2] / "CONTRIBUTING.md"


def _recipe_blocks() -> list[str]:
    """The ```python blocks of CONTRIBUTING.md's "Recipe 3", dedented (two are in a list)."""
    text = CONTRIBUTING.read_text(encoding="utf-8")
    section = text.split("## Recipe 3", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    return [textwrap.dedent(block) for block in blocks]


def test_recipe_a_new_study_is_one_entry_and_one_builder(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(_study, "_COMMANDS", {})  # the recipe's command, on its own app
    study, entry, builder = _recipe_blocks()
    namespace: dict = {}
    exec(study, namespace)
    made = eval(entry.strip().removesuffix(","), {"_entry": registry._entry})
    assert isinstance(made, registry.StudyEntry)
    assert (made.name, made.study) == ("my-study", "robomodel.bench.studies.my_study:MyStudy")
    assert made.docs == "my-study.md" and made.aliases == ()

    exec(builder, namespace)
    assert set(_study.commands()) == {"my-study"}
    app = typer.Typer()
    app.command("my-study")(namespace["my_study_cmd"])
    app.command("other")(lambda: None)  # two commands: the group keeps its subcommand names
    out = tmp_path / "cli"
    runner = CliRunner()
    ran = runner.invoke(app, ["my-study", "--sizes", "10,1000", "--out", str(out), "--quiet"])
    assert ran.exit_code == 0, ran.output
    records = json.loads((out / "results.json").read_text())
    assert [(r["n"], r["value"]) for r in records] == [(10, 0.1), (1000, 0.001)]
    shown = runner.invoke(app, ["my-study", "--help"], env={"COLUMNS": "200"})
    assert "training size" in shown.output
    assert all(o in shown.output for o in ("--sizes", "--out", "--engine", "--resume"))
    bad = runner.invoke(app, ["my-study", "--sizes", "10,abc", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 1 and "--sizes: unknown size 'abc'" in bad.output
    assert not (tmp_path / "bad" / "results.json").exists()
