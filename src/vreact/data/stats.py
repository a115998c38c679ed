"""``vreact stats DIR``: per-category statistics of a recorded dataset (the paper's
dataset-statistics figures), printed and plotted.

Per category: episodes, mass, bounciness (the restitution target), drag and angular drag
(the physics table, :mod:`vreact.world.objects`), the mean object speed and the mean norm
of its acceleration along the trajectory (finite differences, the targets; averaged over
each episode's observations, then over episodes), the collision histogram (0, 1, 2, 3, 4+
collisions per episode), and the easy / medium / difficult shares; overall: the same shares
and the termination-reason shares.

Writes ``stats.json``, ``stats.png`` (one panel per quantity, categories along x) and
``collisions.png`` (per-category collision histograms) to ``--out`` (default ``DIR/stats``).
Checks every array's CRC-32 first (a shard with damaged frames or states is an error
naming the shard and episode); the statistics themselves read only the state arrays.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vreact.data import shards
from vreact.data.configs import StatsConfig
from vreact.data.shards import CorruptShardError
from vreact.log import note
from vreact.task.rules import DIFFICULTIES
from vreact.world.objects import CATEGORIES, CATEGORY_NAMES

COLLISION_BINS = ("0", "1", "2", "3", "4+")
OUTCOMES = ("caught", "floor", "rest", "timeout")


def episode_rows(root: str | Path) -> list[dict]:
    """One dict per complete episode: its index record plus mean speed / acceleration."""
    rows = []
    paths = shards.shard_paths(root)
    if not paths:
        raise FileNotFoundError(f"no shards ({shards.SHARD_PATTERN}) in {root}")
    for path in paths:
        scan = shards.scan_shard(path, deep=True)  # every array's CRC-32
        if scan.problems:
            raise CorruptShardError(
                f"{root}: damaged dataset: "
                + "; ".join(str(p) for p in scan.problems[:5])
                + "; set the damage aside with `vreact generate ... --repair` (same command "
                "as the recording) or record the dataset again"
            )
        with shards.open_shard(path, "r") as f:
            for rec in scan.records:
                g = f[rec["group"]]
                try:
                    vel = g["obs/object_vel"][()]
                    acc = g["obs/object_acc"][()]
                except Exception as e:  # noqa: BLE001
                    raise CorruptShardError(
                        f"{path.name}, episode {rec['episode']}: cannot be read ({e})"
                    ) from e
                rows.append(
                    {
                        **rec,
                        "mean_speed": float(np.linalg.norm(vel, axis=1).mean()),
                        "mean_acceleration": float(np.linalg.norm(acc, axis=1).mean()),
                    }
                )
    return sorted(rows, key=lambda r: r["episode"])


def _shares(rows: list[dict], key: str, values) -> dict:
    n = len(rows)
    return {v: (sum(r[key] == v for r in rows) / n if n else 0.0) for v in values}


def compute_stats(rows: list[dict]) -> dict:
    per_cat = {}
    for name in CATEGORY_NAMES:
        rs = [r for r in rows if r["category"] == name]
        c = CATEGORIES[name]
        hist = [0] * len(COLLISION_BINS)
        for r in rs:
            hist[min(int(r["collisions"]), len(COLLISION_BINS) - 1)] += 1
        per_cat[name] = {
            "episodes": len(rs),
            "mass": c.mass,
            "bounciness": c.restitution,
            "drag": c.drag,
            "angular_drag": c.angular_drag,
            "mean_speed": float(np.mean([r["mean_speed"] for r in rs])) if rs else None,
            "mean_acceleration": (
                float(np.mean([r["mean_acceleration"] for r in rs])) if rs else None
            ),
            "mean_collisions": float(np.mean([r["collisions"] for r in rs])) if rs else None,
            "collisions_histogram": dict(zip(COLLISION_BINS, hist, strict=True)),
            "difficulty_share": _shares(rs, "difficulty", DIFFICULTIES),
            "caught_share": (sum(bool(r["caught"]) for r in rs) / len(rs)) if rs else None,
        }
    return {
        "episodes": len(rows),
        "difficulty_share": _shares(rows, "difficulty", DIFFICULTIES),
        "termination_share": _shares(rows, "termination_reason", OUTCOMES),
        "mode_share": {
            m: v for m, v in _shares(rows, "mode", sorted({r["mode"] for r in rows})).items()
        },
        "per_category": per_cat,
    }


def format_stats(s: dict) -> str:
    def num(v, fmt):
        return format(v, fmt) if v is not None else "-"

    head = (
        f"{'category':<14}{'n':>6}{'mass':>6}{'bounce':>7}{'drag':>6}{'a.drag':>7}"
        f"{'speed':>7}{'accel':>7}{'coll':>6}  {'0/1/2/3/4+ collisions':<22}{'e/m/d %':>12}"
    )
    lines = [head, "-" * len(head)]
    for name, c in s["per_category"].items():
        hist = "/".join(str(v) for v in c["collisions_histogram"].values())
        d = c["difficulty_share"]
        emd = "/".join(f"{100 * d[k]:.0f}" for k in DIFFICULTIES)
        lines.append(
            f"{name:<14}{c['episodes']:>6}{c['mass']:>6.2f}{c['bounciness']:>7.2f}"
            f"{c['drag']:>6.2f}{c['angular_drag']:>7.2f}{num(c['mean_speed'], '.2f'):>7}"
            f"{num(c['mean_acceleration'], '.1f'):>7}{num(c['mean_collisions'], '.2f'):>6}  "
            f"{hist:<22}{emd:>12}"
        )
    d, o = s["difficulty_share"], s["termination_share"]
    lines.append(
        f"{s['episodes']} episodes; difficulty: "
        + ", ".join(f"{k} {100 * d[k]:.1f}%" for k in DIFFICULTIES)
        + "; termination: "
        + ", ".join(f"{k} {100 * o[k]:.1f}%" for k in OUTCOMES)
    )
    lines.append("(speed m/s and acceleration m/s^2: means along the trajectory)")
    return "\n".join(lines)


def plot_stats(s: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cats = list(s["per_category"])
    x = np.arange(len(cats))
    panels = [
        ("mass", "mass (kg)"),
        ("bounciness", "bounciness (restitution)"),
        ("drag", "drag (1/s)"),
        ("angular_drag", "angular drag (1/s)"),
        ("mean_speed", "mean speed (m/s)"),
        ("mean_acceleration", "mean acceleration (m/s^2)"),
        ("mean_collisions", "mean collisions per episode"),
    ]
    fig, axes = plt.subplots(4, 2, figsize=(14, 15))
    for ax, (key, title) in zip(axes.flat, panels, strict=False):
        vals = [s["per_category"][c][key] for c in cats]
        ax.bar(x, [np.nan if v is None else v for v in vals], color="tab:blue")
        ax.set_title(title)
        ax.set_xticks(x, cats, rotation=60, ha="right", fontsize=8)
    ax = axes.flat[len(panels)]
    bottom = np.zeros(len(cats))
    for d, color in zip(DIFFICULTIES, ("tab:green", "tab:orange", "tab:red"), strict=True):
        vals = np.array([s["per_category"][c]["difficulty_share"][d] for c in cats])
        ax.bar(x, 100 * vals, bottom=100 * bottom, label=d, color=color)
        bottom += vals
    ax.set_title("difficulty share (%)")
    ax.set_xticks(x, cats, rotation=60, ha="right", fontsize=8)
    ax.legend(fontsize=8)
    fig.suptitle(f"dataset statistics ({s['episodes']} episodes)")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    p1 = out / "stats.png"
    fig.savefig(p1, dpi=80)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(14, 5))
    width = 0.8 / len(COLLISION_BINS)
    for j, b in enumerate(COLLISION_BINS):
        vals = [s["per_category"][c]["collisions_histogram"][b] for c in cats]
        ax.bar(x + (j - (len(COLLISION_BINS) - 1) / 2) * width, vals, width, label=f"{b}")
    ax.set_xticks(x, cats, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("episodes")
    ax.set_title("collisions per episode, by category")
    ax.legend(title="collisions", fontsize=8)
    fig.tight_layout()
    p2 = out / "collisions.png"
    fig.savefig(p2, dpi=80)
    plt.close(fig)
    return [p1, p2]


def dataset_stats(root: str | Path, out: str | Path | None = None) -> dict:
    from vreact import checks

    root = checks.in_dir(root, "DIR", "record one with `vreact generate --out DIR`")
    rows = episode_rows(root)
    out = checks.out_dir(out if out is not None else root / "stats")
    s = compute_stats(rows)
    pngs = plot_stats(s, out)
    (out / "stats.json").write_text(json.dumps(s, indent=2) + "\n")
    s["files"] = [str(p) for p in [*pngs, out / "stats.json"]]
    return s


def main(cfg: dict | StatsConfig) -> dict:
    """``vreact stats DIR``: ``cfg`` a :class:`~vreact.data.configs.StatsConfig` or a dict of
    its fields ``dir`` (required), ``out``."""
    from vreact.configs import check_keys, field_names, settings

    cfg = settings(cfg)
    check_keys(cfg, field_names(StatsConfig), "stats")
    if not cfg.get("dir"):
        raise ValueError("stats needs a dataset directory")
    s = dataset_stats(cfg["dir"], cfg.get("out"))
    print(format_stats(s))
    for p in s["files"]:
        note(f"wrote {p}")
    return s
