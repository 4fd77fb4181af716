"""What every command group of the ``robomodel`` command shares: consoles and the exit path."""

from __future__ import annotations

import typer
from rich.console import Console

console = Console()
err_console = Console(stderr=True)


def fail(error: Exception) -> None:
    """Print a robomodel error in red and exit with code 1 (usage errors are Typer's, code 2)."""
    err_console.print(f"[bold red]error:[/] {error}")
    raise typer.Exit(code=1)


def split(value: str) -> tuple[str, ...]:
    """A comma-separated option as a tuple of its non-empty, stripped items."""
    return tuple(v.strip() for v in value.split(",") if v.strip())
