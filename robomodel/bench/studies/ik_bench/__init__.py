"""Inverse-kinematics solvers side by side on the same random reachable poses.

Poses are the forward kinematics of joint values drawn uniformly within the
limits (seeded), so every one is reachable. Solvers:

- ``nr`` and ``lm``: Newton-Raphson and Levenberg-Marquardt from all joints 0
  (the KDL baselines of the TIAGo study), one pose at a time;
- ``nr:learned:MODEL``, ``lm:learned:MODEL``: the same, started at the network's guess;
- ``batch``: :func:`robomodel.ik.solve_batch` from the middle of the limits;
- ``learned:MODEL``: a saved :class:`~robomodel.models.InverseKinematics` alone;
- ``hybrid:MODEL``: its seeds refined by ``solve_batch``;
- ``tracik``: TRAC-IK through pytracik (a peer, when installed), seeded at the
  middle of the limits, 5 ms timeout, its limits set from the Robot (it reads
  TIAGo's as zero from the URDF's safety_controller tags);
- ``ikpy``: ikpy's scipy least-squares solver (a peer, when installed), its
  chain from ``torso_lift_link`` through ``arm_1_link`` to the end effector,
  seeded at the middle of the limits; it takes some 10 ms a pose, so it runs
  on the first ``ikpy_poses`` poses only (its records say how many).

``batch`` and ``hybrid`` split the poses across ``solver_processes`` processes
(torch on one thread each) when asked; the pool is started and the model loaded
before the clock starts, as for every solver.

The bench is an :class:`~robomodel.bench.engine.Study` (:class:`IkBenchStudy`):
a cell is one solver on all the poses, so a run resumes where a killed one
stopped and runs on Ray. Every cell draws the same poses from the seed, so
splitting the old loop into cells changed no number. It measures speed: the
cells run one at a time unless the engine is told otherwise (``jobs``), and
cells run side by side compete for the cores.

Success is TRAC-IK's test: position error <= 1e-5 m and rotation angle
<= 1e-5 rad; the looser 1 mm / 0.01 rad is reported too.
"""

from __future__ import annotations

from robomodel.bench.studies.ik_bench.cells import IkBenchStudy, make_solver, run_ik_bench
from robomodel.bench.studies.ik_bench.spec import SCHEMA, SOLVERS, IkBenchSpec, check_solver

__all__ = [
    "SCHEMA",
    "SOLVERS",
    "IkBenchSpec",
    "IkBenchStudy",
    "check_solver",
    "make_solver",
    "run_ik_bench",
]
