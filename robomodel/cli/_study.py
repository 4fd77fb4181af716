"""``robomodel bench NAME``: one command per study of :mod:`robomodel.bench.registry`.

A study's command is a *builder*: a function whose parameters are the study's
own options and which returns the :class:`~robomodel.bench.engine.Study` to run.
:func:`study_command` adds the options every study shares, declared once here
(``--out --seed --spec --jobs --engine --address --resume --fail-fast
--quiet``), then runs the study on the engine and prints its tables: the same
steps and the same exit codes for every study. A builder that needs a shared
option's value (the seed, or ``--jobs`` to warn about timings) names it as a
parameter.

``--spec FILE`` runs the settings of a file instead of the options: the
``spec.json`` that a run wrote into its results folder (so a table can be rerun
exactly) or a YAML file of settings. The study's own options may not be given
with it (which would win is a guess); ``--seed`` may, and replaces the file's.
A builder that names ``spec_file`` reads the file itself (forward dynamics:
there the options given override the file's settings).
"""

from __future__ import annotations

import functools
import inspect
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer

from robomodel.cli._common import (
    EngineChoice,
    address_option,
    engine_option,
    err_console,
    fail,
    fail_fast_option,
    finish_run,
    jobs_option,
    quiet_option,
    results_option,
    resume_option,
    run_on_engine,
    seed_option,
    spec_option,
    writes,
)
from robomodel.errors import ConfigError, RobomodelError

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


_SPEC_HELP = (
    "Run the settings of this file instead of the options: the spec.json of a results folder "
    "(to rerun it exactly) or a YAML of settings. Only --seed and the engine's options may "
    "be given with it."
)


def _shared(
    study: str, seed_help: str, seed_default: int | None, spec_help: str
) -> dict[str, tuple[Any, Any]]:
    """The shared options: name -> (annotation, typer.Option)."""
    return {
        "out": (Path, results_option(study)),
        "seed": (
            int if seed_default is not None else int | None,
            seed_option(seed_default, seed_help),
        ),
        "spec_file": (Path | None, spec_option(spec_help)),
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
    spec_help: str = _SPEC_HELP,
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
        shared = _shared(study, seed_help, seed_default, spec_help)
        own = inspect.signature(build).parameters
        wanted = [name for name in own if name in shared]  # shared values the builder reads

        @functools.wraps(build)
        def command(ctx: typer.Context, **kwargs: Any) -> None:
            options = {name: kwargs.pop(name) for name in shared}
            try:
                if options["spec_file"] is not None and "spec_file" not in wanted:
                    built = _from_file(ctx, study, options, kwargs)
                else:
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

        context = inspect.Parameter(
            "ctx", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=typer.Context
        )
        parameters = [context, *(p for name, p in own.items() if name not in shared)]
        parameters += [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=option, annotation=kind)
            for name, (kind, option) in shared.items()
        ]
        command.__signature__ = inspect.Signature(parameters)  # type: ignore[attr-defined]
        command.__annotations__ = {
            **{k: v for k, v in build.__annotations__.items() if k not in shared},
            **{name: kind for name, (kind, _) in shared.items()},
            "ctx": typer.Context,
        }
        wrapped = writes(out="folder")(command)
        _COMMANDS[study] = StudyCommand(study, wrapped, help, cls)
        return wrapped

    return decorate


def _given(context: typer.Context, name: str) -> bool:
    """Whether option ``name`` was given (on the command line or by its environment variable)."""
    source = context.get_parameter_source(name)
    return source is not None and source.name != "DEFAULT"


def _from_file(
    context: typer.Context, study: str, options: dict[str, Any], own: dict[str, Any]
) -> Any:
    """The study of ``--spec FILE``'s settings (``--seed``, where given, replaces its seed)."""
    from robomodel.bench import registry
    from robomodel.bench.specs import read_study_spec

    given = [
        "/".join(p.opts)
        for p in context.command.params
        if p.name in own and _given(context, p.name)
    ]
    if given:
        raise ConfigError(
            f"--spec gives every setting of the study: leave out {', '.join(given)}, or "
            "leave out --spec"
        )
    path = options["spec_file"]
    settings, by_run = read_study_spec(path, study)
    if _given(context, "seed"):
        settings["seed"] = options["seed"]
    cls = registry.get(study).load()
    if not hasattr(cls, "from_spec"):  # a contributor's study that has not learned it yet
        raise ConfigError(f"the {study} study reads no spec files: give its options instead")
    built = cls.from_spec(settings, str(path), options["out"])
    if by_run:  # a setting newer than the code that ran: say that today's default is used
        written = json.loads(json.dumps(built.spec_dict(), default=str))
        for name in (k for k in written if k not in settings):
            err_console.print(
                f"warning: {path} sets no {name!r} (the run that wrote it had no such "
                f"setting): today's default, {written[name]!r}, is used; set it in the file "
                "to choose",
                style="yellow",
                markup=False,
                soft_wrap=True,
            )
    return built
