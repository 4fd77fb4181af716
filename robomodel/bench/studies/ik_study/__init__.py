"""The TIAGo deep-learning IK study, reproduced at a scale that runs in minutes.

Tables of the study (dnn-inverse-kinematics-tiago, Tables 2-6), each a group of
cells of the benchmark engine (resumable, ``jobs`` processes):

- ``encoding``: SimpleMlp on ``samples_small`` non-normalised samples with the
  orientation as none / quaternion / rotation matrix / 6-D (Table 2);
- ``scaler``: SimpleMlp, quaternions, the five normalisations (Table 3);
- ``network``: the six networks on ``samples`` samples, robust scaling (Table 4);
- ``curriculum``: SimpleMlp with four nested parts by equal distance or equal
  counts, moving on at the plateau or at a threshold (Table 5);
- ``classic``: SubnetMlp against Newton-Raphson and Levenberg-Marquardt from
  all joints 0 on the test poses (Table 6), and ours beside them: a pose-loss
  MLP, NR / LM started at its guess, and the hybrid solver.

Training is the study's (Adam, MSE, rate 0.1 down to 1e-4 by tenfold drops
after ``patience`` stalled epochs, at most ``max_epochs``), except that the
networks too slow for a CPU budget get fewer epochs or samples
(``epoch_caps``, ``train_caps``); every record says what it ran with. Data:
FK samples within the limits less 0.2 rad, at least 0.3 m high and within
0.8 m of ``arm_1_link``, duplicates removed, split 70/20/10 (seeded).

The study's MSE is over its normalised outputs; ours is over the joints scaled
to [-1, 1] by the limits, so the MSE columns compare trends, not values. The
orientation error is the study's quaternion pseudometric min(|q1 - q2|, |q1 + q2|).
"""

from __future__ import annotations

from robomodel.bench.studies.ik_study.cells import IkStudy, StudyCell
from robomodel.bench.studies.ik_study.spec import SCHEMA, TABLES, IkStudySpec

__all__ = [
    "SCHEMA",
    "TABLES",
    "IkStudy",
    "IkStudySpec",
    "StudyCell",
]
