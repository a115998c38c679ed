"""A recorded dataset's directory for ``vreact generate``: what defines it (its config),
the run directory, the journal and the index, and the scan of its shards (with repair).
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from vreact.agents.options import AgentOptions
from vreact.config import EnvConfig
from vreact.data import shards
from vreact.data.mix import MixConfig
from vreact.data.shards import CorruptShardError, Problem
from vreact.jobs import RunDir, config_diff, jsonable

PROTOCOL = 1  # version of the episode -> (throw, seeds) derivation (generate's docstring)
CONFIG_FILE, JOURNAL_FILE, INDEX_FILE, LOCK_FILE = (
    "config.json",
    "episodes.jsonl",
    "index.parquet",
    ".lock",
)
INDEX_SCHEMA = pa.schema(
    [
        ("episode", pa.int64()),
        ("throw_id", pa.int64()),
        ("split", pa.string()),
        ("scene", pa.int32()),
        ("category", pa.string()),
        ("difficulty", pa.string()),
        ("collisions", pa.int32()),
        ("caught", pa.bool_()),
        ("termination_reason", pa.string()),
        ("num_samples", pa.int32()),
        ("num_frames", pa.int32()),
        ("mode", pa.string()),
        ("env_seed", pa.int64()),
        ("policy_seed", pa.int64()),
        ("shard", pa.string()),
        ("group", pa.string()),
    ]
)


def dataset_config(
    split: str,
    policy: str,
    seed: int,
    env_config: EnvConfig,
    agent_config: AgentOptions,
    mix: MixConfig,
    table_info: dict,
    categories,
) -> dict:
    """What defines the dataset's content (compared on resume), as plain JSON."""
    uses_agent = policy in ("oracle", "mixed", "learner")
    agent = agent_config.record() if uses_agent else None
    return jsonable(
        {
            "format": shards.FORMAT,
            "format_version": shards.FORMAT_VERSION,
            "protocol": PROTOCOL,
            "split": split,
            "categories": list(categories) if categories is not None else None,
            "policy": policy,
            "mix": mix.as_dict() if policy == "mixed" else None,
            "seed": seed,
            "env_config": env_config.record(),
            "agent_config": agent,
            "throw_table": table_info,
            "storage": {
                "frames": "uint8 (T+3, 3, H, W)",
                "compression": shards.COMPRESSION,
                "compression_level": shards.COMPRESSION_LEVEL,
                "frame_chunk": shards.FRAME_CHUNK,
            },
        }
    )


def _check_format(saved: dict) -> None:
    fresh = "use a new --out, or delete it to start fresh"
    if saved.get("format") != shards.FORMAT:
        raise ValueError(f"its config.json does not describe a vreact throw dataset; {fresh}")
    if saved.get("format_version") != shards.FORMAT_VERSION:
        raise ValueError(
            f"it holds a dataset of format version {saved.get('format_version')!r}; this "
            f"vreact writes version {shards.FORMAT_VERSION}: {fresh}"
        )


def run_dir(out: str | Path, config: dict) -> RunDir:
    """The run directory of a dataset (:class:`vreact.jobs.RunDir`)."""
    out = Path(out)

    def validate(saved: dict) -> None:
        try:
            _check_format(saved)
        except ValueError as e:
            raise ValueError(f"{out}: {e}") from None

    return RunDir(
        out,
        config,
        job="vreact generate",
        what="a dataset",
        journal=JOURNAL_FILE,
        validate=validate,
        owned=lambda d: bool(shards.shard_paths(d)),
        normalize=_normalized,
    )


def _normalized(saved: dict) -> dict:
    """A dataset config as this code writes it: an ``agent_config`` written before the
    agent registry held every agent's options; the recording policy's config
    (:class:`vreact.agents.options.ForecasterOptions`) keeps its own, the others were
    unset (None) and are dropped."""
    from vreact.agents.options import ForecasterOptions
    from vreact.agents.registry import own_fields

    ac = saved.get("agent_config")
    if not isinstance(ac, dict):
        return saved
    try:
        return {**saved, "agent_config": own_fields(ForecasterOptions, ac, "the recording")}
    except ValueError:
        return saved  # a foreign option that was set: the config diff names it


def read_journal(out: Path) -> list[dict]:
    """The journal's records (lines that do not parse, e.g. one cut short, are skipped)."""
    path = Path(out) / JOURNAL_FILE
    if not path.exists():
        return []
    recs = []
    for line in path.read_bytes().split(b"\n"):
        with contextlib.suppress(ValueError, UnicodeDecodeError):
            rec = json.loads(line)
            if isinstance(rec, dict) and isinstance(rec.get("episode"), int):
                recs.append(rec)
    return recs


