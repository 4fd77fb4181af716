"""The cutting-control study's cells: the tuning, the cuts and :class:`CuttingControlStudy`."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.engine import CellOutput, Engine, write_json_atomic
from robomodel.bench.report import write_markdown
from robomodel.bench.specs import FromSettings
from robomodel.bench.studies.cutting_control.report import _figure, _table
from robomodel.bench.studies.cutting_control.spec import N_CATEGORIES, CuttingControlSpec
from robomodel.collect.cutting import SAW_RANGE, SUCCESS, TUNING_GRID, run_stiffness, tune_stiffness
from robomodel.control import registry as controller_registry
from robomodel.control.guard import CuttingGuard, GuardSettings
from robomodel.control.mpc import SawingStarts
from robomodel.control.stiffness import StiffnessCutter, StiffnessParams
from robomodel.envs.cutting import (
    CONSTANTS,
    CONTROL_CLASSES,
    MATERIALS,
    PROPERTY_NAMES,
    SUBSTEPS,
    CuttingPhysics,
    sample_items,
)
from robomodel.errors import ConfigError, RobomodelError

METRICS = (
    "cut_rate_cm_s",
    "success",
    "through",
    "split",
    "seconds",
    "impact_speed_m_s",
    "excursion_cm",
)
UNGUARDED_COST: dict[str, float] = {"fz_max": 0.0, "beta": 2.0e5, "saw_margin": 0.01}
"""CuttingCost fields of ``deepmpc-unguarded`` (the rest are CuttingCost's defaults): no upward
force (the model has hardly seen one), a stiffer sawing-range penalty from 1 cm inside the
edge. Chosen on one potato item of another seed, not on the test items."""
DEEPMPC_COST: dict[str, float] = {"fz_max": 0.0, "beta": 2.0e5, "saw_margin": 0.01}
"""CuttingCost fields of the guarded ``deepmpc`` (those of :data:`UNGUARDED_COST`). Chosen with
:data:`DEEPMPC_GUARD` and :data:`DEEPMPC_SAW_STARTS` by ``benchmarks/cutting_guard_tuning.py``
on tuning items (seed stream [seed + 3000, 31, class]), against the study's cost."""
DEEPMPC_GUARD = GuardSettings(descent_max=0.03)
"""The guard of ``deepmpc``: sawing range 2 cm either side (braking at 15 m/s^2), descent at
most min(3 cm/s, 0.5 cm/s + 0.25 x the sliding speed), 5 cm/s within 1 cm of the board.
``descent_max`` chosen among 2, 3 and 4 cm/s by ``benchmarks/cutting_guard_tuning.py``."""
DEEPMPC_SAW_STARTS = SawingStarts()
"""Sawing candidates of the guarded ``deepmpc``'s optimiser (square waves of 15, 20 and 25 N,
periods 0.12, 0.16 and 0.24 s, 4 phases); the tuning compared them with none."""
SAW_GUARD = GuardSettings(descent_max=0.04)
"""The guard of ``saw-guarded``: :data:`DEEPMPC_GUARD` with a descent of at most 4 cm/s."""
SAW_PATTERN: dict[str, float] = {"amplitude": 25.0, "period": 16, "fz": -20.0}
"""The fixed force pattern of ``saw-guarded``: a 25 N square wave of period 16 steps (0.16 s)
along X and -20 N along Z. Chosen with :data:`SAW_GUARD` by
``benchmarks/cutting_guard_tuning.py`` on tuning items."""
WARMUP_STEPS = 70  # 0.7 s of stiffness control while the optimiser gets its first context


def haptic_categories(
    classes: Sequence[str], n_categories: int = N_CATEGORIES, seed: int = 0
) -> dict[str, int]:
    """Group classes into haptic categories: k-means on their standardised log mean properties.

    Each class is described by the mid-points of its hidden properties' ranges (stiffness,
    fracture forces, friction, side pressure, viscosity, slicing, binding, thickness in cm,
    and 1/splitting load), log-scaled (``log1p``) and standardised across ``classes``.
    """
    from sklearn.cluster import KMeans

    names = list(classes)
    if not 1 <= n_categories <= len(names):
        raise ConfigError(f"n_categories must be in 1..{len(names)}, got {n_categories}")

    def feature(c: str, prop: str) -> float:
        mid = float(np.mean(getattr(MATERIALS[c], prop)))
        if prop == "strength":  # brittleness 1/strength: 0 for items that never split
            return 1.0 / mid
        return mid * (100.0 if prop in ("thickness", "skin_depth") else 1.0)

    feats = np.log1p(np.array([[feature(c, p) for p in PROPERTY_NAMES] for c in names]))
    std = feats.std(axis=0)
    feats = (feats - feats.mean(axis=0)) / np.where(std > 0, std, 1.0)
    km = KMeans(n_clusters=n_categories, n_init=20, random_state=seed).fit(feats)
    # Number the categories in order of first appearance, for stable output.
    order: dict[int, int] = {}
    for label in km.labels_:
        order.setdefault(int(label), len(order))
    return {c: order[int(k)] for c, k in zip(names, km.labels_, strict=True)}


def tune_controllers(
    classes: Sequence[str],
    *,
    seed: int = 0,
    items_per_class: int = 5,
    max_seconds: float = 15.0,
    grid: dict[str, tuple[float, ...]] = TUNING_GRID,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The generic, per-category and per-class stiffness settings, tuned on seeded items.

    Returns ``{"generic": StiffnessParams, "tuned": {class: StiffnessParams},
    "categories": {class: int}, "cluster": {class: StiffnessParams}}``.
    """
    say = progress or (lambda _msg: None)
    classes = list(classes)
    kw = {"items_per_class": items_per_class, "max_seconds": max_seconds, "grid": grid}
    say("tuning the generic stiffness controller")
    generic = _tune_generic(classes, seed, kw)
    tuned: dict[str, StiffnessParams] = {}
    for c in classes:
        say(f"tuning stiffness for {c}")
        tuned[c] = _tune_class(classes, c, seed, kw)
    categories = haptic_categories(classes, seed=seed)
    cluster: dict[str, StiffnessParams] = {}
    for k in sorted(set(categories.values())):
        members = [c for c in classes if categories[c] == k]
        if len(members) == 1:  # the category's setting is the class's (the study reuses it)
            cluster[members[0]] = tuned[members[0]]
            continue
        say(f"tuning stiffness for category {k} ({', '.join(members)})")
        cluster.update(dict.fromkeys(members, _tune_category(members, k, seed, kw)))
    return {"generic": generic, "tuned": tuned, "categories": categories, "cluster": cluster}


# The seeds of the tuning items: the generic setting's, each class's (by its index in the
# run's classes) and each category's; never those of the test items ([seed, 31, class]).
def _tune_generic(classes: list[str], seed: int, kw: dict[str, Any]) -> StiffnessParams:
    return tune_stiffness(classes, seed=seed + 1000, **kw)[0]


def _tune_class(classes: list[str], c: str, seed: int, kw: dict[str, Any]) -> StiffnessParams:
    return tune_stiffness([c], seed=seed + 1000 + 7 * (classes.index(c) + 1), **kw)[0]


def _tune_category(members: list[str], k: int, seed: int, kw: dict[str, Any]) -> StiffnessParams:
    return tune_stiffness(members, seed=seed + 2000 + k, **kw)[0]


def _guarded_cut(
    items: dict[str, np.ndarray],
    warmup: StiffnessParams,
    start_height: float,
    rng: np.random.Generator,
    plan: Callable[[int, np.ndarray, np.ndarray], np.ndarray],
    guard: GuardSettings | None,
    max_seconds: float,
) -> dict[str, float]:
    """One cut: the ``warmup`` stiffness setting for 0.7 s, then ``plan(k, X, U)`` (the force
    held over 10 ms step k, given the 100 Hz positions X and mean forces U of steps < k), each
    1 kHz substep through the ``guard`` (None: none), as in the control loop."""
    physics = CuttingPhysics(items, np.array([[0.0, start_height]]))
    cutter = StiffnessCutter(
        warmup.as_array()[None],
        physics.pos.copy(),
        -items["thickness"] - 0.05,
        saw_range=SAW_RANGE,
        mass=CONSTANTS["mass"],
    )
    g = None
    if guard is not None:
        g = CuttingGuard(
            guard, 0.0, -float(items["thickness"][0]), dt=1.0 / CONSTANTS["sim_rate"],
            force_limit=CONSTANTS["force_limit"], mass=CONSTANTS["mass"],
        )  # fmt: skip
        g.reset(*physics.pos[0])
    rate = CONSTANTS["obs_rate"]
    n_obs = round(max_seconds * rate)
    X, U = np.zeros((n_obs, 2)), np.zeros((n_obs, 2))
    contact = done_at = None
    excursion = 0.0
    end = n_obs
    f = np.zeros((1, 2))
    for k in range(n_obs):
        f_sum = np.zeros(2)
        planned = plan(k, X, U) if k >= WARMUP_STEPS else None
        for _ in range(SUBSTEPS):
            if planned is None:
                force, _ = cutter.step(physics.pos, physics.vel)
                f[0] = force[0]
            else:
                f[0] = planned
            if g is not None:
                f[0] = g(f[0, 0], f[0, 1], physics.pos[0, 0], physics.pos[0, 1])
            physics.step(f)
            f_sum += physics.force[0]
        t = (k + 1) / rate
        pos = physics.pos[0]
        X[k] = pos + CONSTANTS["position_noise"] * rng.standard_normal(2)
        U[k] = f_sum / SUBSTEPS
        excursion = max(excursion, abs(pos[0]))
        if contact is None and pos[1] < 0:
            contact = t
        if done_at is None and physics.done[0]:
            done_at = t
            end = min(n_obs, k + 1 + 30)
        if k + 1 >= end:
            break
    seconds = done_at if done_at is not None else (k + 1) / rate
    contact = contact if contact is not None else seconds
    depth = float(-physics.front[0])
    impact = float(physics.impact_speed[0])
    ok = (
        done_at is not None
        and seconds <= SUCCESS["max_seconds"]
        and np.nan_to_num(impact, nan=np.inf) <= SUCCESS["max_impact_speed"]
        and excursion <= SUCCESS["max_excursion"]
        and not physics.split[0]
    )
    return {
        "cut_rate_cm_s": 100.0 * depth / max(seconds - contact, 1e-9),
        "success": float(ok),
        "through": float(done_at is not None),
        "split": float(physics.split[0]),
        "seconds": float(seconds),
        "impact_speed_m_s": impact,
        "excursion_cm": 100.0 * excursion,
    }


def mpc_cut(
    model: Any,
    items: dict[str, np.ndarray],
    warmup: StiffnessParams,
    start_height: float,
    rng: np.random.Generator,
    *,
    cost: Any,
    horizon: int = 50,
    iterations_per_step: int = 12,
    max_seconds: float = 15.0,
    guard: GuardSettings | None = None,
    saw_starts: SawingStarts | None = None,
) -> dict[str, float]:
    """One cut by DeepMPC: a synchronous stand-in for the two-process system.

    Every 10 ms step the optimiser runs ``iterations_per_step`` AdaGrad iterations (12: the
    study's 1.2 kHz optimiser beside a 100 Hz model) and the planned force of the current step
    is held for its 10 substeps at 1 kHz, through the ``guard`` when one is given (the limits
    of :mod:`robomodel.control.guard`, as in the control loop); at every block (0.1 s) the
    latent state is re-warmed on the last 0.7 s and the plan shifted (and, with
    ``saw_starts``, the start chosen among sawing candidates). As in the study, the ``warmup``
    stiffness setting makes the first 0.7 s of motion while the optimiser has no context.
    ``items`` holds one item. Returns the trial's figures (keys of :data:`METRICS`).
    """
    from robomodel.control.mpc import MPCOptimizer

    opt = MPCOptimizer(model, cost, horizon=horizon, saw_starts=saw_starts)
    return _planned_cut(
        opt, items, warmup, start_height, rng, iterations_per_step, max_seconds, guard
    )


def _planned_cut(
    opt: Any,
    items: dict[str, np.ndarray],
    warmup: StiffnessParams,
    start_height: float,
    rng: np.random.Generator,
    iterations_per_step: int,
    max_seconds: float,
    guard: GuardSettings | None,
) -> dict[str, float]:
    """One cut of :func:`mpc_cut` by the optimiser ``opt`` (an :class:`MPCOptimizer`)."""
    B = opt.rollout.B
    ctx = -1  # the step of the current context (-1: none yet)

    def plan(k: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        nonlocal ctx
        if (k - WARMUP_STEPS) % B == 0:
            past = slice(k - WARMUP_STEPS, k)
            opt.new_context(X[past], U[past], elapsed=0 if ctx < 0 else k - ctx)
            ctx = k
        opt.step(iterations_per_step)
        return opt.U[k - ctx]

    return _guarded_cut(items, warmup, start_height, rng, plan, guard, max_seconds)


def fixed_saw_cut(
    items: dict[str, np.ndarray],
    warmup: StiffnessParams,
    start_height: float,
    rng: np.random.Generator,
    *,
    amplitude: float,
    period: int,
    fz: float,
    guard: GuardSettings | None,
    max_seconds: float = 15.0,
) -> dict[str, float]:
    """One cut by a fixed force pattern, no model: after the same 0.7 s of stiffness warm-up,
    a square wave of the sawing force (``amplitude`` N, ``period`` 10 ms steps) and a constant
    vertical force ``fz`` (N), through the same guard as DeepMPC. The baseline that tells what
    the guard does without a model."""
    wave = np.array([amplitude, fz], dtype=np.float64)

    def plan(k: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        phase = (k - WARMUP_STEPS) % period
        wave[0] = amplitude if phase < period / 2 else -amplitude
        return wave

    return _guarded_cut(items, warmup, start_height, rng, plan, guard, max_seconds)


def _trial_items(c: str, ci: int, seed: int, trials: int) -> tuple[dict[str, np.ndarray], Any]:
    rng = np.random.default_rng([seed, 31, ci])
    items = sample_items([c] * trials, rng)
    return items, rng.uniform(0.005, 0.02, trials)


def _stiffness_trials(
    items: dict[str, np.ndarray], heights: np.ndarray, setting: StiffnessParams, seed: int,
    max_seconds: float,
) -> list[dict[str, float]]:  # fmt: skip
    n = len(heights)
    res = run_stiffness(
        items,
        np.tile(setting.as_array(), (n, 1)),
        np.random.default_rng([seed, 7]),
        start_height=heights,
        max_seconds=max_seconds,
        record=False,
    )
    ok = res.success(dict(SUCCESS, max_seconds=max_seconds))
    return [
        {
            "cut_rate_cm_s": 100.0 * float(res.cut_rate[i]),
            "success": float(ok[i]),
            "through": float(res.done[i]),
            "split": float(res.split[i]),
            "seconds": float(res.seconds[i]),
            "impact_speed_m_s": float(res.impact_speed[i]),
            "excursion_cm": 100.0 * float(res.excursion[i]),
        }
        for i in range(n)
    ]


def _stored(value: float) -> float | None:
    """A trial's figure as a record keeps it: NaN (no impact speed: the knife never hit the
    board) as None, since the store would keep a non-finite value as a diverged one."""
    return None if np.isnan(value) else value


@dataclass(frozen=True)
class Cell:
    """One controller on the ``trials`` test items of one class."""

    material: str
    controller: str

    @property
    def label(self) -> str:
        return f"{self.material}/{self.controller}"


class CuttingControlStudy(FromSettings):
    """The benchmark as the engine sees it.

    A cell is (class, controller): the controller cuts the class's ``trials`` test items. The
    items and start heights come from the class's own generator ([seed, 31, class index]) and
    the observation noise of trial i from [seed, 53, class index, i], so every cell rebuilds
    exactly the paired trials of the old single loop; a stiffness cell runs its trials as one
    batch (one noise generator [seed, 7] across them), so trials are not split further. The
    stiffness settings are tuned inside the cells that need them (the generic setting by
    every cell: it is the warm-up of the sawing and DeepMPC cuts) and kept on the study while
    it lives, so the cells of a group, and of a run in one process, tune each setting once;
    a group is one class's cells. Each cell returns the settings it used as arrays, from which
    ``settings.json`` and the table's settings are written, also after a resume.
    """

    settings_class = CuttingControlSpec

    name = "cutting-control"

    def __init__(self, spec: CuttingControlSpec) -> None:
        self.spec = spec
        # Tuned settings and the loaded model, per process: (value, seconds it took).
        self._memo: dict[Any, Any] = {}

    def __getstate__(self) -> dict[str, Any]:  # a worker starts with nothing memoised
        return {"spec": self.spec, "_memo": {}}

    def spec_dict(self) -> dict[str, Any]:
        return self.spec.to_dict()

    def cells(self) -> list[Cell]:
        return [Cell(c, ctl) for c in self.spec.classes for ctl in self.spec.controllers]

    def groups(self, cells: Sequence[Cell]) -> list[list[Cell]]:
        by_class: dict[str, list[Cell]] = {}
        for cell in cells:
            by_class.setdefault(cell.material, []).append(cell)
        return list(by_class.values())

    def cell_label(self, cell: Cell) -> str:
        return cell.label

    def cell_inputs(self, cell: Cell) -> dict[str, Any]:
        # Every cell reads the generic setting, tuned on all classes, and its class's index.
        s = self.spec.to_dict()
        inputs = {k: s[k] for k in ("seed", "trials", "classes", "items_per_class", "grid")}
        inputs["max_seconds"] = s["max_seconds"]
        if cell.controller == "saw-guarded":
            inputs |= {"saw_pattern": SAW_PATTERN, "guard": SAW_GUARD.as_dict()}
        elif cell.controller.startswith("deepmpc"):
            inputs |= {"horizon": s["horizon"], "iterations_per_step": s["iterations_per_step"]}
            inputs |= self._mpc_settings(cell.controller)
        return inputs

    def data_checksum(self, cell: Cell) -> str:
        if not cell.controller.startswith("deepmpc") or self.spec.model is None:
            return ""
        with open(self.spec.model, "rb") as fh:  # the model's content, not its path
            return hashlib.file_digest(fh, "sha256").hexdigest()

    def _mpc_settings(self, controller: str) -> dict[str, Any]:
        if controller == "deepmpc":
            return {
                "cost": {**DEEPMPC_COST, **self.spec.cost},
                "guard": DEEPMPC_GUARD.as_dict(),
                "saw_starts": asdict(DEEPMPC_SAW_STARTS),
            }
        return {"cost": UNGUARDED_COST}

    def _once(self, key: Any, make: Callable[[], Any]) -> tuple[Any, float]:
        if key not in self._memo:
            start = time.perf_counter()
            value = make()
            self._memo[key] = (value, time.perf_counter() - start)
        return self._memo[key]

    def _tune_kw(self) -> dict[str, Any]:
        s = self.spec
        return {"items_per_class": s.items_per_class, "max_seconds": s.max_seconds, "grid": s.grid}

    def _generic(self) -> tuple[StiffnessParams, float]:
        classes, seed = list(self.spec.classes), self.spec.seed
        return self._once("generic", lambda: _tune_generic(classes, seed, self._tune_kw()))

    def _tuned(self, c: str) -> tuple[StiffnessParams, float]:
        classes, seed = list(self.spec.classes), self.spec.seed
        return self._once(("tuned", c), lambda: _tune_class(classes, c, seed, self._tune_kw()))

    def _cluster(self, c: str) -> tuple[StiffnessParams, int, float]:
        """The setting of ``c``'s category, the category, and the seconds its tuning took
        (0 where the category is ``c`` alone: its setting is the class's)."""
        classes = list(self.spec.classes)
        categories, _ = self._once(
            "categories", lambda: haptic_categories(classes, seed=self.spec.seed)
        )
        k = categories[c]
        members = [m for m in classes if categories[m] == k]
        if len(members) == 1:
            return self._tuned(c)[0], k, 0.0
        setting, seconds = self._once(
            ("category", k),
            lambda: _tune_category(members, k, self.spec.seed, self._tune_kw()),
        )
        return setting, k, seconds

    def _model(self) -> Any:
        def load_model() -> Any:
            from robomodel import load

            return load(Path(str(self.spec.model)))

        return self._once("model", load_model)[0]

    def run_cell(self, cell: Cell) -> CellOutput:
        s = self.spec
        ci = s.classes.index(cell.material)
        generic, generic_seconds = self._generic()
        arrays: dict[str, Any] = {
            "generic": generic.as_array(),
            "generic_tuning_seconds": np.array([generic_seconds]),
        }
        items, heights = _trial_items(cell.material, ci, s.seed, s.trials)
        if cell.controller in ("generic", "cluster", "tuned"):
            setting = generic
            if cell.controller == "tuned":
                setting, seconds = self._tuned(cell.material)
                arrays["tuning_seconds"] = np.array([seconds])
            elif cell.controller == "cluster":
                setting, k, seconds = self._cluster(cell.material)
                arrays["category"] = np.array([k])
                arrays["category_tuning_seconds"] = np.array([seconds])
            arrays["setting"] = setting.as_array()
            trials = _stiffness_trials(items, heights, setting, s.seed, s.max_seconds)
        else:
            trials = [self._cut(cell.controller, items, heights, ci, i, generic)
                      for i in range(s.trials)]  # fmt: skip
        records = [
            {"controller": cell.controller, "class": cell.material, "trial": i, "metric": m,
             "value": _stored(figures[m])}
            for i, figures in enumerate(trials)
            for m in METRICS
        ]  # fmt: skip
        return CellOutput(records, arrays)

    def _cut(
        self, controller: str, items: dict[str, np.ndarray], heights: np.ndarray, ci: int,
        i: int, warmup: StiffnessParams,
    ) -> dict[str, float]:  # fmt: skip
        """Trial ``i`` of a sawing or DeepMPC cell (each trial its own noise generator)."""
        s = self.spec
        one = {k: v[i : i + 1] for k, v in items.items()}
        h = float(heights[i])
        rng = np.random.default_rng([s.seed, 53, ci, i])  # the same noise for every controller
        if controller == "saw-guarded":
            return fixed_saw_cut(
                one, warmup, h, rng, **SAW_PATTERN, guard=SAW_GUARD, max_seconds=s.max_seconds
            )
        from robomodel.control.mpc import CuttingCost

        settings = self._mpc_settings(controller)
        cost = CuttingCost(**{"saw_center": 0.0, **settings["cost"]})
        guarded = controller == "deepmpc"
        opt = controller_registry.make(
            controller,
            model=self._model(),
            cost=cost,
            horizon=s.horizon,
            saw_starts=DEEPMPC_SAW_STARTS if guarded else None,
        )
        guard = DEEPMPC_GUARD if guarded else None
        return _planned_cut(opt, one, warmup, h, rng, s.iterations_per_step, s.max_seconds, guard)

    def settings(self, arrays: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
        """``settings.json``: the tuned settings from the cells' arrays (None where the cell
        that tunes one failed), the categories and the run's settings."""
        s = self.spec
        classes = list(s.classes)

        def of(c: str, ctl: str) -> dict[str, np.ndarray]:
            return arrays.get(Cell(c, ctl).label, {})

        generic = next((a["generic"].tolist() for a in arrays.values()), None)
        generic_s = next((float(a["generic_tuning_seconds"][0]) for a in arrays.values()), 0.0)
        tuned = {c: of(c, "tuned")["setting"].tolist() for c in classes if of(c, "tuned")}
        categories = {c: int(of(c, "cluster")["category"][0]) for c in classes
                      if of(c, "cluster")}  # fmt: skip
        # In order of category, as the tuning made them.
        in_order = sorted(categories, key=lambda c: (categories[c], classes.index(c)))
        cluster = {c: of(c, "cluster")["setting"].tolist() for c in in_order}
        seconds = generic_s + sum(float(of(c, "tuned")["tuning_seconds"][0]) for c in tuned)
        seconds += sum(
            {categories[c]: float(of(c, "cluster")["category_tuning_seconds"][0])
             for c in categories}.values()
        )  # fmt: skip
        mpc = s.model is not None
        return {
            "generic": generic,
            "tuned": tuned,
            "categories": categories,
            "cluster": cluster,
            "seed": s.seed,
            "trials": s.trials,
            "tuning_items_per_class": s.items_per_class,
            "tuning_seconds": seconds,
            "model": s.model,
            "guard": DEEPMPC_GUARD.as_dict(),
            "saw_guard": SAW_GUARD.as_dict(),
            "saw_pattern": SAW_PATTERN,
            "deepmpc": None if not mpc else {  # its guard is the "guard" above
                "horizon": s.horizon, "iterations_per_step": s.iterations_per_step,
                "cost": {**DEEPMPC_COST, **s.cost}, "saw_starts": asdict(DEEPMPC_SAW_STARTS),
            },
            "deepmpc-unguarded": None if not mpc else {
                "horizon": s.horizon, "iterations_per_step": s.iterations_per_step,
                "cost": UNGUARDED_COST,
            },
        }  # fmt: skip

    def write_outputs(
        self,
        records: list[dict[str, Any]],
        out: Path,
        arrays: dict[str, dict[str, np.ndarray]],
    ) -> None:
        s = self.spec
        plain = self.settings(arrays)
        write_json_atomic(out / "settings.json", plain)
        note = (
            f"{s.trials} trials per class (seed {s.seed}); stiffness settings tuned on "
            f"{s.items_per_class} other items per class (>= 90 % success); "
            + (f"DeepMPC from {Path(s.model).name}, horizon {s.horizon} steps, "
               f"{s.iterations_per_step} AdaGrad iterations per 10 ms step; deepmpc and "
               "saw-guarded through the 1 kHz guard, deepmpc-unguarded without it (the "
               "study's loop)."
               if s.model is not None else "DeepMPC skipped (no --model given).")
        )  # fmt: skip
        text = _table(records, s.controllers, s.classes, plain, note)
        write_markdown(out / "results.md", text)
        _figure(records, s.controllers, s.classes, out / "cutting_rate.png")


def run_cutting_control(
    out: Path,
    *,
    seed: int = 0,
    trials: int = 5,
    classes: Sequence[str] = CONTROL_CLASSES,
    model: Path | None = None,
    items_per_class: int = 5,
    horizon: int = 50,
    iterations_per_step: int = 12,
    cost: dict[str, float] | None = None,
    max_seconds: float = 15.0,
    grid: dict[str, tuple[float, ...]] = TUNING_GRID,
    progress: Callable[[str], None] | None = None,
    engine: Engine = "local",
    jobs: int = 1,
    resume: bool = True,
) -> list[dict[str, Any]]:
    """Tune the stiffness controllers, cut ``trials`` items of each class with every controller.

    Runs :class:`CuttingControlStudy` on the benchmark engine (resumable: a rerun on ``out``
    takes the finished cells from its store). Writes ``results.json`` (records: controller,
    class, trial, metric, value), ``results.md``, ``settings.json`` (the tuned stiffness
    settings and the haptic categories), ``cutting_rate.png`` and the engine's files.
    ``model``: a saved DeepMPC (``model.save``); None skips ``deepmpc`` and
    ``deepmpc-unguarded`` (``saw-guarded`` needs no model and always runs).
    ``cost``: :class:`~robomodel.control.mpc.CuttingCost` fields over :data:`DEEPMPC_COST`
    (the guarded ``deepmpc``'s).
    ``grid``: the stiffness candidates of the tuning (a smaller grid for quick checks).
    ``progress`` is told when the run starts and ends.
    Raises :class:`~robomodel.errors.RobomodelError` when a cell failed.
    """
    from robomodel.bench.engine import run

    spec = CuttingControlSpec(
        seed=seed,
        trials=trials,
        classes=tuple(classes),
        model=None if model is None else str(model),
        items_per_class=items_per_class,
        horizon=horizon,
        iterations_per_step=iterations_per_step,
        cost=dict(cost or {}),
        max_seconds=max_seconds,
        grid={k: tuple(v) for k, v in grid.items()},
    )
    say = progress or (lambda _msg: None)
    say("cutting-control: tuning and cutting")
    summary = run(
        CuttingControlStudy(spec), Path(out), engine=engine, jobs=jobs, resume=resume,
        show_progress=False,
    )  # fmt: skip
    say("cutting-control: done")
    if summary.failed:
        label, error = next(iter(summary.failed.items()))
        last = error.strip().splitlines()[-1] if error.strip() else "no traceback"
        raise RobomodelError(
            f"{len(summary.failed)} cutting-control cells failed (see {out}/cells); "
            f"the first, {label}: {last}"
        )
    return summary.records
