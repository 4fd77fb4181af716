"""``robomodel control``: the controller studies (tracking, resolved-motion-rate, adaptation)."""

from __future__ import annotations

import typer

control_app = typer.Typer(
    help="Control with learned models: learning controllers, RMRC with redundancy, adaptation.",
    no_args_is_help=True,
)
control_bench_app = typer.Typer(
    help="Run a control study and write results.json, results.md and figures.",
    no_args_is_help=True,
)
control_app.add_typer(control_bench_app, name="bench")
