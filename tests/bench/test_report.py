"""The HTML report: rendered in headless Chromium, every table and image present and loaded;
a hostile results folder can make it read, load or run nothing."""

from __future__ import annotations

import base64
import html
import json
import os
import re
import shutil
import stat
from html.parser import HTMLParser
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robomodel.bench.report import build_report
from robomodel.bench.studies.forward_dynamics import StudySpec
from robomodel.bench.studies.forward_dynamics.runner import run_study
from robomodel.errors import ConfigError, DataError

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("fd")
    spec = StudySpec(
        datasets=("baxter",),
        learners=("linear", "persistence"),
        protocols=("one-step", "horizons"),
        folds=(0, 1),
        horizons=(50, 100),
    )
    run_study(spec, out, show_progress=False)
    return out


def test_report_holds_tables_figures_and_spec(results, tmp_path):
    page = build_report([results], tmp_path / "report.html").read_text()
    assert page.count("<table>") >= 2
    assert "data:image/png;base64," in page
    assert "the exact spec" in page and "machine and versions" in page
    with pytest.raises(ConfigError, match="not a results folder"):
        build_report([tmp_path], tmp_path / "x.html")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_report_renders_in_headless_chromium(results, tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    path = build_report([results], tmp_path / "report.html", title="forward dynamics")
    failed, errors = [], []
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("requestfailed", lambda request: failed.append(request.url))
            page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else 0)
            page.goto(Path(path).as_uri())
            page.wait_for_load_state("load")
            assert page.title() == "forward dynamics"
            assert page.locator("table").count() >= 2
            assert page.locator("table td").count() > 20
            images = page.locator("img")
            assert images.count() >= 1
            loaded = page.evaluate(
                "Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)"
            )
            assert loaded, "an image failed to decode"
            page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
        finally:
            browser.close()
    assert not failed and not errors
    assert (tmp_path / "report.png").stat().st_size > 10_000


# --- A hostile results folder -------------------------------------------------------------
#
# A results folder may come from someone else. Whatever it holds, the report embeds only
# regular PNG files inside it, renders results.md without anything that can act or load,
# names a malformed spec.json, and writes only the page it was asked for.

SECRET = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR-the-secret-outside-the-folder"

# Each is a way Markdown could smuggle script or a remote load into the page.
HOSTILE_MARKDOWN = {
    "javascript link": "[click](javascript:window.pwned=1)",
    "javascript link, odd case and spaces": "[click](  JaVaScRiPt:window.pwned=1 )",
    "javascript reference link": "[click][r]\n\n[r]: javascript:window.pwned=1",
    "vbscript link": "[click](vbscript:msgbox)",
    "data: html link": "[click](data:text/html;base64,PHNjcmlwdD5hbGVydCgxKTwvc2NyaXB0Pg==)",
    "remote image": "![pixel](http://127.0.0.1:9/pixel.png)",
    "remote image, https": "![pixel](https://127.0.0.1:9/pixel.png)",
    "protocol-relative image": "![pixel](//127.0.0.1:9/pixel.png)",
    "relative image": "![secret](../outside/secret.png)",
    "svg data image": "![svg](data:image/svg+xml;base64,PHN2ZyBvbmxvYWQ9ImFsZXJ0KDEpIi8+)",
    "raw script": "<script>window.pwned=1</script>",
    "raw iframe": '<iframe src="http://127.0.0.1:9/"></iframe>',
    "onerror attribute": '<img src=x onerror="window.pwned=1">',
    "svg onload": '<svg onload="window.pwned=1"><circle r="4"/></svg>',
    "style with remote url": "<style>body{background:url(http://127.0.0.1:9/bg)}</style>",
    "link stylesheet": '<link rel="stylesheet" href="http://127.0.0.1:9/x.css">',
    "meta refresh": '<meta http-equiv="refresh" content="0;url=http://127.0.0.1:9/">',
    "base href": '<base href="http://127.0.0.1:9/">',
    "script in a table cell": "| a |\n|---|\n| <script>window.pwned=1</script> |",
    "autolink javascript": "<javascript:window.pwned=1>",
}
# An autolink's URL is also its visible text, which stays (as inert text).
SHOWS_URL_AS_TEXT = {"autolink javascript"}


