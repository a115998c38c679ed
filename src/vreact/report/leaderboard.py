"""``vreact benchmark``: an agent on the standard suite, a leaderboard entry, the leaderboard.

**The suite** is the results page's main setting: the page's test throws (split test, seed
0, the seeded draw), 500 throws x 3 repeats, with each agent's own planner settings.
``vreact benchmark --agent NAME_OR_FACTORY --out DIR`` evaluates the agent there
(``DIR/run``; resumable, like every evaluation) and writes ``DIR/entry.json``: its success
with a 95 % interval, per category, per throw difficulty (the throw's drone-free flight, the
same for every agent), and its paired difference to the best shipped pixels-only agent of
the page (ours-long at its defaults, N = 16, H = 48: :data:`REFERENCE`, 500 throws x 1), on
the throws both ran, each throw a cluster of its repeats (:mod:`vreact.report.compare`).
``--episodes`` / ``--repeats`` make a smaller suite (paired with the reference's first
throws). A benchmark run is not a test
look of this project's agents: its look record stays in ``DIR/run``.

**The leaderboard** (``vreact benchmark --leaderboard DIR --out docs/leaderboard.md``) lists
the shipped agents first, from the committed page's cells (the oracles marked privileged:
they read the object's true state), then every ``*.json`` entry of ``DIR``
(``leaderboard/`` in the repository), best first."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from vreact.configs import arg, from_dict
from vreact.errors import UsageError
from vreact.log import note
from vreact.report.pack import ROWS_FILE, read_rows

SUITE = {"split": "test", "seed": 0, "episodes": 500, "repeats": 3}
REFERENCE = "ours-long_N16_H48"  # the best shipped pixels-only agent of the page
# the shipped agents' rows on the leaderboard: (label, packed cell, privileged); a cell is
# found in whichever run of the pack holds it (:func:`find_cell`)
SHIPPED = (
    ("ours-long (N = 16, H = 48)", REFERENCE, False),
    ("ours-full (N = 1000)", "ours-full_N1000_x3", False),
    ("ours-uniform (N = 1000)", "ours-uniform_N1000_x3", False),
    ("cpp (N = 1000)", "cpp_N1000_x3", False),
    ("cpp-kf (N = 1000)", "cpp-kf_N1000_x3", False),
    ("me-uniform (N = 1000)", "me-uniform_N1000_x3", False),
    ("modelfree", "modelfree_x3", False),
    ("oracle (N = 1000, H = 3)", "oracle_N1000_x3", True),
    ("oracle-long (N = 256, H = 48)", "oracle-long_N256_H48", True),
)
ENTRY_FILE = "entry.json"


@dataclass(frozen=True)
class BenchmarkConfig:
    """an agent on the standard suite (the page's test throws), or the leaderboard"""

    agent: str | None = arg(None, "a shipped agent's name or package.module:factory")
    out: str | None = arg(None, "folder of the run and its entry.json (or: the page)")
    episodes: int = arg(SUITE["episodes"], "throws of the suite (the page's first K)")
    repeats: int = arg(SUITE["repeats"], "repeats of each throw")
    workers: int = arg(1, "parallel episodes")
    results: str = arg("results", "the packed results (the reference and the shipped rows)")
    leaderboard: str | None = arg(
        None, "render the leaderboard from the entries in this folder into --out"
    )
    progress: bool = arg(True, flag="--no-progress")


def find_cell(results: Path, cell: str) -> Path | None:
    """The packed cell ``cell`` of ``results`` with its episode rows: in the first run of
    the pack's index that holds it (None: no run does)."""
    from vreact.report.pack import read_index

    index = read_index(results) or {"runs": []}
    for entry in index["runs"]:
        d = results / entry["run"] / cell
        if (d / ROWS_FILE).is_file():
            return d
    return None


def per_throw_difficulty(rows: list[dict]) -> dict[str, dict]:
    """{difficulty: {count, success_rate}} by each throw's free-flight difficulty."""
    out: dict[str, list[bool]] = {}
    for r in rows:
        out.setdefault(r["throw_difficulty"], []).append(bool(r["caught"]))
    return {d: {"count": len(v), "success_rate": sum(v) / len(v)} for d, v in sorted(out.items())}


def entry(agent: str, run: Path, summary: dict, results: Path) -> dict:
    """The leaderboard entry of a finished benchmark run."""
    from vreact.report.compare import compare
    from vreact.report.pack import ThrowFactsCache, episode_rows

    tau = (summary.get("config", {}).get("env_config") or {}).get("launch_tau")
    facts = ThrowFactsCache()
    try:
        rows = episode_rows(run / "episodes.jsonl", tau, facts)
    finally:
        facts.close()
    e = {
        "agent": agent,
        "suite": {k: summary["config"].get(k) for k in ("split", "seed", "episodes", "repeats")},
        "success_rate": summary["success_rate"],
        "ci95": summary["ci95"],
        "per_category": {k: v for k, v in summary["per_category"].items() if v.get("count")},
        "per_throw_difficulty": per_throw_difficulty(rows),
        "code_version": summary.get("code_version"),
    }
    ref = find_cell(results, REFERENCE)
    if ref is not None:
        c = compare(run, ref)
        e["vs_reference"] = {
            "reference": ref.relative_to(results).as_posix(),
            "throws": c["throws"],
            "difference": c["difference"],
            "low": c["low"],
            "high": c["high"],
            "p_value": c["p_value"],
        }
    return e


def run_benchmark(c: BenchmarkConfig) -> dict:
    from vreact import checks
    from vreact.agents import default_config
    from vreact.config import EnvConfig
    from vreact.eval.evaluate import evaluate

    out = checks.out_dir(checks.not_empty(c.out), create=False)
    run = out / "run"
    summary = evaluate(
        c.agent,
        default_config(c.agent, seed=SUITE["seed"]),
        EnvConfig(split=SUITE["split"]),
        episodes=c.episodes,
        repeats=c.repeats,
        seed=SUITE["seed"],
        workers=c.workers,
        out=run,
        progress=c.progress,
        look="benchmark",
    )
    e = entry(c.agent, run, summary, Path(c.results))
    (out / ENTRY_FILE).write_text(json.dumps(e, indent=1, sort_keys=True) + "\n")
    vs = e.get("vs_reference")
    if vs is None:
        note(f"no reference cell {REFERENCE} in {c.results}: the entry has no paired difference")
    line = f"{c.agent}: {100 * e['success_rate']:.1f} % of {e['suite']['episodes']} test throws"
    if vs:
        line += (
            f"; minus ours-long (the reference) {100 * vs['difference']:+.1f} "
            f"[{100 * vs['low']:+.1f}, {100 * vs['high']:+.1f}] on {vs['throws']} throws"
        )
    print(line)
    note(f"wrote {out / ENTRY_FILE}")
    return e


def _shipped_rows(results: Path) -> list[list[str]]:
    rows = []
    for label, cell, privileged in SHIPPED:
        d = find_cell(results, cell)
        if d is None:
            continue
        rs = read_rows(d / ROWS_FILE)
        rate = sum(bool(r["caught"]) for r in rs) / len(rs)
        by = per_throw_difficulty(rs)
        throws, reps = len({r["throw_id"] for r in rs}), len({r["repeat"] for r in rs})
        rows.append(
            [
                label + (" (privileged: true object state)" if privileged else ""),
                f"{throws} x {reps} (shipped)",
                f"{100 * rate:.1f}",
                *[f"{100 * by[d]['success_rate']:.1f}" if d in by else "-" for d in DIFF],
                "reference" if cell == REFERENCE else "-",
            ]
        )
    return rows


DIFF = ("easy", "medium", "difficult")


def render(entries_dir: str | Path, out: str | Path, results: str | Path) -> Path:
    """docs/leaderboard.md from the shipped cells of ``results`` and the entries."""
    from vreact import checks
    from vreact.report.tables import _table

    entries_dir, results = Path(entries_dir), Path(results)
    out = checks.out_file(out, suffix=".md")
    if not entries_dir.is_dir():
        raise UsageError(f"--leaderboard {entries_dir}: no such folder of entries")
    entries = []
    for f in sorted(entries_dir.glob("*.json")):  # (README.md and other files: not entries)
        try:
            entries.append(json.loads(f.read_text()))
        except ValueError as err:
            raise UsageError(f"{f}: not a leaderboard entry ({err})") from None
    rows = _shipped_rows(results)
    for e in sorted(entries, key=lambda e: -e["success_rate"]):
        vs = e.get("vs_reference")
        by = e.get("per_throw_difficulty", {})
        rows.append(
            [
                f"`{e['agent']}`",
                f"{e['suite']['episodes']} x {e['suite']['repeats']}",
                f"{100 * e['success_rate']:.1f}",
                *[f"{100 * by[d]['success_rate']:.1f}" if d in by else "-" for d in DIFF],
                (
                    f"{100 * vs['difference']:+.1f} [{100 * vs['low']:+.1f}, "
                    f"{100 * vs['high']:+.1f}] ({vs['throws']} throws)"
                )
                if vs
                else "-",
            ]
        )
    header = ["agent", "suite", "success %", *[f"{d} % (per throw)" for d in DIFF]]
    header.append("minus ours-long (paired, throws as clusters)")
    text = [
        "# Leaderboard: the standard suite",
        "",
        "Generated by `vreact benchmark --leaderboard leaderboard --out docs/leaderboard.md`. "
        "The suite is the results page's main setting: its 500 test throws (seed 0) x 3 "
        "repeats; the shipped agents' rows are the page's cells, then every entry in "
        "`leaderboard/` (`vreact benchmark --agent NAME_OR_FACTORY --out DIR` writes "
        "`DIR/entry.json`), best first. The last column is each entry's paired difference "
        "to ours-long, the best shipped pixels-only agent, on the throws both ran (its "
        "cell is 500 throws x 1 repeat), with a 95 % interval resampling "
        "throws with their repeats (docs/benchmark.md). Privileged agents read the "
        "object's true state; the others see only pixels and the drone's own state.",
        "",
        _table(header, rows),
    ]
    out.write_text("\n".join(text))
    note(f"wrote {out} ({len(entries)} entr{'y' if len(entries) == 1 else 'ies'})")
    return out


def main(cfg: dict | BenchmarkConfig) -> dict | Path:
    """``vreact benchmark``: ``cfg`` a :class:`BenchmarkConfig` or a dict of its fields."""
    c = from_dict(BenchmarkConfig, cfg, "benchmark")
    if c.leaderboard:
        if not c.out:
            raise UsageError("--leaderboard needs --out FILE.md (e.g. docs/leaderboard.md)")
        return render(c.leaderboard, c.out, c.results)
    if not c.agent or not c.out:
        raise UsageError("benchmark needs --agent NAME_OR_FACTORY and --out DIR")
    if c.episodes < 2:
        raise UsageError(f"--episodes {c.episodes}: the suite needs at least 2 throws")
    return run_benchmark(c)
