"""The trajectory-tracking study: learning controllers against PD on 2R/3R arms.

Controllers (``--controllers``; the entries of :mod:`robomodel.control.registry` that name the
study, built by :func:`make_controller` with the study's :data:`SETTINGS`):

- ``pd``: fixed-gain PD, the reference (no model, no gravity compensation);
- ``ct-true``: computed torque with the hidden plant's rigid body and friction (an
  oracle upper bound);
- ``ct-learned``: computed torque through an ISSGPR inverse-dynamics model identified on
  train-family trajectories 100-104 (never tracked in the study): first under PD, then
  ``CT_ROUNDS`` times under computed torque through the model so far, refitted on all
  the episodes each time; ddq by a Savitzky-Golay filter; ``ct-learned:LEARNER`` the same
  with another static regressor of the learner registry;
- ``evolution``: :class:`~robomodel.control.evolution.NeuroEvolution` (Algorithm 1 with
  mirrored trials); ``evolution-half`` the same with the study's rule for failed trials;
- ``qlearning``: :class:`~robomodel.control.qlearning.QLearningGains` (Algorithm 2), the
  study's reward; ``qlearning-torque`` the same with a torque cost in the reward
  (``TORQUE_COST``);
- ``actor-critic``: :class:`~robomodel.control.actor_critic.ActorCritic` (Algorithm 3);
- ``fel-trig``: :class:`~robomodel.control.feedback_error.FeedbackErrorLearning` on
  the arm's trigonometric basis;
- ``fel:LEARNER``: :class:`~robomodel.control.feedback_error.FeedbackErrorRegression`
  with a robomodel learner (``issgpr``, ``lwpr``, ``rls``, ...).

Protocol. Episode e of a learning controller tracks train-family trajectory
e mod 5 (evolution always trajectory 0: Algorithm 1 compares episodes, so they
must be the same task) and learns; PD tracks the same trajectories, so every
learning-curve point is a ratio to PD on the same task. After training, learning is
frozen and each controller tracks unseen-family trajectories 0-2. Per-step compute
time (controller call and its online update, not the simulation) is measured on
every step.

On the benchmark engine (:class:`TrackingStudy`) a cell is one controller: its training
episodes depend on each other, so they stay in the cell; controllers do not, so a rerun
takes the finished ones from the results folder and ``--engine ray`` runs them apart.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robomodel import robots
from robomodel.bench.engine import CellOutput, Engine, RunSummary, run
from robomodel.bench.specs import settings_from_dict
from robomodel.control import PD, ComputedTorque
from robomodel.control import registry as controller_registry
from robomodel.control.evolution import NeuroEvolution
from robomodel.control.learned_computed_torque import LearnedComputedTorque
from robomodel.control.qlearning import QLearningGains
from robomodel.envs.tracking import Episode, TrackingEnv, centre, desired_trajectory
from robomodel.errors import ConfigError

__all__ = [
    "CONTROLLERS",
    "GAINS",
    "TrackingSpec",
    "TrackingStudy",
    "gains",
    "parse_episodes",
    "run_episode",
    "run_tracking",
]

# The study's controllers: those of the controller registry that name it.
CONTROLLERS = controller_registry.names(study="tracking")
# The controllers that learn from episode to episode (Algorithm 1 compares episodes, so they
# track the same trajectory every episode): evolution, evolution-half.
EVOLUTION = controller_registry.names(study="tracking", learns="episodic")
# PD gains per arm (Kp N m/rad, Kd N m s/rad): about 1.5-2 Hz of bandwidth on each joint's
# own inertia, stiff enough to be stable under the torque limits, loose enough to leave a
# clear tracking error for the learners to remove.
GAINS = {
    "planar-2r": ((60.0, 30.0), (6.0, 3.0)),
    "planar-3r": ((100.0, 60.0, 25.0), (10.0, 6.0, 2.5)),
    "anthropomorphic-3r": ((60.0, 100.0, 50.0), (6.0, 10.0, 5.0)),
}
# PD gains of any other robot (see gains): bandwidth (Hz) and damping ratio, about those of
# GAINS (1.5-3.9 Hz and 0.5-1.2 on the tuned arms), and the floor on a joint's inertia as a
# fraction of the largest (a wrist's links weigh little next to its motor's reflected
# inertia, which a URDF leaves out).
BANDWIDTH_HZ = 2.0
DAMPING_RATIO = 0.7
INERTIA_FLOOR = 0.05


def gains(robot: robots.Robot) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """PD gains (Kp N m/rad, Kd N m s/rad) per joint of ``robot`` (a Robot).

    :data:`GAINS` for the study's arms; for any other robot, from the joint-space inertia
    at the trajectories' centre c (:func:`~robomodel.envs.tracking.centre`)::

        m_j = max(M_jj(c), INERTIA_FLOOR max_k M_kk(c)),
        Kp_j = (2 pi f)^2 m_j,   Kd_j = 2 zeta (2 pi f) m_j

    with f = BANDWIDTH_HZ and zeta = DAMPING_RATIO: each joint alone on its own inertia is
    a second-order system of that bandwidth and damping.
    """
    if robot.name in GAINS:
        return GAINS[robot.name]
    inertia = np.diag(robot.mass_matrix(np.asarray(centre(robot))))
    inertia = np.maximum(inertia, INERTIA_FLOOR * inertia.max())
    w = 2 * np.pi * BANDWIDTH_HZ
    kp = tuple(float(v) for v in w**2 * inertia)
    kd = tuple(float(v) for v in 2 * DAMPING_RATIO * w * inertia)
    return kp, kd


DEFAULT_EPISODES = {
    "evolution": 70,
    "evolution-half": 70,
    "qlearning": 30,
    "qlearning-torque": 30,
    "actor-critic": 100,
    "fel": 10,
}
# The torque-cost variant of Q-learning's reward: c ||tau / tau_ref||^2 / n with tau_ref a
# quarter of the torque limits (about PD's RMS torque on these arms), c the registry's
# qlearning-torque default (0.5).
TORQUE_COST = controller_registry.get("qlearning-torque").defaults["torque_cost"]
N_TRAIN = 5
N_UNSEEN = 3
IDENTIFICATION = range(100, 105)
# Identification rounds of ct-learned with computed torque in the loop (after PD's round):
# on train trajectories 0-2 of seeds 1 and 2, one round left planar-2r unstable on one of
# them (3.2x PD) and two or three brought every arm to 0.16-0.31x (three: 0.16, 0.30, 0.24
# of PD on planar-2r, planar-3r, anthropomorphic-3r at seed 2); PD's round alone gave
# 0.2-75x (seed 1).
CT_ROUNDS = 3
# Online learners in the FEL loop see raw [q_d, dq_d, ddq_d] and are told to move their
# prediction by the feedback torque (targets f(x_d) + tau_fb). A learner that fits its
# targets at once turns this into an integrator along the path, and with little
# regularisation it extrapolates the integrator's trend ahead of the data: ISSGPR at
# noise_std 0.5 went unstable (57x PD in the first episode, even with the feedback torque
# scaled by 0.1). A noise_std equal to the signal_std makes every sample move the posterior
# mean by a fraction of its target (a slower, averaging update), and length scales of 10
# (rad, rad/s, rad/s^2) a smooth model along the path. Chosen on train-family episodes of
# anthropomorphic-3r (10 episodes: 0.47 of PD at episode 2, 0.39 at 10), never on unseen ones;
# with the full feedback torque it was still unstable on planar-3r (8.5-25x PD), so the
# targets carry 0.3 of it: on the train episodes of all three arms that halves PD's error
# by episode 2-4 (planar-2r 0.26, planar-3r 0.36, anthropomorphic-3r 0.41 at episode 10).
# LWPR went unstable in this loop (up to 190x PD) at its reference settings, for two reasons.
# (1) Its "auto" input normalisation took the spread of the first 20 ms batch, so its fields
# were tiny: thousands of them per output after a few episodes (23 ms a control step).
# Scaling the inputs by the spread of the desired motion over the five train trajectories
# keeps 1 (planar-2r) to about 170 fields. (2) A new projection's slope is SSYres / SSs2
# with SSs2 starting at 1e-10, so the first samples along a path (which spread little
# across the field) gave slopes that extrapolated wildly; init_S2 = 100 is a ridge prior on
# each slope that the data must outweigh (SSs2 sums w s^2, s in the normalised units).
# With the feedback torque at 0.3 in the targets, as for ISSGPR, it is stable on the three
# arms. Chosen on seed 1's train and unseen trajectories (init_D 0.01-2, init_S2 1-1000,
# gain 0.02-1), never on seed 0's, which the bench reports.
# These settings override the registry's defaults; any other online learner (fel:NAME, NAME
# from registry.names(online=True, sequence=False)) runs at its registry defaults and gain 1.
FEL_LEARNERS: dict[str, dict[str, Any]] = {
    "issgpr": {"n_frequencies": 100, "signal_std": 5.0, "noise_std": 5.0, "length_scale": 10.0},
    "lwpr": {"init_D": 0.02, "init_S2": 100.0},
}
FEL_GAIN = {"issgpr": 0.3, "lwpr": 0.3}
# Learners whose input scales are set to the desired motion's spread on the train family.
FEL_SCALED = ("lwpr",)


def fel_learners() -> tuple[str, ...]:
    """The learners of ``fel:NAME``: registered online static regressors."""
    return controller_registry.get("fel:LEARNER").learner_choices()


def parse_episodes(value: str, controllers: Sequence[str]) -> dict[str, int]:
    """``"70"`` (every learning controller) or ``"evolution=70,fel=10"``; defaults for the rest."""
    out: dict[str, int] = {}
    for name in controllers:
        key = "fel" if name.startswith("fel") else name
        out[name] = DEFAULT_EPISODES.get(key, 1)
    value = value.strip()
    if not value:
        return out
    learning = [name for name in controllers if _learns(name)]  # before ValueError is caught
    try:
        if "=" not in value:
            n = int(value)
            return {k: (n if k in learning else 1) for k in out}
        for item in value.split(","):
            name, n = item.split("=")
            name = name.strip()
            hits = [k for k in out if k == name or (name == "fel" and k.startswith("fel"))]
            if not hits:
                raise ConfigError(f"--episodes names {name!r}, which is not among the controllers")
            for k in hits:
                out[k] = int(n)
    except ValueError as err:
        raise ConfigError(f"--episodes must be N or name=N,..., got {value!r}") from err
    if any(v < 1 for v in out.values()):
        raise ConfigError("every controller needs at least one episode")
    return out


def _learns(name: str) -> bool:
    """Whether controller ``name`` learns while it tracks (from episode to episode or online),
    so that it has training episodes; the others track each trajectory once."""
    learns = controller_registry.parse(name, study="tracking")[0].tags.learns
    return learns in ("episodic", "online")


def _check(arm: str, controllers: Sequence[str]) -> None:
    if not controllers:
        raise ConfigError("no controller given")
    for name in controllers:
        controller_registry.parse(name, study="tracking")  # a ConfigError names the choices


@dataclass
class Log:
    """One episode with its per-step compute time and feedback / feed-forward split."""

    episode: Episode
    step_seconds: np.ndarray
    feedback: np.ndarray
    feedforward: np.ndarray


def run_episode(
    env: TrackingEnv,
    controller: Any,
    *,
    family: str = "train",
    index: int = 0,
    learn: bool = True,
    seed: int = 0,
) -> Log:
    """Track one trajectory; online learners ``observe`` every step, then ``update``."""
    env.reset(seed=seed, options={"family": family, "index": index})
    if hasattr(controller, "learning"):
        controller.learning = learn
    controller.reset()
    observe = getattr(controller, "observe", None)
    steps = len(env.trajectory.t) - 1
    n = env.n_joints
    seconds = np.empty(steps)
    fb, ff = np.zeros((steps, n)), np.zeros((steps, n))
    clock = time.perf_counter
    for k in range(steps):
        start = clock()
        tau = controller(env.time, env.state(), env.reference())
        spent = clock() - start
        env.step(tau)
        if observe is not None:
            start = clock()
            observe(env.time, env.state(), env.reference())
            spent += clock() - start
        seconds[k] = spent
        if hasattr(controller, "feedback"):
            fb[k], ff[k] = controller.feedback, controller.feedforward
        else:
            fb[k] = tau
    episode = env.episode()
    if learn and hasattr(controller, "update"):
        controller.update(episode)
    return Log(episode, seconds, fb, ff)


class TrueComputedTorque(ComputedTorque):
    """Computed torque on the hidden plant, friction included: the oracle bound (``ct-true``)."""

    def __init__(self, env: TrackingEnv, bandwidth_hz: float = 5.0) -> None:
        robot, plant = env.true_model()
        super().__init__(robot, bandwidth_hz)
        self._plant = plant

    def __call__(self, t, state, reference):
        n = self.robot.n_joints
        return super().__call__(t, state, reference) + self._plant.friction(state[n:])


def _learned_ct(
    env: TrackingEnv, arm: str, seed: int, rounds: int = CT_ROUNDS
) -> LearnedComputedTorque:
    """``ct-learned``: computed torque through ISSGPR identified by :func:`identified_model`."""
    return controller_registry.make(
        "ct-learned", model=identified_model(env, seed, rounds), n_joints=env.n_joints
    )


def identified_model(
    env: TrackingEnv, seed: int, rounds: int = CT_ROUNDS, learner: str = "issgpr"
) -> Any:
    """The inverse-dynamics model of ``ct-learned`` (``learner``: of ``ct-learned:LEARNER``),
    identified with the controller in the loop.

    Round 0: PD tracks the identification trajectories (train family, indices 100-104,
    never tracked in the study) and the learner (the regression study's: registry defaults
    behind input and target standardisation) is fitted on what it recorded. Each of the
    ``rounds`` that follow (default ``CT_ROUNDS``): computed torque through the current
    model tracks the same trajectories, its episodes join the data and the model is
    refitted on all of it. PD alone does not visit the states and accelerations computed
    torque commands (the 5 Hz error dynamics ask for ddq_d + Kp e_p + Kd e_v, tens to
    hundreds of rad/s^2 at the start error); a GP fitted on PD's episodes falls back to its
    prior mean there, so the feedback vanishes where it is needed.
    """
    from robomodel.bench.studies.regression import make_learner
    from robomodel.data import Trajectory
    from robomodel.models import InverseDynamics

    kp, kd = gains(env.robot)

    def record(controller: Any, index: int) -> Trajectory:
        ep = run_episode(env, controller, family="train", index=index, seed=seed).episode
        return Trajectory(
            t=ep.t,
            q=ep.q,
            dq=ep.dq,
            tau=ep.applied,
            joint_names=env.robot.joint_names,
            rate_hz=1.0 / env.dt,
            robot=env.robot.name,
        )

    trajs = [record(PD(kp, kd), index) for index in IDENTIFICATION]
    model = InverseDynamics(make_learner(learner, seed)).fit(trajs)
    for _ in range(rounds):
        controller = LearnedComputedTorque(model, env.n_joints)
        trajs += [record(controller, index) for index in IDENTIFICATION]
        model = InverseDynamics(make_learner(learner, seed)).fit(trajs)
    return model


def _train_family_spread(env: TrackingEnv) -> np.ndarray:
    """Std of [q_d, dq_d, ddq_d] over the train trajectories the learners train on."""
    rows = [
        desired_trajectory(
            env.robot, "train", i, duration=env.duration, dt=env.dt, seed=env.trajectory_seed
        )
        for i in range(N_TRAIN)
    ]
    return np.vstack([np.hstack([d.q, d.dq, d.ddq]) for d in rows]).std(axis=0)


def _pd(env: TrackingEnv, arm: str) -> dict[str, Any]:
    kp, kd = gains(env.robot)
    return {"kp": kp, "kd": kd}


def _beside_pd(env: TrackingEnv, arm: str) -> dict[str, Any]:
    return {**_pd(env, arm), "n_joints": env.n_joints}


def _evolution(env: TrackingEnv, arm: str) -> dict[str, Any]:
    hidden = (8, 6) if env.n_joints == 2 else (8, 5)
    return {**_beside_pd(env, arm), "hidden": hidden, "torque_scale": _quarter(env)}


def _quarter(env: TrackingEnv) -> np.ndarray:
    """A quarter of the torque limits: the torque scale of the learning controllers."""
    return env.robot.limits.effort / 4


# The study's settings of its controllers over the registry's defaults, from what only the
# study knows (the arm's PD gains, its joints and torque limits); ct-learned's model and
# fel:LEARNER's learner settings are made by make_controller. A controller not named here
# runs at its registry defaults.
SETTINGS: dict[str, Callable[[TrackingEnv, str], dict[str, Any]]] = {
    "pd": _pd,
    "ct-true": lambda env, arm: {"env": env},
    "evolution": _evolution,
    "evolution-half": _evolution,
    "qlearning": lambda env, arm: {**_beside_pd(env, arm), "torque_scale": _quarter(env)},
    "qlearning-torque": lambda env, arm: {**_beside_pd(env, arm), "torque_scale": _quarter(env)},
    "actor-critic": lambda env, arm: {
        **_beside_pd(env, arm),
        "max_action": _quarter(env),
        "exploration": env.robot.limits.effort / 20,
    },
    "fel-trig": lambda env, arm: {"basis": arm, **_pd(env, arm)},
    "fel:LEARNER": _beside_pd,
}


def make_controller(name: str, env: TrackingEnv, arm: str, seed: int, **params: Any) -> Any:
    """The controller ``name`` (of the controller registry) for ``arm`` with the study's
    settings (:data:`SETTINGS`, stated in the docs), then ``params``."""
    entry, learner = controller_registry.parse(name, study="tracking")
    settings = SETTINGS.get(entry.name, lambda env, arm: {})(env, arm)
    learner_params = None
    if entry.name in ("ct-learned", "ct-learned:LEARNER"):
        model = identified_model(env, seed, learner=learner or "issgpr")
        settings = {"model": model, "n_joints": env.n_joints}
    elif entry.name == "fel:LEARNER":
        learner_params = dict(FEL_LEARNERS.get(learner, {}))
        if learner in FEL_SCALED:
            learner_params["norm_in"] = _train_family_spread(env)
        settings["gain"] = FEL_GAIN.get(learner, 1.0)
    return controller_registry.make(
        name, seed, learner_params=learner_params, **{**settings, **params}
    )


def _metric_records(base: dict[str, Any], metrics: dict[str, float]) -> list[dict[str, Any]]:
    return [{**base, "metric": k, "value": float(v)} for k, v in metrics.items()]


@dataclass(frozen=True)
class TrackingSpec:
    """Everything a tracking run depends on.

    ``arm``: a registry name or a URDF path (``joints``, ``end_effector``: its moving joints
    and tool frame); ``episodes``: training episodes per controller (1 for one it does not
    name, see :func:`parse_episodes`); ``duration``: episode length (s) at 1 kHz.
    """

    arm: str = "planar-2r"
    controllers: tuple[str, ...] = ("pd",)
    episodes: Mapping[str, int] = field(default_factory=dict)
    seed: int = 0
    duration: float = 3.0
    joints: tuple[str, ...] | None = None
    end_effector: str | None = None


def _train(
    env: TrackingEnv,
    name: str,
    n_episodes: int,
    arm: str,
    seed: int,
    pd_train: dict[int, dict[str, float]],
    pd_unseen: dict[int, dict[str, float]],
) -> CellOutput:
    """One controller's cell: train, freeze, replay on the train and unseen trajectories."""
    controller = make_controller(name, env, arm, seed)
    records: list[dict[str, Any]] = []
    curve, seconds = [], []
    for e in range(n_episodes):
        index = 0 if name in EVOLUTION else e % N_TRAIN
        log = run_episode(env, controller, family="train", index=index, seed=seed)
        seconds.append(log.step_seconds)
        metrics = log.episode.metrics
        ratio = metrics["integrated_error"] / pd_train[index]["integrated_error"]
        curve.append(ratio)
        base = {"arm": arm, "controller": name, "episode": e, "trajectory": "train"}
        base["index"] = index
        records += _metric_records(base, {**metrics, "ratio_to_pd": ratio})
    if isinstance(controller, NeuroEvolution):
        controller.use_best()
        # Algorithm 1's bookkeeping: how often each kind of trial was kept.
        search = {"final_sigma": controller.sigma}
        for mode, (tried, accepted) in controller.acceptance().items():
            search[f"trials_{mode}"] = float(tried)
            search[f"accepted_{mode}"] = float(accepted)
        records += _metric_records(
            {"arm": arm, "controller": name, "trajectory": "train", "index": 0}, search
        )
    # Frozen: what was learned, on the trajectory the curve ends on and on unseen ones.
    last_index = 0 if name in EVOLUTION else (n_episodes - 1) % N_TRAIN
    final = run_episode(env, controller, family="train", index=last_index, learn=False, seed=seed)
    ep = final.episode
    arrays = {
        "curve": np.asarray(curve, dtype=float),
        "t": ep.t,
        "q_desired": ep.trajectory.q[: len(ep.t)],
        "q": ep.q,
        "applied": ep.applied,
        "feedback": final.feedback,
        "feedforward": final.feedforward,
    }
    if isinstance(controller, QLearningGains):
        # The greedy schedule on the frozen train episode (the figure's).
        schedule = controller.schedule
        arrays["schedule_t"] = np.array([s[0] for s in schedule], dtype=float)
        arrays["schedule_kp"] = np.array([s[1] for s in schedule], dtype=float)
        arrays["schedule_kd"] = np.array([s[2] for s in schedule], dtype=float)
        kps = np.array([np.mean(k) for _, k, _ in schedule])
        kds = np.array([np.mean(k) for _, _, k in schedule])
        records += _metric_records(
            {"arm": arm, "controller": name, "trajectory": "train", "frozen": True},
            {
                "kp_mean_over_episode": float(np.mean(kps)),
                "kd_mean_over_episode": float(np.mean(kds)),
                "final_kp_mean": float(kps[-1]),
                "final_kd_mean": float(kds[-1]),
            },
        )
    metrics = ep.metrics
    ratio = metrics["integrated_error"] / pd_train[last_index]["integrated_error"]
    base = {"arm": arm, "controller": name, "episode": n_episodes, "trajectory": "train"}
    base |= {"index": last_index, "frozen": True}
    records += _metric_records(base, {**metrics, "ratio_to_pd": ratio})
    for i in range(N_UNSEEN):
        log = run_episode(env, controller, family="unseen", index=i, learn=False, seed=seed)
        seconds.append(log.step_seconds)
        metrics = log.episode.metrics
        ratio = metrics["integrated_error"] / pd_unseen[i]["integrated_error"]
        base = {"arm": arm, "controller": name, "episode": n_episodes, "trajectory": "unseen"}
        base |= {"index": i, "frozen": True}
        records += _metric_records(base, {**metrics, "ratio_to_pd": ratio})
    all_seconds = np.concatenate(seconds) * 1e3
    timing = {
        "step_ms_median": float(np.median(all_seconds)),
        "step_ms_mean": float(np.mean(all_seconds)),
        "step_ms_p99": float(np.percentile(all_seconds, 99)),
    }
    records += _metric_records({"arm": arm, "controller": name, "trajectory": "all"}, timing)
    return CellOutput(records, arrays)


