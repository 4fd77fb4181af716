"""Controllers: ``reset()`` and ``controller(t, state, reference) -> tau``.

Learning controllers (trajectory tracking, the intelligent-control study) live in their
own modules and are imported on first use: ``FeedbackErrorLearning`` and
``FeedbackErrorRegression`` (feedback_error), ``DynamicsBasis`` (dynamics_basis),
``NeuroEvolution`` (evolution), ``QLearningGains`` (qlearning), ``ActorCritic``
(actor_critic), ``LearnedComputedTorque`` (learned_computed_torque). Resolved-motion-rate
control: ``RMRC`` and ``AdaptiveRMRC`` (rmrc). Cutting: ``StiffnessCutter`` (stiffness),
``MPCOptimizer`` (mpc, gradient MPC through DeepMPC), ``CuttingGuard`` (guard, the 1 kHz
safety limits on its forces).

Desired trajectories that controllers and data collection share: ``minimum_jerk`` and
``MinimumJerkPath`` (references).

The controllers the studies run, by the names their ``--controllers`` options take (``pd``,
``fel:LEARNER``, ``learned-J``, ``deepmpc``, ...), with their classes, tags and sources:
:mod:`robomodel.control.registry` (``from robomodel.control import registry``).
"""

from __future__ import annotations

from typing import Any

from robomodel.control.base import Controller, Reference
from robomodel.control.pd import PD, ComputedTorque
from robomodel.control.references import MinimumJerkPath, minimum_jerk

_LAZY = {
    "ActorCritic": "robomodel.control.actor_critic",
    "AdaptiveRMRC": "robomodel.control.rmrc",
    "CuttingGuard": "robomodel.control.guard",
    "MPCOptimizer": "robomodel.control.mpc",
    "RMRC": "robomodel.control.rmrc",
    "StiffnessCutter": "robomodel.control.stiffness",
    "DynamicsBasis": "robomodel.control.dynamics_basis",
    "FeedbackErrorLearning": "robomodel.control.feedback_error",
    "FeedbackErrorRegression": "robomodel.control.feedback_error",
    "LearnedComputedTorque": "robomodel.control.learned_computed_torque",
    "NeuroEvolution": "robomodel.control.evolution",
    "QLearningGains": "robomodel.control.qlearning",
}

__all__ = [
    "PD",
    "ComputedTorque",
    "Controller",
    "MinimumJerkPath",
    "Reference",
    "minimum_jerk",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robomodel.control' has no attribute {name!r}")
