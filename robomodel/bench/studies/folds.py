"""The folds of a leave-one-out study: the recordings, or contiguous segments of them."""

from __future__ import annotations

from robomodel.data import TrajectorySet
from robomodel.errors import ConfigError, DataError

__all__ = ["leave_one_out_folds"]


def leave_one_out_folds(
    data: TrajectorySet,
    name: str,
    segments: int | None = None,
    seconds: float | None = None,
    *,
    leave_one_out: bool = True,
    alternative: str = "",
) -> TrajectorySet:
    """``data`` as the folds of leave-one-out: each recording, or each of its ``segments``
    pieces (or pieces of ``seconds``; :meth:`TrajectorySet.segments`).

    Leaving one out needs two folds at least: one is refused here, before any cell runs,
    with what to do instead (``alternative``, e.g. another split of the study's own).
    ``leave_one_out=False`` (a study that tests on random samples) only cuts.
    """
    if segments is not None or seconds is not None:
        try:
            data = data.segments(segments, seconds)
        except DataError as error:
            raise ConfigError(f"{name}: {error.reason}") from None
    if leave_one_out and len(data) < 2:
        raise ConfigError(
            f"{name} holds one trajectory: leaving it out leaves nothing to train on; cut it "
            f"into pieces (--segments K or --segment SECONDS){alternative}"
        )
    return data
