"""What every command group of the ``robomodel`` command shares: consoles, the exit path, the
checks on the files and folders a command writes, and the options that mean the same in every
command (one name, one definition, one help text each)."""

from __future__ import annotations

import contextlib
import functools
import os
import re
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from enum import StrEnum
from pathlib import Path
from typing import Any, Literal, TypeVar, cast

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import Progress, ProgressColumn

from robomodel.bench.specs import SEED_MAX
from robomodel.errors import ConfigError

console = Console()
err_console = Console(stderr=True)

F = TypeVar("F", bound=Callable[..., Any])
OutputKind = Literal["file", "folder"]


def fail(error: Exception) -> None:
    """Print a robomodel error in red and exit with code 1 (usage errors are Typer's, code 2)."""
    # Escaped: a message may quote data such as "[q, dq]", which is not markup.
    # One line however wide the terminal (soft_wrap), and "fel:x:" is not an emoji code.
    err_console.print(f"[bold red]error:[/] {escape(str(error))}", soft_wrap=True, emoji=False)
    raise typer.Exit(code=1)


def split(value: str) -> tuple[str, ...]:
    """A comma-separated option as a tuple of its non-empty, stripped items (free-form lists;
    lists of names go through :func:`names`, of indices through :func:`indices`)."""
    return tuple(v.strip() for v in value.split(",") if v.strip())


# -- list options: names and indices, each checked and named in its error ----------------------

MAX_SEED = SEED_MAX  # for ``typer.Option(..., min=0, max=MAX_SEED)`` on every --seed

# A choice such as "residual:NAME" or "fel:LEARNER" stands for its prefix and any name.
_PLACEHOLDER = re.compile(r"(.*:)[A-Z]+")


def _items(value: str, option: str, example: str) -> list[str]:
    """The stripped items of a non-empty comma list; ConfigError on an empty item or a repeat."""
    items = [v.strip() for v in value.split(",")]
    if "" in items:
        raise ConfigError(
            f"{option} {value.strip()!r} has an empty item: give comma-separated values, "
            f"e.g. {option} {example}"
        )
    repeated = sorted({i for i in items if items.count(i) > 1})
    if repeated:
        raise ConfigError(f"{option} names {', '.join(map(repr, repeated))} more than once")
    return items


def _is_choice(item: str, choices: Sequence[str]) -> bool:
    for choice in choices:
        placeholder = _PLACEHOLDER.fullmatch(choice)
        if item == choice or (
            placeholder and item.startswith(placeholder[1]) and len(item) > len(placeholder[1])
        ):
            return True
    return False


def names(
    value: str,
    option: str,
    choices: Sequence[str] | None = None,
    *,
    what: str = "name",
    check: Callable[[str], None] | None = None,
) -> tuple[str, ...]:
    """The names of a comma-separated option, in order; ``()`` when it is empty (the option's
    default applies).

    Refuses an empty item (``--learners ,`` is a mistake, not "all"), a name given
    twice, and a name outside ``choices`` (``what`` says what a name is, for the
    message: "unknown learner 'magic'"); a choice ending in an upper-case
    placeholder (``residual:NAME``) admits its prefix with any name. ``check``
    may refuse an item further: its ConfigError comes back prefixed with the option.
    Every message names the option, and the choices where there are some.
    """
    if not value.strip():
        return ()
    concrete = [c for c in choices or () if not _PLACEHOLDER.fullmatch(c)]
    items = _items(value, option, ",".join(concrete[:2]) or "a,b")
    if choices is not None:
        unknown = [i for i in items if not _is_choice(i, choices)]
        if unknown:
            raise ConfigError(
                f"{option}: unknown {what} {', '.join(map(repr, unknown))}; choose from "
                f"{', '.join(choices)}"
            )
    if check is not None:
        for item in items:
            try:
                check(item)
            except ConfigError as error:
                raise ConfigError(f"{option} {item!r}: {error}") from None
    return tuple(items)


def indices(
    value: str, option: str, n: int | None = None, what: str = "trajectories"
) -> tuple[int, ...]:
    """The indices of a comma-separated option (``--exclude 0,3``); ``()`` when empty.

    Each is a whole number in ``0 .. n - 1`` (``n``: how many ``what`` the data
    hold, when known), none given twice; otherwise a ConfigError that names the
    option and says how many there are.
    """
    if not value.strip():
        return ()
    out = []
    for item in _items(value, option, "0,2"):
        try:
            index = int(item)
        except ValueError:
            raise ConfigError(f"{option} {item!r}: not an index (a whole number)") from None
        if index < 0 or (n is not None and index >= n):
            span = f"the data have {n} {what} (0 to {n - 1})" if n else "indices count from 0"
            raise ConfigError(f"{option} {index}: no such index; {span}")
        if index in out:  # "1,01": the same index twice
            raise ConfigError(f"{option} gives index {index} more than once")
        out.append(index)
    return tuple(out)


