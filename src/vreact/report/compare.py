"""``vreact compare RUN_A RUN_B``: two runs compared on the throws both ran, paired.

A run is an evaluation directory (``vreact evaluate --out``: ``config.json`` and
``episodes.jsonl``) or a packed cell (``results/RUN/CELL``: ``config.json`` and
``episodes.csv.gz``). Throws are matched by content (:func:`vreact.report.pack.throw_id`),
so two runs pair wherever they played the same throw, whatever their episode order. Each
throw is a cluster of its repeats: the difference of the success rates has a bootstrap
interval that resamples throws with all their repeats, and the test is the sign test on the
per-throw differences (McNemar's exact test when each throw has one repeat;
:func:`vreact.eval.paired.clustered_difference`).

Runs that share no throw (another seed, split, draw or category set) are refused, naming
how their configs differ; runs that share only some throws (one of them longer) are
compared on those, and the output says how many."""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from vreact.configs import arg, from_dict
from vreact.errors import UsageError
from vreact.report.pack import ROWS_FILE

# what decides which throws a run plays (named when two runs share none)
DRAW_KEYS = ("split", "seed", "draw", "episodes", "env_config.categories")


@dataclass(frozen=True)
class CompareConfig:
    """paired comparison of two runs on the throws both ran (difference, interval, test)"""

    run_a: str = arg(help="an evaluation directory or a packed cell (A)", positional=True)
    run_b: str = arg(help="the same for B", positional=True)
    json: bool = arg(False, "print the result as one JSON line instead of text")


def read_run(path: str | Path) -> tuple[dict, dict[str, list[bool]]]:
    """(config, {throw id: outcomes of its repeats in repeat order}) of a run."""
    p = Path(path)
    if not (p / "config.json").is_file():
        raise UsageError(
            f"{p}: not a run (no config.json); give a `vreact evaluate --out` directory or a "
            "packed cell (results/RUN/CELL)"
        )
    try:
        cfg = json.loads((p / "config.json").read_text())
    except ValueError as e:
        raise UsageError(f"{p / 'config.json'} is damaged ({e})") from None
    from vreact.report.paired_claims import episode_rows

    rows = list((episode_rows(p) or {}).values())  # a pack's rows or a run's journal
    if not rows:
        raise UsageError(
            f"{p}: no episode records (episodes.jsonl or {ROWS_FILE}) to compare; run it (or "
            "resume it) first"
        )
    by_throw: dict[str, list[tuple[int, bool]]] = defaultdict(list)
    for r in rows:
        by_throw[r["throw_id"]].append((int(r["repeat"]), bool(r["caught"])))
    return cfg, {t: [c for _, c in sorted(v)] for t, v in by_throw.items()}


def _get(cfg: dict, dotted: str):
    for k in dotted.split("."):
        cfg = cfg.get(k) if isinstance(cfg, dict) else None
    return cfg


def compare(run_a: str | Path, run_b: str | Path) -> dict:
    """The paired comparison of two runs (see the module docstring), as a dict."""
    from vreact.eval.paired import clustered_difference

    cfg_a, a = read_run(run_a)
    cfg_b, b = read_run(run_b)
    both = sorted(set(a) & set(b))
    if len(both) == 1:
        raise UsageError(
            f"{run_a} and {run_b} share one throw: a paired comparison needs at least 2; "
            "run more episodes"
        )
    if not both:
        differ = [
            f"{k} {_get(cfg_a, k)!r} vs {_get(cfg_b, k)!r}"
            for k in DRAW_KEYS
            if _get(cfg_a, k) != _get(cfg_b, k)
        ]
        why = "; ".join(differ) or "the same draw settings, but other throws (other code?)"
        raise UsageError(
            f"{run_a} and {run_b} share no throw: they ran different throws "
            f"({why}); compare runs made with the same --split, --seed, --draw and "
            "--categories"
        )
    d = clustered_difference([a[t] for t in both], [b[t] for t in both])
    return {
        "a": {"run": str(run_a), "agent": cfg_a.get("agent"), "throws": len(a)},
        "b": {"run": str(run_b), "agent": cfg_b.get("agent"), "throws": len(b)},
        "throws": len(both),
        "episodes_a": sum(len(a[t]) for t in both),
        "episodes_b": sum(len(b[t]) for t in both),
        **d.to_dict(),
    }


def format_result(r: dict) -> str:
    pts = 100 * r["difference"]
    lines = [
        f"A: {r['a']['agent']} ({r['a']['run']}, {r['a']['throws']} throws)",
        f"B: {r['b']['agent']} ({r['b']['run']}, {r['b']['throws']} throws)",
        f"throws both ran: {r['throws']} ({r['episodes_a']} episodes of A, {r['episodes_b']} of B)",
        f"success: A {100 * r['rate_a']:.1f} %, B {100 * r['rate_b']:.1f} %",
        f"A - B: {pts:+.1f} points, 95 % interval [{100 * r['low']:+.1f}, "
        f"{100 * r['high']:+.1f}] (throws resampled with all their repeats)",
        f"throws where A did better: {r['a_only']}, B: {r['b_only']}; sign test p = "
        f"{r['p_value']:.3g} (McNemar's exact test when each throw has one repeat)",
    ]
    return "\n".join(lines)


def main(cfg: dict | CompareConfig) -> dict:
    """``vreact compare``: ``cfg`` a :class:`CompareConfig` or a dict of its fields."""
    c = from_dict(CompareConfig, cfg, "compare")
    r = compare(c.run_a, c.run_b)
    print(json.dumps(r, sort_keys=True) if c.json else format_result(r))
    return r
