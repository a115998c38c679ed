"""Side-by-side episode videos: third-person view and the (upscaled) ego view."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np

# one frame per control step (world.scene.CONTROL_TIMESTEP, 0.02 s): real time at 50 fps
VIDEO_FPS = 50


def side_by_side(third: np.ndarray, ego: np.ndarray) -> np.ndarray:
    """Concatenate a third-person frame (H, W, 3) and an ego frame (h, h, 3) scaled by an
    integer factor to at most H, padded to height H."""
    h = third.shape[0]
    k = max(1, h // ego.shape[0])
    big = ego.repeat(k, axis=0).repeat(k, axis=1)
    pad = np.zeros((h, big.shape[1], 3), dtype=np.uint8)
    pad[: big.shape[0]] = big[:h]
    return np.concatenate([third, pad], axis=1)


def write_video(path: str | Path, frames: list[np.ndarray], fps: int = VIDEO_FPS) -> Path:
    """MP4 (H.264 via imageio-ffmpeg) of one frame per control step, at real time by default;
    dimensions are padded to even numbers."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for f in frames:
        h, w = f.shape[:2]
        out.append(np.pad(f, ((0, h % 2), (0, w % 2), (0, 0))))
    imageio.mimwrite(path, out, fps=fps, macro_block_size=1)
    return path
