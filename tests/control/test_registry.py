"""The controller registry: one contract test over every registered controller, and the recipe.

Every controller of :mod:`robomodel.control.registry` is built the way its study builds it
(the study's settings, then the entry's ``test_params``) on a short episode of the study's
environment, reset, and stepped: its command must be finite and of the right shape. The
entries' facts (defaults, seeds, learners, how they learn) are checked against the classes,
unknown names are named errors, the docs table is current, and a controller registered as
the recipe says runs in its study.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

from robomodel.control import registry
from robomodel.control.registry import FAMILIES, Entry, Tags
from robomodel.errors import ConfigError

NAMES = registry.names()
# A cheap learner for each NAME:LEARNER controller of the contract test.
CHEAP_LEARNER = {"fel:LEARNER": "rls", "ct-learned:LEARNER": "ridge"}


def _concrete(name: str) -> str:
    """``name`` as a study is given it: ``fel:rls`` for ``fel:LEARNER``."""
    entry = registry.get(name)
    return name if entry.prefix is None else f"{entry.prefix}:{CHEAP_LEARNER[name]}"


# ------------------------------------------------------------------ the studies' environments
@pytest.fixture(scope="module")
def rmrc_setup():
    """A short RMRC run on planar-3r: its settings, environment and learned models (rbd)."""
    from robomodel.bench.studies import rmrc
    from robomodel.bench.studies.rmrc import cells

    settings = rmrc.RMRCSettings(
        arm="planar-3r",
        controllers=rmrc.CONTROLLERS,
        jacobian="lwpr",
        dynamics=("rbd",),
        trajectories=2,
        trajectory_duration=2.0,
        duration=0.1,
        movement_time=0.05,
    )
    setup = cells._Setup.build(settings)
    return settings, setup, cells._Models(setup.env.robot, settings)


@pytest.fixture(scope="module")
def deepmpc_model():
    """A small DeepMPC fitted on a few stiffness cuts of two classes."""
    import torch

    from robomodel.collect.cutting import collect_cuts
    from robomodel.learners.neural.deepmpc import DeepMPC

    torch.set_num_threads(1)
    data = collect_cuts(4, seed=1, classes=("tofu", "potato"), tuned_classes=(), max_seconds=4.0)
    small = {"n_output_hidden": 16, "n_latent": 8, "n_latent_hidden": 8}
    iters = {"pretrain_iter": 5, "one_block_iter": 5, "recurrent_iter": 5}
    return DeepMPC(random_state=0, **small, **iters).fit(data.X, data.U)


def _finite(command, shape) -> None:
    command = np.asarray(command, dtype=float)
    assert command.shape == shape and np.all(np.isfinite(command)), command


def _check_tracking(name: str) -> None:
    from robomodel.bench.studies import tracking
    from robomodel.envs.tracking import TrackingEnv

    env = TrackingEnv("planar-2r", duration=0.05, trajectory_seed=0)
    entry = registry.get(name)
    controller = tracking.make_controller(_concrete(name), env, "planar-2r", 0, **entry.test_params)
    env.reset(seed=0, options={"family": "train", "index": 0})
    controller.reset()
    _finite(controller(env.time, env.state(), env.reference()), (env.n_joints,))
    # ... and a whole (short) episode, learning as the study lets it, then frozen
    for learn in (True, False):
        log = tracking.run_episode(env, controller, learn=learn, seed=0)
        assert np.all(np.isfinite(log.episode.applied)) and np.all(np.isfinite(log.episode.q))


def _check_reaching(controller, env, reference, goal, learn: bool) -> None:
    from robomodel.bench.studies.rmrc import run_trial

    obs, _ = env.reset(seed=0, options={"goal": goal})
    controller.reset()
    n = env.robot.n_joints
    _finite(controller(0.0, obs[: 2 * n], reference(0.0)), (n,))
    log = run_trial(env, controller, reference, goal=goal, learn=learn, seed=0)
    assert np.all(np.isfinite(log["hand"])) and np.all(np.isfinite(log["q"]))


def _check_rmrc(name: str, setup) -> None:
    from robomodel.bench.studies.rmrc import cells

    settings, reaching, models = setup
    # The study names a learned controller by its dynamics model: learned:rbd.
    built = [c for c in settings.controller_names() if c.partition(":")[0] == name]
    assert built, f"{name} builds none of {settings.controller_names()}"
    env, (goal, _) = reaching.env, reaching.goals["near"][0]
    controller = cells._controller(built[0], env, models, broyden=True)
    _check_reaching(controller, env, settings.reference_for(env.centre, goal), goal, False)


def _check_adaptation(name: str) -> None:
    from robomodel.bench.studies import adaptation
    from robomodel.bench.studies.adaptation import cells
    from robomodel.control.rmrc import MinimumJerkReference

    s = adaptation.AdaptationSettings(
        learner="rls", baseline=1, field=1, after=1, duration=0.2, movement_time=0.2
    )
    env = cells._environment(s)
    controller = cells._controller(name, env, s)
    goal = cells._goals(env, s)[0]
    reference = MinimumJerkReference(env.centre, goal, s.movement_time)
    learns = registry.get(name).tags.learns == "online"
    _check_reaching(controller, env, reference, goal, learns)
    if learns:
        assert controller.n_updates > 0


def _check_cutting(name: str, request) -> None:
    """A 1 kHz step of the cutting controllers on the cutting simulator: the stiffness
    cutter's force (B, 2), the guard's (2,), the optimiser's plan (horizon, 2)."""
    from robomodel.bench.studies import cutting_control as cc
    from robomodel.collect.cutting import SAW_RANGE
    from robomodel.control.guard import CuttingGuard
    from robomodel.control.mpc import CuttingCost, MPCOptimizer
    from robomodel.control.stiffness import StiffnessCutter, StiffnessParams
    from robomodel.envs.cutting import CONSTANTS, CuttingPhysics, sample_items

    items = sample_items(["potato"], np.random.default_rng(0))
    physics = CuttingPhysics(items, np.array([[0.0, 0.01]]))
    entry = registry.get(name)
    cls = entry.load()
    if issubclass(cls, StiffnessCutter):
        cutter = registry.make(
            name,
            params=StiffnessParams(0.015, 0.12, 800.0, 800.0),
            start=physics.pos.copy(),
            floor=-items["thickness"] - 0.05,
            saw_range=SAW_RANGE,
            mass=CONSTANTS["mass"],
            **entry.test_params,
        )
        for _ in range(20):
            force, ended = cutter.step(physics.pos, physics.vel)
            _finite(force, (1, 2))
            physics.step(force)
        assert ended.shape == (1,) and not cutter.fault.any()
    elif issubclass(cls, CuttingGuard):
        guard = registry.make(
            name,
            settings=cc.SAW_GUARD,
            saw_center=0.0,
            board_height=-float(items["thickness"][0]),
            dt=1.0 / CONSTANTS["sim_rate"],
            force_limit=CONSTANTS["force_limit"],
            mass=CONSTANTS["mass"],
            **entry.test_params,
        )
        guard.reset(*physics.pos[0])
        for k in range(20):
            push = (25.0 if k % 16 < 8 else -25.0, -20.0)
            force = guard(*push, *physics.pos[0])
            _finite(force, (2,))
            physics.step(np.array([force]))
        assert not guard.fault
    else:
        assert issubclass(cls, MPCOptimizer), f"no cutting check for {cls.__name__}"
        model = request.getfixturevalue("deepmpc_model")
        settings = cc.CuttingControlStudy(cc.CuttingControlSpec())._mpc_settings(name)
        opt = registry.make(
            name,
            model=model,
            cost=CuttingCost(**{"saw_center": 0.0, **settings["cost"]}),
            horizon=20,
            **entry.test_params,
        )
        rng = np.random.default_rng(0)
        past_x = np.column_stack([np.zeros(70), np.linspace(0.01, 0.0, 70)])
        past_x += 1e-4 * rng.standard_normal((70, 2))
        opt.new_context(past_x, np.zeros((70, 2)), elapsed=0)
        opt.step(2)
        _finite(opt.U, (20, 2))


