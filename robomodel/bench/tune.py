"""Hyperparameter search with Optuna, on validation trajectories only.

The data set's trajectories are split once: a tuning pool (by default the
last four) and the rest. A trial fits the learner on the pool less one
trajectory and scores the held-out one, for each trajectory of the pool
(leave-one-out inside the pool); its objective is the mean over the pool of

    log10 nMSE(position) + log10 nMSE(velocity)

(one-step prediction; the logs put the two targets, which differ by four
orders of magnitude, on one scale). The trajectories outside the pool are
never seen: the spec written at the end tests on them only (its ``folds``).

Trials run in this process, or in ``jobs`` worker processes or Ray tasks
that share the Optuna storage (an RDB URL such as ``sqlite:///study.db``);
several machines pointing at one storage URL also share a study, which is
Optuna's own distributed mode.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from robomodel.bench.studies.forward_dynamics import (
    MODELS,
    VARIANTS,
    StudySpec,
    check_learner,
    learners,
    load_dataset,
    make_model,
)
from robomodel.errors import ConfigError
from robomodel.eval import protocols
from robomodel.learners import registry
from robomodel.learners.registry import Dim

__all__ = ["objective_value", "search_space", "tunable", "tune"]


def search_space(learner: str) -> dict[str, Dim]:
    """The search space of a learner of the forward-dynamics study (the registry's), less
    the parameters a study variant sets itself (an ESN keeps its Hebbian rate at 0)."""
    check_learner(learner)
    variant = VARIANTS.get(learner)
    base = variant.learner if variant else learner
    if base in MODELS:
        return {}
    space = dict(registry.get(base).search_space)
    for param in variant.params(0) if variant else ():
        space.pop(param, None)
    return space


def tunable() -> tuple[str, ...]:
    """The learners of the forward-dynamics study that have a search space."""
    return tuple(name for name in learners() if _space_or_none(name))


def _space_or_none(name: str) -> dict[str, Dim] | None:
    try:
        return search_space(name)
    except ConfigError:  # not installed here
        return None


def _suggest(trial: Any, space: dict[str, Dim]) -> dict[str, Any]:
    """One point of ``space``, drawn by ``trial`` in the space's order."""
    return {name: dim.suggest(trial, name) for name, dim in space.items()}


def objective_value(
    spec: StudySpec, dataset: str, learner: str, params: dict[str, Any], pool: tuple[int, ...]
) -> float:
    """Mean over the pool's held-out trajectories of log10 nMSE(pos) + log10 nMSE(vel)."""
    data = load_dataset(dataset, spec.data_rate_hz)
    scores = []
    for held in pool:
        train = [data[i] for i in pool if i != held]
        model = make_model(learner, spec.seed, params, data.n_joints).fit(train)
        err = protocols.one_step(model, data[held])
        value = math.log10(float(np.mean(err["position"]))) + math.log10(
            float(np.mean(err["velocity"]))
        )
        scores.append(value if math.isfinite(value) else math.inf)
    return float(np.mean(scores))


def _optimise(
    spec: StudySpec,
    dataset: str,
    learner: str,
    pool: tuple[int, ...],
    storage: str | None,
    study_name: str,
    n_trials: int,
    seed: int,
) -> None:
    """One worker: ``n_trials`` trials against the shared storage."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(
        study_name=study_name, storage=storage, sampler=optuna.samplers.TPESampler(seed=seed)
    )
    space = search_space(learner)

    def objective(trial: Any) -> float:
        return objective_value(spec, dataset, learner, _suggest(trial, space), pool)

    study.optimize(objective, n_trials=n_trials)


def tune(
    spec: StudySpec,
    learner: str,
    n_trials: int,
    *,
    storage: str | None = None,
    study_name: str | None = None,
    pool: tuple[int, ...] | None = None,
    engine: str = "local",
    jobs: int = 1,
    address: str | None = None,
) -> tuple[StudySpec, dict[str, Any]]:
    """Search ``learner``'s hyperparameters; return the tuned spec and a summary.

    The tuned spec keeps ``spec``'s settings, sets ``learner_params[learner]``
    to the best trial's parameters, and ``folds`` to the trajectories outside
    the tuning pool.
    """
    import optuna

    if not search_space(learner):
        raise ConfigError(
            f"no search space for {learner!r}; tunable: {', '.join(sorted(tunable()))}"
        )
    if len(spec.datasets) != 1:
        raise ConfigError("tune one data set at a time: the spec must name exactly one")
    if n_trials < 1 or jobs < 1:
        raise ConfigError("trials and jobs must be >= 1")
    dataset = spec.datasets[0]
    n = len(load_dataset(dataset, spec.data_rate_hz))
    pool = tuple(pool) if pool is not None else tuple(range(max(0, n - 4), n))
    if len(pool) < 2 or any(not 0 <= i < n for i in pool) or len(set(pool)) != len(pool):
        raise ConfigError(f"the tuning pool must be 2+ distinct trajectories of 0..{n - 1}")
    if len(pool) >= n:
        raise ConfigError("the tuning pool must leave trajectories to test on")
    study_name = study_name or f"{dataset}-{learner}"
    if jobs > 1 and storage is None:
        raise ConfigError("parallel trials share their study through --storage (an RDB URL)")
    study = optuna.create_study(
        study_name=study_name, storage=storage, direction="minimize", load_if_exists=True
    )
    done_before = len(study.trials)
    if storage is None:  # in memory: this process is the only worker
        study.sampler = optuna.samplers.TPESampler(seed=spec.seed)
        space = search_space(learner)
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study.optimize(
            lambda trial: objective_value(spec, dataset, learner, _suggest(trial, space), pool),
            n_trials=n_trials,
        )
    else:
        shares = [n_trials // jobs + (1 if w < n_trials % jobs else 0) for w in range(jobs)]
        args = [
            (spec, dataset, learner, pool, storage, study_name, k, spec.seed + w)
            for w, k in enumerate(shares)
            if k
        ]
        _run_workers(args, engine, jobs, address)
        study = optuna.load_study(study_name=study_name, storage=storage)
    finished = [t for t in study.trials if t.value is not None and math.isfinite(t.value)]
    if not finished:
        raise ConfigError(f"no trial of {learner} finished with a finite score")
    best = min(finished, key=lambda t: t.value)
    params = {**spec.learner_params.get(learner, {}), **best.params}
    tested = tuple(i for i in range(n) if i not in pool)
    tuned = replace(
        spec,
        learners=spec.learners if learner in spec.learners else (*spec.learners, learner),
        folds=tested,
        learner_params={**spec.learner_params, learner: params},
        tuning={
            "learner": learner,
            "trials": len(study.trials),
            "pool": list(pool),
            "objective": "mean over the pool of log10 nMSE(position) + log10 nMSE(velocity)",
            "best_value": best.value,
            "storage": storage,
            "study_name": study_name,
        },
    )
    summary = {
        "best_params": best.params,
        "best_value": best.value,
        "trials_run": len(study.trials) - done_before,
        "trials_total": len(study.trials),
        "pool": pool,
        "test_folds": tested,
    }
    return tuned, summary


def _run_workers(args: list[tuple], engine: str, jobs: int, address: str | None) -> None:
    if engine == "ray":
        from robomodel.bench.engine import ray_session

        with ray_session(jobs, address) as ray:
            remote = ray.remote(num_cpus=1)(_optimise)
            ray.get([remote.remote(*a) for a in args])
    elif engine == "local":
        if len(args) == 1:
            _optimise(*args[0])
            return
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(jobs, len(args))) as pool:
            for future in [pool.submit(_optimise, *a) for a in args]:
                future.result()
    else:
        raise ConfigError(f"engine must be 'local' or 'ray', not {engine!r}")
