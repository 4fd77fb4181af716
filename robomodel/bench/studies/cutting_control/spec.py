"""The cutting-control study's settings: :class:`CuttingControlSpec` and its schema."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from robomodel.bench.specs import SEED, array, check, integer, mapping, number, record, string
from robomodel.collect.cutting import TUNING_GRID
from robomodel.control import registry as controller_registry
from robomodel.envs.cutting import CONTROL_CLASSES, MATERIALS
from robomodel.errors import ConfigError

# The study's controllers: those of the controller registry that name it.
CONTROLLERS = controller_registry.names(study="cutting-control")
N_CATEGORIES = 5


# The spec's settings, their types and ranges (class names and counts are checked below).
SCHEMA = record(
    {
        "seed": SEED,
        "trials": integer(1),
        "classes": array(string()),
        "model": {"type": ["string", "null"]},
        "items_per_class": integer(1),
        "horizon": integer(1),
        "iterations_per_step": integer(1),
        "cost": mapping(number()),
        "max_seconds": number(exclusive_minimum=0),
        "grid": mapping(array(number()), keys=("cut_rate", "saw_speed", "stiffness")),
    }
)


@dataclass(frozen=True)
class CuttingControlSpec:
    """Everything a cutting-control run depends on (the fields of ``spec.json``).

    ``model``: the path of a saved DeepMPC (None: no ``deepmpc`` rows); ``cost``:
    :class:`~robomodel.control.mpc.CuttingCost` fields over :data:`DEEPMPC_COST`;
    ``grid``: the stiffness candidates of the tuning.
    """

    seed: int = 0
    trials: int = 5
    classes: tuple[str, ...] = CONTROL_CLASSES
    model: str | None = None
    items_per_class: int = 5
    horizon: int = 50
    iterations_per_step: int = 12
    cost: dict[str, float] = field(default_factory=dict)
    max_seconds: float = 15.0
    grid: dict[str, tuple[float, ...]] = field(default_factory=lambda: dict(TUNING_GRID))

    def __post_init__(self) -> None:
        # Lists (from JSON or YAML) as tuples: one spec, one set of cell keys. A bare string
        # is one class, not its letters.
        classes = (self.classes,) if isinstance(self.classes, str) else self.classes
        object.__setattr__(self, "classes", tuple(classes))
        object.__setattr__(self, "grid", {k: tuple(v) for k, v in self.grid.items()})
        for c in self.classes:
            if c not in MATERIALS:
                raise ConfigError(f"unknown material {c!r}; known: {', '.join(MATERIALS)}")
        if len(self.classes) < N_CATEGORIES:
            raise ConfigError(f"at least {N_CATEGORIES} classes are needed (one per category)")
        if self.trials < 1 or self.items_per_class < 1:
            raise ConfigError("trials and items_per_class must be >= 1")
        check(self.to_dict(), SCHEMA, "CuttingControlSpec")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["classes"] = list(self.classes)
        out["grid"] = {k: list(v) for k, v in self.grid.items()}
        return out

    @property
    def controllers(self) -> list[str]:
        """The controllers this run compares: the model's two only when there is a model."""
        extra = ["deepmpc", "deepmpc-unguarded"] if self.model is not None else []
        return ["generic", "cluster", "tuned", "saw-guarded", *extra]
