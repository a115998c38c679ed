"""Forecaster network, NME rollout and checkpoints."""

import numpy as np
import pytest
import torch

from vreact.forecast.checkpoint import load_forecaster, save_forecaster
from vreact.forecast.model import Forecaster, ForecasterConfig
from vreact.forecast.nme import nme_rollout


def test_nme_matches_the_recursion_and_is_differentiable():
    dt = 0.02
    o = torch.tensor([[0.5, -0.2, 1.0]], requires_grad=True)
    v = torch.tensor([[-3.0, 0.5, 2.0]], requires_grad=True)
    a = torch.tensor([[0.0, 0.0, -9.81]], requires_grad=True)
    out = nme_rollout(o, v, a, horizon=5, dt=dt)
    assert out.shape == (1, 5, 3)
    po, pv = o.detach().clone(), v.detach().clone()
    for k in range(5):
        po, pv = po + pv * dt, pv + a.detach() * dt
        torch.testing.assert_close(out[0, k], po[0])
    out.sum().backward()
    assert o.grad is not None and v.grad is not None and a.grad is not None
    assert float(a.grad.abs().sum()) > 0


@pytest.mark.parametrize("backbone,size", [("small_cnn", 32), ("mobilenet_v2", 32)])
def test_forward_shapes_and_units(backbone, size):
    net = Forecaster(ForecasterConfig(backbone=backbone, image_size=size)).eval()
    frames = torch.randint(0, 255, (2, 9, size, size), dtype=torch.uint8)
    out = net.forecast(frames, torch.zeros(2, 11), horizon=3)
    assert out["features"].shape == (2, 256)
    for h in ("position", "velocity", "acceleration"):
        assert out[h].shape == (2, 3)
    assert out["future"].shape == (2, 3, 3)
    # the rollout of the heads, nothing else
    ref = nme_rollout(out["position"], out["velocity"], out["acceleration"], 3)
    torch.testing.assert_close(out["future"], ref)


def test_cpp_forecaster_holds_the_position():
    net = Forecaster(ForecasterConfig(image_size=16, heads=("position",))).eval()
    out = net.forecast(torch.zeros(1, 9, 16, 16, dtype=torch.uint8), torch.zeros(1, 11), horizon=4)
    assert set(out) == {"features", "position", "future"}
    for k in range(4):
        torch.testing.assert_close(out["future"][0, k], out["position"][0])


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="backbone"):
        ForecasterConfig(backbone="resnet9000")
    with pytest.raises(ValueError, match="heads"):
        ForecasterConfig(heads=("spin",))


def test_checkpoint_round_trip_and_corruption(tmp_path):
    net = Forecaster(ForecasterConfig(image_size=16)).eval()
    save_forecaster(net, tmp_path)
    back = load_forecaster(tmp_path)
    x, s = torch.randint(0, 255, (1, 9, 16, 16), dtype=torch.uint8), torch.randn(1, 11)
    with torch.no_grad():
        torch.testing.assert_close(net(x, s)["position"], back(x, s)["position"])
    (tmp_path / "forecaster.safetensors").write_bytes(b"\x00" * 64)
    with pytest.raises(ValueError, match="corrupt"):
        load_forecaster(tmp_path)
    with pytest.raises(FileNotFoundError, match="vreact train forecaster"):
        load_forecaster(tmp_path / "missing")
    np.testing.assert_equal((tmp_path / "forecaster.json").exists(), True)
