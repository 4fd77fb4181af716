"""Saving and loading fitted learners and models without pickle.

A saved model is one ``.npz`` archive: every array of the object tree is an
entry, and the entry ``__header__`` is a JSON document (UTF-8 bytes) with the
class, the robomodel version, the hyperparameters, caller-given metadata
(data checksum, feature layout) and the object tree with references to the
arrays.

A model file may come from a stranger, so loading trusts nothing in it:

* it builds only classes on an explicit registry: every :class:`Saveable`
  subclass, the helper classes robomodel marks with :func:`register`, and a
  short list of scikit-learn estimators by exact qualified name. A name is
  looked up, never imported or followed attribute by attribute, so no other
  object of any module can be reached;
* every attribute it restores is plain data (arrays of numbers or strings,
  numbers, strings, lists, dicts, NumPy generators and dtypes, SciPy sparse
  matrices, registered objects); arrays are read by
  :func:`robomodel.archive.read_npz` (no pickle, bounded inflation);
* the header is at most :data:`MAX_HEADER_BYTES` and nests at most
  :data:`MAX_DEPTH` levels, so a crafted file cannot exhaust memory or the
  stack.

The SHA-256 in the header detects a corrupted or truncated file; it is not
keyed, so it does not detect forgery: the safety above never rests on it. A
lab that shares models can sign them: with a key (``key=`` or the
environment variable ``ROBOMODEL_MODEL_KEY``) :func:`save` adds an
HMAC-SHA-256 and :func:`load` refuses a file without a valid one.

Classes opt in with :class:`Saveable` (``model.save(path)``); an attribute
that is derived and not worth saving (a KD-tree) is listed in ``_unsaved``
and rebuilt by ``_after_load()``; an object holding state of another library
(a torch network) returns plain arrays from ``_state_to_save()`` and rebuilds
itself in ``_after_load()``. A plain helper class that a learner holds (a
posterior, a population) is marked with ``@register``.
"""

from __future__ import annotations

import hashlib
import hmac
import importlib
import inspect
import json
import math
import os
import re
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

import robomodel
from robomodel.archive import read_npz
from robomodel.errors import DataError, ModelError, RobomodelError
from robomodel.files import atomic_write

__all__ = [
    "FORMAT",
    "MAX_DEPTH",
    "MAX_HEADER_BYTES",
    "Saveable",
    "load",
    "read_header",
    "register",
    "registered",
    "save",
]

FORMAT = "robomodel-model"
FORMAT_VERSION = 1
MAX_HEADER_BYTES = 64 * 2**20
MAX_DEPTH = 200
_HEADER = "__header__"
_KEY_ENV = "ROBOMODEL_MODEL_KEY"
_SPARSE = {"coo_matrix", "csr_matrix", "csc_matrix", "coo_array", "csr_array", "csc_array"}

T = TypeVar("T", bound=type)
_REGISTRY: dict[str, type] = {}
# Every module that defines a saveable class. The loader imports a module only if it is on
# this list (robomodel keeps heavy learners lazy), then looks the class up in the registry.
_MODULES = frozenset(
    {
        "robomodel.learners._columns",
        "robomodel.learners.basis",
        "robomodel.learners.gp",
        "robomodel.learners.linear",
        "robomodel.learners.local",
        "robomodel.learners.lwpr",
        "robomodel.learners.mixture",
        "robomodel.learners.neural.deepmpc",
        "robomodel.learners.neural.mlp",
        "robomodel.learners.reservoir",
        "robomodel.learners.xcsf",
        "robomodel.models.forward_dynamics",
        "robomodel.models.inverse_dynamics",
        "robomodel.models.inverse_kinematics",
        "robomodel.models.kinematics",
        "robomodel.models.physics",
    }
)
# scikit-learn estimators a robomodel learner or pipeline may hold, by the exact name a file
# gives them. Their state is plain data, like ours.
_SKLEARN = frozenset(
    {
        "sklearn.compose._target:TransformedTargetRegressor",
        "sklearn.kernel_ridge:KernelRidge",
        "sklearn.linear_model._base:LinearRegression",
        "sklearn.linear_model._ridge:Ridge",
        "sklearn.pipeline:Pipeline",
        "sklearn.preprocessing._data:MaxAbsScaler",
        "sklearn.preprocessing._data:MinMaxScaler",
        "sklearn.preprocessing._data:RobustScaler",
        "sklearn.preprocessing._data:StandardScaler",
    }
)


