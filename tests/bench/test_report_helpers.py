"""The helpers every study's report shares: numbers, record filters, Markdown, figures;
and the bench package's imports (no cycles, reports never import their study)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from robomodel.bench.report import (
    file_stem,
    first,
    fmt,
    markdown_row,
    markdown_table,
    pyplot,
    save_figure,
    select,
    values,
    write_markdown,
)

# -- fmt ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, "-"),
        (float("nan"), "-"),
        (np.float32("nan"), "-"),
        (float("inf"), "inf"),
        (-np.inf, "-inf"),
        (0.0, "0"),
        (0, "0"),
        (1.5, "1.5"),
        (0.0123, "0.0123"),
        (0.01, "0.01"),
        (0.00999, "9.99e-03"),
        (9999.0, "1e+04"),  # g rounds it up; in the fixed range it still prints as g
        (10000.0, "1.00e+04"),
        (1788, "1.79e+03"),  # an integer is a number like any other (rmrc's n_updates)
        (-2.5e-7, "-2.50e-07"),
        (np.float64(0.25), "0.25"),
    ],
)
def test_fmt_has_one_rule_for_every_study(value, text):
    assert fmt(value) == text


def test_fmt_digits_and_plain_g_notation():
    # The IK study's tables: four digits in g notation, no switch at 1e-2.
    assert fmt(0.008888, 4, fixed_range=None) == "0.008888"
    assert fmt(27560.6995, 4, fixed_range=None) == "2.756e+04"
    assert fmt(9456, 4, fixed_range=None) == "9456"
    assert fmt(0.008888, 4) == "8.888e-03"
    assert fmt(float("inf"), 4, fixed_range=None) == "inf"


def test_fmt_refuses_what_is_not_a_number():
    with pytest.raises(TypeError, match="not str"):
        fmt("0.5")


# -- record filters -------------------------------------------------------------------------

RECORDS = [
    {"learner": "ls", "metric": "nmse", "value": 0.5},
    {"learner": "ls", "metric": "nmse", "joint": "q1", "value": 0.4},
    {"learner": "gp", "metric": "nmse", "value": 0.2},
    {"learner": "gp", "metric": "fit_seconds", "value": 3.0},
    {"learner": "gp", "metric": "nmse", "joint": None, "value": 0.1},
]


def test_select_matches_every_field_in_order():
    assert select(RECORDS, learner="gp", metric="nmse") == [RECORDS[2], RECORDS[4]]
    assert select(RECORDS) == RECORDS
    assert select(RECORDS, learner="rbd") == []


def test_a_missing_field_reads_as_none():
    assert values(RECORDS, learner="ls", joint=None) == [0.5]
    assert values(RECORDS, joint="q1") == [0.4]


def test_values_and_first():
    assert values(RECORDS, metric="nmse") == [0.5, 0.4, 0.2, 0.1]
    assert first(RECORDS, learner="gp") is RECORDS[2]
    assert first(RECORDS, learner="rbd") is None
    assert first(iter(RECORDS), metric="fit_seconds") is RECORDS[3]


def test_a_field_may_be_called_records():
    rows = [{"records": 3, "value": 1.0}, {"records": 4, "value": 2.0}]
    assert values(rows, records=4) == [2.0]


# -- Markdown -----------------------------------------------------------------------------


def test_markdown_table():
    assert markdown_row(["a", 1, "-"]) == "| a | 1 | - |"
    assert markdown_table(["learner", "nMSE"], [["ls", fmt(0.5)], ["gp", fmt(None)]]) == [
        "| learner | nMSE |",
        "|---|---|",
        "| ls | 0.5 |",
        "| gp | - |",
    ]


def test_write_markdown_lines_text_and_figures(tmp_path):
    path = write_markdown(tmp_path / "new" / "results.md", ["# t", "", "body"])
    assert path.read_text() == "# t\n\nbody\n"
    write_markdown(path, ["# t"], figures=["a.png", "b.png"])
    assert path.read_text() == "# t\n\n![a.png](a.png)\n![b.png](b.png)\n\n"
    write_markdown(path, "as is")
    assert path.read_text() == "as is"
    with pytest.raises(TypeError):
        write_markdown(path, "text", figures=["a.png"])


def test_write_markdown_replaces_atomically(tmp_path):
    old = os.umask(0o022)
    try:
        path = tmp_path / "results.md"
        path.write_text("old")
        target = tmp_path / "elsewhere.md"
        target.write_text("keep")
        link = tmp_path / "link.md"
        link.symlink_to(target)
        write_markdown(path, ["new"])
        write_markdown(link, ["replaced"])
    finally:
        os.umask(old)
    assert path.read_text() == "new\n"
    assert path.stat().st_mode & 0o777 == 0o644  # the umask's mode, not mkstemp's 0600
    assert target.read_text() == "keep" and not link.is_symlink()  # the link was replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere.md", "link.md", "results.md"]


# -- figures -----------------------------------------------------------------------------


def test_pyplot_draws_without_a_display():
    plt = pyplot()
    assert plt.get_backend().lower() == "agg"


def test_save_figure_writes_what_savefig_writes_and_closes(tmp_path):
    plt = pyplot()

    def figure():
        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot([0, 1, 2], [2, 0, 1], label="x")
        ax.legend()
        return fig

    fig = figure()
    expected = io.BytesIO()
    fig.savefig(expected, format="png", dpi=80)
    path = save_figure(fig, tmp_path / "sub" / "f.png", dpi=80)
    assert path.read_bytes() == expected.getvalue()
    assert path.read_bytes().startswith(b"\x89PNG")
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in path.parent.iterdir()] == ["f.png"]  # no temporary file left


def test_save_figure_closes_the_figure_when_saving_fails(tmp_path):
    plt = pyplot()
    fig, _ = plt.subplots()
    (tmp_path / "f.png").mkdir()  # a folder in the way
    with pytest.raises(OSError):
        save_figure(fig, tmp_path / "f.png", dpi=50)
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


@pytest.mark.parametrize(
    ("dataset", "stem"),
    [("kuka", "kuka"), ("/data/run 1.csv", "run-1"), ("../x/baxter.mat", "baxter"), ("/", "data")],
)
def test_file_stem(dataset, stem):
    assert file_stem(dataset) == stem


def test_importing_the_report_package_does_not_import_matplotlib():
    code = "import sys, robomodel.bench.report; sys.exit('matplotlib' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


# -- the studies' report modules take what they show through their arguments -------------


def test_forward_dynamics_tables_and_figures_take_the_titles(tmp_path):
    from robomodel.bench.studies.forward_dynamics.figures import write_figures
    from robomodel.bench.studies.forward_dynamics.tables import render_tables

    records = [
        {"dataset": "kuka", "learner": "gp", "protocol": "one-step", "fold": f}
        | {"target": t, "metric": "nmse", "value": v}
        for f, v in enumerate([0.1, 0.3])
        for t in ("position", "velocity")
    ]
    records += [
        {"dataset": "kuka", "learner": "gp", "protocol": "horizons", "fold": 0}
        | {"target": "operational", "metric": "error_m", "horizon": h, "value": 1e-3 * h}
        for h in (1, 2)
    ]
    spec = SimpleNamespace(datasets=("kuka",), learners=("gp",))
    text = render_tables(records, spec, titles={"gp": "Gaussian process"})
    assert "| Gaussian process | 0.2 | 0.1 | 0.2 |" in text
    assert "| gp | 0.2 |" in render_tables(records, spec)  # no titles: the names
    written = write_figures(records, tmp_path, titles={"gp": "Gaussian process"})
    assert [p.name for p in written] == ["kuka_horizons.png"]


def test_report_modules_never_import_their_study():
    import grimp

    graph = grimp.build_graph("robomodel", cache_dir=None)
    studies = "robomodel.bench.studies"
    for report, study in [
        (f"{studies}.forward_dynamics.tables", f"{studies}.forward_dynamics"),
        (f"{studies}.forward_dynamics.figures", f"{studies}.forward_dynamics"),
        (f"{studies}.tracking.report", f"{studies}.tracking"),
        (f"{studies}.regression.report", f"{studies}.regression"),
        (f"{studies}.rmrc.report", f"{studies}.rmrc"),
        (f"{studies}.rmrc.report", f"{studies}.rmrc.cells"),
        (f"{studies}.adaptation.report", f"{studies}.adaptation"),
        (f"{studies}.adaptation.report", f"{studies}.adaptation.cells"),
        *[
            (f"{studies}.{name}.report", f"{studies}.{name}{module}")
            for name in ("cutting_control", "cutting_prediction", "ik_bench", "ik_study")
            for module in ("", ".cells")
        ],
        ("robomodel.bench.report", "robomodel.bench.engine"),
    ]:
        # The study is its package's __init__; its report is a module inside that package.
        assert not graph.chain_exists(importer=report, imported=study), (
            f"{report} imports {study}: "
            + " -> ".join(graph.find_shortest_chain(importer=report, imported=study) or [])
        )


def test_bench_has_no_import_cycles():
    import grimp

    graph = grimp.build_graph("robomodel", cache_dir=None)
    modules = sorted(m for m in graph.modules if m.startswith("robomodel.bench"))
    cycles = [
        f"{a} -> {b}, back: " + " -> ".join(graph.find_shortest_chain(importer=b, imported=a))
        for a in modules
        for b in sorted(graph.find_modules_directly_imported_by(a))
        if b.startswith("robomodel.bench") and graph.chain_exists(importer=b, imported=a)
    ]
    assert not cycles, "\n".join(cycles)


def test_machine_info_is_one_function():
    from robomodel.bench import engine
    from robomodel.bench.studies.forward_dynamics import runner

    assert runner.machine_info is engine.machine_info
    info = engine.machine_info()
    assert {"cpu", "cores", "python", "platform", "versions"} <= set(info)
    assert info["python"] == sys.version.split()[0]