def _png(width: int = 2, height: int = 2) -> bytes:
    """A valid, tiny grey PNG."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    raw = b"".join(b"\x00" + b"\x80" * width for _ in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def _results_folder(root: Path, markdown: str = "# study\n\n| a | b |\n|---|---|\n| 1 | 2 |\n"):
    """A small, honest results folder: a table, a spec and one figure."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "results.md").write_text(markdown)
    spec = {
        "study": "toy",
        "spec": {"seed": 0},
        "engine": "serial",
        "jobs": 1,
        "wall_seconds": 1.5,
        "cells": {"ran": 2, "skipped": 0, "failed": []},
        "machine": {"cpu": "test", "cores": 2, "python": "3.11"},
    }
    (root / "spec.json").write_text(json.dumps(spec))
    (root / "honest.png").write_bytes(_png())
    return root


def _outside(tmp_path: Path) -> Path:
    """A folder beside the results folder holding a secret that looks like a PNG."""
    outside = tmp_path / "outside"
    outside.mkdir(exist_ok=True)
    (outside / "secret.png").write_bytes(SECRET)
    (outside / "secret.txt").write_bytes(SECRET)
    return outside


def _hostile_folder(tmp_path: Path) -> Path:
    """A results folder with every trick at once: links out, special files, hostile Markdown."""
    outside = _outside(tmp_path)
    folder = _results_folder(tmp_path / "hostile", "\n\n".join(HOSTILE_MARKDOWN.values()))
    (folder / "leak.png").symlink_to(outside / "secret.png")  # a file link leading out
    (folder / "leakdir.png").symlink_to(outside, target_is_directory=True)  # a folder link
    (folder / "door").symlink_to(outside, target_is_directory=True)
    (folder / "through.png").symlink_to(Path("door") / "secret.png")  # out through a folder link
    (folder / "absolute.png").symlink_to((outside / "secret.txt").resolve())
    (folder / "loop.png").symlink_to("loop.png")
    (folder / "fake.png").write_text("not a png at all")
    spec = json.loads((folder / "spec.json").read_text())
    spec["study"] = '<script>window.pwned=1</script><img src="http://127.0.0.1:9/s">'
    (folder / "spec.json").write_text(json.dumps(spec))
    return folder


def _snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under ``root`` (links not followed): kind, target or bytes, mode, mtime."""
    state = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            st = path.lstat()
            if path.is_symlink():
                state[str(path)] = ("link", os.readlink(path))
            elif stat.S_ISREG(st.st_mode):
                state[str(path)] = ("file", path.read_bytes(), st.st_mode, st.st_mtime_ns)
            else:
                state[str(path)] = ("other", st.st_mode, st.st_mtime_ns)
    return state


class _Tags(HTMLParser):
    """Every start tag of a page with its attributes."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str]]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, {k: v or "" for k, v in attrs}))


def _assert_inert(page: str) -> None:
    """The page can run no script and load nothing: no script-capable tag or attribute,
    links only to http(s)/mailto, images only inline, and the CSP in place."""
    parser = _Tags()
    parser.feed(page)
    allowed = {
        *("html", "head", "meta", "title", "style", "body", "section", "details", "summary"),
        *("figure", "figcaption", "h1", "h2", "h3", "h4", "h5", "h6", "p", "br", "hr", "pre"),
        *("code", "blockquote", "ul", "ol", "li", "em", "strong", "b", "i", "del", "s"),
        *("sub", "sup", "a", "img", "table", "thead", "tbody", "tfoot", "tr", "th", "td"),
    }
    # Text is escaped ("<" is "&lt;"), so each "<" opens a real tag: these look inside tags
    # only, where a results.md that *mentions* src="http..." shows it as inert text.
    assert "<script" not in page.lower()
    assert not re.search(r"<[^>]*\bsrc\s*=\s*[\"']?\s*http", page, re.I)
    assert not re.search(r"<[^>]*javascript:", page, re.I)
    metas = [attrs for tag, attrs in parser.tags if tag == "meta"]
    assert [m.get("http-equiv") for m in metas].count("Content-Security-Policy") == 1
    assert len(metas) == 3, "only the page's own meta tags (charset, CSP, referrer)"
    assert sum(tag == "style" for tag, _ in parser.tags) == 1
    for tag, attrs in parser.tags:
        assert tag in allowed, f"<{tag}> in the page"
        for name, value in attrs.items():
            assert not name.startswith("on"), f"<{tag} {name}> in the page"
            assert "javascript:" not in value.lower()
            if name == "href":
                assert value.startswith(("http:", "https:", "mailto:")), value
            if name == "src":
                assert value.startswith("data:image/"), value
            if name == "style":
                assert "url(" not in value, value
        if tag == "a" and "href" in attrs:
            assert attrs.get("rel") == "noopener noreferrer"


