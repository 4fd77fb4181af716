"""``robomodel bench NAME``: one command per study of :mod:`robomodel.bench.registry`.

A study's command is a *builder*: a function whose parameters are the study's
own options and which returns the :class:`~robomodel.bench.engine.Study` to run.
:func:`study_command` adds the options every study shares, declared once here
(``--out --seed --jobs --engine --address --resume --fail-fast --quiet``),
then runs the study on the engine and prints its tables: the same steps and
the same exit codes for every study. A builder that needs a shared option's
value (the seed, or ``--jobs`` to warn about timings) names it as a parameter.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robomodel.cli._common import (
    EngineChoice,
    address_option,
    engine_option,
    fail,
    fail_fast_option,
    finish_run,
    jobs_option,
    quiet_option,
    results_option,
    resume_option,
    run_on_engine,
    seed_option,
    writes,
)
from robomodel.errors import RobomodelError

__all__ = ["StudyCommand", "commands", "study_command"]


@dataclass(frozen=True)
class StudyCommand:
    """A study's command and how ``robomodel bench --help`` shows it."""

    name: str
    function: Callable[..., None]
    help: str | None
    cls: type | None


_COMMANDS: dict[str, StudyCommand] = {}


def commands() -> dict[str, StudyCommand]:
    """The study commands defined so far, by study name."""
    return dict(_COMMANDS)


def _shared(study: str, seed_help: str, seed_default: int | None) -> dict[str, tuple[Any, Any]]:
    """The shared options: name -> (annotation, typer.Option)."""
    return {
        "out": (Path, results_option(study)),
        "seed": (
            int if seed_default is not None else int | None,
            seed_option(seed_default, seed_help),
        ),
        "jobs": (int, jobs_option()),
        "engine": (EngineChoice, engine_option()),
        "address": (str | None, address_option()),
        "resume": (bool, resume_option()),
        "fail_fast": (bool, fail_fast_option()),
        "quiet": (bool, quiet_option()),
    }


def study_command(
    study: str,
    *,
    seed_help: str,
    seed_default: int | None = 0,
    help: str | None = None,
    cls: type | None = None,
) -> Callable[[Callable[..., Any]], Callable[..., None]]:
    """Make ``build(**options) -> Study`` the command ``robomodel bench STUDY``.

    ``seed_help`` says what ``--seed`` seeds in this study; ``help`` (default: the
    builder's docstring) and ``cls`` (a click command class, for help rendered when
    shown) are the command's. A robomodel error raised while building is one red
    line and exit 1, before any cell runs.
    """

    def decorate(build: Callable[..., Any]) -> Callable[..., None]:
        if study in _COMMANDS:
            raise ValueError(f"a command for study {study!r} is defined twice")
        shared = _shared(study, seed_help, seed_default)
        own = inspect.signature(build).parameters
        wanted = [name for name in own if name in shared]  # shared values the builder reads

        @functools.wraps(build)
        def command(**kwargs: Any) -> None:
            options = {name: kwargs.pop(name) for name in shared}
            try:
                built = build(**kwargs, **{name: options[name] for name in wanted})
            except RobomodelError as error:
                fail(error)
            out = options["out"]
            summary = run_on_engine(
                built,
                out,
                engine=options["engine"],
                jobs=options["jobs"],
                address=options["address"],
                resume=options["resume"],
                fail_fast=options["fail_fast"],
                quiet=options["quiet"],
            )
            finish_run(summary, out)

        parameters = [p for name, p in own.items() if name not in shared]
        parameters += [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=option, annotation=kind)
            for name, (kind, option) in shared.items()
        ]
        command.__signature__ = inspect.Signature(parameters)  # type: ignore[attr-defined]
        command.__annotations__ = {
            **{k: v for k, v in build.__annotations__.items() if k not in shared},
            **{name: kind for name, (kind, _) in shared.items()},
        }
        wrapped = writes(out="folder")(command)
        _COMMANDS[study] = StudyCommand(study, wrapped, help, cls)
        return wrapped

    return decorate