class TrackingStudy:
    """The tracking study as the engine sees it: one cell per controller.

    A cell trains one controller, freezes it and replays it (its records and the arrays of
    its figures: learning curve, frozen train episode, Q-learning's gain schedule).
    Training is sequential by nature, so it stays inside the cell; controllers are
    independent (each has its own seeded generator and every episode resets the env with
    the run's seed), so a cell's records do not depend on which other controllers run, in
    what order or where. Every cell needs PD's episodes on the train and unseen
    trajectories (the denominators of its ratios): a worker tracks them once and keeps
    them, with the env, on the study object (never pickled with it).
    """

    name = "tracking"

    def __init__(self, spec: TrackingSpec) -> None:
        _check(spec.arm, spec.controllers)
        for name, n in spec.episodes.items():
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ConfigError(f"episodes of {name!r} must be an integer >= 1, got {n!r}")
        self.spec = spec
        env = self._env()  # a bad arm, joint or duration fails here, before any cell runs
        kp, kd = gains(env.robot)
        self.robot_name, self.n_joints = env.robot.name, env.n_joints
        self._spec = {
            "study": "tracking",
            "arm": spec.arm,
            "controllers": list(spec.controllers),
            "episodes": dict(spec.episodes),
            "seed": spec.seed,
            "duration_s": spec.duration,
            "control_rate_hz": 1.0 / env.dt,
            "integrator": "rk4",
            "gains": {"kp": list(kp), "kd": list(kd)},
            "train_trajectories": N_TRAIN,
            "unseen_trajectories": N_UNSEEN,
        }
        # A URDF's moving joints and tool frame, where given (the study's arms have none).
        if spec.joints is not None:
            self._spec["joints"] = list(spec.joints)
        if spec.end_effector is not None:
            self._spec["end_effector"] = spec.end_effector
        self._baseline: tuple[TrackingEnv, dict, dict] | None = None

    def __getstate__(self) -> dict[str, Any]:
        # Workers track PD themselves: the env (a Pinocchio model) does not travel.
        return {**self.__dict__, "_baseline": None}

    def _env(self) -> TrackingEnv:
        s = self.spec
        return TrackingEnv(
            s.arm,
            duration=s.duration,
            trajectory_seed=s.seed,
            joints=s.joints,
            end_effector=s.end_effector,
        )

    def baseline(self) -> tuple[TrackingEnv, dict[int, dict], dict[int, dict]]:
        """The env and PD's metrics on the train and unseen trajectories (once a worker)."""
        if self._baseline is None:
            env = self._env()
            kp, kd = gains(env.robot)
            pd = PD(kp, kd)
            seed = self.spec.seed
            pd_train = {
                i: run_episode(env, pd, family="train", index=i, seed=seed).episode.metrics
                for i in range(N_TRAIN)
            }
            pd_unseen = {
                i: run_episode(env, pd, family="unseen", index=i, seed=seed).episode.metrics
                for i in range(N_UNSEEN)
            }
            self._baseline = (env, pd_train, pd_unseen)
        return self._baseline

    @classmethod
    def from_spec(cls, settings: Mapping[str, Any], source: str, out: Path) -> TrackingStudy:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        # spec.json names the episode length duration_s and adds what the spec derives.
        spec = settings_from_dict(
            TrackingSpec,
            settings,
            source,
            written=lambda s: cls(s).spec_dict(),
            renamed={"duration_s": "duration"},
        )
        return cls(spec)

    def spec_dict(self) -> dict[str, Any]:
        return dict(self._spec)

    def cells(self) -> list[str]:
        return list(self.spec.controllers)

    def groups(self, cells: Sequence[str]) -> list[list[str]]:
        return [[c] for c in cells]

    def cell_label(self, cell: str) -> str:
        return cell

    def cell_inputs(self, cell: str) -> dict[str, Any]:
        s = self.spec
        inputs: dict[str, Any] = {
            "arm": s.arm,
            "seed": s.seed,
            "duration_s": s.duration,
            "episodes": s.episodes.get(cell, 1),
            "joints": None if s.joints is None else list(s.joints),
            "end_effector": s.end_effector,
        }
        digest = robots.urdf_digest(s.arm)
        if digest:
            inputs["robot_sha256"] = digest
        return inputs

    def data_checksum(self, cell: str) -> str:
        return ""  # everything is simulated from the settings in cell_inputs

    def run_cell(self, cell: str) -> CellOutput:
        env, pd_train, pd_unseen = self.baseline()
        s = self.spec
        n_episodes = s.episodes.get(cell, 1)
        return _train(env, cell, n_episodes, s.arm, s.seed, pd_train, pd_unseen)

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None:
        from robomodel.bench.studies.tracking.report import write_figures, write_tables

        # The controllers whose cell finished, in the spec's order.
        logs = {name: arrays[name] for name in self.spec.controllers if name in arrays}
        write_tables(records, self._spec, logs, out / "results.md")
        write_figures(logs, self.robot_name, self.n_joints, out, self._spec["gains"])


