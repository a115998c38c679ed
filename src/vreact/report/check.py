"""``vreact report results --check``: are the committed records still what this code does?

**Environment first.** Every cell's ``summary.json`` names the library versions it was
recorded with (:func:`vreact.jobs.kernels.versions`: mujoco, numpy, torch; records from
before those were kept name MuJoCo only). Before any replay, each is compared with this
environment, and a difference is refused, naming the files, both versions and the fix
(``make install``: the lock installs the recorded versions). A version change is never
tolerated as float-kernel drift.

**Replay.** Episodes are replayed at the current code, each from its recorded throw (drawn
again from the cell's seed, and checked against the row's ``throw_id``), env seed and agent
seed, on one torch thread as evaluation runs, and compared with its row: caught, steps and
min_distance. By default every cell is replayed on a fixed sample of :data:`SAMPLE_PER_CELL`
episodes (:func:`sample`); ``cells`` names cells whose every episode is replayed, ``every``
replays every episode of the page. The replays run in ``workers`` child processes.

**Kernel sets.** Float kernels make episodes diverge (docs/reproducibility.md). A cell
recorded on this kernel set (:func:`vreact.jobs.kernels.kernel_set`) must replay exactly. A
cell recorded on another set that this CPU can emulate (:func:`~vreact.jobs.kernels.
emulation_env`: torch's capability, numpy's SIMD features and OpenBLAS's core type set back)
is replayed under emulation and must then replay exactly too. Only a set that cannot be
emulated (another machine type, a CPU with fewer features than the recording one) is
compared with tolerance: min_distance and steps may drift and outcomes may flip in at most
:data:`MAX_FLIP_SHARE` of those episodes (rounded up); the agents in
:data:`EXACT_ACROSS_KERNELS` must keep caught and steps. Any other difference fails, naming
the cell and the episode."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

from vreact.errors import UsageError
from vreact.log import note
from vreact.report.pack import ROWS_FILE, read_index, read_json, read_rows

MAX_FLIP_SHARE = 2 / 40  # measured: ours-uniform's outcome flips, AVX2 vs AVX-512 kernels
# measured: the oracle kept caught and steps in every episode across kernel sets; its
# min_distance moved in the last bits once OpenBLAS's kernels changed too
EXACT_ACROSS_KERNELS = ("oracle",)
SAMPLE_PER_CELL = 5
FIELDS = ("caught", "steps", "min_distance")


class StaleRecords(UsageError):
    """The committed records differ from what the current code does."""


def sample(rows: list[dict]) -> list[dict]:
    """The fixed sample of a cell: the first caught and the first missed episode of repeat
    0, the first episode of every other repeat, then the lowest episodes of repeat 0, up to
    :data:`SAMPLE_PER_CELL` (all of them in a smaller cell)."""
    ordered = sorted(rows, key=lambda r: (r["repeat"], r["episode"]))
    first = [r for r in ordered if r["repeat"] == 0]
    picked = [
        r
        for c in (True, False)
        if (r := next((x for x in first if x["caught"] is c), None)) is not None
    ]
    for rep in sorted({r["repeat"] for r in ordered} - {0}):
        picked.append(next(r for r in ordered if r["repeat"] == rep))
    for r in ordered:
        if len(picked) >= SAMPLE_PER_CELL:
            break
        if r not in picked:
            picked.append(r)
    return sorted(picked[: max(SAMPLE_PER_CELL, 0)], key=lambda r: (r["repeat"], r["episode"]))


def cells_of(root: Path) -> list[Path]:
    """Every cell directory (with episode rows) of the packed results ``root``."""
    index = read_index(root)
    if index is None:
        raise UsageError(
            f"{root} is not a packed results folder (no index.json); pack runs with "
            "`vreact report pack RUN ... --into DIR` first"
        )
    return [
        d
        for entry in index["runs"]
        for d in sorted(p.parent for p in (root / entry["run"]).glob(f"*/{ROWS_FILE}"))
    ]


def pick_cells(root: Path, names: list[str] | None) -> list[Path]:
    """The cells named (``RUN/CELL`` or a ``CELL`` name unique in the pack); all without
    names."""
    cells = cells_of(root)
    if not names:
        return cells
    by_path = {d.relative_to(root).as_posix(): d for d in cells}
    out = []
    for n in names:
        hits = [d for p, d in by_path.items() if p == n or p.split("/", 1)[-1] == n]
        if len(hits) != 1:
            some = ", ".join(sorted(by_path)[:4])
            raise UsageError(
                f"--cells {n}: {'no' if not hits else 'more than one'} cell of {root} is named "
                f"so; name it as RUN/CELL (e.g. {some})"
            )
        out.append(hits[0])
    return out


def environment_problems(root: Path, cells: list[Path]) -> tuple[list[str], list[str]]:
    """(refusals, notes): each library whose recorded version differs from this
    environment's, with the files recorded with it; the libraries some cells do not name."""
    from vreact.jobs.kernels import recorded_versions, version_mismatch, versions

    here = versions()
    differ: dict[tuple, list[str]] = {}
    unnamed: dict[str, int] = {}
    for d in cells:
        rec = recorded_versions(read_json(d / "summary.json"))
        for lib, pair in version_mismatch(rec, here).items():
            differ.setdefault((lib, *pair), []).append((d / "summary.json").relative_to(root))
        for lib, v in rec.items():
            if v is None:
                unnamed[lib] = unnamed.get(lib, 0) + 1
    refusals = [
        f"recorded with {lib} {was}, this environment has {now or 'none'} "
        f"({len(files)} cell(s): {', '.join(map(str, files[:3]))}"
        f"{', ...' if len(files) > 3 else ''}): run `make install` (the lock installs the "
        "recorded versions), or re-record these cells with the new version "
        "(docs/reproducibility.md, 'The locked environment')"
        for (lib, was, now), files in sorted(differ.items())
    ]
    notes = [
        f"{n} cell(s) do not name their {lib} version (recorded before versions were "
        "kept): not compared"
        for lib, n in sorted(unnamed.items())
    ]
    return refusals, notes


