"""Cutting data like the DeepMPC study's: stiffness-controlled cuts of 20 materials at 100 Hz.

Three settings (section VII-A of the study), all with the fixed-trajectory
stiffness controller of :mod:`robomodel.control.stiffness` and a 4 cm
sawing range:

- ``fixed``: one parameter set for every class (:data:`FIXED`);
- ``tuned``: for :data:`TUNED_CLASSES` (8 of the 20), the class's tuned
  setting: the fastest of a grid (:data:`TUNING_GRID`) that succeeds on at
  least 90 % of seeded items of the class (:func:`tune_stiffness`; it stands in
  for the study's human tuning);
- ``random``: cutting rate, sawing speed and both stiffnesses drawn uniformly
  from :data:`RANDOM_RANGES` anew at every stroke of the knife.

Each cut starts with the knife 0.5 to 2 cm above the item and ends 0.3 s after
the blade reaches the board, or after ``max_seconds``. Physics runs at 1 kHz;
a cut is recorded at 100 Hz as positions ``X[k]`` (noisy, m) and forces
``U[k]`` (N), the mean force over the 10 ms that end at ``X[k]`` (the pairing
of :mod:`robomodel.models.sequence`). All cuts run in one vectorised batch.

:func:`collect_cuts` returns a :class:`CuttingData`; :meth:`CuttingData.save`
writes an ``.npz`` (no pickle) and a JSON note of the settings beside it;
:func:`load_cuts` reads it back and raises :class:`~robomodel.errors.DataError`
on a bad file.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.control.stiffness import StiffnessCutter, StiffnessParams
from robomodel.envs.cutting import (
    CONSTANTS,
    MATERIALS,
    PROPERTY_NAMES,
    SUBSTEPS,
    CuttingPhysics,
    sample_items,
)
from robomodel.errors import ConfigError, DataError

__all__ = [
    "FIXED",
    "RANDOM_RANGES",
    "SETTINGS",
    "SPLITS",
    "SUCCESS",
    "TUNED_CLASSES",
    "TUNING_GRID",
    "CutResult",
    "CuttingData",
    "collect_cuts",
    "load_cuts",
    "run_stiffness",
    "tune_stiffness",
]

SETTINGS = ("fixed", "tuned", "random")
SPLITS = ("train", "val", "test")
FIXED = StiffnessParams(cut_rate=0.015, saw_speed=0.05, kx=500.0, kz=500.0)
"""The fixed setting: 1.5 cm/s down, 5 cm/s sawing, 500 N/m on both axes."""
TUNED_CLASSES = ("butter", "tomato", "cucumber", "cheddar", "lemon", "potato", "carrot", "apple")
"""The 8 classes with a tuned setting (the study tuned 8 of its 20)."""
RANDOM_RANGES: dict[str, tuple[float, float]] = {
    "cut_rate": (0.005, 0.06),
    "saw_speed": (0.0, 0.15),
    "kx": (150.0, 800.0),
    "kz": (150.0, 800.0),
}
"""Uniform ranges of the random setting, drawn per stroke (m/s, m/s, N/m, N/m)."""
TUNING_GRID: dict[str, tuple[float, ...]] = {
    "cut_rate": (0.005, 0.01, 0.015, 0.02, 0.03, 0.045, 0.06),
    "saw_speed": (0.04, 0.08, 0.12),
    "stiffness": (200.0, 400.0, 600.0, 800.0),
}
"""Candidates of :func:`tune_stiffness` (kx = kz = stiffness)."""
SUCCESS: dict[str, float] = {"max_seconds": 15.0, "max_impact_speed": 0.1, "max_excursion": 0.03}
"""A cut succeeds when it reaches the board within ``max_seconds``, hits the board no faster
than ``max_impact_speed`` (m/s, a slam would damage the board or knife), the blade never
leaves ``max_excursion`` (m) of the sawing range's centre (the tip would leave the item) and
the item did not split or crush (:attr:`~robomodel.envs.cutting.CuttingPhysics.split`)."""
SAW_RANGE = 0.04
TAIL_SECONDS = 0.3


@dataclass
class CutResult:
    """What :func:`run_stiffness` returns for B cuts (arrays of shape (B, ...))."""

    X: list[np.ndarray]
    U: list[np.ndarray]
    done: np.ndarray
    seconds: np.ndarray
    depth: np.ndarray
    impact_speed: np.ndarray
    excursion: np.ndarray
    contact_time: np.ndarray
    split: np.ndarray

    @property
    def cut_rate(self) -> np.ndarray:
        """(B,) vertical distance cut / time from first contact to the board (or to the end)."""
        return self.depth / np.maximum(self.seconds - self.contact_time, 1e-9)

    def success(self, criteria: dict[str, float] = SUCCESS) -> np.ndarray:
        """(B,) whether each cut met :data:`SUCCESS`."""
        return (
            self.done
            & (self.seconds <= criteria["max_seconds"] + 1e-9)
            & (np.nan_to_num(self.impact_speed, nan=np.inf) <= criteria["max_impact_speed"])
            & (self.excursion <= criteria["max_excursion"])
            & ~self.split
        )


def _draw(ranges: dict[str, tuple[float, float]], n: int, rng: np.random.Generator) -> np.ndarray:
    lo = np.array([ranges[k][0] for k in ("cut_rate", "saw_speed", "kx", "kz")])
    hi = np.array([ranges[k][1] for k in ("cut_rate", "saw_speed", "kx", "kz")])
    return lo + (hi - lo) * rng.random((n, 4))


def run_stiffness(
    items: dict[str, np.ndarray],
    params: np.ndarray,
    rng: np.random.Generator,
    *,
    randomise: np.ndarray | None = None,
    start_height: np.ndarray | float = 0.01,
    max_seconds: float = 15.0,
    record: bool = True,
) -> CutResult:
    """Cut B items with stiffness cutters at 1 kHz; record at 100 Hz.

    Parameters
    ----------
    items
        Hidden properties of B items (:func:`~robomodel.envs.cutting.sample_items`).
    params
        (B, 4) initial [cut_rate, saw_speed, kx, kz].
    rng
        Source of the observation noise and the per-stroke draws.
    randomise
        (B,) bool: draw new parameters from :data:`RANDOM_RANGES` at every stroke's end.
    start_height
        Knife height above the item at the start (m), scalar or (B,).
    max_seconds
        Longest cut (s).
    record
        Keep the 100 Hz positions and forces (False saves memory when only rates matter).
    """
    b = len(items["thickness"])
    params = np.array(params, dtype=np.float64).reshape(b, 4)
    randomise = np.zeros(b, bool) if randomise is None else np.asarray(randomise, bool)
    start = np.zeros((b, 2))
    start[:, 1] = np.broadcast_to(np.asarray(start_height, dtype=np.float64), (b,))
    physics = CuttingPhysics(items, start)
    # The desired trajectory ends 5 cm below the board: the stiffness force keeps growing.
    cutter = StiffnessCutter(
        params, start, -items["thickness"] - 0.05, saw_range=SAW_RANGE, mass=CONSTANTS["mass"]
    )
    n_obs = round(max_seconds * CONSTANTS["obs_rate"])
    noise = CONSTANTS["position_noise"]
    xs = np.zeros((n_obs, b, 2)) if record else None
    us = np.zeros((n_obs, b, 2)) if record else None
    end = np.full(b, n_obs)
    done_at = np.full(b, np.nan)
    contact = np.full(b, np.nan)
    excursion = np.zeros(b)
    tail = round(TAIL_SECONDS * CONSTANTS["obs_rate"])
    for k in range(n_obs):
        force_sum = np.zeros((b, 2))
        for _ in range(SUBSTEPS):
            force, ended = cutter.step(physics.pos, physics.vel)
            redraw = ended & randomise
            if redraw.any():
                cutter.set_params(redraw, _draw(RANDOM_RANGES, int(redraw.sum()), rng))
            physics.step(force)
            force_sum += physics.force
        t = (k + 1) / CONSTANTS["obs_rate"]
        pos = physics.pos
        contact = np.where(np.isnan(contact) & (pos[:, 1] < 0), t, contact)
        newly = np.isnan(done_at) & physics.done
        done_at = np.where(newly, t, done_at)
        end = np.where(newly, np.minimum(k + 1 + tail, n_obs), end)
        excursion = np.maximum(excursion, np.abs(pos[:, 0] - cutter.centre))
        if record:
            xs[k] = pos + noise * rng.standard_normal((b, 2))
            us[k] = force_sum / SUBSTEPS
        if np.all(end <= k + 1):
            break
    n_run = k + 1
    done = ~np.isnan(done_at)
    seconds = np.where(done, done_at, n_run / CONSTANTS["obs_rate"])
    contact = np.where(np.isnan(contact), seconds, contact)
    X: list[np.ndarray] = []
    U: list[np.ndarray] = []
    if record:
        for i in range(b):
            stop = min(int(end[i]), n_run)
            X.append(np.ascontiguousarray(xs[:stop, i]))
            U.append(np.ascontiguousarray(us[:stop, i]))
    return CutResult(
        X=X,
        U=U,
        done=done,
        seconds=seconds,
        depth=-physics.front,
        impact_speed=physics.impact_speed,
        excursion=excursion,
        contact_time=contact,
        split=physics.split.copy(),
    )


def tune_stiffness(
    classes: Sequence[str],
    *,
    items_per_class: int = 10,
    grid: dict[str, tuple[float, ...]] = TUNING_GRID,
    min_success: float = 0.9,
    seed: int = 0,
    max_seconds: float = 15.0,
) -> tuple[StiffnessParams, dict[str, Any]]:
    """The fastest grid setting that succeeds on ``min_success`` of the items of every class.

    Every candidate runs on the same seeded items (``items_per_class`` of each
    class). "Fastest" is the highest mean cutting rate over those items.
    Returns the setting and a summary (rate and success of every candidate).
    Raises ConfigError when no candidate succeeds often enough.
    """
    if items_per_class < 1 or not 0 < min_success <= 1:
        raise ConfigError("items_per_class >= 1 and 0 < min_success <= 1")
    names = [c for c in classes for _ in range(items_per_class)]
    rng = np.random.default_rng(seed)
    items = sample_items(names, rng)
    cands = [
        (r, v, k, k) for r in grid["cut_rate"] for v in grid["saw_speed"] for k in grid["stiffness"]
    ]
    n, m = len(names), len(cands)
    tiled = {key: np.tile(value, m) for key, value in items.items()}
    params = np.repeat(np.array(cands, dtype=np.float64), n, axis=0)
    res = run_stiffness(
        tiled, params, np.random.default_rng(seed + 1), max_seconds=max_seconds, record=False
    )
    ok = res.success(dict(SUCCESS, max_seconds=max_seconds)).reshape(m, len(classes), -1)
    rate = res.cut_rate.reshape(m, -1).mean(axis=1)
    feasible = (ok.mean(axis=2) >= min_success).all(axis=1)
    table = [
        {"params": list(c), "mean_rate": float(rate[j]), "success": float(ok[j].mean())}
        for j, c in enumerate(cands)
    ]
    if not feasible.any():
        raise ConfigError(
            f"no stiffness setting of the grid succeeds on {min_success:.0%} of {list(classes)}"
        )
    best = int(np.argmax(np.where(feasible, rate, -np.inf)))
    return StiffnessParams(*cands[best]), {"candidates": table, "best": best}


@dataclass
class CuttingData:
    """Cuts with their class, setting and split.

    Attributes
    ----------
    X, U
        One (T_i, 2) position (m) and force (N) array per cut, 100 Hz.
    material
        (n,) index into ``classes``.
    setting
        (n,) index into :data:`SETTINGS`.
    split
        (n,) index into :data:`SPLITS`.
    properties
        (n, len(PROPERTY_NAMES)) hidden properties of each item (for analysis only).
    params
        (n, 4) initial stiffness parameters [cut_rate, saw_speed, kx, kz].
    classes
        Names of the material classes.
    note
        The settings the data was made with (what the JSON note holds).
    """

    X: list[np.ndarray]
    U: list[np.ndarray]
    material: np.ndarray
    setting: np.ndarray
    split: np.ndarray
    properties: np.ndarray
    params: np.ndarray
    classes: tuple[str, ...]
    note: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.X)

    def cuts(self, split: str) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
        """The positions, forces and class indices of one split (``train``, ``val``, ``test``)."""
        if split not in SPLITS:
            raise ConfigError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
        idx = np.flatnonzero(self.split == SPLITS.index(split))
        return [self.X[i] for i in idx], [self.U[i] for i in idx], self.material[idx]

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz, no pickle) and ``path`` with suffix ``.json`` (the note)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        lengths = np.array([len(x) for x in self.X], dtype=np.int64)
        np.savez_compressed(
            path,
            X=np.concatenate(self.X),
            U=np.concatenate(self.U),
            offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            material=self.material.astype(np.int64),
            setting=self.setting.astype(np.int64),
            split=self.split.astype(np.int64),
            properties=self.properties,
            params=self.params,
            classes=np.array(self.classes, dtype=str),
            property_names=np.array(PROPERTY_NAMES, dtype=str),
        )
        note = path.with_suffix(".json")
        note.write_text(json.dumps(self.note, indent=1) + "\n")
        return path


def collect_cuts(
    cuts_per_class: int = 75,
    *,
    seed: int = 0,
    classes: Sequence[str] | None = None,
    tuned_classes: Sequence[str] = TUNED_CLASSES,
    fractions: tuple[float, float, float] = (0.7, 0.1, 0.2),
    max_seconds: float = 15.0,
    tuned: dict[str, StiffnessParams] | None = None,
) -> CuttingData:
    """Collect ``cuts_per_class`` cuts of each class in the three settings, split by class.

    Per class: a quarter of the cuts (rounded) in the ``fixed`` setting, a
    quarter ``tuned`` for the tuned classes, the rest ``random``. Each class's
    cuts are shuffled (seeded) and split by ``fractions`` (train, val, test),
    so every split holds the same share of every class.

    Parameters
    ----------
    cuts_per_class
        Cuts per class (75 x 20 = 1,500, the study's 1,488 rounded).
    seed
        Seeds the items, noise, random settings, tuning and splits.
    classes
        Material classes (default: all 20 of :data:`~robomodel.envs.cutting.MATERIALS`).
    tuned_classes
        Classes with a tuned setting (a subset of ``classes``).
    fractions
        Train, validation and test fractions (sum 1).
    max_seconds
        Longest cut (s).
    tuned
        Tuned settings per class; by default :func:`tune_stiffness` on 10 items each.
    """
    classes = tuple(MATERIALS) if classes is None else tuple(classes)
    for c in (*classes, *tuned_classes):
        if c not in MATERIALS:
            raise ConfigError(f"unknown material {c!r}; known: {', '.join(MATERIALS)}")
    if not set(tuned_classes) <= set(classes):
        raise ConfigError("tuned_classes must be a subset of classes")
    if cuts_per_class < 4:
        raise ConfigError(f"cuts_per_class must be >= 4, got {cuts_per_class}")
    if len(fractions) != 3 or min(fractions) < 0 or abs(sum(fractions) - 1) > 1e-9:
        raise ConfigError(f"fractions must be three non-negative numbers summing to 1: {fractions}")
    rng = np.random.default_rng(seed)
    if tuned is None:
        tuned = {
            c: tune_stiffness([c], seed=seed + 100 + i, max_seconds=max_seconds)[0]
            for i, c in enumerate(tuned_classes)
        }
    material, setting, params = [], [], []
    for ci, c in enumerate(classes):
        n_fixed = cuts_per_class // 4
        n_tuned = cuts_per_class // 4 if c in tuned_classes else 0
        n_random = cuts_per_class - n_fixed - n_tuned
        material += [ci] * cuts_per_class
        setting += [0] * n_fixed + [1] * n_tuned + [2] * n_random
        params += [FIXED.as_array()] * n_fixed
        params += [tuned[c].as_array()] * n_tuned if n_tuned else []
        params += list(_draw(RANDOM_RANGES, n_random, rng))
    material_a = np.array(material, dtype=np.int64)
    setting_a = np.array(setting, dtype=np.int64)
    params_a = np.array(params, dtype=np.float64)
    items = sample_items([classes[i] for i in material_a], rng)
    start_height = rng.uniform(0.005, 0.02, len(material_a))
    res = run_stiffness(
        items,
        params_a,
        rng,
        randomise=setting_a == 2,
        start_height=start_height,
        max_seconds=max_seconds,
    )
    split = np.zeros(len(material_a), dtype=np.int64)
    for ci in range(len(classes)):
        idx = rng.permutation(np.flatnonzero(material_a == ci))
        n_train = round(fractions[0] * len(idx))
        n_val = round(fractions[1] * len(idx))
        split[idx[n_train : n_train + n_val]] = 1
        split[idx[n_train + n_val :]] = 2
    props = np.stack([items[p] for p in PROPERTY_NAMES], axis=1)
    note = {
        "kind": "cutting",
        "seed": seed,
        "cuts_per_class": cuts_per_class,
        "classes": list(classes),
        "tuned_classes": list(tuned_classes),
        "fractions": list(fractions),
        "max_seconds": max_seconds,
        "fixed": FIXED.as_array().tolist(),
        "tuned": {c: p.as_array().tolist() for c, p in tuned.items()},
        "random_ranges": {k: list(v) for k, v in RANDOM_RANGES.items()},
        "saw_range_m": SAW_RANGE,
        "params_order": ["cut_rate", "saw_speed", "kx", "kz"],
        "constants": CONSTANTS,
        "completed": int(res.done.sum()),
        "steps": int(sum(len(x) for x in res.X)),
    }
    return CuttingData(
        X=res.X,
        U=res.U,
        material=material_a,
        setting=setting_a,
        split=split,
        properties=props,
        params=params_a,
        classes=classes,
        note=note,
    )


_FIELDS = ("X", "U", "offsets", "material", "setting", "split", "properties", "params", "classes")


def load_cuts(path: str | Path) -> CuttingData:
    """Read a file of :meth:`CuttingData.save`; DataError naming the file and field if bad.

    The archive is read by :func:`robomodel.archive.read_npz` (no pickle, bounded
    inflation); every array is checked for its dtype, shape and finiteness, and the
    JSON note beside it (optional) must be a JSON object.
    """
    from robomodel.archive import read_npz

    path = Path(path)
    if not path.is_file():
        raise DataError("no such file", file=path)
    archive = read_npz(path)
    for name in _FIELDS:
        if name not in archive:
            raise DataError("missing array", file=path, field=name)
    a = {name: archive[name] for name in _FIELDS}

    def numeric(
        name: str, kinds: str, shape: tuple[int | None, ...], finite: bool = True
    ) -> np.ndarray:
        v = a[name]
        if v.dtype.kind not in kinds or v.ndim != len(shape):
            raise DataError(
                f"expected {shape} of kind {kinds!r}, got {v.dtype} {v.shape}",
                file=path,
                field=name,
            )
        pairs = zip(v.shape, shape, strict=True)
        if any(want is not None and got != want for got, want in pairs):
            raise DataError(f"expected shape {shape}, got {v.shape}", file=path, field=name)
        if not (finite and v.size):
            return v
        bad = ~np.isfinite(v).reshape(len(v), -1).all(axis=1)
        if bad.any():
            raise DataError("non-finite value", file=path, field=name, row=int(np.argmax(bad)))
        return v

    offsets = numeric("offsets", "i", (None,))  # signed: a falling uint diff wraps round
    n = len(offsets) - 1
    total = len(a["X"]) if a["X"].ndim else 0
    for name in ("X", "U"):
        numeric(name, "biuf", (total, 2))
    if n < 1 or offsets[0] != 0 or offsets[-1] != total or np.any(np.diff(offsets) < 1):
        raise DataError(
            "offsets must rise from 0 to the number of steps", file=path, field="offsets"
        )
    if a["classes"].dtype.kind != "U" or a["classes"].ndim != 1 or not len(a["classes"]):
        raise DataError("expected a list of class names", file=path, field="classes")
    classes = tuple(str(c) for c in a["classes"])
    for name, limit in (("material", len(classes)), ("setting", len(SETTINGS)), ("split", 3)):
        v = numeric(name, "iu", (n,))
        if np.any((v < 0) | (v >= limit)):
            row = int(np.argmax((v < 0) | (v >= limit)))
            raise DataError(f"index outside 0..{limit - 1}", file=path, field=name, row=row)
    numeric("params", "biuf", (n, 4))
    numeric("properties", "biuf", (n, None), finite=False)  # +inf: never splits
    note_path = path.with_suffix(".json")
    note: Any = {}
    if note_path.exists():
        try:
            note = json.loads(note_path.read_bytes())
        except (ValueError, RecursionError) as err:  # bad JSON or UTF-8, nesting too deep
            raise DataError(f"the note is not valid JSON: {err}", file=note_path) from err
        if not isinstance(note, dict):
            raise DataError("the note is not a JSON object", file=note_path)
    X, U = (np.asarray(a[name], dtype=np.float64) for name in ("X", "U"))
    return CuttingData(
        X=[X[offsets[i] : offsets[i + 1]] for i in range(n)],
        U=[U[offsets[i] : offsets[i + 1]] for i in range(n)],
        material=a["material"],
        setting=a["setting"],
        split=a["split"],
        properties=np.asarray(a["properties"], dtype=np.float64),
        params=np.asarray(a["params"], dtype=np.float64),
        classes=classes,
        note=note,
    )
