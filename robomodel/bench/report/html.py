"""One static HTML page from one or more results folders.

Each folder becomes a section: its tables (``results.md``, rendered from
Markdown), its figures (every PNG of the folder, embedded so the page is a
single self-contained file), what ran (cells run, skipped, failed; engine and
wall time) and the exact spec, the machine and the library versions from
``spec.json``. The page needs no server and no network.

A results folder may come from someone else, so nothing in it is trusted:

* only regular files that resolve inside the folder are read (a symlink that
  leaves it, a FIFO or a device is skipped, with a note on the page), each
  within a size limit (:data:`MAX_MARKDOWN_BYTES`, :data:`MAX_SPEC_BYTES`,
  :data:`MAX_FIGURE_BYTES`);
* a figure is embedded only if its bytes start with the PNG signature;
* ``results.md`` is rendered with raw HTML off (markdown-it, linear time on
  any input) and the result is cleaned by nh3 (Ammonia) against an allow-list
  of tags, attributes and URL schemes: links keep http, https and mailto with
  ``rel="noopener noreferrer"``, images keep only inline ``data:`` rasters;
* the page carries a Content-Security-Policy that allows no script and no
  remote load at all (only inline styles and ``data:`` images);
* a ``spec.json`` field of the wrong type is left out with a note; only
  :class:`~robomodel.errors.ConfigError` leaves :func:`build_report`;
* the page is written atomically to the path asked for, nowhere else.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import re
import stat
from collections.abc import Callable
from datetime import UTC, datetime
from functools import cache
from pathlib import Path
from typing import Any

import robomodel
from robomodel.errors import ConfigError
from robomodel.files import atomic_write

__all__ = [
    "MAX_FIGURE_BYTES",
    "MAX_MARKDOWN_BYTES",
    "MAX_SPEC_BYTES",
    "build_report",
]

#: The largest PNG embedded; a bigger one is skipped with a note.
MAX_FIGURE_BYTES = 16 * 2**20
#: The most figure bytes embedded from one folder; figures past it are skipped with a note.
MAX_FOLDER_FIGURE_BYTES = 128 * 2**20
#: The largest results.md rendered (a real one is a few kB; rendering is linear in size).
MAX_MARKDOWN_BYTES = 1 * 2**20
#: The largest spec.json read.
MAX_SPEC_BYTES = 4 * 2**20
#: The deepest nesting of spec.json shown (deeper is refused: printing it would recurse).
MAX_SPEC_DEPTH = 64

#: No script, no frame, no remote anything: only the inline style sheet and data: images.
CSP = (
    "default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
    "base-uri 'none'; form-action 'none'"
)

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

_CSS = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 2rem auto; max-width: 72rem;
       padding: 0 1rem; color: #1d2430; }
h1 { font-size: 1.6rem; margin-bottom: .2rem; } h2 { border-bottom: 2px solid #d8dee8;
     padding-bottom: .2rem; margin-top: 2.5rem; } h3 { margin-top: 1.6rem; }
table { border-collapse: collapse; margin: .6rem 0 1.2rem; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #d0d7e2; padding: .25rem .55rem; text-align: right;
         white-space: nowrap; }
th { background: #eef2f8; } td:first-child, th:first-child { text-align: left; }
tr:nth-child(even) td { background: #f8fafc; }
figure { display: inline-block; margin: .5rem 1rem 1rem 0; vertical-align: top; }
figure img { max-width: 34rem; border: 1px solid #e3e8ef; }
figcaption { font-size: .85rem; color: #5b6577; }
details pre { background: #f5f7fa; padding: .8rem; overflow-x: auto; font-size: .8rem; }
.meta { color: #5b6577; font-size: .9rem; } .failed { color: #b3261e; }
"""

