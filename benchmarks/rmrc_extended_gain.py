"""Why a learned Jacobian loses the compatible secondary task on planar-3r, and what Broyden fixes.

With a compatible secondary task J_2 (one row, one redundant DoF) converged, RMRC resolves
through the extended Jacobian, and the hand error obeys de/dt = -Kp M e with M the task block
of J [J_0; J_2]^-1 (J true, J_0 learned); with the primary alone the gain is J J_0^+. This
script fits the rmrc bench's models (seed 0), runs the compatible task to 6 near goals with
the raw XCSF Jacobian and with Broyden's correction, and prints the final hand error and the
smallest real part of the eigenvalues of both gains along each raw-J trial (negative: the loop
pushes the hand away from the goal).

    PYTHONPATH=. python benchmarks/rmrc_extended_gain.py
"""

from __future__ import annotations

import numpy as np
import torch

from robomodel.bench.studies.rmrc import RMRCSettings, run_trial
from robomodel.bench.studies.rmrc.cells import _compatible_task, _controller, _goals, _Models
from robomodel.envs import ReachingEnv


def main() -> None:
    torch.set_num_threads(1)
    s = RMRCSettings("planar-3r", controllers=("learned",), dynamics=("rbd",), practice=0)
    env = ReachingEnv(s.arm, duration=s.duration)
    robot = env.robot
    models = _Models(robot, s)
    rng = np.random.default_rng(s.seed + 1)
    _goals(env, s, "near", 6, rng)  # the bench's test goals come first
    goals = _goals(env, s, "near", 6, rng)

    def gains(q: np.ndarray, J2: np.ndarray) -> tuple[float, float]:
        J, J0 = robot.jacobian(q)[:2], models.velocity.jacobian(q)[:2]
        M = (np.vstack([J, J2]) @ np.linalg.inv(np.vstack([J0, J2])))[:2, :2]
        return (
            float(np.linalg.eigvals(M).real.min()),
            float(np.linalg.eigvals(J @ np.linalg.pinv(J0)).real.min()),
        )

    for g, (goal, q_goal) in enumerate(goals):
        task = _compatible_task(robot, env.axes, q_goal)
        row = []
        for broyden in (False, True):
            ctrl = _controller("learned:rbd", env, models, secondary=task, broyden=broyden)
            log = run_trial(env, ctrl, s.reference_for(env.centre, goal), goal=goal, seed=100 + g)
            row.append(1e3 * float(np.linalg.norm(log["hand"][-1] - goal)))
            if not broyden:
                along = np.array([gains(q, task.matrix) for q in log["q"][::100]])
        print(
            f"goal {g}: final error raw J {row[0]:8.2f} mm, Broyden {row[1]:6.3f} mm; "
            f"min Re eig along the raw trial: extended {along[:, 0].min():+.2f}, "
            f"primary-only {along[:, 1].min():+.2f}"
        )


if __name__ == "__main__":
    main()
