"""The learners robomodel knows, by name: class, defaults, tags and search space.

Every study, ``robomodel tune``, the learning controllers and the command
line's help read this one table; a learner added here is usable in all of them.
Classes are named as ``"module:Class"`` strings and imported on first use, so
reading the table imports neither torch nor an optional dependency such as
ReservoirPy.

Tags, in the manner of scikit-learn's estimator tags (:class:`Tags`), say what
a learner can do; studies choose their learners by them, e.g.
``names(online=True)`` for the learners that update one sample at a time.

>>> from robomodel.learners import registry
>>> dict(registry.get("ridge").defaults)
{'alpha': 0.001}
>>> "rls" in registry.names(exact_online=True)
True
>>> registry.make("rbfn", seed=3).get_params()["random_state"]
3
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from importlib.util import find_spec
from types import MappingProxyType
from typing import Any

from robomodel.errors import ConfigError
from robomodel.files import GENERATED_END, replace_generated, table_command

__all__ = [
    "Dim",
    "Entry",
    "Tags",
    "available",
    "get",
    "make",
    "markdown_table",
    "names",
    "register",
    "registered",
    "unregister",
]


@dataclass(frozen=True)
class Dim:
    """One dimension of a search space: a number in [low, high].

    ``log`` samples it on a log scale, ``integer`` as an integer, ``step`` on a
    grid from ``low`` (Optuna's ``suggest_int`` / ``suggest_float``).
    """

    low: float
    high: float
    log: bool = False
    integer: bool = False
    step: float | None = None

    def suggest(self, trial: Any, name: str) -> Any:
        """A value drawn by an Optuna ``trial`` for the parameter ``name``."""
        if self.integer:
            step = 1 if self.step is None else int(self.step)
            return trial.suggest_int(name, int(self.low), int(self.high), step=step, log=self.log)
        return trial.suggest_float(name, self.low, self.high, step=self.step, log=self.log)

    def describe(self) -> str:
        kind = "int" if self.integer else "float"
        scale = ", log" if self.log else (f", step {self.step:g}" if self.step else "")
        return f"{kind} [{self.low:g}, {self.high:g}{scale}]"


@dataclass(frozen=True)
class Tags:
    """What a learner can do (facts the contract test checks).

    Attributes
    ----------
    online : has ``partial_fit`` (one sample or batch at a time).
    exact_online : ``partial_fit`` over the data equals ``fit`` on it within float
        tolerance (recursive least squares, Bayesian updates).
    self_scaling : standardises (or normalises) its own input columns, so it needs no
        :class:`~robomodel.learners.Standardised` wrapper.
    sequence : takes a list of (T_i, d) sequences and keeps a state along each
        (``reset`` / ``step``); the reservoirs.
    predictive_std : ``predict(X, return_std=True)`` gives a predictive std.
    max_train : memory-based: keeps (and inverts) its training set, so studies give it at
        most this many samples; None: no limit.
    field_columns : the parameter that restricts its receptive fields (conditions) to some
        input columns, e.g. the joint positions; None: it has none.
    requires : an optional module it needs; None: only robomodel's dependencies.
    """

    online: bool = False
    exact_online: bool = False
    self_scaling: bool = False
    sequence: bool = False
    predictive_std: bool = False
    max_train: int | None = None
    field_columns: str | None = None
    requires: str | None = None

    def names(self) -> tuple[str, ...]:
        """The tags that are set, as words (``max_train=5000``, ``field_columns=...``)."""
        out = []
        for f in fields(self):
            value = getattr(self, f.name)
            if value is True:
                out.append(f.name)
            elif value not in (None, False):
                out.append(f"{f.name}={value}")
        return tuple(out)


@dataclass(frozen=True)
class Entry:
    """One learner of the registry.

    Attributes
    ----------
    name : the name studies and the command line use.
    cls : the class as ``"module:Class"``, imported by :meth:`load`.
    title : for tables and figures.
    summary : one line for ``--help`` and the docs.
    family : linear, basis functions, locally weighted, mixture, neural, reservoir, ...
    defaults : the validated defaults every study starts from (a study's own settings
        override them); the class's own defaults for every parameter not named.
    seeded : takes ``random_state`` (the study's seed).
    tags : see :class:`Tags`.
    search_space : parameter -> :class:`Dim`, for ``robomodel tune``; empty: not tunable.
    test_params : small, fast settings for the contract test.
    """

    name: str
    cls: str
    title: str
    summary: str
    family: str
    defaults: Mapping[str, Any] = field(default_factory=dict)
    seeded: bool = True
    tags: Tags = field(default_factory=Tags)
    search_space: Mapping[str, Dim] = field(default_factory=dict)
    test_params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if ":" not in self.cls:
            raise ConfigError(
                f"learner {self.name!r}: cls must be 'module:Class', not {self.cls!r}"
            )
        # Read-only views, so that no caller can change the registry through an entry.
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))
        object.__setattr__(self, "search_space", MappingProxyType(dict(self.search_space)))
        object.__setattr__(self, "test_params", MappingProxyType(dict(self.test_params)))

    def load(self) -> type:
        """The learner's class (imports its module)."""
        module, _, qualname = self.cls.partition(":")
        try:
            return getattr(importlib.import_module(module), qualname)
        except ImportError as err:
            hint = f" (pip install {self.tags.requires})" if self.tags.requires else ""
            raise ConfigError(f"learner {self.name!r} is not installed here{hint}: {err}") from err

    def make(self, seed: int = 0, **params: Any) -> Any:
        """A fresh learner: the defaults, ``random_state=seed`` if seeded, then ``params``."""
        seeded = {"random_state": seed} if self.seeded else {}
        return self.load()(**{**self.defaults, **seeded, **params})


# Default settings: chosen on validation trajectories 3-6 -> 7 of simulate:planar-3r, never on
# a test fold (benchmarks/validate_regression.py); the same on every data set (the regression
# study standardises every learner's inputs and targets, so they mean the same everywhere).
_ENTRIES: tuple[Entry, ...] = (
    Entry(
        "ls",
        "robomodel.learners.linear:LeastSquares",
        "least squares",
        "Ordinary least squares, the linear baseline.",
        "linear",
        seeded=False,
    ),
    Entry(
        "ridge",
        "robomodel.learners.linear:Ridge",
        "ridge",
        "Ridge regression (L2-penalised least squares).",
        "linear",
        defaults={"alpha": 1e-3},
        seeded=False,
    ),
    Entry(
        "rls",
        "robomodel.learners.linear:RecursiveLeastSquares",
        "RLS",
        "Recursive least squares, exact online, with optional forgetting.",
        "linear",
        seeded=False,
        tags=Tags(online=True, exact_online=True),
    ),
    Entry(
        "blr",
        "robomodel.learners.linear:BayesianLinearRegression",
        "Bayesian linear regression",
        "Conjugate Normal-Inverse-Gamma linear regression with a Student-t predictive.",
        "linear",
        seeded=False,
        tags=Tags(online=True, exact_online=True, predictive_std=True),
    ),
    Entry(
        "linear",
        "sklearn.linear_model:LinearRegression",
        "linear LS",
        "scikit-learn's LinearRegression, the forward-dynamics study's linear baseline.",
        "linear",
        seeded=False,
    ),
    Entry(
        "rbfn",
        "robomodel.learners.basis:RBFN",
        "RBFN",
        "Radial basis function network: Gaussian features on k-means centres, ridge readout.",
        "basis functions",
        defaults={"centres": "kmeans", "n_centres": 200, "overlap": 2.0},
        test_params={"n_centres": 10},
    ),
    Entry(
        "krr",
        "robomodel.learners.basis:KernelRidge",
        "kernel ridge",
        "Kernel ridge regression with a Gaussian kernel.",
        "basis functions",
        defaults={"length_scale": 4.0, "alpha": 0.1},
        seeded=False,
        # Memory-based learners keep (and invert) their training set: they see at most this
        # many samples, drawn evenly from the training trajectories, and the records say so.
        tags=Tags(max_train=3000),
    ),
    Entry(
        "gp",
        "robomodel.learners.gp:GaussianProcess",
        "GP",
        "Gaussian process (GPyTorch): exact on small sets, sparse variational beyond.",
        "basis functions",
        tags=Tags(self_scaling=True, predictive_std=True, max_train=5000),
        search_space={"n_inducing": Dim(64, 512, log=True, integer=True)},
        test_params={"method": "exact", "max_iter": 1},
    ),
    Entry(
        "irfrls",
        "robomodel.learners.basis:IRFRLS",
        "I-RFRLS",
        "Incremental random Fourier features with recursive least squares.",
        "basis functions",
        defaults={"n_features": 1000, "length_scale": 4.0, "alpha": 0.1},
        tags=Tags(online=True, exact_online=True),
        test_params={"n_features": 50},
    ),
    Entry(
        "issgpr",
        "robomodel.learners.basis:ISSGPR",
        "I-SSGPR",
        "Incremental sparse spectrum GP regression (random Fourier features, Bayesian).",
        "basis functions",
        defaults={"n_frequencies": 500, "length_scale": 4.0},
        tags=Tags(online=True, exact_online=True, predictive_std=True),
        test_params={"n_frequencies": 25},
    ),
    Entry(
        "lwr",
        "robomodel.learners.local:LWR",
        "LWR",
        "Locally weighted regression: fixed receptive fields, one linear model each.",
        "locally weighted",
        defaults={"centres": "kmeans", "n_fields": 100, "overlap": 0.8, "ridge": 0.1},
        # field_columns: receptive fields on the joint positions only. Every task's inputs
        # start with q, and given q the targets are (nearly) linear in the rest: tau in ddq,
        # the hand's velocity in dq. On validation it won: 0.14 against 0.35 for LWR on all
        # columns (each against its best setting on all columns).
        tags=Tags(self_scaling=True, field_columns="field_columns"),
        test_params={"n_fields": 3},
    ),
    Entry(
        "lwpr",
        "robomodel.learners.lwpr:LWPR",
        "LWPR",
        "Locally weighted projection regression: receptive fields grown online.",
        "locally weighted",
        defaults={"init_D": 1.0},
        tags=Tags(online=True, self_scaling=True, predictive_std=True),
        test_params={"init_D": 0.5},
    ),
    Entry(
        "lwbr",
        "robomodel.learners.local:LWBR",
        "LWBR",
        "Locally weighted Bayesian regression: a local linear model per query, Student-t.",
        "locally weighted",
        tags=Tags(self_scaling=True, predictive_std=True),
        search_space={
            "n_neighbors": Dim(25, 400, log=True, integer=True),
            "prior_scale": Dim(0.3, 100.0, log=True),
        },
        test_params={"n_neighbors": 30},
    ),
    Entry(
        "xcsf",
        "robomodel.learners.xcsf:XCSF",
        "XCSF",
        "Learning classifier system: rotating ellipsoid conditions, linear (RLS) predictions.",
        "locally weighted",
        # delta_rls: the prior variance of each local model's weights (P0 = delta I, targets
        # and inputs standardised). The learner's 1000 is almost flat, and a 21-input local
        # model of a 7-DoF arm fitted on the few samples its field holds then extrapolates
        # wildly. On the validation trajectories (fit 3-6, score 7) 0.1 against 1000:
        # planar-3r 0.065 / 0.066, Baxter 0.40 / 73, KUKA 3.6 / 82 (1: 0.11, 0.27, 4.6), so
        # 0.1 serves all three.
        defaults={
            "n_iterations": 60000,
            "population_size": 800,
            "epsilon0": 0.2,
            "cover_width_range": (0.5, 2.0),
            "delta_rls": 0.1,
        },
        # condition_columns: conditions on the joint positions only (see lwr): on validation
        # 0.066 against 0.23 on all columns.
        tags=Tags(online=True, field_columns="condition_columns"),
        test_params={"n_iterations": 300, "population_size": 30},
    ),
    Entry(
        "gmr",
        "robomodel.learners.mixture:GMR",
        "GMR",
        "Gaussian mixture regression: the conditional of a joint Gaussian mixture.",
        "mixture",
        # reg_covar: added to every component's covariance diagonal (standardised units). At
        # scikit-learn's 1e-6 a component's conditional slope Sigma_yx Sigma_xx^-1 follows
        # the few samples it holds and extrapolates. On the validation trajectories (fit 3-6,
        # score 7), 10 components, reg_covar 1e-6 / 1e-3 / 1e-2 / 1e-1: planar-3r 1.44 / 1.05
        # / 0.41 / 0.66, Baxter 40 / 0.59 / 0.57 / 0.56, KUKA 2023 / 6.0 / 2.6 / 2.1; 1e-2
        # serves all.
        defaults={"n_components": 10, "reg_covar": 1e-2},
        tags=Tags(self_scaling=True, predictive_std=True, max_train=10000),
        test_params={"n_components": 2, "max_iter": 50},
    ),
    Entry(
        "knn",
        "sklearn.neighbors:KNeighborsRegressor",
        "k nearest neighbours",
        "scikit-learn's k-nearest-neighbour regression (the mean of the k closest samples).",
        "locally weighted",
        defaults={"n_neighbors": 5},
        seeded=False,
    ),
    Entry(
        "mlp",
        "robomodel.learners.neural:MLP",
        "MLP",
        "Multilayer perceptron (PyTorch), trained by Adam on standardised columns.",
        "neural",
        tags=Tags(online=True, self_scaling=True),
        test_params={
            "hidden_layers": (16,),
            "max_epochs": 30,
            "learning_rate": 1e-2,
            "batch_size": 32,
        },
    ),
    Entry(
        "pcesn",
        "robomodel.learners.reservoir:PCESN",
        "PC-ESN++",
        "Echo state network with a Hebbian principal-component layer and a Bayesian readout.",
        "reservoir",
        tags=Tags(online=True, sequence=True, predictive_std=True),
        search_space={
            "n_reservoir": Dim(100, 400, integer=True, step=50),
            "spectral_radius": Dim(0.1, 0.99),
            "leak_rate": Dim(0.05, 1.0, log=True),
            "input_scaling": Dim(0.005, 0.5, log=True),
            "prior_scale": Dim(0.1, 30.0, log=True),
            "hebbian_rate": Dim(1e-4, 3e-2, log=True),
        },
        test_params={"n_reservoir": 20},
    ),
    Entry(
        "reservoirpy",
        "robomodel.learners.peers:ReservoirPyESN",
        "ReservoirPy ESN",
        "ReservoirPy's echo state network behind the sequence-learner API; its defaults "
        "are PC-ESN++'s reservoir settings.",
        "reservoir",
        tags=Tags(online=True, sequence=True, requires="reservoirpy"),
        test_params={"n_reservoir": 20},
    ),
)

_REGISTRY: dict[str, Entry] = {e.name: e for e in _ENTRIES}
_TAGS = tuple(f.name for f in fields(Tags))


def get(name: str) -> Entry:
    """The entry of learner ``name``; ConfigError naming the learners if there is none."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown learner {name!r}; choose from {', '.join(_REGISTRY)}") from None


def names(**tags: Any) -> tuple[str, ...]:
    """The learners whose tags match, in registry order.

    A tag given as True matches a set tag (a true flag, a ``max_train`` or a
    ``field_columns``), False an unset one, anything else by equality:
    ``names(online=True, sequence=False)``.
    """
    unknown = [t for t in tags if t not in _TAGS]
    if unknown:
        raise ConfigError(f"unknown tag(s) {unknown}; tags are {', '.join(_TAGS)}")

    def matches(entry: Entry) -> bool:
        for tag, wanted in tags.items():
            value = getattr(entry.tags, tag)
            if isinstance(wanted, bool):
                if (value not in (None, False)) != wanted:
                    return False
            elif value != wanted:
                return False
        return True

    return tuple(name for name, entry in _REGISTRY.items() if matches(entry))


def make(name: str, seed: int = 0, **params: Any) -> Any:
    """A fresh learner ``name``: its defaults, ``random_state=seed`` where it takes one, then
    ``params`` (which override both)."""
    return get(name).make(seed, **params)


def available(name: str) -> bool:
    """Whether learner ``name``'s code and optional dependency are installed here."""
    entry = get(name)
    needed = [entry.cls.partition(":")[0].split(".")[0]]
    if entry.tags.requires:
        needed.append(entry.tags.requires)
    return all(find_spec(module) is not None for module in needed)


def register(entry: Entry) -> Entry:
    """Add ``entry`` (a user's own learner); ConfigError if its name is taken."""
    if not isinstance(entry, Entry):
        raise ConfigError(f"register takes a registry Entry, not {type(entry).__name__}")
    if entry.name in _REGISTRY:
        raise ConfigError(f"a learner named {entry.name!r} is already registered")
    _REGISTRY[entry.name] = entry
    return entry


def unregister(name: str) -> None:
    """Remove learner ``name`` (ConfigError if there is none)."""
    get(name)
    del _REGISTRY[name]


@contextmanager
def registered(entry: Entry) -> Iterator[Entry]:
    """``entry`` registered for the duration of a ``with`` block (tests, notebooks)."""
    register(entry)
    try:
        yield entry
    finally:
        _REGISTRY.pop(entry.name, None)


def _value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_value(v) for v in value) + ")"
    return repr(value) if isinstance(value, str) else str(value)


def markdown_table() -> str:
    """The Markdown table of every learner: name, title, family, tags, defaults, search space
    (docs/learners.md is this table; ``python -m robomodel.learners.registry`` prints it)."""
    rows = [
        "| name | learner | family | tags | defaults | search space |",
        "|---|---|---|---|---|---|",
    ]
    for entry in _REGISTRY.values():
        tags = [*entry.tags.names(), *(["seeded"] if entry.seeded else [])]
        defaults = ", ".join(f"{k}={_value(v)}" for k, v in entry.defaults.items())
        space = ", ".join(f"{k}: {d.describe()}" for k, d in entry.search_space.items())
        rows.append(
            f"| `{entry.name}` | {entry.title}: {entry.summary} | {entry.family} | "
            f"{', '.join(tags) or '-'} | {defaults or '-'} | {space or '-'} |"
        )
    return "\n".join(rows) + "\n"


_BEGIN = "<!-- learners table: generated by python -m robomodel.learners.registry --update -->"
_END = GENERATED_END


def _update(path: str) -> None:
    """Replace the generated table of the Markdown file ``path`` (between its markers)."""
    replace_generated(path, _BEGIN, markdown_table())


if __name__ == "__main__":
    import sys

    table_command(sys.argv[1:], _update, markdown_table)
