"""The forecaster network (the paper's Fig. 2a).

frames (9 channels: 3 RGB frames) -> visual backbone -> 256
drone state (11: position, velocity, acceleration, camera pitch, yaw) -> MLP 128-256-256, tanh
joint MLP -> r_t (256); three heads 256-128-64-3 -> o_t, v_t, a_t (drone-start frame).

Output frame (``ForecasterConfig.frame``):

- ``world`` (default): the heads regress drone-start-frame coordinates directly (the
  paper's form).
  The network must then learn the whole camera geometry (bearing of a pixel, rotated by the
  camera's pitch and yaw, plus the drone's position) from the state input.
- ``camera``: the heads predict camera-relative quantities and the known camera
  pose (dead-reckoned drone position + mount offset, pitch and yaw: all in the state input)
  maps them to the drone-start frame in closed form, differentiably. Position is a viewing
  ray and a depth: ``p = cam + d * (a * right + b * up + forward)`` with ``(a, b)`` the
  image-plane coordinates (what a convolution with coordinate channels reads off a pixel)
  and ``d = 2.5 m * exp(c)``; velocity is predicted on the camera axes and rotated;
  acceleration stays in the drone-start frame (gravity is fixed there, not in the camera).

- ``ray``: the object is *detected*: a heatmap head on the backbone's stride-4 (small
  CNN) or stride-8 (MobileNetV2) feature map gives a distribution over image cells of
  where the object is in the latest frame, trained with cross-entropy against the cell the
  true object projects to (soft Gaussian targets; the recordings hold the simulator's
  drone position and camera angles of every frame). The local soft-argmax around its peak
  is an image point ``(u, v)``; the viewing ray through it, placed on the agent's camera
  pose, and a regressed forward depth give ``position_ray``. A world-frame head regresses
  ``position_reg`` from all inputs (for frames where the object is out of view or hidden),
  and a visibility logit blends the two: ``position = w * ray + (1 - w) * reg``. Why:
  a fully connected head over a coarse map regresses image positions towards the centre
  (predicted / true image offset 0.85 on validation), so in closed loop the active camera
  lags behind the object and loses it; with the true bearing and the regressed depth the
  agent catches 6x as often (docs/results.md). The keypoint and peak probability join
  r_t. Velocity and acceleration stay world-frame regressions.

State inputs (``ForecasterConfig.state_inputs``):

- ``full``: all 11 entries, as the paper.
- ``pose`` (default): only the camera pose (drone position, camera pitch and yaw); the
  drone's velocity and acceleration are masked out. Recordings are flown by behaviour
  policies that know the throw (the oracle steers towards the object's future), so the
  drone's velocity predicts the object's position in the data; a network that learns this
  shortcut follows its own drone in closed loop (shuffling the velocity input between
  validation windows moved the full model's predictions by 0.35 m). The pose is what the
  geometry needs; the frames carry the rest.

Backbones: ``small_cnn`` (cpu preset: 4 strided convs with coordinate channels, fast at
64 px) and ``mobilenet_v2`` (torchvision, first conv taking 9 channels: the paper preset).
Outputs are predicted in scaled units (``TARGET_SCALE``) and returned in m, m/s, m/s^2.
"""

from __future__ import annotations

import contextvars
import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

from vreact.forecast.nme import nme_rollout
from vreact.world.drone import CAMERA_FOVY, CAMERA_OFFSET

BACKBONES = ("small_cnn", "keypoint_cnn", "mobilenet_v2")
FRAMES = ("camera", "world", "ray")
STATE_INPUTS = ("pose", "full")
# which of the 11 state entries the network sees (position, velocity, acceleration, pitch, yaw)
STATE_MASKS = {"full": [1.0] * 11, "pose": [1.0] * 3 + [0.0] * 6 + [1.0] * 2}
DEPTH_SCALE = 2.5  # m, depth of a zero depth-head output (camera frame)
DEPTH_LOG_RANGE = (-3.0, 1.5)  # depth between 0.12 and 11 m
STATE_SIZE = 11
HEATMAP_SIGMA = 0.75  # cells, std of the soft heatmap target around the true image point
VISIBLE_MIN_DEPTH = 0.05  # m: a point closer than this in front of the camera is not in view
TAN_HALF_FOV = math.tan(math.radians(CAMERA_FOVY) / 2)  # square frames: the same both ways
FEATURE_SIZE = 256
# typical magnitudes of position (m), velocity (m/s), acceleration (m/s^2): the heads
# predict values divided by these, so the three losses start on a similar scale
TARGET_SCALE = {"position": 1.0, "velocity": 4.0, "acceleration": 10.0}
STATE_SCALE = torch.tensor([1.0] * 3 + [4.0] * 3 + [25.0] * 3 + [1.5, 3.0])


