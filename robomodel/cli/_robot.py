"""The robot options every command shares: ``--robot``, ``--joints``, ``--end-effector``.

A robot is a registry name (``robomodel robots list``) or the path of a URDF file
(:func:`robomodel.robots.resolve`). ``--arm`` is the old name of ``--robot`` in the
control benchmarks, kept hidden for one release.
"""

from __future__ import annotations

from typing import Any

import typer

from robomodel.errors import ConfigError

__all__ = [
    "ROBOT_HELP",
    "arm_alias",
    "check_robot",
    "end_effector_option",
    "joints_option",
    "parse_joints",
    "pick_robot",
    "robot_option",
]

ROBOT_HELP = "The robot: a registry name (robomodel robots list) or a path to a URDF."


def robot_option(default: str | None = None, extra: str = "", required: bool = False) -> Any:
    """``--robot``: a registry name or a URDF path, ``default`` unless ``required``.

    A command with the hidden ``--arm`` alias takes ``default=None`` (and states its
    default in ``extra``), so that :func:`pick_robot` can tell which one was given.
    """
    text = ROBOT_HELP + (f" {extra}" if extra else "")
    return typer.Option(... if required else default, "--robot", help=text)


def arm_alias() -> Any:
    """``--arm``: the old name of ``--robot``, hidden (kept for one release)."""
    return typer.Option(None, "--arm", hidden=True, help="Old name of --robot.")


def joints_option() -> Any:
    """``--joints``: the moving joints of a URDF, comma-separated."""
    return typer.Option(
        None,
        "--joints",
        help="A URDF's moving joints, comma-separated, in the data's order (default: every "
        "1-DoF joint of its chain, root to tip).",
    )


def end_effector_option() -> Any:
    """``--end-effector``: the tool frame of a URDF."""
    return typer.Option(
        None,
        "--end-effector",
        help="A URDF's end-effector frame (default: the link at the tip of the chain; "
        "tool0 where the chain ends in several).",
    )


def pick_robot(robot: str | None, arm: str | None, default: str | None = None) -> str:
    """The robot of ``--robot`` or its old name ``--arm`` (ConfigError if they differ)."""
    if robot is not None and arm is not None and robot != arm:
        raise ConfigError(f"--arm is the old name of --robot: give one, not {arm!r} and {robot!r}")
    chosen = robot if robot is not None else arm if arm is not None else default
    if not chosen:
        raise ConfigError("give --robot: " + ROBOT_HELP[len("The robot: ") :])
    return chosen


def parse_joints(value: str | None) -> tuple[str, ...] | None:
    """``--joints a,b,c`` as a tuple (None when not given); ConfigError on an empty name."""
    if value is None:
        return None
    joints = tuple(j.strip() for j in value.split(","))
    if not all(joints):
        raise ConfigError(f"--joints must be joint names separated by commas, got {value!r}")
    return joints


def check_robot(robot: str | None) -> None:
    """Refuse, before any work, a robot that is neither a registry name nor a URDF that
    Pinocchio reads (ConfigError or DataError naming it); None passes."""
    if robot is not None:
        from robomodel import robots

        robots.resolve(robot, any_tip=True)  # dynamics use no end effector: any tip will do
