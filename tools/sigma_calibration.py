"""How well ours-long's long head predicts its own forecast error (issue 32, item 2).

    python tools/sigma_calibration.py [EPISODES]   # default 40 val throws, seed 0

Plays ``EPISODES`` val throws with ours-long at its defaults and pairs every decision's
forecast ``fc[k]`` (the object k + 1 steps later) and the head's std ``sigma[k]`` with the
object's true position at that step (``info["object_position"]``, privileged, read only
here). Prints, per range of steps ahead, the median std and error (m), their Spearman rank
correlation and the ratio of the RMS error to sqrt(3) x the RMS std (1 for a calibrated
isotropic std). Val throws: not a test look. The record: docs/records/val_futures.json.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from scipy.stats import spearmanr

from vreact.agents import default_config, make_agent
from vreact.config import EnvConfig
from vreact.env import DroneCatchEnv
from vreact.eval.evaluate import episode_throw

RANGES = ((0, 5), (5, 10), (10, 20), (20, 48))  # steps ahead


def pairs(episodes: int) -> np.ndarray:
    """Rows (steps ahead k, predicted std m, error m) over ``episodes`` val throws."""
    env_cfg = EnvConfig(split="val")
    env = DroneCatchEnv(config=env_cfg)
    agent = make_agent("ours-long", default_config("ours-long"), env_cfg)
    rows = []
    for i in range(episodes):
        obs, info = env.reset(seed=i, options={"throw": episode_throw(0, i, "val")})
        agent.reset(obs, info, seed=i)
        preds, truth = [], [np.asarray(info["object_position"])]
        while True:
            action = agent.act(obs)
            preds.append((len(truth) - 1, np.array(agent.last_forecast), np.array(agent._sigma)))
            obs, _, terminated, truncated, info = env.step(action)
            truth.append(np.asarray(info["object_position"]))
            if terminated or truncated:
                break
        for t, fc, sg in preds:
            for k in range(min(len(fc), len(sg))):
                if t + 1 + k < len(truth):
                    rows.append((k, sg[k], float(np.linalg.norm(fc[k] - truth[t + 1 + k]))))
    agent.close()
    env.close()
    return np.array(rows)


def calibration(rows: np.ndarray, episodes: int) -> dict:
    out: dict = {"episodes": episodes, "pairs": len(rows)}
    for lo, hi in RANGES:
        r = rows[(rows[:, 0] >= lo) & (rows[:, 0] < hi)]
        rms = np.sqrt(np.mean(r[:, 2] ** 2)) / (np.sqrt(3) * np.sqrt(np.mean(r[:, 1] ** 2)))
        out[f"k{lo}-{hi}"] = {
            "n": len(r),
            "median_sigma_m": float(np.median(r[:, 1])),
            "median_error_m": float(np.median(r[:, 2])),
            "rms_error_over_sqrt3_sigma": float(rms),
            "spearman_sigma_error": float(spearmanr(r[:, 1], r[:, 2]).statistic),
            "share_error_below_sqrt3_sigma": float(np.mean(r[:, 2] < np.sqrt(3) * r[:, 1])),
        }
    return out


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    print(json.dumps(calibration(pairs(n), n), indent=1))
