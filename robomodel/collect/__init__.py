"""Data collection in simulation: drive a Plant with a controller and record Trajectories.

Kinds (:data:`KINDS`): ``pick-and-place`` (the PC-ESN++ study's protocol),
``babbling``, ``sines`` and ``fk-samples`` (static poses, as the TIAGo
inverse-kinematics study builds its data). :func:`generate` runs one by name.
"""

from robomodel.collect.record import record
from robomodel.collect.tasks import (
    KINDS,
    PlantOptions,
    babbling,
    fk_samples,
    generate,
    pick_and_place,
    sines,
)

__all__ = [
    "KINDS",
    "PlantOptions",
    "babbling",
    "fk_samples",
    "generate",
    "pick_and_place",
    "record",
    "sines",
]
