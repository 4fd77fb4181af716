r"""Safety limits that the 1 kHz control loop enforces on the forces an MPC plans for cutting.

An optimiser that plans through a learned model exploits the model where it is wrong: a
DeepMPC fitted on stiffness-controlled cuts plans forces it has never seen and the knife then
leaves the sawing range, slams the board or splits the item (``docs/deepmpc.md``). The study
(Lenz et al., RSS 2015) has no such limits: its control loop only adds restoring stiffness on
the axes MPC does not control. :class:`CuttingGuard` adds three class-agnostic rules, each a
function of what the robot measures (the knife position at 1 kHz, its finite-difference
velocity) and knows (the sawing range it chose, the board height), never of the material:

- **sawing range** (the blade must stay within ``saw_limit`` :math:`d_w` of the range's
  centre :math:`P_x^*`): a blade moving outward that could not stop inside the range at the
  braking deceleration :math:`a_b` (:math:`|e| + v_x^2 / 2a_b > d_w`, :math:`e = P_x - P_x^*`)
  loses the outward part of its planned force and is damped; beyond the range a spring pushes
  it back as well,

  .. math::

      F_x \leftarrow \min(0, F_x\,\mathrm{sgn}\,e)\,\mathrm{sgn}\,e - c_w\, v_x
      - k_w (e - d_w\,\mathrm{sgn}\,e)^+ \,\mathrm{sgn}\,e;

- **descent speed** (splitting): the kerf closes on a blade pushed down faster than it slides
  (see ``robomodel.envs.cutting``, and Atkins' press/slice ratio), so the downward speed is
  limited by the sliding speed, :math:`\bar s` a first-order filter of :math:`|v_x|` with time
  constant :math:`\tau_s`:

  .. math::

      v_{lim} = \min(v_{max},\; v_0 + \rho\,\bar s);

- **approach to the board**: within ``approach_distance`` above the board the limit is also at
  most ``approach_speed`` (the cut succeeds only if the board is hit at <= 0.1 m/s).

Above the limit the vertical force gets a damping toward it,
:math:`F_z \leftarrow F_z + c_v\,(-v_{lim} - v_z)` (a velocity loop, not a hard cap: under a
planned push :math:`F` the speed can exceed the limit by about :math:`F / c_v`). The forces are
then clipped to the force limit. All arithmetic is on Python floats, with no allocation, so
that the guard costs about a microsecond of the 1 ms tick.

**Non-finite input: stop safely, flagged, never raise.** The guard runs inside the 1 kHz loop,
where an exception would leave the knife with whatever force the motors last had. A NaN
passes every comparison above (it would come out as the force) and a NaN position would
poison the velocity estimate and the sliding filter for good, so a tick whose planned force
is NaN or inf plans no force (the limits still brake and restore), a tick whose position is
NaN or inf commands no force at all and keeps the filter's state; either sets
:attr:`CuttingGuard.fault` (latched until :meth:`CuttingGuard.reset`) and counts in
``fault_ticks``, for the caller to read and stop the cut.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from robomodel.errors import ConfigError

__all__ = ["CuttingGuard", "GuardSettings"]


@dataclass(frozen=True)
class GuardSettings:
    """Parameters of :class:`CuttingGuard` (SI units).

    Attributes
    ----------
    saw_limit : float
        d_w: half-width of the allowed sawing range about its centre (m); the study's sawing
        range is 4 cm wide, so 0.02 is its edge (the success criterion allows 0.03).
    wall_stiffness, wall_damping : float
        k_w (N/m) of the restoring spring beyond the range and c_w (N s/m) of the damping of
        outward motion that would overrun it.
    brake_accel : float
        a_b (m/s^2): deceleration the braking of outward motion is planned with (15 m/s^2 is
        18 N on the 1.2 kg knife, within the 30 N limit).
    descent_base, descent_ratio, descent_max : float
        v_0 (m/s), rho and v_max (m/s) of the descent-speed limit
        ``min(v_max, v_0 + rho * sliding speed)``; ``descent_max = inf`` and
        ``descent_ratio = inf`` switch the limit off.
    slide_filter : float
        tau_s (s): time constant of the filter of the sliding speed |v_x|.
    approach_distance, approach_speed : float
        Within ``approach_distance`` (m) above the board the downward speed is limited to
        ``approach_speed`` (m/s) as well.
    speed_damping : float
        c_v (N s/m): damping toward the speed limit. Below 2 m / dt (2,400 N s/m for the
        1.2 kg knife at 1 kHz) for a stable discrete loop.
    """

    saw_limit: float = 0.02
    wall_stiffness: float = 3000.0
    wall_damping: float = 300.0
    brake_accel: float = 15.0
    descent_base: float = 0.005
    descent_ratio: float = 0.25
    descent_max: float = 0.03
    slide_filter: float = 0.2
    approach_distance: float = 0.01
    approach_speed: float = 0.05
    speed_damping: float = 600.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"GuardSettings.{f.name} must be a number; got {value!r}")
            if math.isnan(value) or value < 0:
                raise ConfigError(f"GuardSettings.{f.name} must be >= 0; got {value!r}")
        for name in ("saw_limit", "slide_filter", "brake_accel", "wall_stiffness", "wall_damping",
                     "speed_damping", "approach_distance", "approach_speed"):  # fmt: skip
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"GuardSettings.{name} must be finite")
        if self.slide_filter <= 0 or self.brake_accel <= 0:
            raise ConfigError("GuardSettings.slide_filter and brake_accel must be > 0")

    def as_dict(self) -> dict[str, float]:
        """The settings as a plain dict (for results files)."""
        return asdict(self)


class CuttingGuard:
    """The three limits of :mod:`robomodel.control.guard`, applied once per control tick.

    Parameters
    ----------
    settings : GuardSettings
        The limits.
    saw_center : float
        P_x^* (m), the centre of the sawing range.
    board_height : float
        Height of the cutting board (m; the item's top is at 0, the board at minus the
        item's thickness).
    dt : float, default=1e-3
        Control period (s).
    force_limit : float, default=30
        Each force component is clipped to +-this (N).
    mass : float, default=1.2
        Moving mass of the knife (kg), for the stability check of the dampings.

    Attributes
    ----------
    wall_ticks, speed_ticks : int
        Ticks on which the sawing-range rule / a speed limit changed the force.
    fault : bool
        Whether a tick since :meth:`reset` had a NaN or infinite input (see the module): the
        guard then commanded no planned force (a bad plan) or no force (a bad position).
    fault_ticks : int
        Ticks with such an input.
    """

    def __init__(
        self,
        settings: GuardSettings,
        saw_center: float,
        board_height: float,
        *,
        dt: float = 1e-3,
        force_limit: float = 30.0,
        mass: float = 1.2,
    ) -> None:
        if not (math.isfinite(saw_center) and math.isfinite(board_height)):
            raise ConfigError("saw_center and board_height must be finite")
        for name, value in (("dt", dt), ("force_limit", force_limit), ("mass", mass)):
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be finite and > 0; got {value!r}")
        for name in ("speed_damping", "wall_damping"):
            if getattr(settings, name) * dt >= 2.0 * mass:
                raise ConfigError(
                    f"{name} {getattr(settings, name)} N s/m is unstable at dt = {dt} s for a "
                    f"{mass} kg knife; use less than 2 m / dt"
                )
        if settings.brake_accel * mass > force_limit:
            raise ConfigError(
                f"brake_accel {settings.brake_accel} m/s^2 needs more than the force limit "
                f"{force_limit} N on a {mass} kg knife"
            )
        self.s = settings
        self.saw_center = float(saw_center)
        self.board_height = float(board_height)
        self.dt = float(dt)
        self.force_limit = float(force_limit)
        self._alpha = min(1.0, self.dt / settings.slide_filter)
        self.x_prev = self.z_prev = 0.0
        self.slide = 0.0
        self.started = False
        self.wall_ticks = self.speed_ticks = self.fault_ticks = 0
        self.fault = False
        self._ticks = 1  # control periods since the last finite position

    def reset(self, x: float, z: float) -> None:
        """Start from the knife at (x, z) at rest; clears :attr:`fault`.

        A NaN or infinite position flags a fault instead (never raises): the guard then
        starts at the first finite position it is called with.
        """
        self.fault = False
        if not math.isfinite(x + z):
            self._fault()
            return
        self._start(x, z)

    def _start(self, x: float, z: float) -> None:
        self.x_prev, self.z_prev = float(x), float(z)
        self.slide = 0.0
        self._ticks = 1
        self.started = True

    def _fault(self) -> None:
        self.fault = True
        self.fault_ticks += 1

    def speed_limit(self, z: float) -> float:
        """The downward speed limit (m/s) at height z with the current sliding speed."""
        s = self.s
        lim = s.descent_max
        if s.descent_ratio < math.inf:
            lim = min(lim, s.descent_base + s.descent_ratio * self.slide)
        if z - self.board_height < s.approach_distance:
            lim = min(lim, s.approach_speed)
        return lim

    def __call__(self, fx: float, fz: float, x: float, z: float) -> tuple[float, float]:
        """The guarded force (Fx, Fz) for the planned (fx, fz) with the knife at (x, z).

        Never raises on a NaN or infinite input: it commands the safe force and sets
        :attr:`fault` (see the module).
        """
        # One sum tells whether any input is NaN or inf (they survive addition).
        if not math.isfinite(fx + fz + x + z):
            self._fault()
            if not math.isfinite(x + z):
                self._ticks += 1  # the next finite position is this many periods after the last
                return 0.0, 0.0
            fx = fz = 0.0  # a broken plan: plan nothing, the limits still brake and restore
        if not self.started:
            self._start(x, z)
        s = self.s
        dt = self.dt * self._ticks
        self._ticks = 1
        vx = (x - self.x_prev) / dt
        vz = (z - self.z_prev) / dt
        self.x_prev, self.z_prev = x, z
        self.slide += self._alpha * (abs(vx) - self.slide)
        e = x - self.saw_center
        out = 1.0 if e > 0 else -1.0
        outward = vx * out > 0
        stop = 0.5 * vx * vx / s.brake_accel if outward else 0.0
        if abs(e) + stop > s.saw_limit:
            if fx * out > 0:
                fx = 0.0
            if outward:
                fx -= s.wall_damping * vx
            if abs(e) > s.saw_limit:
                fx -= s.wall_stiffness * (e - out * s.saw_limit)
            self.wall_ticks += 1
        lim = self.speed_limit(z)
        if vz < -lim:
            fz += s.speed_damping * (-lim - vz)
            self.speed_ticks += 1
        lim_f = self.force_limit
        fx = lim_f if fx > lim_f else (-lim_f if fx < -lim_f else fx)
        fz = lim_f if fz > lim_f else (-lim_f if fz < -lim_f else fz)
        return fx, fz