def _name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def register(cls: T) -> T:
    """Mark ``cls`` as saveable: its objects may be saved and rebuilt (a class decorator).

    The loader builds a class only if it is registered when the file is read;
    it imports a module itself only if the module is robomodel's own (on
    ``_MODULES``), so a class of yours must be imported before you load.
    """
    _REGISTRY[_name(cls)] = cls
    return cls


def registered() -> dict[str, type]:
    """Every class the loader may build, by the name a file gives it (imports their modules)."""
    for module in sorted(_MODULES):
        importlib.import_module(module)
    return dict(_REGISTRY)


class Saveable:
    """Adds ``save(path, meta=None)``; :func:`robomodel.load` reads the file back.

    Subclasses are registered with the loader as they are defined.
    """

    _unsaved: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        register(cls)

    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None) -> None:
        """Write this object to ``path`` (.npz); ``meta``: JSON-able notes (data checksum ...)."""
        save(self, path, meta=meta)

    def _after_load(self) -> None:
        """Rebuild what ``_unsaved`` left out."""


class _Encoder:
    """Turns an object tree into JSON with array references, collecting the arrays."""

    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}

    def array(self, value: np.ndarray) -> dict[str, Any]:
        if value.dtype.hasobject:
            raise ModelError("cannot save an array of Python objects")
        name = f"a{len(self.arrays)}"
        self.arrays[name] = value  # F-ordered arrays stay F-ordered: BLAS results are identical
        return {"__array__": name}

    def encode(self, value: Any, where: str) -> Any:
        if value is None or isinstance(value, bool | str):
            return value
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            return int(value)
        if isinstance(value, float | np.floating):
            if isinstance(value, np.floating) and value.dtype != np.float64:
                return {"__scalar__": self.array(np.asarray(value))}
            f = float(value)
            return f if math.isfinite(f) else {"__float__": repr(f)}
        if isinstance(value, np.bool_):
            return bool(value)
        if isinstance(value, np.ndarray):
            return self.array(value)
        if isinstance(value, tuple):
            return {"__tuple__": [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]}
        if isinstance(value, list):
            return [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, dict):
            if all(isinstance(k, str) for k in value):
                return {"__dict__": {k: self.encode(v, f"{where}.{k}") for k, v in value.items()}}
            return {
                "__pairs__": [
                    [self.encode(k, where), self.encode(v, where)] for k, v in value.items()
                ]
            }
        if isinstance(value, np.random.Generator):
            return {"__generator__": self.encode(value.bit_generator.state, where)}
        if isinstance(value, np.dtype):
            return {"__dtype__": value.str}
        cls = type(value)
        if cls.__name__ in _SPARSE and cls.__module__.startswith("scipy.sparse"):
            return self.sparse(value)
        return self.instance(value, where)

    def sparse(self, value: Any) -> dict[str, Any]:
        fmt = value.format
        parts = (
            {"data": value.data, "row": value.row, "col": value.col}
            if fmt == "coo"
            else {"data": value.data, "indices": value.indices, "indptr": value.indptr}
        )
        return {
            "__sparse__": type(value).__name__,
            "shape": list(value.shape),
            "parts": {k: self.array(np.asarray(v)) for k, v in parts.items()},
        }

    def instance(self, value: Any, where: str) -> dict[str, Any]:
        path = _name(type(value))
        if (_REGISTRY.get(path) is not type(value) and path not in _SKLEARN) or not hasattr(
            value, "__dict__"
        ):
            raise ModelError(
                f"cannot save {where}: a {path} (only robomodel's saveable classes, a few "
                "scikit-learn estimators, arrays and plain data can be saved)"
            )
        if hasattr(value, "_state_to_save"):  # an object that turns its own state into arrays
            state = value._state_to_save()
        else:
            skip = set(getattr(value, "_unsaved", ()))
            state = {k: v for k, v in vars(value).items() if k not in skip}
        return {"__object__": path, "state": self.encode(state, where)["__dict__"]}