def test_report_page_forbids_scripts_and_remote_loads(tmp_path):
    page = build_report([_results_folder(tmp_path / "r")], tmp_path / "r.html").read_text()
    head = page[: page.index("</head>")]
    csp = re.search(r'http-equiv="Content-Security-Policy" content="([^"]+)"', head)
    assert csp, "the page carries a Content-Security-Policy"
    directives = dict(d.strip().split(" ", 1) for d in csp.group(1).split(";"))
    assert directives["default-src"] == "'none'"  # so no script-src, connect-src, frame-src
    assert directives["img-src"] == "data:"
    assert "http" not in csp.group(1) and "script" not in csp.group(1)
    assert head.index("Content-Security-Policy") < head.index("<style>"), "CSP comes first"
    _assert_inert(page)
    assert page.count('src="data:image/png;base64,') == 1


@pytest.mark.parametrize("case", sorted(HOSTILE_MARKDOWN))
def test_report_renders_hostile_markdown_inert(case, tmp_path):
    folder = _results_folder(tmp_path / "r", f"# study\n\nbefore\n\n{HOSTILE_MARKDOWN[case]}\n")
    page = build_report([folder], tmp_path / "r.html").read_text()
    _assert_inert(page)
    if case not in SHOWS_URL_AS_TEXT:
        assert "javascript:" not in page.lower() and "vbscript:" not in page
    assert "before" in page, "the rest of results.md is still shown"


def test_report_keeps_plain_links_with_noopener(tmp_path):
    markdown = "[paper](https://example.org/paper.pdf) and [mail](mailto:a@example.org)"
    page = build_report([_results_folder(tmp_path / "r", markdown)], tmp_path / "r.html")
    text = page.read_text()
    assert '<a href="https://example.org/paper.pdf" rel="noopener noreferrer">paper</a>' in text
    assert 'href="mailto:a@example.org"' in text
    _assert_inert(text)


def test_report_shows_raw_html_in_results_md_as_text(tmp_path):
    folder = _results_folder(tmp_path / "r", "| learner |\n|---|\n| <lambda> & <b>x</b> |\n")
    page = build_report([folder], tmp_path / "r.html").read_text()
    assert "&lt;lambda&gt; &amp; &lt;b&gt;x&lt;/b&gt;" in page


def test_report_embeds_no_link_leading_out_of_the_folder(tmp_path):
    folder = _hostile_folder(tmp_path)
    inner = folder / "inner.png"
    inner.symlink_to("honest.png")  # a link that stays inside the folder is fine
    skipped: list[str] = []
    page = build_report([folder], tmp_path / "r.html", skipped=skipped).read_text()
    secret = base64.b64encode(SECRET).decode()
    assert secret not in page and secret[:40] not in page
    assert page.count('src="data:image/png;base64,') == 2  # honest.png and inner.png
    for name in ("leak.png", "leakdir.png", "through.png", "absolute.png"):
        assert f"figure {name} skipped: it is a link that leads outside the folder" in page
    assert "figure loop.png skipped: it cannot be resolved" in page
    assert "figure fake.png skipped: it is not a PNG image" in page
    assert len(skipped) == 6 and all(s.startswith(f"{folder}: figure ") for s in skipped)
    _assert_inert(page)


def test_report_skips_results_md_and_spec_json_linked_from_outside(tmp_path):
    outside = _outside(tmp_path)
    (outside / "results.md").write_text("# SECRET-TABLE\n")
    (outside / "spec.json").write_text('{"study": "SECRET-STUDY"}')
    folder = tmp_path / "r"
    folder.mkdir()
    (folder / "results.md").symlink_to(outside / "results.md")
    (folder / "spec.json").symlink_to(outside / "spec.json")
    page = build_report([folder], tmp_path / "r.html").read_text()
    assert "SECRET" not in page
    assert "results.md skipped: it is a link that leads outside the folder" in page
    assert "spec.json skipped: it is a link that leads outside the folder" in page


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_report_does_not_block_on_a_fifo(tmp_path):
    folder = _results_folder(tmp_path / "r")
    os.mkfifo(folder / "pipe.png")
    (folder / "results.md").unlink()
    os.mkfifo(folder / "results.md")  # opening it for reading would wait for a writer
    page = build_report([folder], tmp_path / "r.html").read_text()
    assert "figure pipe.png skipped: it is not a regular file" in page
    assert "results.md skipped: it is not a regular file" in page


