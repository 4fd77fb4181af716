"""``robomodel control``: the controller studies (tracking, resolved-motion-rate, adaptation)."""

from __future__ import annotations

from typing import Any

import typer

from robomodel.cli._robot import (
    arm_alias,
    end_effector_option,
    joints_option,
    parse_joints,
    pick_robot,
    robot_option,
)
from robomodel.cli._study import study_command
from robomodel.control import registry as controller_registry
from robomodel.learners import registry

control_app = typer.Typer(
    help="Control with learned models: learning controllers, RMRC with redundancy, adaptation.",
    no_args_is_help=True,
)
control_bench_app = typer.Typer(
    help="Run a control study and write results.json, results.md and figures.",
    no_args_is_help=True,
)
control_app.add_typer(control_bench_app, name="bench")


# -- resolved-motion-rate control (self-contained: the tracking commands live beside it) -------

_RMRC_HELP = (
    "Reach operational goals by resolved-motion-rate control with learned models, and hold a "
    "second task in the null space.\n\n"
    "Learns the Jacobian (XCSF or LWPR local linear models) and the inverse dynamics from "
    "motor babbling on the arm (seeded), then reaches test goals it never trained on with the "
    "controllers true, constant-J (the frozen Jacobian of the home posture: the trivial "
    "baseline), learned-J, learned (learned J with each --dynamics model: learned:MODEL) and "
    "learned-fk (also the learned forward kinematics). Models named MODEL+online keep learning "
    "on their own reaches to --practice goals, then freeze for the test. On a redundant arm "
    "(planar-3r, icub-left-arm) adds a compatible and an incompatible secondary task. Each "
    "controller's trials of each experiment are one cell, and the learned controllers share "
    "one fit of the models: a rerun on the same --out runs only the cells it lacks, and "
    "--jobs N or --engine ray runs cells at once. Writes results.json, results.parquet, "
    "results.md, spec.json and figures (hand paths, task errors over time, practice, "
    "redundancy).\n\n"
    "Any robot runs it: a registry name or a URDF path (--robot; --joints and --end-effector "
    "choose a URDF's chain and hand); arms without the study's constants get a home posture, "
    "babbling span and goal distances derived from the model.\n\n"
    "Example: robomodel bench rmrc --robot planar-3r --goals 10 --goal-sets near,far "
    "--dynamics mlp,rbd,lwpr+online --seed 0 --out out/rmrc"
)


@study_command("rmrc", help=_RMRC_HELP, seed_help="Seed of the data, the learners and the goals.")
def control_bench_rmrc_cmd(
    robot: str | None = robot_option(
        None,
        "The study's arms: planar-2r, planar-3r, anthropomorphic-3r, icub-left-arm. "
        "Default: planar-3r.",
    ),
    arm: str | None = arm_alias(),
    joints: str | None = joints_option(),
    end_effector: str | None = end_effector_option(),
    controllers: str = typer.Option(
        "true,constant-J,learned-J,learned,learned-fk",
        "--controllers",
        help=f"Comma-separated: {controller_registry.help_text('rmrc')}.",
    ),
    jacobian: str = typer.Option(
        "xcsf",
        "--jacobian",
        help="Jacobian learner: xcsf or lwpr (the study's settings), or another of "
        f"{', '.join(registry.names(sequence=False))}.",
    ),
    dynamics: str = typer.Option(
        "mlp,rbd,lwpr+online",
        "--dynamics",
        help="Comma-separated inverse-dynamics models of the learned controllers: a "
        "regression-bench learner (fitted on babbling, frozen), rbd (identified from babbling, "
        "wrong prior), residual:LEARNER; NAME+online also learns during the practice trials.",
    ),
    goal_sets: str = typer.Option(
        "near", "--goal-sets", help="Comma-separated: near (5-25 cm), far (30-80 cm, planar)."
    ),
    practice: int = typer.Option(
        10, "--practice", min=0, help="Practice trials of the +online models (never test goals)."
    ),
    goals: int = typer.Option(20, "--goals", min=1, help="Test goals."),
    redundancy_goals: int = typer.Option(
        5, "--redundancy-goals", min=0, help="Goals of the redundancy experiment."
    ),
    trajectories: int = typer.Option(
        8, "--trajectories", min=2, help="Babbling trajectories (the last is held out)."
    ),
    trajectory_duration: float = typer.Option(
        30.0, "--trajectory-duration", min=1.0, help="Seconds per babbling trajectory."
    ),
    duration: float = typer.Option(3.0, "--duration", min=0.1, help="Seconds per reaching trial."),
    reference: str = typer.Option(
        "minimum-jerk",
        "--reference",
        help="minimum-jerk (a straight hand path to the goal in --movement-time s, its velocity "
        "fed forward) or step (the goal at once).",
    ),
    movement_time: float = typer.Option(
        1.5, "--movement-time", min=0.01, help="Seconds of the minimum-jerk path to the goal."
    ),
    broyden: bool = typer.Option(
        True,
        "--broyden/--no-broyden",
        help="Correct the learned Jacobians online within each trial by Broyden's secant "
        "update from the measured hand motion.",
    ),
    *,
    seed: int,
) -> Any:
    from robomodel.bench.studies.rmrc import CONTROLLERS, GOAL_SETS, RMRCSettings, RMRCStudy
    from robomodel.cli._common import names

    settings = RMRCSettings(
        pick_robot(robot, arm, "planar-3r"),
        seed,
        names(controllers, "--controllers", CONTROLLERS, what="controller"),
        jacobian,
        names(dynamics, "--dynamics"),
        goals,
        redundancy_goals,
        trajectories,
        trajectory_duration,
        duration=duration,
        goal_sets=names(goal_sets, "--goal-sets", GOAL_SETS, what="goal set"),
        practice=practice,
        reference=reference,
        movement_time=movement_time,
        broyden=broyden,
        joints=parse_joints(joints),
        end_effector=end_effector,
    )
    return RMRCStudy(settings)