def _class(path: Any) -> type:
    """The registered class a file names: looked up by exact name, never walked to."""
    if not isinstance(path, str):
        raise ModelError(f"a class name must be a string, not {path!r}")
    module, _, name = path.partition(":")
    if path in _SKLEARN:
        return getattr(importlib.import_module(module), name)
    if path not in _REGISTRY and module in _MODULES:
        importlib.import_module(module)  # a robomodel module that registers its classes
    if path not in _REGISTRY:
        raise ModelError(
            f"the file names {path!r}, which is not one of robomodel's saveable classes: refused"
        )
    return _REGISTRY[path]


_FLOATS = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_DTYPE_KINDS = "biufcUS"
_ATTRIBUTE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class _Decoder:
    """Rebuilds the object tree from the header: plain data and registered classes only.

    Each tagged form has exactly the keys :class:`_Encoder` writes; anything
    else is refused, so a forger cannot slip in a form the encoder never makes.
    """

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self.arrays = arrays

    def array(self, ref: Any) -> np.ndarray:
        if (
            not isinstance(ref, dict)
            or set(ref) != {"__array__"}
            or ref["__array__"] not in (self.arrays)
        ):
            raise ModelError(f"the header refers to a missing array {ref!r}")
        return self.arrays[ref["__array__"]]

    def decode(self, value: Any) -> Any:
        if value is None or isinstance(value, bool | int | str):
            return value
        if isinstance(value, float):
            if not math.isfinite(value):  # the encoder writes these as {"__float__": ...}
                raise ModelError("the header holds a bare non-finite number")
            return value
        if isinstance(value, list):
            return [self.decode(v) for v in value]
        tags = [k for k in value if k in _FORMS] if isinstance(value, dict) else []
        if len(tags) != 1 or set(value) != _FORMS[tags[0]]:
            what = sorted(value)[:5] if isinstance(value, dict) else type(value).__name__
            raise ModelError(f"unknown entry in the header: {what}")
        return getattr(self, tags[0].strip("_") + "_")(value)

    array_ = array

    def scalar_(self, value: dict[str, Any]) -> Any:
        a = self.array(value["__scalar__"])
        if a.shape != ():
            raise ModelError("a saved scalar is not 0-dimensional")
        return a[()]

    def float_(self, value: dict[str, Any]) -> float:
        if value["__float__"] not in _FLOATS:
            raise ModelError(f"unknown special float {value['__float__']!r}")
        return _FLOATS[value["__float__"]]

    def tuple_(self, value: dict[str, Any]) -> tuple[Any, ...]:
        return tuple(self.list_(value["__tuple__"]))

    def list_(self, value: Any) -> list[Any]:
        if not isinstance(value, list):
            raise ModelError("a saved sequence is not a list")
        return [self.decode(v) for v in value]

    def dict_(self, value: dict[str, Any]) -> dict[str, Any]:
        items = value["__dict__"]
        if not isinstance(items, dict):
            raise ModelError("a saved mapping is not an object")
        return {k: self.decode(v) for k, v in items.items()}

    def pairs_(self, value: dict[str, Any]) -> dict[Any, Any]:
        out = {}
        for pair in self.list_(value["__pairs__"]):
            if not isinstance(pair, list) or len(pair) != 2:
                raise ModelError("a saved key-value pair is not a pair")
            out[pair[0]] = pair[1]  # TypeError for an unhashable key: malformed
        return out

    def generator_(self, value: dict[str, Any]) -> np.random.Generator:
        state = self.decode(value["__generator__"])
        name = state.get("bit_generator") if isinstance(state, dict) else None
        if name not in _GENERATORS:
            raise ModelError(f"unknown bit generator {name!r}")
        bitgen = getattr(np.random, name)()
        bitgen.state = state
        return np.random.Generator(bitgen)

    def dtype_(self, value: dict[str, Any]) -> np.dtype:
        dtype = np.dtype(str(value["__dtype__"]))
        if dtype.kind not in _DTYPE_KINDS or dtype.fields is not None:
            raise ModelError(f"dtype {dtype} cannot be restored")
        return dtype

    def sparse_(self, value: dict[str, Any]) -> Any:
        from scipy import sparse

        name = value["__sparse__"]
        if name not in _SPARSE:
            raise ModelError(f"unknown sparse type {name!r}")
        if not isinstance(value["parts"], dict):
            raise ModelError("the parts of a saved sparse matrix are not an object")
        parts = {k: self.array(v) for k, v in value["parts"].items()}
        shape = tuple(int(n) for n in value["shape"])
        cls = getattr(sparse, name)
        if name.startswith("coo"):
            return cls((parts["data"], (parts["row"], parts["col"])), shape=shape)
        return cls((parts["data"], parts["indices"], parts["indptr"]), shape=shape)

    def object_(self, value: dict[str, Any]) -> Any:
        cls = _class(value["__object__"])
        state = value["state"]
        if not isinstance(state, dict) or not all(
            _ATTRIBUTE.match(k) and not k.startswith("__") for k in state
        ):
            raise ModelError(f"the saved state of {value['__object__']} is not a set of attributes")
        shadowed = [k for k in state if _is_behaviour(inspect.getattr_static(cls, k, None))]
        if shadowed:  # saved state is data: it may not replace a method or a property
            raise ModelError(
                f"the saved state of {value['__object__']} would replace its {shadowed[0]!r}"
            )
        obj = cls.__new__(cls)
        obj.__dict__.update({k: self.decode(v) for k, v in state.items()})
        if hasattr(obj, "_after_load"):
            obj._after_load()
        return obj