def _writable_dir(folder: Path) -> bool:
    # W_OK to create entries, X_OK to reach them. Root passes both on a read-only folder;
    # writes() then still names the path if the write itself fails.
    return os.access(folder, os.W_OK | os.X_OK)


def check_output(path: Path, kind: OutputKind, option: str = "--out") -> None:
    """Raise ConfigError now, before any work, if ``path`` cannot be written as ``kind``.

    A file must not be a folder and a folder not a file; what does not exist yet
    must be creatable: its nearest existing ancestor must be a writable folder (not
    a file, as in ``notes.txt/sub``). Nothing is created here.
    """
    path = Path(path)
    if path.exists():
        if kind == "folder" and not path.is_dir():
            raise ConfigError(f"{option} {path}: is a file, expected a folder")
        if kind == "file" and path.is_dir():
            raise ConfigError(f"{option} {path}: is a folder, expected a file")
        if kind == "folder" and not _writable_dir(path):
            raise ConfigError(f"{option} {path}: the folder is not writable")
        if kind == "folder":
            return
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ConfigError(f"{option} {path}: cannot be created, {ancestor} is a file")
    if not _writable_dir(ancestor):
        raise ConfigError(f"{option} {path}: cannot be written, {ancestor} is not writable")


def os_error_message(error: OSError, outputs: dict[str, Path]) -> str:
    """One line for an OSError: what failed, on which path, and the option it came from."""
    filename = error.filename
    reason = error.strerror or str(error)
    if filename is None:  # a broken pipe, a refused connection: no path to name
        return f"{reason} ({type(error).__name__})"
    target = Path(os.fsdecode(filename))
    for option, path in outputs.items():
        if _belongs_to(target, path):
            return f"cannot write {target} ({option} {path}): {reason}"
    return f"cannot use {target}: {reason}"


def _belongs_to(target: Path, output: Path) -> bool:
    """Whether ``target`` is ``output``, inside it, or its temporary sibling (an atomic
    write goes to ``.NAME.*`` beside NAME, then is renamed)."""
    try:
        target, output = target.resolve(), output.resolve()
    except (OSError, RuntimeError):  # a loop of links: compare the paths as given
        pass
    sibling = target.parent == output.parent and target.name.startswith(f".{output.name}.")
    return target == output or target.is_relative_to(output) or sibling


def writes(**outputs: OutputKind) -> Callable[[F], F]:
    """Decorate a command that writes: ``@writes(out="folder")`` or ``@writes(save="file")``.

    Before the command runs, each named option that was given is checked with
    :func:`check_output` (so no compute is spent on an output that cannot be
    written); while it runs, any OSError (a full disk, a folder made read-only
    meanwhile) becomes a one-line error naming the path, with exit code 1.
    """

    def decorate(command: F) -> F:
        @functools.wraps(command)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            given = {name: Path(kwargs[name]) for name in outputs if kwargs.get(name) is not None}
            options = {f"--{name.replace('_', '-')}": path for name, path in given.items()}
            try:
                for (name, path), option in zip(given.items(), options, strict=True):
                    check_output(path, outputs[name], option)
            except ConfigError as error:
                fail(error)
            try:
                return command(*args, **kwargs)
            except OSError as error:
                fail(ConfigError(os_error_message(error, options)))

        return cast(F, wrapper)

    return decorate


# -- the shared options: one name, one definition and one help text per concept ---------------
#
# A command that has one of these concepts declares it with the factory below, so that its
# name, bounds and help are the same everywhere; tests/cli/test_vocabulary.py walks every
# command and fails on a second name for a concept. An option that was renamed keeps its old
# spelling for one release as a hidden option (:func:`old_name`), folded in by :func:`renamed`.

RESULTS = Path("results")  # a benchmark writes to results/<study> unless --out says otherwise


class EngineChoice(StrEnum):
    local = "local"
    ray = "ray"


def results_option(study: str) -> Any:
    """``--out`` of a benchmark: its results folder, ``results/<study>`` by default."""
    return typer.Option(
        RESULTS / study,
        "--out",
        help="The results folder: results.json, results.md and the study's other files.",
    )


def seed_option(default: int | None = 0, help: str = "Seed of every random choice.") -> Any:
    """``--seed``: a whole number in 0 .. MAX_SEED (``help`` may say what it seeds)."""
    return typer.Option(default, "--seed", min=0, max=MAX_SEED, help=help)


def quiet_option() -> Any:
    """``--quiet``: no progress display (results and errors are still printed)."""
    return typer.Option(False, "--quiet", help="No progress display.")


def jobs_option() -> Any:
    """``--jobs``: how many worker processes (or Ray CPUs) run the work."""
    return typer.Option(1, "--jobs", min=1, help="How many workers run in parallel.")


def engine_option() -> Any:
    """``--engine``: local or Ray."""
    return typer.Option(
        EngineChoice.local,
        "--engine",
        help="local (this process, or a pool of --jobs processes) or ray (Ray tasks on the "
        "cluster at --address, or on a local one of --jobs CPUs).",
    )


