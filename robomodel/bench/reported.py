"""Figures that the studies and peers report, for the "reported" columns.

These are the sources' numbers, never ours; every table that shows one says
whose it is. Sources: ../shared/REFERENCES.md and the papers.
"""

from __future__ import annotations

__all__ = ["IK_STUDY_REPORTED", "IK_STUDY_SOURCE", "PCESN_STUDY_REPORTED", "PCESN_STUDY_SOURCE"]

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


IK_STUDY_SOURCE = (
    "'Deep Neural Networks for the Inverse Kinematics of the 7-DoF arm of TIAGo' "
    "(dnn-inverse-kinematics-tiago), Tables 2-6: test MSE (the study's normalised joints), "
    "mean position error (m) and mean quaternion pseudometric min(|q1 - q2|, |q1 + q2|)"
)

# (table, variant) -> {metric: value}, as published. Table 2 and 3: SimpleMlp, 10,000 samples
# (Table 2 not normalised); Tables 4 and 5: 100,000 samples, robust scaling, quaternions.
IK_STUDY_REPORTED: dict[tuple[str, str], dict[str, float]] = {
    ("encoding", "quaternion"): {"mse": 0.5964, "position_error_m": 0.4847, "orientation": 0.6157},
    ("encoding", "matrix"): {"mse": 0.7476, "position_error_m": 0.4855, "orientation": 0.7356},
    ("encoding", "none"): {"mse": 0.8269, "position_error_m": 0.4433, "orientation": 0.8954},
    ("scaler", "none"): {"mse": 0.6163, "position_error_m": 0.4770, "orientation": 0.6295},
    ("scaler", "standard"): {"mse": 0.7297, "position_error_m": 0.3351, "orientation": 0.7630},
    ("scaler", "minmax"): {"mse": 0.3111, "position_error_m": 0.4740, "orientation": 0.9439},
    ("scaler", "maxabs"): {"mse": 0.1074, "position_error_m": 0.1750, "orientation": 0.3352},
    ("scaler", "robust"): {"mse": 0.1292, "position_error_m": 0.1470, "orientation": 0.3081},
    ("network", "simple-mlp"): {"mse": 0.1286, "position_error_m": 0.1395, "orientation": 0.2992},
    ("network", "deep-mlp"): {"mse": 1.4451, "position_error_m": 0.7872, "orientation": 1.0508},
    ("network", "subnet-mlp"): {"mse": 0.1155, "position_error_m": 0.1429, "orientation": 0.2949},
    ("network", "cnn"): {"mse": 1.3380, "position_error_m": 0.9288, "orientation": 1.0193},
    ("network", "simple-rnn"): {"mse": 0.1308, "position_error_m": 0.1468, "orientation": 0.3048},
    ("network", "lstm"): {"mse": 0.3578, "position_error_m": 0.5711, "orientation": 0.9405},
    ("curriculum", "none"): {"mse": 0.1286, "position_error_m": 0.1395, "orientation": 0.2992},
    ("curriculum", "distance-plateau"): {
        "mse": 0.1212,
        "position_error_m": 0.1351,
        "orientation": 0.2753,
    },
    ("curriculum", "distance-threshold"): {
        "mse": 0.1232,
        "position_error_m": 0.1400,
        "orientation": 0.2764,
    },
    ("curriculum", "count-plateau"): {
        "mse": 0.1222,
        "position_error_m": 0.1443,
        "orientation": 0.2889,
    },
    ("curriculum", "count-threshold"): {
        "mse": 0.1229,
        "position_error_m": 0.1432,
        "orientation": 0.2745,
    },
    # Table 6: joint MSE, failures (of a test set it does not size; its text says ~13 %), seconds.
    ("classic", "subnet-mlp"): {"joint_mse": 0.6901, "failures": 0, "seconds_total": 0.91},
    ("classic", "nr"): {"joint_mse": 2.9338, "failures": 9456, "seconds_total": 27.76},
    ("classic", "lm"): {"joint_mse": 27560.6995, "failures": 9416, "seconds_total": 12.89},
}
