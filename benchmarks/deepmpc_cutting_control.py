"""Thin wrapper of ``robomodel bench cutting-control`` (the logic is in robomodel.bench).

    python benchmarks/deepmpc_cutting_control.py --out out/control --model deepmpc.npz

Takes the command's options; see ``robomodel bench cutting-control --help``.
"""

from __future__ import annotations

import sys

from robomodel.cli import app

if __name__ == "__main__":
    sys.exit(app(["bench", "cutting-control", *sys.argv[1:]]))