def test_report_bounds_the_size_of_what_it_reads(tmp_path, monkeypatch):
    import robomodel.bench.report.html as report  # the module that reads the limits

    folder = _results_folder(tmp_path / "r", "# big\n\n" + "| a |\n|---|\n" + "| 1 |\n" * 50)
    (folder / "big.png").write_bytes(_png(64, 64))
    monkeypatch.setattr(report, "MAX_FIGURE_BYTES", len(_png()))
    monkeypatch.setattr(report, "MAX_MARKDOWN_BYTES", 100)
    page = build_report([folder], tmp_path / "r.html").read_text()
    assert "figure big.png skipped: it holds" in page and "over the limit of" in page
    assert "results.md skipped: it holds" in page
    assert page.count('src="data:image/png;base64,') == 1  # honest.png still in
    monkeypatch.setattr(report, "MAX_SPEC_BYTES", 10)
    page = build_report([folder], tmp_path / "r.html").read_text()
    assert "spec.json skipped: it holds" in page


@pytest.mark.parametrize(
    ("field", "value", "note"),
    [
        ("wall_seconds", "1.5", "'wall_seconds' is not a number (got str)"),
        ("wall_seconds", 10**400, "'wall_seconds' is not a number (got int)"),
        ("wall_seconds", True, "'wall_seconds' is not a number (got bool)"),
        ("cells", [1, 2], "'cells' is not an object (got list)"),
        ("cells", {"ran": 1, "failed": [1, None]}, "'cells.failed' is not a list of strings"),
        ("machine", 42, "'machine' is not an object (got int)"),
        ("study", {"name": "x"}, "'study' is not a string (got dict)"),
        ("engine", ["ray"], "'engine' is not a string (got list)"),
        ("jobs", "four", "'jobs' is not a whole number (got str)"),
    ],
)
def test_report_shows_what_it_can_of_a_malformed_spec(field, value, note, tmp_path):
    folder = _results_folder(tmp_path / "r")
    spec = json.loads((folder / "spec.json").read_text())
    (folder / "spec.json").write_text(json.dumps({**spec, field: value}))
    page = build_report([folder], tmp_path / "r.html").read_text()
    assert html.escape(f"spec.json field {note}") in page
    assert "<table>" in page and "the exact spec" in page  # the rest is still shown


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "is not valid JSON"),
        ('["a", "list"]', "must hold a JSON object, not list"),
        ("3", "must hold a JSON object, not int"),
        ('{"spec": ' + "[" * 100 + "]" * 100 + "}", "nests deeper than"),
        ("[" * 100_000, "nests too deeply|is not valid JSON"),
        ('{"wall_seconds": ' + "9" * 5000 + "}", "is not valid JSON"),
        (b"\xff\xfe{", "is not valid JSON"),
    ],
)
def test_report_names_an_unreadable_spec_json(content, message, tmp_path):
    folder = _results_folder(tmp_path / "r")
    path = folder / "spec.json"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(ConfigError, match=message) as error:
        build_report([folder], tmp_path / "r.html")
    assert str(path) in str(error.value)
    assert not (tmp_path / "r.html").exists()


def test_report_writes_only_where_it_is_told(tmp_path):
    outside = _outside(tmp_path)
    folder = _results_folder(tmp_path / "r")
    # A planted report.html link must be replaced, not followed.
    (folder / "report.html").symlink_to(outside / "secret.txt")
    before = _snapshot(outside)
    path = build_report([folder], folder / "report.html")
    assert _snapshot(outside) == before
    assert not path.is_symlink() and path.read_text().startswith("<!DOCTYPE html>")
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["results.md", "spec.json", "honest.png", "report.html"]
    ), "no temporary file left behind"
    with pytest.raises(ConfigError, match="is a folder"):
        build_report([folder], outside)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError, match="cannot write the report"):
        build_report([folder], tmp_path / "file" / "r.html")


