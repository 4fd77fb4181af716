"""The IK study's cells: the data, the training and :class:`IkStudy`."""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from robomodel.bench.specs import FromSettings
from robomodel.bench.studies.ik_study.report import write_figure, write_tables
from robomodel.bench.studies.ik_study.spec import (
    CURRICULA,
    ENCODINGS,
    NETWORKS,
    SCALERS,
    IkStudySpec,
)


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


class IkStudy(FromSettings):
    """The study as the benchmark engine sees it."""

    settings_class = IkStudySpec

    name = "ik-study"

    def __init__(self, spec: IkStudySpec) -> None:
        self.spec = spec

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