@pytest.mark.parametrize("name", NAMES)
def test_every_controller_builds_resets_and_gives_a_finite_command_on_its_study(name, request):
    study = registry.get(name).tags.studies[0]
    if study == "tracking":
        _check_tracking(name)
    elif study == "rmrc":
        _check_rmrc(name, request.getfixturevalue("rmrc_setup"))
    elif study == "adaptation":
        _check_adaptation(name)
    else:
        assert study == "cutting-control", f"{name}: no contract check for the {study} study"
        _check_cutting(name, request)


# ------------------------------------------------------------------------------ the facts
@pytest.mark.parametrize("name", NAMES)
def test_defaults_seeds_learners_and_tags_are_true_of_the_class(name):
    entry = registry.get(name)
    cls = entry.load()
    params = inspect.signature(cls).parameters
    for group in (entry.defaults, entry.test_params):
        assert set(group) <= set(params), f"{name}: {set(group) - set(params)} not parameters"
    assert entry.seeded == ("seed" in params)
    assert entry.learner_param is None or entry.learner_param in params
    assert entry.family in FAMILIES and entry.title and entry.summary.endswith(".")
    assert entry.tags.studies, f"{name} names no study"
    if entry.tags.learns == "episodic":
        assert callable(getattr(cls, "update", None))
    if entry.tags.learns == "online":
        assert callable(getattr(cls, "observe", None))
    if entry.prefix is not None:
        assert entry.tags.learner and entry.learner_choices()


