"""The IK study's settings: :class:`IkStudySpec`, its schema and the variants of its tables."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from robomodel.bench.specs import SEED, array, check, integer, mapping, number, record, string
from robomodel.errors import ConfigError

ENCODINGS = ("none", "quaternion", "matrix", "6d")
SCALERS = ("none", "standard", "minmax", "maxabs", "robust")
NETWORKS = ("simple-mlp", "deep-mlp", "subnet-mlp", "cnn", "simple-rnn", "lstm")
CURRICULA = ("none", "distance-plateau", "distance-threshold", "count-plateau", "count-threshold")
TABLES = ("encoding", "scaler", "network", "curriculum", "classic")


_CAPS = mapping(integer(1), keys=NETWORKS)
# The settings of the reproduction, their types and ranges.
SCHEMA = record(
    {
        "robot": string(),
        "samples_small": integer(100),
        "samples": integer(100),
        "seed": SEED,
        "lr_start": number(exclusive_minimum=0),
        "lr_min": number(exclusive_minimum=0),
        "patience": integer(1),
        "max_epochs": integer(1),
        "epoch_caps": _CAPS,
        "train_caps": _CAPS,
        "curriculum_parts": integer(1),
        "ours_params": mapping(),
        "ours_epochs": integer(1),
        "tables": array(string(TABLES)),
    }
)


@dataclass(frozen=True)
class IkStudySpec:
    """The scale and settings of the reproduction (defaults: about 15 minutes on 2 cores)."""

    robot: str = "tiago-arm"
    samples_small: int = 10_000  # Tables 2 and 3 (the study's size)
    samples: int = 20_000  # Tables 4-6 (the study: 100,000)
    seed: int = 0
    lr_start: float = 0.1
    lr_min: float = 1e-4
    patience: int = 10
    max_epochs: int = 200  # the study: 500
    epoch_caps: dict[str, int] = field(
        default_factory=lambda: {"deep-mlp": 10, "cnn": 10, "lstm": 2}
    )
    train_caps: dict[str, int] = field(default_factory=lambda: {"lstm": 1000})
    curriculum_parts: int = 4
    # Ours: a 4 x 256 SiLU MLP trained on the pose distance (rho = 0.2 m/rad).
    ours_params: dict[str, Any] = field(
        default_factory=lambda: {"num_layers": [4], "units": [256], "activation": "silu"}
    )
    ours_epochs: int = 40
    tables: tuple[str, ...] = TABLES

    def __post_init__(self) -> None:
        check(self.to_dict(), SCHEMA, "IkStudySpec")
        if self.samples_small < 100 or self.samples < 100:
            raise ConfigError("the study needs at least 100 samples per data set")
        unknown = set(self.tables) - set(TABLES)
        if unknown:
            raise ConfigError(f"unknown tables {sorted(unknown)}; choose from {TABLES}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