def replay(cell_dir: Path, rows: list[dict]) -> tuple[list[dict] | None, str | None]:
    """The replayed records of ``rows`` (None and why, when the cell cannot be replayed)."""
    from vreact.agents import make_agent
    from vreact.config import EnvConfig
    from vreact.configs import from_dict
    from vreact.eval.evaluate import EpisodeRunner, EpisodeTask, episode_throw
    from vreact.jobs import one_torch_thread
    from vreact.report.pack import throw_id
    from vreact.report.strips import MODEL_KEYS, recorded_agent_config

    cfg = read_json(cell_dir / "config.json")
    ac = recorded_agent_config(cfg, cell_dir)
    missing = [
        getattr(ac, k)
        for k in MODEL_KEYS
        if getattr(ac, k, None) and not Path(getattr(ac, k)).exists()
    ]
    if missing:
        return None, f"its models are not in this checkout ({', '.join(map(str, missing))})"
    env = dict(cfg["env_config"])
    if isinstance(env.get("categories"), list):
        env["categories"] = tuple(env["categories"])
    env_cfg = from_dict(EnvConfig, env, f"{cell_dir}/config.json [env]")
    runner = EpisodeRunner(cfg["agent"], ac, env_cfg, make_agent(cfg["agent"], ac, env_cfg))
    got = []
    try:
        with one_torch_thread():  # as evaluate's episodes ran (threads change the sums)
            for r in rows:
                throw = episode_throw(
                    int(cfg["seed"]),
                    r["episode"],
                    env_cfg.split,
                    env_cfg.categories,
                    cfg.get("draw", "seeded"),
                )
                if throw_id(throw) != r["throw_id"]:
                    raise StaleRecords(
                        f"{cell_dir} episode {r['episode']}: the throw drawn now "
                        f"({throw_id(throw)}) is not the recorded one ({r['throw_id']}): the "
                        "throw sampling changed; re-run the experiment"
                    )
                t = EpisodeTask(r["repeat"], r["episode"], throw, r["env_seed"], r["agent_seed"])
                got.append(runner.run(t))
    finally:
        runner.close()
    return got, None


