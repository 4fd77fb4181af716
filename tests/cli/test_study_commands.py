"""``robomodel bench NAME``: one command per registered study, the shared options declared once."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from robomodel.bench import registry
from robomodel.cli import _study, app
from robomodel.errors import ConfigError

runner = CliRunner()


def _group(*path: str) -> typer.core.TyperGroup:
    command = typer.main.get_command(app)
    for name in path:
        command = command.commands[name]
    return command


def test_bench_lists_exactly_the_registered_studies_in_order():
    assert list(_group("bench").commands) == list(registry.names())


def test_each_entry_names_its_study_class_and_that_class_has_the_name():
    for name in registry.names():
        assert registry.get(name).load().name == name


def test_an_older_command_runs_the_same_study_as_bench_name():
    for name in registry.names():
        for alias in registry.get(name).aliases:
            *group, sub = alias.split()
            old = _group(*group).commands[sub]
            new = _group("bench").commands[name]
            # Typer wraps each command's function: compare what it wraps.
            assert old.callback.__wrapped__ is new.callback.__wrapped__, alias


def test_an_unknown_study_is_refused_with_the_choices():
    with pytest.raises(ConfigError, match="unknown study 'rmcr'; choose from forward-dynamics"):
        registry.get("rmcr")


def test_every_study_command_has_the_shared_options_with_one_definition():
    shared = {"--out", "--seed", "--jobs", "--engine", "--address", "--resume", "--fail-fast"}
    for name, command in _group("bench").commands.items():
        options = {o for p in command.params for o in p.opts}
        assert shared | {"--quiet"} <= options, name
        out = next(p for p in command.params if "--out" in p.opts)
        assert Path(out.default) == Path("results") / name


class _Toy:
    """A two-cell study: records the seed it was built with."""

    name = "toy-study"

    def __init__(self, seed: int, fail: bool) -> None:
        self.seed, self.fail = seed, fail

    def spec_dict(self):
        return {"seed": self.seed}

    def cells(self):
        return [0, 1]

    def groups(self, cells):
        return [[c] for c in cells]

    def cell_label(self, cell):
        return f"toy/{cell}"

    def cell_inputs(self, cell):
        return {"seed": self.seed}

    def data_checksum(self, cell):
        return "none"

    def run_cell(self, cell):
        if self.fail and cell == 1:
            raise RuntimeError("cell 1 broke")
        return [{"cell": cell, "metric": "seed", "value": float(self.seed)}]

    def write_outputs(self, records, out, arrays):
        (out / "results.md").write_text(f"toy: {len(records)} records\n")


@pytest.fixture
def toy_app(monkeypatch):
    """A command made by study_command from a small builder, on its own Typer app."""
    monkeypatch.setattr(_study, "_COMMANDS", {})

    @_study.study_command("toy-study", seed_help="Seed of the toy.")
    def build(
        fail: bool = typer.Option(False, "--fail"),
        refuse: bool = typer.Option(False, "--refuse"),
        *,
        seed: int,
    ):
        if refuse:
            raise ConfigError("--refuse: the toy says no")
        return _Toy(seed, fail)

    toy = typer.Typer()
    toy.command("toy-study")(build)
    toy.command("other")(lambda: None)  # two commands: the group keeps its subcommand names
    return toy


def test_a_study_command_runs_the_study_the_builder_returns(toy_app, tmp_path):
    result = runner.invoke(toy_app, ["toy-study", "--out", str(tmp_path), "--seed", "7"])
    assert result.exit_code == 0, result.output
    assert "toy: 2 records" in result.output
    records = json.loads((tmp_path / "results.json").read_text())
    assert {r["value"] for r in records} == {7.0}
    # The builder saw --seed; --out, --jobs, --quiet ... are the decorator's.
    again = runner.invoke(toy_app, ["toy-study", "--out", str(tmp_path), "--seed", "7"])
    assert "2 cells were already" in again.output


def test_a_refused_setting_is_one_line_and_exit_1_before_any_cell(toy_app, tmp_path):
    result = runner.invoke(toy_app, ["toy-study", "--out", str(tmp_path / "o"), "--refuse"])
    assert result.exit_code == 1
    assert "error: --refuse: the toy says no" in result.output
    assert not (tmp_path / "o" / "results.json").exists()


def test_a_failed_cell_exits_1_after_the_others_are_written(toy_app, tmp_path):
    result = runner.invoke(toy_app, ["toy-study", "--out", str(tmp_path), "--fail"])
    assert result.exit_code == 1
    assert "1 cells failed" in result.output
    assert "toy: 1 records" in result.output


def test_a_study_defined_twice_is_a_mistake_said_at_once(toy_app):
    with pytest.raises(ValueError, match="defined twice"):
        _study.study_command("toy-study", seed_help="")(lambda *, seed: None)
