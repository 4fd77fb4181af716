"""Robot models on Pinocchio, from the URDFs that example-robot-data ships."""

from __future__ import annotations

import importlib.metadata
from functools import cache
from pathlib import Path

from robomodel.errors import ConfigError
from robomodel.robots.robot import Robot

__all__ = ["Robot", "available", "load", "urdf_path"]

_ARMS = {
    "baxter-left-arm": (
        "baxter_description/urdf/baxter.urdf",
        ("left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"),
        "left_gripper",
    ),
    "baxter-right-arm": (
        "baxter_description/urdf/baxter.urdf",
        ("right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"),
        "right_gripper",
    ),
}


def urdf_path(relative: str) -> Path:
    """Absolute path of a URDF that example-robot-data installs (under its robots/ folder)."""
    suffix = "share/example-robot-data/robots/" + relative
    for file in importlib.metadata.files("example-robot-data") or ():
        if str(file).endswith(suffix):
            return Path(file.locate())
    raise ConfigError(f"example-robot-data does not ship {relative}")


def available() -> list[str]:
    """Names that :func:`load` accepts."""
    return sorted(_ARMS)


@cache
def _load(name: str, joint_names: tuple[str, ...] | None) -> Robot:
    relative, joints, frame = _ARMS[name]
    return Robot(urdf_path(relative), joint_names or joints, frame, name=name)


def load(name: str, joint_names: tuple[str, ...] | None = None) -> Robot:
    """The robot ``name``, its joints ordered as ``joint_names`` (default: the chain's order)."""
    if name not in _ARMS:
        raise ConfigError(f"unknown robot {name!r}; available: {', '.join(available())}")
    # Parsing a URDF takes tens of milliseconds; a robot in one joint order is built once.
    return _load(name, None if joint_names is None else tuple(joint_names))
