"""``vreact report results --check``: are the committed records still what this code does?

A fixed sample of the recorded episodes is replayed at the current code, each from its
recorded throw (drawn again from the cell's seed, and checked against the row's
``throw_id``), env seed and agent seed, and compared with its row: caught, steps and
min_distance. Per cell, the sample is the first caught and the first missed episode of
repeat 0 (the two lowest episodes when all share an outcome); ``--check-cells agent`` (the
default) replays one cell per method and model source (the one with the smallest N, then
name), ``all`` every cell. Cells whose models are not in this checkout (retrained models
stay in the experiment directory) are listed as not checked.

**Kernel sets.** Float kernels make episodes diverge (docs/reproducibility.md): replaying
40 val episodes per agent with AVX2 instead of AVX-512 kernels changed min_distance in 40
(ours-full), 23 (ours-uniform), 22 (cpp-kf) and 0 (oracle) of 40 episodes, steps in at
most 5 and the outcome in at most 2 of 40 (ours-uniform). So a cell recorded on the same
kernel set (:func:`vreact.jobs.kernels.kernel_set`) must replay exactly; on another (or an
unknown) set, min_distance and steps may drift and outcomes may flip in at most
:data:`MAX_FLIP_SHARE` of the episodes replayed across kernel sets (rounded up), except for
the agents in :data:`EXACT_ACROSS_KERNELS`, which replayed exactly there. Any other
difference fails, naming the cell and the episode."""

from __future__ import annotations

import json
import math
from pathlib import Path

from vreact.errors import UsageError
from vreact.report.pack import ROWS_FILE, read_index, read_json, read_rows

MAX_FLIP_SHARE = 2 / 40  # measured: ours-uniform's outcome flips, AVX2 vs AVX-512 kernels
EXACT_ACROSS_KERNELS = ("oracle",)  # measured: 0 of 40 episodes differed
SAMPLE_PER_CELL = 2
FIELDS = ("caught", "steps", "min_distance")


class StaleRecords(UsageError):
    """The committed records differ from what the current code does."""


def sample(rows: list[dict]) -> list[dict]:
    """The fixed sample of a cell: first caught and first missed of repeat 0."""
    first = sorted((r for r in rows if r["repeat"] == 0), key=lambda r: r["episode"])
    firsts = (next((r for r in first if r["caught"] is c), None) for c in (True, False))
    picked = [r for r in firsts if r is not None]
    if len(picked) < SAMPLE_PER_CELL:
        picked += [r for r in first if r not in picked][: SAMPLE_PER_CELL - len(picked)]
    return sorted(picked, key=lambda r: r["episode"])


def cells_of(root: Path, which: str) -> list[Path]:
    """The cell directories to replay (``which``: agent or all)."""
    index = read_index(root)
    if index is None:
        raise UsageError(
            f"{root} is not a packed results folder (no index.json); pack runs with "
            "`vreact report pack RUN ... --into DIR` first"
        )
    cells = []
    for entry in index["runs"]:
        run = root / entry["run"]
        for d in sorted(p.parent for p in run.glob(f"*/{ROWS_FILE}")):
            cells.append(d)
    if which == "all":
        return cells
    best: dict[tuple, tuple] = {}
    for d in cells:
        cfg = read_json(d / "config.json")
        cell = read_json(d / "cell.json") if (d / "cell.json").is_file() else {}
        key = (cfg.get("agent"), cell.get("models_source", "shipped"))
        rank = ((cfg.get("agent_config") or {}).get("n_samples") or 0, str(d))
        if key not in best or rank < best[key][0]:
            best[key] = (rank, d)
    return sorted(v[1] for v in best.values())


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
        getattr(ac, k) for k in MODEL_KEYS if getattr(ac, k) and not Path(getattr(ac, k)).exists()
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
                    int(cfg["seed"]), r["episode"], env_cfg.split, env_cfg.categories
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


def check(root, which: str = "agent") -> dict:
    """Replay the fixed sample of the packed results ``root``; raises :class:`StaleRecords`
    naming every cell and episode that differs beyond what the kernel sets allow."""
    from vreact.jobs.kernels import kernel_set

    root = Path(root[0] if isinstance(root, list | tuple) else root)
    here = kernel_set()
    failures, drift, skipped = [], [], []
    flips, across, checked = [], 0, 0
    for d in cells_of(root, which):
        rows = sample(read_rows(d / ROWS_FILE))
        got, why = replay(d, rows)
        name = d.relative_to(root).as_posix()
        if got is None:
            skipped.append(f"{name}: not checked, {why}")
            continue
        kernels = read_json(d / "summary.json").get("kernels")
        same = kernels == here
        agent = read_json(d / "config.json")["agent"]
        for r, g in zip(rows, got, strict=True):
            checked += 1
            across += not same
            diff = {k: (r[k], g[k]) for k in FIELDS if r[k] != g[k]}
            if not diff:
                continue
            where = f"{name} episode {r['episode']} (repeat {r['repeat']})"
            what = ", ".join(f"{k} recorded {a!r}, now {b!r}" for k, (a, b) in diff.items())
            if same or agent in EXACT_ACROSS_KERNELS:
                failures.append(f"{where}: {what}")
            elif "caught" in diff:
                flips.append(f"{where}: {what}")
            else:
                drift.append(f"{where}: {what}")
    allowed = math.ceil(MAX_FLIP_SHARE * across)
    if len(flips) > allowed:
        failures += [f"{f} (outcome flips: {len(flips)} > {allowed} allowed)" for f in flips]
    res = {
        "checked": checked,
        "across_kernel_sets": across,
        "drift": drift,
        "flips": flips,
        "flips_allowed": allowed,
        "skipped": skipped,
        "failures": failures,
        "kernels": here,
    }
    for line in skipped:
        print(f"[check] {line}")
    if across:
        print(
            f"[check] {across} episode(s) were recorded on another (or unknown) kernel set "
            f"than this one ({here['torch_cpu_capability']}, mujoco {here['mujoco']}): "
            f"min_distance/steps drift tolerated ({len(drift)}), outcome flips "
            f"{len(flips)} of at most {allowed} (docs/reproducibility.md)"
        )
    if failures:
        raise StaleRecords(
            "the records differ from this code (re-run what is named, then pack again):\n  "
            + "\n  ".join(failures)
        )
    print(f"[check] {checked} episode(s) replayed as recorded ({json.dumps(which)} sample)")
    return res
