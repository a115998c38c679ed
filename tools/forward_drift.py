"""The drift of the forecaster's invariant form (issue 35, item 2): the same agents on the
same val throws with ``--forward exact`` (torch's own one-row arithmetic, what every record
made before the option used) and ``--forward invariant`` (the default now), compared
episode by episode.

    for a in ours-full ours-long ours-uniform; do for f in exact invariant; do
      vreact evaluate --agent $a --split val --episodes 200 --seed 0 --forward $f \\
          --workers 2 --out DIR/$a-$f
    done; done
    python tools/forward_drift.py DIR [--out docs/records/forward_drift.json]

Writes, per agent: both success rates, their paired difference with its 95 % interval
(:func:`vreact.eval.paired.clustered_difference`: a bootstrap over the throws, and the sign
test, which is McNemar's with one episode a throw), how many episodes differ in any
recorded field (caught, steps, min_distance) and how many change their outcome. Val
throws: not a test look.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vreact.eval.paired import clustered_difference

AGENTS = ("ours-full", "ours-long", "ours-uniform")
FIELDS = ("caught", "steps", "min_distance")


def _episodes(run: Path) -> dict[tuple, dict]:
    rows = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    return {(r.get("repeat", 0), r["episode"]): r for r in rows if "caught" in r}


def drift(root: Path, agent: str) -> dict:
    """The comparison of ``root/AGENT-exact`` with ``root/AGENT-invariant``."""
    runs = {f: root / f"{agent}-{f}" for f in ("exact", "invariant")}
    for f, run in runs.items():
        if not (run / "episodes.jsonl").is_file():
            raise SystemExit(f"error: {run}/episodes.jsonl is missing: run the evaluations first")
        ac = json.loads((run / "config.json").read_text())["agent_config"]
        recorded = ac.get("forward") or "exact"  # exact is recorded as nothing (as before it)
        if recorded != f:
            raise SystemExit(f"error: {run} was run with forward {recorded!r}, not {f!r}")
    ex, inv = _episodes(runs["exact"]), _episodes(runs["invariant"])
    keys = sorted(set(ex) & set(inv))
    if len(keys) < 2:
        raise SystemExit(f"error: {agent}: fewer than 2 episodes in both runs")
    a = [[bool(inv[k]["caught"])] for k in keys]
    b = [[bool(ex[k]["caught"])] for k in keys]
    d = clustered_difference(a, b)
    differ = sum(any(ex[k][f] != inv[k][f] for f in FIELDS) for k in keys)
    flips = [(bool(ex[k]["caught"]), bool(inv[k]["caught"])) for k in keys]
    cfg = json.loads((runs["exact"] / "config.json").read_text())
    return {
        "agent": agent,
        "episodes": len(keys),
        "split": cfg.get("env_config", {}).get("split", "val"),
        "success_exact": sum(x for x, _ in flips) / len(keys),
        "success_invariant": sum(y for _, y in flips) / len(keys),
        "invariant_minus_exact": d.difference,
        "ci95": [d.low, d.high],
        "p_value": d.p_value,
        "episodes_differing": differ,
        "outcome_flips": sum(x != y for x, y in flips),
        "caught_only_exact": sum(x and not y for x, y in flips),
        "caught_only_invariant": sum(y and not x for x, y in flips),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", type=Path, help="the folder of the AGENT-FORWARD evaluations")
    ap.add_argument("--out", type=Path, default=Path("docs/records/forward_drift.json"))
    ap.add_argument("--agents", nargs="+", default=list(AGENTS))
    args = ap.parse_args(argv)
    rows = [drift(args.root, a) for a in args.agents]
    out = {
        "what": "the same agents, seed and val throws with --forward exact and invariant",
        "command": "see tools/forward_drift.py's docstring",
        "agents": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    for r in rows:
        print(
            f"{r['agent']}: exact {100 * r['success_exact']:.1f} %, invariant "
            f"{100 * r['success_invariant']:.1f} %, diff {100 * r['invariant_minus_exact']:+.1f} "
            f"[{100 * r['ci95'][0]:+.1f}, {100 * r['ci95'][1]:+.1f}]; "
            f"{r['episodes_differing']} of {r['episodes']} episodes differ, "
            f"{r['outcome_flips']} change their outcome"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
