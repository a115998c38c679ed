"""The forecaster network (the paper's Fig. 2a).

frames (9 channels: 3 RGB frames) -> visual backbone -> 256
drone state (11: position, velocity, acceleration, camera pitch, yaw) -> MLP 128-256-256, tanh
joint MLP -> r_t (256); three heads 256-128-64-3 -> o_t, v_t, a_t (drone-start frame).

Backbones: ``small_cnn`` (cpu preset: 4 strided convs with coordinate channels, fast at
64 px) and ``mobilenet_v2`` (torchvision, first conv taking 9 channels: the paper preset).
Outputs are predicted in scaled units (``TARGET_SCALE``) and returned in m, m/s, m/s^2.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from vreact.forecast.nme import nme_rollout

BACKBONES = ("small_cnn", "mobilenet_v2")
STATE_SIZE = 11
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

    def __post_init__(self) -> None:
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
        return cls(backbone=d["backbone"], image_size=int(d["image_size"]), heads=tuple(d["heads"]))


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

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        coords = self.coords.expand(x.shape[0], -1, -1, -1)
        return self.fc(self.convs(torch.cat([x, coords], dim=1)))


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

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.features(x))


def _mlp(sizes: list[int], last_act: nn.Module | None = None) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    if last_act is not None:
        layers.append(last_act)
    return nn.Sequential(*layers)


class Forecaster(nn.Module):
    def __init__(self, cfg: ForecasterConfig):
        super().__init__()
        self.cfg = cfg
        self.backbone = (
            SmallCNN(cfg.image_size) if cfg.backbone == "small_cnn" else MobileNetBackbone()
        )
        self.state_mlp = _mlp([STATE_SIZE, 128, 256, 256], nn.Tanh())
        self.joint = _mlp([2 * FEATURE_SIZE, FEATURE_SIZE], nn.ReLU())
        self.heads = nn.ModuleDict({h: _mlp([FEATURE_SIZE, 128, 64, 3]) for h in cfg.heads})
        self.register_buffer("state_scale", STATE_SCALE.clone(), persistent=False)

    def forward(self, frames: torch.Tensor, state: torch.Tensor) -> dict[str, torch.Tensor]:
        """``frames``: (B, 9, S, S) uint8 or float in [0, 1]; ``state``: (B, 11).
        Returns a dict with ``features`` (r_t, (B, 256)) and one (B, 3) entry per head in
        physical units."""
        x = frames.float() / 255.0 if frames.dtype == torch.uint8 else frames
        x = x - 0.5
        r = self.joint(
            torch.cat([self.backbone(x), self.state_mlp(state / self.state_scale)], dim=1)
        )
        out = {"features": r}
        for name, head in self.heads.items():
            out[name] = head(r) * TARGET_SCALE[name]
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