# What Markdown tables and prose need, and nothing that can act or load.
_TAGS = {
    *(f"h{i}" for i in range(1, 7)),
    *("table", "thead", "tbody", "tfoot", "tr", "th", "td", "caption"),
    *("p", "br", "hr", "pre", "code", "blockquote", "ul", "ol", "li"),
    *("em", "strong", "b", "i", "del", "s", "sub", "sup", "a", "img"),
}
_ATTRIBUTES = {
    "a": {"href", "title"},
    "img": {"src", "alt", "title"},
    "th": {"style"},  # markdown-it writes a column's alignment as style="text-align:..."
    "td": {"style"},
    "ol": {"start"},
}
_CLEAN_CONTENT_TAGS = {"script", "style", "iframe", "object", "embed", "noscript", "template"}
_LINK_SCHEMES = ("http:", "https:", "mailto:")
_DATA_IMAGE = re.compile(r"data:image/(png|jpeg|gif|webp);base64,[A-Za-z0-9+/=\s]*\Z", re.I)


class _Skipped(Exception):
    """A file of the folder that the report does not read, and why (shown as a note)."""


def _keep_attribute(tag: str, name: str, value: str) -> str | None:
    """nh3's last word on an attribute: links to http(s)/mailto only, images inline only."""
    url = value.strip().lower()
    if tag == "a" and name == "href":
        return value if url.startswith(_LINK_SCHEMES) else None
    if tag == "img" and name == "src":
        return value if _DATA_IMAGE.match(value.strip()) else None
    return value


@cache
def _cleaner() -> Any:
    """The nh3 sanitiser (immutable, so built once)."""
    import nh3

    return nh3.Cleaner(
        tags=_TAGS,
        clean_content_tags=_CLEAN_CONTENT_TAGS,
        attributes=_ATTRIBUTES,
        attribute_filter=_keep_attribute,
        url_schemes={"http", "https", "mailto", "data"},
        url_relative="deny",  # the page stands alone: a relative URL could only reach local files
        filter_style_properties={"text-align"},
        link_rel="noopener noreferrer",
        strip_comments=True,
    )


@cache
def _markdown() -> Any:
    """CommonMark with tables and raw HTML off: our tables are data, not markup.

    markdown-it is linear on any input (Python-Markdown is quadratic on some,
    e.g. ``"[a]("`` repeated: a hostile results.md could hang the report).
    """
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    # Every link becomes an element and nh3 alone judges its URL: a refused URL is then
    # dropped from the page, where markdown-it's own check would leave its text in place.
    md.validateLink = lambda url: True
    return md


def _markdown_to_html(text: str) -> str:
    """Markdown to HTML that cannot act: rendered without raw HTML, then sanitised by nh3."""
    return str(_cleaner().clean(_markdown().render(text)))


def _read_inside(root: Path, path: Path, limit: int) -> bytes:
    """The bytes of ``path`` if it is a regular file inside ``root`` of at most ``limit`` bytes.

    Raises :class:`_Skipped` saying why not. The file checked is the file read:
    it is opened without following a final symlink and without blocking, and
    its identity is compared with the one checked.
    """
    try:
        real = path.resolve(strict=True)
    except (OSError, RuntimeError) as err:  # RuntimeError: a symlink loop (Python < 3.13)
        raise _Skipped(f"it cannot be resolved ({err})") from err
    if not real.is_relative_to(root):
        raise _Skipped("it is a link that leads outside the folder")
    try:
        checked = os.stat(real, follow_symlinks=False)
    except OSError as err:
        raise _Skipped(f"it cannot be read ({err.strerror})") from err
    if not stat.S_ISREG(checked.st_mode):
        raise _Skipped("it is not a regular file")
    if checked.st_size > limit:
        raise _Skipped(f"it holds {checked.st_size} bytes, over the limit of {limit}")
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(real, flags | getattr(os, "O_BINARY", 0))
    except OSError as err:
        raise _Skipped(f"it cannot be read ({err.strerror})") from err
    with os.fdopen(fd, "rb") as fh:
        opened = os.fstat(fh.fileno())
        if (opened.st_dev, opened.st_ino) != (checked.st_dev, checked.st_ino):
            raise _Skipped("it changed while being read")
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise _Skipped(f"it grew past the limit of {limit} bytes")
    return data


