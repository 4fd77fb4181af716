"""Motor adaptation to a force field: deviation, its decay over trials, and the after-effect.

The protocol of Shadmehr and Mussa-Ivaldi (1994), on a simulated arm: centre-out reaches to
``n_targets`` targets ``radius`` away, each along a minimum-jerk straight path of
``movement_time`` s, tracked by RMRC (true Jacobian, nominal rigid-body inverse dynamics; the
friction and the field are hidden). ``baseline`` trials without the field, ``field`` trials
with a curl field ``F = B dx`` at the hand (``strength`` N s/m), then ``after`` trials without
it again.

Controllers:

- ``fixed``: RMRC alone; its velocity loop (compliant gains, ``kv``, ``ki``) rejects the field
  only as feedback, so the hand deviates on every field trial;
- ``adaptive``: :class:`~robomodel.control.rmrc.AdaptiveRMRC`, whose residual torque model
  (I-SSGPR by default, ``partial_fit`` at ``learn_rate_hz``) learns online what the nominal
  model misses; the deviation decays over the field trials, and when the field is switched
  off the learned compensation pushes the hand the other way (the after-effect), which then
  washes out.

Per trial: ``peak_deviation_m`` (the signed largest distance of the hand from the straight
start-goal line during the movement; positive to the left of the motion), ``final_error_m``,
``field_on``; per controller the compute time of a step and of a learning update.

On the benchmark engine (:mod:`robomodel.bench.engine`) a cell is one controller's whole
protocol (:class:`AdaptationStudy`): its trials stay in one cell because the adaptive
controller learns from one trial to the next. The two cells share no random stream: the
target order comes from a generator seeded with ``seed`` alone and every trial reseeds the
environment (``seed * 10_000 + trial``), so each cell rebuilds exactly the targets and the
sensor noise that the other sees. A cell gives its records and, as arrays, the hand paths of
the trials the path figure shows.
"""

from robomodel.bench.studies.adaptation.cells import (
    RESIDUAL_SETTINGS,
    AdaptationStudy,
    Cell,
    residual_learner,
    run_adaptation_bench,
)
from robomodel.bench.studies.adaptation.spec import (
    CONTROLLERS,
    SCHEMA,
    AdaptationSettings,
    adaptation_learners,
)

# Every public name of the study, from the module that now holds it.
__all__ = [
    "CONTROLLERS",
    "RESIDUAL_SETTINGS",
    "SCHEMA",
    "AdaptationSettings",
    "AdaptationStudy",
    "Cell",
    "adaptation_learners",
    "residual_learner",
    "run_adaptation_bench",
]
