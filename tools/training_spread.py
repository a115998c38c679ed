"""The training spread (issue 30, item 5): how far the retrained cells move when only the
training seed changes.

The default condition (mobility 100 %, no movement noise) retrained end to end with other
seeds (``vreact experiment mobility --retrain --train-seed S``: the recordings, the
forecaster and the sampler all seeded by S), evaluated on the same 500 test throws (seed 0)
as the page's retrained cells, packed with ``vreact report pack`` into
``docs/records/training_spread/``. This reads the pack and the page's own retrained cells
(``docs/records/superseded/experiments``, the earlier page's, seed 0, whose models were
lost) and writes
``docs/records/training_spread.json``: per training, each method's success with its Wilson
interval and ours-full minus ours-uniform paired on the throws; over the trainings, the
range and the standard deviation of each; and, against that range, each retrained claim's
effect (a claim smaller than the spread is inconclusive).

    python tools/training_spread.py [--models RUN ...]   # RUN: an experiment --out, whose
                                                          # models' summaries are read too
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import sys
from pathlib import Path

from vreact.eval import paired
from vreact.eval.stats import wilson_interval
from vreact.report.paired_claims import clusters, episode_rows

ROOT = Path(__file__).resolve().parents[1]
PACK = ROOT / "docs" / "records" / "training_spread"
OUT = ROOT / "docs" / "records" / "training_spread.json"
PAGE = ROOT / "docs" / "records" / "superseded" / "experiments"  # the earlier page's
CELLS = {"ours-full": "ours-full_N1000_retrained", "ours-uniform": "ours-uniform_N1000_retrained"}
# the earlier page's retrained claims, by their effect in points (its Claims): the
# differences the claims are judged on, and the smallest step of each trend
CLAIMS = {
    "mobility, ours-full 100% - 20%": (
        "ours-full_N1000_retrained",
        "ours-full_N1000_mob0.2_retrained",
    ),
    "mobility, ours-uniform 100% - 20%": (
        "ours-uniform_N1000_retrained",
        "ours-uniform_N1000_mob0.2_retrained",
    ),
    "noise, ours-full 0 - 0.15": (
        "ours-full_N1000_retrained",
        "ours-full_N1000_noise0.15_retrained",
    ),
    "noise, ours-uniform 0 - 0.15": (
        "ours-uniform_N1000_retrained",
        "ours-uniform_N1000_noise0.15_retrained",
    ),
    "noise, ours-full 0 - 0.01 (the smallest step)": (
        "ours-full_N1000_retrained",
        "ours-full_N1000_noise0.01_retrained",
    ),
    "noise, ours-uniform 0 - 0.01 (the smallest step)": (
        "ours-uniform_N1000_retrained",
        "ours-uniform_N1000_noise0.01_retrained",
    ),
    "unseen, ours-full seen - unseen": (
        "ours-full_N1000_cat-seen_retrained",
        "ours-full_N1000_cat-unseen_retrained",
    ),
    "unseen, ours-uniform seen - unseen": (
        "ours-uniform_N1000_cat-seen_retrained",
        "ours-uniform_N1000_cat-unseen_retrained",
    ),
}


def rel(path: Path) -> str:
    """``path`` relative to the repository (as records name files), else as it is."""
    try:
        return path.relative_to(ROOT).as_posix()
    except ValueError:
        return path.as_posix()


def rate(rows: dict) -> tuple[int, int]:
    """(caught, episodes) of a cell's rows."""
    return sum(bool(r["caught"]) for r in rows.values()), len(rows)


def training(name: str, cells: dict[str, Path], seed: str, models: str) -> dict:
    """One training's record: both methods' success and their paired difference."""
    rows = {}
    for method, d in cells.items():
        r = episode_rows(d)
        if r is None:
            raise SystemExit(f"{d}: no episode rows; pack the spread runs first (docstring)")
        rows[method] = r
    out: dict = {"training": name, "train_seed": seed, "models": models, "methods": {}}
    for method, r in rows.items():
        k, n = rate(r)
        lo, hi = wilson_interval(k, n)
        out["methods"][method] = {
            "success": round(100 * k / n, 1),
            "ci95": [round(100 * lo, 1), round(100 * hi, 1)],
            "caught": k,
            "episodes": n,
            "cell": rel(cells[method]),
        }
    a, b = clusters(rows["ours-full"], rows["ours-uniform"])
    d = paired.clustered_difference(a, b)
    out["full_minus_uniform"] = {
        "difference": round(100 * d.difference, 1),
        "ci95": [round(100 * d.low, 1), round(100 * d.high, 1)],
        "throws": d.n,
        "mcnemar_p": float(f"{d.p_value:.2g}"),
    }
    out["throws"] = sorted(t for t, _ in rows["ours-full"])
    return out


