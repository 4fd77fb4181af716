"""One vocabulary on the command line: one name per concept, shared option definitions.

These tests walk every command of the ``robomodel`` app (the Click command tree
Typer builds) and read each option's names, help and bounds, so a command added
later is checked without naming it here.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer
from typer.core import TyperArgument, TyperOption
from typer.testing import CliRunner

from robomodel.cli import app
from robomodel.cli._common import MAX_SEED

runner = CliRunner()


@dataclass(frozen=True)
class Concept:
    """A concept of the command line: its one name, the old spellings kept as hidden
    aliases for one release, and the other spellings a command might reach for."""

    name: str
    aliases: tuple[str, ...] = ()
    others: tuple[str, ...] = ()


# What a user types for each concept. ``others`` lists the names that must not appear
# (beside ``name``) for the same thing; an alias may appear only on a hidden option of a
# command that also has ``name``. What to compare keeps one name per kind of thing:
# learners, sequence models, controllers and IK solvers are different kinds.
CONCEPTS = {
    "output": Concept("--out", others=("--output", "--output-dir", "--out-dir", "--outdir")),
    "seed": Concept("--seed", others=("--random-state", "--rng", "--seeds")),
    "workers": Concept(
        "--jobs",
        aliases=("--workers",),
        others=("--workers", "--processes", "--n-jobs", "--num-workers", "--cpus"),
    ),
    "engine": Concept("--engine", others=("--backend", "--executor")),
    "ray address": Concept("--address", others=("--ray-address", "--cluster")),
    "resume": Concept("--resume", others=("--restart", "--continue")),
    "progress": Concept("--quiet", others=("--silent", "--no-progress", "--progress")),
    "study spec": Concept("--spec", others=("--config", "--spec-file")),
    "folds": Concept("--folds", others=("--n-folds", "--num-folds")),
    "epochs": Concept("--epochs", aliases=("--max-epochs",), others=("--max-epochs",)),
    "sampling rate": Concept("--rate", others=("--rate-hz", "--hz", "--frequency")),
    "learners": Concept("--learners", others=("--methods", "--estimators", "--regressors")),
    "sequence models": Concept("--models", others=("--predictors",)),
    "controllers": Concept("--controllers", others=("--policies",)),
    "ik solvers": Concept("--solvers", others=("--ik-solvers",)),
}
# The robot's options belong to the change that lets every command take a registry name
# or a URDF path; its one name is --robot, with --arm kept hidden for one release.
ROBOT = Concept(
    "--robot", aliases=("--arm", "--simulate"), others=("--arm", "--simulate", "--urdf")
)

# Options that mean the same in every command that has them: one definition, one help.
SHARED = ("--jobs", "--engine", "--address", "--resume", "--fail-fast", "--quiet", "--folds")


def _commands(command: Any = None, path: tuple[str, ...] = ()) -> list[tuple[str, Any]]:
    """Every leaf command as ("bench regression", command), depth first."""
    command = command or typer.main.get_command(app)
    if hasattr(command, "commands"):
        return [
            found
            for name, sub in sorted(command.commands.items())
            for found in _commands(sub, (*path, name))
        ]
    return [(" ".join(path), command)]


def _options(command: Any) -> list[TyperOption]:
    return [p for p in command.params if isinstance(p, TyperOption)]


def _names(option: TyperOption) -> list[str]:
    """The long names an option answers to (``--resume/--no-resume`` counts as --resume)."""
    return [n for n in option.opts if n.startswith("--")]


def _benchmarks() -> list[tuple[str, Any]]:
    return [(path, cmd) for path, cmd in _commands() if "bench" in path.split()]


def _misnamed(concepts: list[Concept], commands: list[tuple[str, Any]] | None = None) -> list[str]:
    """Each use of another spelling for a concept, as "command: --x names what is --y
    elsewhere"."""
    problems = []
    for path, command in commands or _commands():
        visible = {n for o in _options(command) if not o.hidden for n in _names(o)}
        for option in _options(command):
            for name in _names(option):
                for concept in concepts:
                    if name not in concept.others:
                        continue
                    if name in concept.aliases and option.hidden and concept.name in visible:
                        continue  # an old spelling, hidden, beside the one name
                    problems.append(f"{path}: {name} names what is {concept.name} elsewhere")
    return problems


def test_every_concept_has_one_name():
    assert _misnamed(list(CONCEPTS.values())) == []


def test_the_robot_is_named_robot_everywhere():
    assert _misnamed([ROBOT]) == []