def test_each_study_reads_its_controllers_from_the_registry():
    from robomodel.bench.studies import adaptation, cutting_control, rmrc, tracking

    assert tracking.CONTROLLERS == registry.names(study="tracking")
    assert tracking.EVOLUTION == ("evolution", "evolution-half")
    assert rmrc.CONTROLLERS == ("true", "constant-J", "learned-J", "learned", "learned-fk")
    assert adaptation.CONTROLLERS == ("fixed", "adaptive")
    assert cutting_control.CONTROLLERS == registry.names(study="cutting-control")
    assert cutting_control.CuttingControlSpec(model="m.npz").controllers == list(
        cutting_control.CONTROLLERS
    )
    assert set(tracking.fel_learners()) == set(registry.get("fel:LEARNER").learner_choices())
    assert tracking.TORQUE_COST == registry.get("qlearning-torque").defaults["torque_cost"]


def test_a_learner_suffix_is_resolved_through_the_learner_registry():
    from robomodel.learners import registry as learners

    assert registry.get("fel:LEARNER").learner_choices() == learners.names(
        online=True, sequence=False
    )
    assert "gp" not in registry.get("ct-learned:LEARNER").learner_choices()  # capped: max_train
    entry, learner = registry.parse("fel:issgpr")
    assert entry.name == "fel:LEARNER" and learner == "issgpr"
    assert registry.parse("fel:LEARNER") == (entry, None)
    fel = registry.make(
        "fel:issgpr", 5, learner_params={"n_frequencies": 20}, kp=1.0, kd=0.1, n_joints=2
    )
    assert fel.learner.get_params()["n_frequencies"] == 20
    assert fel.learner.get_params()["random_state"] == 5  # the controller's seed
    default = learners.get("issgpr").defaults["length_scale"]
    assert fel.learner.get_params()["length_scale"] == default  # the registry's, kept


def test_ct_learned_is_ct_learned_with_issgpr():
    from robomodel.bench.studies import tracking
    from robomodel.envs.tracking import TrackingEnv

    env = TrackingEnv("planar-2r", duration=0.05, trajectory_seed=0)
    plain = tracking.make_controller("ct-learned", env, "planar-2r", 1)
    named = tracking.make_controller("ct-learned:issgpr", env, "planar-2r", 1)
    ridge = tracking.make_controller("ct-learned:ridge", env, "planar-2r", 1)
    q = np.array([[0.1, -0.2], [0.3, 0.4]])
    dq, ddq = np.ones_like(q), np.full_like(q, 2.0)
    tau = plain.model.predict_arrays(q, dq, ddq)
    np.testing.assert_array_equal(named.model.predict_arrays(q, dq, ddq), tau)
    assert not np.allclose(ridge.model.predict_arrays(q, dq, ddq), tau)


