"""Per category on val (issue 32, item 3): ours-long and oracle-long on a balanced val draw.

    for a in ours-long oracle-long; do
      vreact evaluate --agent $a --split val --episodes 1000 --draw balanced --workers 1 \\
          --seed 0 --out runs/val-balanced/$a
    done
    python tools/val_per_category.py runs/val-balanced > docs/records/val_per_category.json

Per category (50 throws each): both agents' catches, ours-long's Wilson interval, its
misses by how they ended, its median forecast error, the object's properties and its
median launch speed (drone-free flight, control steps 2 to 3), and
ours-long's catches by the per-throw difficulty (the drone-free flight's collisions,
:mod:`vreact.task.throwfacts`: the same for every agent); and the rank correlation over
the 20 categories of ours-long's success with each property. Val throws: not a test look.
"""

import collections
import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from vreact.eval.stats import wilson_interval
from vreact.report.pack import ThrowFactsCache
from vreact.task.freeflight import free_flight
from vreact.task.throws import Throw
from vreact.world.mujoco_world import MujocoWorld
from vreact.world.objects import CATEGORIES


def rho(x, y) -> dict:
    r = spearmanr(x, y)
    return {"rho": float(r.statistic), "p": float(r.pvalue)}


R = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/val-balanced")


def rows(run):
    return [
        r
        for r in map(json.loads, (R / run / "episodes.jsonl").read_text().splitlines())
        if "caught" in r
    ]


ol, orc = rows("ours-long"), rows("oracle-long")

facts = ThrowFactsCache()
tau = json.loads((R / "ours-long" / "config.json").read_text())["env_config"].get("launch_tau")
world = MujocoWorld(launch_tau=tau)
for r in ol:
    r["throw_difficulty"] = facts(r["throw"], tau)[0]
    flight = free_flight(world, Throw.from_dict(r["throw"])).trajectory  # drone-free
    r["launch_speed"] = float(np.linalg.norm(flight[3] - flight[2]) / world.control_timestep)
world.close()
facts.close()
by = collections.defaultdict(list)
byo = collections.defaultdict(list)
for r in ol:
    by[r["category"]].append(r)
for r in orc:
    byo[r["category"]].append(r)
out = {
    "what": "ours-long and oracle-long per category on a balanced val draw (issue 32, item 3)",
    "command": "vreact evaluate --agent AGENT --split val --episodes 1000 --draw balanced "
    "--workers 1 --seed 0 --out runs/val-balanced/AGENT",
    "code": "a9bd18a (ours-long, oracle-long at their defaults)",
    "machine": "AMD EPYC, 2 cores, AVX2 (no AVX-512)",
    "success": {
        "ours-long": float(np.mean([r["caught"] for r in ol])),
        "oracle-long": float(np.mean([r["caught"] for r in orc])),
    },
    "categories": {},
}
for c in sorted(by):
    rs = by[c]
    k = sum(r["caught"] for r in rs)
    n = len(rs)
    lo, hi = wilson_interval(k, n)
    cat = CATEGORIES[c]
    ends = collections.Counter(r["termination_reason"] for r in rs if not r["caught"])
    out["categories"][c] = {
        "n": n,
        "ours_long_caught": k,
        "ci95": [lo, hi],
        "oracle_long_caught": sum(r["caught"] for r in byo[c]),
        "mass_kg": cat.mass,
        "drag_per_s": cat.drag,
        "largest_size_m": max(cat.size),
        "restitution": cat.restitution,
        "median_forecast_position_l2_m": float(np.median([r["forecast_position_l2"] for r in rs])),
        "misses_by_end": dict(ends),
        "median_launch_speed_m_s": float(np.median([r["launch_speed"] for r in rs])),
        "collisions_mean": float(np.mean([r["collisions"] for r in rs])),
        "per_throw_difficulty": {
            d: {
                "n": sum(r["throw_difficulty"] == d for r in rs),
                "caught": sum(r["caught"] for r in rs if r["throw_difficulty"] == d),
            }
            for d in ("easy", "medium", "difficult")
        },
    }
cats = out["categories"]
rate = [v["ours_long_caught"] / v["n"] for v in cats.values()]
out["spearman_over_categories"] = {
    k: rho(rate, [v[f] for v in cats.values()])
    for k, f in (
        ("mass", "mass_kg"),
        ("drag", "drag_per_s"),
        ("size", "largest_size_m"),
        ("restitution", "restitution"),
        ("forecast_error", "median_forecast_position_l2_m"),
        ("launch_speed", "median_launch_speed_m_s"),
        ("collisions (per episode: confounded, a catch ends them)", "collisions_mean"),
    )
}
share = [v["per_throw_difficulty"]["difficult"]["n"] / v["n"] for v in cats.values()]
out["spearman_over_categories"]["difficult_share (per throw)"] = rho(rate, share)
tot = {
    d: [
        sum(v["per_throw_difficulty"][d]["caught"] for v in cats.values()),
        sum(v["per_throw_difficulty"][d]["n"] for v in cats.values()),
    ]
    for d in ("easy", "medium", "difficult")
}
out["per_throw_difficulty"] = {d: {"caught": a, "n": b} for d, (a, b) in tot.items()}
print(json.dumps(out, indent=1))
