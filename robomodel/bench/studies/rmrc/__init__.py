"""Resolved-motion-rate control with learned kinematics and dynamics, and redundancy.

The study (Sigaud, Salaün and Padois 2011, "On-line regression algorithms for learning
mechanical models of robots: a survey"; Stulp and Sigaud's regression tutorial): learn the
Jacobian (velocity kinematics, local linear models of XCSF or LWPR) and the inverse dynamics
of an arm from motor babbling, then reach operational goals by RMRC with them, and hold a
second task in the null space of the first.

Protocol (every number seeded):

1. **Training data**: :func:`robomodel.collect.babbling` on the arm (seed ``seed``): random
   joint goals in the central ``span`` of the limits, tracked by computed torque on a Plant
   with viscous and Coulomb friction and sensor noise. The last trajectory is held out to
   measure the models' accuracy. The learners never see a test goal.
2. **Models**: velocity kinematics on [q, dq] (``xcsf``: conditions on q, linear models on
   dq; ``lwpr``); one or more inverse-dynamics models on [q, dq, ddq] (``dynamics``):

   - a learner of the regression bench fitted on babbling and then frozen (``mlp``, ``lwpr``,
     ``issgpr``, ...; those that do not standardise their own columns behind
     :class:`~robomodel.learners.Standardised`);
   - ``rbd``: the rigid-body parameters and friction identified by least squares from babbling
     (:class:`~robomodel.models.RigidBodyDynamics`), with a *wrong* prior: every link's mass,
     centre of mass and inertia scaled by a seeded factor in [1 - ``prior_error``,
     1 + ``prior_error``], as a CAD model is wrong;
   - ``residual:NAME``: that wrong nominal model plus NAME on its error;
   - ``NAME+online``: NAME fitted on babbling, then refined online
     (:class:`~robomodel.control.rmrc.OnlineInverseDynamics`, 100 Hz updates) during
     ``practice`` reaching trials to practice goals (seed ``seed + 2``, never a test goal),
     and frozen for the test trials: learning where the controller acts.

   And forward kinematics q -> x (LWPR) for the fully learned variant.
3. **Test goals** (seed ``seed + 1``), in one or more goal sets: ``near``, hand positions of
   configurations drawn around the home posture, 5-25 cm (planar) or 2-8 cm (iCub) from the
   home hand; ``far``, configurations drawn anywhere in the babbling span (so the learned
   Jacobian has data there), 30-80 cm (planar) or 8-15 cm (iCub) away, which includes
   near-stretched, near-singular postures. Each goal is one trial of
   :class:`~robomodel.envs.ReachingEnv` from the home posture. The reference
   (``reference``) is by default a straight minimum-jerk path of the hand from the home hand
   position to the goal in ``movement_time`` s (1.5 s), its velocity fed forward
   (:class:`~robomodel.control.rmrc.MinimumJerkReference`), then the goal held to the end of
   the trial; ``step`` gives the goal at once (the attractor ``nu = Kp (x_goal - x)``, which
   asks for the attractor's top speed and large accelerations at the start).
4. **Controllers**: ``true`` (true J and inverse dynamics: the upper bound), ``constant-J``
   (the true Jacobian of the home posture, frozen: the trivial baseline), ``learned-J``
   (learned J, true dynamics), ``learned`` (learned J and each learned inverse dynamics, named
   ``learned:DYN``; the hand position measured, as a tracker gives it) and ``learned-fk``
   (also the learned forward kinematics in the loop, with the first frozen dynamics model).
   Every controller clips its torque at the motors' limits with conditional-integration
   anti-wind-up. With ``broyden`` (the default) every learned Jacobian is corrected online
   within each trial by Broyden's secant update from the measured hand motion
   (:class:`~robomodel.control.rmrc.BroydenKinematics`: alpha 0.5 every 10 ms, steps above
   2 mrad), reset at the start of every trial.
5. **Redundancy** (arms with more joints than task axes; goals of the first goal set): the
   ``true`` and every ``learned:DYN`` controller with no secondary task, a compatible one
   (``planar-3r``: the hand orientation of the configuration the goal came from; other arms:
   the joint with the largest null-space motion there, held at that configuration's value) and
   an incompatible one (a full posture, all joints to another random configuration: the null
   space cannot reach it).

On the benchmark engine (:mod:`robomodel.bench.engine`), a cell is one controller's trials
of one experiment (``reaching/NAME``, ``redundancy/NAME``, ``practice/NAME``) or the models'
accuracy (``models``): a controller is built once and reset for each of its trials, and every
trial is seeded on its own, so the cells give the same records in any order, in any process.
The cells that need the learned models form one group, which fits them once (and lets the
online models practise before any test trial); the true and constant-J controllers' cells run
alone. A rerun on the same folder runs only the cells it lacks.

Records: arm, controller, experiment (``reaching`` | ``redundancy`` | ``practice`` |
``models`` | ``timing``), goal_set, goal, task (``none`` | ``compatible`` | ``incompatible``),
metric, value. Metrics: ``final_error_m`` (hand to goal at the end of the trial),
``reached_1cm``, ``time_to_1cm_s``, ``secondary_error`` (rad), ``step_time_us_median`` /
``_p95`` (per controller), model accuracies on held-out babbling (``jacobian_relative_error``,
``id_nmse`` per dynamics model, before and after practice, ``fk_error_m``).
"""

from robomodel.bench.studies.rmrc.cells import (
    DYNAMICS_SETTINGS,
    FK_SETTINGS,
    JACOBIAN_SETTINGS,
    Cell,
    Progress,
    RMRCStudy,
    dynamics_model,
    jacobian_learner,
    perturbed_robot,
    run_rmrc_bench,
    run_trial,
)
from robomodel.bench.studies.rmrc.report import SHOWN_PATHS
from robomodel.bench.studies.rmrc.spec import (
    ARM_CONSTANTS,
    ARMS,
    CONTROLLERS,
    GOAL_SETS,
    HOME_CANDIDATES,
    REFERENCES,
    SCHEMA,
    ArmConstants,
    RMRCSettings,
    dynamics_learners,
    jacobian_learners,
)

# Every public name of the study, from the module that now holds it.
__all__ = [
    "ARMS",
    "ARM_CONSTANTS",
    "CONTROLLERS",
    "DYNAMICS_SETTINGS",
    "FK_SETTINGS",
    "GOAL_SETS",
    "HOME_CANDIDATES",
    "JACOBIAN_SETTINGS",
    "REFERENCES",
    "SCHEMA",
    "SHOWN_PATHS",
    "ArmConstants",
    "Cell",
    "Progress",
    "RMRCSettings",
    "RMRCStudy",
    "dynamics_learners",
    "dynamics_model",
    "jacobian_learner",
    "jacobian_learners",
    "perturbed_robot",
    "run_rmrc_bench",
    "run_trial",
]
