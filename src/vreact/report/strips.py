"""Frame strips of a caught and a missed throw for the report: an evaluated episode is
replayed exactly (its recorded throw, env seed and agent seed) with the third-person view
(object path yellow, drone path blue, forecast red) beside the ego frame, and a few frames
evenly spaced over the episode are put side by side in one PNG."""

from __future__ import annotations

import json
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from vreact.agents.options import RUN_OPTIONS

STRIP_FRAMES = 5
RENDER_SIZE = (192, 144)  # px, third-person view (the ego frame is scaled to its height)


def pick_episode(cell_dir: Path, caught: bool) -> dict | None:
    """The first episode (repeat 0, lowest index) of an evaluation cell with this outcome."""
    rows = []
    with (cell_dir / "episodes.jsonl").open() as f:
        for line in f:
            if line.strip():
                rows.append(json.loads(line))
    rows = [r for r in rows if r.get("repeat", 0) == 0 and bool(r["caught"]) == caught]
    return min(rows, key=lambda r: r["episode"]) if rows else None


MODEL_KEYS = RUN_OPTIONS  # the options that name a model's run directory


def relocate(path: str, cell_dir: Path | None = None) -> str:
    """A model run a cell's config.json names, found here: ``checkpoints/NAME`` in this
    checkout's shipped checkpoints, a relative path under ``cell_dir`` (records that
    travel, :mod:`vreact.jobs.paths`); an old absolute one as it is, else by its last
    ``checkpoints`` folder or its ``models/...`` under the experiment dir."""
    from vreact.jobs.paths import load_path

    p = Path(path)
    base = cell_dir if not p.is_absolute() or cell_dir is None else cell_dir.parent
    return str(load_path(path, base))


def recorded_agent_config(cfg: dict, cell_dir: Path | None = None):
    """The agent config an evaluation cell ran with (its ``config.json``, read by the
    registry: :func:`vreact.agents.registry.from_record`), its model paths relocated
    (:func:`relocate`). Options added since keep the behaviour of the code that ran it: a
    cell from before ``policy_samples`` existed had ours-full draw all N sequences from its
    policy (0); the other agents never read it (and refuse it)."""
    from vreact.agents import registry

    ac = dict(cfg["agent_config"])
    if cfg.get("agent") == "ours-full":
        ac.setdefault("policy_samples", 0)
    for key in MODEL_KEYS:
        if ac.get(key):
            ac[key] = relocate(ac[key], cell_dir)
    return registry.from_record(cfg["agent"], ac)


def replay_strip(cell_dir: str | Path, caught: bool, path: str | Path) -> dict | None:
    """Replay the first caught (or missed) episode of ``cell_dir`` and write its strip to
    ``path``; None when the cell has no such episode. Raises if the replay's outcome differs
    from the recorded one (the models changed since the cell ran)."""
    from vreact.agents import make_agent
    from vreact.config import EnvConfig
    from vreact.configs import from_dict
    from vreact.env import DroneCatchEnv
    from vreact.jobs import one_torch_thread
    from vreact.report.replay import run_episode
    from vreact.task.throws import Throw

    cell_dir, path = Path(cell_dir), Path(path)
    rec = pick_episode(cell_dir, caught)
    if rec is None:
        return None
    cfg = json.loads((cell_dir / "config.json").read_text())
    env = dict(cfg["env_config"])
    if isinstance(env.get("categories"), list):
        env["categories"] = tuple(env["categories"])
    env_cfg = from_dict(EnvConfig, env, f"{cell_dir}/config.json [env]")
    agent = make_agent(cfg["agent"], recorded_agent_config(cfg, cell_dir), env_cfg)
    env = DroneCatchEnv(config=env_cfg, render_mode="rgb_array", render_size=RENDER_SIZE)
    frames: list[np.ndarray] = []
    try:
        with one_torch_thread():  # as evaluate's episodes ran (threads change the sums)
            again = run_episode(
                env,
                agent,
                Throw.from_dict(rec["throw"]),
                int(rec["env_seed"]),
                None,
                agent_seed=int(rec["agent_seed"]),
                keep_frames=frames,
            )
    finally:
        agent.close()
        env.close()
    if bool(again["caught"]) != caught:
        raise RuntimeError(
            f"{cell_dir}: replaying episode {rec['episode']} gave caught={again['caught']}, "
            f"but the cell recorded caught={caught}; the models or code changed since it ran"
        )
    idx = np.linspace(0, len(frames) - 1, min(STRIP_FRAMES, len(frames))).round().astype(int)
    gap = np.full((frames[0].shape[0], 4, 3), 255, dtype=np.uint8)
    parts = []
    for i in idx:
        parts += [frames[i], gap]
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, np.concatenate(parts[:-1], axis=1))
    return {
        "path": str(path),
        "episode": rec["episode"],
        "category": rec["category"],
        "difficulty": rec["difficulty"],
        "steps": int(again["steps"]),
        "termination_reason": again["termination_reason"],
        "agent": cfg["agent"],
    }
