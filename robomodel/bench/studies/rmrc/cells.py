"""The RMRC study on the benchmark engine (robomodel.bench.studies.rmrc): its cells, the
learned models and controllers they build, and the trials they run."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from robomodel.bench.engine import CellOutput, run
from robomodel.bench.report import write_markdown
from robomodel.bench.specs import FromSettings
from robomodel.bench.studies.rmrc.report import SHOWN_PATHS, results_md, write_figures
from robomodel.bench.studies.rmrc.spec import RMRCSettings, _parse_dynamics, jacobian_learners
from robomodel.collect import babbling
from robomodel.control import registry as controller_registry
from robomodel.control.rmrc import (
    RMRC,
    BroydenKinematics,
    JointTask,
    LearnedKinematics,
    OnlineInverseDynamics,
    OperationalReference,
    RobotKinematics,
    null_space_projector,
)
from robomodel.envs import ReachingEnv
from robomodel.errors import ConfigError, ModelError
from robomodel.learners import registry
from robomodel.models import (
    ForwardKinematics,
    InverseDynamics,
    ResidualInverseDynamics,
    RigidBodyDynamics,
    VelocityKinematics,
)
from robomodel.robots import Robot, is_registered, urdf_digest

__all__ = [
    "DYNAMICS_SETTINGS",
    "FK_SETTINGS",
    "JACOBIAN_SETTINGS",
    "Cell",
    "Progress",
    "RMRCStudy",
    "dynamics_model",
    "jacobian_learner",
    "perturbed_robot",
    "run_rmrc_bench",
    "run_trial",
]

# The study's settings of registry learners, over the registry's defaults (every other
# learner runs at its registry defaults). Jacobian learners on [q, dq], per number of joints:
# XCSF's conditions on q and linear models on dq (a classifier's slopes are J(q) in its
# field), at the learner's own delta_rls (1000); LWPR with three passes.
JACOBIAN_SETTINGS: dict[str, Callable[[int], dict[str, Any]]] = {
    "xcsf": lambda n: {
        "epsilon0": 0.01,
        "cover_width_range": (0.5, 1.5),
        "delta_rls": 1000.0,
        "condition_columns": list(range(n)),
        "prediction_columns": list(range(n, 2 * n)),
    },
    "lwpr": lambda n: {"n_passes": 3},
}
# Inverse-dynamics learners (frozen or +online); those whose registry tags do not say
# self_scaling get the shared Standardised wrapper.
DYNAMICS_SETTINGS: dict[str, dict[str, Any]] = {"lwpr": {"n_passes": 2}}
# Forward kinematics q -> x of the learned-fk variant.
FK_SETTINGS: dict[str, Any] = {"init_D": 10.0, "n_passes": 3}
Progress = Callable[[int, int], None]


def jacobian_learner(name: str, n_joints: int, seed: int) -> Any:
    """The velocity-kinematics learner ``name`` on [q, dq] (:data:`JACOBIAN_SETTINGS` over the
    registry's defaults; a learner with receptive fields gets them on q)."""
    if name not in jacobian_learners():
        raise ConfigError(
            f"unknown Jacobian learner {name!r}; choose from {', '.join(jacobian_learners())}"
        )
    on_q = registry.get(name).tags.field_columns
    params = {on_q: list(range(n_joints))} if on_q else {}
    if name in JACOBIAN_SETTINGS:
        params.update(JACOBIAN_SETTINGS[name](n_joints))
    return registry.make(name, seed, **params)


def perturbed_robot(robot: Robot, spread: float, seed: int) -> Robot:
    """``robot`` with every link's mass, centre of mass and inertia (about the centre of mass)
    each scaled by its own seeded factor in [1 - spread, 1 + spread]: a wrong nominal model."""
    model = pin.Model(robot.model)
    rng = np.random.default_rng(seed)
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        f_mass, f_lever, f_inertia = rng.uniform(1 - spread, 1 + spread, 3)
        model.inertias[j] = pin.Inertia(
            inertia.mass * f_mass, inertia.lever * f_lever, inertia.inertia * f_inertia
        )
    return Robot(model, robot.joint_names, robot.end_effector, robot.name, robot.source)


def _learner(name: str, seed: int) -> Any:
    from robomodel.learners import Standardised

    core = registry.make(name, seed, **DYNAMICS_SETTINGS.get(name, {}))
    return core if registry.get(name).tags.self_scaling else Standardised(core)


def dynamics_model(spec: str, robot: Robot, settings: RMRCSettings) -> Any:
    """The unfitted inverse-dynamics model of ``spec`` (without its +online suffix)."""
    name, _ = _parse_dynamics(spec)
    seed = settings.seed
    if name == "rbd":
        return RigidBodyDynamics(perturbed_robot(robot, settings.prior_error, seed))
    if name.startswith("residual:"):
        nominal = perturbed_robot(robot, settings.prior_error, seed)
        return ResidualInverseDynamics(nominal, _learner(name.split(":", 1)[1], seed))
    return InverseDynamics(_learner(name, seed))


def _named(robot: Robot) -> Robot | str:
    """How the kinematics models are told the robot: a registry robot by name, any other
    as the Robot (its URDF file is read once, with the joints and tool frame chosen)."""
    return robot.name if is_registered(robot.name) else robot


def _nmse(model: Any, traj: Any) -> float:
    tau, tau_hat = np.asarray(traj.tau), model.predict(traj)
    return float(np.mean(np.mean((tau - tau_hat) ** 2, 0) / np.var(tau, 0)))


class _Models:
    """The learned models of one arm and their held-out accuracy."""

    def __init__(self, robot: Robot, settings: RMRCSettings, data: list | None = None) -> None:
        if data is None:
            data = list(
                babbling(
                    robot,
                    settings.trajectories,
                    rate_hz=settings.rate_hz,
                    seed=settings.seed,
                    duration=settings.trajectory_duration,
                    span=settings.span,
                    speed=1.5,
                )
            )
        train, self.held_out = data[:-1], data[-1]
        n, s = robot.n_joints, settings.seed
        self.velocity = VelocityKinematics(
            jacobian_learner(settings.jacobian, n, s), robot=_named(robot)
        ).fit(train)
        needed = set(settings.dynamics) if "learned" in settings.controllers else set()
        if "learned-fk" in settings.controllers:
            needed.add(settings.fk_dynamics)
        self.dynamics: dict[str, Any] = {}
        self.accuracy: list[tuple[str, str, float]] = []  # (model, metric, value)
        for spec in settings.dynamics:
            if spec not in needed:
                continue
            model = dynamics_model(spec, robot, settings).fit(train)
            if _parse_dynamics(spec)[1]:
                model = OnlineInverseDynamics(model)
            self.dynamics[spec] = model
            self.accuracy.append((spec, "id_nmse", self.id_nmse(spec)))
        nominal = perturbed_robot(robot, settings.prior_error, s)
        self.accuracy.append(
            ("nominal (wrong prior)", "id_nmse", _nmse(_RobotModel(nominal), self.held_out))
        )
        self.forward = None
        if "learned-fk" in settings.controllers:
            self.forward = ForwardKinematics(
                registry.make("lwpr", s, **FK_SETTINGS), robot=_named(robot)
            ).fit(train)
        q = self.held_out.q
        J, Jh = robot.jacobian(q)[:, :3], self.velocity.jacobian(q)
        rel = np.linalg.norm(Jh - J, axis=(1, 2)) / np.linalg.norm(J, axis=(1, 2))
        self.accuracy.append((settings.jacobian, "jacobian_relative_error", float(np.median(rel))))
        self.accuracy.append(("babbling", "n_train_samples", float(sum(len(t.t) for t in train))))
        if self.forward is not None:
            err = np.linalg.norm(self.forward.predict(q) - robot.position(q), axis=1)
            self.accuracy.append(("lwpr", "fk_error_m", float(np.median(err))))

    def id_nmse(self, spec: str) -> float:
        model = self.dynamics[spec]
        return _nmse(
            model.model if isinstance(model, OnlineInverseDynamics) else model, self.held_out
        )


class _RobotModel:
    """A Robot seen as an inverse-dynamics model of trajectories (for its held-out error)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def predict(self, traj: Any) -> np.ndarray:
        from robomodel.data.filters import acceleration

        return self.robot.inverse_dynamics(
            np.asarray(traj.q), np.asarray(traj.dq), acceleration(traj, 11, 3)
        )


class _ConstantJacobian(RobotKinematics):
    """The true Jacobian frozen at one posture (the measured position is true)."""

    def __init__(self, robot: Robot, axes: tuple[int, ...], q0: np.ndarray) -> None:
        super().__init__(robot, axes)
        self._J = super().jacobian(q0)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self._J


def _controller(
    name: str,
    env: ReachingEnv,
    models: _Models | None,
    secondary: JointTask | None = None,
    broyden: bool = False,
) -> RMRC:
    """The controller ``name`` of :meth:`RMRCSettings.controller_names` (``learned:MODEL``:
    the registry's ``learned`` with the dynamics model MODEL) for ``env``: the kinematics and
    dynamics it acts through, the secondary task, and the motors' torque limits."""
    robot, axes = env.robot, env.axes
    kind, _, spec = name.partition(":")  # learned:MODEL, learned-fk:MODEL
    tags = controller_registry.parse(kind, study="rmrc")[0].tags
    if tags.kinematics == "true":
        kin: Any = RobotKinematics(robot, axes)
    elif tags.kinematics == "frozen":
        kin = _ConstantJacobian(robot, axes, env.home)
    else:
        assert models is not None
        forward = models.forward if kind == "learned-fk" else None
        kin = LearnedKinematics(models.velocity, forward=forward, robot=robot, axes=axes)
        if broyden:
            kin = BroydenKinematics(kin)
    if tags.dynamics == "true":
        dynamics: Any = robot
    else:
        assert models is not None
        dynamics = models.dynamics[spec]
    return controller_registry.make(
        kind,
        kinematics=kin,
        dynamics=dynamics,
        secondary=secondary,
        torque_limit=env.plant.torque_limit,
    )


def run_trial(
    env: ReachingEnv,
    controller: Any,
    reference: Callable[[float], OperationalReference],
    *,
    goal: np.ndarray | None = None,
    trial: int | None = None,
    learn: bool = False,
    seed: int | None = None,
) -> dict[str, np.ndarray]:
    """One trial of ``env`` under ``controller``; returns t, hand path, q, step times.

    ``reference(t)`` gives the operational reference; ``learn`` calls
    ``controller.observe(t, state, applied_torque)`` after every step.
    """
    options: dict[str, Any] = {} if goal is None else {"goal": goal}
    if trial is not None:
        options["trial"] = trial
    obs, info = env.reset(seed=seed, options=options)
    controller.reset()
    n = env.robot.n_joints
    steps = round(env.duration / env.dt)
    t_log, hand, qs, times = np.empty(steps + 1), np.empty((steps + 1, len(env.axes))), [], []
    t_log[0], hand[0] = 0.0, info["position"]
    qs.append(env.plant.q.copy())
    for k in range(steps):
        t = env.plant.t
        state = obs[: 2 * n]
        start = time.perf_counter()
        tau = controller(t, state, reference(t))
        times.append(time.perf_counter() - start)
        obs, _, _, truncated, info = env.step(tau)
        if learn:
            controller.observe(t, state, info["applied_torque"])
        t_log[k + 1], hand[k + 1] = info["t"], info["position"]
        qs.append(env.plant.q.copy())
        if truncated:
            t_log, hand = t_log[: k + 2], hand[: k + 2]
            break
    return {"t": t_log, "hand": hand, "q": np.array(qs), "step_s": np.array(times)}


def _goals(
    env: ReachingEnv,
    settings: RMRCSettings,
    goal_set: str,
    count: int,
    rng: np.random.Generator,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(goal (d,), the configuration it came from (n,)) pairs of ``goal_set`` (see the module)."""
    robot, (lo, hi) = env.robot, settings.goal_distance(goal_set)
    limits = robot.limits
    centre = np.where(
        np.isfinite(limits.lower) & np.isfinite(limits.upper), (limits.lower + limits.upper) / 2, 0
    )
    out = []
    for _ in range(2000 * count):
        if goal_set == "far":
            # Anywhere babbling went: the central span of the limits, shrunk by its margin.
            q = centre + settings.span * (limits.sample(rng, 1, 0.2)[0] - centre)
        else:
            q = env.home + rng.uniform(-settings.goal_spread, settings.goal_spread, robot.n_joints)
        if np.any(q < limits.lower + 0.05) or np.any(q > limits.upper - 0.05):
            continue
        x = robot.position(q)[list(env.axes)]
        if lo <= np.linalg.norm(x - env.centre) <= hi:
            out.append((x, q))
            if len(out) == count:
                return out
    raise ConfigError(f"{robot.name}: found only {len(out)} {goal_set} goals for the study")


def _compatible_task(robot: Robot, axes: tuple[int, ...], q: np.ndarray) -> JointTask:
    n = robot.n_joints
    if robot.name.startswith("planar"):
        return JointTask.planar_orientation(n, float(np.sum(q)))
    P = null_space_projector(robot.jacobian(q)[list(axes)])
    j = int(np.argmax(np.diag(P)))
    return JointTask.joints(n, [j], [q[j]])


def _time_to(t: np.ndarray, dist: np.ndarray, tol: float) -> float:
    """First time after which the distance stays below ``tol`` (nan if it never does)."""
    above = np.flatnonzero(dist >= tol)
    if above.size == 0:
        return 0.0
    if above[-1] == len(dist) - 1:
        return float("nan")
    return float(t[above[-1] + 1])


def _min_singular(robot: Robot, axes: tuple[int, ...], q: np.ndarray) -> float:
    return float(np.linalg.svd(robot.jacobian(q)[list(axes)], compute_uv=False)[-1])


@dataclass(frozen=True)
class Cell:
    """One unit of the study: ``kind`` (``models``, ``practice``, ``reaching`` or
    ``redundancy``) of one controller (``models`` for the models' accuracy)."""

    kind: str
    controller: str = "models"

    @property
    def label(self) -> str:
        return self.kind if self.kind == "models" else f"{self.kind}/{self.controller}"

    @property
    def needs_models(self) -> bool:
        return self.kind in ("models", "practice") or self.controller.startswith("learned")


@dataclass
class _Setup:
    """What every cell of a run shares and builds cheaply from the settings: the reaching
    environment and the goals (test, redundancy and practice goals, each from its own
    seeded stream, drawn in the order the study always drew them)."""

    env: ReachingEnv
    goals: dict[str, list[tuple[np.ndarray, np.ndarray]]]
    red_goals: list[tuple[np.ndarray, np.ndarray]]
    practice_goals: list[tuple[np.ndarray, np.ndarray]]

    @classmethod
    def build(cls, settings: RMRCSettings) -> _Setup:
        env = ReachingEnv(settings.robot, duration=settings.duration, home=settings.home())
        rng = np.random.default_rng(settings.seed + 1)
        goals = {g: _goals(env, settings, g, settings.n_goals, rng) for g in settings.goal_sets}
        red_goals = (
            _goals(env, settings, settings.goal_sets[0], settings.n_redundancy_goals, rng)
            if _redundant(settings, env)
            else []
        )
        practice_goals: list[tuple[np.ndarray, np.ndarray]] = []
        per_set = -(-settings.practice // len(settings.goal_sets)) if _online(settings) else 0
        if per_set:
            # Alternating between the goal sets, so a short practice sees every one.
            practice_rng = np.random.default_rng(settings.seed + 2)
            per_goal_set = [_goals(env, settings, g, per_set, practice_rng) for g in goals]
            practice_goals = [item for pair in zip(*per_goal_set, strict=True) for item in pair][
                : settings.practice
            ]
        return cls(env, goals, red_goals, practice_goals)


def _redundant(settings: RMRCSettings, env: ReachingEnv) -> bool:
    return env.robot.n_joints > len(env.axes) and settings.n_redundancy_goals > 0


def _online(settings: RMRCSettings) -> list[str]:
    """The controllers whose dynamics learn during the practice trials."""
    return [
        n for n in settings.controller_names() if n.startswith("learned:") and n.endswith("+online")
    ]


# Settings that only the learned models read: a cell of the true or constant-J controller
# does not depend on them (adding a dynamics model does not rerun it).
_LEARNING_SETTINGS = frozenset(
    {
        "controllers",
        "controller_names",
        "jacobian",
        "dynamics",
        "trajectories",
        "trajectory_duration",
        "rate_hz",
        "practice",
        "prior_error",
        "broyden",
    }
)


def _finite(record: dict[str, Any]) -> dict[str, Any]:
    """A goal never reached within 1 cm has no time to it: null (JSON has no NaN)."""
    value = record["value"]
    return {**record, "value": None} if isinstance(value, float) and value != value else record


def _timing_records(base: dict[str, Any], name: str, step_s: list[np.ndarray]) -> list[dict]:
    us = np.concatenate(step_s) * 1e6
    rec = {**base, "controller": name, "experiment": "timing"}
    return [
        {**rec, "metric": "step_time_us_median", "value": float(np.median(us))},
        {**rec, "metric": "step_time_us_p95", "value": float(np.percentile(us, 95))},
    ]


def _median_curve(t: list[np.ndarray], y: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The first trial's times and the median over trials, both cut to the shortest trial."""
    m = min(len(v) for v in y)
    return t[0][:m], np.median(np.array([v[:m] for v in y]), axis=0)


class RMRCStudy(FromSettings):
    """The study as the engine sees it.

    A cell is one controller's trials of one experiment: ``reaching/NAME`` (every test goal
    of every goal set), ``redundancy/NAME`` (every redundancy goal with no, a compatible and
    an incompatible secondary task), ``practice/NAME`` (an online model's practice trials and
    its accuracy after them), and ``models`` (the learned models' held-out accuracy). A
    controller is one cell because it is built once and reset for each of its trials, and its
    step times are summarised over all of them. Every trial is seeded on its own, so a cell
    gives the records the one loop gave, whichever cells run before it.

    The cells that need the learned models (``models``, ``practice`` and every learned
    controller) are one group: the models are fitted once in the group's worker, and the
    online models practise before any test trial, as the practice changes them. The true
    and constant-J controllers need no model: each of their cells is a group of its own.
    """

    settings_class = RMRCSettings

    name = "rmrc"

    def __init__(
        self, settings: RMRCSettings, data: list | None = None, progress: Progress | None = None
    ) -> None:
        self.settings = settings
        self.data = data
        self.progress = progress
        self._done = 0
        self._memo: dict[str, Any] = {}

    def __getstate__(self) -> dict[str, Any]:
        # A worker builds its own models and reports nothing back: neither the memo nor a
        # callback (often a lambda) travels.
        return {**self.__dict__, "progress": None, "_memo": {}}

    def spec_dict(self) -> dict[str, Any]:
        return self.settings.to_dict()

    def cells(self) -> list[Cell]:
        s = self.settings
        names = s.controller_names()
        cells = [Cell("models")] if any(c.startswith("learned") for c in s.controllers) else []
        cells += [Cell("practice", n) for n in _online(s)]
        cells += [Cell("reaching", n) for n in names]
        if _redundant(s, self._setup().env):
            red = [n for n in names if n == "true" or n.startswith("learned:")]
            cells += [Cell("redundancy", n) for n in red]
        return cells

    def groups(self, cells: Sequence[Cell]) -> list[list[Cell]]:
        learned = [c for c in cells if c.needs_models]
        return ([learned] if learned else []) + [[c] for c in cells if not c.needs_models]

    def cell_label(self, cell: Cell) -> str:
        return cell.label

    def cell_inputs(self, cell: Cell) -> dict[str, Any]:
        inputs = self.settings.to_dict()
        if not cell.needs_models:
            inputs = {k: v for k, v in inputs.items() if k not in _LEARNING_SETTINGS}
        digest = urdf_digest(self.settings.arm)
        if digest:
            inputs["robot_sha256"] = digest
        return inputs

    def data_checksum(self, cell: Cell) -> str:
        if self.data is None or not cell.needs_models:
            return ""  # babbling is simulated from the settings
        sha = hashlib.sha256()
        for traj in self.data:
            for name in ("t", "q", "dq", "tau", "ddq"):
                value = getattr(traj, name, None)
                if value is not None:
                    sha.update(np.ascontiguousarray(value, dtype=np.float64).tobytes())
        return sha.hexdigest()

    def run_cell(self, cell: Cell) -> list[dict[str, Any]] | CellOutput:
        if cell.kind == "models":
            out: list[dict[str, Any]] | CellOutput = self._models_cell()
        elif cell.kind == "practice":
            out = self._practice_cell(cell.controller)
        elif cell.kind == "reaching":
            out = self._reaching_cell(cell.controller)
        else:
            out = self._redundancy_cell(cell.controller)
        if self.progress is not None:  # in this process only (a worker has no callback)
            self._done += 1
            self.progress(self._done, len(self.cells()))
        return out

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None:
        setup = self._setup()
        figures = write_figures(out, self.settings, setup.env, setup.goals, records, arrays)
        write_markdown(out / "results.md", results_md(records, self.settings), figures)
        self._memo.clear()  # the run is over: its models need not stay in memory

    # -- shared work, memoised on the study for the run's duration ----------------------------

    def _setup(self) -> _Setup:
        if "setup" not in self._memo:
            self._memo["setup"] = _Setup.build(self.settings)
        return self._memo["setup"]

    def _base(self) -> dict[str, Any]:
        return {"arm": self.settings.arm, "seed": self.settings.seed}

    def _models(self) -> _Models:
        """The learned models, fitted once (a failed fit fails every cell that needs them)."""
        if "models" not in self._memo:
            try:
                models: Any = _Models(self._setup().env.robot, self.settings, self.data)
            except Exception as err:  # each cell of the group reports it, none refits
                models = err
            self._memo["models"] = (models, self._models_records(models))
        models, _ = self._memo["models"]
        if isinstance(models, Exception):
            raise models
        return models

    def _models_records(self, models: _Models | Exception) -> list[dict[str, Any]]:
        if isinstance(models, Exception):
            return []
        return [self._model_record(*acc) for acc in models.accuracy]  # before any practice

    def _model_record(self, model: str, metric: str, value: float) -> dict[str, Any]:
        return {
            **self._base(),
            "controller": "models",
            "experiment": "models",
            "model": model,
            "metric": metric,
            "value": value,
        }

    def _models_cell(self) -> list[dict[str, Any]]:
        self._models()
        return self._memo["models"][1]

    def _practised(self) -> dict[str, list[dict[str, Any]] | Exception]:
        """The practice of every online model, before any test trial uses the models: each
        one's records (or the error that stopped it), by controller."""
        models = self._models()
        if "practice" not in self._memo:
            # Memoised before it runs: a failed practice is not run again on a changed model.
            done = self._memo["practice"] = {}
            for name in _online(self.settings):
                try:
                    done[name] = self._practice(name, models)
                except Exception as err:  # that model's cells fail; the others go on
                    done[name] = err
        return self._memo["practice"]

    def _practice_cell(self, name: str) -> list[dict[str, Any]]:
        result = self._practised()[name]
        if isinstance(result, Exception):
            raise result
        return result

    def _practice(self, name: str, models: _Models) -> list[dict[str, Any]]:
        """The online model of ``name`` learns on its own reaches to practice goals, then
        freezes."""
        s, setup = self.settings, self._setup()
        env, spec = setup.env, name.partition(":")[2]
        ctrl = _controller(name, env, models, broyden=s.broyden)
        records = []
        rec = {**self._base(), "controller": name, "experiment": "practice", "task": "none"}
        for k, (goal, _) in enumerate(setup.practice_goals):
            reference = s.reference_for(env.centre, goal)
            log = run_trial(env, ctrl, reference, goal=goal, learn=True, seed=s.seed + 1000 + k)
            err = float(np.linalg.norm(log["hand"][-1] - goal))
            records.append({**rec, "goal": k, "metric": "final_error_m", "value": err})
        online = models.dynamics[spec]
        online.learning = False
        after = f"{spec} (after practice)"
        records.append(self._model_record(after, "id_nmse", models.id_nmse(spec)))
        records.append(self._model_record(after, "n_updates", online.n_updates))
        return records

    def _trial_models(self, name: str) -> _Models | None:
        """The models a controller's test trials use: after practice, for a learned one."""
        if not name.startswith("learned"):
            return None
        practised = self._practised()
        spec = name.partition(":")[2]
        failed = practised.get(f"learned:{spec}")
        if isinstance(failed, Exception):
            raise ModelError(f"{name}: the practice of {spec} failed") from failed
        return self._models()

    # -- the test trials -----------------------------------------------------------------------

    def _reaching_cell(self, name: str) -> CellOutput:
        """Every test goal of every goal set, reached by ``name`` from the home posture."""
        s, setup = self.settings, self._setup()
        env = setup.env
        ctrl = _controller(name, env, self._trial_models(name), broyden=s.broyden)
        records: list[dict[str, Any]] = []
        arrays: dict[str, np.ndarray] = {}
        step_s: list[np.ndarray] = []
        for goal_set, set_goals in setup.goals.items():
            ts, dists = [], []
            for g, (goal, q_goal) in enumerate(set_goals):
                reference = s.reference_for(env.centre, goal)
                log = run_trial(env, ctrl, reference, goal=goal, seed=s.seed + g)
                dist = np.linalg.norm(log["hand"] - goal, axis=1)
                step_s.append(log["step_s"])
                ts.append(log["t"])
                dists.append(dist)
                if g < SHOWN_PATHS:
                    arrays[f"hand_{goal_set}_{g}"] = log["hand"]
                rec = {
                    **self._base(),
                    "controller": name,
                    "experiment": "reaching",
                    "goal_set": goal_set,
                    "goal": g,
                    "task": "none",
                }
                records += self._reaching_records(rec, log["t"], dist, q_goal)
            arrays[f"t_{goal_set}"], arrays[f"distance_{goal_set}"] = _median_curve(ts, dists)
        records += _timing_records(self._base(), name, step_s)
        return CellOutput([_finite(r) for r in records], arrays)

    def _reaching_records(
        self, rec: dict[str, Any], t: np.ndarray, dist: np.ndarray, q_goal: np.ndarray
    ) -> list[dict[str, Any]]:
        """The records of one reaching trial (``rec``: what names it)."""
        env = self._setup().env
        singular = _min_singular(env.robot, env.axes, q_goal)
        return [
            {**rec, "metric": "final_error_m", "value": float(dist[-1])},
            {**rec, "metric": "reached_1cm", "value": float(dist[-1] < 0.01)},
            {**rec, "metric": "time_to_1cm_s", "value": _time_to(t, dist, 0.01)},
            {**rec, "metric": "start_distance_m", "value": float(dist[0])},
            {**rec, "metric": "goal_min_singular_value", "value": singular},
        ]

    def _redundancy_cell(self, name: str) -> CellOutput:
        """Every redundancy goal reached by ``name`` with no, a compatible and an
        incompatible secondary task."""
        s, setup = self.settings, self._setup()
        env, robot = setup.env, setup.env.robot
        models = self._trial_models(name)
        task_rng = np.random.default_rng(s.seed + 3)
        records: list[dict[str, Any]] = []
        logs: dict[str, list[dict[str, np.ndarray]]] = {}
        step_s: list[np.ndarray] = []
        for g, (goal, q_goal) in enumerate(setup.red_goals):
            q_other = robot.limits.clip(
                env.home + task_rng.uniform(-s.goal_spread, s.goal_spread, robot.n_joints)
            )
            compatible = _compatible_task(robot, env.axes, q_goal)
            incompatible = JointTask(np.eye(robot.n_joints), q_other, "posture")
            tasks = (("none", None), ("compatible", compatible), ("incompatible", incompatible))
            for task_name, task in tasks:
                ctrl = _controller(name, env, models, secondary=task, broyden=s.broyden)
                reference = s.reference_for(env.centre, goal)
                log = run_trial(env, ctrl, reference, goal=goal, seed=s.seed + 100 + g)
                step_s.append(log["step_s"])
                dist = np.linalg.norm(log["hand"] - goal, axis=1)
                # The task the trial is judged on: the compatible one when none is given.
                judged = task if task is not None else compatible
                sec = np.linalg.norm(
                    (judged.goal[None] - log["q"] @ judged.matrix.T), axis=1
                ) / np.sqrt(len(judged.goal))
                logs.setdefault(task_name, []).append(
                    {"t": log["t"], "primary": dist, "secondary": sec, "q_end": log["q"][-1]}
                )
                rec = {
                    **self._base(),
                    "controller": name,
                    "experiment": "redundancy",
                    "goal_set": s.goal_sets[0],
                    "goal": g,
                    "task": task_name,
                    "secondary_task": judged.name,
                }
                records += [
                    {**rec, "metric": "final_error_m", "value": float(dist[-1])},
                    {**rec, "metric": "secondary_error", "value": float(sec[-1])},
                    {**rec, "metric": "secondary_error_start", "value": float(sec[0])},
                ]
                if task_name == "incompatible":
                    # The posture error of the primary-only trial, against the same posture.
                    q_end = logs["none"][g]["q_end"]
                    po = float(np.linalg.norm(q_other - q_end) / np.sqrt(robot.n_joints))
                    records.append({**rec, "metric": "secondary_error_primary_only", "value": po})
        records += _timing_records(self._base(), f"{name} +secondary", step_s)
        arrays = {}
        for task_name, task_logs in logs.items():
            t = [r["t"] for r in task_logs]
            for key in ("primary", "secondary"):
                arrays[f"t_{task_name}"], arrays[f"{key}_{task_name}"] = _median_curve(
                    t, [r[key] for r in task_logs]
                )
        return CellOutput([_finite(r) for r in records], arrays)


def run_rmrc_bench(
    settings: RMRCSettings, out: Path, progress: Progress | None = None, data: list | None = None
) -> list[dict[str, Any]]:
    """Run the study; write results.json, results.md and figures into ``out``.

    ``data``: babbling trajectories to use instead of collecting them (the last is held out).
    The study on the engine, in this process: the cells ``out`` already holds are not run
    again (see :func:`robomodel.bench.engine.run` for the other engines and options).
    Returns the records of every cell that finished, a goal never reached within 1 cm with
    a NaN time to it (null in results.json).
    """
    summary = run(RMRCStudy(settings, data, progress), Path(out), show_progress=False)
    return [{**r, "value": float("nan")} if r["value"] is None else r for r in summary.records]