def spread(values: list[float]) -> dict:
    return {
        "min": min(values),
        "max": max(values),
        "range": round(max(values) - min(values), 1),
        "std": round(statistics.stdev(values), 1),
    }


def model_facts(run: Path) -> dict:
    """The best val numbers and the weights' sha256 of a run's retrained default-condition
    models."""
    facts = {}
    for role, path, key in (
        ("forecaster", "models/default/forecaster/summary.json", "best_val_l2_position"),
        ("sampler", "models/default/sampler-mob1/summary.json", "best_val_success"),
    ):
        p = run / path
        if p.is_file():
            facts[f"{role}_{key}"] = round(json.loads(p.read_text())[key], 3)
            weights = p.parent / f"{role}.safetensors"  # the model by its content
            facts[f"{role}_sha256"] = hashlib.sha256(weights.read_bytes()).hexdigest()
    return facts


def build(models: list[str]) -> dict:
    """The record, from the pack, the page's cells and the runs ``models`` (may be none)."""
    index = json.loads((PACK / "index.json").read_text())
    trainings = [
        training(
            "page (seed 0, models lost)",
            {m: PAGE / c for m, c in CELLS.items()},
            "0",
            "lost (the retrained cells of the earlier docs/results.md)",
        )
    ]
    facts = {Path(m).name: model_facts(Path(m)) for m in models}
    for entry in index["runs"]:
        run = entry["run"]
        exp = json.loads((PACK / run / "experiment.json").read_text())
        seed = exp.get("settings", {}).get("train_seed")
        published = run.endswith("pub")
        t = training(
            run,
            {m: PACK / run / c for m, c in CELLS.items()},
            "0" if seed is None else str(seed),
            "models/retrained (published, seed 0)" if published else "trained by the run",
        )
        t.update(facts.get(run, {}))
        trainings.append(t)
    first = trainings[0]["throws"]
    for t in trainings:
        if t.pop("throws") != first:
            raise SystemExit(f"{t['training']}: not the page's throws; evaluate with --seed 0")
    rec: dict = {
        "what": "training spread of the default condition's retrained cells (issue 30, item 5)",
        "command": (
            "vreact experiment mobility --retrain --train-seed S --only "
            "ours-full_N1000_retrained ours-uniform_N1000_retrained --preset cpu --workers 2 "
            "--out runs/spread-sS (S = 1, 2); "
            "the same with --published models/retrained instead of --train-seed into "
            "runs/spread-s0pub; vreact report pack runs/spread-s0pub runs/spread-s1 "
            "runs/spread-s2 --into docs/records/training_spread; python tools/training_spread.py "
            "--models runs/spread-s0pub runs/spread-s1 runs/spread-s2"
        ),
        "throws": f"{len(first)} test throws (seed 0), the page's retrained cells' own",
        "trainings": trainings,
    }
    rec["spread"] = {m: spread([t["methods"][m]["success"] for t in trainings]) for m in CELLS}
    rec["spread"]["full_minus_uniform"] = spread(
        [t["full_minus_uniform"]["difference"] for t in trainings]
    )
    widest = max(rec["spread"][m]["range"] for m in CELLS)
    claims = {}
    for claim, (a, b) in CLAIMS.items():
        ra, rb = episode_rows(PAGE / a), episode_rows(PAGE / b)
        if ra is None or rb is None:
            continue
        effect = round(100 * (rate(ra)[0] / len(ra) - rate(rb)[0] / len(rb)), 1)
        claims[claim] = {
            "effect": effect,
            "beyond_spread": abs(effect) > widest,
        }
    rec["claims_against_spread"] = {"spread_range": widest, "claims": claims}
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=[], help="experiment --out dirs (models)")
    args = ap.parse_args(argv)
    rec = build(args.models)
    OUT.write_text(json.dumps(rec, indent=1) + "\n")
    print(json.dumps({k: rec[k] for k in ("spread", "claims_against_spread")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
