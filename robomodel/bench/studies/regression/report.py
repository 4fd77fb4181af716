"""Tables and figures of the regression benchmark, and the unified view of the family."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robomodel.bench.report import (
    file_stem,
    fmt,
    markdown_row,
    markdown_table,
    pyplot,
    save_figure,
    select,
    values,
    write_markdown,
)

__all__ = ["unified_view_figure", "write_figures", "write_tables"]

plt = pyplot()


def write_tables(records: list[dict[str, Any]], spec: Any, path: Path) -> None:
    """results.md: one table per data set, learners as rows, LS as the yardstick."""
    split = getattr(spec, "split", "trajectory")
    lines = [f"# Regression benchmark: {spec.task} ({spec.protocol}, {split} split)", ""]
    datasets = sorted({r["dataset"] for r in records})
    for dataset in datasets:
        lines += [f"## {dataset}", ""]
        rows = select(records, dataset=dataset)
        learners = [name for name in spec.learners if any(r["learner"] == name for r in rows)]
        if spec.protocol == "online":
            sizes = sorted({r["n_train"] for r in rows if r.get("n_train") is not None})
            lines.append("| learner | " + " | ".join(f"n={n}" for n in sizes) + " | s/update |")
            lines.append("|---" * (len(sizes) + 2) + "|")
            for name in learners:
                curve = {
                    r["n_train"]: r["value"] for r in select(rows, learner=name, metric="nmse")
                }
                upd = values(rows, learner=name, metric="update_seconds")
                cells = [fmt(curve.get(n)) for n in sizes]
                lines.append(f"| {name} | " + " | ".join(cells) + f" | {fmt(np.median(upd))} |")
            lines.append("")
            continue
        joints = sorted(
            {r["joint"] for r in rows if r.get("joint") is not None},
            key=lambda j: [r.get("joint") for r in rows].index(j),
        )
        mean = {name: values(rows, learner=name, metric="nmse", joint=None) for name in learners}
        ls = np.mean(mean["ls"]) if mean.get("ls") else None
        header = ["learner", "nMSE mean", "std", "/ LS", *joints]
        header += ["fit (s)", "predict (us/sample)", "units"]
        lines += markdown_table(header, [])
        for name in learners:
            nmses = mean[name]
            per_joint = [
                fmt(np.mean(values(rows, learner=name, metric="nmse", joint=j))) for j in joints
            ]
            fit = values(rows, learner=name, metric="fit_seconds")
            pred = values(rows, learner=name, metric="predict_seconds_per_sample")
            size = values(rows, learner=name, metric="model_size")
            ratio = np.mean(nmses) / ls if ls else None
            lines.append(
                markdown_row(
                    [
                        name,
                        fmt(np.mean(nmses)),
                        fmt(np.std(nmses)),
                        fmt(ratio),
                        *per_joint,
                        fmt(np.mean(fit)) if fit else "-",
                        fmt(1e6 * np.mean(pred)) if pred else "-",
                        f"{np.mean(size):.0f}" if size else "-",
                    ]
                )
            )
        lines.append("")
    folds = (
        "leave-one-trajectory-out folds (a whole motion held out)"
        if getattr(spec, "split", "trajectory") == "trajectory"
        else "folds of a random fifth of every trajectory's samples held out"
    )
    lines.append(
        f"nMSE = MSE / variance of the test target, per output, averaged over outputs and "
        f"{folds}; / LS is the ratio to linear least squares. Learners' settings were chosen "
        "on validation trajectories of the simulated planar 3R (XCSF's local prior and GMR's "
        "covariance floor also on Baxter's and KUKA's), never on a test fold."
    )
    write_markdown(path, lines)


def write_figures(records: list[dict[str, Any]], spec: Any, out: Path) -> list[Path]:
    """Per data set: nMSE per output (batch), or learning curves (online)."""
    written = []
    for dataset in sorted({r["dataset"] for r in records}):
        rows = select(records, dataset=dataset, metric="nmse")
        learners = [n for n in spec.learners if any(r["learner"] == n for r in rows)]
        fig, ax = plt.subplots(figsize=(10, 4.5))
        if spec.protocol == "online":
            for name in learners:
                pts = sorted((r["n_train"], r["value"]) for r in rows if r["learner"] == name)
                if pts:
                    colour = plt.cm.tab20(learners.index(name) % 20)
                    ax.plot(*zip(*pts, strict=True), marker="o", label=name, color=colour)
            ax.set(
                xscale="log",
                yscale="log",
                xlabel="training samples seen",
                ylabel="nMSE on the held-out trajectory",
            )
            title = "learning curves (one pass, recorded order)"
        else:
            joints = []
            for r in rows:
                if r.get("joint") is not None and r["joint"] not in joints:
                    joints.append(r["joint"])
            width = 0.8 / max(1, len(learners))
            for k, name in enumerate(learners):
                heights = [np.mean(values(rows, learner=name, joint=j)) for j in joints]
                colour = plt.cm.tab20(k % 20)  # 16 learners: the default cycle repeats at 10
                ax.bar(np.arange(len(joints)) + k * width, heights, width, label=name, color=colour)
            ax.set_xticks(np.arange(len(joints)) + 0.4 - width / 2, joints, rotation=30)
            ax.set(yscale="log", ylabel="nMSE (mean over folds)")
            title = "nMSE per output"
        ax.set_title(f"{dataset}: {spec.task}, {title}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        fig.tight_layout()
        split = getattr(spec, "split", "trajectory")
        path = out / f"{file_stem(dataset)}_{spec.task}_{spec.protocol}_{split}.png"
        written.append(save_figure(fig, path, dpi=110))
    return written


def unified_view_figure(path: Path, seed: int = 0) -> Path:
    """The family in one picture (after Stulp and Sigaud 2015): each learner's units on 1-D data.

    Every structured learner is fitted on the same noisy samples of a 1-D
    function; each panel shows its prediction, its units' activations
    phi_e(x) (below) and, for local-linear models, each unit's line.
    """
    from robomodel.learners.basis import RBFN, KernelRidge
    from robomodel.learners.local import LWR
    from robomodel.learners.lwpr import LWPR
    from robomodel.learners.mixture import GMR
    from robomodel.learners.xcsf import XCSF

    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0, 1, 300))[:, None]

    def f(u: np.ndarray) -> np.ndarray:
        return np.sin(6 * u) + 0.5 * np.cos(17 * u)

    y = f(x[:, 0]) + 0.05 * rng.normal(size=len(x))
    grid = np.linspace(0, 1, 400)[:, None]
    learners = {
        "RBFN (10 Gaussians)": RBFN(n_centres=10, centres="grid"),
        "KRR (RBF kernel)": KernelRidge(alpha=1e-2, length_scale=0.05),
        "LWR (10 fields)": LWR(n_fields=10),
        "LWPR": LWPR(random_state=seed),
        "XCSF": XCSF(n_iterations=15000, random_state=seed),
        "GMR (8 components)": GMR(n_components=8, random_state=seed),
    }
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    for ax, (title, learner) in zip(axes.flat, learners.items(), strict=True):
        learner.fit(x, y)
        ax.plot(x[:, 0], y, ".", color="0.75", ms=3)
        ax.plot(grid[:, 0], np.ravel(learner.predict(grid)), color="k", lw=1.5)
        try:
            unified = learner.unified_model()
        except Exception:  # a view the learner cannot give is left out
            unified = None
        if unified is not None and unified.feature == "gaussian":
            phi = unified.activations(grid)
            if phi.shape[1] > 40:  # kernel methods: one unit per sample; show a few
                phi = phi[:, :: phi.shape[1] // 20]
            ax.plot(grid[:, 0], -2.2 + 0.6 * phi / max(phi.max(), 1e-12), lw=0.8, alpha=0.7)
            if unified.kind == "local-linear":
                for c, a, b, m in zip(
                    unified.centres[:, 0],
                    unified.slopes[:, 0, 0],
                    unified.weights[:, 0],
                    unified.widths[:, 0],
                    strict=True,
                ):
                    span = np.array([c - m, c + m])
                    ax.plot(span, b + a * (span - c), color="tab:red", lw=1, alpha=0.8)
            ax.set_title(f"{title}: {unified.n_units} units", fontsize=10)
        else:
            ax.set_title(title, fontsize=10)
        ax.set_ylim(-2.3, 2.0)
    fig.suptitle(
        "the regression family in one view: prediction (black), units' activations "
        "(bottom), local models (red)"
    )
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
