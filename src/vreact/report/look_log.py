"""The page's "Test looks" section: how often each agent was evaluated on the test split.

Counted per agent from two sources: the cells of the packed page themselves (each is one
test evaluation by design), and the look log ``results/test_looks.jsonl``
(:mod:`vreact.eval.looks`), whose records are of three kinds: ``cell`` (an experiment cell
evaluated on test, logged by the code), ``look`` (any other ``vreact evaluate`` on test,
logged by the code) and ``history`` (a test evaluation from before the log existed,
reconstructed from the docs and the git history, with its source)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from vreact.eval.looks import LOOK_FILE, read_looks
from vreact.report.pack import ROWS_FILE, read_json

KINDS = ("cell", "look", "history")


def page_cells(packed: Path, index: dict) -> Counter:
    """{agent: number of test cells} of the packed page."""
    out: Counter = Counter()
    for entry in index.get("runs", []):
        for rows in sorted((packed / entry["run"]).glob(f"*/{ROWS_FILE}")):
            cfg = read_json(rows.parent / "config.json")
            if (cfg.get("env_config") or {}).get("split") == "test":
                out[str(cfg.get("agent"))] += 1
    return out


def section(packed: Path, index: dict) -> str:
    """The Markdown section (every agent of the page or the log, one row each)."""
    cells = page_cells(packed, index)
    log = read_looks(packed / LOOK_FILE)
    by_kind = {k: Counter(str(r.get("agent")) for r in log if r.get("kind") == k) for k in KINDS}
    agents = sorted(set(cells) | {a for c in by_kind.values() for a in c})
    rows = [
        f"| {a} | {cells[a]} | {by_kind['cell'][a]} | {by_kind['look'][a]} | "
        f"{by_kind['history'][a]} |"
        for a in agents
    ]
    return "\n".join(
        [
            "## Test looks\n",
            "How often each agent was evaluated on the test split: the cells of this page, "
            f"and the look log `{LOOK_FILE}` beside these records. Since this round every "
            "finished `vreact evaluate` on test (and so every experiment cell on test) "
            "writes a look record by itself (`vreact.eval.looks`: date, commit, agent, "
            "settings, seed, the throws by digest, success); the test evaluations from "
            "before are reconstructed from the docs and the git history, each with its "
            "source ([`test_decisions.md`](test_decisions.md) lists them and the settings "
            "they informed). Not looks: `vreact report results --check` and the strips (replays of "
            "recorded episodes) and `vreact demo` (a fixed handful of throws for videos).\n",
            "| agent | cells on this page | logged cells | logged other evaluations | "
            "before the log (reconstructed) |",
            "|---|---:|---:|---:|---:|",
            *rows,
            "",
        ]
    )
