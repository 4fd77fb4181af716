"""Bundled real-robot data: Baxter and KUKA forward dynamics during pick and place.

Both sets were recorded by Polydoros and Nalpantidis on real arms and are the
evaluation data of "A Reservoir Computing Approach for Learning Forward Dynamics
of Industrial Manipulators" (IROS 2016, Tables I-V). Each is 10 trajectories of
7 joints; see ``files/README.md`` for layout, joint order and measured facts.

Examples
--------
>>> from robomodel import datasets
>>> baxter = datasets.load("baxter")
>>> len(baxter), baxter.n_transitions
(10, 19295)
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from robomodel.data.io import PathLike, read_mat_transitions
from robomodel.data.trajectory import TrajectorySet
from robomodel.errors import ChecksumError, DataError

__all__ = ["DatasetInfo", "available", "checksum", "load"]

_STUDY = (
    '"A Reservoir Computing Approach for Learning Forward Dynamics of Industrial '
    'Manipulators" (Polydoros, Nalpantidis; IROS 2016)'
)
_HOME = "the authors' public dataset page (bitbucket, user athapoly, repository 'datasets')"


@dataclass(frozen=True)
class DatasetInfo:
    """What a bundled dataset holds.

    Attributes
    ----------
    name : str
        Key for :func:`load`.
    file : str
        File name inside the package's ``datasets/files`` folder.
    robot : str
        Robot label set on every trajectory.
    rate_hz : float
        Sampling rate in Hz.
    joint_names : tuple of str
        The 7 joints, in the file's column order.
    n_trajectories, n_transitions : int
        Number of trajectories, and of transitions over all of them.
    description : str
        One line on what was recorded.
    """

    name: str
    file: str
    robot: str
    rate_hz: float
    joint_names: tuple[str, ...]
    n_trajectories: int
    n_transitions: int
    description: str


_DATASETS: dict[str, DatasetInfo] = {
    "baxter": DatasetInfo(
        name="baxter",
        file="BaxterDirectDynamics.mat",
        robot="baxter-left-arm",
        rate_hz=100.0,
        # Alphabetical, as a ROS JointState lists them: inferred from the recorded
        # ranges against the URDF limits (files/README.md).
        joint_names=("left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2"),
        n_trajectories=10,
        n_transitions=19295,
        description="Rethink Baxter, one 7-DoF arm (the left arm fits), pick and place, 100 Hz",
    ),
    "kuka": DatasetInfo(
        name="kuka",
        file="KukaDirectDynamics.mat",
        robot="kuka-iiwa",
        rate_hz=120.0,
        joint_names=tuple(f"iiwa_joint_{i}" for i in range(1, 8)),
        n_trajectories=10,
        n_transitions=20068,
        description="KUKA LWR iiwa, 7-DoF, pick and place, 120 Hz",
    ),
}


def available() -> dict[str, DatasetInfo]:
    """The bundled datasets.

    Returns
    -------
    dict of str to DatasetInfo
        Keyed by the names :func:`load` accepts.
    """
    return dict(_DATASETS)


def checksum(name: str) -> str:
    """The recorded SHA-256 (hex) of the bundled data set ``name`` (case-insensitive)."""
    key = name.lower() if isinstance(name, str) else None
    if key not in _DATASETS:
        raise DataError(f"unknown dataset {name!r}; available: {', '.join(_DATASETS)}")
    digest = _recorded_digests().get(_DATASETS[key].file)
    if digest is None:
        raise ChecksumError("no recorded SHA-256 in SHA256SUMS", file=_DATASETS[key].file)
    return digest


def _files() -> Traversable:
    return resources.files(__name__).joinpath("files")


@cache
def _recorded_digests() -> dict[str, str]:
    """File name -> SHA-256 hex digest, from ``files/SHA256SUMS``."""
    sums = _files().joinpath("SHA256SUMS")
    try:
        text = sums.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot read the checksum file: {exc}", file=str(sums)) from exc
    digests = {}
    for i, line in enumerate(text.splitlines()):
        if not line.strip():
            continue
        parts = line.split(maxsplit=1)
        if len(parts) != 2 or not re.fullmatch(r"[0-9a-fA-F]{64}", parts[0]):
            raise DataError("malformed checksum line", file=str(sums), row=i)
        digests[parts[1].strip().lstrip("*")] = parts[0].lower()  # '*' marks binary mode
    return digests


def _verify_checksum(path: PathLike, expected: str) -> str:
    """Check the SHA-256 of ``path`` against ``expected`` (hex).

    Parameters
    ----------
    path : str or path-like
        The file to hash.
    expected : str
        Recorded hex digest.

    Returns
    -------
    str
        The digest, equal to ``expected``.

    Raises
    ------
    ChecksumError
        If the digests differ; the message names the file and both digests.
    DataError
        If the file is missing.
    """
    p = Path(path)
    sha = hashlib.sha256()
    try:
        with p.open("rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                sha.update(chunk)
    except FileNotFoundError as exc:
        raise DataError("no such file", file=p) from exc
    except OSError as exc:  # a folder in its place, no permission
        raise DataError(f"cannot read: {exc}", file=p) from exc
    actual = sha.hexdigest()
    if actual != expected.lower():
        raise ChecksumError(f"SHA-256 mismatch: expected {expected.lower()}, got {actual}", file=p)
    return actual


def _provenance(info: DatasetInfo, digest: str) -> str:
    return (
        f"{info.description}. Recorded on the real robot by A. S. Polydoros and "
        f"L. Nalpantidis for {_STUDY}, where it is the evaluation data of Tables I-V. "
        f"Original home: {_HOME}. File {info.file}, SHA-256 {digest}."
    )


@cache
def _load(key: str) -> TrajectorySet:
    info = _DATASETS[key]
    expected = _recorded_digests().get(info.file)
    if expected is None:
        raise ChecksumError("no recorded SHA-256 in SHA256SUMS", file=info.file)
    with resources.as_file(_files().joinpath(info.file)) as path:
        digest = _verify_checksum(path, expected)
        loaded = read_mat_transitions(
            path, rate_hz=info.rate_hz, joint_names=info.joint_names, robot=info.robot
        )
    return TrajectorySet(loaded, name=info.name, provenance=_provenance(info, digest))


def load(name: str) -> TrajectorySet:
    """Load a bundled dataset, verifying its checksum.

    Parameters
    ----------
    name : str
        ``"baxter"`` or ``"kuka"`` (case-insensitive); see :func:`available`.

    Returns
    -------
    TrajectorySet
        The 10 trajectories (named ``baxtertraj1`` ... or ``kukatraj1`` ...), each
        with the dataset's joint names, rate and robot. Loaded once and cached: the
        set is immutable, so every call returns the same object.

    Raises
    ------
    DataError
        If ``name`` is unknown (the message lists the available ones).
    ChecksumError
        If the bundled file does not match its recorded SHA-256.
    """
    key = name.lower() if isinstance(name, str) else None
    if key not in _DATASETS:
        raise DataError(f"unknown dataset {name!r}; available: {sorted(_DATASETS)}")
    return _load(key)  # type: ignore[arg-type]  # key is a str here
