"""The cutting-prediction study's settings: :class:`CuttingPredictionSpec` and its schema."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from robomodel.bench.specs import SEED, array, check, integer, record, string
from robomodel.bench.studies.cutting_prediction.models import DEFAULT_MODELS, MODELS
from robomodel.errors import ConfigError

SCHEMA = record(
    {
        "models": array(string()),
        "seed": SEED,
        "cuts_per_class": integer(4),
        "data": string(),
    }
)


@dataclass(frozen=True)
class CuttingPredictionSpec:
    """Everything a cutting-prediction run depends on.

    ``data`` is a cuts ``.npz`` of :meth:`~robomodel.collect.cutting.CuttingData.save`
    to use; None: the cuts collected with ``seed`` and ``cuts_per_class`` (kept in the
    results folder as ``cuts.npz``).
    """

    models: tuple[str, ...] = DEFAULT_MODELS
    seed: int = 0
    cuts_per_class: int = 75
    data: str | None = None

    def __post_init__(self) -> None:
        check(self.to_dict(), SCHEMA, "CuttingPredictionSpec")
        unknown = [m for m in self.models if m not in MODELS]
        if unknown:
            raise ConfigError(f"unknown models {unknown}; known: {', '.join(MODELS)}")
        if not self.models:
            raise ConfigError("no model given")
        if len(set(self.models)) != len(self.models):
            raise ConfigError(f"a model is named more than once in {list(self.models)}")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["models"] = list(self.models)
        if out["data"] is None:  # JSON Schema's string: leave the field out
            del out["data"]
        return out