def _figure(name: str, data: bytes) -> str:
    """One embedded PNG with its file name (underscores as spaces) as caption."""
    encoded = base64.b64encode(data).decode()
    caption = html.escape(Path(name).stem.replace("_", " "))
    return (
        f'<figure><img alt="{caption}" src="data:image/png;base64,{encoded}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def _figures(root: Path, notes: list[str]) -> str:
    """Every PNG of the folder that passes the checks, embedded; the others noted."""
    try:
        paths = sorted(p for p in root.iterdir() if p.name.endswith(".png"))
    except OSError as err:
        raise ConfigError(f"cannot list the results folder {root}: {err.strerror}") from err
    figures, budget = [], MAX_FOLDER_FIGURE_BYTES
    for path in paths:
        try:
            data = _read_inside(root, path, min(MAX_FIGURE_BYTES, budget))
            if not (data.startswith(_PNG_SIGNATURE) and data[12:16] == b"IHDR"):
                raise _Skipped("it is not a PNG image")
        except _Skipped as why:
            notes.append(f"figure {path.name} skipped: {why}")
            continue
        budget -= len(data)
        figures.append(_figure(path.name, data))
    return "<h3>Figures</h3>" + "".join(figures) if figures else ""


def _depth(value: Any) -> int:
    """How deeply lists and objects nest in a JSON value (iterative: no recursion to exhaust)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict):
            item = list(item.values())
        if isinstance(item, list):
            deepest = max(deepest, level)
            stack.extend((child, level + 1) for child in item)
    return deepest


def _load_spec(root: Path, notes: list[str]) -> dict[str, Any]:
    """The folder's spec.json as an object ({} when absent or skipped with a note)."""
    path = root / "spec.json"
    if not os.path.lexists(path):
        return {}
    try:
        raw = _read_inside(root, path, MAX_SPEC_BYTES)
    except _Skipped as why:
        notes.append(f"spec.json skipped: {why}")
        return {}
    try:
        meta = json.loads(raw)
    except RecursionError as err:
        raise ConfigError(f"{path} nests too deeply to read") from err
    except ValueError as err:  # also bad UTF-8 and over-long integers
        raise ConfigError(f"{path} is not valid JSON: {err}") from err
    if not isinstance(meta, dict):
        raise ConfigError(f"{path} must hold a JSON object, not {type(meta).__name__}")
    if _depth(meta) > MAX_SPEC_DEPTH:
        raise ConfigError(f"{path} nests deeper than {MAX_SPEC_DEPTH} levels")
    return meta


def _field(
    meta: dict[str, Any], name: str, ok: Callable[[Any], bool], want: str, notes: list[str]
) -> Any:
    """``meta[name]`` if present and ``ok``; else None, noting a wrong type."""
    if name not in meta:
        return None
    value = meta[name]
    if ok(value):
        return value
    notes.append(f"spec.json field {name!r} is not {want} (got {type(value).__name__}): not shown")
    return None


def _is_number(value: Any) -> bool:
    """A finite JSON number (bool is not one; a huge integer is not finite as a float)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _is_count(value: Any) -> bool:
    """A non-negative whole number."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _facts(meta: dict[str, Any], notes: list[str]) -> tuple[str, list[str]]:
    """The line of what ran (engine, wall time, cells, machine) and the failed cells."""
    engine = _field(meta, "engine", lambda v: isinstance(v, str), "a string", notes)
    jobs = _field(meta, "jobs", _is_count, "a whole number", notes)
    wall = _field(meta, "wall_seconds", _is_number, "a number", notes)
    cells = _field(meta, "cells", lambda v: isinstance(v, dict), "an object", notes) or {}
    machine = _field(meta, "machine", lambda v: isinstance(v, dict), "an object", notes) or {}
    failed = cells.get("failed") or []
    if not (isinstance(failed, list) and all(isinstance(f, str) for f in failed)):
        notes.append("spec.json field 'cells.failed' is not a list of strings: not shown")
        failed = []

    def count(key: str) -> str:
        value = cells.get(key, "?")
        return str(value) if _is_count(value) or value == "?" else "?"

    facts = [
        f"engine {engine} with {jobs if jobs is not None else 1} worker(s)" if engine else "",
        f"wall time {wall:.1f} s" if wall is not None else "",
        f"cells run {count('ran')}, skipped (already done) {count('skipped')}" if cells else "",
        f"on {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores, "
        f"Python {machine.get('python', '?')}"
        if machine
        else "",
    ]
    return "; ".join(f for f in facts if f), failed


def _tables(root: Path, notes: list[str]) -> str:
    """results.md rendered and sanitised ('' when absent or skipped with a note)."""
    path = root / "results.md"
    if not os.path.lexists(path):
        return ""
    try:
        raw = _read_inside(root, path, MAX_MARKDOWN_BYTES)
    except _Skipped as why:
        notes.append(f"results.md skipped: {why}")
        return ""
    return _markdown_to_html(raw.decode("utf-8", errors="replace"))


def _section(folder: Path, skipped: list[str]) -> str:
    """One folder's section: heading, what ran, notes, tables, figures, spec and machine.

    Each note (what was skipped and why) is also appended to ``skipped``, as ``folder: note``.
    """
    root = folder.resolve()
    if not any(os.path.lexists(root / name) for name in ("results.md", "spec.json")):
        raise ConfigError(f"{folder} holds no results.md or spec.json: not a results folder")
    notes: list[str] = []
    meta = _load_spec(root, notes)
    study = _field(meta, "study", lambda v: isinstance(v, str), "a string", notes) or folder.name
    facts, failed = _facts(meta, notes)
    tables, figures = _tables(root, notes), _figures(root, notes)
    parts = [f"<section><h2>{html.escape(study)}: {html.escape(str(folder))}</h2>"]
    parts.append(f'<p class="meta">{html.escape(facts)}</p>')
    if failed:
        parts.append(f'<p class="failed">failed cells: {html.escape(", ".join(failed))}</p>')
    parts += [f'<p class="failed">{html.escape(note)}</p>' for note in notes]
    parts += [tables, figures]
    if meta:
        spec = json.dumps(meta.get("spec", {}), indent=1)
        machine = meta.get("machine")  # a wrong type was noted by _facts
        versions = json.dumps(machine if isinstance(machine, dict) else {}, indent=1)
        parts.append(
            "<details><summary>the exact spec</summary>"
            f"<pre>{html.escape(spec)}</pre></details>"
            "<details><summary>machine and versions</summary>"
            f"<pre>{html.escape(versions)}</pre></details>"
        )
    parts.append("</section>")
    skipped.extend(f"{folder}: {note}" for note in notes)
    return "\n".join(p for p in parts if p)


def _write_atomic(out: Path, text: str) -> None:
    """Write ``text`` to ``out`` through a fresh temporary file beside it, then rename.

    The temporary file is created exclusively (a planted file or symlink of
    that name cannot redirect the write), and renaming replaces ``out`` itself,
    never what a symlink at ``out`` points to.
    """
    try:
        with atomic_write(out) as fh:
            # errors="replace": a file name that is not valid UTF-8 must not stop the page
            fh.write(text.encode("utf-8", errors="replace"))
    except OSError as err:
        raise ConfigError(f"cannot write the report to {out}: {err.strerror or err}") from err


def build_report(
    folders: list[Path],
    out: Path,
    title: str | None = None,
    skipped: list[str] | None = None,
) -> Path:
    """Write one self-contained HTML page for ``folders`` to ``out``; returns ``out``.

    Files of a folder that are not safe to read (links leading out, special
    files, oversized, not PNG) and spec.json fields of the wrong type are left
    out with a note on the page; the notes are appended to ``skipped`` too when
    it is given (the CLI prints them). Raises :class:`ConfigError` for a path
    that is not a results folder, a spec.json that is not a JSON object and an
    ``out`` that cannot be written.
    """
    if not folders:
        raise ConfigError("give at least one results folder")
    for folder in folders:
        if not Path(folder).is_dir():
            raise ConfigError(f"{folder} is not a folder")
    notes: list[str] = []
    sections = [_section(Path(f), notes) for f in folders]
    title = title or "robomodel results"
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    page = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
        '<meta name="referrer" content="no-referrer">'
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{html.escape(title)}</h1>"
        f'<p class="meta">robomodel {robomodel.__version__}, made {stamp}</p>'
        + "\n".join(sections)
        + "</body></html>\n"
    )
    out = Path(out)
    if out.is_dir():
        raise ConfigError(f"--out {out} is a folder: give the HTML file's path")
    _write_atomic(out, page)
    if skipped is not None:
        skipped.extend(notes)
    return out
