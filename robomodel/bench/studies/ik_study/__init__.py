"""The TIAGo deep-learning IK study, reproduced at a scale that runs in minutes.

Tables of the study (dnn-inverse-kinematics-tiago, Tables 2-6), each a group of
cells of the benchmark engine (resumable, ``jobs`` processes):

- ``encoding``: SimpleMlp on ``samples_small`` non-normalised samples with the
  orientation as none / quaternion / rotation matrix / 6-D (Table 2);
- ``scaler``: SimpleMlp, quaternions, the five normalisations (Table 3);
- ``network``: the six networks on ``samples`` samples, robust scaling (Table 4);
- ``curriculum``: SimpleMlp with four nested parts by equal distance or equal
  counts, moving on at the plateau or at a threshold (Table 5);
- ``classic``: SubnetMlp against Newton-Raphson and Levenberg-Marquardt from
  all joints 0 on the test poses (Table 6), and ours beside them: a pose-loss
  MLP, NR / LM started at its guess, and the hybrid solver.

Training is the study's (Adam, MSE, rate 0.1 down to 1e-4 by tenfold drops
after ``patience`` stalled epochs, at most ``max_epochs``), except that the
networks too slow for a CPU budget get fewer epochs or samples
(``epoch_caps``, ``train_caps``); every record says what it ran with. Data:
FK samples within the limits less 0.2 rad, at least 0.3 m high and within
0.8 m of ``arm_1_link``, duplicates removed, split 70/20/10 (seeded).

The study's MSE is over its normalised outputs; ours is over the joints scaled
to [-1, 1] by the limits, so the MSE columns compare trends, not values. The
orientation error is the study's quaternion pseudometric min(|q1 - q2|, |q1 + q2|).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from functools import cache, partial
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from robomodel.bench.report import first, fmt, pyplot, save_figure, write_markdown
from robomodel.bench.reported import IK_STUDY_REPORTED, IK_STUDY_SOURCE
from robomodel.bench.specs import (
    SEED,
    array,
    check,
    integer,
    mapping,
    number,
    record,
    settings_from_dict,
    string,
)
from robomodel.errors import ConfigError

__all__ = ["IkStudy", "IkStudySpec", "StudyCell"]

ENCODINGS = ("none", "quaternion", "matrix", "6d")
SCALERS = ("none", "standard", "minmax", "maxabs", "robust")
NETWORKS = ("simple-mlp", "deep-mlp", "subnet-mlp", "cnn", "simple-rnn", "lstm")
CURRICULA = ("none", "distance-plateau", "distance-threshold", "count-plateau", "count-threshold")
TABLES = ("encoding", "scaler", "network", "curriculum", "classic")


_CAPS = mapping(integer(1), keys=NETWORKS)
# The settings of the reproduction, their types and ranges.
SCHEMA = record(
    {
        "robot": string(),
        "samples_small": integer(100),
        "samples": integer(100),
        "seed": SEED,
        "lr_start": number(exclusive_minimum=0),
        "lr_min": number(exclusive_minimum=0),
        "patience": integer(1),
        "max_epochs": integer(1),
        "epoch_caps": _CAPS,
        "train_caps": _CAPS,
        "curriculum_parts": integer(1),
        "ours_params": mapping(),
        "ours_epochs": integer(1),
        "tables": array(string(TABLES)),
    }
)


@dataclass(frozen=True)
class IkStudySpec:
    """The scale and settings of the reproduction (defaults: about 15 minutes on 2 cores)."""

    robot: str = "tiago-arm"
    samples_small: int = 10_000  # Tables 2 and 3 (the study's size)
    samples: int = 20_000  # Tables 4-6 (the study: 100,000)
    seed: int = 0
    lr_start: float = 0.1
    lr_min: float = 1e-4
    patience: int = 10
    max_epochs: int = 200  # the study: 500
    epoch_caps: dict[str, int] = field(
        default_factory=lambda: {"deep-mlp": 10, "cnn": 10, "lstm": 2}
    )
    train_caps: dict[str, int] = field(default_factory=lambda: {"lstm": 1000})
    curriculum_parts: int = 4
    # Ours: a 4 x 256 SiLU MLP trained on the pose distance (rho = 0.2 m/rad).
    ours_params: dict[str, Any] = field(
        default_factory=lambda: {"num_layers": [4], "units": [256], "activation": "silu"}
    )
    ours_epochs: int = 40
    tables: tuple[str, ...] = TABLES

    def __post_init__(self) -> None:
        check(self.to_dict(), SCHEMA, "IkStudySpec")
        if self.samples_small < 100 or self.samples < 100:
            raise ConfigError("the study needs at least 100 samples per data set")
        unknown = set(self.tables) - set(TABLES)
        if unknown:
            raise ConfigError(f"unknown tables {sorted(unknown)}; choose from {TABLES}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class StudyCell:
    table: str
    variant: str

    @property
    def key(self) -> str:
        return f"{self.table}/{self.variant}"


@cache
def _data(robot: str, n: int, seed: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(q, pose) train / validation / test of ``n`` filtered FK samples, duplicates removed."""
    from robomodel import collect
    from robomodel.data.preprocess import remove_input_duplicates, split

    traj = collect.fk_samples(
        robot, n, seed, min_height=0.3, max_distance=0.8, distance_from="arm_1_link"
    )[0]
    pose, q, _ = remove_input_duplicates(np.asarray(traj.pose), np.asarray(traj.q))
    return {k: (y, x) for k, (x, y) in split(pose, q, seed=seed).items()}


