"""torch_threads: the one way learners and the engine set torch's thread count for a block."""

from __future__ import annotations

import pytest
import torch

from robomodel.threads import torch_threads


def test_sets_the_count_in_the_block_and_restores_it():
    before = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before


def test_none_leaves_the_count_alone():
    before = torch.get_num_threads()
    with torch_threads(None):
        assert torch.get_num_threads() == before


def test_restores_after_an_error_and_when_nested():
    before = torch.get_num_threads()
    with pytest.raises(RuntimeError), torch_threads(2):
        with torch_threads(1):
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
        raise RuntimeError("inside")
    assert torch.get_num_threads() == before


def test_learners_and_the_engine_share_it():
    from robomodel.bench import engine
    from robomodel.learners.neural import deepmpc, mlp

    assert engine.torch_threads is mlp.torch_threads is deepmpc.torch_threads is torch_threads
