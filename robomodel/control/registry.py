"""The controllers robomodel knows, by name: class, title, family, tags and source.

Every name a study's ``--controllers`` option takes is one entry here, and the studies
(tracking, rmrc, adaptation, cutting-control), their command-line help and
docs/controllers.md read this one table. A study computes only what it alone knows (the
arm's gains and torque limits, the models it fitted, its per-arm settings) and calls
:func:`make`. Classes are named as ``"module:Class"`` strings and imported on first use, so
reading the table imports neither torch nor a study.

A name ending in ``:LEARNER`` (``fel:LEARNER``, ``ct-learned:LEARNER``) takes any learner
of :mod:`robomodel.learners.registry` whose tags match the entry's ``learners``:
``fel:lwpr`` is the ``fel:LEARNER`` controller with LWPR. :func:`parse` resolves such a
name in one place and refuses an unknown learner with a ConfigError that lists the
choices.

Tags (:class:`Tags`) say what a controller needs and how it learns; studies choose their
controllers by them, e.g. ``names(study="tracking")``.

>>> from robomodel.control import registry
>>> registry.get("pd").cls
'robomodel.control.pd:PD'
>>> "fel:LEARNER" in registry.names(study="tracking", learns="online")
True
>>> registry.parse("fel:lwpr")[1]
'lwpr'
>>> registry.make("pd", kp=10.0, kd=1.0).kp.tolist()
[10.0]
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

from robomodel.errors import ConfigError
from robomodel.files import GENERATED_END, replace_generated, table_command

__all__ = [
    "FAMILIES",
    "LEARNS",
    "Entry",
    "Tags",
    "get",
    "help_text",
    "make",
    "markdown_table",
    "names",
    "parse",
    "register",
    "registered",
    "unregister",
]

FAMILIES = (
    "feedback",
    "model-based",
    "learning",
    "operational-space (RMRC)",
    "force (cutting)",
    "MPC",
)
"""The families of controllers, in the order the docs table lists them."""
LEARNS = ("batch", "episodic", "online")
"""How a controller learns: ``batch`` (its model is fitted on data before the run, then
frozen), ``episodic`` (it changes between episodes, ``update(episode)``), ``online`` (it
learns during the run, ``observe(...)`` at every step)."""
# What the model or the Jacobian a controller uses is: the plant's own, a nominal model (the
# rigid body without what is hidden), a frozen one, or one learned from data.
_SOURCES_OF_MODELS = ("true", "nominal", "frozen", "learned")
# A parametric name: a prefix, a colon and an upper-case word (the learner it takes).
_PLACEHOLDER = re.compile(r"(?P<prefix>[^:]+):(?P<word>[A-Z]+)")


@dataclass(frozen=True)
class Tags:
    """What a controller needs and how it learns (facts the contract test checks).

    Attributes
    ----------
    dynamics : the model of the arm's (or the task's) dynamics it acts through: ``true``
        (the plant's own, an oracle), ``nominal`` (the rigid body without what is hidden),
        ``learned`` (fitted on data); None: it uses none.
    kinematics : the task Jacobian it acts through: ``true``, ``frozen`` (the true one of
        one posture) or ``learned``; None: it works in joint space.
    learner : it is built around a learner of the learner registry, named by the
        ``NAME:LEARNER`` suffix or by one of the study's options (``--learner``,
        ``--dynamics``).
    learns : how it learns (:data:`LEARNS`); None: it does not.
    studies : the studies that run it (their ``--controllers`` choices).
    """

    dynamics: str | None = None
    kinematics: str | None = None
    learner: bool = False
    learns: str | None = None
    studies: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("dynamics", "kinematics"):
            value = getattr(self, name)
            if value is not None and value not in _SOURCES_OF_MODELS:
                raise ConfigError(
                    f"Tags.{name} must be one of {', '.join(_SOURCES_OF_MODELS)} or None, "
                    f"not {value!r}"
                )
        if self.learns is not None and self.learns not in LEARNS:
            raise ConfigError(f"Tags.learns must be one of {', '.join(LEARNS)} or None")
        object.__setattr__(self, "studies", tuple(self.studies))

    def names(self) -> tuple[str, ...]:
        """The tags that are set, as words (``dynamics=learned``, ``learner``), studies aside."""
        out = []
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "studies":
                continue
            if value is True:
                out.append(f.name)
            elif value not in (None, False):
                out.append(f"{f.name}={value}")
        return tuple(out)


@dataclass(frozen=True)
class Entry:
    """One controller of the registry.

    Attributes
    ----------
    name : the name a study's ``--controllers`` takes; one ending in ``:LEARNER`` takes a
        learner (``fel:lwpr``).
    cls : the class as ``"module:Class"``, imported by :meth:`load`.
    title : for tables, figures and ``--help``.
    summary : one line for the docs: what it does and its maths in words.
    family : one of :data:`FAMILIES`.
    defaults : the settings that make this controller what it is (``on_failure="half"``);
        a study's own settings override them, the class's defaults fill the rest.
    seeded : takes ``seed`` (the study's seed).
    tags : see :class:`Tags`.
    learners : the learner-registry tags that choose the LEARNER of a ``NAME:LEARNER``
        controller (``{"online": True, "sequence": False}``).
    learner_param : the constructor parameter :func:`make` gives the learner of the suffix
        (built by the learner registry); None: the study builds what the learner goes into
        (``ct-learned:LEARNER``: an identified inverse-dynamics model).
    source : the paper, or the study, where the controller comes from; None: none.
    test_params : small, fast settings for the contract test, over the study's.
    """

    name: str
    cls: str
    title: str
    summary: str
    family: str
    defaults: Mapping[str, Any] = field(default_factory=dict)
    seeded: bool = False
    tags: Tags = field(default_factory=Tags)
    learners: Mapping[str, Any] = field(default_factory=dict)
    learner_param: str | None = None
    source: str | None = None
    test_params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if ":" not in self.cls:
            raise ConfigError(
                f"controller {self.name!r}: cls must be 'module:Class', not {self.cls!r}"
            )
        if self.family not in FAMILIES:
            raise ConfigError(
                f"controller {self.name!r}: family must be one of {', '.join(FAMILIES)}, "
                f"not {self.family!r}"
            )
        placeholder = _PLACEHOLDER.fullmatch(self.name)
        if placeholder is not None and placeholder["word"] != "LEARNER":
            raise ConfigError(
                f"controller {self.name!r}: a parametric name ends in ':LEARNER' (the only "
                "argument a controller name takes)"
            )
        if ":" in self.name and placeholder is None:
            raise ConfigError(f"controller {self.name!r}: a ':' only comes before 'LEARNER'")
        if (placeholder is not None) != bool(self.learners):
            raise ConfigError(
                f"controller {self.name!r}: a NAME:LEARNER controller, and only one, says "
                "which learners it takes (learners={...} of learner-registry tags)"
            )
        if self.learner_param is not None and placeholder is None:
            raise ConfigError(f"controller {self.name!r}: learner_param needs a :LEARNER name")
        # Read-only views, so that no caller can change the registry through an entry.
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))
        object.__setattr__(self, "learners", MappingProxyType(dict(self.learners)))
        object.__setattr__(self, "test_params", MappingProxyType(dict(self.test_params)))

    @property
    def prefix(self) -> str | None:
        """``fel`` of ``fel:LEARNER``; None for a name without a learner."""
        placeholder = _PLACEHOLDER.fullmatch(self.name)
        return None if placeholder is None else placeholder["prefix"]

    def learner_choices(self) -> tuple[str, ...]:
        """The learners of a ``NAME:LEARNER`` controller (empty for any other)."""
        if not self.learners:
            return ()
        from robomodel.learners import registry as learners

        return learners.names(**self.learners)

    def load(self) -> type:
        """The controller's class (imports its module)."""
        module, _, qualname = self.cls.partition(":")
        try:
            return getattr(importlib.import_module(module), qualname)
        except (ImportError, AttributeError) as err:
            raise ConfigError(f"controller {self.name!r}: cannot load {self.cls}: {err}") from err

    def make(
        self,
        seed: int = 0,
        *,
        learner_name: str | None = None,
        learner_params: Mapping[str, Any] | None = None,
        **params: Any,
    ) -> Any:
        """A fresh controller: the defaults, ``seed`` if seeded, the learner ``learner_name``
        (registry defaults, then ``learner_params``, seeded) as ``learner_param``, then
        ``params``, which override all of them."""
        kwargs: dict[str, Any] = dict(self.defaults)
        if self.seeded:
            kwargs["seed"] = seed
        if learner_name is not None and self.learner_param is not None:
            from robomodel.learners import registry as learners

            kwargs[self.learner_param] = learners.make(
                learner_name, seed, **dict(learner_params or {})
            )
        return self.load()(**{**kwargs, **params})


def _entries() -> tuple[Entry, ...]:
    tracking, rmrc, adaptation = ("tracking",), ("rmrc",), ("adaptation",)
    cutting = ("cutting-control",)
    study = "the intelligent-control study"
    survey = "Sigaud, Salaün and Padois 2011 (on-line regression for robot models)"
    deepmpc = "Lenz, Knepper and Saxena 2015 (DeepMPC), section VII-C"
    online_static = {"online": True, "sequence": False}
    return (
        # -- joint-space tracking (the tracking study) -----------------------------------------
        Entry(
            "pd",
            "robomodel.control.pd:PD",
            "PD",
            "Fixed-gain joint PD, tau = Kp (q_d - q) + Kd (dq_d - dq): no model, no gravity "
            "compensation; the reference every learning controller is compared with.",
            "feedback",
            tags=Tags(studies=tracking),
        ),
        Entry(
            "ct-true",
            "robomodel.bench.studies.tracking:TrueComputedTorque",
            "computed torque, true model",
            "Feedback linearisation through the hidden plant's rigid body plus its friction, "
            "tau = M(q) (ddq_d + Kp e + Kd de) + h(q, dq) + f(dq), 5 Hz critically damped "
            "error dynamics: an oracle, the upper bound.",
            "model-based",
            tags=Tags(dynamics="true", studies=tracking),
        ),
        Entry(
            "ct-learned",
            "robomodel.control.learned_computed_torque:LearnedComputedTorque",
            "computed torque through I-SSGPR",
            "Computed torque through an I-SSGPR inverse-dynamics model, tau = f(q, dq, ddq_d "
            "+ Kp e + Kd de), identified first under PD, then in rounds with itself in the "
            "loop (the same as ct-learned:issgpr).",
            "model-based",
            tags=Tags(dynamics="learned", learner=True, learns="batch", studies=tracking),
        ),
        Entry(
            "ct-learned:LEARNER",
            "robomodel.control.learned_computed_torque:LearnedComputedTorque",
            "computed torque through LEARNER",
            "ct-learned with the inverse-dynamics model of LEARNER (a static regressor with "
            "no cap on its training set, behind input and target standardisation).",
            "model-based",
            tags=Tags(dynamics="learned", learner=True, learns="batch", studies=tracking),
            learners={"sequence": False, "max_train": False},
        ),
        Entry(
            "evolution",
            "robomodel.control.evolution:NeuroEvolution",
            "neuro-evolution",
            "PD plus a tanh network of [q, dq, e_p, e_v] whose weights a (1+1) evolution "
            "strategy improves one trial per episode (w_best + d; after a failure, w_best - d).",
            "learning",
            defaults={"on_failure": "mirror"},
            seeded=True,
            tags=Tags(learns="episodic", studies=tracking),
            source=f"{study}, Algorithm 1 (with mirrored trials)",
            test_params={"hidden": (4, 3)},
        ),
        Entry(
            "evolution-half",
            "robomodel.control.evolution:NeuroEvolution",
            "neuro-evolution, half steps",
            "evolution with the study's rule after a failed trial: w_best + d / 2, then a fresh d.",
            "learning",
            defaults={"on_failure": "half"},
            seeded=True,
            tags=Tags(learns="episodic", studies=tracking),
            source=f"{study}, Algorithm 1",
            test_params={"hidden": (4, 3)},
        ),
        Entry(
            "qlearning",
            "robomodel.control.qlearning:QLearningGains",
            "Q-learning gains",
            "PD whose gains a Q-network moves at every decision (scaling Kp and Kd), trained "
            "by Q-learning on the study's reward of the tracking errors.",
            "learning",
            seeded=True,
            tags=Tags(learns="online", studies=tracking),
            source=f"{study}, Algorithm 2",
            test_params={"hidden": (8,), "batch_size": 4},
        ),
        Entry(
            "qlearning-torque",
            "robomodel.control.qlearning:QLearningGains",
            "Q-learning gains, torque cost",
            "qlearning with a torque cost in the reward: c times the mean over the joints of "
            "(tau / tau_s)^2.",
            "learning",
            # c = 0.5 against tau_s (the study sets a quarter of the torque limits, about
            # PD's RMS torque): a gain schedule that doubles the torque pays about as much as
            # it gains from halving the errors.
            defaults={"torque_cost": 0.5},
            seeded=True,
            tags=Tags(learns="online", studies=tracking),
            source=f"{study}, Algorithm 2",
            test_params={"hidden": (8,), "batch_size": 4},
        ),
        Entry(
            "actor-critic",
            "robomodel.control.actor_critic:ActorCritic",
            "actor-critic",
            "PD plus one RBF actor-critic per joint on (e_p, e_v): a feed-forward torque "
            "learned by TD(lambda) with eligibility traces, Gaussian exploration.",
            "learning",
            seeded=True,
            tags=Tags(learns="online", studies=tracking),
            source=f"{study}, Algorithm 3",
        ),
        Entry(
            "fel-trig",
            "robomodel.control.feedback_error:FeedbackErrorLearning",
            "feedback-error learning, trigonometric basis",
            "PD plus a feed-forward torque linear in the arm's trigonometric dynamics basis, "
            "w <- w + eta tau_fb phi / (eps + phi . phi) (the feedback torque as the error).",
            "learning",
            tags=Tags(learns="online", studies=tracking),
            source=study,
        ),
        Entry(
            "fel:LEARNER",
            "robomodel.control.feedback_error:FeedbackErrorRegression",
            "feedback-error learning",
            "PD plus an online LEARNER on [q_d, dq_d, ddq_d] as feed-forward, partial_fit on "
            "the targets f(x_d) + gain tau_fb.",
            "learning",
            tags=Tags(learner=True, learns="online", studies=tracking),
            learners=online_static,
            learner_param="learner",
            source=study,
        ),
        # -- resolved-motion-rate control (the rmrc study) ---------------------------------------
        Entry(
            "true",
            "robomodel.control.rmrc:RMRC",
            "RMRC, true models",
            "Resolved-motion-rate control: qdot* = J^+ (dx_d + Kp (x_d - x)), a PI velocity "
            "loop, tau = ID(q, dq, ddq*) clipped with anti-wind-up; the true Jacobian and "
            "inverse dynamics (the upper bound).",
            "operational-space (RMRC)",
            tags=Tags(dynamics="true", kinematics="true", studies=rmrc),
            source=survey,
        ),
        Entry(
            "constant-J",
            "robomodel.control.rmrc:RMRC",
            "RMRC, frozen Jacobian",
            "RMRC through the true Jacobian of the home posture, frozen, and the true inverse "
            "dynamics: the trivial baseline.",
            "operational-space (RMRC)",
            tags=Tags(dynamics="true", kinematics="frozen", studies=rmrc),
            source=survey,
        ),
        Entry(
            "learned-J",
            "robomodel.control.rmrc:RMRC",
            "RMRC, learned Jacobian",
            "RMRC through the Jacobian learned from motor babbling (--jacobian; Broyden's "
            "secant update within each trial) and the true inverse dynamics.",
            "operational-space (RMRC)",
            tags=Tags(
                dynamics="true", kinematics="learned", learner=True, learns="batch", studies=rmrc
            ),
            source=survey,
        ),
        Entry(
            "learned",
            "robomodel.control.rmrc:RMRC",
            "RMRC, learned models",
            "RMRC through the learned Jacobian and a learned inverse dynamics: one controller "
            "learned:MODEL per --dynamics model (MODEL+online also learns on practice reaches).",
            "operational-space (RMRC)",
            tags=Tags(
                dynamics="learned",
                kinematics="learned",
                learner=True,
                learns="batch",
                studies=rmrc,
            ),
            source=survey,
        ),
        Entry(
            "learned-fk",
            "robomodel.control.rmrc:RMRC",
            "RMRC, learned forward kinematics",
            "learned with the hand position from learned forward kinematics (LWPR) in the loop, "
            "and the first frozen --dynamics model (learned-fk:MODEL).",
            "operational-space (RMRC)",
            tags=Tags(
                dynamics="learned",
                kinematics="learned",
                learner=True,
                learns="batch",
                studies=rmrc,
            ),
            source=survey,
        ),
        # -- adaptation to a force field (the adaptation study) --------------------------------
        Entry(
            "fixed",
            "robomodel.control.rmrc:RMRC",
            "RMRC, fixed",
            "RMRC through the true Jacobian and the arm's rigid-body model (friction and force "
            "field unmodelled): its velocity loop rejects a field only as feedback.",
            "operational-space (RMRC)",
            tags=Tags(dynamics="nominal", kinematics="true", studies=adaptation),
            source="Shadmehr and Mussa-Ivaldi 1994 (motor adaptation to a force field)",
        ),
        Entry(
            "adaptive",
            "robomodel.control.rmrc:AdaptiveRMRC",
            "RMRC, adaptive",
            "fixed plus a residual torque r(q, dq) learned online (--learner, partial_fit at a "
            "fixed rate) on what the nominal model misses: adaptation and its after-effect.",
            "operational-space (RMRC)",
            tags=Tags(
                dynamics="nominal",
                kinematics="true",
                learner=True,
                learns="online",
                studies=adaptation,
            ),
            source="Shadmehr and Mussa-Ivaldi 1994 (motor adaptation to a force field)",
        ),
        # -- cutting (the cutting-control study) -------------------------------------------------
        Entry(
            "generic",
            "robomodel.control.stiffness:StiffnessCutter",
            "stiffness, one setting",
            "Fixed-trajectory stiffness control, F = K (x* - x) + D (dx* - dx) on a descending, "
            "sawing x*; one setting for every class, the fastest that cuts >= 90 % of each "
            "class's tuning items.",
            "force (cutting)",
            tags=Tags(studies=cutting),
            source=deepmpc,
        ),
        Entry(
            "cluster",
            "robomodel.control.stiffness:StiffnessCutter",
            "stiffness, per haptic category",
            "The stiffness controller with one setting per haptic category (k-means on the "
            "classes' material properties), tuned on the category's classes.",
            "force (cutting)",
            tags=Tags(studies=cutting),
            source=f"{deepmpc}; categories a stand-in for Gemici and Saxena's",
        ),
        Entry(
            "tuned",
            "robomodel.control.stiffness:StiffnessCutter",
            "stiffness, per class",
            "The stiffness controller with one setting per class, tuned on it alone: the best "
            "a fixed-trajectory stiffness controller does.",
            "force (cutting)",
            tags=Tags(studies=cutting),
            source=deepmpc,
        ),
        Entry(
            "saw-guarded",
            "robomodel.control.guard:CuttingGuard",
            "fixed sawing, guarded",
            "A fixed force pattern (square-wave sawing, a constant push) through the 1 kHz "
            "guard's sawing-range, descent-speed and board limits; no model.",
            "force (cutting)",
            tags=Tags(studies=cutting),
        ),
        Entry(
            "deepmpc",
            "robomodel.control.mpc:MPCOptimizer",
            "DeepMPC, guarded",
            "Model-predictive control by projected AdaGrad on the cutting cost through a "
            "learned DeepMPC model, with sawing starts, each force through the 1 kHz guard.",
            "MPC",
            tags=Tags(dynamics="learned", studies=cutting),
            source=f"{deepmpc}; the guard and sawing starts are not in the study",
        ),
        Entry(
            "deepmpc-unguarded",
            "robomodel.control.mpc:MPCOptimizer",
            "DeepMPC, the study's loop",
            "deepmpc without the guard or sawing starts: the study's control loop.",
            "MPC",
            tags=Tags(dynamics="learned", studies=cutting),
            source=deepmpc,
        ),
    )


_REGISTRY: dict[str, Entry] = {e.name: e for e in _entries()}
_TAGS = tuple(f.name for f in fields(Tags))


def _choices(study: str | None) -> str:
    return ", ".join(names(study=study) if study is not None else _REGISTRY)


def parse(name: str, study: str | None = None) -> tuple[Entry, str | None]:
    """The entry of controller ``name`` and the learner its suffix names (None for a name
    without one): ``parse("fel:lwpr")`` is the ``fel:LEARNER`` entry and ``"lwpr"``.

    ``study``: refuse a controller that study does not run. A ConfigError names an unknown
    controller with the choices, and an unknown learner with the learners the controller
    takes.
    """
    if not isinstance(name, str):
        raise ConfigError(f"a controller is named by a string, not {name!r}")
    entry, learner = _REGISTRY.get(name), None
    if entry is None:
        prefix, colon, learner = name.partition(":")
        entry = next(
            (e for e in _REGISTRY.values() if colon and learner and e.prefix == prefix), None
        )
    where = f" in the {study} study" if study is not None else ""
    if entry is None or (study is not None and study not in entry.tags.studies):
        raise ConfigError(f"unknown controller {name!r}{where}; choose from {_choices(study)}")
    if learner is not None and learner not in entry.learner_choices():
        raise ConfigError(
            f"{name}: unknown learner {learner!r} for {entry.name}; choose from "
            f"{', '.join(entry.learner_choices())} ({_learner_words(entry)})"
        )
    return entry, learner


def get(name: str) -> Entry:
    """The entry of controller ``name`` (``fel:lwpr`` or ``fel:LEARNER`` alike); ConfigError
    naming the controllers if there is none."""
    return parse(name)[0]


def names(study: str | None = None, **tags: Any) -> tuple[str, ...]:
    """The controllers whose tags match, in registry order (``NAME:LEARNER`` as written).

    ``study``: those the study runs. A tag given as True matches a set tag, False an unset
    one, anything else by equality: ``names(study="tracking", learns="online")``.
    """
    unknown = [t for t in tags if t not in _TAGS or t == "studies"]
    if unknown:
        raise ConfigError(
            f"unknown tag(s) {unknown}; tags are {', '.join(t for t in _TAGS if t != 'studies')}"
            " (and study=)"
        )

    def matches(entry: Entry) -> bool:
        if study is not None and study not in entry.tags.studies:
            return False
        for tag, wanted in tags.items():
            value = getattr(entry.tags, tag)
            if isinstance(wanted, bool):
                if (value not in (None, False)) != wanted:
                    return False
            elif value != wanted:
                return False
        return True

    return tuple(name for name, entry in _REGISTRY.items() if matches(entry))


def make(
    name: str,
    seed: int = 0,
    *,
    learner_params: Mapping[str, Any] | None = None,
    **params: Any,
) -> Any:
    """A fresh controller ``name``: its defaults, ``seed`` where it takes one, the learner of
    a ``NAME:LEARNER`` suffix (its registry defaults, then ``learner_params``), then
    ``params`` (which override all of them)."""
    entry, learner = parse(name)
    return entry.make(seed, learner_name=learner, learner_params=learner_params, **params)


def register(entry: Entry) -> Entry:
    """Add ``entry`` (a user's own controller); ConfigError if its name is taken."""
    if not isinstance(entry, Entry):
        raise ConfigError(f"register takes a controller-registry Entry, not {type(entry).__name__}")
    if entry.name in _REGISTRY:
        raise ConfigError(f"a controller named {entry.name!r} is already registered")
    if entry.prefix is not None and any(e.prefix == entry.prefix for e in _REGISTRY.values()):
        raise ConfigError(f"a controller {entry.prefix}:LEARNER is already registered")
    _REGISTRY[entry.name] = entry
    return entry


def unregister(name: str) -> None:
    """Remove controller ``name`` (ConfigError if there is none)."""
    if name not in _REGISTRY:  # the entry's own name: fel:LEARNER, not fel:lwpr
        raise ConfigError(f"unknown controller {name!r}; choose from {_choices(None)}")
    del _REGISTRY[name]


@contextmanager
def registered(entry: Entry) -> Iterator[Entry]:
    """``entry`` registered for the duration of a ``with`` block (tests, notebooks)."""
    register(entry)
    try:
        yield entry
    finally:
        _REGISTRY.pop(entry.name, None)


def help_text(study: str) -> str:
    """The ``--controllers`` choices of ``study`` for ``--help``: each name with its title,
    and the learners of every ``NAME:LEARNER``."""
    items, learners = [], []
    for name in names(study=study):
        entry = _REGISTRY[name]
        items.append(f"{name} ({entry.title})")
        if entry.learners:
            learners.append(f"LEARNER of {name}: {', '.join(entry.learner_choices())}")
    return "; ".join([", ".join(items), *learners])


def _value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_value(v) for v in value) + ")"
    return repr(value) if isinstance(value, str) else str(value)