def _pseudometric(model: Any, q: np.ndarray, pose: np.ndarray) -> np.ndarray:
    from robomodel.eval.orientation import quaternion_pseudometric

    _, R = model.kinematics_.fk(q)
    return quaternion_pseudometric(Rotation.from_matrix(R).as_quat(), pose[:, 3:7])


class IkStudy:
    """The study as the benchmark engine sees it."""

    name = "ik-study"

    def __init__(self, spec: IkStudySpec) -> None:
        self.spec = spec

    @classmethod
    def from_spec(cls, settings: Mapping[str, Any], source: str, out: Path) -> IkStudy:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        return cls(settings_from_dict(IkStudySpec, settings, source))

    def spec_dict(self) -> dict[str, Any]:
        return self.spec.to_dict()

    def cells(self) -> list[StudyCell]:
        variants = {
            "encoding": ENCODINGS,
            "scaler": SCALERS,
            "network": NETWORKS,
            "curriculum": CURRICULA,
            "classic": ("solvers",),
        }
        return [StudyCell(t, v) for t in self.spec.tables for v in variants[t]]

    def groups(self, cells: list[StudyCell]) -> list[list[StudyCell]]:
        # The heaviest first, so that two workers finish together.
        order = {"lstm": 0, "deep-mlp": 1, "solvers": 2, "cnn": 3}
        return [[c] for c in sorted(cells, key=lambda c: order.get(c.variant, 9))]

    def cell_label(self, cell: StudyCell) -> str:
        return cell.key

    def cell_inputs(self, cell: StudyCell) -> dict[str, Any]:
        return self.spec.to_dict() | {"tables": None}

    def data_checksum(self, cell: StudyCell) -> str:
        return f"fk-samples:{self.spec.robot}:{self.spec.samples_small}:{self.spec.samples}"

    # -- cells ------------------------------------------------------------------------------

    def _config(self, network: str = "simple-mlp", **changes: Any) -> Any:
        from robomodel.models.inverse_kinematics import TrainingConfig

        s = self.spec
        epochs = min(s.max_epochs, s.epoch_caps.get(network, s.max_epochs))
        return TrainingConfig(
            lr_start=s.lr_start,
            lr_min=s.lr_min,
            patience=s.patience,
            max_epochs=epochs,
            **changes,
        )

    def _train(
        self,
        data: dict,
        network: str,
        encoding: str,
        scaler: str,
        config: Any,
        parts: Any = None,
        params: dict | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        from robomodel.models.inverse_kinematics import InverseKinematics

        q, pose = data["train"]
        cap = self.spec.train_caps.get(network)
        if cap is not None and cap < len(q):
            q, pose = q[:cap], pose[:cap]
        model = InverseKinematics(
            self.spec.robot, network, encoding, scaler, params, config, seed=self.spec.seed
        )
        start = time.perf_counter()
        model.fit(q, pose, data["validation"], parts=parts)
        info = {
            "train_seconds": time.perf_counter() - start,
            "epochs": len(model.history_),
            "n_train": len(q),
        }
        return model, info

    def _scores(self, model: Any, data: dict) -> dict[str, float]:
        q_test, pose_test = data["test"]
        q = model.predict(pose_test)
        _, half = model._joint_scale()
        position, angle = model.pose_errors(q, pose_test)
        return {
            "mse": float(np.mean(((q - q_test) / half) ** 2)),
            "position_error_m": float(np.mean(position)),
            "orientation": float(np.mean(_pseudometric(model, q, pose_test))),
            "orientation_error_rad": float(np.mean(angle)),
        }

    def run_cell(self, cell: StudyCell) -> list[dict[str, Any]]:
        import torch

        torch.manual_seed(self.spec.seed)
        s = self.spec
        base = {"table": cell.table, "variant": cell.variant}
        if cell.table == "classic":
            return self._classic(base)
        small = cell.table in ("encoding", "scaler")
        data = _data(s.robot, s.samples_small if small else s.samples, s.seed)
        network, encoding, scaler, parts, config = "simple-mlp", "quaternion", "robust", None, None
        if cell.table == "encoding":
            encoding, scaler = cell.variant, "none"
        elif cell.table == "scaler":
            scaler = cell.variant
        elif cell.table == "network":
            network = cell.variant
        elif cell.variant != "none":
            from robomodel.data.preprocess import curriculum
            from robomodel.robots import load

            mode, _, move = cell.variant.partition("-")
            robot = load(s.robot)
            anchor = robot.position(robot.neutral(), "arm_1_link")
            parts = curriculum(data["train"][1][:, :3], anchor, s.curriculum_parts, mode)
            config = self._config(curriculum=move)
        config = config or self._config(network)
        model, info = self._train(data, network, encoding, scaler, config, parts)
        base |= {"network": network, "encoding": encoding, "scaler": scaler, **info}
        return [{**base, "metric": k, "value": v} for k, v in self._scores(model, data).items()]

    def _classic(self, base: dict[str, Any]) -> list[dict[str, Any]]:
        """Table 6: SubnetMlp vs NR and LM from zeros; ours: pose-loss MLP, seeded NR/LM, hybrid."""
        from robomodel import ik
        from robomodel.models.inverse_kinematics import TrainingConfig
        from robomodel.robots import load

        s = self.spec
        robot = load(s.robot)
        data = _data(s.robot, s.samples, s.seed)
        q_test, pose_test = data["test"]
        rotations = Rotation.from_quat(pose_test[:, 3:7]).as_matrix()
        subnet, info_subnet = self._train(
            data, "subnet-mlp", "quaternion", "robust", self._config()
        )
        ours_config = TrainingConfig(
            lr_start=1e-3,
            lr_min=1e-6,
            lr_factor=0.3,
            patience=3,
            max_epochs=s.ours_epochs,
            batch_size=512,
            loss="pose",
        )
        ours, info_ours = self._train(
            data, "deep-mlp", "quaternion", "standard", ours_config, params=s.ours_params
        )

        def one_by_one(method: Any, seeds: Any) -> np.ndarray:
            return np.array(
                [
                    method(robot, p, R, q0).q
                    for p, R, q0 in zip(pose_test[:, :3], rotations, seeds, strict=True)
                ]
            )

        zeros = [None] * len(pose_test)
        methods = {
            "subnet-mlp": lambda: subnet.predict(pose_test),
            "nr": lambda: one_by_one(ik.newton_raphson, zeros),
            "lm": lambda: one_by_one(ik.levenberg_marquardt, zeros),
            "pose-mlp (ours)": lambda: ours.predict(pose_test),
            "nr from pose-mlp (ours)": lambda: one_by_one(
                ik.newton_raphson, ours.predict(pose_test)
            ),
            "lm from pose-mlp (ours)": lambda: one_by_one(
                ik.levenberg_marquardt, ours.predict(pose_test)
            ),
            "hybrid (ours)": lambda: ik.hybrid_solve(ours, pose_test).q,
        }
        records = []
        for name, solve in methods.items():
            start = time.perf_counter()
            q = solve()
            seconds = time.perf_counter() - start
            reached = robot.fk(q)
            position = np.linalg.norm(reached.position - pose_test[:, :3], axis=1)
            angle = Rotation.from_matrix(
                rotations @ np.swapaxes(reached.rotation, 1, 2)
            ).magnitude()
            solved = (position <= 1e-5) & (angle <= 1e-5)
            info = info_subnet if name == "subnet-mlp" else info_ours if "ours" in name else {}
            row = {**base, "method": name, "n_poses": len(q), **info}
            values = {
                "joint_mse": float(np.mean((q - q_test) ** 2)),
                "failures": int(np.sum(~solved)),
                "success_rate": float(np.mean(solved)),
                "success_rate_1mm": float(np.mean((position <= 1e-3) & (angle <= 1e-2))),
                "position_error_m": float(np.mean(position)),
                "seconds_total": seconds,
            }
            records += [{**row, "metric": k, "value": v} for k, v in values.items()]
        return records

    # -- outputs ----------------------------------------------------------------------------

    def write_outputs(
        self, records: list[dict[str, Any]], out: Path, arrays: dict[str, Any]
    ) -> None:
        write_tables(records, self.spec, out / "results.md")
        write_figure(records, out / "ik_study.png")


_TITLES = {
    "encoding": "Table 2: orientation encodings (SimpleMlp, {small} samples, not normalised)",
    "scaler": "Table 3: normalisations (SimpleMlp, quaternions, {small} samples)",
    "network": "Table 4: the six networks ({n} samples, quaternions, robust scaling)",
    "curriculum": "Table 5: curricula (SimpleMlp, {parts} nested parts, {n} samples)",
}


# Four significant digits in g notation (0.008888, 2.756e+04), as the study's tables print.
_g4 = partial(fmt, digits=4, fixed_range=None)


def write_tables(records: list[dict], spec: IkStudySpec, path: Path) -> None:
    """results.md: each of the study's tables, ours beside the study's numbers."""
    lines = [
        "# The TIAGo deep-learning IK study, reproduced",
        "",
        f"Study: {IK_STUDY_SOURCE}. Ours: {spec.samples_small:,} / {spec.samples:,} samples "
        f"(the study: 10,000 / 100,000), at most {spec.max_epochs} epochs (the study: 500), "
        f"caps {spec.epoch_caps} epochs and {spec.train_caps} training samples; seed "
        f"{spec.seed}. MSE: ours over joints scaled to [-1, 1] by the limits, the study's "
        "over its normalised outputs (trends compare, values do not). Orientation: the "
        "quaternion pseudometric min(|q1 - q2|, |q1 + q2|).",
        "",
    ]
    variants = {
        "encoding": ENCODINGS,
        "scaler": SCALERS,
        "network": NETWORKS,
        "curriculum": CURRICULA,
    }
    for table, names in variants.items():
        if table not in spec.tables:
            continue
        title = _TITLES[table].format(
            small=f"{spec.samples_small:,}", n=f"{spec.samples:,}", parts=spec.curriculum_parts
        )
        lines += [
            f"## {title}",
            "",
            "| variant | MSE | study | position error (m) | study | orientation | study "
            "| angle (rad) | epochs | train s |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for v in names:
            ours = {
                m: first(records, table=table, variant=v, metric=m)
                for m in ("mse", "position_error_m", "orientation", "orientation_error_rad")
            }
            if ours["mse"] is None:
                continue
            study = IK_STUDY_REPORTED.get((table, v), {})
            r = ours["mse"]
            lines.append(
                f"| {v} | {_g4(r['value'])} | {_g4(study.get('mse'))} "
                f"| {_g4(ours['position_error_m']['value'])} "
                f"| {_g4(study.get('position_error_m'))} "
                f"| {_g4(ours['orientation']['value'])} | {_g4(study.get('orientation'))} "
                f"| {_g4(ours['orientation_error_rad']['value'])} | {r['epochs']} "
                f"| {r['train_seconds']:.0f} |"
            )
        lines.append("")
    if "classic" in spec.tables:
        lines += [
            f"## Table 6: networks against classic solvers ({spec.samples:,} samples; the test "
            "poses)",
            "",
            "NR and LM start at all joints 0 (clipped into the limits), as the study's KDL "
            "solvers; failures: poses not within 1e-5 m and 1e-5 rad (TRAC-IK's test). The "
            "study does not size its test set (its text says ~13 % failures, its table 9456).",
            "",
            "| method | joint MSE (rad^2) | study | failures | study | of poses | success 1 mm "
            "| position error (m) | seconds | study |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        methods = [r["method"] for r in records if r["table"] == "classic"]
        for m in dict.fromkeys(methods):
            row = {r["metric"]: r for r in records if r["table"] == "classic" and r["method"] == m}
            study = IK_STUDY_REPORTED.get(("classic", m), {})
            lines.append(
                f"| {m} | {_g4(row['joint_mse']['value'])} | {_g4(study.get('joint_mse'))} "
                f"| {row['failures']['value']} | {_g4(study.get('failures'))} "
                f"| {row['failures']['n_poses']} | {_g4(row['success_rate_1mm']['value'])} "
                f"| {_g4(row['position_error_m']['value'])} "
                f"| {_g4(row['seconds_total']['value'])} | {_g4(study.get('seconds_total'))} |"
            )
        lines.append("")
    write_markdown(path, lines)


def write_figure(records: list[dict], path: Path) -> None:
    """Mean position error per variant of Tables 2-5, ours beside the study's."""
    plt = pyplot()
    tables = [
        t
        for t in ("encoding", "scaler", "network", "curriculum")
        if t in {r["table"] for r in records}
    ]
    if not tables:
        return
    fig, axes = plt.subplots(1, len(tables), figsize=(4.2 * len(tables), 3.6), squeeze=False)
    for ax, table in zip(axes[0], tables, strict=True):
        rows = [r for r in records if r["table"] == table and r["metric"] == "position_error_m"]
        names = [r["variant"] for r in rows]
        x = np.arange(len(names))
        study = [
            IK_STUDY_REPORTED.get((table, n), {}).get("position_error_m", np.nan) for n in names
        ]
        ax.bar(x - 0.2, [r["value"] for r in rows], 0.4, label="ours")
        ax.bar(x + 0.2, study, 0.4, label="study")
        ax.set_xticks(x, names, rotation=40, ha="right", fontsize=8)
        ax.set_title(table)
        ax.set_ylabel("mean position error (m)")
    axes[0][0].legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
