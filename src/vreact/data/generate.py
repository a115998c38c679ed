"""``vreact generate``: record K episodes of a split with a behavior policy, in parallel and
resumably, into HDF5 shards (layout: :mod:`vreact.data.shards`).

**Episodes.** Episode ``k`` (0 <= k < K) is the ``k``-th throw of the split in the throw table
(the canonical one unless ``table`` names a parquet file; with ``categories``, the ``k``-th
throw of those categories, e.g. ``--split train --categories seen`` for the unseen-category
experiment), flown by the behavior policy (:mod:`vreact.data.mix`); its env
and policy seeds are ``vreact.jobs.episode_seeds(seed, 0, k)``. So an episode
depends only on (config, seed, k), not on which worker records it or when.

**Output** (``out``): ``config.json`` (what defines the dataset, plus the code version),
``shard_{w}.h5`` (one per worker), ``episodes.jsonl`` (a journal: one line per episode, as
they finish) and ``index.parquet`` (one row per episode, sorted; rewritten at the end of
every run). The shards are the truth: the journal and the index are rebuilt from them.

**Resume.** Rerunning with the same config records only the missing episodes (a larger K
extends the dataset). An episode counts once it is marked complete in its shard; a kill
(even ``kill -9``) loses at most the episodes in flight: the groups they left unmarked are
deleted on resume. Worker processes outlive a killed parent only to finish the write they
are in (never mid-write), then exit; Ctrl-C stops dispatching and lets the episodes in
flight finish. Only a kill of the writing process itself during one of its HDF5 flushes (a
few ms per episode) could damage a shard's structure (not seen in 60+ random kill -9
trials); that is detected on resume. A shard that cannot be opened or holds a damaged
episode is reported with the episodes it affects; ``repair`` moves an unreadable shard
aside (``shard_{w}.h5.damaged``) and deletes damaged episodes, which are then recorded
again. ``verify`` checks every array against its CRC-32 on resume. A different config is
refused before anything is written.

**Disk.** Before each episode the free space of ``out`` is checked; below ``min_free_mb``
the run stops with an error, the shards already written intact.

**Lockstep batches.** With the ``learner`` policy, ``batch_size`` B > 1 (default 8) records
B episodes per worker at once (:class:`vreact.data.recorder.BatchRecorder`: one batched,
row-exact forecaster forward per step); the episodes are the same for any B, which is not
part of the config. The other policies record one at a time.

**Backends.** ``process`` (default): ``workers`` processes started with ``spawn``, each with
its own env, policy and shard; one worker runs in-process. ``ray``: the episodes run as Ray
tasks (at most ``workers`` in flight) on ``ray.init(address=ray_address)`` or a local Ray and
come back to this process, which writes them (one shard per task slot); Ray is optional
(``pip install 'vreact[ray]'``). The backends are the job engine's
(:mod:`vreact.jobs.engine`: the recorder is the worker, the shard writer its sink); config,
lock, refusal and code version are the run directory's (:class:`vreact.jobs.RunDir`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
import warnings
from pathlib import Path

from vreact import checks
from vreact.agents.batch import DEFAULT_BATCH_SIZE, check_batch_size, chunk_tasks
from vreact.agents.options import ForecasterOptions
from vreact.config import EnvConfig
from vreact.data import shards
from vreact.data.configs import DEFAULT_MIN_FREE_MB, GenerateConfig
from vreact.data.mix import MODES, MixConfig, check_policy
from vreact.data.recorder import (  # noqa: F401  (re-exported)
    BATCHED_POLICIES,
    EpisodeRecorder,
    GenTask,
    make_tasks,
    recorder,
)
from vreact.data.store import (  # noqa: F401  (re-exported)
    CONFIG_FILE,
    INDEX_FILE,
    INDEX_SCHEMA,
    JOURNAL_FILE,
    LOCK_FILE,
    PROTOCOL,
    _problem_error,
    dataset_config,
    read_journal,
    run_dir,
    scan_dataset,
    write_index,
)
from vreact.data.writer import ShardWriter, check_free, free_bytes, record_of, writer  # noqa: F401
from vreact.jobs import Job, check_backend, run_tasks
from vreact.jobs import progress as progress_bar
from vreact.log import note
from vreact.task.splits import SPLITS
from vreact.task.table import load_throw_table


def recording_job(spec: tuple) -> Job:
    """The recording as a job of the engine: ``spec`` is (policy, ForecasterOptions, EnvConfig,
    MixConfig, out, dataset config, min free bytes[, batch size]). Workers ignore Ctrl-C
    (the caller stops the pool: the episodes in flight are finished and written), render
    on one llvmpipe thread, and outlive a killed parent only to finish the write they are
    in. With a batch size B > 1 a task is a chunk of episodes recorded B at a time."""
    return Job(
        f"generate {spec[2].split}",
        recorder,
        spec,
        sink=writer,
        env=(("LP_NUM_THREADS", "1"),),
        ignore_sigint=True,
        watch_period=0.5,
    )


# ---------------------------------------------------------------------------- entry points
def journal_warning(out: Path, records: list[dict]) -> str | None:
    """Warn (and return the warning) when the journal is not what the shards hold, before
    it is rebuilt from them: lines that do not parse, or other episodes than the shards'."""
    path = out / JOURNAL_FILE
    if not path.is_file():
        return None
    lines = [x for x in path.read_bytes().split(b"\n") if x.strip()]
    kept = read_journal(out)
    bad = len(lines) - len(kept)
    listed, held = {r["episode"] for r in kept}, {r["episode"] for r in records}
    if not bad and listed == held:
        return None
    parts = [f"{bad} damaged line(s)"] if bad else []
    if listed - held:
        parts.append(f"{len(listed - held)} episode(s) the shards do not hold")
    if held - listed:
        parts.append(f"{len(held - listed)} episode(s) of the shards it did not list")
    msg = (
        f"{path}: {', '.join(parts)}; rebuilt from the shards ({len(held)} episode(s)), "
        "which are the record (nothing in them is lost)"
    )
    warnings.warn(msg, stacklevel=3)
    return msg


