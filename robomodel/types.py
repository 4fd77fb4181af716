"""Small types that several layers share: a joint reference, a result record, and Protocols.

They sit at the bottom of the package so that any module may name them
without importing the module that implements them: an environment hands a
controller a :class:`Reference` without importing ``control``; a controller
that learns between episodes reads an :class:`EpisodeLike` without importing
``envs``; a model holds a :class:`Learner` (anything with scikit-learn's
``fit`` / ``predict``) and a :class:`RobotLike` (anything with a
:class:`~robomodel.robots.Robot`'s kinematics and dynamics) without knowing
which one; a computed-torque controller holds an :class:`InverseDynamicsLike`
(a fitted inverse-dynamics model, or anything with its ``predict_arrays``).

The Protocols are structural: a class satisfies one by having its members,
without inheriting from it. They are ``runtime_checkable``, so
``isinstance(x, Learner)`` checks that the members exist (not their
signatures; a type checker checks those).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol, Self, TypeAlias, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "EpisodeLike",
    "InverseDynamicsLike",
    "Learner",
    "LimitsLike",
    "OnlineLearner",
    "PoseLike",
    "Record",
    "Reference",
    "RobotLike",
]


class Reference(NamedTuple):
    """The desired joint position, velocity and acceleration at one instant, each (n,)."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


Record: TypeAlias = dict[str, Any]
"""One row of a benchmark's results (``results.json``): plain JSON values by name.

The usual keys are the learner (or controller), the dataset, the protocol, the
metric, its value and the fold; each study adds its own (the robot, the seed,
timings).
"""


@runtime_checkable
class EpisodeLike(Protocol):
    """What a learning controller's ``update(episode)`` reads after an episode.

    Every array has one row per control step: ``t`` (T,) s, the measured ``q``
    and ``dq`` (T, n), the commanded ``tau`` and the ``applied`` torque after
    the limits (T, n) N m; ``metrics`` are the episode's measures by name.
    :class:`robomodel.envs.tracking.Episode` is one.
    """

    @property
    def t(self) -> np.ndarray: ...

    @property
    def q(self) -> np.ndarray: ...

    @property
    def dq(self) -> np.ndarray: ...

    @property
    def tau(self) -> np.ndarray: ...

    @property
    def applied(self) -> np.ndarray: ...

    @property
    def metrics(self) -> Mapping[str, float]: ...


@runtime_checkable
class Learner(Protocol):
    """A regressor with scikit-learn's estimator API (see the learner contract).

    ``fit(X, Y)`` learns from inputs X (N, d) and targets Y (N,) or (N, m) and
    returns the learner; ``predict(X)`` gives (N,) or (N, m). Sequence learners
    take a list of (T_i, d) arrays instead. Hyperparameters are read and set
    with ``get_params`` / ``set_params``; learned state ends in ``_``.
    """

    def fit(self, X: ArrayLike, y: ArrayLike, /) -> Self: ...

    def predict(self, X: ArrayLike, /) -> np.ndarray: ...

    def get_params(self, deep: bool = True) -> dict[str, Any]: ...

    def set_params(self, **params: Any) -> Self: ...


@runtime_checkable
class OnlineLearner(Learner, Protocol):
    """A :class:`Learner` that also learns incrementally: ``partial_fit(X, Y)`` returns it.

    Where the algorithm is exact (RLS, Bayesian regression), ``partial_fit``
    on the batches of a data set gives the batch ``fit`` of it, within float
    tolerance.
    """

    def partial_fit(self, X: ArrayLike, y: ArrayLike, /) -> Self: ...


@runtime_checkable
class InverseDynamicsLike(Protocol):
    """What a controller calls of an inverse-dynamics model: tau from arrays, at its rate.

    ``predict_arrays(q, dq, ddq)`` takes (N, n) arrays (one row a sample; a single (n,)
    sample is one row) and returns the torques (N, n) N m, checking no labels: the fast
    path of :class:`robomodel.models.InverseDynamics` and its physics-informed variants.
    """

    def predict_arrays(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, /) -> np.ndarray: ...


@runtime_checkable
class PoseLike(Protocol):
    """Poses of a frame in the base frame; leading dimensions are the batch.

    ``position`` (..., 3) m, ``rotation`` (..., 3, 3), ``quaternion`` (..., 4)
    as (x, y, z, w), w last (:class:`robomodel.robots.Pose` is one).
    """

    @property
    def position(self) -> np.ndarray: ...

    @property
    def rotation(self) -> np.ndarray: ...

    @property
    def quaternion(self) -> np.ndarray: ...


@runtime_checkable
class LimitsLike(Protocol):
    """Joint limits in the robot's joint order, each (n,): rad, rad/s, N m.

    An unbounded limit is inf (-inf for a lower one); :class:`robomodel.robots.Limits`
    is one.
    """

    @property
    def lower(self) -> np.ndarray: ...

    @property
    def upper(self) -> np.ndarray: ...

    @property
    def velocity(self) -> np.ndarray: ...

    @property
    def effort(self) -> np.ndarray: ...


@runtime_checkable
class RobotLike(Protocol):
    r"""What models, controllers and solvers use of a robot: its joints, kinematics, dynamics.

    Rigid-body dynamics with the joint-space inertia M, the Coriolis and
    centrifugal terms C and the gravity torques g:

    .. math:: M(q)\,\ddot q + C(q, \dot q)\,\dot q + g(q) = \tau

    Every method takes one configuration (n,) or a batch (N, n) in the order of
    ``joint_names`` and refuses non-finite values with a DataError.
    :class:`robomodel.robots.Robot` is one (a Pinocchio model); a learned or
    simulated robot may be another.
    """

    @property
    def name(self) -> str: ...

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def end_effector(self) -> str: ...

    @property
    def n_joints(self) -> int: ...

    @property
    def limits(self) -> LimitsLike: ...

    def neutral(self) -> np.ndarray:
        """The zero configuration clipped into the limits (n,)."""
        ...

    def fk(self, q: np.ndarray, frame: str | None = None) -> PoseLike:
        """Pose of the end effector (or ``frame``)."""
        ...

    def position(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Position of the end effector (or ``frame``): (3,) or (N, 3) m."""
        ...

    def jacobian(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """(6, n) or (N, 6, n): the [linear; angular] velocity of the frame is J(q) dq."""
        ...

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """tau = M(q) ddq + C(q, dq) dq + g(q) (n,) or (N, n) N m."""
        ...

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddq = M(q)^-1 (tau - C(q, dq) dq - g(q)) (n,) or (N, n) rad/s^2."""
        ...

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) (n, n) or (N, n, n), symmetric positive definite."""
        ...

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q) (n,) or (N, n) N m."""
        ...

    def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, dq) dq + g(q) (n,) or (N, n) N m: the torque that holds ddq at zero."""
        ...
