r"""Food cutting with a knife: a simulator of the DeepMPC study's task, as a Gymnasium Env.

The knife moves in the plane of its blade: ``X`` along the blade (the sawing
axis) and ``Z`` vertically (up positive); the item's top surface is at
``z = 0`` and the cutting board at ``z = -h`` (``h`` the item's thickness).
The state is the knife position (Px, Pz) and velocity, the control the forces
(Fx, Fz), each clipped to +-30 N (the PR2's safety limit of the study).
Physics runs at 1 kHz (semi-implicit Euler); observations come at 100 Hz.

Forces on the knife (mass ``m``), with the enclosed blade depth
:math:`e = \mathrm{clip}(-P_z, 0, h)`:

.. math::

    m \dot v = F - b v - c\,e\,v + F_{el}\,\hat z + F_{board}\,\hat z + F_{fr},
    \qquad
    F_{el} = \min\big(k\,(z_f - P_z)^+,\; F_{frac}(d_f)\,s(\xi)\big),

- **fracture** (plasticity): the material ahead of the blade is a spring of
  stiffness ``k`` up to the fracture force; beyond it the cut front
  :math:`z_f` (the deepest point already cut, depth :math:`d_f = -z_f`) moves
  down with the blade. The fracture force depends on the layer at the front:
  ``skin`` over the first ``skin_depth``, a ``core`` between
  ``core_lo * h`` and ``core_hi * h``, ``flesh`` elsewhere;
- **slicing** (sawing lowers the vertical resistance): with the slice/push
  ratio :math:`\xi = |v_x| / (|v_z| + v_0)`,
  :math:`s(\xi) = 1 - \alpha\,\xi^2 / (1 + \xi^2)`, as in Atkins et al.'s
  press-and-slice cutting (a blade that slides needs less vertical force);
- **friction** on the blade's sides, with the normal force
  :math:`N = e\,(p + \eta |v_z|) + w F_{el}` (side pressure of the enclosing
  material, squeezed harder by fast vertical motion and by the wedge of a
  loaded blade): static (stiction, :math:`|F_{rest}| \le \mu_s N` keeps the
  knife still) and kinetic (:math:`\mu_k N` against the velocity, a vector in
  the blade plane). Sawing therefore breaks stiction and, once the blade
  slides along X, leaves little friction along Z; pushing down faster raises
  N and with it the resistance to sawing (so the sawing error grows);
- **viscous** resistance ``c e v`` of the enclosing material, arm damping
  ``b v``, and a stiff board :math:`F_{board} = k_B (-h - P_z)^+ - d_B v_z`;
- **binding** (kerf closure): dense material displaced by the blade's wedge
  presses back on its faces. A clamp force :math:`N_c` adds to the normal force
  N above; it builds with descent through fresh material, relaxes with the
  material's stress-relaxation time :math:`\tau` and is cleared by sliding the
  blade along X over a distance of order ``saw_clear`` :math:`l_{saw}`:

  .. math::

      \dot N_c = \kappa\, (-v_z)^+\, [F_{el} > 0]
                 - N_c \left(1/\tau + |v_x| / l_{saw}\right),

  so that pushing down fast builds a large clamp (the blade binds and stiction
  grips it), cutting slowly gives it time to relax, and sawing clears it;
- **splitting** (a failed cut): when the wedging load on the kerf,
  :math:`N_c + w F_{el}`, exceeds the item's splitting load, dense brittle
  items (potato, carrot, apple, pear, cheddar) split ahead of the blade and
  fruit under a rind (lemon, orange) is crushed; the item falls apart (no
  fracture force, no side pressure: the knife drops through) and
  :attr:`CuttingPhysics.split` is set. Fast fixed-trajectory stiffness cutting
  of the hard classes therefore fails, as on the study's PR2, where the knife
  bound in dense food pushed down fast without enough sawing, and a per-class
  tuning has to slow it down; the soft classes never split.

The item is done when the front reaches the board. Each of the 20 material
classes (:data:`MATERIALS`) is a distribution over the hidden properties:
each property is drawn uniformly from its class's ``[low, high]`` range
(:class:`Material`); an Env never shows them, only the (noisy) positions.

Parameters of every class (uniform ranges; ``-`` = none):

============ ======= ======= ======= =========== ====== ======= ======= ======= ========= =======
class        h cm    k kN/m  flesh N skin mm;N   core N mu_s    mu_k    p N/m   c Ns/m2   alpha
============ ======= ======= ======= =========== ====== ======= ======= ======= ========= =======
tofu         2.5-4   0.2-0.4 0.3-0.6 -           -      .2-.3   .1-.15  40-80   300-600   .35-.45
butter       2-3     0.6-1   0.8-1.5 -           -      .35-.45 .25-.3  100-200 2000-4000 .45-.55
banana       2.5-3.5 0.5-0.9 1-2     1-1.5;3-5   -      .3-.4   .2-.25  80-150  800-1500  .45-.55
mushroom     2-3.5   0.8-1.5 1.5-3   -           -      .3-.4   .2-.25  80-150  400-800   .45-.55
tomato       5-7     0.3-0.6 1-2     0.5-1;6-10  -      .3-.4   .15-.2  40-80   300-600   .75-.85
bread        4-7     0.3-0.6 1-2     2-4;5-9     -      .4-.5   .3-.35  30-80   200-400   .8-.9
mozzarella   2-4     0.8-1.5 2-4     -           -      .5-.7   .4-.5   150-250 3000-5000 .45-.55
eggplant     5-7     1-2     2-3.5   1-2;6-9     -      .35-.45 .2-.3   100-200 400-800   .55-.65
cucumber     3-4.5   2.5-4   3-5     1-2;5-8     -      .3-.4   .2-.25  150-250 500-900   .55-.65
zucchini     3-5     2.5-4   3.5-5.5 1-2;6-9     -      .35-.45 .2-.3   150-250 500-900   .55-.65
cheddar      2-4     2-4     4-7     -           -      .5-.6   .35-.45 200-350 1500-3000 .55-.65
sausage      2.5-4   1.5-3   3-5     0.5-1;8-12  -      .45-.55 .3-.4   200-300 1500-2500 .65-.75
onion        5-7     2-3.5   3-5     0.5-1;4-6   -      .35-.45 .2-.25  150-250 500-1000  .55-.65
orange       6-8     1.5-3   2-3.5   4-6;10-15   -      .4-.5   .25-.3  200-300 800-1500  .6-.7
pear         6-8     3-5     4-7     0.5-1;7-10  10-14  .45-.55 .25-.3  250-350 800-1500  .6-.7
lemon        5-6.5   2-3.5   2-4     3-5;14-20   -      .45-.55 .3-.35  250-400 800-1500  .6-.7
apple        6-8     4-6     6-9     0.5-1;9-13  14-20  .5-.6   .3-.35  300-450 800-1500  .65-.75
potato       4-7     5-8     8-12    1-1.5;10-14 -      .55-.7  .3-.4   350-550 1000-2000 .65-.75
carrot       1.5-4   6-10    10-14   0.5-1;11-15 13-17  .6-.7   .35-.45 450-700 1000-2000 .65-.75
sweet-potato 4-6     7-10    12-16   1-2;14-18   -      .6-.75  .35-.45 500-750 1500-2500 .65-.75
============ ======= ======= ======= =========== ====== ======= ======= ======= ========= =======

Binding and splitting (classes not listed neither bind nor split):

============ ============ ======= =============
class        kappa kN/m   tau s   splitting N
============ ============ ======= =============
mozzarella   0.2-0.4      0.5-1   never
eggplant     0.3-0.6      0.5-1   never
cucumber     0.5-1        0.5-1   15-20
zucchini     0.5-1        0.5-1   16-21
cheddar      1-1.5        0.5-1   18-24
sausage      0.3-0.6      0.5-1   never
onion        0.5-1        0.5-1   16-22
orange       0.5-1        0.5-1   15-19
pear         1-1.5        0.5-1   17-23
lemon        1-2          0.5-1   16-20
apple        1-2          0.5-1   17-21
potato       1.5-2.5      0.5-1   20-26
carrot       2-3          0.5-1   18-24
sweet-potato 2-3          0.5-1   22-28
============ ============ ======= =============

Core band: 35 % to 65 % of the thickness for the cored classes (pear, apple, carrot).
The same table in Markdown is :func:`material_table` (printed in ``docs/cutting.md``).
Constants shared by every class (:data:`CONSTANTS`):

======================  ========  ==============================================
name                    value     meaning
======================  ========  ==============================================
mass                    1.2 kg    knife and hand, each axis
arm_damping             4 N s/m   viscous loss of the arm
rate_squeeze (eta / p)  30 s/m    side pressure gained per m/s of vertical speed
wedge                   0.5       side normal force per newton of fracture load
slice_v0                0.01 m/s  v_0 of the slice/push ratio
saw_clear               0.02 m    l_saw: sliding distance that clears the clamp
stick_speed             1e-4 m/s  below this speed the blade can stick
board_stiffness         5e4 N/m   cutting board
board_damping           150 N s/m cutting board
force_limit             30 N      per axis, enforced on every substep
sim_rate                1000 Hz   physics
obs_rate                100 Hz    observations
position_noise          5e-5 m    standard deviation of observed positions
======================  ========  ==============================================

Everything random comes from a seeded ``numpy.random.Generator``: the same
seed gives the same item and the same trajectory.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from robomodel.arrays import finite_array
from robomodel.errors import ConfigError

__all__ = [
    "CONSTANTS",
    "CONTROL_CLASSES",
    "MATERIALS",
    "PROPERTY_NAMES",
    "CuttingEnv",
    "CuttingPhysics",
    "Material",
    "material_table",
    "sample_items",
]


@dataclass(frozen=True)
class Material:
    """A class of food: uniform ranges ``(low, high)`` of its hidden properties (SI units).

    Attributes
    ----------
    thickness
        Item thickness h (m).
    stiffness
        Contact stiffness k of the uncut material ahead of the blade (N/m).
    flesh
        Fracture force of the flesh (N).
    skin_depth, skin
        Depth of the skin layer (m) and its fracture force (N); (0, 0) for none.
    core
        Fracture force of the hard core (N), between ``core_band`` fractions of
        the depth; (0, 0) for none (the flesh's force applies).
    mu_s, mu_k
        Static and kinetic friction coefficients of the blade on the material.
    pressure
        Side pressure p: normal force on the blade per metre of enclosed depth (N/m).
    viscosity
        Viscous resistance c per metre of enclosed depth (N s/m^2).
    slicing
        alpha: the fraction of the fracture force that sliding the blade removes.
    binding
        kappa: clamp force (N) that the kerf's faces build on the blade per metre of descent
        through fresh material (dense material displaced by the blade's wedge pushes back).
    relax
        tau: stress-relaxation time of that clamp (s).
    strength
        Splitting (or crushing) load of the item (N): when the blade's wedging load, the clamp
        plus ``wedge`` times the fracture load, exceeds it, the item splits ahead of the blade
        (brittle roots and tubers) or is crushed (a fruit under its rind): the cut has failed.
        (0, 0): the item never splits (the physics stores +inf).
    core_band
        (lo, hi) fractions of the thickness where the core is (fixed per class).
    """

    thickness: tuple[float, float]
    stiffness: tuple[float, float]
    flesh: tuple[float, float]
    skin_depth: tuple[float, float]
    skin: tuple[float, float]
    core: tuple[float, float]
    mu_s: tuple[float, float]
    mu_k: tuple[float, float]
    pressure: tuple[float, float]
    viscosity: tuple[float, float]
    slicing: tuple[float, float]
    binding: tuple[float, float] = (0.0, 0.0)
    relax: tuple[float, float] = (1.0, 1.0)
    strength: tuple[float, float] = (np.inf, np.inf)
    core_band: tuple[float, float] = (0.35, 0.65)


PROPERTY_NAMES = tuple(f.name for f in fields(Material) if f.name != "core_band")
"""The hidden properties drawn per item, in the column order of :func:`sample_items`."""


def _m(h, k, flesh, skin_mm=(0, 0), skin=(0, 0), core=(0, 0), mu_s=(0, 0), mu_k=(0, 0),
       p=(0, 0), c=(0, 0), alpha=(0, 0), bind=(0, 0), tau=(1, 1), split=(0, 0)
       ) -> Material:  # fmt: skip
    # Table units (cm, kN/m, mm) to SI.
    return Material(
        thickness=(h[0] / 100, h[1] / 100),
        stiffness=(k[0] * 1e3, k[1] * 1e3),
        flesh=flesh,
        skin_depth=(skin_mm[0] / 1e3, skin_mm[1] / 1e3),
        skin=skin,
        core=core,
        mu_s=mu_s,
        mu_k=mu_k,
        pressure=p,
        viscosity=c,
        slicing=alpha,
        binding=(bind[0] * 1e3, bind[1] * 1e3),
        relax=tau,
        strength=(np.inf, np.inf) if split == (0, 0) else split,
    )


# Ranges chosen to span soft/viscous (butter, tofu), skinned (lemon, tomato), tough and
# thick (potato, carrot, sweet potato) and cored (apple, pear) items; ordered from easy to
# hard for a fixed stiffness controller.
MATERIALS: dict[str, Material] = {
    "tofu": _m((2.5, 4), (0.2, 0.4), (0.3, 0.6), mu_s=(0.2, 0.3), mu_k=(0.1, 0.15),
               p=(40, 80), c=(300, 600), alpha=(0.35, 0.45)),
    "butter": _m((2, 3), (0.6, 1.0), (0.8, 1.5), mu_s=(0.35, 0.45), mu_k=(0.25, 0.3),
                 p=(100, 200), c=(2000, 4000), alpha=(0.45, 0.55)),
    "banana": _m((2.5, 3.5), (0.5, 0.9), (1, 2), (1, 1.5), (3, 5), mu_s=(0.3, 0.4),
                 mu_k=(0.2, 0.25), p=(80, 150), c=(800, 1500), alpha=(0.45, 0.55)),
    "mushroom": _m((2, 3.5), (0.8, 1.5), (1.5, 3), mu_s=(0.3, 0.4), mu_k=(0.2, 0.25),
                   p=(80, 150), c=(400, 800), alpha=(0.45, 0.55)),
    "tomato": _m((5, 7), (0.3, 0.6), (1, 2), (0.5, 1), (6, 10), mu_s=(0.3, 0.4),
                 mu_k=(0.15, 0.2), p=(40, 80), c=(300, 600), alpha=(0.75, 0.85)),
    "bread": _m((4, 7), (0.3, 0.6), (1, 2), (2, 4), (5, 9), mu_s=(0.4, 0.5), mu_k=(0.3, 0.35),
                p=(30, 80), c=(200, 400), alpha=(0.8, 0.9)),
    "mozzarella": _m((2, 4), (0.8, 1.5), (2, 4), mu_s=(0.5, 0.7), mu_k=(0.4, 0.5),
                     p=(150, 250), c=(3000, 5000), alpha=(0.45, 0.55),
                bind=(0.2, 0.4), tau=(0.5, 1)),
    "eggplant": _m((5, 7), (1, 2), (2, 3.5), (1, 2), (6, 9), mu_s=(0.35, 0.45),
                   mu_k=(0.2, 0.3), p=(100, 200), c=(400, 800), alpha=(0.55, 0.65),
                bind=(0.3, 0.6), tau=(0.5, 1)),
    "cucumber": _m((3, 4.5), (2.5, 4), (3, 5), (1, 2), (5, 8), mu_s=(0.3, 0.4),
                   mu_k=(0.2, 0.25), p=(150, 250), c=(500, 900), alpha=(0.55, 0.65),
                bind=(0.5, 1), tau=(0.5, 1), split=(15, 20)),
    "zucchini": _m((3, 5), (2.5, 4), (3.5, 5.5), (1, 2), (6, 9), mu_s=(0.35, 0.45),
                   mu_k=(0.2, 0.3), p=(150, 250), c=(500, 900), alpha=(0.55, 0.65),
                bind=(0.5, 1), tau=(0.5, 1), split=(16, 21)),
    "cheddar": _m((2, 4), (2, 4), (4, 7), mu_s=(0.5, 0.6), mu_k=(0.35, 0.45), p=(200, 350),
                  c=(1500, 3000), alpha=(0.55, 0.65),
                bind=(1, 1.5), tau=(0.5, 1), split=(18, 24)),
    "sausage": _m((2.5, 4), (1.5, 3), (3, 5), (0.5, 1), (8, 12), mu_s=(0.45, 0.55),
                  mu_k=(0.3, 0.4), p=(200, 300), c=(1500, 2500), alpha=(0.65, 0.75),
                bind=(0.3, 0.6), tau=(0.5, 1)),
    "onion": _m((5, 7), (2, 3.5), (3, 5), (0.5, 1), (4, 6), mu_s=(0.35, 0.45),
                mu_k=(0.2, 0.25), p=(150, 250), c=(500, 1000), alpha=(0.55, 0.65),
                bind=(0.5, 1), tau=(0.5, 1), split=(16, 22)),
    "orange": _m((6, 8), (1.5, 3), (2, 3.5), (4, 6), (10, 15), mu_s=(0.4, 0.5),
                 mu_k=(0.25, 0.3), p=(200, 300), c=(800, 1500), alpha=(0.6, 0.7),
                bind=(0.5, 1), tau=(0.5, 1), split=(15, 19)),
    "pear": _m((6, 8), (3, 5), (4, 7), (0.5, 1), (7, 10), (10, 14), mu_s=(0.45, 0.55),
               mu_k=(0.25, 0.3), p=(250, 350), c=(800, 1500), alpha=(0.6, 0.7),
                bind=(1, 1.5), tau=(0.5, 1), split=(17, 23)),
    "lemon": _m((5, 6.5), (2, 3.5), (2, 4), (3, 5), (14, 20), mu_s=(0.45, 0.55),
                mu_k=(0.3, 0.35), p=(250, 400), c=(800, 1500), alpha=(0.6, 0.7),
                bind=(1, 2), tau=(0.5, 1), split=(16, 20)),
    "apple": _m((6, 8), (4, 6), (6, 9), (0.5, 1), (9, 13), (14, 20), mu_s=(0.5, 0.6),
                mu_k=(0.3, 0.35), p=(300, 450), c=(800, 1500), alpha=(0.65, 0.75),
                bind=(1, 2), tau=(0.5, 1), split=(17, 21)),
    "potato": _m((4, 7), (5, 8), (8, 12), (1, 1.5), (10, 14), mu_s=(0.55, 0.7),
                 mu_k=(0.3, 0.4), p=(350, 550), c=(1000, 2000), alpha=(0.65, 0.75),
                bind=(1.5, 2.5), tau=(0.5, 1), split=(20, 26)),
    "carrot": _m((1.5, 4), (6, 10), (10, 14), (0.5, 1), (11, 15), (13, 17), mu_s=(0.6, 0.7),
                 mu_k=(0.35, 0.45), p=(450, 700), c=(1000, 2000), alpha=(0.65, 0.75),
                bind=(2, 3), tau=(0.5, 1), split=(18, 24)),
    "sweet-potato": _m((4, 6), (7, 10), (12, 16), (1, 2), (14, 18), mu_s=(0.6, 0.75),
                       mu_k=(0.35, 0.45), p=(500, 750), c=(1500, 2500), alpha=(0.65, 0.75),
                bind=(2, 3), tau=(0.5, 1), split=(22, 28)),
}  # fmt: skip

CONTROL_CLASSES = (
    "butter",
    "tofu",
    "cheddar",
    "banana",
    "cucumber",
    "tomato",
    "lemon",
    "potato",
    "carrot",
    "apple",
)
"""The 10 classes of the control study (the study's robot experiments used 10 of its 20)."""

CONSTANTS: dict[str, float] = {
    "mass": 1.2,
    "arm_damping": 4.0,
    "rate_squeeze": 30.0,
    "wedge": 0.5,
    "slice_v0": 0.01,
    "saw_clear": 0.02,
    "stick_speed": 1e-4,
    "board_stiffness": 5e4,
    "board_damping": 150.0,
    "force_limit": 30.0,
    "sim_rate": 1000.0,
    "obs_rate": 100.0,
    "position_noise": 5e-5,
}
"""Constants shared by every class (SI units); see the module docstring."""

SUBSTEPS = int(CONSTANTS["sim_rate"] / CONSTANTS["obs_rate"])


def material_table() -> str:
    """The class table in Markdown, in the units of the docs (cm, kN/m, mm)."""
    head = (
        "| class | h (cm) | k (kN/m) | flesh (N) | skin (mm) | skin (N) | core (N) | mu_s | mu_k "
        "| p (N/m) | c (N s/m^2) | alpha | kappa (kN/m) | tau (s) | split (N) |"
    )
    lines = [head, "|---" * 15 + "|"]

    def r(pair: tuple[float, float], scale: float = 1.0) -> str:
        if pair == (0, 0) or not np.isfinite(pair[0]):
            return "-"
        return f"{pair[0] * scale:g}-{pair[1] * scale:g}"

    for name, m in MATERIALS.items():
        lines.append(
            f"| {name} | {r(m.thickness, 100)} | {r(m.stiffness, 1e-3)} | {r(m.flesh)} "
            f"| {r(m.skin_depth, 1e3)} | {r(m.skin)} | {r(m.core)} | {r(m.mu_s)} | {r(m.mu_k)} "
            f"| {r(m.pressure)} | {r(m.viscosity)} | {r(m.slicing)} | {r(m.binding, 1e-3)} "
            f"| {r(m.relax) if m.binding != (0, 0) else '-'} | {r(m.strength)} |"
        )
    return "\n".join(lines)


def _class_names(classes: str | Sequence[str]) -> list[str]:
    names = [classes] if isinstance(classes, str) else list(classes)
    for name in names:
        if name not in MATERIALS:
            raise ConfigError(f"unknown material {name!r}; known: {', '.join(MATERIALS)}")
    return names


def sample_items(classes: str | Sequence[str], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Draw one item per entry of ``classes``: each hidden property uniform in its class's range.

    Returns a dict of (B,) float64 arrays, one per :data:`PROPERTY_NAMES`, plus ``core_lo``
    and ``core_hi`` (the core band in metres of depth; an empty band when a class has no core).
    """
    names = _class_names(classes)
    out: dict[str, np.ndarray] = {}
    for prop in PROPERTY_NAMES:
        lo = np.array([getattr(MATERIALS[n], prop)[0] for n in names], dtype=np.float64)
        hi = np.array([getattr(MATERIALS[n], prop)[1] for n in names], dtype=np.float64)
        draw = rng.random(len(names))
        with np.errstate(invalid="ignore"):  # (inf, inf): the item never splits
            out[prop] = np.where(hi > lo, lo + (hi - lo) * draw, lo)
    has_core = np.array([MATERIALS[n].core != (0, 0) for n in names])
    band = np.array([MATERIALS[n].core_band for n in names], dtype=np.float64).reshape(-1, 2)
    out["core_lo"] = np.where(has_core, band[:, 0] * out["thickness"], np.inf)
    out["core_hi"] = np.where(has_core, band[:, 1] * out["thickness"], -np.inf)
    return out


class CuttingPhysics:
    """The cutting dynamics of B items at once, stepped at 1 kHz (vectorised NumPy).

    Parameters
    ----------
    items
        Hidden properties, from :func:`sample_items` (each a (B,) array).
    start
        (B, 2) initial knife positions (Px, Pz) in m; Pz > 0 is above the item.
    constants
        Overrides of :data:`CONSTANTS`.

    Attributes
    ----------
    pos, vel
        (B, 2) knife position (m) and velocity (m/s).
    front
        (B,) height of the cut front z_f (m): 0 before the cut, -h when through.
    force
        (B, 2) force applied on the last substep (after clipping), N.
    resistance
        (B, 2) material force on the knife on the last substep (friction, viscous,
        fracture, board), N; what a force sensor at the wrist would read minus F.
    impact_speed
        (B,) vertical speed (m/s) when the blade first reached the board (NaN before).
    fault
        (B,) whether a substep of that cut was commanded a NaN or infinite force; such a
        force is applied as zero, so that the state stays finite (see :meth:`step`).
    time
        Seconds simulated.
    """

    def __init__(
        self,
        items: dict[str, np.ndarray],
        start: np.ndarray,
        constants: dict[str, float] | None = None,
    ) -> None:
        self.c = dict(CONSTANTS)
        if constants:
            unknown = set(constants) - set(CONSTANTS)
            if unknown:
                raise ConfigError(f"unknown constants {sorted(unknown)}; known: {list(CONSTANTS)}")
            self.c.update(constants)
        self.items = {k: np.asarray(v, dtype=np.float64) for k, v in items.items()}
        self.pos = np.array(start, dtype=np.float64).reshape(-1, 2)
        b = self.pos.shape[0]
        for k, v in self.items.items():
            if v.shape != (b,):
                raise ConfigError(f"item property {k!r} has shape {v.shape}, expected ({b},)")
        self.vel = np.zeros((b, 2))
        self.front = np.zeros(b)
        self.force = np.zeros((b, 2))
        self.resistance = np.zeros((b, 2))
        self.impact_speed = np.full(b, np.nan)
        self.clamp = np.zeros(b)
        self.split = np.zeros(b, dtype=bool)
        self.fault = np.zeros(b, dtype=bool)
        self.time = 0.0
        self.dt = 1.0 / self.c["sim_rate"]

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    @property
    def done(self) -> np.ndarray:
        """(B,) whether the cut has reached the board."""
        return self.front <= -self.items["thickness"] + 1e-9

    def fracture_force(self, depth: np.ndarray) -> np.ndarray:
        """(B,) fracture force of the layer at ``depth`` (m below the top) of each item."""
        it = self.items
        f = it["flesh"]
        f = np.where(depth < it["skin_depth"], it["skin"], f)
        in_core = (depth >= it["core_lo"]) & (depth <= it["core_hi"])
        return np.where(in_core, it["core"], f)

    def step(self, force: np.ndarray) -> None:
        """Advance one 1 kHz substep with ``force`` (B, 2), clipped to the force limit.

        A cut commanded a NaN or infinite force gets no force on that substep and its
        :attr:`fault` is set (a stop, not an exception: this is the 1 kHz plant; a NaN would
        otherwise pass the clip and leave its state NaN for good).
        """
        c, it, dt = self.c, self.items, self.dt
        lim = c["force_limit"]
        f = np.asarray(force, dtype=np.float64).reshape(self.n, 2)
        if not np.isfinite(f).all():
            bad = ~np.isfinite(f).all(axis=1)
            self.fault |= bad
            f = np.where(bad[:, None], 0.0, f)
        f = np.clip(f, -lim, lim)
        pz = self.pos[:, 1]
        vx, vz = self.vel[:, 0], self.vel[:, 1]
        h = it["thickness"]
        enclosed = np.clip(-pz, 0.0, h)

        # Fracture: a spring up to the (slicing-reduced) fracture force, then the front moves.
        xi2 = (vx / (np.abs(vz) + c["slice_v0"])) ** 2
        f_frac = self.fracture_force(-self.front) * (1.0 - it["slicing"] * xi2 / (1.0 + xi2))
        # A split item falls apart: nothing ahead of the blade, nothing pressing on its sides.
        f_frac = np.where(self.split, 0.0, f_frac)
        material_left = self.front > -h + 1e-9
        f_el = np.where(material_left, it["stiffness"] * np.maximum(self.front - pz, 0.0), 0.0)
        # Kerf closure: descending through fresh material builds a clamp on the blade's faces,
        # which relaxes with time and is cleared by sliding the blade (implicit Euler).
        growth = np.where(f_el > 0, it["binding"] * np.maximum(-vz, 0.0), 0.0)
        relief = 1.0 / it["relax"] + np.abs(vx) / c["saw_clear"]
        self.clamp = np.where(
            (enclosed > 0) & ~self.split, (self.clamp + dt * growth) / (1.0 + dt * relief), 0.0
        )
        wedging = self.clamp + c["wedge"] * np.minimum(f_el, f_frac)
        self.split |= material_left & (wedging > it["strength"])
        broke = f_el > f_frac
        self.front = np.where(broke, np.maximum(pz + f_frac / it["stiffness"], -h), self.front)
        f_el = np.minimum(f_el, f_frac)
        # The blade on the board pinches the last ligament through.
        self.front = np.where(pz <= -h, -h, self.front)
        first_touch = (pz <= -h) & np.isnan(self.impact_speed)
        self.impact_speed = np.where(first_touch, np.abs(vz), self.impact_speed)

        board_pen = np.maximum(-h - pz, 0.0)
        f_board = np.where(
            board_pen > 0, c["board_stiffness"] * board_pen - c["board_damping"] * vz, 0.0
        )
        f_board = np.maximum(f_board, 0.0)
        loss = c["arm_damping"] + it["viscosity"] * enclosed
        rest_x = f[:, 0] - loss * vx
        rest_z = f[:, 1] - loss * vz + f_el + f_board

        # Coulomb friction with stiction in the blade plane.
        normal = (
            enclosed * it["pressure"] * (1.0 + c["rate_squeeze"] * np.abs(vz))
            + c["wedge"] * f_el
            + self.clamp
        ) * ~self.split
        speed = np.hypot(vx, vz)
        moving = speed > c["stick_speed"]
        rest_norm = np.hypot(rest_x, rest_z)
        stuck = ~moving & (rest_norm <= it["mu_s"] * normal)
        # Kinetic friction against the velocity, or against the pulling force when starting.
        dir_x = np.where(
            moving, vx / np.maximum(speed, 1e-12), rest_x / np.maximum(rest_norm, 1e-12)
        )
        dir_z = np.where(
            moving, vz / np.maximum(speed, 1e-12), rest_z / np.maximum(rest_norm, 1e-12)
        )
        fk = it["mu_k"] * normal
        ax = (rest_x - fk * dir_x) / c["mass"]
        az = (rest_z - fk * dir_z) / c["mass"]
        nvx = vx + dt * ax
        nvz = vz + dt * az
        # Friction cannot reverse the motion within a substep: the blade stops (and may stick).
        reversed_ = moving & (nvx * vx + nvz * vz < 0.0) & (fk > 0)
        halt = stuck | reversed_
        nvx = np.where(halt, 0.0, nvx)
        nvz = np.where(halt, 0.0, nvz)
        self.vel = np.stack([nvx, nvz], axis=1)
        self.pos = self.pos + dt * self.vel
        fr_x = np.where(stuck, -rest_x, -fk * dir_x)
        fr_z = np.where(stuck, -rest_z + f_el + f_board, -fk * dir_z + f_el + f_board)
        self.resistance = np.stack([fr_x - loss * vx, fr_z - loss * vz], axis=1)
        self.force = f
        self.time += dt


class CuttingEnv(gym.Env):
    """One cut of one item: observe the knife position at 100 Hz, command forces.

    ``reset(seed=...)`` draws an item of ``material`` (or of a class drawn
    uniformly from ``classes`` when ``material`` is None) and puts the knife
    ``start_height`` above it; ``step(action)`` holds the force ``action``
    (Fx, Fz), clipped to +-30 N, for 10 physics substeps (10 ms) and returns
    the noisy position. :meth:`substep` steps the physics alone at 1 kHz, for
    controllers that run at that rate.

    Reward: the depth cut during the step (m). ``terminated`` when the cut
    reaches the board; ``truncated`` after ``max_seconds``. ``info`` holds
    ``force`` (mean applied force of the step, N), ``depth`` (of the cut, m),
    ``thickness`` (m), ``material``, ``time`` (s) and ``fault`` (a substep was
    commanded a non-finite force).

    Non-finite forces: :meth:`step` (100 Hz, the agent's API) raises a
    DataError naming ``action``; :meth:`substep` (the 1 kHz plant of the
    real-time loop, which must not raise) applies no force instead and sets
    :attr:`fault`, so the state stays finite.

    Parameters
    ----------
    material
        A class of :data:`MATERIALS`, or None for a random class per episode.
    classes
        Classes drawn from when ``material`` is None (default: all 20).
    start_height
        Knife height above the item at reset (m).
    max_seconds
        Episode length limit (s).
    constants
        Overrides of :data:`CONSTANTS`.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "render_fps": 100}

    def __init__(
        self,
        material: str | None = "lemon",
        *,
        classes: Sequence[str] | None = None,
        start_height: float = 0.01,
        max_seconds: float = 20.0,
        constants: dict[str, float] | None = None,
    ) -> None:
        if material is not None:
            _class_names(material)
        self.classes = _class_names(classes) if classes is not None else list(MATERIALS)
        if not self.classes:
            raise ConfigError("classes is empty")
        if not np.isfinite(start_height) or start_height < 0:
            raise ConfigError(f"start_height must be >= 0, got {start_height}")
        if not np.isfinite(max_seconds) or max_seconds <= 0:
            raise ConfigError(f"max_seconds must be > 0, got {max_seconds}")
        self.material = material
        self.start_height = float(start_height)
        self.max_seconds = float(max_seconds)
        self.constants = dict(CONSTANTS, **(constants or {}))
        lim = self.constants["force_limit"]
        self.action_space = gym.spaces.Box(-lim, lim, shape=(2,), dtype=np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.physics: CuttingPhysics | None = None
        self.current_material: str | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        name = self.material or self.classes[int(rng.integers(len(self.classes)))]
        self.current_material = name
        items = sample_items([name], rng)
        self.physics = CuttingPhysics(items, np.array([[0.0, self.start_height]]), self.constants)
        return self._observe(), self._info(np.zeros(2))

    def _observe(self) -> np.ndarray:
        assert self.physics is not None
        noise = self.constants["position_noise"] * self.np_random.standard_normal(2)
        return self.physics.pos[0] + noise

    def _info(self, force: np.ndarray) -> dict[str, Any]:
        p = self.physics
        assert p is not None
        return {
            "force": force,
            "depth": float(-p.front[0]),
            "thickness": float(p.items["thickness"][0]),
            "material": self.current_material,
            "time": p.time,
            "fault": bool(p.fault[0]),
        }

    @property
    def fault(self) -> bool:
        """Whether a substep of this episode was commanded a NaN or infinite force."""
        return self.physics is not None and bool(self.physics.fault[0])

    def substep(self, force: np.ndarray) -> np.ndarray:
        """One 1 kHz physics substep with ``force`` (2,); returns the true (Px, Pz).

        A NaN or infinite force is applied as zero and sets :attr:`fault` (never raises)."""
        if self.physics is None:
            raise ConfigError("call reset() before substep()")
        self.physics.step(np.asarray(force, dtype=np.float64).reshape(1, 2))
        return self.physics.pos[0].copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.physics is None:
            raise ConfigError("call reset() before step()")
        action = finite_array(action, "action", "cutting env")
        if action.size != 2:
            raise ConfigError(f"action must be two forces (Fx, Fz), got {action}")
        action = action.reshape(2)
        depth0 = -self.physics.front[0]
        applied = np.zeros(2)
        for _ in range(SUBSTEPS):
            self.physics.step(action[None, :])
            applied += self.physics.force[0]
        p = self.physics
        reward = float(-p.front[0] - depth0)
        terminated = bool(p.done[0])
        truncated = bool(p.time >= self.max_seconds - 1e-9) and not terminated
        return self._observe(), reward, terminated, truncated, self._info(applied / SUBSTEPS)