def _learner_words(entry: Entry) -> str:
    """``LEARNER (learner tags): online, not sequence``."""
    words = [
        k if v is True else f"not {k}" if v is False else f"{k}={v}"
        for k, v in entry.learners.items()
    ]
    return f"LEARNER (learner tags): {', '.join(words)}"


def markdown_table() -> str:
    """The Markdown table of every controller: name, title and summary, family, class, tags,
    defaults, studies, source (docs/controllers.md is this table; ``python -m
    robomodel.control.registry`` prints it)."""
    rows = [
        "| name | controller | family | class | tags | defaults | studies | source |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for entry in _REGISTRY.values():
        tags = [*entry.tags.names(), *(["seeded"] if entry.seeded else [])]
        if entry.learners:
            tags.append(_learner_words(entry))
        defaults = ", ".join(f"{k}={_value(v)}" for k, v in entry.defaults.items())
        rows.append(
            f"| `{entry.name}` | {entry.title}: {entry.summary} | {entry.family} | "
            f"`{entry.cls}` | {', '.join(tags) or '-'} | {defaults or '-'} | "
            f"{', '.join(entry.tags.studies) or '-'} | {entry.source or '-'} |"
        )
    return "\n".join(rows) + "\n"


_BEGIN = "<!-- controllers table: generated by python -m robomodel.control.registry --update -->"
_END = GENERATED_END


def _update(path: str) -> None:
    """Replace the generated table of the Markdown file ``path`` (between its markers)."""
    replace_generated(path, _BEGIN, markdown_table())


if __name__ == "__main__":
    import sys

    table_command(sys.argv[1:], _update, markdown_table)