def _is_behaviour(attribute: Any) -> bool:
    """Whether a class attribute is code (a method, property, class), not a default value."""
    return callable(attribute) or hasattr(type(attribute), "__get__")


_FORMS = {
    "__array__": {"__array__"},
    "__scalar__": {"__scalar__"},
    "__float__": {"__float__"},
    "__tuple__": {"__tuple__"},
    "__dict__": {"__dict__"},
    "__pairs__": {"__pairs__"},
    "__generator__": {"__generator__"},
    "__dtype__": {"__dtype__"},
    "__sparse__": {"__sparse__", "shape", "parts"},
    "__object__": {"__object__", "state"},
}


def _digest(header: dict[str, Any], arrays: dict[str, np.ndarray]) -> str:
    sha = hashlib.sha256(json.dumps(header, sort_keys=True).encode())
    for name in sorted(arrays):
        a = arrays[name]
        sha.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        sha.update(a.tobytes())
    return sha.hexdigest()


def _params(obj: Any) -> dict[str, Any]:
    """Hyperparameters for people reading the header (not used to rebuild the object)."""
    if not hasattr(obj, "get_params"):
        return {}
    return json.loads(json.dumps(obj.get_params(deep=False), default=repr))


def _key(key: bytes | str | None) -> bytes | None:
    key = os.environ.get(_KEY_ENV) if key is None else key
    if key is None or key == "":
        return None
    return key.encode() if isinstance(key, str) else bytes(key)


def _signature(key: bytes, digest: str) -> str:
    return hmac.new(key, digest.encode(), hashlib.sha256).hexdigest()


def save(
    obj: Any,
    path: str | os.PathLike[str],
    meta: dict[str, Any] | None = None,
    *,
    key: bytes | str | None = None,
) -> None:
    """Write ``obj`` (a fitted learner or model) to ``path``, atomically.

    ``key`` (default: the environment variable ``ROBOMODEL_MODEL_KEY``, if set)
    signs the file with HMAC-SHA-256, for :func:`load` with the same key.
    """
    encoder = _Encoder()
    tree = encoder.encode(obj, type(obj).__name__)
    header = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "robomodel": robomodel.__version__,
        "class": tree.get("__object__") if isinstance(tree, dict) else None,
        "params": _params(obj),
        "meta": json.loads(json.dumps(meta or {})),
        "tree": tree,
    }
    digest = _digest(header, encoder.arrays)
    header["sha256"] = digest
    secret = _key(key)
    if secret is not None:
        header["hmac"] = _signature(secret, digest)
    blob = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    with atomic_write(path) as fh:
        np.savez(fh, **{_HEADER: blob}, **encoder.arrays)


