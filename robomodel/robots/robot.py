"""A robot arm as a reduced Pinocchio model: the joints in play, in a given order.

Pinocchio computes the kinematics and dynamics; this class fixes which joints
move (the others are locked at their neutral value), in which order the data
lists them, which frame is the end effector, and gives every quantity for one
configuration (n,) or a batch (N, n).

Rigid-body dynamics, with M the joint-space mass matrix, C the Coriolis and
centrifugal terms and g the gravity torques::

    M(q) ddq + C(q, dq) dq + g(q) = tau

``inverse_dynamics`` is the recursive Newton-Euler algorithm (tau from ddq),
``forward_dynamics`` the articulated-body algorithm (ddq from tau).

Every public method refuses joint values that are complex, not numbers, NaN or
inf with a :class:`~robomodel.errors.DataError` naming the argument (``q``,
``dq``, ``ddq``, ``tau``) and, in a batch, the first bad row: Pinocchio would
turn them into NaN poses and torques, and a cast to float64 would drop an
imaginary part without a word.

A Robot is immutable: :func:`robomodel.robots.load` builds each robot once and
hands the same object to every caller, so nothing a caller does may change it.
Its attributes cannot be set, its index arrays are read-only, and
:attr:`Robot.model` is a copy of the Pinocchio model; variants
(:meth:`Robot.with_payload`, :meth:`Robot.with_gravity`, ``Robot(model, ...)``)
are new robots.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from robomodel.arrays import finite_array
from robomodel.errors import ConfigError, DataError

__all__ = ["Limits", "Pose", "Robot"]


@dataclass(frozen=True)
class Pose:
    """Poses of a frame in the base frame; leading dimensions are the batch.

    position (..., 3) in m; rotation (..., 3, 3); quaternion (..., 4) as
    (x, y, z, w), w last and w >= 0, as ROS and Pinocchio write it.
    """

    position: np.ndarray
    rotation: np.ndarray
    quaternion: np.ndarray

    def as_array(self) -> np.ndarray:
        """(..., 7): position then quaternion, as in :attr:`robomodel.data.Trajectory.pose`."""
        return np.concatenate([self.position, self.quaternion], axis=-1)


@dataclass(frozen=True)
class Limits:
    """Joint limits in the robot's joint order (rad, rad/s, N m).

    A continuous joint has position limits of -inf and inf; a limit the URDF
    leaves at zero (unknown) is reported as inf.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def sample(self, rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
        """(n, n_joints) configurations uniform within the limits shrunk by ``margin`` (rad).

        Continuous joints are sampled in [-pi + margin, pi - margin].
        """
        lower = np.where(np.isfinite(self.lower), self.lower, -np.pi) + margin
        upper = np.where(np.isfinite(self.upper), self.upper, np.pi) - margin
        if np.any(lower >= upper):
            raise ConfigError(f"margin {margin} rad leaves no room inside the joint limits")
        return rng.uniform(lower, upper, size=(n, lower.size))

    def clip(self, q: np.ndarray) -> np.ndarray:
        """q clipped into the position limits."""
        return np.clip(q, self.lower, self.upper)


def _batched(*fields: str) -> Callable[[Callable[..., np.ndarray]], Callable[..., np.ndarray]]:
    """Let a method of one configuration also take (N, n) arrays, row by row.

    The first ``len(fields)`` arguments are the joint arrays, named ``fields``
    (q, dq, ...) in errors; they are checked (real, finite, n columns). The rest
    (a frame name) pass through.
    """
    arity = len(fields)

    def decorate(method: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
        def wrapper(self: Robot, *args: Any, **kwargs: Any) -> np.ndarray:
            arrays = [
                finite_array(a, name, self.name) for a, name in zip(args, fields, strict=False)
            ]
            rest = args[arity:]
            for name, a in zip(fields, arrays, strict=False):
                if a.shape[-1:] != (self.n_joints,) or a.ndim > 2:
                    raise ConfigError(
                        f"{self.name}: {method.__name__} expects {name} of shape (n,) or (N, n) "
                        f"with n = {self.n_joints}, got {a.shape}"
                    )
            if all(a.ndim == 1 for a in arrays):
                return method(self, *arrays, *rest, **kwargs)
            rows = np.broadcast_arrays(*(np.atleast_2d(a) for a in arrays))
            return np.stack(
                [method(self, *row, *rest, **kwargs) for row in zip(*rows, strict=True)]
            )

        wrapper.__name__ = method.__name__
        wrapper.__doc__ = method.__doc__
        return wrapper

    return decorate


class Robot:
    """A kinematic tree reduced to ``joint_names``, in that order.

    Parameters
    ----------
    model : a Pinocchio model; joints not in ``joint_names`` are locked at their
        neutral value.
    joint_names : the moving joints, in the order the data lists them.
    end_effector : the default frame of :meth:`fk` and :meth:`jacobian`.
    name : a short name for tables and errors.
    source : where the model comes from (a URDF path), for people.
    urdf : the URDF text ``model`` was built from, where it must travel with the robot
        (:func:`robomodel.robots.resolve` of a file); empty otherwise.

    Notes
    -----
    A Robot is immutable and shared (see the module): setting an attribute
    raises AttributeError, and :attr:`model` returns a copy.

    Examples
    --------
    >>> from robomodel.robots import load
    >>> robot = load("planar-2r")
    >>> robot.fk([0.0, 0.0]).position.round(3).tolist()
    [1.0, 0.0, 0.0]
    """

    def __init__(
        self,
        model: pin.Model,
        joint_names: Sequence[str],
        end_effector: str,
        name: str = "",
        source: str = "",
        urdf: str = "",
    ) -> None:
        self.name = name or model.name
        self.source = source
        # The URDF text ``model`` was built from, when the robot came from a file that is not
        # in the registry: a model fitted on it saves this text, never the path.
        self.urdf = urdf
        self._frozen = False
        missing = [j for j in joint_names if not model.existJointName(j)]
        if missing:
            raise ConfigError(f"{self.name}: the model has no joint(s) {missing}")
        keep = set(joint_names)
        lock = [model.getJointId(n) for n in model.names[1:] if n not in keep]
        # Our own model, never the caller's object: a caller changing theirs cannot reach us.
        self._model = (
            pin.buildReducedModel(model, lock, pin.neutral(model)) if lock else model.copy()
        )
        self._data = self._model.createData()
        if not self._model.existFrame(end_effector):
            raise ConfigError(f"{self.name}: the model has no frame {end_effector!r}")
        for j in joint_names:
            joint = self._model.joints[self._model.getJointId(j)]
            if joint.nv != 1:
                raise ConfigError(f"{self.name}: joint {j} has {joint.nv} degrees of freedom")
        self.joint_names = tuple(joint_names)
        self.end_effector = end_effector
        # Column j of our arrays is joint joint_names[j]; Pinocchio orders joints by the tree,
        # and a continuous joint takes two numbers (cos, sin) in Pinocchio's configuration.
        joints = [self._model.joints[self._model.getJointId(j)] for j in joint_names]
        self._q_index = np.array([j.idx_q for j in joints])
        self._v_index = np.array([j.idx_v for j in joints])
        self._continuous = np.array([j.nq == 2 for j in joints])
        n = len(joints)
        # Our arrays are Pinocchio's own (no reordering, no continuous joint): the
        # conversions can hand them over as they are.
        self._native = (
            self._model.nq == self._model.nv == n
            and np.array_equal(self._q_index, np.arange(n))
            and np.array_equal(self._v_index, np.arange(n))
        )
        self._frame_id = self._model.getFrameId(end_effector)
        for index in (self._q_index, self._v_index, self._continuous):
            index.flags.writeable = False
        self._frozen = True

    def __setattr__(self, name: str, value: Any) -> None:
        # Robots are shared (robots.load caches them): a change would reach every user.
        if getattr(self, "_frozen", False):
            raise AttributeError(
                f"{self.name}: a Robot is read-only (it is shared by robots.load), cannot set "
                f"{name!r}; build a variant with with_payload, with_gravity or Robot(model, ...)"
            )
        object.__setattr__(self, name, value)

    @classmethod
    def from_urdf(
        cls, urdf: str | Path, joint_names: Sequence[str], end_effector: str, name: str = ""
    ) -> Robot:
        """The robot of a URDF file, reduced to ``joint_names``."""
        try:
            model = pin.buildModelFromUrdf(str(urdf))
        except (ValueError, RuntimeError) as err:
            raise ConfigError(f"cannot build a model from {urdf}: {err}") from err
        return cls(model, joint_names, end_effector, name=name or Path(urdf).stem, source=str(urdf))

    # -- description ------------------------------------------------------------------------

    @property
    def model(self) -> pin.Model:
        """A copy of the reduced Pinocchio model (yours to change: the robot keeps its own)."""
        return self._model.copy()

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def limits(self) -> Limits:
        """Position, velocity and effort limits from the model (the URDF)."""
        m = self._model
        lower = np.where(self._continuous, -np.inf, m.lowerPositionLimit[self._q_index])
        upper = np.where(self._continuous, np.inf, m.upperPositionLimit[self._q_index])
        velocity = m.velocityLimit[self._v_index].copy()
        effort = m.effortLimit[self._v_index].copy()
        return Limits(
            lower=lower,
            upper=upper,
            velocity=np.where(velocity > 0, velocity, np.inf),
            effort=np.where(effort > 0, effort, np.inf),
        )

    @property
    def frames(self) -> tuple[str, ...]:
        """Names of the model's frames (bodies, joints and fixed frames)."""
        return tuple(f.name for f in self._model.frames)

    @property
    def link_masses(self) -> dict[str, float]:
        """Mass moved by each joint (kg): its body with everything locked onto it."""
        return {
            name: float(self._model.inertias[self._model.getJointId(name)].mass)
            for name in self.joint_names
        }

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravitational acceleration in the base frame (m/s^2)."""
        return self._model.gravity.linear.copy()

    def neutral(self) -> np.ndarray:
        """The zero configuration, clipped into the limits."""
        return self.limits.clip(np.zeros(self.n_joints))

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, joints={list(self.joint_names)}, ee={self.end_effector!r})"

    # -- conversions ------------------------------------------------------------------------

    def _q(self, q: np.ndarray) -> np.ndarray:
        if self._native:
            return np.ascontiguousarray(q)
        q_pin = pin.neutral(self._model)
        plain = ~self._continuous
        q_pin[self._q_index[plain]] = q[plain]
        q_pin[self._q_index[self._continuous]] = np.cos(q[self._continuous])
        q_pin[self._q_index[self._continuous] + 1] = np.sin(q[self._continuous])
        return q_pin

    def _v(self, v: np.ndarray) -> np.ndarray:
        if self._native:
            return np.ascontiguousarray(v)
        v_pin = np.zeros(self._model.nv)
        v_pin[self._v_index] = v
        return v_pin

    def _from_v(self, v_pin: np.ndarray) -> np.ndarray:
        return np.asarray(v_pin)[self._v_index]

    def _frame(self, frame: str | None) -> int:
        if frame is None:
            return self._frame_id
        if not self._model.existFrame(frame):
            raise ConfigError(f"{self.name} has no frame {frame!r}")
        return self._model.getFrameId(frame)

    # -- kinematics -------------------------------------------------------------------------

    def fk(self, q: np.ndarray, frame: str | None = None) -> Pose:
        """Pose of the end effector (or ``frame``) in the base frame: q (n,) or (N, n)."""
        placements = self._placements(q, frame=frame)
        rotation = placements[..., :3, :3]
        return Pose(
            position=placements[..., :3, 3].copy(),
            rotation=rotation.copy(),
            quaternion=_quaternions(rotation),
        )

    def position(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Position of the end effector (or ``frame``): (n,) -> (3,), (N, n) -> (N, 3)."""
        return self.fk(q, frame).position

    @_batched("q")
    def _placements(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        frame_id = self._frame(frame)
        pin.framesForwardKinematics(self._model, self._data, self._q(q))
        return self._data.oMf[frame_id].homogeneous

    @_batched("q")
    def jacobian(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """(6, n) Jacobian of the frame: rows (linear; angular) velocity, base-frame axes.

        The twist of the frame's origin, expressed in axes parallel to the base
        (Pinocchio's LOCAL_WORLD_ALIGNED): [v; w] = J(q) dq. A batch gives (N, 6, n).
        """
        frame_id = self._frame(frame)
        J = pin.computeFrameJacobian(
            self._model, self._data, self._q(q), frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return J[:, self._v_index]

    # -- dynamics ---------------------------------------------------------------------------

    @_batched("q", "dq", "ddq")
    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """tau = M(q) ddq + C(q, dq) dq + g(q), by recursive Newton-Euler."""
        tau = pin.rnea(self._model, self._data, self._q(q), self._v(dq), self._v(ddq))
        return self._from_v(tau)

    @_batched("q", "dq", "tau")
    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddq = M(q)^-1 (tau - C(q, dq) dq - g(q)), by the articulated-body algorithm."""
        return self._aba(q, dq, tau)

    def _aba(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``forward_dynamics`` of one state without the input checks: for the simulator's
        inner loop (four calls a 1 kHz RK4 step), whose arrays are its own, already checked."""
        ddq = pin.aba(self._model, self._data, self._q(q), self._v(dq), self._v(tau))
        return self._from_v(ddq)

    @_batched("q")
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """(n, n) joint-space inertia M(q), symmetric positive definite."""
        M = pin.crba(self._model, self._data, self._q(q))
        M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle only
        return M[np.ix_(self._v_index, self._v_index)]

    @_batched("q")
    def gravity(self, q: np.ndarray) -> np.ndarray:
        """(n,) gravity torques g(q)."""
        return self._from_v(pin.computeGeneralizedGravity(self._model, self._data, self._q(q)))

    @_batched("q", "dq")
    def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """(n,) C(q, dq) dq + g(q): the torque that holds ddq at zero."""
        return self._from_v(pin.nonLinearEffects(self._model, self._data, self._q(q), self._v(dq)))

    @_batched("q", "dq")
    def energy(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """(2,) kinetic and potential energy (J); potential is zero at the base height."""
        q_pin, v_pin = self._q(q), self._v(dq)
        kinetic = pin.computeKineticEnergy(self._model, self._data, q_pin, v_pin)
        potential = pin.computePotentialEnergy(self._model, self._data, q_pin)
        return np.array([kinetic, potential])

    # -- variants ---------------------------------------------------------------------------

    def with_payload(
        self, mass: float, offset: Sequence[float] = (0.0, 0.0, 0.0), frame: str | None = None
    ) -> Robot:
        """The same robot holding a point mass ``mass`` (kg) at ``offset`` (m) in ``frame``."""
        mass = _real(mass, "payload mass")
        if not np.isfinite(mass) or mass < 0:
            raise ConfigError(f"payload mass must be finite and >= 0, got {mass}")
        at_frame = _vector3(offset, "payload offset")
        model = self._model.copy()
        frame_obj = model.frames[self._frame(frame)]
        at = frame_obj.placement.act(at_frame)
        point = pin.Inertia(mass, at, np.zeros((3, 3)))
        model.inertias[frame_obj.parentJoint] = model.inertias[frame_obj.parentJoint] + point
        return Robot(model, self.joint_names, self.end_effector, self.name, self.source)

    def with_gravity(self, gravity: Sequence[float]) -> Robot:
        """The same robot under another gravitational acceleration (m/s^2, base frame)."""
        model = self._model.copy()
        model.gravity = pin.Motion(_vector3(gravity, "gravity"), np.zeros(3))
        return Robot(model, self.joint_names, self.end_effector, self.name, self.source)


def _real(value: Any, name: str) -> float:
    """A real number (a complex or a string is a ConfigError, not a silent cast)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigError(f"{name} must be a real number, got {value!r}")
    return float(value)


def _vector3(value: Any, name: str) -> np.ndarray:
    """Three finite real numbers as a float64 array (a ConfigError otherwise)."""
    try:
        arr = finite_array(value, name)
    except DataError as err:
        raise ConfigError(f"{name} must be 3 finite numbers, got {value!r}") from err
    if arr.shape != (3,):
        raise ConfigError(f"{name} must be 3 finite numbers, got {value!r}")
    return arr


def _quaternions(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) with w >= 0 of rotation matrices (..., 3, 3)."""
    flat = rotation.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, R in enumerate(flat):
        out[i] = pin.Quaternion(R).coeffs()
    out[out[:, 3] < 0] *= -1
    return out.reshape((*rotation.shape[:-2], 4))