def child_main() -> None:
    """A replay worker: reads ``{"root", "cells": {cell: [[repeat, episode], ...]}}`` as
    JSON on stdin, replays them and writes ``{"kernels", "cells": {cell: records or
    {"skip": why} or {"stale": why}}}`` as JSON on stdout (progress on stderr)."""
    from vreact.jobs.kernels import kernel_set

    job = json.loads(sys.stdin.read())
    root = Path(job["root"])
    out = {}
    for name, wanted in job["cells"].items():
        d = root / name
        keys = {tuple(k) for k in wanted}
        rows = [r for r in read_rows(d / ROWS_FILE) if (r["repeat"], r["episode"]) in keys]
        rows.sort(key=lambda r: (r["repeat"], r["episode"]))
        try:
            got, why = replay(d, rows)
        except StaleRecords as e:
            out[name] = {"stale": str(e)}
            continue
        if got is None:
            out[name] = {"skip": why}
            continue
        out[name] = [{k: g[k] for k in ("repeat", "episode", *FIELDS)} for g in got]
        print(f"[check] {name}: {len(rows)} episode(s) replayed", file=sys.stderr, flush=True)
    print(json.dumps({"kernels": kernel_set(), "cells": out}))


def run_children(root: Path, jobs: list[tuple[dict | None, dict]], workers: int) -> list[dict]:
    """Run each ``(extra environment, {cell: keys})`` job in a child process, at most
    ``workers`` at once; their outputs in order."""
    results: list[dict | None] = [None] * len(jobs)
    pending = list(enumerate(jobs))
    running: list[tuple[int, subprocess.Popen]] = []
    code = "from vreact.report.check import child_main; child_main()"
    while pending or running:
        while pending and len(running) < max(workers, 1):
            i, (extra, cells) = pending.pop(0)
            env = {**os.environ, **(extra or {})}
            p = subprocess.Popen(
                [sys.executable, "-c", code],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                env=env,
                text=True,
            )
            p.stdin.write(json.dumps({"root": str(root), "cells": cells}))
            p.stdin.close()
            running.append((i, p))
        i, p = running.pop(0)
        text = p.stdout.read()
        lines = text.strip().splitlines()
        if p.wait() != 0 or not lines:
            for _, q in running:
                q.kill()
                q.wait()
            cells = ", ".join(sorted(jobs[i][1]))
            raise UsageError(
                f"the replay of {cells} failed (exit {p.returncode}; its error is above); "
                "rerun with --workers 1 to see it alone"
            )
        results[i] = json.loads(lines[-1])
    return results


def split(items: list, n: int) -> list[list]:
    """``items`` in ``n`` interleaved chunks (none empty)."""
    return [c for c in (items[i::n] for i in range(max(n, 1))) if c]


