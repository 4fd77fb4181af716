"""The studies robomodel runs, by name: ``robomodel bench NAME`` for each.

Each study is an :class:`robomodel.bench.engine.Study` in its own package
under ``robomodel/bench/studies/`` (its spec, cells and report). The command
line builds one ``robomodel bench`` command per entry here, with the options
every study shares (``--out --seed --engine --address --jobs --resume
--fail-fast --quiet``) declared once; a study's own options are its command's.
Study classes are named as ``"module:Class"`` strings and imported on first
use, so reading the table imports no study.

>>> from robomodel.bench import registry
>>> registry.get("rmrc").aliases
('control bench rmrc',)
>>> "forward-dynamics" in registry.names()
True
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from robomodel.errors import ConfigError
from robomodel.files import GENERATED_END, replace_generated, table_command

__all__ = ["StudyEntry", "get", "markdown_table", "names"]


@dataclass(frozen=True)
class StudyEntry:
    """One study.

    Attributes
    ----------
    name
        The command: ``robomodel bench NAME``, and the study's name in its results.
    study
        The :class:`~robomodel.bench.engine.Study` class, as ``"module:Class"``.
    title
        What it measures, in one line (the command's first help line).
    source
        The publication whose protocol it reproduces, or ``""`` for one of ours.
    docs
        The documentation page of its tables, relative to ``docs/``.
    aliases
        Other commands that run it, kept for scripts written before ``bench NAME``.
    """

    name: str
    study: str
    title: str
    source: str
    docs: str
    aliases: tuple[str, ...] = ()

    def load(self) -> type:
        """The study class (imports its module)."""
        module, _, attr = self.study.partition(":")
        return getattr(importlib.import_module(module), attr)


def _entry(
    name: str, package: str, cls: str, title: str, source: str, docs: str, *aliases: str
) -> StudyEntry:
    return StudyEntry(
        name, f"robomodel.bench.studies.{package}:{cls}", title, source, docs, tuple(aliases)
    )


_STUDIES = {
    e.name: e
    for e in (
        _entry(
            "forward-dynamics",
            "forward_dynamics",
            "ForwardDynamicsStudy",
            "Forward dynamics on real Baxter and KUKA data: one-step, rollout, convergence, "
            "horizons and update time",
            "Polydoros & Nalpantidis, IROS 2016 (PC-ESN++)",
            "forward-dynamics.md",
        ),
        _entry(
            "regression",
            "regression",
            "RegressionStudy",
            "The regression family on inverse dynamics and forward or velocity kinematics, "
            "batch and online",
            "Sigaud, Regression for robotics and motor adaptation, 2018 (LS to I-SSGPR)",
            "regression.md",
        ),
        _entry(
            "tracking",
            "tracking",
            "TrackingStudy",
            "Learning controllers against PD on trajectory tracking",
            "A brief analysis of intelligent control techniques for robotic manipulators",
            "control-tracking.md",
            "control bench tracking",
        ),
        _entry(
            "rmrc",
            "rmrc",
            "RMRCStudy",
            "Resolved-motion-rate control with learned Jacobians and dynamics, and a second "
            "task in the null space",
            "Sigaud, Regression for robotics and motor adaptation, 2018 (learned RMRC)",
            "control-rmrc.md",
            "control bench rmrc",
        ),
        _entry(
            "adaptation",
            "adaptation",
            "AdaptationStudy",
            "Motor adaptation to a curl force field, with a residual torque model learned online",
            "Sigaud, 2018, after Shadmehr & Mussa-Ivaldi, 1994 (the force field)",
            "control-rmrc.md",
            "control bench adaptation",
        ),
        _entry(
            "ik-study",
            "ik_study",
            "IkStudy",
            "Deep-learned inverse kinematics of TIAGo: encodings, normalisations, networks, "
            "curricula, against Newton-Raphson and Levenberg-Marquardt",
            "Deep neural networks for the inverse kinematics of TIAGo's arm",
            "ik.md",
        ),
        _entry(
            "ik-bench",
            "ik_bench",
            "IkBenchStudy",
            "IK solvers side by side: success, errors and solve time on random reachable poses",
            "",
            "ik.md",
            "ik bench",
        ),
        _entry(
            "cutting-prediction",
            "cutting_prediction",
            "CuttingPredictionStudy",
            "Predict 0.5 s of knife motion from 0.7 s of past and the future forces",
            "Lenz, Knepper & Saxena, DeepMPC, RSS 2015",
            "cutting.md",
        ),
        _entry(
            "cutting-control",
            "cutting_control",
            "CuttingControlStudy",
            "Cutting rate of stiffness controllers and DeepMPC on simulated foods",
            "Lenz, Knepper & Saxena, DeepMPC, RSS 2015",
            "deepmpc.md",
        ),
    )
}


def get(name: str) -> StudyEntry:
    """The study ``name``; a ConfigError lists the studies for any other name."""
    try:
        return _STUDIES[name]
    except KeyError:
        raise ConfigError(f"unknown study {name!r}; choose from {', '.join(_STUDIES)}") from None


def names() -> tuple[str, ...]:
    """Every study's name, in the order ``robomodel bench --help`` lists them."""
    return tuple(_STUDIES)


def markdown_table() -> str:
    """The studies as a Markdown table: the command (and the older commands that run the same
    study), what it measures, the publication it reproduces and the page of its tables
    (docs/studies.md holds this table; ``python -m robomodel.bench.registry`` prints it)."""
    rows = ["| Command | What it measures | Reproduces | Tables |", "|---|---|---|---|"]
    for e in _STUDIES.values():
        command = " or ".join(f"`robomodel {c}`" for c in (f"bench {e.name}", *e.aliases))
        rows.append(f"| {command} | {e.title} | {e.source or 'ours'} | [{e.docs}]({e.docs}) |")
    return "\n".join(rows) + "\n"


_BEGIN = "<!-- studies table: generated by python -m robomodel.bench.registry --update -->"
_END = GENERATED_END


def _update(path: str) -> None:
    """Replace the generated table of the Markdown file ``path`` (between its markers)."""
    replace_generated(path, _BEGIN, markdown_table())


if __name__ == "__main__":
    import sys

    table_command(sys.argv[1:], _update, markdown_table)