@dataclass(frozen=True)
class ForecasterConfig:
    backbone: str = "small_cnn"
    image_size: int = 64
    heads: tuple[str, ...] = ("position", "velocity", "acceleration")  # cpp: ("position",)
    frame: str = "world"  # world | camera: see the module docstring
    state_inputs: str = "pose"  # pose | full: see the module docstring

    def __post_init__(self) -> None:
        if self.state_inputs not in STATE_INPUTS:
            raise ValueError(
                f"unknown state_inputs {self.state_inputs!r}; allowed: {', '.join(STATE_INPUTS)}"
            )
        if self.frame not in FRAMES:
            raise ValueError(f"unknown output frame {self.frame!r}; allowed: {', '.join(FRAMES)}")
        if self.backbone not in BACKBONES:
            raise ValueError(f"unknown backbone {self.backbone!r}; allowed: {', '.join(BACKBONES)}")
        bad = set(self.heads) - set(TARGET_SCALE)
        if bad or not self.heads:
            raise ValueError(
                f"heads must be a non-empty subset of {tuple(TARGET_SCALE)}, got {self.heads}"
            )

    def to_dict(self) -> dict:
        return {**asdict(self), "heads": list(self.heads)}

    @classmethod
    def from_dict(cls, d: dict) -> ForecasterConfig:
        return cls(
            backbone=d["backbone"],
            image_size=int(d["image_size"]),
            heads=tuple(d["heads"]),
            frame=d.get("frame", "world"),  # checkpoints before the camera frame: world
            state_inputs=d.get("state_inputs", "full"),  # and before the pose-only state
        )


