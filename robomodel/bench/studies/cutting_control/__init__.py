"""The DeepMPC study's control benchmark: cutting rate of four controllers on 10 simulated foods.

Controllers (section VII-C of the study), all on the same seeded items of each class:

- ``generic``: one fixed-trajectory stiffness setting for every class, the fastest of
  :data:`~robomodel.collect.cutting.TUNING_GRID` that succeeds on >= 90 % of the tuning items
  of *every* class (so it is limited by the hardest class);
- ``cluster``: one setting per haptic category: the classes are grouped into
  :data:`N_CATEGORIES` = 5 categories by k-means on their mean hidden properties (the stand-in
  for Gemici and Saxena's learned haptic categories: class-level material properties mapped
  to categories), and each category's setting is tuned on its classes as above;
- ``tuned``: one setting per class, tuned on that class alone (the best a fixed-trajectory
  stiffness controller can do);
- ``deepmpc``: model-predictive control through a saved
  :class:`~robomodel.learners.neural.deepmpc.DeepMPC` (:func:`mpc_cut`), with the 1 kHz
  loop's :class:`~robomodel.control.guard.CuttingGuard` (:data:`DEEPMPC_GUARD`) and sawing
  starts for the optimiser (:data:`DEEPMPC_SAW_STARTS`): neither is in the study;
- ``deepmpc-unguarded``: the same model and optimiser with the study's control loop (no guard,
  no sawing starts) and the cost :data:`UNGUARDED_COST`;
- ``saw-guarded``: no model: a fixed force pattern (:data:`SAW_PATTERN`, a square wave of the
  sawing force and a constant push) through the same kind of guard (:data:`SAW_GUARD`;
  :func:`fixed_saw_cut`), the baseline that tells what the guard does without a model.

Tuning uses its own seeded items (never the test items). Each trial is one item drawn from its
class with a seeded generator shared by all controllers (paired trials). The cutting rate is
the study's: vertical distance cut / time from first contact to the board (or to the end of
the trial), reported for every trial, failed ones included (``impact_speed_m_s`` is None, null
in ``results.json``, where the knife never hit the board); ``success`` is
:data:`~robomodel.collect.cutting.SUCCESS` (through within 15 s, board hit at <= 0.1 m/s,
blade within 3 cm of the sawing range's centre).

The study runs on the benchmark engine (:class:`CuttingControlStudy`): a cell is one
controller on one class's test items, so a run resumes after a kill, runs on Ray and keeps
finished cells. The paired trials survive the split: each class's items come from that
class's own generator and each trial's observation noise from its own, so a cell rebuilds
exactly the items and noise the other controllers of its class see. A stiffness cell keeps its
trials together (they run as one batch on one noise generator). The stiffness settings are
tuned in the cells that use them (see :class:`CuttingControlStudy`).
"""

from __future__ import annotations

from robomodel.bench.studies.cutting_control.cells import (
    DEEPMPC_COST,
    DEEPMPC_GUARD,
    DEEPMPC_SAW_STARTS,
    METRICS,
    SAW_GUARD,
    SAW_PATTERN,
    UNGUARDED_COST,
    Cell,
    CuttingControlStudy,
    fixed_saw_cut,
    haptic_categories,
    mpc_cut,
    run_cutting_control,
    tune_controllers,
)
from robomodel.bench.studies.cutting_control.report import hardest_classes, summarise
from robomodel.bench.studies.cutting_control.spec import (
    CONTROLLERS,
    N_CATEGORIES,
    SCHEMA,
    CuttingControlSpec,
)

__all__ = [
    "CONTROLLERS",
    "DEEPMPC_COST",
    "DEEPMPC_GUARD",
    "DEEPMPC_SAW_STARTS",
    "METRICS",
    "N_CATEGORIES",
    "SAW_GUARD",
    "SAW_PATTERN",
    "SCHEMA",
    "UNGUARDED_COST",
    "Cell",
    "CuttingControlSpec",
    "CuttingControlStudy",
    "fixed_saw_cut",
    "haptic_categories",
    "hardest_classes",
    "mpc_cut",
    "run_cutting_control",
    "summarise",
    "tune_controllers",
]
