"""The cell store: a file that is not the cell it claims to be is rerun and reported, never used.

Each hostile case corrupts one finished cell's file of a tiny study, resumes,
and checks that the records equal a clean run's, that only that cell ran
again, and that the summary names it with the reason. Then the folder lock,
the worker cap and a Hypothesis fuzz of the reader.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import signal
import subprocess
import sys
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robomodel.bench import engine
from robomodel.bench.engine import CellResult, ResultStore, cell_key, run, write_json_atomic
from robomodel.bench.store import (
    LOCK_NAME,
    Rejected,
    canonical_json,
    check_arrays,
    output_lock,
)
from robomodel.errors import ConfigError


@dataclass
class TinyStudy:
    """Four one-cell groups; records of every scalar type, a diverged value, awkward floats."""

    n: int = 4
    name: str = "tiny"
    ran: list[int] = field(default_factory=list)
    extra: Callable[[int], dict] | None = None

    def spec_dict(self):
        return {"n": self.n}

    def cells(self):
        return list(range(self.n))

    def groups(self, cells):
        return [[c] for c in cells]

    def cell_label(self, cell):
        return f"tiny/{cell}"

    def cell_inputs(self, cell):
        return {}

    def data_checksum(self, cell):
        return "none"

    def run_cell(self, cell):
        self.ran.append(cell)
        value = math.inf if cell == 3 else (cell + 1) / 3
        record = {"fold": cell, "metric": "nmse", "value": value, "ok": True, "note": None}
        records = [record, {"fold": cell, "metric": "tiny", "value": -0.0, "name": "ß\u2603"}]
        if self.extra is not None:
            records[0] |= self.extra(cell)
        return records

    def write_outputs(self, records, out, arrays):
        (out / "tiny.md").write_text(f"{len(records)} records\n")


def _clean(tmp_path: Path) -> list[dict]:
    """The records of a clean run, in a folder of their own."""
    return run(TinyStudy(), tmp_path / "clean", show_progress=False).records


def _cell_file(out: Path, cell: int) -> Path:
    return out / "cells" / f"{cell_key(TinyStudy(), cell)}.json"


def _rewrite(path: Path, change: Callable[[dict], object], *, resign: bool = False) -> None:
    """Parse a cell file, change it, write it back (with a recomputed checksum if ``resign``)."""
    payload = json.loads(path.read_text())
    payload = change(payload) or payload
    if resign:
        body = {k: v for k, v in payload.items() if k != "sha256"}
        payload["sha256"] = hashlib.sha256(canonical_json(body)).hexdigest()
    path.write_text(json.dumps(payload))


def _set(name, value):
    def change(p):
        p[name] = value

    return change


def _edit_value(p):
    p["records"][0]["value"] = 0.5


def _drop_records(p):
    del p["records"]


def _replace_whole(text: str):
    return lambda path: path.write_text(text)


def _with(change, *, resign=False):
    return lambda path: _rewrite(path, change, resign=resign)


def _copy_of_cell_0(path: Path) -> None:
    path.write_bytes(_cell_file(path.parent.parent, 0).read_bytes())


def _truncate(path: Path) -> None:
    blob = path.read_bytes()
    path.write_bytes(blob[: len(blob) // 2])


def _garbage(path: Path) -> None:
    path.write_bytes(bytes(range(256)) * 4)


def _symlink_outside(path: Path) -> None:
    # The link's target is a valid copy of the very cell: still refused, and left as it was.
    outside = path.parent.parent.parent / "outside.json"
    outside.write_bytes(path.read_bytes())
    path.unlink()
    path.symlink_to(outside)


def _sparse_huge(path: Path) -> None:
    with path.open("r+b") as fh:
        fh.truncate(65 * 2**20)  # sparse: costs no disk, exceeds the 64 MiB bound


def _fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


def _nan(path: Path) -> None:
    path.write_text(re.sub(r'"value": [-+.0-9e]+', '"value": NaN', path.read_text(), count=1))


def _repeated_field(path: Path) -> None:
    text = path.read_text()
    path.write_text(text.replace('"key":', '"status": "ok", "key":', 1))


HOSTILE = {
    "swapped": (_copy_of_cell_0, "file of another cell"),
    "edited value": (_with(_edit_value), "checksum"),
    "[]": (_replace_whole("[]"), "not a JSON object"),
    "{}": (_replace_whole("{}"), "lacks the field"),
    "missing records": (_with(_drop_records), "lacks the field(s) 'records'"),
    "bad checksum": (_with(_set("sha256", "0" * 64)), "checksum"),
    "checksum not hex": (_with(_set("sha256", "abc")), "not a SHA-256"),
    "wrong key": (_with(_set("key", "0" * 24)), "checksum"),
    "wrong key re-signed": (_with(_set("key", "0" * 24), resign=True), "file of another cell"),
    "wrong label re-signed": (_with(_set("label", "tiny/0"), resign=True), "labelled 'tiny/0'"),
    "wrong study re-signed": (_with(_set("study", "other"), resign=True), "study 'other'"),
    "truncated": (_truncate, "not valid JSON"),
    "binary garbage": (_garbage, "not UTF-8"),
    "empty": (_replace_whole(""), "not valid JSON"),
    "symlink to outside": (_symlink_outside, "symbolic link"),
    "huge": (_sparse_huge, "larger than"),
    "fifo": (_fifo, "not a regular file"),
    "NaN value": (_nan, "NaN"),
    "repeated field": (_repeated_field, "repeats the field 'status'"),
    "records not objects": (_with(_set("records", [1, 2]), resign=True), "not an object"),
    "records not a list": (_with(_set("records", {"a": 1}), resign=True), "not a list"),
    "nested value": (_with(lambda p: p["records"][0].update(value=[1])), "not a string, number"),
    "string value": (
        _with(lambda p: p["records"][0].update(value="1"), resign=True),
        "not a number or null",
    ),
    "status unknown": (_with(_set("status", "done"), resign=True), "'status'"),
    "seconds negative": (_with(_set("seconds", -1.0), resign=True), "non-negative"),
    "seconds a string": (_with(_set("seconds", "fast"), resign=True), "not a number"),
    "seconds a huge integer": (_with(_set("seconds", 10**400), resign=True), "non-negative"),
    "integer beyond 64 bits": (
        _with(lambda p: p["records"][0].update(fold=2**64), resign=True),
        "beyond 64 bits",
    ),
    "number beyond a float": (_replace_whole('{"format": 1e999}'), "beyond the range"),
    "seconds true": (_with(_set("seconds", True), resign=True), "not a number"),
    "other format": (_with(_set("format", 2), resign=True), "format 1"),
    "extra field": (_with(_set("owner", "me"), resign=True), "unexpected field"),
    "label not a string": (_with(_set("label", 1), resign=True), "'label' is not a string"),
    "deep nesting": (_replace_whole("[" * 100_000 + "]" * 100_000), "nested too deeply"),
    "huge integer": (_replace_whole('{"format": ' + "9" * 5000 + "}"), "not valid JSON"),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_bad_cell_file_is_rerun_and_reported(tmp_path, case):
    corrupt, reason = HOSTILE[case]
    clean = _clean(tmp_path)
    out = tmp_path / "out"
    run(TinyStudy(), out, show_progress=False)
    corrupt(_cell_file(out, 1))
    outside = {p: p.read_bytes() for p in tmp_path.glob("*.json")}
    study = TinyStudy()
    summary = run(study, out, show_progress=False)
    assert summary.records == clean
    assert study.ran == [1] and summary.ran == ["tiny/1"]
    assert list(summary.rejected) == ["tiny/1"]
    assert reason in summary.rejected["tiny/1"]
    assert summary.warnings() == [
        f"cell tiny/1: its stored file was not used ({summary.rejected['tiny/1']}); it ran again"
    ]
    cells = json.loads((out / "spec.json").read_text())["cells"]
    assert cells["rejected"] == summary.rejected and cells["skipped"] == 3
    assert {p: p.read_bytes() for p in tmp_path.glob("*.json")} == outside  # the link's target too
    # The rerun wrote a good file: the next run uses it.
    again = TinyStudy()
    assert run(again, out, show_progress=False).records == clean and again.ran == []


def test_records_round_trip_to_the_last_bit(tmp_path):
    study = TinyStudy()
    first = run(study, tmp_path, show_progress=False)
    again = run(TinyStudy(), tmp_path, show_progress=False)
    fresh = [r for c in range(4) for r in TinyStudy().run_cell(c)]
    assert first.records == again.records == fresh
    pairs = list(zip(again.records, fresh, strict=True))
    assert all(a["value"].hex() == b["value"].hex() for a, b in pairs)
    assert all(list(a) == list(b) for a, b in pairs)  # the study's field order too
    assert all(list(a) == list(b) for a, b in zip(first.records, fresh, strict=True))
    assert math.copysign(1, again.records[1]["value"]) == -1  # -0.0 stays negative
    assert again.records[6]["value"] == math.inf


def test_a_reformatted_but_equal_cell_file_is_still_used(tmp_path):
    run(TinyStudy(), tmp_path, show_progress=False)
    path = _cell_file(tmp_path, 2)
    payload = json.loads(path.read_text())
    path.write_text(json.dumps(dict(reversed(payload.items())), indent=4))
    study = TinyStudy()
    summary = run(study, tmp_path, show_progress=False)
    assert study.ran == [] and not summary.rejected


def test_a_folder_where_a_cell_file_belongs_stops_before_any_work(tmp_path):
    run(TinyStudy(), tmp_path, show_progress=False)
    path = _cell_file(tmp_path, 1)
    path.unlink()
    (path / "mine").mkdir(parents=True)
    study = TinyStudy()
    with pytest.raises(ConfigError, match="is a folder, not a cell file"):
        run(study, tmp_path, show_progress=False)
    assert study.ran == [] and (path / "mine").is_dir()
    ResultStore(tmp_path).clear()  # clearing leaves the user's folder too
    assert (path / "mine").is_dir() and not _cell_file(tmp_path, 0).exists()


def test_a_cells_link_to_elsewhere_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "cells").symlink_to(elsewhere)
    with pytest.raises(ConfigError, match="not a folder of cell files"):
        run(TinyStudy(), out, show_progress=False)
    assert list(elsewhere.iterdir()) == []


def test_partial_writes_of_a_killed_run_are_removed(tmp_path):
    run(TinyStudy(), tmp_path, show_progress=False)
    partial = tmp_path / "cells" / f".{_cell_file(tmp_path, 0).name}.x1y2.tmp"
    partial.write_text('{"format": 1, "ke')
    run(TinyStudy(), tmp_path, show_progress=False)
    assert not partial.exists()


def test_records_the_store_cannot_hold_fail_their_cell(tmp_path):
    import numpy as np

    study = TinyStudy(extra=lambda c: {"size": np.int64(c)} if c == 2 else {"shape": [c]})
    summary = run(study, tmp_path, show_progress=False)
    assert sorted(summary.failed) == ["tiny/0", "tiny/1", "tiny/2", "tiny/3"]
    assert "cannot be stored" in summary.failed["tiny/2"]
    assert "not a string, number" in summary.failed["tiny/0"]


def test_read_tells_missing_from_rejected(tmp_path):
    store = ResultStore(tmp_path)
    assert store.read("abc") is None and store.get("abc") is None
    result = CellResult("abc", "tiny/0", [{"value": 1.5}], 0.25, study="tiny")
    assert store.put(result) == result
    assert store.read("abc", label="tiny/0", study="tiny") == result
    assert store.get("abc")["records"] == [{"value": 1.5}] and store.finished("abc")
    assert ResultStore(tmp_path, max_bytes=10).read("abc") == Rejected(
        "abc", "is larger than 10 bytes"
    )
    with pytest.raises(ConfigError, match="cell key"):
        store.path("../escape")


# -- the lock -------------------------------------------------------------------------------


def test_a_second_run_on_a_locked_folder_stops_and_runs_after_release(tmp_path):
    study = TinyStudy()
    with output_lock(tmp_path):
        with pytest.raises(ConfigError, match="another robomodel run is writing") as err:
            run(study, tmp_path, show_progress=False)
        assert LOCK_NAME in str(err.value) and "choose another --out" in str(err.value)
        assert study.ran == [] and not (tmp_path / "cells").exists()
    assert len(run(study, tmp_path, show_progress=False).ran) == 4


def test_a_killed_holder_leaves_no_stale_lock(tmp_path):
    code = (
        "import sys, time\n"
        "from robomodel.bench.store import output_lock\n"
        "with output_lock(sys.argv[1]):\n"
        "    print('held', flush=True)\n"
        "    time.sleep(600)\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(ConfigError, match="another robomodel run"):
            run(TinyStudy(), tmp_path, show_progress=False)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
        holder.stdout.close()
    assert (tmp_path / LOCK_NAME).exists()  # the file stays; the OS freed its lock
    assert len(run(TinyStudy(), tmp_path, show_progress=False).ran) == 4


def test_a_lock_file_that_is_a_link_is_refused_and_its_target_untouched(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(target)
    with pytest.raises(ConfigError, match="cannot lock the output folder"):
        run(TinyStudy(), out, show_progress=False)
    assert target.read_text() == "keep me"


def test_an_output_folder_that_is_a_file_is_a_config_error(tmp_path):
    (tmp_path / "out").write_text("not a folder")
    with pytest.raises(ConfigError, match="cannot lock the output folder"):
        run(TinyStudy(), tmp_path / "out", show_progress=False)


# -- the worker cap -------------------------------------------------------------------------


def test_workers_are_capped_at_the_pending_groups(tmp_path, monkeypatch):
    pools = []

    class CountingPool(engine.ProcessPoolExecutor):
        def __init__(self, max_workers, **kwargs):
            pools.append(max_workers)
            super().__init__(max_workers, **kwargs)

    monkeypatch.setattr(engine, "ProcessPoolExecutor", CountingPool)
    run(TinyStudy(), tmp_path / "a", jobs=24, show_progress=False)
    assert pools == [4]
    # One cell left: it runs in this process, no pool of 24 forks.
    _cell_file(tmp_path / "a", 2).unlink()
    study = TinyStudy()
    run(study, tmp_path / "a", jobs=24, show_progress=False)
    assert pools == [4] and study.ran == [2]
    assert json.loads((tmp_path / "a" / "spec.json").read_text())["workers"] == 1


def test_ray_cpus_are_capped_at_the_pending_groups(tmp_path, monkeypatch):
    cpus = []
    fake_ray = SimpleNamespace(
        remote=lambda num_cpus: lambda fn: SimpleNamespace(remote=engine.run_group),
        wait=lambda futures, num_returns: (futures[:1], futures[1:]),
        # run_group, not the worker's _ray_group: that one would set this process's threads.
        get=lambda x: x,
    )

    @contextmanager
    def fake_session(jobs, address):
        cpus.append(jobs)
        yield fake_ray

    monkeypatch.setattr(engine, "ray_session", fake_session)
    summary = run(TinyStudy(n=3), tmp_path, engine="ray", jobs=24, show_progress=False)
    assert cpus == [3] and len(summary.ran) == 3
    run(TinyStudy(n=3), tmp_path, engine="ray", jobs=24, show_progress=False)
    assert cpus == [3]  # nothing pending: no Ray started


# -- the command line -----------------------------------------------------------------------


def test_the_command_line_warns_of_each_rejected_cell(tmp_path):
    from typer.testing import CliRunner

    from robomodel.cli import app

    args = ["bench", "forward-dynamics", "--dataset", "kuka", "--learners", "linear"]
    args += ["--protocols", "one-step", "--folds", "2", "--out", str(tmp_path), "--quiet"]
    runner = CliRunner()
    assert runner.invoke(app, args).exit_code == 0
    first = json.loads((tmp_path / "results.json").read_text())
    victim = sorted((tmp_path / "cells").glob("*.json"))[0]
    victim.write_text("[]")
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "its stored file was not used (is not a JSON object); it ran again" in result.stderr
    assert result.stderr.count("warning: cell") == 1
    assert json.loads((tmp_path / "results.json").read_text()) == first


# -- fuzzing --------------------------------------------------------------------------------

_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner),
    max_leaves=6,
)
_VALID = CellResult(
    "k" * 24,
    "tiny/0",
    [{"fold": 0, "metric": "nmse", "value": 1 / 3}, {"value": math.inf, "n": 2}],
    0.125,
    study="tiny",
)


def _file_bytes(payload: dict) -> bytes:
    return (json.dumps(payload, indent=1) + "\n").encode()


@st.composite
def _mutated(draw, payload: dict) -> bytes:
    """A valid cell file's bytes, changed: raw bytes, a cut, flipped bytes, a field, a value."""
    blob = _file_bytes(payload)
    kind = draw(st.sampled_from(["bytes", "cut", "flip", "field", "record", "value", "drop"]))
    if kind == "bytes":
        return draw(st.binary(max_size=512))
    if kind == "cut":
        return blob[: draw(st.integers(0, len(blob)))]
    if kind == "flip":
        data = bytearray(blob)
        for _ in range(draw(st.integers(1, 4))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        return bytes(data)
    payload = json.loads(blob)
    if kind == "field":
        payload[draw(st.sampled_from([*payload, "extra"]))] = draw(_JSON)
    elif kind in ("record", "value"):
        record = payload["records"][draw(st.integers(0, len(payload["records"]) - 1))]
        if kind == "value":  # well-formed, so only the checksum can tell
            record["value"] = draw(st.floats(allow_nan=False, allow_infinity=False))
        else:
            name = draw(st.sampled_from(["fold", "metric", "value", "diverged", "x"]))
            record[name] = draw(_JSON)
    else:
        del payload[draw(st.sampled_from(list(payload)))]
    return json.dumps(payload).encode()


@given(blob=_mutated(_VALID.to_dict()))
def test_fuzz_store_read_gives_the_cell_or_a_reason(tmp_path, blob):
    store = ResultStore(tmp_path)
    write_json_atomic(tmp_path / "results.json", [{"value": 1}])
    before = {p: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    path = store.path(_VALID.key)
    path.write_bytes(blob)
    found = store.read(_VALID.key, label="tiny/0", study="tiny")
    # Never another cell, never an exception: the very cell, or a reason to rerun it.
    assert found == _VALID or (isinstance(found, Rejected) and found.reason)
    assert store.finished(_VALID.key) == (found == _VALID)
    assert {p: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
    assert [p.name for p in store.root.iterdir()] == [path.name]


_CELL_1 = CellResult(
    cell_key(TinyStudy(), 1), "tiny/1", TinyStudy().run_cell(1), 0.5, study="tiny"
).to_dict()


@given(blob=_mutated(_CELL_1))
def test_fuzz_store_resumed_run_equals_a_clean_run(tmp_path, blob):
    clean, out = tmp_path / "clean", tmp_path / "out"
    if not clean.exists():
        run(TinyStudy(), clean, show_progress=False)
        run(TinyStudy(), out, show_progress=False)
    _cell_file(out, 1).write_bytes(blob)
    study = TinyStudy()
    summary = run(study, out, show_progress=False)
    assert (out / "results.json").read_bytes() == (clean / "results.json").read_bytes()
    # Rerun exactly when rejected; used only when it is the very cell (a change of form only).
    assert list(summary.rejected) in ([], ["tiny/1"])
    assert study.ran == ([1] if summary.rejected else [])
    if blob == _file_bytes(_CELL_1):
        assert not summary.rejected


# -- a cell's arrays (figure data) ------------------------------------------------------------


def _with_arrays(**arrays):
    return CellResult(
        "arr",
        "tiny/0",
        [{"metric": "m", "value": 1.0}],
        0.5,
        study="tiny",
        arrays=check_arrays(arrays),
    )


def test_arrays_come_back_to_the_last_bit_with_nan_and_infinities(tmp_path):
    store = ResultStore(tmp_path)
    path = np.array([[0.1, 1 / 3, np.nan], [np.inf, -np.inf, -0.0]])
    stored = store.put(
        _with_arrays(path=path, steps=np.arange(4, dtype=np.int32), hit=np.array([True, False]))
    )
    back = store.read("arr", label="tiny/0", study="tiny")
    for cell in (stored, back):
        assert set(cell.arrays) == {"path", "steps", "hit"}
        assert cell.arrays["path"].tobytes() == path.tobytes()  # bit for bit, -0.0 and NaN
        assert cell.arrays["steps"].dtype == np.int64 and cell.arrays["steps"].tolist() == [
            0,
            1,
            2,
            3,
        ]
        assert cell.arrays["hit"].dtype == np.bool_ and cell.arrays["hit"].tolist() == [True, False]
    # A cell without arrays writes the file it always wrote.
    assert "arrays" not in CellResult("k", "l", [], 0.0).to_dict()


@pytest.mark.parametrize(
    "edit, reason",
    [
        (lambda a: a["path"]["data"].__setitem__(0, 0.2), "checksum"),
        (lambda a: a["path"].__setitem__("shape", [5]), "as many values as its shape"),
        (lambda a: a["path"].__setitem__("dtype", "object"), "dtype that is not"),
        (lambda a: a["path"]["data"].__setitem__(0, "1e3"), "not of its dtype"),
        (lambda a: a["path"]["data"].__setitem__(0, 10**400), "not of its dtype"),
        (lambda a: a.__setitem__("../x", a.pop("path")), "plain identifier"),
    ],
)
def test_an_edited_array_is_rejected(tmp_path, edit, reason):
    store = ResultStore(tmp_path)
    store.put(_with_arrays(path=np.array([0.5, 1.5])))
    file = store.path("arr")
    payload = json.loads(file.read_text())
    edit(payload["arrays"])
    if reason != "checksum":  # re-signed: the shape check, not the checksum, must catch it
        body = {k: v for k, v in payload.items() if k != "sha256"}
        payload["sha256"] = hashlib.sha256(canonical_json(body)).hexdigest()
    file.write_text(json.dumps(payload))
    rejected = store.read("arr")
    assert isinstance(rejected, Rejected) and reason in rejected.reason


@pytest.mark.parametrize("bad", [np.array(["a"]), np.array([1j]), np.array([object()])])
def test_arrays_of_anything_but_numbers_are_refused(bad):
    with pytest.raises(ValueError, match="not numbers"):
        check_arrays({"x": bad})
    with pytest.raises(ValueError, match="plain identifier"):
        check_arrays({"a/b": np.zeros(1)})