def test_cli_report_lists_what_it_skipped(tmp_path):
    from typer.testing import CliRunner

    from robomodel.cli import app

    folder = _hostile_folder(tmp_path)
    out = tmp_path / "page" / "r.html"
    result = CliRunner().invoke(app, ["report", str(folder), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "skipped" in result.output and "leak.png" in result.output
    assert out.is_file() and result.exception is None
    (folder / "spec.json").write_text("[1, 2]")
    result = CliRunner().invoke(app, ["report", str(folder), "--out", str(out)])
    assert result.exit_code == 1 and "must hold a JSON object" in result.output
    assert isinstance(result.exception, SystemExit)


_FRAGMENTS = st.sampled_from(
    [
        *HOSTILE_MARKDOWN.values(),
        "# h",
        "| a | b |\n|---|---|\n| 1 | 2 |",
        "`x`",
        "*e*",
        "[l](https://example.org)",
        "![i](data:image/png;base64,AAAA)",
        "> q",
        "- i",
        "\n\n",
        "&amp;",
        "<",
        ">",
        "](",
        "[",
        "\x00",
        "\ud800",
    ]
)
_MARKDOWN = st.lists(st.one_of(_FRAGMENTS, st.text(max_size=40)), max_size=12).map("".join)
_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4)
    ),
    max_leaves=20,
)
_SPEC_KEYS = st.sampled_from(
    ["study", "spec", "engine", "jobs", "wall_seconds", "cells", "machine", "cell_seconds"]
)
_SPEC = st.dictionaries(_SPEC_KEYS, _JSON, max_size=8).map(json.dumps) | _JSON.map(json.dumps)
_PNG_BYTES = st.one_of(
    st.binary(max_size=200),
    st.binary(max_size=200).map(lambda b: b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR" + b),
    st.just(_png()),
)


def _as_bytes(value: str | bytes) -> bytes:
    return value if isinstance(value, bytes) else value.encode("utf-8", errors="surrogatepass")


@given(
    markdown=st.none() | _MARKDOWN | st.binary(max_size=300),
    spec=st.none() | _SPEC | st.binary(max_size=300),
    figures=st.dictionaries(
        st.sampled_from(["a.png", "b_c.png", ".h.png", "x.PNG"]), _PNG_BYTES, max_size=3
    ),
    links=st.sets(st.sampled_from(["leak.png", "results.md", "spec.json", "dir.png"])),
)
def test_fuzz_report_of_random_folder_content(markdown, spec, figures, links, tmp_path):
    outside = _outside(tmp_path)
    folder = tmp_path / "fuzzed"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir()
    out = tmp_path / "page" / "report.html"
    out.unlink(missing_ok=True)
    for name, content in [("results.md", markdown), ("spec.json", spec), *figures.items()]:
        if content is not None:
            (folder / name).write_bytes(_as_bytes(content))
    for name in links:
        if not os.path.lexists(folder / name):
            target = outside if name == "dir.png" else outside / "secret.txt"
            (folder / name).symlink_to(target)
    before = _snapshot(tmp_path)
    try:
        build_report([folder], out)
    except (ConfigError, DataError):
        assert not out.exists()
    else:
        page = out.read_text(encoding="utf-8")
        _assert_inert(page)
        assert base64.b64encode(SECRET).decode()[:40] not in page
    after = _snapshot(tmp_path)
    after.pop(str(out), None)
    after.pop(str(out.parent), None)
    before.pop(str(out.parent), None)
    assert after == before, "nothing but the page changed"


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_report_of_a_hostile_folder_loads_and_runs_nothing_in_headless_chromium(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    path = build_report([_hostile_folder(tmp_path)], tmp_path / "report.html")
    page_url = Path(path).as_uri()
    requests, errors = [], []
    watch = (
        "window.__violations = [];"
        "document.addEventListener('securitypolicyviolation',"
        " e => window.__violations.push(e.violatedDirective + ' ' + e.blockedURI));"
    )
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        try:
            page = browser.new_page()
            page.add_init_script(watch)
            page.on("request", lambda request: requests.append(request.url))
            page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else 0)
            page.goto(page_url)
            page.wait_for_load_state("load")
            # Click every link that would not leave the page: a live javascript: link would run.
            clicked = page.evaluate(
                "Array.from(document.querySelectorAll('a'))"
                ".filter(a => !/^(https?|mailto):/.test(a.getAttribute('href') || ''))"
                ".map(a => (a.click(), 1)).length"
            )
            assert clicked >= 3
            assert page.evaluate("typeof window.pwned") == "undefined"
            assert page.evaluate("document.scripts.length") == 0
            assert page.evaluate("window.__violations") == [], "nothing even tried to load"
            loaded = page.evaluate(
                "Array.from(document.images).filter(i => i.src)"
                ".map(i => i.src.slice(0, 22) + (i.naturalWidth > 0))"
            )
            assert loaded == ["data:image/png;base64,true"], loaded
            assert [u for u in requests if not u.startswith("data:")] == [page_url], requests
            assert errors == []
            # The CSP is live: content added later still cannot load from the network.
            page.evaluate(
                "document.body.insertAdjacentHTML('beforeend',"
                " '<img src=\"http://127.0.0.1:9/late.png\">')"
            )
            page.wait_for_function("window.__violations.length > 0")
            assert page.evaluate("window.__violations")[0].startswith("img-src http://127.0.0.1")
        finally:
            browser.close()
