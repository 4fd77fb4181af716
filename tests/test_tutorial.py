"""docs/your-robot.md runs as written: every command of the tutorial, in order, in a fresh
folder (the UR10 of example-robot-data, which the registry does not name)."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from robomodel.cli import app

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "your-robot.md"


def commands() -> list[str]:
    blocks = re.findall(r"```console\n(.*?)```", TUTORIAL.read_text(), flags=re.DOTALL)
    return [line[2:] for block in blocks for line in block.splitlines() if line.startswith("$ ")]


def test_the_tutorial_uses_only_commands_the_test_can_run():
    programs = {shlex.split(command)[0] for command in commands()}
    assert programs == {"python", "robomodel", "mv"}
    assert len(commands()) >= 10


def test_every_command_of_the_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    outputs = []
    for command in commands():
        program, *args = shlex.split(command)
        if program == "python":
            done = subprocess.run([sys.executable, *args], capture_output=True, text=True)
            assert done.returncode == 0, f"{command}\n{done.stderr}"
            continue
        if program == "mv":
            shutil.move(*args)
            continue
        result = runner.invoke(app, args, env={"COLUMNS": "200"})
        assert result.exit_code == 0, f"{command}\n{result.output}"
        outputs.append((command, result.output))
    tracked = [out for command, out in outputs if "--control tracking" in command]
    assert len(tracked) == 3 and all("closed loop" in out for out in tracked)
    # The last prediction ran without the URDF: the model carries its robot.
    assert not (tmp_path / "ur10.urdf").exists()
    assert (tmp_path / "torques.csv").read_text().startswith("t,trajectory,tau_shoulder_pan_joint")
    exported = [out for command, out in outputs if command.startswith("robomodel export")]
    assert exported and "onnxruntime agrees" in exported[0]
