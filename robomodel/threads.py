"""How many threads torch uses inside a block of code.

One helper for every caller, low in the package so that learners (MLP,
DeepMPC) and the benchmark engine can all use it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["torch_threads"]


@contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run the block with ``n`` intra-op torch threads, then restore the previous count.

    Parameters
    ----------
    n : int or None
        The number of threads; ``None`` leaves the setting as it is.

    Notes
    -----
    The setting is process-wide: other threads that run torch during the
    block see it too. Without torch installed the block just runs.
    """
    if n is None:
        yield
        return
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)