class SmallCNN(nn.Module):
    """Four stride-2 convolutions over the frames plus two coordinate channels, then a
    linear layer over the flattened map (keeps where the object is, unlike global pooling)."""

    def __init__(self, image_size: int, out: int = FEATURE_SIZE):
        super().__init__()
        chans = [9 + 2, 32, 64, 96, 128]
        layers = []
        for cin, cout in zip(chans[:-1], chans[1:], strict=True):
            layers += [
                nn.Conv2d(cin, cout, 3, stride=2, padding=1),
                nn.BatchNorm2d(cout),
                nn.ReLU(inplace=True),
            ]
        self.convs = nn.Sequential(*layers)
        side = image_size
        for _ in range(4):
            side = (side + 1) // 2
        self.fc = nn.Sequential(
            nn.Flatten(), nn.Linear(128 * side * side, out), nn.ReLU(inplace=True)
        )
        ys, xs = torch.meshgrid(
            torch.linspace(-1, 1, image_size), torch.linspace(-1, 1, image_size), indexing="ij"
        )
        self.register_buffer("coords", torch.stack([xs, ys])[None], persistent=False)

    map_channels = 64  # channels of the stride-4 map (:meth:`forward_maps`)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_maps(x)[0]

    def forward_maps(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(global features (B, 256), the stride-4 feature map (B, 64, S/4, S/4))."""
        coords = self.coords.expand(x.shape[0], -1, -1, -1)
        h = self.convs[:6](torch.cat([x, coords], dim=1))
        return self.fc(self.convs[6:](h)), h


class KeypointCNN(nn.Module):
    """The small CNN plus a spatial soft-argmax branch (Levine et al. 2016): at 1/4 of the
    image size, K learned feature maps are turned into probability maps whose expected
    image coordinates (x, y in [-1, 1]) join the global features. A fully connected layer
    over a coarse map locates the object only to several pixels (median bearing error
    3-9 degrees on validation frames); soft-argmax coordinates are sub-pixel by design."""

    def __init__(self, image_size: int, out: int = FEATURE_SIZE, keypoints: int = 32):
        super().__init__()

        def block(cin: int, cout: int, stride: int) -> list[nn.Module]:
            return [
                nn.Conv2d(cin, cout, 3, stride=stride, padding=1),
                nn.BatchNorm2d(cout),
                nn.ReLU(inplace=True),
            ]

        self.early = nn.Sequential(*block(9 + 2, 32, 2), *block(32, 64, 2), *block(64, 64, 1))
        self.keypoints = nn.Conv2d(64, keypoints, 1)
        self.late = nn.Sequential(*block(64, 96, 2), *block(96, 128, 2))
        side = image_size
        for _ in range(4):
            side = (side + 1) // 2
        self.fc = nn.Sequential(nn.Flatten(), nn.Linear(128 * side * side, out), nn.ReLU())
        self.merge = nn.Sequential(nn.Linear(out + 2 * keypoints, out), nn.ReLU(inplace=True))
        ys, xs = torch.meshgrid(
            torch.linspace(-1, 1, image_size), torch.linspace(-1, 1, image_size), indexing="ij"
        )
        self.register_buffer("coords", torch.stack([xs, ys])[None], persistent=False)
        q = (image_size + 1) // 2
        q = (q + 1) // 2
        qy, qx = torch.meshgrid(torch.linspace(-1, 1, q), torch.linspace(-1, 1, q), indexing="ij")
        self.register_buffer("grid", torch.stack([qx.flatten(), qy.flatten()], 1), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        coords = self.coords.expand(x.shape[0], -1, -1, -1)
        h = self.early(torch.cat([x, coords], dim=1))
        attn = torch.softmax(self.keypoints(h).flatten(2), dim=-1)  # (B, K, q*q)
        points = (attn @ self.grid).flatten(1)  # (B, 2K): expected (x, y) of each map
        return self.merge(torch.cat([self.fc(self.late(h)), points], dim=1))


class MobileNetBackbone(nn.Module):
    def __init__(self, out: int = FEATURE_SIZE):
        super().__init__()
        from torchvision.models import mobilenet_v2

        net = mobilenet_v2(weights=None)
        first = net.features[0][0]
        net.features[0][0] = nn.Conv2d(
            9, first.out_channels, first.kernel_size, first.stride, first.padding, bias=False
        )
        self.features = net.features
        self.fc = nn.Sequential(
            nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(1280, out), nn.ReLU(inplace=True)
        )

    map_channels = 32  # channels of the stride-8 map (:meth:`forward_maps`)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.features(x))

    def forward_maps(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.features[:7](x)
        return self.fc(self.features[7:](h)), h


def _mlp(sizes: list[int], last_act: nn.Module | None = None) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    if last_act is not None:
        layers.append(last_act)
    return nn.Sequential(*layers)


# How the forward runs a transcendental function (exp, sigmoid, cos, sin) of a per-row
# tensor: None, torch's own call; set (a function (fn, x) -> fn(x)) while a batch-invariant
# view runs (vreact.forecast.batch_invariant: each row padded so that torch's vectorized
# path takes every element, whatever the batch size)
ROWWISE: contextvars.ContextVar = contextvars.ContextVar("rowwise", default=None)


def rowwise(fn, x: torch.Tensor) -> torch.Tensor:
    """``fn(x)`` (an element-wise function of a (B, ...) tensor), as :data:`ROWWISE` says."""
    how = ROWWISE.get()
    return fn(x) if how is None else how(fn, x)


def camera_axes_torch(pitch: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """(B, 3, 3) matrices whose columns are the camera's right, up and forward axes in the
    drone-start frame (``world.base.camera_axes`` with forward instead of backward)."""
    cp, sp = rowwise(torch.cos, pitch), rowwise(torch.sin, pitch)
    cy, sy = rowwise(torch.cos, yaw), rowwise(torch.sin, yaw)
    forward = torch.stack([cp * cy, cp * sy, sp], dim=1)
    right = torch.stack([sy, -cy, torch.zeros_like(sy)], dim=1)
    up = torch.linalg.cross(right, forward, dim=1)
    return torch.stack([right, up, forward], dim=2)


def project_to_image(
    point: torch.Tensor, camera: torch.Tensor, pitch: torch.Tensor, yaw: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Image coordinates of ``point`` (B, 3) seen from a camera at ``camera`` (B, 3) with
    the given angles: ``uv`` (B, 2) in [-1, 1] inside the frame (u right, v down, as image
    columns and rows), the forward depth (B,) in m, and whether it is in view (B,) bool."""
    rel = torch.einsum("bij,bi->bj", camera_axes_torch(pitch, yaw), point - camera)
    depth = rel[:, 2]
    safe = torch.where(depth.abs() < 1e-6, torch.full_like(depth, 1e-6), depth)
    t = TAN_HALF_FOV
    uv = torch.stack([rel[:, 0] / (safe * t), -rel[:, 1] / (safe * t)], dim=1)
    visible = (depth > VISIBLE_MIN_DEPTH) & (uv.abs() <= 1).all(dim=1)
    return uv, depth, visible


def unproject(
    uv: torch.Tensor,
    depth: torch.Tensor,
    camera: torch.Tensor,
    pitch: torch.Tensor,
    yaw: torch.Tensor,
) -> torch.Tensor:
    """The inverse of :func:`project_to_image`: the point at forward depth ``depth`` (B,)
    on the viewing ray through image point ``uv`` (B, 2)."""
    t = TAN_HALF_FOV
    ray = torch.stack([uv[:, 0] * t, -uv[:, 1] * t, torch.ones_like(depth)], dim=1)
    return camera + depth[:, None] * torch.einsum("bij,bj->bi", camera_axes_torch(pitch, yaw), ray)


def cell_centres(grid: int) -> torch.Tensor:
    """(grid * grid, 2) image coordinates (u, v) of the heatmap cells, row-major."""
    c = (2 * torch.arange(grid, dtype=torch.float32) + 1) / grid - 1
    v, u = torch.meshgrid(c, c, indexing="ij")
    return torch.stack([u.flatten(), v.flatten()], dim=1)


def heatmap_target(uv: torch.Tensor, grid: int, sigma: float = HEATMAP_SIGMA) -> torch.Tensor:
    """Soft target (B, grid * grid): a Gaussian of ``sigma`` cells around each image point."""
    d2 = ((cell_centres(grid).to(uv)[None] - uv[:, None]) * (grid / 2)).pow(2).sum(-1)
    return torch.softmax(-d2 / (2 * sigma**2), dim=1)


def local_soft_argmax(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Image point (B, 2) of a heatmap (B, G, G): the probability-weighted mean of the cell
    centres in the 3x3 neighbourhood of the peak (sub-cell, and not pulled to the middle by
    a second mode elsewhere), and the peak's probability (B,)."""
    b, g, _ = logits.shape
    prob = torch.softmax(logits.flatten(1), dim=1).view(b, g, g)
    peak_prob, peak = prob.flatten(1).max(dim=1)
    r, c = peak // g, peak % g
    offs = torch.tensor([-1, 0, 1], device=logits.device)
    rr = (r[:, None, None] + offs[None, :, None]).expand(b, 3, 3)
    cc = (c[:, None, None] + offs[None, None, :]).expand(b, 3, 3)
    inside = (rr >= 0) & (rr < g) & (cc >= 0) & (cc < g)
    rows = torch.arange(b, device=logits.device)[:, None, None]
    w = prob[rows, rr.clamp(0, g - 1), cc.clamp(0, g - 1)] * inside
    w = w / w.sum(dim=(1, 2), keepdim=True).clamp_min(1e-12)
    u = ((2 * cc.float() + 1) / g - 1) * w
    v = ((2 * rr.float() + 1) / g - 1) * w
    uv = torch.stack([u.sum(dim=(1, 2)), v.sum(dim=(1, 2))], dim=1)
    return uv, peak_prob


class Forecaster(nn.Module):
    def __init__(self, cfg: ForecasterConfig):
        super().__init__()
        self.cfg = cfg
        if cfg.backbone == "small_cnn":
            self.backbone = SmallCNN(cfg.image_size)
        elif cfg.backbone == "keypoint_cnn":
            self.backbone = KeypointCNN(cfg.image_size)
        else:
            self.backbone = MobileNetBackbone()
        self.state_mlp = _mlp([STATE_SIZE, 128, 256, 256], nn.Tanh())
        extra = 0
        if cfg.frame == "ray":
            if not hasattr(self.backbone, "forward_maps"):
                raise ValueError(
                    f"frame 'ray' needs a backbone with a feature map for the heatmap "
                    f"(small_cnn or mobilenet_v2), not {cfg.backbone!r}"
                )
            ch = self.backbone.map_channels
            self.heatmap = nn.Sequential(
                nn.Conv2d(ch, 64, 3, padding=1),
                nn.BatchNorm2d(64),
                nn.ReLU(inplace=True),
                nn.Conv2d(64, 64, 3, padding=1),
                nn.BatchNorm2d(64),
                nn.ReLU(inplace=True),
                nn.Conv2d(64, 1, 1),
            )
            self.depth = _mlp([FEATURE_SIZE, 128, 64, 1])
            self.visible = _mlp([FEATURE_SIZE, 64, 1])
            extra = 3  # keypoint (u, v) and peak probability join r_t
        self.joint = _mlp([2 * FEATURE_SIZE + extra, FEATURE_SIZE], nn.ReLU())
        self.heads = nn.ModuleDict({h: _mlp([FEATURE_SIZE, 128, 64, 3]) for h in cfg.heads})
        self.register_buffer("state_scale", STATE_SCALE.clone(), persistent=False)
        self.register_buffer(
            "state_mask", torch.tensor(STATE_MASKS[cfg.state_inputs]), persistent=False
        )
        self.register_buffer(
            "camera_offset", torch.tensor(CAMERA_OFFSET, dtype=torch.float32), persistent=False
        )

    def forward(self, frames: torch.Tensor, state: torch.Tensor) -> dict[str, torch.Tensor]:
        """``frames``: (B, 9, S, S) uint8 or float in [0, 1]; ``state``: (B, 11).
        Returns a dict with ``features`` (r_t, (B, 256)) and one (B, 3) entry per head in
        physical units."""
        x = frames.float() / 255.0 if frames.dtype == torch.uint8 else frames
        x = x - 0.5
        s = self.state_mlp(state * self.state_mask / self.state_scale)
        if self.cfg.frame == "ray":
            return self._forward_ray(x, s, state)
        r = self.joint(torch.cat([self.backbone(x), s], dim=1))
        out = {"features": r}
        if self.cfg.frame == "world":
            for name, head in self.heads.items():
                out[name] = head(r) * TARGET_SCALE[name]
            return out
        axes = camera_axes_torch(state[:, 9], state[:, 10])  # (B, 3, 3): right, up, forward
        for name, head in self.heads.items():
            h = head(r)
            if name == "position":
                depth = DEPTH_SCALE * rowwise(torch.exp, h[:, 2:3].clamp(*DEPTH_LOG_RANGE))
                ray = torch.cat([h[:, :2], torch.ones_like(h[:, 2:3])], dim=1)
                cam = state[:, :3] + self.camera_offset
                out[name] = cam + depth * torch.einsum("bij,bj->bi", axes, ray)
            elif name == "velocity":
                out[name] = torch.einsum("bij,bj->bi", axes, h * TARGET_SCALE[name])
            else:
                out[name] = h * TARGET_SCALE[name]
        return out

    def _forward_ray(
        self, x: torch.Tensor, s: torch.Tensor, state: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        feats, fmap = self.backbone.forward_maps(x)
        logits = self.heatmap(fmap)[:, 0]  # (B, G, G)
        uv, peak = local_soft_argmax(logits.detach())
        r = self.joint(torch.cat([feats, s, uv, peak[:, None]], dim=1))
        out = {"features": r, "heatmap": logits, "keypoint": uv}
        depth = DEPTH_SCALE * rowwise(torch.exp, self.depth(r)[:, 0].clamp(*DEPTH_LOG_RANGE))
        cam = state[:, :3] + self.camera_offset
        ray = unproject(uv, depth, cam, state[:, 9], state[:, 10])
        vis = self.visible(r)[:, 0]
        out["visible_logit"] = vis
        for name, head in self.heads.items():
            out[name] = head(r) * TARGET_SCALE[name]
        if "position" in out:
            w = rowwise(torch.sigmoid, vis)[:, None]
            out["position_ray"], out["position_reg"] = ray, out["position"]
            out["position"] = w * ray + (1 - w) * out["position"]
        return out

    def forecast(
        self, frames: torch.Tensor, state: torch.Tensor, horizon: int
    ) -> dict[str, torch.Tensor]:
        """Forward plus the NME rollout of H future positions (``future``, (B, H, 3)).
        Heads that are absent (e.g. the current-position predictor) count as zero."""
        out = self.forward(frames, state)
        zeros = torch.zeros_like(out["position"])
        out["future"] = nme_rollout(
            out["position"], out.get("velocity", zeros), out.get("acceleration", zeros), horizon
        )
        return out
