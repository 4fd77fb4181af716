"""The learner registry: one contract test over every registered learner, and the recipe.

Every learner of :mod:`robomodel.learners.registry` is built with its ``test_params``
(small and fast) over its defaults and checked against the learner contract:
scikit-learn's estimator checks for static regressors, save/load bit-identical, partial_fit
where tagged online (equal to fit where tagged exact_online), non-finite input refused,
defaults and search spaces naming real parameters, and every tag true.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.estimator_checks import parametrize_with_checks
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel import saving
from robomodel.errors import ConfigError, ModelError
from robomodel.learners import registry
from robomodel.learners.registry import Dim, Entry, Tags

NAMES = tuple(n for n in registry.names() if registry.available(n))
STATIC = tuple(n for n in NAMES if not registry.get(n).tags.sequence)
# Learners robomodel.saving does not save (no pickle: classes opt in), and why.
NOT_SAVEABLE = {
    "knn": "scikit-learn's KNeighborsRegressor holds a tree that is not plain data",
    "reservoirpy": "ReservoirPy's nodes hold state of another library",
}


def _learner(name: str, **params):
    entry = registry.get(name)
    return entry.make(0, **{**entry.test_params, **params})


def _data(n: int = 80, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 3))
    Y = np.column_stack([np.sin(2 * X[:, 0]) + X[:, 1], X[:, 2] * X[:, 0]])
    return X, Y + 0.01 * rng.normal(size=Y.shape)


# ----------------------------------------------------------------- scikit-learn's checks
# Every static regressor at its registry settings passes all of them (none is expected to
# fail). The sequence learners (pcesn, reservoirpy) keep a state along their input, which
# the checks' shuffled and sliced rows contradict; the tests below hold them to the rest.
@parametrize_with_checks([_learner(n) for n in STATIC])
def test_static_regressors_pass_sklearn_checks(estimator, check) -> None:
    check(estimator)


# ------------------------------------------------------------------------- the facts
@pytest.mark.parametrize("name", NAMES)
def test_defaults_search_space_and_tags_name_real_parameters(name: str) -> None:
    entry = registry.get(name)
    params = entry.load()().get_params()
    for group in (entry.defaults, entry.search_space, entry.test_params):
        assert set(group) <= set(params), f"{name}: {set(group) - set(params)} not parameters"
    if entry.tags.field_columns:
        assert entry.tags.field_columns in params
    assert entry.seeded == ("random_state" in params)
    if entry.seeded:
        assert registry.make(name, seed=7).get_params()["random_state"] == 7
    assert entry.tags.online == hasattr(entry.load(), "partial_fit")
    assert not entry.tags.exact_online or entry.tags.online
    assert entry.tags.max_train is None or entry.tags.max_train > 0
    for dim in entry.search_space.values():
        assert dim.low < dim.high and (dim.low > 0 or not dim.log)


@pytest.mark.parametrize("name", NAMES)
def test_fit_predict_save_load_and_refuse_non_finite_input(name: str, tmp_path: Path) -> None:
    from robomodel.models.forward_dynamics import is_sequence_learner

    X, Y = _data()
    model = _learner(name).fit(X, Y)
    pred = np.asarray(model.predict(X))
    assert pred.shape == Y.shape and np.all(np.isfinite(pred))
    assert is_sequence_learner(model) == registry.get(name).tags.sequence
    # save/load gives the same predictions, bit for bit (or refuses, by name)
    path = tmp_path / f"{name}.npz"
    if name in NOT_SAVEABLE:
        with pytest.raises(ModelError):
            saving.save(model, path)
    else:
        saving.save(model, path)
        np.testing.assert_array_equal(np.asarray(saving.load(path).predict(X)), pred)
    # non-finite input refused at fit and at predict
    bad = X.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError):
        _learner(name).fit(bad, Y)
    bad[5, 1] = np.inf
    with pytest.raises(ValueError):
        model.predict(bad)


@pytest.mark.parametrize("name", [n for n in NAMES if registry.get(n).tags.online])
def test_partial_fit_learns_and_equals_fit_where_exact(name: str) -> None:
    X, Y = _data()
    online = _learner(name)
    for chunk in np.array_split(np.arange(len(X)), 4):
        online.partial_fit(X[chunk], Y[chunk])
    pred = np.asarray(online.predict(X))
    assert pred.shape == Y.shape and np.all(np.isfinite(pred))
    if registry.get(name).tags.exact_online:
        batch = np.asarray(_learner(name).fit(X, Y).predict(X))
        np.testing.assert_allclose(pred, batch, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("name", NAMES)
def test_predictive_std_where_tagged(name: str) -> None:
    X, Y = _data()
    model = _learner(name).fit(X, Y)
    if registry.get(name).tags.predictive_std:
        mean, std = model.predict(X, return_std=True)
        np.testing.assert_allclose(mean, model.predict(X), rtol=1e-10, atol=1e-12)
        assert np.shape(std) == np.shape(mean) and np.all(np.asarray(std) >= 0)
    else:
        with pytest.raises(TypeError):
            model.predict(X, return_std=True)


@pytest.mark.parametrize("name", STATIC)
def test_self_scaling_learners_do_not_care_about_column_units(name: str) -> None:
    """A self-scaling learner predicts the same from inputs in other units (mm for m, ...);
    the others are the ones studies put behind a Standardised wrapper."""
    X, Y = _data()
    scale, shift = np.array([1e3, 1e-2, 50.0]), np.array([5.0, -0.3, 100.0])
    plain = np.asarray(_learner(name).fit(X, Y).predict(X))
    moved = np.asarray(_learner(name).fit(X * scale + shift, Y).predict(X * scale + shift))
    error = np.max(np.abs(moved - plain)) / np.std(plain)
    if registry.get(name).tags.self_scaling:
        assert error < 1e-3, f"{name} changed its predictions by {error:.2g} of their spread"


# ------------------------------------------------------------------------ the registry
def test_names_filter_by_tags_and_unknown_names_are_config_errors() -> None:
    assert "rls" in registry.names(exact_online=True)
    assert "ls" not in registry.names(online=True)
    assert set(registry.names(field_columns=True)) == {"lwr", "xcsf"}
    assert registry.names(max_train=5000) == ("gp",)
    assert set(registry.names(sequence=True)) == {"pcesn", "reservoirpy"}
    with pytest.raises(ConfigError, match="unknown learner 'magic'; choose from ls, "):
        registry.get("magic")
    with pytest.raises(ConfigError, match="unknown tag"):
        registry.names(fast=True)
    with pytest.raises(ConfigError, match="already registered"):
        registry.register(registry.get("ls"))


def test_studies_choose_their_learners_by_tag() -> None:
    from robomodel.bench.studies import adaptation, rmrc, tracking
    from robomodel.bench.studies.rmrc.spec import _parse_dynamics

    online = set(registry.names(online=True, sequence=False))
    assert {"issgpr", "lwpr", "rls"} <= online
    assert set(adaptation.adaptation_learners()) == online == set(tracking.fel_learners())
    assert {"xcsf", "lwpr"} <= set(rmrc.jacobian_learners())
    assert _parse_dynamics("residual:lwpr+online") == ("residual:lwpr", True)
    with pytest.raises(ConfigError, match=r"krr\+online: \+online needs a learner with partial"):
        _parse_dynamics("krr+online")


def test_the_docs_table_is_current() -> None:
    docs = Path(__file__).parents[2] / "docs" / "learners.md"
    assert registry.markdown_table() in docs.read_text(), (
        "docs/learners.md is stale: run `python -m robomodel.learners.registry --update "
        "docs/learners.md`"
    )


# ------------------------------------------------------------------ the new-learner recipe
class MeanOffset(RegressorMixin, BaseEstimator):
    """A learner as CONTRIBUTING.md's recipe writes one: the targets' mean plus a slope."""

    def __init__(self, shrink: float = 0.5, random_state: int = 0) -> None:
        self.shrink = shrink
        self.random_state = random_state

    def fit(self, X, y):
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True)
        self.mean_ = np.mean(y, axis=0)
        self.coef_ = (1 - self.shrink) * np.linalg.lstsq(X - X.mean(0), y - self.mean_)[0]
        self.x_mean_ = X.mean(0)
        return self

    def predict(self, X):
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        return self.mean_ + (X - self.x_mean_) @ self.coef_


@pytest.fixture
def recipe_learner():
    entry = Entry(
        "mean-offset",
        f"{__name__}:MeanOffset",
        "mean offset",
        "The targets' mean plus a shrunk slope (the recipe's example).",
        "linear",
        defaults={"shrink": 0.25},
        search_space={"shrink": Dim(0.0, 0.9)},
    )
    with registry.registered(entry):
        yield entry
    assert "mean-offset" not in registry.names()


def test_a_registered_learner_is_in_every_study_tune_and_the_help(recipe_learner, tmp_path):
    from typer.testing import CliRunner

    from robomodel.bench import tune
    from robomodel.bench.engine import run
    from robomodel.bench.studies import forward_dynamics, regression
    from robomodel.cli import app

    name = recipe_learner.name
    assert name in regression.learners()
    assert name in forward_dynamics.learners() and name in forward_dynamics.available_learners()
    assert forward_dynamics.LEARNER_TITLES[name] == "mean offset"
    assert name in tune.tunable() and set(tune.search_space(name)) == {"shrink"}
    model = forward_dynamics.make_model(name, seed=2, n_joints=2)
    assert model.learner.get_params() == {"shrink": 0.25, "random_state": 2}
    result = CliRunner().invoke(app, ["bench", "regression", "--help"], env={"COLUMNS": "300"})
    assert result.exit_code == 0 and name in result.output
    # ... and it runs: one fold of the regression study.
    spec = regression.RegressionSpec(
        learners=(name,),
        datasets=("simulate:planar-2r",),
        folds=(0,),
        simulate_trajectories=2,
        simulate_duration=2.0,
    )
    summary = run(regression.RegressionStudy(spec), tmp_path, show_progress=False)
    assert not summary.failed and any(r["learner"] == name for r in summary.records)


def test_tags_render_as_words() -> None:
    assert Tags(online=True, max_train=10).names() == ("online", "max_train=10")
