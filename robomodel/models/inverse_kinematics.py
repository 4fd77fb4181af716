"""Learned inverse kinematics: a network from the target pose to the joint values.

The pipeline of the TIAGo study: the target pose is encoded (position only,
quaternion, rotation matrix or the 6-D encoding), scaled by a scikit-learn
scaler fitted on the training poses; the joints are scaled to [-1, 1] by the
robot's limits (the networks end in tanh). Training minimises the MSE with
Adam; the learning rate starts at ``lr_start`` and drops tenfold each time
the validation loss stalls for ``patience`` epochs, down to ``lr_min``.

The study's loss is the joint-space MSE, which for a redundant arm averages
the many joint solutions of one pose into something that solves none of them.
``loss="pose"`` trains through a differentiable forward kinematics
(:class:`~robomodel.robots.torch_kinematics.TorchKinematics`) instead, on the
per-sample pose distance

    d_i = sqrt( |p(q_i) - p*_i|^2 + rho^2 |R(q_i) - R*_i|_F^2 / 2 ),

(m; |R - R*|_F^2 / 2 = 2 (1 - cos theta) ~ theta^2, so ``rho`` (m/rad) weighs
an orientation error of theta rad like rho * theta metres), averaged over the
batch; ``"joint+pose"`` adds ``joint_weight`` times the joint MSE, which keeps
the network near the generating solutions while the pose term picks one.

Curricula: the training set comes as K nested parts (easiest first). In the
``"plateau"`` mode the study's callback moves to the next part when the
validation loss stalls at the minimum learning rate, and resets the rate; in
``"threshold"`` mode it moves on once the validation loss falls below a
threshold that starts at ``threshold`` and is multiplied by
``threshold_decay`` at each move. After the last part training stops at the
next stall, or at ``max_epochs``.

Each epoch logs the validation MSE (scaled joints), the mean position error
of the achieved pose (m, through the robot's forward kinematics) and its
mean rotation angle (rad).
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Self

import numpy as np
from scipy.spatial.transform import Rotation

from robomodel.data import Trajectory
from robomodel.data.encodings import encode
from robomodel.data.preprocess import make_scaler, split
from robomodel.errors import ConfigError, ModelError
from robomodel.models.base import (
    Model,
    _where,
    as_trajectories,
    keep_robot_record,
    rebuild_robot,
)
from robomodel.robots import resolve
from robomodel.robots.batch import BatchKinematics
from robomodel.saving import Saveable, register

__all__ = ["LOSSES", "InverseKinematics", "TrainingConfig"]

LOSSES = ("joint", "pose", "joint+pose")


def _are_trajectories(validation: object) -> bool:
    """Whether validation data are trajectories (rather than a (q, pose) pair of arrays)."""
    if isinstance(validation, Trajectory):
        return True
    return (
        isinstance(validation, Iterable)
        and not isinstance(validation, np.ndarray)
        and all(isinstance(v, Trajectory) for v in validation)
    )


@register
@dataclass(frozen=True)
class TrainingConfig:
    """How a network is trained (the study's settings by default)."""

    lr_start: float = 0.1
    lr_min: float = 1e-4
    patience: int = 10
    max_epochs: int = 500
    batch_size: int = 256
    curriculum: str = "none"  # "none", "plateau" or "threshold"
    threshold: float = 0.3
    threshold_decay: float = 0.5
    lr_factor: float = 0.1  # the rate is multiplied by this at each stall
    loss: str = "joint"  # "joint" (the study's MSE), "pose" or "joint+pose"
    rho: float = 0.2  # pose loss: metres per radian of orientation error
    joint_weight: float = 0.01  # "joint+pose": weight of the joint MSE

    def __post_init__(self) -> None:
        if not 0 < self.lr_min <= self.lr_start:
            raise ConfigError("need 0 < lr_min <= lr_start")
        if self.patience < 1 or self.max_epochs < 1 or self.batch_size < 1:
            raise ConfigError("patience, max_epochs and batch_size must be >= 1")
        if self.curriculum not in ("none", "plateau", "threshold"):
            raise ConfigError(f"curriculum must be none, plateau or threshold: {self.curriculum!r}")
        if self.loss not in LOSSES:
            raise ConfigError(f"loss must be one of {', '.join(LOSSES)}: {self.loss!r}")
        if not 0 < self.lr_factor < 1:
            raise ConfigError(f"lr_factor must be in (0, 1), got {self.lr_factor}")
        if self.rho < 0 or self.joint_weight < 0:
            raise ConfigError("rho and joint_weight must be >= 0")


class InverseKinematics(Saveable, Model):
    """q = f(pose) for ``robot``, learned by a PyTorch network.

    The task ``inverse-kinematics`` of :class:`~robomodel.models.base.Model`: inputs the
    end-effector ``pose`` (7 columns: position, quaternion x y z w), outputs ``q`` (the
    robot's joints, in its order). A trajectory's poses are its recorded ones, else the
    robot's forward kinematics of its q; :meth:`targets` are its q. ``predict(pose)``
    with an array, as in earlier versions, is :meth:`predict_arrays`.

    Parameters
    ----------
    robot : a registry name or the path of a URDF (:func:`robomodel.robots.resolve`;
        default ``tiago-arm``). A model fitted on a URDF file saves its text and loads
        without the file.
    network : a name of ``robomodel.learners.neural.ik_networks.NETWORKS``, or a
        callable (n_inputs, n_outputs) -> torch.nn.Module.
    encoding : orientation encoding of the input (:mod:`robomodel.data.encodings`).
    scaler : input scaler (:func:`robomodel.data.preprocess.make_scaler`).
    network_params : keyword arguments of the network.
    config : :class:`TrainingConfig`.
    seed : seeds the network's initialisation and the batch order (and the validation
        samples :meth:`fit` holds out when given none).
    """

    task = "inverse-kinematics"
    input_fields = ("pose",)
    output_fields = ("q",)
    _fitted_by = "net_"

    def __init__(
        self,
        robot: str = "tiago-arm",
        network: str | Callable[[int, int], Any] = "simple-mlp",
        encoding: str = "quaternion",
        scaler: str = "robust",
        network_params: dict[str, Any] | None = None,
        config: TrainingConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.robot = robot
        self.network = network
        self.encoding = encoding
        self.scaler = scaler
        self.network_params = network_params or {}
        self.config = config or TrainingConfig()
        self.seed = seed

    # -- scaling ----------------------------------------------------------------------------

    def _joint_scale(self) -> tuple[np.ndarray, np.ndarray]:
        limits = self.robot_.limits
        lower = np.where(np.isfinite(limits.lower), limits.lower, -np.pi)
        upper = np.where(np.isfinite(limits.upper), limits.upper, np.pi)
        return (lower + upper) / 2, (upper - lower) / 2

    def _inputs(self, pose: np.ndarray) -> np.ndarray:
        return self.scaler_.transform(encode(np.asarray(pose, dtype=np.float64), self.encoding))

    def _build(self, n_inputs: int, n_outputs: int) -> Any:
        if callable(self.network):
            return self.network(n_inputs, n_outputs)
        from robomodel.learners.neural.ik_networks import build

        return build(self.network, n_inputs, n_outputs, **self.network_params)

    # -- training ---------------------------------------------------------------------------

    def fit(
        self,
        trajectories: Trajectory | Iterable[Trajectory] | np.ndarray | None = None,
        pose: np.ndarray | None = None,
        validation: tuple[np.ndarray, np.ndarray] | Trajectory | Iterable[Trajectory] | None = None,
        parts: Sequence[np.ndarray] | None = None,
        log: str | Path | None = None,
        progress: Callable[[dict[str, float]], None] | None = None,
        *,
        q: np.ndarray | None = None,
    ) -> Self:
        """Train on the joints of every sample and their poses; validate on ``validation``.

        Two forms. ``fit(trajectories)``: the q of every sample of a Trajectory or an
        iterable of them, with its recorded pose (else the robot's forward kinematics of
        q); their joints must be the robot's, in its order. ``fit(q, pose, validation)``
        (the form of earlier versions; ``q=`` also by keyword): joints ``q`` (N, n) and
        their poses (N, 7).

        ``validation``: trajectories, a pair (q, pose) of arrays, or None: a seeded 10 %
        of the training samples (``seed``), which then do not train. ``parts``: nested
        index arrays into the training set (a curriculum), easiest first; ``log``: a CSV
        file of the per-epoch history (and, when the tensorboard package is installed,
        the same as scalars in ``LOG.tensorboard/``); ``progress``: called with each
        epoch's history row.
        """
        if q is not None:
            if trajectories is not None:
                raise ConfigError("give the training data once: trajectories or q=, not both")
            trajectories = q
        if trajectories is None:
            raise ConfigError("fit needs trajectories, or joints q and their poses")
        self._set_robot()
        trajs = None
        if pose is None:
            trajs = as_trajectories(trajectories, type(self).__name__)
            for traj in trajs:
                self._check_joints(traj)
            q_train = np.vstack([t.q for t in trajs])
            pose_train = np.vstack([self._poses(t) for t in trajs])
        else:
            q_train, pose_train = trajectories, pose
        if validation is None:
            if parts is not None:
                raise ConfigError(
                    "a curriculum's parts index the training samples: give validation data"
                )
            held = split(q_train, pose_train, (0.9, 0.1, 0.0), seed=self.seed)
            (q_train, pose_train), validation = held["train"], held["validation"]
        elif _are_trajectories(validation):
            checked = as_trajectories(validation, type(self).__name__)
            for traj in checked:
                self._check_joints(traj)
            validation = (
                np.vstack([t.q for t in checked]),
                np.vstack([self._poses(t) for t in checked]),
            )
        self._train(q_train, pose_train, validation, parts, log, progress)
        if trajs is not None:
            self._record_data(trajs)
        else:  # arrays name no robot nor rate: the record is the robot's joints
            self.data_robot_, self.data_urdf_digest_, self.rate_hz_ = None, None, None
            self.joint_names_ = self.robot_.joint_names
        self.n_joints_ = self.robot_.n_joints
        return self

    def _set_robot(self) -> None:
        self.robot_ = resolve(self.robot)
        keep_robot_record(self, self.robot_)
        if hasattr(self, "robot_urdf_"):  # the chain's joints, to rebuild it in that order
            self.robot_joints_ = self.robot_.joint_names
        elif hasattr(self, "robot_joints_"):
            del self.robot_joints_
        self.kinematics_ = BatchKinematics(self.robot_)

    def _check_joints(self, traj: Trajectory) -> None:
        if tuple(traj.joint_names) != self.robot_.joint_names:
            raise ModelError(
                f"{_where(traj)} has joints {list(traj.joint_names)}; the robot "
                f"{self.robot!r} of this InverseKinematics has {list(self.robot_.joint_names)} "
                "(expected the same joints, in the same order)"
            )

    def _poses(self, traj: Trajectory) -> np.ndarray:
        """(T, 7) poses of ``traj``: recorded, else the robot's forward kinematics of q."""
        if traj.pose is not None:
            return np.asarray(traj.pose)
        return self.robot_.fk(np.asarray(traj.q)).as_array()

    def _train(
        self,
        q: np.ndarray,
        pose: np.ndarray,
        validation: tuple[np.ndarray, np.ndarray],
        parts: Sequence[np.ndarray] | None,
        log: str | Path | None,
        progress: Callable[[dict[str, float]], None] | None,
    ) -> None:
        import torch

        cfg = self.config
        q, pose = np.asarray(q, dtype=np.float64), np.asarray(pose, dtype=np.float64)
        if q.shape[1] != self.robot_.n_joints or len(q) != len(pose):
            raise ConfigError(f"q must be (N, {self.robot_.n_joints}) beside a pose per row")
        self.scaler_ = make_scaler(self.scaler).fit(encode(pose, self.encoding))
        centre, half = self._joint_scale()
        x = torch.as_tensor(self._inputs(pose), dtype=torch.float32)
        y = torch.as_tensor((q - centre) / half, dtype=torch.float32)
        q_val, pose_val = (np.asarray(a, dtype=np.float64) for a in validation)
        xv = torch.as_tensor(self._inputs(pose_val), dtype=torch.float32)
        yv = torch.as_tensor((q_val - centre) / half, dtype=torch.float32)
        torch.manual_seed(self.seed)
        self.net_ = self._build(x.shape[1], y.shape[1])
        self._objective = self._make_objective(pose)
        self._objective_val = self._make_objective(pose_val)
        optimiser = torch.optim.Adam(self.net_.parameters(), lr=cfg.lr_start)
        rng = np.random.default_rng(self.seed)
        parts = [np.arange(len(x))] if parts is None or cfg.curriculum == "none" else list(parts)
        part, lr, best, stalled, threshold = 0, cfg.lr_start, np.inf, 0, cfg.threshold
        self.history_: list[dict[str, float]] = []
        for epoch in range(cfg.max_epochs):
            rows = parts[part]
            self.net_.train()
            order = torch.as_tensor(rng.permutation(rows))
            for s in range(0, len(order), cfg.batch_size):
                batch = order[s : s + cfg.batch_size]
                optimiser.zero_grad(set_to_none=True)
                loss = self._objective(self.net_(x[batch]), y[batch], batch)
                loss.backward()
                optimiser.step()
            val = self._validate(xv, yv, pose_val)
            self.history_.append({"epoch": epoch, "part": part, "lr": lr, **val})
            if progress is not None:
                progress(self.history_[-1])
            if val["loss"] < best - 1e-12:
                best, stalled = val["loss"], 0
            else:
                stalled += 1
            move = (cfg.curriculum == "threshold" and val["loss"] < threshold) or (
                cfg.curriculum == "plateau" and stalled >= cfg.patience and lr <= cfg.lr_min
            )
            if move and part < len(parts) - 1:
                part, lr, best, stalled = part + 1, cfg.lr_start, np.inf, 0
                threshold *= cfg.threshold_decay
            elif stalled >= cfg.patience:
                if lr <= cfg.lr_min:
                    break  # stalled at the smallest rate, on the last part: done
                lr, stalled = max(lr * cfg.lr_factor, cfg.lr_min), 0
            for group in optimiser.param_groups:
                group["lr"] = lr
        del self._objective, self._objective_val
        if log is not None:
            self._write_log(Path(log))

    def _make_objective(self, pose: np.ndarray) -> Callable[[Any, Any, Any], Any]:
        """The training loss of network outputs against targets, rows ``batch`` of ``pose``."""
        import torch

        cfg = self.config
        if cfg.loss == "joint":
            return lambda out, y, batch: torch.nn.functional.mse_loss(out, y)
        from robomodel.robots.torch_kinematics import TorchKinematics

        fk = TorchKinematics(self.robot_)
        centre, half = (torch.as_tensor(a, dtype=torch.float32) for a in self._joint_scale())
        p_star = torch.as_tensor(pose[:, :3], dtype=torch.float32)
        R_star = torch.as_tensor(Rotation.from_quat(pose[:, 3:7]).as_matrix(), dtype=torch.float32)
        rho2, w = cfg.rho**2, cfg.joint_weight if cfg.loss == "joint+pose" else 0.0

        def objective(out: Any, y: Any, batch: Any) -> Any:
            p, R = fk.fk(out * half + centre)
            sq = ((p - p_star[batch]) ** 2).sum(1) + rho2 / 2 * ((R - R_star[batch]) ** 2).sum(
                (1, 2)
            )
            loss = torch.sqrt(sq + 1e-12).mean()
            return loss + w * torch.nn.functional.mse_loss(out, y) if w else loss

        return objective

    def _validate(self, xv: Any, yv: Any, pose_val: np.ndarray) -> dict[str, float]:
        import torch

        self.net_.eval()
        with torch.no_grad():
            out = self.net_(xv)
            mse = float(torch.nn.functional.mse_loss(out, yv))
            loss = float(self._objective_val(out, yv, slice(None)))
        centre, half = self._joint_scale()
        q = out.numpy().astype(np.float64) * half + centre
        position, angle = self.pose_errors(q, pose_val)
        return {
            "loss": loss,
            "mse": mse,
            "position_error_m": float(np.mean(position)),
            "orientation_error_rad": float(np.mean(angle)),
        }

    def pose_errors(self, q: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per row: distance (m) and rotation angle (rad) between FK(q) and the target pose."""
        p, R = self.kinematics_.fk(q)
        target = Rotation.from_quat(pose[:, 3:7]).as_matrix()
        angle = Rotation.from_matrix(target @ np.swapaxes(R, 1, 2)).magnitude()
        return np.linalg.norm(p - pose[:, :3], axis=1), angle

    def _write_log(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(self.history_[0]))
            writer.writeheader()
            writer.writerows(self.history_)
        self._write_tensorboard(path.with_suffix(".tensorboard"))

    def _write_tensorboard(self, folder: Path) -> None:
        """The same history as TensorBoard scalars, when the tensorboard package is installed."""
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:  # tensorboard is optional: the CSV log holds the same numbers
            return
        with SummaryWriter(log_dir=str(folder)) as writer:
            for row in self.history_:
                for key, value in row.items():
                    if key != "epoch":
                        writer.add_scalar(f"validation/{key}", value, int(row["epoch"]))

    # -- saving -----------------------------------------------------------------------------

    def _state_to_save(self) -> dict[str, Any]:
        """Everything but the torch network, the robot and its kinematics; the weights as arrays."""
        if callable(self.network):
            raise ModelError("a network given as a callable cannot be saved: name one of NETWORKS")
        skip = ("net_", "robot_", "kinematics_")
        # Private attributes (the training objectives while fitting) are not part of the model.
        state = {k: v for k, v in vars(self).items() if k not in skip and not k.startswith("_")}
        if "net_" in vars(self):
            weights = self.net_.state_dict()
            state["net_weights_"] = [weights[k].detach().numpy().copy() for k in weights]
            state["n_io_"] = (int(self.scaler_.n_features_in_), int(self.robot_.n_joints))
        return state

    def _after_load(self) -> None:
        import torch

        weights = self.__dict__.pop("net_weights_", None)
        if weights is None:
            return
        self.robot_ = rebuild_robot(self, self.robot, getattr(self, "robot_joints_", None))
        self.kinematics_ = BatchKinematics(self.robot_)
        self.net_ = self._build(*self.n_io_)
        keys = list(self.net_.state_dict())
        self.net_.load_state_dict(
            {k: torch.from_numpy(np.array(w)) for k, w in zip(keys, weights, strict=True)}
        )
        self.net_.eval()

    # -- use --------------------------------------------------------------------------------

    def predict(self, traj: Trajectory | np.ndarray, *, allow_mismatch: bool = False) -> np.ndarray:
        """Joint values (T, n) for the poses of a trajectory (checked against the record).

        An array of poses (N, 7) is the form of earlier versions: :meth:`predict_arrays`.
        """
        if not isinstance(traj, Trajectory):
            return self.predict_arrays(traj)
        return super().predict(traj, allow_mismatch=allow_mismatch)

    def input_arrays(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """The poses (T, 7) of ``traj``: recorded, else the robot's forward kinematics of q."""
        self._require_fitted()
        return {"pose": self._poses(traj)}

    def targets(self, traj: Trajectory) -> np.ndarray:
        """The joints q (T, n) of ``traj``."""
        return np.asarray(traj.q)

    def _layout_joints(self) -> tuple[str, ...]:
        self._require_fitted()
        return tuple(self.robot_.joint_names)

    def predict_arrays(self, pose: np.ndarray) -> np.ndarray:
        """Joint values (N, n) for target poses (N, 7), within the joint limits."""
        import torch

        self._require_fitted()
        self.net_.eval()
        with torch.no_grad():
            out = self.net_(torch.as_tensor(self._inputs(pose), dtype=torch.float32)).numpy()
        centre, half = self._joint_scale()
        return self.robot_.limits.clip(out.astype(np.float64) * half + centre)

    def training_config(self) -> dict[str, Any]:
        """The training settings, for a results spec."""
        return asdict(self.config)