def test_the_vocabulary_test_sees_a_second_name(monkeypatch):
    """The check itself: a visible --workers, or a hidden one without --jobs, is caught."""
    commands = _commands()
    bench = dict(commands)["ik bench"]
    assert _misnamed([CONCEPTS["workers"]], commands) == []
    old = next(o for o in _options(bench) if "--workers" in o.opts)
    monkeypatch.setattr(old, "hidden", False)  # the old name shown in --help
    assert _misnamed([CONCEPTS["workers"]], commands) == [
        "ik bench: --workers names what is --jobs elsewhere"
    ]
    monkeypatch.setattr(old, "hidden", True)
    jobs = next(o for o in _options(bench) if "--jobs" in o.opts)
    monkeypatch.setattr(jobs, "opts", ["--processes"])  # a third name, and --workers alone
    assert len(_misnamed([CONCEPTS["workers"]], commands)) == 2


def test_shared_options_have_one_help_text_and_one_range():
    """--jobs, --engine, --quiet ... are declared once (robomodel.cli._common) and reused."""
    helps: dict[str, dict[str, set[str]]] = {}
    for path, command in _commands():
        for option in _options(command):
            for name in _names(option):
                if name in SHARED and not option.hidden:
                    helps.setdefault(name, {}).setdefault(option.help or "", set()).add(path)
                if name == "--seed":
                    assert (option.min, option.max) == (0, MAX_SEED), (path, option.min)
                if name == "--jobs":
                    assert option.min == 1, path
    differing = {name: texts for name, texts in helps.items() if len(texts) > 1}
    assert differing == {}
    assert {"--jobs", "--quiet", "--engine"} <= set(helps)


def test_every_benchmark_has_quiet_out_and_seed_and_writes_under_results_by_default():
    folders: dict[Path, str] = {}
    studies: set[object] = set()  # an older command that runs a study: the same function
    for path, command in _benchmarks():
        if command.callback.__wrapped__ in studies:
            continue
        studies.add(command.callback.__wrapped__)
        by_name = {n: o for o in _options(command) for n in _names(o) if not o.hidden}
        missing = {"--quiet", "--out", "--seed"} - set(by_name)
        assert not missing, f"{path} lacks {sorted(missing)}"
        out = by_name["--out"]
        assert not out.required, f"{path}: --out should default to a folder under results/"
        default = Path(out.default)
        assert default.parent == Path("results"), (path, default)
        assert default not in folders, f"{path} and {folders.get(default)} share {default}"
        folders[default] = path
    assert len(folders) >= 9  # the nine studies, wherever they are in the tree


def test_a_bare_benchmark_prints_its_help_instead_of_starting_a_run():
    for path, _ in _benchmarks():
        result = runner.invoke(app, path.split(), terminal_width=200)
        assert result.exit_code == 2, (path, result.output)
        assert "Usage:" in result.output and "--out" in result.output, path


def test_help_has_no_literal_percent_pair_and_nothing_is_left_without_help():
    empty, doubled = [], []
    for path, command in _commands():
        if not (command.help or "").strip():
            empty.append(path)
        doubled += [path] * ("%%" in (command.help or ""))
        for param in command.params:
            if getattr(param, "hidden", False) or not isinstance(
                param, TyperOption | TyperArgument
            ):
                continue
            text = getattr(param, "help", None) or ""
            if not text.strip():
                empty.append(f"{path} {param.opts[0]}")
            doubled += [f"{path} {param.opts[0]}"] * ("%%" in text)
        shown = runner.invoke(app, [*path.split(), "--help"], terminal_width=200)
        assert shown.exit_code == 0, (path, shown.output)
        doubled += [f"{path} --help"] * ("%%" in shown.output)
    assert empty == [] and doubled == []


def test_version_prints_the_installed_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"robomodel {importlib.metadata.version('robomodel')}"


def test_help_names_the_options_that_exist():
    """A help text that cites an option (``--map``) names one of the command's options, or
    one of another command it refers to."""
    import re

    everywhere = {n for _, c in _commands() for o in _options(c) for n in _names(o)}
    everywhere |= {s for _, c in _commands() for o in _options(c) for s in o.secondary_opts}
    everywhere |= {"--help", "--version"}
    cited = []
    for path, command in _commands():
        texts = [command.help or ""] + [getattr(p, "help", None) or "" for p in command.params]
        for text in texts:
            cited += [(path, n) for n in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", text)]
    assert sorted({(p, n) for p, n in cited if n not in everywhere}) == []
