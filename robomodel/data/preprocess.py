"""Preprocessing of a learned-IK data set: statistics, scalers, duplicates, splits, curricula.

Every transform here can be undone: :func:`column_statistics` records each
column's min, max, absolute max, mean, median, std and quartiles, and
:func:`write_statistics` saves them as YAML beside the data, so a scaled
prediction can be mapped back without the fitted scaler object
(:func:`affine_from_statistics` rebuilds any scaler as ``(x - center) / scale``).

A curriculum orders the training targets by their distance from an anchor (the
shoulder) and cuts them into K nested parts, easy (near) to hard (far):

    part_i = {n : d_n <= d_min + (i / K) (d_max - d_min)}    (mode "distance")
    part_i = the round(i N / K) samples nearest the anchor     (mode "count")

Examples
--------
>>> import numpy as np
>>> X = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [0.0, 0.0, 4.0]])
>>> [part.tolist() for part in curriculum(X, np.zeros(3), 2, mode="count")]
[[1, 2], [1, 2, 0, 3]]
"""

from __future__ import annotations

import math
import tokenize
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from sklearn.preprocessing import (
    FunctionTransformer,
    MaxAbsScaler,
    MinMaxScaler,
    RobustScaler,
    StandardScaler,
)

from robomodel.errors import ConfigError, DataError
from robomodel.files import atomic_write

__all__ = [
    "PARTS",
    "SCALERS",
    "STATISTICS",
    "affine_from_statistics",
    "column_statistics",
    "curriculum",
    "load_split",
    "make_scaler",
    "read_index_array",
    "read_split_array",
    "read_statistics",
    "remove_input_duplicates",
    "save_split",
    "split",
    "write_statistics",
]

STATISTICS: tuple[str, ...] = ("min", "max", "abs_max", "mean", "median", "std", "q1", "q3")
SCALERS: tuple[str, ...] = ("none", "standard", "minmax", "maxabs", "robust")
PARTS: tuple[str, ...] = ("train", "validation", "test")
Split = dict[str, tuple[np.ndarray, np.ndarray]]


