"""The import stack (pyproject.toml's import-linter contracts) holds, and the contracts can fail."""

import copy
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("importlinter")

import grimp  # installed with import-linter
from importlinter import api
from importlinter.contracts.acyclic_siblings import AcyclicSiblingsContract
from importlinter.contracts.layers import LayersContract

ROOT = Path(__file__).resolve().parents[1]
CONTRACTS = {"layers": LayersContract, "acyclic_siblings": AcyclicSiblingsContract}


def test_imports_run_down_the_stack_without_cycles():
    # lint-imports itself, so that a failure prints its report: who imports what, and where.
    run = subprocess.run(
        [
            sys.executable,
            "-c",
            "from importlinter.cli import lint_imports_command; lint_imports_command()",
            "--no-cache",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if run.returncode != 0:
        pytest.fail(f"lint-imports found broken contracts:\n{run.stdout}\n{run.stderr}")


@pytest.fixture(scope="module")
def robomodel_graph() -> grimp.ImportGraph:
    return grimp.build_graph("robomodel", cache_dir=None)


def _kept(graph: grimp.ImportGraph) -> dict[str, bool]:
    """Whether each contract of pyproject.toml holds on ``graph``, by contract id."""
    config = api.read_configuration(str(ROOT / "pyproject.toml"))
    kept = {}
    for options in config["contracts_options"]:
        options = dict(options)
        contract = CONTRACTS[options.pop("type")](
            name=options.pop("name"),
            session_options=config["session_options"],
            contract_options=options,
        )
        kept[options["id"]] = contract.check(graph, verbose=False).kept
    return kept


def test_every_module_is_in_the_graph(robomodel_graph):
    # A folder without __init__.py would be a namespace package that the contracts never see.
    package = ROOT / "robomodel"
    for path in package.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        assert name in robomodel_graph.modules, f"{path} is not a module of the graph"


@pytest.mark.parametrize(
    ("importer", "imported", "broken"),
    [
        # Upward: a controller reading data collection (which imports control: a cycle too),
        # an env reading a controller.
        ("robomodel.control.rmrc", "robomodel.collect.tasks", {"layers", "acyclic"}),
        ("robomodel.envs.tracking", "robomodel.control.base", {"layers"}),
        # Independent siblings: a learner that knows a robot, data that knows a learner.
        ("robomodel.learners.xcsf", "robomodel.robots.robot", {"layers"}),
        ("robomodel.data.io", "robomodel.learners.linear", {"layers"}),
        # errors is the bottom.
        ("robomodel.errors", "robomodel.threads", {"layers"}),
        # Within one package: rmrc imports base, the engine its store; not the other way too.
        ("robomodel.control.base", "robomodel.control.rmrc", {"acyclic"}),
        ("robomodel.bench.store", "robomodel.bench.engine", {"acyclic"}),
    ],
)
def test_a_forbidden_import_breaks_a_contract(robomodel_graph, importer, imported, broken):
    assert _kept(robomodel_graph) == {"layers": True, "acyclic": True}
    graph = copy.deepcopy(robomodel_graph)
    graph.add_import(importer=importer, imported=imported)
    assert {name for name, kept in _kept(graph).items() if not kept} == broken


def test_a_new_top_level_module_must_be_placed_in_a_layer(robomodel_graph):
    graph = copy.deepcopy(robomodel_graph)
    graph.add_module("robomodel.unplaced")
    assert not _kept(graph)["layers"]