def write_index(out: Path, records: list[dict], config: dict) -> Path:
    """``index.parquet``: one row per episode (sorted), the dataset config in its metadata."""
    rows = sorted(records, key=lambda r: r["episode"])
    cols = {name: [r[name] for r in rows] for name in INDEX_SCHEMA.names}
    meta = {b"vreact.dataset": json.dumps(config).encode()}
    table = pa.Table.from_pydict(cols, schema=INDEX_SCHEMA.with_metadata(meta))
    tmp = out / (INDEX_FILE + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out / INDEX_FILE)
    return out / INDEX_FILE


def _aside(path: Path) -> Path:
    dest = path.with_name(path.name + ".damaged")
    n = 1
    while dest.exists():
        dest = path.with_name(f"{path.name}.damaged.{n}")
        n += 1
    os.replace(path, dest)
    return dest


def scan_dataset(
    out: Path,
    config: dict | None,
    writable: bool = False,
    deep: bool = False,
    repair: bool = False,
    expected_throws: dict[int, int] | None = None,
) -> tuple[list[dict], list[Problem], list[str]]:
    """(records of the complete episodes, problems, notes on what was repaired) of every
    shard of ``out``. Unreadable shards are named with the episodes the journal puts there;
    with ``repair`` (and ``writable``) they are moved aside and damaged episodes deleted."""
    records: list[dict] = []
    problems: list[Problem] = []
    notes: list[str] = []
    journal = None
    seen: dict[int, str] = {}
    for path in shards.shard_paths(out):
        scan = shards.scan_shard(path, writable=writable, deep=deep, repair=repair)
        if scan.dropped_incomplete:
            notes.append(f"{path.name}: dropped {len(scan.dropped_incomplete)} unfinished group(s)")
        for d in scan.dropped_damaged:
            notes.append(f"{path.name}: deleted the damaged {d}; it will be recorded again")
        whole = [p for p in scan.problems if p.episode is None]
        if whole:
            journal = read_journal(out) if journal is None else journal
            eps = sorted({r["episode"] for r in journal if r.get("shard") == path.name})
            held = (
                f"it held {len(eps)} episode(s) per {JOURNAL_FILE}: {_short(eps)}"
                if eps
                else f"{JOURNAL_FILE} lists no episode in it"
            )
            if writable and repair:
                dest = _aside(path)
                notes.append(f"{path.name} is unreadable: moved to {dest.name}; {held}, redone")
                continue
            problems += [Problem(p.shard, f"{p.message}; {held}") for p in whole]
            continue
        problems += scan.problems
        if config is not None and scan.config is not None:
            diff = config_diff(scan.config, config)
            if diff:
                problems.append(
                    Problem(path.name, f"holds a different dataset config ({', '.join(diff)})")
                )
                continue
        for rec in scan.records:
            k = rec["episode"]
            if (
                expected_throws is not None
                and expected_throws.get(k, rec["throw_id"]) != (rec["throw_id"])
            ):
                problems.append(
                    Problem(
                        path.name,
                        f"holds throw {rec['throw_id']}, expected {expected_throws[k]}",
                        k,
                    )
                )
            elif k in seen:
                if writable and repair:
                    with contextlib.closing(shards.open_shard(path, "r+")) as f:
                        del f[rec["group"]]
                    notes.append(f"{path.name}: deleted a duplicate of episode {k} ({seen[k]})")
                else:
                    problems.append(Problem(path.name, f"duplicate (also in {seen[k]})", k))
            else:
                seen[k] = path.name
                records.append(rec)
    return records, problems, notes


def _short(xs: list, n: int = 12) -> str:
    s = ", ".join(str(x) for x in xs[:n])
    return s + (f", ... ({len(xs)} in all)" if len(xs) > n else "")


def _problem_error(out: Path, problems: list[Problem]) -> CorruptShardError:
    lines = [str(p) for p in problems[:20]]
    if len(problems) > 20:
        lines.append(f"... and {len(problems) - 20} more")
    return CorruptShardError(
        f"{out} has {len(problems)} damaged shard(s) or episode(s):\n  "
        + "\n  ".join(lines)
        + "\nrerun with --repair to set the damaged files aside, drop the damaged episodes "
        "and record them again (the intact episodes are kept)"
    )
