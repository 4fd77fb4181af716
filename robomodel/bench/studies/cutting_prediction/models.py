"""The cutting-prediction study's models: :data:`MODELS`, name -> factory(seed)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from robomodel.errors import ConfigError


def _deepmpc(**options: Any) -> Callable[[int], Any]:
    def make(seed: int) -> Any:
        try:
            from robomodel.learners.neural import deepmpc
        except ImportError as err:
            raise ConfigError(
                "the deepmpc models need robomodel.learners.neural.deepmpc, which is not "
                f"installed in this checkout ({err})"
            ) from err
        return deepmpc.DeepMPC(random_state=seed, **options)

    return make


@dataclass(frozen=True)
class OneStep:
    """A one-step model: registry learner ``learner`` (``params`` over its defaults) rolled out
    step by step on ``n_vel`` past velocities and ``n_force`` past forces, fitted on at most
    ``max_rows`` windows; ``standardise`` puts it behind a StandardScaler."""

    learner: str
    params: dict[str, Any]
    n_vel: int
    n_force: int
    max_rows: int
    standardise: bool = False


ONE_STEP = {
    # kNN measures distances between columns of different units: standardise them.
    "knn": OneStep("knn", {}, 3, 3, 100_000, standardise=True),
    "gmm-linear": OneStep("gmr", {"n_components": 20, "reg_covar": 1e-4}, 2, 2, 40_000),
    "gp": OneStep(
        "gp", {"method": "sparse", "n_inducing": 256, "max_opt_samples": 2000}, 2, 2, 20_000
    ),
}


def _one_step(kind: str) -> Callable[[int], Any]:
    def make(seed: int) -> Any:
        from robomodel.learners import registry
        from robomodel.models.sequence_baselines import OneStepRollout

        setting = ONE_STEP[kind]

        def learner() -> Any:
            core = registry.make(setting.learner, seed, **setting.params)
            if not setting.standardise:
                return core
            from sklearn.pipeline import make_pipeline
            from sklearn.preprocessing import StandardScaler

            return make_pipeline(StandardScaler(), core)

        return OneStepRollout(
            learner,
            n_vel=setting.n_vel,
            n_force=setting.n_force,
            max_rows=setting.max_rows,
            random_state=seed,
        )

    return make


def _baseline(name: str) -> Callable[[int], Any]:
    def make(seed: int) -> Any:
        from robomodel.models import sequence_baselines as sb

        return {
            "persistence": lambda: sb.Persistence(),
            "constant-velocity": lambda: sb.ConstantVelocity(),
            "linear-ss": lambda: sb.LinearStateSpace(),
            "armax": lambda: sb.ARMAX(),
            "mlp": lambda: sb.WindowMLP(random_state=seed),
            "rnn": lambda: sb.RecurrentSequence(random_state=seed),
            "rnn-elman": lambda: sb.RecurrentSequence(cell="elman", random_state=seed),
        }[name]()

    return make


MODELS: dict[str, Callable[[int], Any]] = {
    "persistence": _baseline("persistence"),
    "constant-velocity": _baseline("constant-velocity"),
    "linear-ss": _baseline("linear-ss"),
    "armax": _baseline("armax"),
    "knn": _one_step("knn"),
    "gmm-linear": _one_step("gmm-linear"),
    "gp": _one_step("gp"),
    "mlp": _baseline("mlp"),
    "rnn": _baseline("rnn"),
    "rnn-elman": _baseline("rnn-elman"),
    "deepmpc": _deepmpc(),
    "deepmpc-no-recurrence": _deepmpc(recurrent=False),
    "deepmpc-random-init": _deepmpc(pretrain=False),
}
"""Model name -> factory(seed) of a :class:`~robomodel.models.sequence.SequenceModel`."""
DEFAULT_MODELS = tuple(MODELS)
