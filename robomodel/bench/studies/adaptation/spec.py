"""The settings of the adaptation study (robomodel.bench.studies.adaptation): its controllers,
learners and :class:`AdaptationSettings` with its SCHEMA."""

from __future__ import annotations

from typing import Any

from robomodel.bench.specs import SEED, check, integer, number, record, string
from robomodel.control import registry as controller_registry
from robomodel.errors import ConfigError
from robomodel.learners import registry

__all__ = ["CONTROLLERS", "SCHEMA", "AdaptationSettings", "adaptation_learners"]

# The study's controllers: those of the controller registry that name it.
CONTROLLERS = controller_registry.names(study="adaptation")


def adaptation_learners() -> tuple[str, ...]:
    """The learners the study can adapt with: registered online static regressors."""
    return registry.names(online=True, sequence=False)


_GAIN = number(0)
# The arguments of AdaptationSettings, their types and ranges.
SCHEMA = record(
    {
        "arm": string(),
        "seed": SEED,
        "learner": string(),
        "baseline": integer(1),
        "field": integer(1),
        "after": integer(1),
        "strength": number(),
        "n_targets": integer(1),
        "radius": number(exclusive_minimum=0),
        "movement_time": number(exclusive_minimum=0),
        "duration": number(exclusive_minimum=0),
        "kp": _GAIN,
        "kv": _GAIN,
        "ki": _GAIN,
        "learn_rate_hz": number(exclusive_minimum=0, maximum=1000),
    }
)


class AdaptationSettings:
    """Every setting of the adaptation study; ``to_dict`` goes into results.json."""

    def __init__(
        self,
        arm: str = "planar-2r",
        seed: int = 0,
        learner: str = "issgpr",
        baseline: int = 16,
        field: int = 48,
        after: int = 24,
        strength: float = 13.0,
        n_targets: int = 8,
        radius: float = 0.1,
        movement_time: float = 0.6,
        duration: float = 1.0,
        kp: float = 5.0,
        kv: float = 15.0,
        ki: float = 50.0,
        learn_rate_hz: float = 100.0,
    ) -> None:
        check({k: v for k, v in locals().items() if k != "self"}, SCHEMA, "AdaptationSettings")
        if not arm.startswith("planar"):
            raise ConfigError(f"the adaptation study runs on a planar arm, not {arm!r}")
        if learner not in adaptation_learners():
            raise ConfigError(
                f"unknown learner {learner!r}; choose an online learner from "
                f"{', '.join(adaptation_learners())}"
            )
        if min(baseline, field, after) < 1:
            raise ConfigError("baseline, field and after need at least one trial each")
        if movement_time <= 0 or duration < movement_time:
            raise ConfigError("need 0 < movement_time <= duration")
        if not 0 < learn_rate_hz <= 1000:
            raise ConfigError(f"learn_rate_hz must be in (0, 1000], got {learn_rate_hz}")
        self.arm, self.seed, self.learner = arm, seed, learner
        self.baseline, self.field, self.after = int(baseline), int(field), int(after)
        self.strength, self.n_targets, self.radius = strength, n_targets, radius
        self.movement_time, self.duration = movement_time, duration
        self.kp, self.kv, self.ki, self.learn_rate_hz = kp, kv, ki, learn_rate_hz

    def to_dict(self) -> dict[str, Any]:
        return dict(vars(self))