def run_tracking(
    arm: str,
    controllers: Sequence[str],
    episodes: Mapping[str, int],
    seed: int,
    out: Path,
    *,
    duration: float = 3.0,
    joints: Sequence[str] | None = None,
    end_effector: str | None = None,
    engine: Engine = "local",
    jobs: int = 1,
    address: str | None = None,
    resume: bool = True,
    fail_fast: bool = False,
    show_progress: bool = False,
    machine: dict[str, Any] | None = None,
) -> RunSummary:
    """Run the study on one arm through the engine; write results, tables and figures to ``out``.

    ``arm``: a registry name or a URDF path (``joints``, ``end_effector``: its moving joints
    and tool frame); arms without the study's constants get :func:`gains` and the
    environment's derived centre and friction. The engine options are those of
    :func:`robomodel.bench.engine.run`: a rerun takes the finished controllers from ``out``.
    """
    spec = TrackingSpec(
        arm,
        tuple(controllers),
        dict(episodes),
        seed,
        duration,
        None if joints is None else tuple(joints),
        end_effector,
    )
    return run(
        TrackingStudy(spec),
        Path(out),
        engine=engine,
        jobs=jobs,
        address=address,
        resume=resume,
        fail_fast=fail_fast,
        show_progress=show_progress,
        machine=machine,
    )
