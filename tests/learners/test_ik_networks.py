"""Tests of the six IK network designs of the TIAGo study (neural.ik_networks)."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import pytest
import torch
import yaml

from robomodel.errors import ConfigError, ModelError
from robomodel.learners.neural.ik_networks import (
    NETWORKS,
    Cnn,
    DeepMlp,
    SimpleMlp,
    SubnetMlp,
    build,
)

WIDTHS = (3, 7, 9, 12)  # position only, quaternion, 6-D, rotation matrix
TANH_NETS = ("simple-mlp", "deep-mlp", "cnn", "simple-rnn")

# Reduced sizes for the training test only (the study's sizes take seconds a step on 2 cores);
# the architecture is the same.
SMALL = {
    "simple-mlp": {},
    "deep-mlp": {"num_layers": (2, 4, 2), "units": (16, 32, 16)},
    "subnet-mlp": {},
    "cnn": {"filters": (16, 16), "units": (32, 32, 32, 32, 32), "dropout": 0.1},
    "simple-rnn": {},
    "lstm": {"lstm_units": (16,) * 5, "dense_units": (32,) * 5, "dropout": 0.0},
}


# The LSTM stack needs a larger step to halve its error within 200 steps.
LR = {"lstm": 1e-2}


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    # Small nets on a shared 2-core machine run ~50x slower with 2 contending torch threads.
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def n_params(net: torch.nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


@pytest.mark.parametrize("n_inputs", WIDTHS)
@pytest.mark.parametrize("name", sorted(NETWORKS))
def test_maps_batch_to_seven_joints(name: str, n_inputs: int) -> None:
    torch.manual_seed(0)
    net = build(name, n_inputs).eval()
    x = 3.0 * torch.randn(5, n_inputs)  # wide inputs push tanh nets towards saturation
    with torch.no_grad():
        y = net(x)
    assert y.shape == (5, 7)
    assert y.dtype == torch.float32
    assert torch.isfinite(y).all()
    if name in TANH_NETS:
        assert (y.abs() < 1.0).all()


def test_subnet_tanh_output_is_bounded() -> None:
    net = SubnetMlp(7, output_activation="tanh", activation="relu")
    with torch.no_grad():
        y = net(10.0 * torch.randn(8, 7))
    assert (y.abs() < 1.0).all()


@pytest.mark.parametrize("n_inputs", WIDTHS)
def test_simple_mlp_parameter_count(n_inputs: int) -> None:
    expected = n_inputs * 160 + 160 + 160 * 7 + 7
    assert n_params(SimpleMlp(n_inputs)) == expected


@pytest.mark.parametrize("n_inputs", WIDTHS)
def test_deep_mlp_parameter_count(n_inputs: int) -> None:
    widths = [n_inputs] + [128] * 20 + [256] * 40 + [128] * 20 + [7]
    expected = sum(a * b + b for a, b in itertools.pairwise(widths))
    net = DeepMlp(n_inputs)
    assert len(net.widths) == 80
    assert n_params(net) == expected


def test_subnet_parameter_count() -> None:
    units = (16, 272, 496, 496, 496, 496, 272)
    expected = sum((7 + j) * w + w + w + 1 for j, w in enumerate(units))
    assert n_params(SubnetMlp(7)) == expected


@pytest.mark.parametrize("activation", ["linear", "relu"])
def test_subnet_joint_depends_only_on_earlier_subnets(activation: str) -> None:
    torch.manual_seed(1)
    net = SubnetMlp(7, activation=activation)
    x = torch.randn(16, 7)
    for j in range(7):
        net.zero_grad()
        net(x)[:, j].sum().backward()
        for k, subnet in enumerate(net.subnets):
            grads = [p.grad for p in subnet.parameters()]
            total = sum(0.0 if g is None else g.abs().sum().item() for g in grads)
            if k > j:
                assert total == 0.0, (j, k)
            else:
                assert total > 0.0, (j, k)


def test_cnn_pools_only_when_input_is_long_enough() -> None:
    assert not Cnn(3).pooled  # position only: one step left after the convolutions
    assert all(Cnn(n).pooled for n in (7, 9, 12))
    assert not Cnn(7, pool_size=0).pooled


@pytest.mark.parametrize("name", sorted(NETWORKS))
def test_trains_on_smooth_target(name: str) -> None:
    torch.manual_seed(42)
    n_inputs = 7
    x = torch.randn(256, n_inputs)
    a = torch.randn(n_inputs, 7) / n_inputs**0.5
    y = 0.8 * torch.tanh(x @ a)
    net = build(name, n_inputs, **SMALL[name])
    opt = torch.optim.Adam(net.parameters(), lr=LR.get(name, 3e-3))

    def mse() -> float:
        net.eval()
        with torch.no_grad():
            return torch.mean((net(x) - y) ** 2).item()

    before = mse()
    for _ in range(200):
        net.train()
        opt.zero_grad()
        loss = torch.mean((net(x) - y) ** 2)
        loss.backward()
        opt.step()
    assert mse() <= 0.5 * before


def test_build_rejects_unknown_name() -> None:
    with pytest.raises(ConfigError, match="unknown network"):
        build("transformer", 7)


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("simple-mlp", {"units": 0}),
        ("simple-mlp", {"hidden": 3}),  # unknown keyword
        ("simple-mlp", {"activation": "gelu"}),
        ("deep-mlp", {"num_layers": (2, 2), "units": (8, 8, 8)}),
        ("subnet-mlp", {"units": (8, 8)}),  # one width per joint
        ("cnn", {"dropout": 1.0}),
        ("cnn", {"kernel_sizes": (1, 9)}),  # too wide for 7 inputs
        ("simple-rnn", {"units": 2.5}),
        ("lstm", {"lstm_units": ()}),
    ],
)
def test_build_rejects_bad_parameters(name: str, params: dict) -> None:
    with pytest.raises(ConfigError):
        build(name, 7, **params)


def test_bad_widths_and_input() -> None:
    with pytest.raises(ConfigError):
        build("simple-mlp", 0)
    with pytest.raises(ConfigError):
        build("simple-mlp", True)
    with pytest.raises(ModelError, match="expects input"):
        SimpleMlp(7)(torch.zeros(2, 9))


def test_each_network_has_a_yaml_config_that_builds_it(tmp_path):
    from typer.testing import CliRunner

    from robomodel.cli import app
    from robomodel.learners.neural.ik_networks import NETWORKS, build

    result = CliRunner().invoke(app, ["ik", "configs", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    for name in NETWORKS:
        params = yaml.safe_load((tmp_path / f"{name}.yaml").read_text())
        assert build(name, 7, **params) is not None
    assert yaml.safe_load((tmp_path / "simple-mlp.yaml").read_text())["units"] == 160