_ADAPTATION_HELP = (
    "Motor adaptation to a curl force field at the hand (Shadmehr and Mussa-Ivaldi 1994).\n\n"
    "Centre-out reaches along minimum-jerk lines on a planar arm: baseline trials, field "
    "trials, after-effect trials. Compares RMRC alone (fixed) with RMRC plus a residual "
    "torque model learned online (adaptive: I-SSGPR, LWPR or RLS partial_fit): the deviation "
    "when the field switches on, its decay over trials, the after-effect when it switches "
    "off. Each controller's protocol is one cell: a rerun on the same --out runs only the "
    "cells it lacks, and --jobs 2 or --engine ray runs the two at once. Writes results.json, "
    "results.parquet, results.md, spec.json, adaptation.png, adaptation_paths.png and cells/."
    "\n\n"
    "Example: robomodel bench adaptation --robot planar-2r --seed 0 --out out/adaptation"
)


@study_command(
    "adaptation", help=_ADAPTATION_HELP, seed_help="Seed of the target order and sensor noise."
)
def control_bench_adaptation_cmd(
    robot: str | None = typer.Option(
        None, "--robot", help="The planar arm: planar-2r or planar-3r. Default: planar-2r."
    ),
    arm: str | None = arm_alias(),
    learner: str = typer.Option(
        "issgpr",
        "--learner",
        help=f"Online residual learner: {', '.join(registry.names(online=True, sequence=False))}.",
    ),
    baseline: int = typer.Option(16, "--baseline", min=1, help="Trials before the field."),
    field: int = typer.Option(48, "--field", min=1, help="Trials with the field on."),
    after: int = typer.Option(24, "--after", min=1, help="Trials after it is switched off."),
    strength: float = typer.Option(13.0, "--strength", help="Curl field strength (N s/m)."),
    *,
    seed: int,
) -> Any:
    from robomodel.bench.studies.adaptation import AdaptationSettings, AdaptationStudy

    settings = AdaptationSettings(
        pick_robot(robot, arm, "planar-2r"),
        seed,
        learner,
        baseline,
        field,
        after,
        strength=strength,
    )
    return AdaptationStudy(settings)


@study_command("tracking", seed_help="Seed of the trajectories and the learners.")
def tracking_bench_cmd(
    robot: str | None = robot_option(
        None,
        "The study's arms: planar-2r, planar-3r, anthropomorphic-3r; others get PD gains, "
        "friction and a trajectory centre derived from the model. Default: planar-2r.",
    ),
    arm: str | None = arm_alias(),
    joints: str | None = joints_option(),
    end_effector: str | None = end_effector_option(),
    controllers: str = typer.Option(
        "pd,ct-true,ct-learned,evolution,qlearning,actor-critic,fel-trig,fel:lwpr",
        "--controllers",
        help=f"Comma-separated: {controller_registry.help_text('tracking')}.",
    ),
    episodes: str = typer.Option(
        "",
        "--episodes",
        help="Training episodes: N for every learning controller, or name=N,... (defaults: "
        "evolution 70, evolution-half 70, qlearning 30, qlearning-torque 30, "
        "actor-critic 100, fel 10).",
    ),
    duration: float = typer.Option(
        3.0, "--duration", min=0.01, help="Episode length (s) at 1 kHz."
    ),
    *,
    seed: int,
) -> Any:
    """Learning controllers against PD on trajectory tracking (intelligent-control study).

    Each learning controller trains on the train trajectory family (1 kHz, hidden
    friction, torque limits), then replays what it learned, frozen, on three unseen
    trajectories; every error is also given as a ratio to PD's on the same trajectory.
    Writes results.json, results.md, spec.json and figures (learning curves, joint
    trajectories, feedback vs feed-forward torques). Each controller is one cell: a rerun
    on the same --out runs only the controllers it does not hold yet.

    Example: robomodel bench tracking --robot anthropomorphic-3r
    --controllers pd,fel-trig,evolution --episodes fel-trig=10,evolution=70 --out out/trk
    """
    from robomodel.bench.studies.tracking import (
        CONTROLLERS,
        TrackingSpec,
        TrackingStudy,
        parse_episodes,
    )
    from robomodel.cli._common import names

    chosen = names(controllers, "--controllers", CONTROLLERS, what="controller")
    spec = TrackingSpec(
        pick_robot(robot, arm, "planar-2r"),
        tuple(chosen),
        parse_episodes(episodes, chosen),
        seed,
        duration,
        parse_joints(joints),
        end_effector,
    )
    return TrackingStudy(spec)
