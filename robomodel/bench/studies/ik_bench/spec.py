"""The IK bench's settings: :class:`IkBenchSpec`, its schema and the solver names."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from robomodel.bench.specs import SEED, array, check, integer, number, record, string
from robomodel.errors import ConfigError

SOLVERS = (
    "nr",
    "lm",
    "nr:learned:MODEL",
    "lm:learned:MODEL",
    "batch",
    "learned:MODEL",
    "hybrid:MODEL",
    "tracik",
    "ikpy",
)


def check_solver(name: str) -> None:
    """ConfigError unless ``name`` is one of :data:`SOLVERS` (``MODEL``: a path)."""
    kind, _, path = name.partition(":")
    if name in ("nr", "lm", "batch", "tracik", "ikpy"):
        return
    if kind in ("nr", "lm") and path.startswith("learned:") and len(path) > len("learned:"):
        return
    if kind in ("learned", "hybrid") and path:
        return
    raise ConfigError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}")


# The settings of an IK bench run, their types and ranges (solver names by name, below).
SCHEMA = record(
    {
        "robot": string(),
        "n_poses": integer(1),
        "seed": SEED,
        "solvers": array(string()),
        "solver_processes": integer(1),
        "ikpy_poses": integer(1),
        "tracik_timeout": number(exclusive_minimum=0),
    }
)


@dataclass(frozen=True)
class IkBenchSpec:
    """Everything an IK bench run depends on.

    ``solver_processes``: how many processes ``batch`` and ``hybrid:MODEL``
    split their poses across, inside their cell (a setting of the solver
    measured: the records' ``workers``); ``ikpy_poses``: how many of the poses
    ikpy gets; ``tracik_timeout``: TRAC-IK's wall-clock budget a pose (s).
    """

    robot: str = "tiago-arm"
    n_poses: int = 1000
    seed: int = 0
    solvers: tuple[str, ...] = ("nr", "lm", "batch")
    solver_processes: int = 1
    ikpy_poses: int = 500
    tracik_timeout: float = 0.005

    def __post_init__(self) -> None:
        check(self.to_dict(), SCHEMA, "IkBenchSpec")
        for name in self.solvers:
            check_solver(name)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
