"""``robomodel ik solve`` refuses poses it cannot solve: one line naming the field, exit 1."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from robomodel.cli import app

runner = CliRunner()
GOOD = ["0.5", "0.1", "0.8", "0", "0", "0", "1"]
COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")


def _solve(*args: str):
    return runner.invoke(app, ["ik", "solve", "--solver", "batch", *args])


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "NaN"])
@pytest.mark.parametrize("column", [0, 2, 4, 6])
def test_a_non_finite_pose_is_refused_naming_its_field(column, bad):
    values = list(GOOD)
    values[column] = bad
    result = _solve("--pose", ",".join(values))
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in result.output
    assert f"field '{COLUMNS[column]}'" in lines[0] and "row 0" in lines[0]


def test_a_csv_with_a_non_finite_pose_names_the_file_and_row(tmp_path):
    csv = tmp_path / "poses.csv"
    rows = [",".join(COLUMNS)] + [",".join(GOOD)] * 3
    rows[3] = rows[3].replace("0.1", "inf", 1)  # the third pose: row 2
    csv.write_text("\n".join(rows) + "\n")
    out = tmp_path / "q.csv"
    result = _solve("--poses", str(csv), "--out", str(out))
    assert result.exit_code == 1
    line = result.output.strip()
    assert "\n" not in line and "field 'y'" in line and "row 2" in line and "poses.csv" in line
    assert not out.exists()  # nothing written
