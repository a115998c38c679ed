"""Test looks: every evaluation on the test split leaves a record that it was looked at.

The protocol (docs/results.md, "Protocol") makes every choice on val; test throws feed only
the page's cells and a new agent's single look at its val-chosen settings. So that this can
be checked, :func:`log_look` runs at the end of every ``vreact evaluate`` on the test split
(and so of every experiment cell on test, which is one): it appends a **look record** (date,
code version, agent, settings, seed, the throws by count and digest, episodes, success) to

- ``OUT/test_looks.jsonl`` of the run, always (``kind``: ``cell`` for an experiment cell,
  whose folder sits in an experiment directory, else ``look``);
- the **look log**: ``$VREACT_TEST_LOOKS`` where set (empty: none), else, when vreact runs
  from a source checkout that has a ``results/`` folder, that checkout's
  ``results/test_looks.jsonl``, the committed log that docs/results.md counts per agent.

A look is one reading of a result: the same finished run evaluated again (a rerun that has
nothing left to play) is not logged twice; a resumed run is logged when it finishes, an
extended one again with its larger count. Not looks: ``vreact report results --check`` and
the page's strips (replays of recorded episodes: nothing new is read), ``vreact demo`` (a
fixed handful of throws for videos, never a choice), and runs on the train or val split.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
from pathlib import Path

from vreact.jobs.paths import portable

LOOK_FILE = "test_looks.jsonl"
LOG_ENV = "VREACT_TEST_LOOKS"
SPLIT = "test"


def checkout_log() -> Path | None:
    """``results/test_looks.jsonl`` of the source checkout vreact runs from (``src/vreact``
    under a folder with ``.git`` and ``results/``), else None (an installed package)."""
    root = Path(__file__).resolve().parents[3]
    if (root / ".git").exists() and (root / "results").is_dir() and (root / "src").is_dir():
        return root / "results" / LOOK_FILE
    return None


def log_path() -> Path | None:
    """Where looks are collected: ``$VREACT_TEST_LOOKS`` (empty: nowhere) or
    :func:`checkout_log`."""
    if LOG_ENV in os.environ:
        v = os.environ[LOG_ENV]
        return Path(v) if v else None
    return checkout_log()


def throws_digest(records: list[dict]) -> str:
    """The throws a run played, by content: the first 16 hex digits of the sha256 of its
    repeat-0 throws in episode order (the same draw gives the same digest)."""
    first = sorted((r for r in records if r.get("repeat") == 0), key=lambda r: r["episode"])
    blob = json.dumps([r.get("throw") for r in first], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def look_record(summary: dict, records: list[dict], out: str | Path | None) -> dict:
    """The look record of a finished evaluation's ``summary``."""
    cfg = summary.get("config") or {}
    version = summary.get("code_version") or {}
    env = cfg.get("env_config") or {}
    cell = out is not None and (Path(out).parent / "experiment.json").is_file()
    return {
        "kind": "cell" if cell else "look",
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "commit": version.get("git_commit"),
        "source": version.get("source"),
        "agent": cfg.get("agent"),
        # the agent's model runs as records keep them (checkpoints/NAME, or relative):
        # never a machine path (the look log is committed)
        "settings": portable(cfg.get("agent_config"), Path(out) if out is not None else Path.cwd()),
        "env": {k: v for k, v in env.items() if k != "split"},
        "seed": cfg.get("seed"),
        "draw": cfg.get("draw", "seeded"),
        "throws": cfg.get("episodes"),
        "repeats": cfg.get("repeats"),
        "throws_sha": throws_digest(records),
        "episodes": summary.get("episodes_done"),
        "success": summary.get("success_rate"),
        "out": _shown(out),
    }


def _shown(out: str | Path | None) -> str | None:
    """``out`` relative to the checkout or the working directory (never a machine path)."""
    if out is None:
        return None
    p = Path(out).resolve()
    log = checkout_log()
    for base in ([log.parents[1]] if log else []) + [Path.cwd()]:
        try:
            return p.relative_to(base.resolve()).as_posix()
        except ValueError:
            continue
    return p.name


def _key(rec: dict) -> tuple:
    """What makes two look records the same reading (not the date)."""
    return (
        rec.get("source"),
        rec.get("agent"),
        json.dumps(rec.get("settings"), sort_keys=True),
        json.dumps(rec.get("env"), sort_keys=True),
        rec.get("seed"),
        rec.get("throws_sha"),
        rec.get("episodes"),
        rec.get("out"),
    )


def append_look(path: Path, rec: dict) -> bool:
    """Append ``rec`` to the JSON-lines file ``path`` unless the same reading is there."""
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                if line.strip() and _key(json.loads(line)) == _key(rec):
                    return False
            except json.JSONDecodeError:
                continue
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(rec, sort_keys=True) + "\n")
    return True


def log_look(
    summary: dict, records: list[dict], out: str | Path | None, kind: str | None = None
) -> dict | None:
    """Log a finished evaluation on the test split (see the module docstring); the record,
    or None for another split or an unfinished run. ``kind`` "benchmark" (``vreact
    benchmark``: a user's agent on the standard suite, not a look of this project's agents)
    is written to the run only, never to the look log."""
    cfg = summary.get("config") or {}
    if (cfg.get("env_config") or {}).get("split") != SPLIT or not summary.get("complete"):
        return None
    rec = look_record(summary, records, out)
    if kind is not None:
        rec["kind"] = kind
    if out is not None:
        append_look(Path(out) / LOOK_FILE, rec)
    log = log_path()
    if log is not None and kind != "benchmark":
        append_look(log, rec)
    return rec


def read_looks(path: str | Path) -> list[dict]:
    """The look records of a look log (a missing log: none)."""
    path = Path(path)
    if not path.is_file():
        return []
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as e:
            from vreact.errors import UsageError

            raise UsageError(
                f"{path} line {n}: not a look record ({e.msg}); mend or remove the line"
            ) from None
    return out
