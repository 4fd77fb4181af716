"""``robomodel control``: the controller studies (tracking, resolved-motion-rate, adaptation)."""

from __future__ import annotations

from pathlib import Path

import typer

control_app = typer.Typer(
    help="Control with learned models: learning controllers, RMRC with redundancy, adaptation.",
    no_args_is_help=True,
)
control_bench_app = typer.Typer(
    help="Run a control study and write results.json, results.md and figures.",
    no_args_is_help=True,
)
control_app.add_typer(control_bench_app, name="bench")


@control_bench_app.command("tracking")
def tracking_bench_cmd(
    arm: str = typer.Option(
        "planar-2r", "--arm", help="planar-2r, planar-3r or anthropomorphic-3r."
    ),
    controllers: str = typer.Option(
        "pd,ct-true,ct-learned,evolution,qlearning,actor-critic,fel-trig,fel:lwpr",
        "--controllers",
        help="Comma-separated: pd, ct-true, ct-learned, evolution, qlearning, "
        "qlearning-torque (reward with a torque cost), actor-critic, fel-trig, "
        "fel:LEARNER (issgpr, lwpr).",
    ),
    episodes: str = typer.Option(
        "",
        "--episodes",
        help="Training episodes: N for every learning controller, or name=N,... (defaults: "
        "evolution 70, qlearning 30, qlearning-torque 30, actor-critic 100, fel 10).",
    ),
    duration: float = typer.Option(3.0, "--duration", help="Episode length (s) at 1 kHz."),
    seed: int = typer.Option(0, "--seed", help="Seeds the trajectories and the learners."),
    out: Path = typer.Option(Path("out/tracking"), "--out", help="Output folder."),
) -> None:
    """Learning controllers against PD on trajectory tracking (intelligent-control study).

    Each learning controller trains on the train trajectory family (1 kHz, hidden
    friction, torque limits), then replays what it learned, frozen, on three unseen
    trajectories; every error is also given as a ratio to PD's on the same trajectory.
    Writes results.json, results.md, spec.json and figures (learning curves, joint
    trajectories, feedback vs feed-forward torques).

    Example: robomodel control bench tracking --arm anthropomorphic-3r
    --controllers pd,fel-trig,evolution --episodes fel-trig=10,evolution=70 --out out/trk
    """
    from rich.progress import Progress

    from robomodel.bench.tracking import parse_episodes, run_tracking
    from robomodel.cli._common import console, fail, split
    from robomodel.errors import RobomodelError

    names = split(controllers)
    try:
        counts = parse_episodes(episodes, names)
        with Progress(console=console, transient=True) as bar:
            task = bar.add_task("tracking", total=sum(counts.values()))

            def progress(name: str, episode: int, total: int) -> None:
                bar.update(task, advance=1, description=f"{name} {episode + 1}/{total}")

            run_tracking(arm, names, counts, seed, out, duration=duration, progress=progress)
    except RobomodelError as err:
        fail(err)
    console.print((Path(out) / "results.md").read_text())
    console.print(f"wrote {out}/results.json, results.md and figures")
