"""Seen against unseen categories in one balanced evaluation (issue 32, item 4).

    python tools/unseen_ratio.py RUN [RUN ...]

Each RUN is a ``vreact evaluate --draw balanced`` directory over all 20 categories (50
throws each: 750 of the 15 seen categories, 250 of the 5 unseen ones). Prints, per run, the
seen and unseen success, the ratio unseen / seen with its two-sample bootstrap interval
(:func:`vreact.eval.paired.rate_ratio`: each side's throws resampled on their own) and the
success per category, as JSON.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from vreact.eval.paired import rate_ratio
from vreact.task.splits import UNSEEN_CATEGORIES


def split_rates(run: Path) -> dict:
    rows = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    rows = [r for r in rows if "caught" in r]
    seen = [bool(r["caught"]) for r in rows if r["category"] not in UNSEEN_CATEGORIES]
    unseen = [bool(r["caught"]) for r in rows if r["category"] in UNSEEN_CATEGORIES]
    r = rate_ratio(unseen, seen)
    cfg = json.loads((run / "config.json").read_text())
    per: dict[str, list[int]] = {}
    for row in rows:
        per.setdefault(row["category"], [0, 0])
        per[row["category"]][0] += bool(row["caught"])
        per[row["category"]][1] += 1
    return {
        "run": run.name,
        "split": cfg["env_config"]["split"],
        "seed": cfg.get("seed"),
        "draw": cfg.get("draw"),
        "agent_config": cfg.get("agent_config"),
        "seen": {"caught": sum(seen), "n": len(seen), "rate": r.rate_b},
        "unseen": {"caught": sum(unseen), "n": len(unseen), "rate": r.rate_a},
        "ratio_unseen_over_seen": {"ratio": r.ratio, "low": r.low, "high": r.high},
        "per_category": {
            c: {"caught": k, "n": n, "unseen": c in UNSEEN_CATEGORIES}
            for c, (k, n) in sorted(per.items())
        },
    }


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit("usage: python tools/unseen_ratio.py RUN [RUN ...]")
    print(json.dumps([split_rates(Path(p)) for p in sys.argv[1:]], indent=1))
