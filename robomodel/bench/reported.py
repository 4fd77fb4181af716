"""Figures that the studies and peers report, for the "reported" columns.

These are the sources' numbers, never ours; every table that shows one says
whose it is. Sources: ../shared/REFERENCES.md and the papers.
"""

from __future__ import annotations

__all__ = ["PCESN_STUDY_REPORTED", "PCESN_STUDY_SOURCE"]

PCESN_STUDY_SOURCE = (
    "Polydoros & Nalpantidis, 'A Reservoir Computing Approach for Learning Forward "
    "Dynamics of Industrial Manipulators', IROS 2016, Tables II-V (nMSE averaged over "
    "joints and leave-one-out folds)"
)

# (dataset, learner, protocol) -> {"position": mean, "velocity": mean}, as published.
PCESN_STUDY_REPORTED: dict[tuple[str, str, str], dict[str, float]] = {
    ("kuka", "pcesn", "one-step"): {"position": 1.67e-6, "velocity": 0.04},
    ("kuka", "gp", "one-step"): {"position": 4.96e-6, "velocity": 0.27},
    ("kuka", "lwbr", "one-step"): {"position": 1.03e-4, "velocity": 1.61},
    ("baxter", "pcesn", "one-step"): {"position": 2.40e-6, "velocity": 0.02},
    ("baxter", "gp", "one-step"): {"position": 4.68e-5, "velocity": 0.33},
    ("baxter", "lwbr", "one-step"): {"position": 2.67e-4, "velocity": 1.96},
    ("kuka", "pcesn", "rollout"): {"position": 1.01, "velocity": 1.48},
    ("kuka", "gp", "rollout"): {"position": 1.71, "velocity": 1.67},
    ("kuka", "lwbr", "rollout"): {"position": 2.42, "velocity": 3.59},
    ("baxter", "pcesn", "rollout"): {"position": 1.48, "velocity": 1.20},
    ("baxter", "gp", "rollout"): {"position": 1.6, "velocity": 1.93},
    ("baxter", "lwbr", "rollout"): {"position": 3.52, "velocity": 1.61},
}
