"""Tables and figures of the tracking study (robomodel.bench.studies.tracking).

Both read what the study's cells give: the records, and per controller the arrays of its
cell (``curve``: the learning curve, ratio to PD per training episode; ``t``,
``q_desired``, ``q``, ``applied``, ``feedback``, ``feedforward``: the frozen train
episode; ``schedule_t``, ``schedule_kp``, ``schedule_kd``: Q-learning's greedy gains).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.report import (
    fmt,
    markdown_row,
    pyplot,
    save_figure,
    values,
    write_markdown,
)
from robomodel.control.evolution import MODES

__all__ = ["write_figures", "write_tables"]

Logs = Mapping[str, Mapping[str, np.ndarray]]


def write_tables(
    records: list[dict[str, Any]], spec: dict[str, Any], logs: Logs, path: Path
) -> None:
    """results.md: one row per controller whose cell finished (``logs``' keys, in order).

    ``spec`` is the study's spec (as in spec.json), ``logs`` each controller's arrays.
    """
    lines = [
        f"# Trajectory tracking on {spec['arm']} (seed {spec['seed']})",
        "",
        f"{spec['duration_s']:g} s episodes at {spec['control_rate_hz']:g} Hz (RK4), hidden "
        f"friction, torque limits; PD gains Kp {spec['gains']['kp']}, Kd {spec['gains']['kd']}. "
        "Ratios are integrated error over PD's on the same trajectory; 'frozen' rows replay "
        "what was learned without learning.",
        "",
        "| controller | episodes | last train ratio | best train ratio | first <= 0.5 "
        "| frozen train ratio | unseen ratio (mean of 3) | integrated error (frozen) "
        "| rms position error (rad) | rms torque (N m) | peak torque (N m) | energy (J) "
        "| step ms median | step ms p99 |",
        "|---" * 14 + "|",
    ]
    for name in logs:
        curve = logs[name]["curve"].tolist()
        first = next((i for i, v in enumerate(curve) if v <= 0.5), None)
        frozen = {
            m: values(records, controller=name, trajectory="train", frozen=True, metric=m)[0]
            for m in (
                "ratio_to_pd",
                "integrated_error",
                "rms_position_error",
                "rms_torque",
                "peak_torque",
                "energy",
            )
        }
        unseen = values(records, controller=name, trajectory="unseen", metric="ratio_to_pd")
        median = values(records, controller=name, metric="step_ms_median")[0]
        p99 = values(records, controller=name, metric="step_ms_p99")[0]
        row = [
            name,
            str(len(curve)),
            fmt(curve[-1]),
            fmt(min(curve)),
            "-" if first is None else str(first),
            fmt(frozen["ratio_to_pd"]),
            fmt(float(np.mean(unseen))),
            fmt(frozen["integrated_error"]),
            fmt(frozen["rms_position_error"]),
            fmt(frozen["rms_torque"]),
            fmt(frozen["peak_torque"]),
            fmt(frozen["energy"]),
            f"{median:.3f}",
            f"{p99:.3f}",
        ]
        lines.append(markdown_row(row))
    for name in [n for n in logs if n.startswith("qlearning")]:
        kp_mean = values(records, controller=name, metric="kp_mean_over_episode")
        if not kp_mean:
            continue
        kd_mean = values(records, controller=name, metric="kd_mean_over_episode")[0]
        kp_end = values(records, controller=name, metric="final_kp_mean")[0]
        kd_end = values(records, controller=name, metric="final_kd_mean")[0]
        lines += [
            "",
            f"{name}'s greedy gain schedule on the frozen train episode: mean Kp {kp_mean[0]:.1f} "
            f"(end {kp_end:.1f}), mean Kd {kd_mean:.2f} (end {kd_end:.2f}); fixed PD: "
            f"mean Kp {np.mean(spec['gains']['kp']):.1f}, mean Kd "
            f"{np.mean(spec['gains']['kd']):.2f} (gains_schedule.png).",
        ]
    for name in [n for n in logs if n.startswith("evolution")]:
        counts = {
            m: (
                values(records, controller=name, metric=f"trials_{m}"),
                values(records, controller=name, metric=f"accepted_{m}"),
            )
            for m in MODES[1:]
        }
        if not all(t and a for t, a in counts.values()):
            continue
        parts = ", ".join(
            f"{m} {int(a[0])}/{int(t[0])}" for m, (t, a) in counts.items() if t[0] > 0
        )
        sigma = values(records, controller=name, metric="final_sigma")[0]
        lines += [
            "",
            f"{name}'s search (Algorithm 1), trials kept / tried: {parts}; "
            f"final step sigma {sigma:.3f}.",
        ]
    lines += [
        "",
        "Step time: the controller's call plus its online update, on every step "
        "(simulation excluded).",
    ]
    write_markdown(path, lines)


def write_figures(
    logs: Logs, arm: str, n_joints: int, out: Path, gains: Mapping[str, Sequence[float]]
) -> list[Path]:
    """Learning curves, joint trajectories desired vs achieved, torques fb vs ff.

    ``logs``: each controller's arrays; ``arm``: the robot's name (for the titles) and
    ``n_joints`` its joints; ``gains`` are the fixed PD gains the run used
    (``{"kp": [...], "kd": [...]}``, as in spec.json), drawn beside Q-learning's schedule.
    """
    plt = pyplot()
    n = n_joints
    paths = []
    fig, ax = plt.subplots(figsize=(6.4, 4))
    for name in logs:
        curve = logs[name]["curve"]
        if len(curve) > 1:
            ax.plot(np.arange(len(curve)), curve, label=name)
    ax.axhline(1.0, color="k", lw=1, ls="--", label="PD")
    ax.axhline(0.5, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("episode")
    ax.set_ylabel("integrated error / PD's")
    ax.set_title(f"Learning curves, {arm}")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "learning_curves.png")
    save_figure(fig, paths[-1], dpi=110)

    learned = [c for c in logs if c not in ("pd", "ct-true", "ct-learned")]
    show = [c for c in ("pd", *learned[:2]) if c in logs]
    if show:
        fig, axes = plt.subplots(n, len(show), figsize=(4 * len(show), 2.2 * n), squeeze=False)
        for c, name in enumerate(show):
            log = logs[name]
            for j in range(n):
                ax = axes[j, c]
                ax.plot(log["t"], log["q_desired"][:, j], "r", lw=1, label="desired")
                ax.plot(log["t"], log["q"][:, j], "b", lw=1, label="achieved")
                if j == 0:
                    ax.set_title(name)
                if c == 0:
                    ax.set_ylabel(f"q{j + 1} (rad)")
            axes[-1, c].set_xlabel("t (s)")
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        paths.append(out / "joint_trajectories.png")
        save_figure(fig, paths[-1], dpi=110)

    split = [c for c in logs if c.startswith("fel")] or learned
    if split:
        name = split[0]
        log = logs[name]
        fig, axes = plt.subplots(n, 1, figsize=(6.4, 2.0 * n), squeeze=False, sharex=True)
        for j in range(n):
            ax = axes[j, 0]
            ax.plot(log["t"], log["feedback"][:, j], "b", lw=1, label="feedback (PD)")
            ax.plot(log["t"], log["feedforward"][:, j], "r", lw=1, label="feed-forward")
            ax.plot(log["t"], log["applied"][:, j], "m", lw=0.8, label="applied")
            ax.set_ylabel(f"tau{j + 1} (N m)")
        axes[0, 0].set_title(f"Torques after learning, {name}, {arm}")
        axes[0, 0].legend(fontsize=7)
        axes[-1, 0].set_xlabel("t (s)")
        fig.tight_layout()
        paths.append(out / "torques.png")
        save_figure(fig, paths[-1], dpi=110)
    schedules = [c for c in logs if "schedule_t" in logs[c]]
    if schedules:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 4.4), sharex=True)
        for name in schedules:
            log = logs[name]
            t = log["schedule_t"]
            a1.step(t, [np.mean(k) for k in log["schedule_kp"]], where="post", label=name)
            a2.step(t, [np.mean(k) for k in log["schedule_kd"]], where="post", label=name)
        kp0, kd0 = gains["kp"], gains["kd"]
        a1.axhline(np.mean(kp0), color="k", lw=1, ls="--", label="fixed PD")
        a2.axhline(np.mean(kd0), color="k", lw=1, ls="--")
        a1.set_ylabel("mean Kp (N m/rad)")
        a2.set_ylabel("mean Kd (N m s/rad)")
        a2.set_xlabel("t (s)")
        a1.set_title(f"Q-learning's greedy gain schedule (frozen, train episode), {arm}")
        a1.legend(fontsize=8)
        fig.tight_layout()
        paths.append(out / "gains_schedule.png")
        save_figure(fig, paths[-1], dpi=110)
    return paths