def _as_2d(array: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(array, dtype=np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or len(array) == 0:
        raise DataError(f"{name} must be a non-empty (N, k) array, got shape {array.shape}")
    return array


# ---------------------------------------------------------------------- statistics


def column_statistics(array: np.ndarray, names: Sequence[str]) -> dict[str, dict[str, float]]:
    """Per-column statistics of an (N, k) array, keyed by column name.

    ``std`` is the population standard deviation (ddof 0) and ``q1``/``q3`` the
    linearly interpolated 25th/75th percentiles: the quantities scikit-learn's
    StandardScaler and RobustScaler fit, so the saved file reproduces them.
    """
    array = _as_2d(array, "array")
    names = list(names)
    if len(names) != array.shape[1] or len(set(names)) != len(names):
        raise ConfigError(f"need {array.shape[1]} distinct column names, got {names}")
    columns = {
        "min": array.min(axis=0),
        "max": array.max(axis=0),
        "abs_max": np.abs(array).max(axis=0),
        "mean": array.mean(axis=0),
        "median": np.median(array, axis=0),
        "std": array.std(axis=0),
        "q1": np.percentile(array, 25.0, axis=0),
        "q3": np.percentile(array, 75.0, axis=0),
    }
    return {
        name: {stat: float(columns[stat][j]) for stat in STATISTICS} for j, name in enumerate(names)
    }


def write_statistics(stats: dict[str, dict[str, float]], path: str | Path) -> Path:
    """Write :func:`column_statistics` output as YAML, atomically; returns the path.

    PyYAML writes floats by ``repr``, the shortest string that reads back to the
    same double, so the round trip is exact.
    """
    path = Path(path)
    plain = {str(name): {k: float(v) for k, v in col.items()} for name, col in stats.items()}
    text = yaml.safe_dump(plain, sort_keys=False, default_flow_style=False)
    with atomic_write(path) as handle:
        handle.write(text.encode("utf-8"))
    return path


def read_statistics(path: str | Path) -> dict[str, dict[str, float]]:
    """Read a statistics YAML written by :func:`write_statistics`, validated."""
    path = Path(path)
    try:
        loaded = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError("statistics file not found", file=path) from None
    except yaml.YAMLError as error:
        raise DataError(f"not valid YAML: {error}", file=path) from None
    if not isinstance(loaded, dict) or not loaded:
        raise DataError("statistics must be a mapping of column name to statistics", file=path)
    stats: dict[str, dict[str, float]] = {}
    for name, column in loaded.items():
        if not isinstance(column, dict) or set(column) != set(STATISTICS):
            message = f"column statistics must have exactly {STATISTICS}"
            raise DataError(message, file=path, field=str(name))
        try:
            stats[str(name)] = {stat: float(column[stat]) for stat in STATISTICS}
        except (TypeError, ValueError):
            raise DataError("statistics must be numbers", file=path, field=str(name)) from None
    return stats


# ---------------------------------------------------------------------- scalers


def make_scaler(kind: str) -> Any:
    """An unfitted scikit-learn transformer: none / standard / minmax / maxabs / robust.

    ``"robust"`` centres on the median and divides by the interquartile range
    (25th to 75th percentile); ``"none"`` is the identity.
    """
    if kind == "none":
        return FunctionTransformer(None, inverse_func=None, validate=True)
    if kind == "standard":
        return StandardScaler()
    if kind == "minmax":
        return MinMaxScaler()
    if kind == "maxabs":
        return MaxAbsScaler()
    if kind == "robust":
        return RobustScaler(quantile_range=(25.0, 75.0))
    raise ConfigError(f"unknown scaler {kind!r}; expected one of {SCALERS}")


def affine_from_statistics(
    kind: str, stats: dict[str, dict[str, float]], names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """``(center, scale)`` with ``scaled = (x - center) / scale``, as the fitted scaler does.

    Rebuilds the transform of :func:`make_scaler` from saved statistics, so it
    can be inverted (``x = scaled * scale + center``) without the scaler object.
    A zero spread gives scale 1, as in scikit-learn.
    """
    if kind not in SCALERS:
        raise ConfigError(f"unknown scaler {kind!r}; expected one of {SCALERS}")
    missing = [name for name in names if name not in stats]
    if missing:
        raise ConfigError(f"no statistics for columns {missing}")
    col = {s: np.array([stats[name][s] for name in names], dtype=np.float64) for s in STATISTICS}
    zeros = np.zeros(len(names))
    center, scale = {
        "none": (zeros, np.ones(len(names))),
        "standard": (col["mean"], col["std"]),
        "minmax": (col["min"], col["max"] - col["min"]),
        "maxabs": (zeros, col["abs_max"]),
        "robust": (col["median"], col["q3"] - col["q1"]),
    }[kind]
    # scikit-learn's rule for constant columns: leave them unscaled.
    scale = np.where(scale < 10 * np.finfo(np.float64).eps, 1.0, scale)
    return center, scale


# ---------------------------------------------------------------------- duplicates and splits


def _check_pairs(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X, Y = _as_2d(X, "X"), _as_2d(Y, "Y")
    if len(X) != len(Y):
        raise DataError(f"X has {len(X)} rows but Y has {len(Y)}")
    return X, Y


def remove_input_duplicates(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Drop the rows whose input row equals an earlier one exactly; keep the first.

    Returns ``(X, Y, n_removed)`` in the original order. A repeated input with
    different targets would teach the mean of its targets, which for IK (many
    joint solutions of one pose) is no solution at all.
    """
    X, Y = _check_pairs(X, Y)
    # + 0.0 turns -0.0 into 0.0, which compare equal but differ in bytes.
    _, first = np.unique(X + 0.0, axis=0, return_index=True)
    keep = np.sort(first)
    return X[keep], Y[keep], len(X) - len(keep)


def split(
    X: np.ndarray,
    Y: np.ndarray,
    fractions: Sequence[float] = (0.7, 0.2, 0.1),
    seed: int = 0,
) -> Split:
    """Shuffle by a seeded permutation and cut into train / validation / test.

    Part sizes are ``round(N * cumsum(fractions))`` differences, so they add up
    to N exactly. Returns ``{"train": (X, Y), "validation": (X, Y), "test": (X, Y)}``.
    """
    X, Y = _check_pairs(X, Y)
    fractions = np.asarray(fractions, dtype=np.float64)
    if fractions.shape != (3,) or (fractions < 0).any() or abs(fractions.sum() - 1.0) > 1e-9:
        raise ConfigError(
            f"fractions must be three non-negative numbers summing to 1, got {fractions.tolist()}"
        )
    order = np.random.default_rng(seed).permutation(len(X))
    cuts = np.rint(np.cumsum(fractions)[:2] * len(X)).astype(int)
    parts = np.split(order, cuts)
    return {name: (X[idx], Y[idx]) for name, idx in zip(PARTS, parts, strict=True)}


def save_split(parts: Split, folder: str | Path) -> Path:
    """Write ``X_<part>.npy`` and ``Y_<part>.npy`` for train, validation and test."""
    folder = Path(folder)
    if set(parts) != set(PARTS):
        raise ConfigError(f"a split has the parts {PARTS}, got {sorted(parts)}")
    for name in PARTS:
        for letter, array in zip("XY", parts[name], strict=True):
            data = np.asarray(array, dtype=np.float64)
            with atomic_write(folder / f"{letter}_{name}.npy") as handle:
                np.save(handle, data)
    return folder


def read_index_array(path: Path, size: int) -> np.ndarray:
    """One 1-D array of row indices below ``size`` (a curriculum part), read like a split file."""
    array = read_split_array(path, ndim=1)
    if not np.all((array >= 0) & (array < size) & (array == np.floor(array))):
        raise DataError(f"expected row indices from 0 to {size - 1}", file=path)
    return array.astype(np.int64)


def read_split_array(path: Path, ndim: int = 2) -> np.ndarray:
    """One (N, k) float64 array of a split file: no pickle, no forged shape, finite.

    The ``.npy`` header is read first and its claim (shape times item size) is
    checked against the bytes the file holds, so a 100-byte file claiming 10^12
    rows is refused before numpy would allocate for it.
    """
    try:
        with path.open("rb") as fh:
            version = np.lib.format.read_magic(fh)
            if version not in ((1, 0), (2, 0)):
                raise ValueError(f".npy format version {version} is not supported")
            read_header = {
                (1, 0): np.lib.format.read_array_header_1_0,
                (2, 0): np.lib.format.read_array_header_2_0,
            }[version]
            shape, _, dtype = read_header(fh)
            if dtype.kind not in "biuf" or len(shape) != ndim:
                raise DataError(
                    f"expected a {ndim}-D array of real numbers, got {dtype} of shape {shape}",
                    file=path,
                )
            held = path.stat().st_size - fh.tell()
            if min(shape) < 0 or math.prod(shape) * dtype.itemsize > held:
                raise DataError(
                    f"the array claims shape {shape} of {dtype}, more than the file's "
                    f"{held} data bytes hold",
                    file=path,
                )
            fh.seek(0)
            array = np.lib.format.read_array(fh, allow_pickle=False)
    except FileNotFoundError:
        raise DataError("split file not found", file=path) from None
    except (ValueError, OSError, EOFError, SyntaxError, tokenize.TokenError) as error:
        # TokenError, SyntaxError: numpy's tokenizer on a garbled header.
        raise DataError(f"not a plain .npy array: {error}", file=path) from None
    bad = ~np.isfinite(array).all(axis=tuple(range(1, array.ndim)))
    if bad.any():
        raise DataError("non-finite value", file=path, row=int(np.argmax(bad)))
    return np.asarray(array, dtype=np.float64)


def load_split(folder: str | Path) -> Split:
    """Read the six ``.npy`` files of :func:`save_split` (no pickles, shapes checked)."""
    folder = Path(folder)
    parts: Split = {}
    for name in PARTS:
        X, Y = (read_split_array(folder / f"{letter}_{name}.npy") for letter in "XY")
        if len(X) != len(Y):
            raise DataError(f"X and Y of {name!r} have different lengths", file=folder)
        parts[name] = (X, Y)
    return parts


# ---------------------------------------------------------------------- curricula


def curriculum(
    positions: np.ndarray, anchor: np.ndarray, k: int, mode: str = "distance"
) -> list[np.ndarray]:
    """K nested index sets of the samples, nearest the anchor first; the last is all.

    Parameters
    ----------
    positions
        (N, 3) target positions (or (N, >=3), whose first three columns are used).
    anchor
        (3,) the point distances are measured from (the shoulder link).
    k
        Number of parts, >= 1.
    mode
        ``"distance"``: part i holds the samples within ``d_min + i (d_max - d_min) / k``
        of the anchor (equal distance steps); ``"count"``: the ``round(i N / k)``
        nearest samples (equal counts; k <= N).

    Returns
    -------
    list of numpy.ndarray
        Index arrays, each sorted by increasing distance, so part i is a prefix
        of part i + 1.
    """
    positions = _as_2d(positions, "positions")
    if positions.shape[1] < 3:
        raise DataError(f"positions need 3 columns, got shape {positions.shape}")
    anchor = np.asarray(anchor, dtype=np.float64).reshape(-1)
    if anchor.shape != (3,):
        raise DataError(f"anchor must be a 3-vector, got shape {anchor.shape}")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise ConfigError(f"the number of curriculum parts must be an integer >= 1, got {k!r}")
    n = len(positions)
    distance = np.linalg.norm(positions[:, :3] - anchor, axis=1)
    order = np.argsort(distance, kind="stable")
    if mode == "distance":
        sorted_distance = distance[order]
        low, high = sorted_distance[0], sorted_distance[-1]
        steps = low + np.arange(1, k) / k * (high - low)
        sizes = np.searchsorted(sorted_distance, steps, side="right").tolist()
    elif mode == "count":
        if k > n:
            raise ConfigError(f"{k} equal-count parts of {n} samples would leave some empty")
        sizes = np.rint(np.arange(1, k) * n / k).astype(int).tolist()
    else:
        raise ConfigError(f"unknown curriculum mode {mode!r}; expected 'distance' or 'count'")
    # The last part is the whole set, whatever rounding did to the last step.
    return [order[:size] for size in [*sizes, n]]