def read_header(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON header of a saved model (class, version, params, meta), without loading it."""
    header, _ = _read(Path(path))
    return {k: v for k, v in header.items() if k != "tree"}


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')


def _depth(raw: bytes) -> int:
    """How deeply the JSON text ``raw`` nests (strings skipped), without parsing it."""
    codes = np.frombuffer(_STRING.sub(b'""', raw), dtype=np.uint8)
    step = np.isin(codes, (ord("["), ord("{"))).astype(np.int64)
    step -= np.isin(codes, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


def _refuse_constant(name: str) -> None:
    raise ValueError(f"bare {name} in the header")


def _read(p: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    if not p.is_file():
        raise ModelError(f"no saved model at {p}")
    try:
        arrays = read_npz(p)
    except DataError as err:
        raise ModelError(f"{p} is not a readable robomodel model file ({err.reason})") from err
    raw = arrays.pop(_HEADER, None)
    if raw is None or raw.dtype != np.uint8 or raw.ndim != 1:
        raise ModelError(f"{p} has no robomodel header: not a saved model")
    if raw.size > MAX_HEADER_BYTES:
        raise ModelError(f"{p}: the header is {raw.size} bytes, over {MAX_HEADER_BYTES}: refused")
    text = raw.tobytes()
    if _depth(text) > MAX_DEPTH:
        raise ModelError(f"{p}: the header nests deeper than {MAX_DEPTH} levels: refused")
    try:
        header = json.loads(text.decode("utf-8"), parse_constant=_refuse_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise ModelError(f"{p}: the header is not valid JSON ({err})") from err
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ModelError(f"{p} is not a robomodel model file")
    return header, arrays


def load(
    path: str | os.PathLike[str],
    *,
    allow_other_version: bool = False,
    key: bytes | str | None = None,
) -> Any:
    """Read a learner or model written by :func:`save`.

    With a ``key`` (default: ``ROBOMODEL_MODEL_KEY``, if set) the file must
    carry a valid HMAC made with it.

    Raises :class:`~robomodel.errors.ModelError` if the file is missing,
    truncated, corrupted (SHA-256 mismatch), unsigned or signed with another
    key (when a key is given), written by another robomodel version (unless
    ``allow_other_version``), names a class that is not on the registry, or
    holds anything but plain data. Nothing in the file can run code.
    """
    p = Path(path)
    header, arrays = _read(p)
    if header.get("format_version") != FORMAT_VERSION:
        raise ModelError(f"{p}: model format {header.get('format_version')} is not supported")
    claimed = header.pop("sha256", None)
    signature = header.pop("hmac", None)
    digest = _digest(header, arrays)
    if claimed != digest:
        raise ModelError(f"{p} is corrupted or was modified after it was saved (SHA-256 mismatch)")
    secret = _key(key)
    if secret is not None and not (
        isinstance(signature, str)
        and hmac.compare_digest(signature.encode(), _signature(secret, digest).encode())
    ):
        what = "is not signed" if signature is None else "is signed with another key"
        raise ModelError(f"{p} {what}: refused (the key is set by {_KEY_ENV} or key=)")
    if header.get("robomodel") != robomodel.__version__ and not allow_other_version:
        raise ModelError(
            f"{p} was saved by robomodel {header.get('robomodel')}, this is "
            f"{robomodel.__version__}; refit, or pass allow_other_version=True"
        )
    try:
        return _Decoder(arrays).decode(header.get("tree"))
    except RobomodelError:
        raise
    except Exception as err:  # anything else a crafted tree provokes: the file is malformed
        raise ModelError(
            f"{p}: the saved object tree is malformed ({type(err).__name__}: {err})"
        ) from err
