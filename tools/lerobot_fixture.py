"""Write the LeRobot writer fixture of tests/export (tests/export/data/lerobot_writer/): a
small dataset written by LeRobot's own writer (LeRobotDataset.create / add_frame /
save_episode / finalize) with the features of a `vreact export --format lerobot` dataset,
so that a CI test can compare our export's layout, columns and types with the writer's
without lerobot installed (it cannot share this project's torch).

Run in a separate venv that has LeRobot's stand-alone dataset package:

    python3 -m venv LR && LR/bin/pip install lerobot-dataset==0.4.4 torch==2.6.0 \\
        torchvision==0.21.0
    vreact generate --split val --episodes 3 --policy random --image-size 32 --out DATA
    vreact export --format lerobot DATA EXPORT
    LR/bin/python tools/lerobot_fixture.py EXPORT tests/export/data/lerobot_writer

Content: 3 episodes of 5, 7 and 6 frames of seeded random values (the layout is what
matters), H.264 video (our export's codec; lerobot's default is AV1).
"""

from __future__ import annotations

import json
import shutil
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np

try:
    from ledataset.datasets.lerobot_dataset import LeRobotDataset

    PACKAGE = "lerobot-dataset"
except ImportError:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    PACKAGE = "lerobot"

DEFAULT = ("timestamp", "frame_index", "episode_index", "index", "task_index")
LENGTHS = (5, 7, 6)


def main(export: str, out: str) -> None:
    info = json.loads((Path(export) / "meta/info.json").read_text())
    feats = {k: v for k, v in info["features"].items() if k not in DEFAULT}
    for v in feats.values():
        if v["dtype"] == "video":
            v.pop("info", None)  # the writer fills it from the encoded video
        v["shape"] = tuple(v["shape"])  # the writer compares shapes as tuples
    root = Path(out)
    if root.exists():
        shutil.rmtree(root)
    ds = LeRobotDataset.create(
        "vreact/fixture",
        fps=info["fps"],
        features=feats,
        root=root,
        robot_type="vreact_drone",
        vcodec="h264",
    )
    rng = np.random.default_rng(0)
    for e, n in enumerate(LENGTHS):
        for t in range(n):
            frame = {"task": f"catch the thrown object {e % 2}"}
            for k, v in feats.items():
                shape = tuple(v["shape"])
                if v["dtype"] == "video":
                    frame[k] = rng.integers(0, 256, shape, dtype=np.uint8)
                elif v["dtype"] == "bool":
                    frame[k] = np.array([t == n - 1])
                else:
                    frame[k] = rng.standard_normal(shape).astype(v["dtype"])
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    (root / "WRITER.json").write_text(
        json.dumps(
            {
                "package": PACKAGE,
                "version": version(PACKAGE),
                "av": version("av"),
                "command": "python tools/lerobot_fixture.py EXPORT OUT",
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {root} with {PACKAGE} {version(PACKAGE)}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
