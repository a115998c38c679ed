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


def _constant_heads(net: Forecaster, values: dict) -> None:
    """Make each head output a constant (last layer: zero weights, bias = value)."""
    with torch.no_grad():
        for name, v in values.items():
            last = net.heads[name][-1]
            last.weight.zero_()
            last.bias.copy_(torch.tensor(v, dtype=torch.float32))


def test_camera_frame_maps_ray_and_depth_through_the_camera_pose():
    from vreact.world.base import camera_axes
    from vreact.world.drone import CAMERA_OFFSET

    net = Forecaster(ForecasterConfig(image_size=32, frame="camera")).eval()
    a, b, c = 0.2, -0.1, np.log(3.0 / 2.5)  # ray (0.2, -0.1, 1), depth 3 m
    _constant_heads(net, {"position": [a, b, c], "velocity": [0.0, 0.0, 0.5]})
    drone = np.array([0.4, -0.3, 0.1])
    pitch, yaw = 0.3, -2.0
    state = torch.zeros(1, 11)
    state[0, :3] = torch.tensor(drone)
    state[0, 9], state[0, 10] = pitch, yaw
    out = net(torch.zeros(1, 9, 32, 32, dtype=torch.uint8), state)
    axes = camera_axes(pitch, yaw)  # right, up, backward
    right, up, forward = axes[:, 0], axes[:, 1], -axes[:, 2]
    want = drone + np.array(CAMERA_OFFSET) + 3.0 * (a * right + b * up + forward)
    np.testing.assert_allclose(out["position"][0].detach().numpy(), want, atol=1e-5)
    # velocity is predicted on the camera axes: 0.5 * 4 m/s along the viewing direction
    np.testing.assert_allclose(out["velocity"][0].detach().numpy(), 2.0 * forward, atol=1e-5)


def test_world_frame_regresses_directly_and_old_configs_load_as_world():
    net = Forecaster(ForecasterConfig(image_size=32, frame="world")).eval()
    _constant_heads(net, {"position": [1.0, 2.0, 3.0]})
    state = torch.zeros(1, 11)
    state[0, 9], state[0, 10] = 0.5, 1.0  # the camera pose does not enter
    out = net(torch.zeros(1, 9, 32, 32, dtype=torch.uint8), state)
    np.testing.assert_allclose(out["position"][0].detach().numpy(), [1.0, 2.0, 3.0], atol=1e-6)
    old = {"backbone": "small_cnn", "image_size": 64, "heads": ["position"]}
    assert ForecasterConfig.from_dict(old).frame == "world"
    with pytest.raises(ValueError, match="frame"):
        ForecasterConfig(frame="pixels")


def test_camera_frame_gradients_reach_the_backbone():
    net = Forecaster(ForecasterConfig(image_size=32, frame="camera"))
    out = net(torch.randint(0, 255, (4, 9, 32, 32), dtype=torch.uint8), torch.rand(4, 11))
    out["position"].sum().backward()
    g = net.backbone.convs[0].weight.grad
    assert g is not None and float(g.abs().sum()) > 0


def test_projection_round_trip_and_the_view_test():
    from vreact.forecast.model import project_to_image, unproject
    from vreact.world.base import camera_axes

    g = torch.Generator().manual_seed(0)
    cam = torch.randn(64, 3, generator=g)
    pitch = torch.rand(64, generator=g) - 0.5
    yaw = (torch.rand(64, generator=g) - 0.5) * 6
    axes = torch.tensor(
        np.stack([camera_axes(float(p), float(y)) for p, y in zip(pitch, yaw, strict=True)])
    )
    right, up, fwd = axes[:, :, 0], axes[:, :, 1], -axes[:, :, 2]
    # a point 2 m ahead, 0.3 m right and 0.2 m up: right of centre, in the upper half
    point = (cam + 2 * fwd + 0.3 * right + 0.2 * up).float()
    uv, depth, vis = project_to_image(point, cam, pitch, yaw)
    assert bool(vis.all()) and bool((uv[:, 0] > 0).all()) and bool((uv[:, 1] < 0).all())
    np.testing.assert_allclose(depth.numpy(), 2.0, atol=1e-5)
    np.testing.assert_allclose(unproject(uv, depth, cam, pitch, yaw).numpy(), point, atol=1e-5)
    # 60 degree field of view: tan(30) * 2 m = 1.155 m to the edge
    assert bool(project_to_image((cam + 2 * fwd + 1.1 * right).float(), cam, pitch, yaw)[2].all())
    assert not project_to_image((cam + 2 * fwd + 1.2 * up).float(), cam, pitch, yaw)[2].any()
    assert not project_to_image((cam - 2 * fwd).float(), cam, pitch, yaw)[2].any()


def test_local_soft_argmax_is_sub_cell_and_ignores_a_second_mode():
    from vreact.forecast.model import heatmap_target, local_soft_argmax

    uv = torch.rand(200, 2, generator=torch.Generator().manual_seed(1)) * 1.6 - 0.8
    est, peak = local_soft_argmax(torch.log(heatmap_target(uv, 16)).view(-1, 16, 16))
    assert float(((est - uv).abs() * 8).max()) < 0.15  # cells (16 cells span 2 units)
    assert bool((peak > 0.1).all())
    logits = torch.full((1, 16, 16), -10.0)
    logits[0, 2, 3], logits[0, 12, 12] = 5.0, 4.5  # a weaker mode far away
    est, _ = local_soft_argmax(logits)
    np.testing.assert_allclose(
        est[0].numpy(), [(2 * 3 + 1) / 16 - 1, (2 * 2 + 1) / 16 - 1], atol=1e-5
    )


def test_ray_frame_blends_the_detected_ray_and_the_regression():
    from vreact.forecast.model import unproject

    net = Forecaster(ForecasterConfig(image_size=32, frame="ray")).eval()
    _constant_heads(net, {"position": [1.0, 2.0, 3.0]})
    state = torch.zeros(2, 11)
    state[:, :3] = torch.tensor([0.3, -0.2, 0.1])
    state[:, 9], state[:, 10] = 0.2, -0.4
    frames = torch.randint(0, 255, (2, 9, 32, 32), dtype=torch.uint8)
    with torch.no_grad():
        net.visible[-1].weight.zero_()
        net.visible[-1].bias.fill_(30.0)  # certain the object is in view
        seen = net(frames, state)
        net.visible[-1].bias.fill_(-30.0)
        hidden = net(frames, state)
    assert seen["heatmap"].shape == (2, 8, 8)  # stride 4
    np.testing.assert_allclose(seen["position"].numpy(), seen["position_ray"].numpy(), atol=1e-5)
    np.testing.assert_allclose(hidden["position"].numpy(), [[1.0, 2.0, 3.0]] * 2, atol=1e-5)
    cam = state[:, :3] + net.camera_offset
    depth = (seen["position_ray"] - cam).norm(dim=1)  # on the ray through the keypoint
    t = float(np.tan(np.radians(30.0)))
    fwd_depth = depth / torch.sqrt(1 + (seen["keypoint"] * t).pow(2).sum(1))
    want = unproject(seen["keypoint"], fwd_depth, cam, state[:, 9], state[:, 10])
    np.testing.assert_allclose(seen["position_ray"].numpy(), want.numpy(), atol=1e-4)
    with pytest.raises(ValueError, match="ray"):
        Forecaster(ForecasterConfig(image_size=32, frame="ray", backbone="keypoint_cnn"))
