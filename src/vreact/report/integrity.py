"""The packed records check themselves before the page is made from them.

``vreact report results`` (and ``--check``) refuse, naming the file or cell:

- **a file that is not the one packed**: ``index.json`` records the sha256 of every file
  the page is made from (``sha256``: the runs' files and the preamble, not the look logs;
  :func:`vreact.report.pack.file_hashes`; written by ``vreact report pack``, or by
  ``vreact report seal DIR`` after a deliberate edit, which then shows in the index's
  diff);
- **a summary that disagrees with its episode rows**: the episodes, successes, success rate,
  and the per-repeat, per-category and per-difficulty counts and rates recomputed from
  ``episodes.csv.gz`` must equal ``summary.json``'s (a hand-edited rate, or flipped rows);
- **rows that are not the throws the cell's config names**: episode k's ``throw_id`` must be
  the throw drawn again from the config's seed, split, categories and draw (rows swapped in
  from another cell, or from another seed)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from vreact.errors import UsageError
from vreact.log import note
from vreact.report.pack import (
    INDEX_FILE,
    ROWS_FILE,
    file_hashes,
    read_index,
    read_json,
    read_rows,
    seal,
)


class TamperedRecords(UsageError):
    """A packed record is not what was packed, or disagrees with another."""


def check_hashes(root: Path, index: dict) -> None:
    recorded = index.get("sha256")
    if recorded is None:
        raise TamperedRecords(
            f"{root / INDEX_FILE} records no file hashes; pack the runs again (`vreact report "
            "pack`) or seal a deliberate edit (`vreact report seal DIR`)"
        )
    now = file_hashes(root, index)
    changed = sorted(p for p in recorded if p in now and now[p] != recorded[p])
    gone = sorted(set(recorded) - set(now))
    added = sorted(set(now) - set(recorded))
    problems = [f"{root / p} differs from the packed file" for p in changed]
    problems += [f"{root / p} is missing" for p in gone]
    problems += [f"{root / p} was not packed" for p in added]
    if problems:
        raise TamperedRecords(
            "the packed records changed since they were packed:\n  "
            + "\n  ".join(problems[:10])
            + "\n(pack the runs again, or `vreact report seal DIR` after a deliberate edit)"
        )


def _rates(rows: list[dict], key) -> dict:
    groups = defaultdict(list)
    for r in rows:
        groups[key(r)].append(bool(r["caught"]))
    return {k: (len(v), sum(v) / len(v)) for k, v in groups.items()}


def check_summary(cell: Path, rows: list[dict]) -> None:
    """The summary of ``cell`` against its rows (see the module docstring)."""
    s = read_json(cell / "summary.json")
    n, k = len(rows), sum(bool(r["caught"]) for r in rows)
    wrong = []
    if s.get("episodes_done") != n:
        wrong.append(f"episodes_done {s.get('episodes_done')} vs {n} rows")
    if s.get("successes") is not None and s.get("successes") != k:
        wrong.append(f"successes {s.get('successes')} vs {k} caught rows")
    if n and s.get("success_rate") != k / n:
        wrong.append(f"success_rate {s.get('success_rate')} vs {k / n} from the rows")
    tables = (
        ("per_repeat", lambda r: r["repeat"]),
        ("per_category", lambda r: r["category"]),
        ("per_difficulty", lambda r: r["difficulty"]),
    )
    for field, key in tables:
        got = _rates(rows, key)
        rec = s.get(field)
        if rec is None:
            continue
        items = (
            {int(x["repeat"]): x for x in rec}
            if field == "per_repeat"
            else {c: v for c, v in rec.items() if v.get("count")}
        )
        if set(items) != set(got):
            wrong.append(f"{field} names {sorted(items)}, the rows {sorted(got)}")
            continue
        for g, (count, rate) in got.items():
            if items[g].get("count") != count or items[g].get("success_rate") != rate:
                wrong.append(
                    f"{field}[{g}] {items[g].get('count')} / {items[g].get('success_rate')} vs "
                    f"{count} / {rate} from the rows"
                )
                break
    if wrong:
        raise TamperedRecords(
            f"{cell / 'summary.json'} disagrees with its rows ({cell / ROWS_FILE}): "
            + "; ".join(wrong[:4])
            + "; re-run the cell and pack it again"
        )


class ThrowIds:
    """Throw ids drawn again from a config's seed, split, categories and draw (cached)."""

    def __init__(self) -> None:
        self.ids: dict[tuple, str] = {}

    def __call__(self, cfg: dict, episode: int) -> str:
        from vreact.eval.evaluate import episode_throw
        from vreact.report.pack import throw_id

        env = cfg.get("env_config") or {}
        cats = env.get("categories")
        cats = tuple(cats) if isinstance(cats, list) else cats
        split = env.get("split", cfg.get("split"))
        key = (int(cfg["seed"]), episode, split, cats, cfg.get("draw", "seeded"))
        if key not in self.ids:
            self.ids[key] = throw_id(episode_throw(key[0], episode, split, cats, key[4]))
        return self.ids[key]


def check_throws(cell: Path, rows: list[dict], ids: ThrowIds) -> None:
    cfg = read_json(cell / "config.json")
    for r in rows:
        want = ids(cfg, int(r["episode"]))
        if r["throw_id"] != want:
            raise TamperedRecords(
                f"{cell / ROWS_FILE} episode {r['episode']} (repeat {r['repeat']}): throw "
                f"{r['throw_id']} is not the one its config draws ({want}, seed "
                f"{cfg.get('seed')}): the rows are not this cell's; pack the cell again"
            )


def verify(root: str | Path) -> dict:
    """Check the pack ``root`` (see the module docstring); raises :class:`TamperedRecords`.
    Returns counts of what was checked."""
    root = Path(root)
    index = read_index(root)
    if index is None:
        raise UsageError(f"{root} is not a packed results folder (no {INDEX_FILE})")
    check_hashes(root, index)
    ids, cells, rows_n = ThrowIds(), 0, 0
    for entry in index["runs"]:
        for f in sorted((root / entry["run"]).glob(f"*/{ROWS_FILE}")):
            rows = read_rows(f)
            check_summary(f.parent, rows)
            check_throws(f.parent, rows, ids)
            cells, rows_n = cells + 1, rows_n + len(rows)
    return {"cells": cells, "rows": rows_n, "files": len(index["sha256"])}


def main_seal(root: str | Path) -> dict:
    """``vreact report seal DIR``: seal, then verify what was sealed."""
    index = seal(root)
    got = verify(root)
    note(f"[seal] {got['cells']} cell(s), {got['rows']} rows agree with their summaries")
    return index


__all__ = ["TamperedRecords", "seal", "verify"]