def address_option() -> Any:
    """``--address``: the Ray cluster to join."""
    return typer.Option(
        None, "--address", help="With --engine ray: the cluster to join (default: a local one)."
    )


def resume_option() -> Any:
    """``--resume/--no-resume``: skip the cells the results folder holds."""
    return typer.Option(
        True,
        "--resume/--no-resume",
        help="Skip the cells --out already holds; --no-resume runs every cell again.",
    )


def fail_fast_option() -> Any:
    """``--fail-fast``: stop at the first failed cell."""
    return typer.Option(False, "--fail-fast", help="Stop at the first failed cell.")


def folds_option(default: int | None) -> Any:
    """``--folds K``: the first K folds; 0 means every fold (as does None, the default of a
    command whose spec says which folds)."""
    return typer.Option(default, "--folds", min=0, help="Run only the first K folds (0: all).")


def spec_option(help: str) -> Any:
    """``--spec``: a study spec (YAML) that exists; ``help`` says what the command takes
    from it."""
    return typer.Option(None, "--spec", exists=True, dir_okay=False, help=help)


def progress(quiet: bool, *columns: str | ProgressColumn) -> Progress:
    """A transient progress display on stderr; off with --quiet and where stderr is not a
    terminal (there it would show nothing but leave an empty line before the output)."""
    return Progress(
        *columns, console=err_console, transient=True, disable=quiet or not err_console.is_terminal
    )


def status(quiet: bool, text: str) -> AbstractContextManager[Any]:
    """A spinner with ``text`` on stderr while a step runs; nothing with --quiet."""
    return contextlib.nullcontext() if quiet else err_console.status(text)


def old_name(spelling: str, new: str, **bounds: Any) -> Any:
    """A hidden option for ``spelling``, the old name of ``new``, kept for one release; give
    it the bounds of ``new`` (``min=1``) so that the old name checks what the new one does.
    :func:`renamed` folds its value in."""
    return typer.Option(None, spelling, hidden=True, help=f"Old name of {new}.", **bounds)


def renamed(value: Any, old_value: Any, *, new: str, old: str, default: Any) -> Any:
    """The value of option ``new``, or of its old name ``old`` where only that was given.

    Giving the old name prints a note on stderr (scripts should move to the new one);
    giving both with different values is a ConfigError. ``default`` is ``new``'s: a value
    equal to it counts as not given.
    """
    if old_value is None:
        return value
    if value != default and value != old_value:
        raise ConfigError(f"{old} is the old name of {new}: give {new} only")
    err_console.print(
        f"note: {old} is now {new}; the old name goes in the next release",
        style="yellow",
        markup=False,
        soft_wrap=True,
    )
    return old_value


# -- running a study on the engine --------------------------------------------------------------


def run_on_engine(
    study: Any,
    out: Path,
    *,
    engine: Any,
    jobs: int,
    address: str | None,
    resume: bool,
    fail_fast: bool,
    quiet: bool,
) -> Any:
    """Run ``study``'s missing cells into ``out`` (:func:`robomodel.bench.engine.run`), with
    the machine recorded in spec.json; a robomodel error is one red line and exit 1."""
    from robomodel.bench.engine import machine_info, run
    from robomodel.errors import RobomodelError

    try:
        summary = run(
            study,
            out,
            engine=getattr(engine, "value", engine),
            jobs=jobs,
            address=address,
            resume=resume,
            fail_fast=fail_fast,
            show_progress=not quiet,
            machine=machine_info(),
        )
    except RobomodelError as err:
        fail(err)
    if summary.skipped:
        console.print(f"[dim]{len(summary.skipped)} cells were already in {out}: skipped[/]")
    return summary


def finish_run(summary: Any, out: Path) -> None:
    """Print the study's results.md, the warnings of the run (a stored cell file that was
    not used; each kind of warning the cells raised) and where the study's tables and
    figures are; exit 1 if a cell failed (after the others' results are written)."""
    tables = out / "results.md"
    if tables.is_file():  # a study that writes no tables still gets its records and exit code
        console.print(tables.read_text(), markup=False, highlight=False)
    for line in summary.warnings():
        err_console.print(f"warning: {line}", style="yellow", markup=False, soft_wrap=True)
    if not summary.failed:
        console.print(
            f"[green]wrote[/] {out}: results.json, results.parquet, spec.json", highlight=False
        )
    written = list(getattr(summary, "outputs", None) or [])
    kinds = {".md": "tables", ".png": "figures", ".svg": "figures", ".pdf": "figures"}
    for what in ("tables", "figures", "files"):
        names = [n for n in written if kinds.get(Path(n).suffix, "files") == what]
        if names:
            paths = ", ".join(str(out / name) for name in names)
            console.print(f"{what}: {paths}", markup=False, highlight=False, soft_wrap=True)
    if summary.failed:
        err_console.print(f"[bold red]{len(summary.failed)} cells failed[/]: see {out}/cells")
        raise typer.Exit(code=1)
