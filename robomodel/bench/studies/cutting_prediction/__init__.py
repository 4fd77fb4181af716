"""The DeepMPC study's prediction benchmark on simulated cuts: future knife positions, 0.01-0.5 s.

Every model of :data:`MODELS` is fitted on the training cuts of
:func:`robomodel.collect.cutting.collect_cuts` (70 % of each class) and asked,
on windows cut every ``TEST_STRIDE`` steps from the test cuts (20 % of each
class), to predict the 50 future positions (0.5 s) from 70 past steps (0.7 s)
of positions and forces and the 50 future forces. Per horizon step the
benchmark reports the mean L2 distance in mm between predicted and true
position, the 2.5 and 97.5 percentiles of that distance over the windows (the
study's "95 % interval" of the prediction error), and the prediction time per
window. The validation cuts (10 %) are left to models that tune on them; the
baselines here hold out a tenth of their training cuts for early stopping.

The benchmark is a :class:`CuttingPredictionStudy` on the engine
(:mod:`robomodel.bench.engine`): a cell is one model (its fit and its test),
so a killed run resumes with the models it had not finished, and the models
run in parallel (``--jobs``) or as Ray tasks. The cuts are collected once,
before the cells, into the results folder; every cell reads them from there.
"""

from __future__ import annotations

from robomodel.bench.studies.cutting_prediction.cells import (
    TEST_STRIDE,
    CuttingPredictionStudy,
    errors_by_horizon,
    prepare_cuts,
    run_cutting_prediction,
)
from robomodel.bench.studies.cutting_prediction.models import DEFAULT_MODELS, MODELS
from robomodel.bench.studies.cutting_prediction.spec import SCHEMA, CuttingPredictionSpec

__all__ = [
    "DEFAULT_MODELS",
    "MODELS",
    "SCHEMA",
    "TEST_STRIDE",
    "CuttingPredictionSpec",
    "CuttingPredictionStudy",
    "errors_by_horizon",
    "prepare_cuts",
    "run_cutting_prediction",
]
