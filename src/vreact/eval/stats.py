"""Summary statistics of an evaluation: success rates, their spread and confidence interval.

Everything here works on plain episode records (the dicts written to ``episodes.jsonl``),
so a summary can be recomputed from the file alone.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from typing import Any

from vreact.task import rules

Z95 = 1.959963984540054  # two-sided 95% standard normal quantile
STD_DDOF = 1  # success_rate_std is the sample std over repeats (0 for a single repeat)


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ``successes / n``."""
    if n < 1:
        raise ValueError(f"the Wilson interval needs at least one trial, got n={n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n={n}], got {successes}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # the exact interval touches 0 (1) when there is no success (failure): drop round-off
    return (0.0 if successes == 0 else lo), (1.0 if successes == n else hi)


def sample_std(values: list[float], ddof: int = STD_DDOF) -> float:
    """Standard deviation with ``ddof`` (0 when there are not more than ``ddof`` values)."""
    n = len(values)
    if n <= ddof:
        return 0.0
    mean = math.fsum(values) / n
    return math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - ddof))


def _rate(records: list[dict]) -> dict:
    n = len(records)
    k = sum(bool(r["caught"]) for r in records)
    return {"success_rate": k / n if n else None, "count": n}


def _mean(values: list) -> float | None:
    vals = [float(v) for v in values if isinstance(v, int | float) and not isinstance(v, bool)]
    vals = [v for v in vals if math.isfinite(v)]
    return math.fsum(vals) / len(vals) if vals else None


CORE_KEYS = (
    "repeat",
    "episode",
    "env_seed",
    "agent_seed",
    "throw",
    "scene",
    "category",
    "difficulty",
    "collisions",
    "caught",
    "steps",
    "termination_reason",
    "min_distance",
    "total_reward",
)


def summarize(records: list[dict], **meta: Any) -> dict:
    """The summary of episode records (any order; they are sorted by (repeat, episode)).

    ``success_rate`` is pooled over all records; ``success_rate_std`` is the sample std
    (ddof 1) of the per-repeat success rates, 0 with one repeat; ``ci95`` the 95% Wilson
    interval of the pooled rate. ``meta`` (config, code version, ...) is copied in first.
    """
    if not records:
        raise ValueError("no episode records to summarize")
    recs = sorted(records, key=lambda r: (r["repeat"], r["episode"]))
    n = len(recs)
    k = sum(bool(r["caught"]) for r in recs)
    by_repeat: dict[int, list[dict]] = defaultdict(list)
    by_cat: dict[str, list[dict]] = defaultdict(list)
    by_diff: dict[str, list[dict]] = defaultdict(list)
    for r in recs:
        by_repeat[r["repeat"]].append(r)
        by_cat[r["category"]].append(r)
        by_diff[r["difficulty"]].append(r)
    per_repeat = [{"repeat": rep, **_rate(v)} for rep, v in sorted(by_repeat.items())]
    rates = [p["success_rate"] for p in per_repeat]
    lo, hi = wilson_interval(k, n)
    reasons = Counter(str(r["termination_reason"]) for r in recs)
    difficulties = list(rules.DIFFICULTIES) + sorted(set(by_diff) - set(rules.DIFFICULTIES))
    extra_keys = sorted({key for r in recs for key in r} - set(CORE_KEYS))
    agent_stats = {key: _mean([r.get(key) for r in recs]) for key in extra_keys}
    return {
        **meta,
        "episodes_done": n,
        "successes": k,
        "success_rate": k / n,
        "success_rate_std": sample_std(rates),
        "success_rate_std_ddof": STD_DDOF,
        "ci95": [lo, hi],
        "per_repeat": per_repeat,
        "per_category": {c: _rate(v) for c, v in sorted(by_cat.items())},
        "per_difficulty": {d: _rate(by_diff.get(d, [])) for d in difficulties},
        "mean_min_distance": _mean([r["min_distance"] for r in recs]),
        "mean_total_reward": _mean([r["total_reward"] for r in recs]),
        "mean_steps": _mean([r["steps"] for r in recs]),
        "termination_share": {key: v / n for key, v in sorted(reasons.items())},
        "agent_stats_mean": {key: v for key, v in agent_stats.items() if v is not None},
    }
