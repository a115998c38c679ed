"""``vreact scenes``: the 30 rooms, one line each (size, split, furniture), or previews."""

from __future__ import annotations

import numpy as np

from vreact.log import note
from vreact.task.configs import ScenesConfig
from vreact.task.splits import split_of_scene
from vreact.task.throws import sample_throw
from vreact.world.room import N_SCENES, generate_room


def main(cfg: dict | ScenesConfig) -> None:
    """``vreact scenes``: one line per room; with ``render`` a PNG preview of each
    (``cfg``: a :class:`~vreact.task.configs.ScenesConfig` or a dict of its fields)."""
    from vreact.configs import as_dict, from_dict

    cfg = as_dict(from_dict(ScenesConfig, cfg, "scenes"))
    if cfg.get("render"):
        from vreact.checks import out_dir

        out_dir(cfg["render"], "--render")
    for i in range(N_SCENES):
        lay = generate_room(i)
        kinds = ", ".join(sorted({f.kind for f in lay.furniture}))
        print(
            f"scene {i:2d} [{split_of_scene(i):5}] {lay.width:.1f} x {lay.depth:.1f} x "
            f"{lay.height:.2f} m, floor {lay.floor_kind}, {len(lay.furniture)} pieces: {kinds}"
        )
    if cfg.get("render"):
        from pathlib import Path

        import imageio.v2 as imageio

        from vreact.world.mujoco_world import MujocoWorld

        out = Path(cfg["render"])
        out.mkdir(parents=True, exist_ok=True)
        world = MujocoWorld()
        rng = np.random.default_rng(0)
        for i in range(N_SCENES):
            world.reset(sample_throw(rng, split_of_scene(i), scene=i))
            imageio.imwrite(out / f"scene_{i:02d}.png", world.render_third_person(480, 360))
        world.close()
        note(f"wrote {N_SCENES} previews to {out}")