def check(
    root,
    cells: list[str] | None = None,
    every: bool = False,
    workers: int = 2,
    emulate: bool = True,
) -> dict:
    """Replay the packed results ``root`` (see the module docstring); raises
    :class:`StaleRecords` naming every cell and episode that differs beyond what the kernel
    sets allow, or every library version that differs, before replaying."""
    from vreact.jobs.kernels import emulation_env, kernel_differences, kernel_set, same_kernels

    root = Path(root[0] if isinstance(root, list | tuple) else root)
    chosen = pick_cells(root, cells)
    refusals, notes = environment_problems(root, chosen)
    if refusals:
        raise StaleRecords(
            "this environment is not the one the records were made in:\n  " + "\n  ".join(refusals)
        )
    here = kernel_set()
    groups: dict[str, tuple[dict | None, str, dict]] = {}
    rows_of: dict[str, list[dict]] = {}
    recorded_kernels: dict[str, dict | None] = {}
    for d in chosen:
        name = d.relative_to(root).as_posix()
        rows = read_rows(d / ROWS_FILE)
        rows_of[name] = rows if (every or cells) else sample(rows)
        kernels = read_json(d / "summary.json").get("kernels")
        recorded_kernels[name] = kernels
        if same_kernels(kernels, here):
            extra, how = None, "native"
        elif emulate and (extra := emulation_env(kernels, here)) is not None:
            how = "emulated"
        else:
            extra, how = None, "across"
        key = json.dumps([how, extra, kernels], sort_keys=True)  # one recorded set a job
        groups.setdefault(key, (extra, how, {}))[2][name] = [
            [r["repeat"], r["episode"]] for r in rows_of[name]
        ]
    jobs, hows = [], []
    for extra, how, named in groups.values():
        for chunk in split(sorted(named), workers):
            jobs.append((extra, {n: named[n] for n in chunk}))
            hows.append(how)
    outputs = run_children(root, jobs, workers)
    failures, drift, skipped, flips = [], [], [], []
    checked = across = emulated = 0
    for how, res in zip(hows, outputs, strict=True):
        if how == "emulated":  # did the child compute with the recorded set after all?
            for name in res["cells"]:
                if kernel_differences(recorded_kernels[name], res["kernels"], False):
                    how = "across"
        for name, got in res["cells"].items():
            if isinstance(got, dict):
                if "skip" in got:
                    skipped.append(f"{name}: not checked, {got['skip']}")
                else:
                    failures.append(got["stale"])
                continue
            agent = read_json(root / name / "config.json")["agent"]
            by_key = {(r["repeat"], r["episode"]): r for r in rows_of[name]}
            for g in got:
                r = by_key[(g["repeat"], g["episode"])]
                checked += 1
                across += how == "across"
                emulated += how == "emulated"
                diff = {k: (r[k], g[k]) for k in FIELDS if r[k] != g[k]}
                if not diff:
                    continue
                where = f"{name} episode {r['episode']} (repeat {r['repeat']})"
                what = ", ".join(f"{k} recorded {a!r}, now {b!r}" for k, (a, b) in diff.items())
                if how != "across" or (
                    agent in EXACT_ACROSS_KERNELS and set(diff) != {"min_distance"}
                ):
                    failures.append(f"{where}: {what} ({how} kernels)")
                elif "caught" in diff:
                    flips.append(f"{where}: {what}")
                else:
                    drift.append(f"{where}: {what}")
    allowed = math.ceil(MAX_FLIP_SHARE * across)
    if len(flips) > allowed:
        failures += [f"{f} (outcome flips: {len(flips)} > {allowed} allowed)" for f in flips]
    res = {
        "checked": checked,
        "cells": len(chosen),
        "emulated": emulated,
        "across_kernel_sets": across,
        "drift": drift,
        "flips": flips,
        "flips_allowed": allowed,
        "skipped": skipped,
        "failures": failures,
        "notes": notes,
        "kernels": here,
    }
    for line in notes + skipped:
        note(f"[check] {line}")
    if emulated:
        note(
            f"[check] {emulated} episode(s) were recorded on another kernel set that this CPU "
            "emulates (torch capability, numpy SIMD, OpenBLAS core type set back): compared "
            "exactly"
        )
    if across:
        note(
            f"[check] {across} episode(s) were recorded on a kernel set this CPU cannot "
            f"emulate ({here['torch_cpu_capability']}, {here['numpy_blas']} here): "
            f"min_distance/steps drift tolerated ({len(drift)}), outcome flips "
            f"{len(flips)} of at most {allowed} (docs/reproducibility.md)"
        )
    if failures:
        raise StaleRecords(
            "the records differ from this code (re-run what is named, then pack again):\n  "
            + "\n  ".join(failures)
        )
    what = "every episode" if (every or cells) else f"a sample of {SAMPLE_PER_CELL} per cell"
    note(f"[check] {checked} episode(s) of {len(chosen)} cell(s) replayed as recorded ({what})")
    return res