# ------------------------------------------------------------------------ the registry
def test_unknown_names_learners_and_tags_are_config_errors_that_list_the_choices():
    with pytest.raises(ConfigError, match="unknown controller 'magic'; choose from pd, ct-true"):
        registry.get("magic")
    with pytest.raises(ConfigError, match=r"fel:ridge: unknown learner 'ridge'.*choose from rls"):
        registry.parse("fel:ridge")
    with pytest.raises(ConfigError, match="unknown learner 'gp'"):
        registry.make("ct-learned:gp")
    with pytest.raises(ConfigError, match="unknown controller 'true' in the tracking study"):
        registry.parse("true", study="tracking")
    with pytest.raises(ConfigError, match="unknown controller 'pd:rls'"):
        registry.parse("pd:rls")
    with pytest.raises(ConfigError, match="unknown controller 'fel:'"):
        registry.parse("fel:")
    with pytest.raises(ConfigError, match="unknown tag"):
        registry.names(fast=True)
    with pytest.raises(ConfigError, match="already registered"):
        registry.register(registry.get("pd"))
    with pytest.raises(ConfigError, match="unknown controller 'fel:rls'"):
        registry.unregister("fel:rls")  # an entry is removed by its own name
    assert set(registry.names(study="tracking", learns="episodic")) == {
        "evolution",
        "evolution-half",
    }
    assert "pd" in registry.names(learns=False) and "pd" not in registry.names(learns=True)
    assert registry.names(kinematics="frozen") == ("constant-J",)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cls": "robomodel.control.pd.PD"}, "module:Class"),
        ({"family": "magic"}, "family must be one of"),
        ({"name": "mine:NAME"}, "ends in ':LEARNER'"),
        ({"name": "mine:lwpr"}, "only comes before 'LEARNER'"),
        ({"name": "mine:LEARNER"}, "says which learners it takes"),
        ({"learner_param": "learner"}, "learner_param needs a :LEARNER name"),
    ],
)
def test_a_malformed_entry_is_refused(kwargs, message):
    base = {
        "name": "mine",
        "cls": "robomodel.control.pd:PD",
        "title": "mine",
        "summary": "Mine.",
        "family": "feedback",
    }
    with pytest.raises(ConfigError, match=message):
        Entry(**{**base, **kwargs})
    with pytest.raises(ConfigError, match=r"Tags\.learns must be one of batch, episodic, online"):
        Tags(learns="sometimes")
    with pytest.raises(ConfigError, match=r"Tags\.dynamics must be one of true, nominal"):
        Tags(dynamics="guessed")
    with pytest.raises(ConfigError, match=r"cannot load robomodel\.control\.pd:Nope"):
        Entry(**{**base, "cls": "robomodel.control.pd:Nope"}).load()


def test_an_entry_cannot_be_changed_through_its_mappings():
    with pytest.raises(TypeError):
        registry.get("evolution-half").defaults["on_failure"] = "mirror"  # type: ignore[index]


def test_the_docs_table_is_current():
    docs = Path(__file__).parents[2] / "docs" / "controllers.md"
    assert registry.markdown_table() in docs.read_text(), (
        "docs/controllers.md is stale: run `python -m robomodel.control.registry --update "
        "docs/controllers.md`"
    )


def test_the_help_lists_each_studys_controllers_and_learners():
    text = registry.help_text("tracking")
    assert text.startswith("pd (PD), ct-true (computed torque, true model)")
    assert "LEARNER of fel:LEARNER: rls, " in text and "RMRC" not in text
    assert registry.help_text("rmrc").startswith("true (RMRC, true models), constant-J")


# ------------------------------------------------------------------ the new-controller recipe
class Damper:
    """A controller as the recipe writes one: joint damping, tau = -c dq."""

    def __init__(self, damping: float = 1.0) -> None:
        self.damping = damping

    def reset(self) -> None:
        """No state."""

    def __call__(self, t, state, reference):
        n = len(state) // 2
        return -self.damping * np.asarray(state[n:], dtype=float)


@pytest.fixture
def recipe_controller():
    entry = Entry(
        "damper",
        f"{__name__}:Damper",
        "damper",
        "Joint damping, tau = -c dq (the recipe's example).",
        "feedback",
        defaults={"damping": 2.0},
        tags=Tags(studies=("tracking",)),
    )
    with registry.registered(entry):
        yield entry
    assert "damper" not in registry.names()


def test_a_registered_controller_is_in_names_the_help_and_its_study(recipe_controller, tmp_path):
    from robomodel.bench.engine import run
    from robomodel.bench.studies.tracking import TrackingSpec, TrackingStudy

    assert "damper" in registry.names() and "damper" in registry.names(study="tracking")
    assert "damper" not in registry.names(study="rmrc")
    assert "damper (damper)" in registry.help_text("tracking")
    assert registry.make("damper").damping == 2.0
    assert "| `damper` |" in registry.markdown_table()
    spec = TrackingSpec("planar-2r", ("pd", "damper"), {"damper": 1}, duration=0.05)
    summary = run(TrackingStudy(spec), tmp_path, show_progress=False)
    assert not summary.failed and summary.ran == ["pd", "damper"]
    assert any(r["controller"] == "damper" for r in summary.records)