def generate(
    split: str = "train",
    episodes: int = 100,
    policy: str = "mixed",
    *,
    out: str | Path,
    workers: int = 1,
    seed: int = 0,
    image_size: int = 64,
    n_samples: int = 1000,
    horizon: int = 3,
    movement_noise: float = 0.0,
    categories=None,
    table=None,
    mix: MixConfig | None = None,
    backend: str = "process",
    ray_address: str | None = None,
    progress: bool = True,
    min_free_mb: float = DEFAULT_MIN_FREE_MB,
    repair: bool = False,
    verify: bool = False,
    forecaster: str | None = None,
    camera_offset_deg: float | None = None,
    batch_size: int = DEFAULT_BATCH_SIZE,
) -> dict:
    """Record (or resume) a dataset in ``out`` and return its summary. All input is checked
    before any episode runs or any file is written. ``forecaster``: the run the ``learner``
    policy flies (default: the shipped checkpoint). ``batch_size``: with the learner
    policy, episodes each worker records in lockstep (the same episodes for any value; not
    part of the config); the other policies record one at a time."""
    batch_size = check_batch_size(batch_size)
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; allowed: {', '.join(SPLITS)}")
    check_policy(policy)
    episodes = checks.count(episodes, "--episodes", 1)
    workers = checks.workers(workers)
    seed = checks.count(seed, "--seed", 0)
    checks.number(min_free_mb, "--min-free-mb", 0, unit="MB")
    check_backend(backend, ray_address, connect=True)
    mix = mix or MixConfig()
    if camera_offset_deg is not None:
        if policy != "mixed":
            raise ValueError("--camera-offset-deg is a setting of the mixed policy")
        off = checks.number(camera_offset_deg, "--camera-offset-deg", 0, 180, unit="deg")
        mix = dataclasses.replace(mix, camera_offset_deg=off)
    env_config = EnvConfig(split=split, image_size=image_size, movement_noise=movement_noise)
    if forecaster is not None and policy != "learner":
        raise ValueError("--forecaster is only used by the learner policy (--policy learner)")
    # forward None: the learner records with torch's own one-row arithmetic, as every
    # dataset before the option did (the config then records no forward: they resume)
    agent_config = ForecasterOptions(
        n_samples=n_samples, horizon=horizon, seed=seed, forecaster=forecaster, forward=None
    )
    t = load_throw_table(table)
    if categories is not None:
        from vreact.task.splits import resolve_categories

        categories = resolve_categories(categories)
    ids = t.split_ids(split, categories)
    if episodes > len(ids):
        raise ValueError(
            f"--episodes {episodes} is more than the {len(ids)} throws of split {split!r}"
            + (f" in categories {', '.join(categories)}" if categories else "")
            + f" in {t.source}"
        )
    table_info = {"format_version": t.params["format_version"], "seed": t.seed}
    table_info["digest"] = t.digest()
    config = dataset_config(
        split, policy, seed, env_config, agent_config, mix, table_info, categories
    )
    out = Path(out)
    run = run_dir(out, config)
    run.check()
    min_free = int(min_free_mb * 2**20)

    records: list[dict] = []
    new = 0
    with run.open():
        expected = {k: int(ids[k]) for k in range(episodes)}
        records, problems, notes = scan_dataset(
            out, config, writable=True, deep=verify, repair=repair, expected_throws=expected
        )
        for msg in notes:
            warnings.warn(f"{out}: {msg}", stacklevel=2)
        if problems:
            raise _problem_error(out, problems)
        journal_warning(out, records)
        run.rewrite_journal(sorted(records, key=lambda r: r["episode"]))
        done = {r["episode"] for r in records}
        todo = [k for k in range(episodes) if k not in done]
        if todo:
            run.warn_if_mixed("episodes")
            check_free(out, min_free)
        throws = {k: t.throw(int(ids[k])).to_dict() for k in todo}
        tasks = make_tasks(seed, todo, throws)
        spec = (policy, agent_config, env_config, mix, out, config, min_free)
        batch = min(batch_size, max(1, -(-len(tasks) // workers)))
        if policy in BATCHED_POLICIES and batch > 1:
            spec, units = spec + (batch,), chunk_tasks(tasks, batch, workers)
        else:
            units = tasks
        t0 = time.perf_counter()
        try:
            with contextlib.ExitStack() as stack:
                stream = run_tasks(recording_job(spec), units, workers, backend, ray_address)
                stack.callback(stream.close)
                bar = stack.enter_context(progress_bar(len(tasks), f"generate {split}", progress))
                for result in stream:
                    for rec in result if isinstance(result, list) else [result]:
                        run.append(rec)
                        records.append(rec)
                        new += 1
                        bar.update(1)
        except BaseException:
            # the workers are stopped now: index what the shards hold (episodes finished
            # after the error included); never mask the original error
            with contextlib.suppress(Exception):
                write_index(out, scan_dataset(out, None)[0], config)
            raise
        write_index(out, records, config)
        wall = time.perf_counter() - t0
    return summarize(out, records, episodes, new, wall, config)


def summarize(out: Path, records: list[dict], episodes: int, new: int, wall: float, config):
    size = sum(p.stat().st_size for p in shards.shard_paths(out))
    n = len(records)

    def shares(key, values):
        return {v: sum(r[key] == v for r in records) / n if n else 0.0 for v in values}

    return {
        "out": str(out),
        "split": config["split"],
        "policy": config["policy"],
        "episodes_expected": episodes,
        "episodes_done": sum(r["episode"] < episodes for r in records),
        "episodes_total": n,
        "episodes_new": new,
        "complete": all(k in {r["episode"] for r in records} for k in range(episodes)),
        "wall_s": wall,
        "episodes_per_min": 60 * new / wall if new and wall > 0 else None,
        "shards": [p.name for p in shards.shard_paths(out)],
        "bytes": size,
        "mb_per_episode": size / n / 2**20 if n else None,
        "difficulty_share": shares("difficulty", ("easy", "medium", "difficult")),
        "termination_share": shares("termination_reason", ("caught", "floor", "rest", "timeout")),
        "mode_share": {m: v for m, v in shares("mode", MODES).items() if v},
    }


def format_summary(s: dict) -> str:
    rate = f", {s['episodes_per_min']:.0f} episodes/min" if s["episodes_per_min"] else ""
    mb = f", {s['mb_per_episode']:.3f} MB/episode" if s["mb_per_episode"] else ""
    lines = [
        f"{s['out']}: {s['episodes_done']} of {s['episodes_expected']} episodes of "
        f"{s['split']} ({s['policy']} policy), {s['episodes_new']} new{rate}; "
        f"{len(s['shards'])} shard(s), {s['bytes'] / 2**20:.1f} MB{mb}",
        "difficulty: " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["difficulty_share"].items()),
        "termination: "
        + ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["termination_share"].items()),
        "modes: " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["mode_share"].items()),
    ]
    return "\n".join(lines)


def main(cfg: dict | GenerateConfig) -> dict:
    """``vreact generate``: ``cfg`` a :class:`~vreact.data.configs.GenerateConfig` or a dict
    of its fields (out required; None values take the defaults). The learner policy's
    frames are its forecaster's size (its checkpoint JSON)."""
    from vreact.agents.models import image_size_for, model_runs
    from vreact.configs import as_dict, from_dict

    c = from_dict(GenerateConfig, cfg, "generate")
    checks.out_dir(c.out, create=False)
    cfg = as_dict(c)
    if c.policy == "learner":
        cfg["image_size"] = image_size_for(
            c.image_size, model_runs("ours-uniform", forecaster=c.forecaster)
        )
    cfg = {k: v for k, v in cfg.items() if v is not None}
    summary = generate(**cfg)
    print(format_summary(summary))
    note(f"wrote {Path(c.out) / INDEX_FILE}")
    return summary
