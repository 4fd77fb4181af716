"""What is learned: models that wrap a learner and know the robot's state layout."""

from robomodel.models.forward_dynamics import (
    ForwardDynamics,
    Persistence,
    is_sequence_learner,
    split_state,
)

__all__ = ["ForwardDynamics", "Persistence", "is_sequence_learner", "split_state"]
