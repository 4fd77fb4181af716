"""Neural-network learners (PyTorch, CPU) with the scikit-learn estimator API.

Importing this package imports torch; ``robomodel.learners`` reaches it only on first use.
The DeepMPC model of the food-cutting study is
:class:`~robomodel.learners.neural.deepmpc.DeepMPC`. The six network designs of the TIAGo
inverse-kinematics study are in
:mod:`robomodel.learners.neural.ik_networks` (``build(name, n_inputs)``).
"""

from __future__ import annotations

from robomodel.learners.neural.deepmpc import DeepMPC
from robomodel.learners.neural.mlp import MLP

__all__ = ["MLP", "DeepMPC"]
