r"""Fixed-trajectory stiffness control of a cutting knife, for B cuts at once (1 kHz).

The desired knife position moves down at the cutting rate ``r`` and saws back
and forth along the blade at the sawing speed ``v_s`` over a fixed range
(4 cm in the DeepMPC study), a triangle wave about the start; the force is a
spring-damper on the error, clipped to the force limit:

.. math::

    F = K\,(x^* - x) + D\,(\dot x^* - \dot x),\qquad D = 2\zeta\sqrt{K m},

per axis, with :math:`\dot z^* = -r` until :math:`z^*` reaches the board
(``floor``), and :math:`\dot x^* = \pm v_s`, reversing at the range's ends.
A *stroke* is one pass from one end of the range to the other (or
``max_stroke`` seconds when barely sawing); :meth:`StiffnessCutter.step`
reports the cuts whose stroke ended, so that a collector can draw new
parameters per stroke.

Non-finite measurements stop a cut safely, flagged, and never raise (the
controller runs at 1 kHz): a cut whose position or velocity holds NaN or inf
gets no force on that period and its ``fault`` is set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robomodel.errors import ConfigError

__all__ = ["StiffnessCutter", "StiffnessParams"]


@dataclass(frozen=True)
class StiffnessParams:
    """One setting of the stiffness cutter (SI units).

    Attributes
    ----------
    cut_rate
        Speed of the desired height, r (m/s).
    saw_speed
        Speed of the desired sawing position, v_s (m/s); 0 for no sawing.
    kx, kz
        Stiffnesses along the blade and vertically (N/m).
    """

    cut_rate: float = 0.01
    saw_speed: float = 0.04
    kx: float = 300.0
    kz: float = 300.0

    def __post_init__(self) -> None:
        for name in ("cut_rate", "saw_speed", "kx", "kz"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ConfigError(f"{name} must be finite and >= 0, got {value}")

    def as_array(self) -> np.ndarray:
        """(4,) [cut_rate, saw_speed, kx, kz]."""
        return np.array([self.cut_rate, self.saw_speed, self.kx, self.kz], dtype=np.float64)


class StiffnessCutter:
    """Vectorised fixed-trajectory stiffness controller for B knives.

    Parameters
    ----------
    params
        (B, 4) [cut_rate, saw_speed, kx, kz] per cut, or one :class:`StiffnessParams` for all.
    start
        (B, 2) start positions (m): the sawing range is centred on each start's Px.
    floor
        (B,) lowest desired height (m), e.g. the board minus a margin.
    saw_range
        Width of the sawing range (m); 4 cm as in the study.
    damping_ratio
        zeta of the damping D = 2 zeta sqrt(K m).
    mass
        The knife mass m used for D (kg).
    max_stroke
        A stroke ends after this many seconds even if the range's end is not reached.
    force_limit
        Forces are clipped to +-this (N).
    dt
        Control period (s).

    Attributes
    ----------
    fault
        (B,) whether a period of that cut had a NaN or infinite position or velocity; the
        cut then got no force on that period.
    """

    def __init__(
        self,
        params: np.ndarray | StiffnessParams,
        start: np.ndarray,
        floor: np.ndarray,
        *,
        saw_range: float = 0.04,
        damping_ratio: float = 0.7,
        mass: float = 1.2,
        max_stroke: float = 1.0,
        force_limit: float = 30.0,
        dt: float = 1e-3,
    ) -> None:
        start = np.array(start, dtype=np.float64).reshape(-1, 2)
        b = start.shape[0]
        if isinstance(params, StiffnessParams):
            params = np.tile(params.as_array(), (b, 1))
        params = np.array(params, dtype=np.float64).reshape(b, 4)
        if not np.all(np.isfinite(params)) or np.any(params < 0):
            raise ConfigError("stiffness parameters must be finite and >= 0")
        for name, value, low in (
            ("saw_range", saw_range, 0.0),
            ("damping_ratio", damping_ratio, 0.0),
            ("mass", mass, None),
            ("max_stroke", max_stroke, None),
            ("force_limit", force_limit, None),
            ("dt", dt, None),
        ):
            if not np.isfinite(value) or value < 0 or (low is None and value == 0):
                rule = ">= 0" if low is not None else "> 0"
                raise ConfigError(f"{name} must be finite and {rule}, got {value}")
        if not np.all(np.isfinite(start)):
            raise ConfigError("start positions must be finite")
        self.params = params
        self.centre = start[:, 0].copy()
        self.ref = start.copy()
        self.floor = np.broadcast_to(np.asarray(floor, dtype=np.float64), (b,)).copy()
        self.direction = np.ones(b)
        self.stroke_time = np.zeros(b)
        self.half_range = saw_range / 2
        self.zeta = damping_ratio
        self.mass = mass
        self.max_stroke = max_stroke
        self.limit = force_limit
        self.dt = dt
        self.fault = np.zeros(b, dtype=bool)

    def set_params(self, mask: np.ndarray, params: np.ndarray) -> None:
        """Replace the parameters of the cuts in ``mask`` by ``params`` (mask.sum(), 4)."""
        params = np.asarray(params, dtype=np.float64)
        if not np.all(np.isfinite(params)) or np.any(params < 0):
            raise ConfigError("stiffness parameters must be finite and >= 0")
        self.params[mask] = params

    def step(self, pos: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the desired trajectory one period; return the forces (B, 2) and stroke ends."""
        r, vs, kx, kz = self.params.T
        dt = self.dt
        vz_ref = np.where(self.ref[:, 1] > self.floor, -r, 0.0)
        self.ref[:, 1] = np.maximum(self.ref[:, 1] - r * dt, self.floor)
        vx_ref = self.direction * vs
        self.ref[:, 0] += vx_ref * dt
        self.stroke_time += dt
        offset = self.ref[:, 0] - self.centre
        at_end = (np.abs(offset) >= self.half_range) & (np.sign(offset) == self.direction)
        ended = at_end | (self.stroke_time >= self.max_stroke)
        self.direction = np.where(at_end, -self.direction, self.direction)
        self.ref[:, 0] = self.centre + np.clip(offset, -self.half_range, self.half_range)
        self.stroke_time = np.where(ended, 0.0, self.stroke_time)
        dx = 2 * self.zeta * np.sqrt(kx * self.mass)
        dz = 2 * self.zeta * np.sqrt(kz * self.mass)
        fx = kx * (self.ref[:, 0] - pos[:, 0]) + dx * (vx_ref - vel[:, 0])
        fz = kz * (self.ref[:, 1] - pos[:, 1]) + dz * (vz_ref - vel[:, 1])
        force = np.stack([fx, fz], axis=1)
        if not np.isfinite(force).all():  # NaN passes the clip, inf becomes a full push
            bad = ~np.isfinite(force).all(axis=1)
            self.fault |= bad
            force[bad] = 0.0
        return np.clip(force, -self.limit, self.limit, out=force), ended
