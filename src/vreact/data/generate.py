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
import json
import os
import shutil
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from vreact import checks
from vreact.agents import AgentConfig
from vreact.config import EnvConfig
from vreact.data import shards
from vreact.data.configs import DEFAULT_MIN_FREE_MB, GenerateConfig
from vreact.data.mix import MODES, MixConfig, check_policy
from vreact.data.policy import BehaviorPolicy
from vreact.data.shards import CorruptShardError, DiskFullError, Problem
from vreact.jobs import (
    CRITICAL,
    Job,
    RunDir,
    check_backend,
    config_diff,
    episode_seeds,
    jsonable,
    run_tasks,
)
from vreact.jobs import progress as progress_bar
from vreact.plan.dynamics import DeadReckoning, DroneModel
from vreact.task.rules import MAX_STEPS
from vreact.task.splits import SPLITS
from vreact.task.table import load_throw_table

PROTOCOL = 1  # version of the episode -> (throw, seeds) derivation above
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
        ("outcome", pa.string()),
        ("num_samples", pa.int32()),
        ("num_frames", pa.int32()),
        ("mode", pa.string()),
        ("env_seed", pa.int64()),
        ("policy_seed", pa.int64()),
        ("shard", pa.string()),
        ("group", pa.string()),
    ]
)


# ---------------------------------------------------------------------------- recording
@dataclass(frozen=True)
class GenTask:
    episode: int
    throw: dict
    env_seed: int
    policy_seed: int


def make_tasks(seed: int, episodes: list[int], throws: dict[int, dict]) -> list[GenTask]:
    return [GenTask(k, throws[k], *episode_seeds(seed, 0, k)) for k in episodes]


class EpisodeRecorder:
    """One env and one behavior policy; :meth:`record` plays one episode and returns its
    arrays and attributes (``{"attrs": ..., "arrays": ...}``, as ``shards.write_episode``)."""

    def __init__(
        self, policy: str, agent_config: AgentConfig, env_config: EnvConfig, mix: MixConfig
    ):
        from vreact.env import DroneCatchEnv

        self.env = DroneCatchEnv(config=env_config)
        self.policy = BehaviorPolicy(policy, agent_config, env_config, mix)
        self.model = DroneModel.for_mobility(env_config.mobility, agent_config.position_model)
        self.split = env_config.split

    def run(self, task: GenTask) -> dict:
        env, pol = self.env, self.policy
        obs, info = env.reset(seed=task.env_seed, options={"throw": task.throw})
        mode = pol.reset(obs, info, seed=task.policy_seed)
        dr = DeadReckoning(self.model)
        frames = [obs["frames"][3 * i : 3 * i + 3] for i in range(3)]
        states: dict[str, list] = {k: [] for k in shards.STATE_ARRAYS if k.startswith("obs/")}

        def snap(info: dict) -> None:
            s = states
            s["obs/camera"].append([info["camera_pitch"], info["camera_yaw"]])
            s["obs/drone_pos"].append(info["drone_position"])
            s["obs/drone_vel"].append(info["drone_velocity"])
            s["obs/drone_acc"].append(info["drone_acceleration"])
            s["obs/drone_pos_dr"].append(dr.pos.copy())
            s["obs/drone_vel_dr"].append(dr.vel.copy())
            s["obs/drone_acc_dr"].append(dr.acc.copy())
            s["obs/object_pos"].append(info["object_position"])
            s["obs/object_vel"].append(info["object_velocity"])
            s["obs/object_acc"].append(info["object_acceleration"])
            s["obs/object_vel_true"].append(info["object_velocity_true"])
            s["obs/collisions"].append(info["collisions"])
            s["obs/caught"].append(info["caught"])
            s["obs/step"].append(info["step"])

        snap(info)
        actions, rewards, dones = [], [], []
        for _ in range(10 * MAX_STEPS):  # the env truncates after MAX_STEPS; this is a guard
            a = pol.act(obs, dr)
            obs, reward, terminated, truncated, info = env.step(a)
            dr.update(a[:3].astype(np.float64) * env.max_acceleration)
            frames.append(obs["frames"][6:9])
            snap(info)
            actions.append(a)
            rewards.append(float(reward))
            dones.append(bool(terminated or truncated))
            if terminated or truncated:
                break
        else:
            raise RuntimeError(f"episode {task.episode} did not end after {10 * MAX_STEPS} steps")
        arrays = {k: np.asarray(v) for k, v in states.items()}
        arrays["obs/frames"] = np.stack(frames)
        arrays["actions"] = np.stack(actions).astype(np.float32)
        arrays["rewards"] = np.asarray(rewards)
        arrays["dones"] = np.asarray(dones)
        throw = info["throw"]
        attrs = {
            "episode": task.episode,
            "throw_id": int(throw["throw_id"]),
            "split": self.split,
            "scene": int(throw["scene"]),
            "category": info["category"],
            "difficulty": info["difficulty"],
            "collisions": int(info["collisions"]),
            "caught": bool(info["caught"]),
            "outcome": info["termination_reason"],
            "num_samples": len(actions),
            "num_frames": len(frames),
            "mode": mode,
            "env_seed": task.env_seed,
            "policy_seed": task.policy_seed,
            "throw": jsonable(throw),
        }
        return {"attrs": attrs, "arrays": arrays}

    record = run

    def close(self) -> None:
        self.policy.close()
        self.env.close()


def record_of(attrs: dict, shard: str) -> dict:
    """The index row of an episode from its attributes (as ``shards.episode_record``)."""
    rec = {"shard": shard, "group": f"/data/{shards.group_name(int(attrs['episode']))}"}
    rec.update({k: attrs[k] for k in shards.RECORD_ATTRS})
    return jsonable(rec)


def free_bytes(path: Path) -> int:
    return shutil.disk_usage(path).free


def check_free(path: Path, min_free: int) -> None:
    free = free_bytes(path)
    if free < min_free:
        raise DiskFullError(
            f"only {free / 2**20:.0f} MB free on the disk of {path} (the margin is "
            f"{min_free / 2**20:.0f} MB, --min-free-mb): stopped; the episodes written so far "
            "are intact. Free some space and rerun the same command to resume"
        )


class ShardWriter:
    """Appends episodes to one shard (``shard_{slot}.h5``), opened on the first write: the
    sink of the recording job (in the worker with the process backend, in this process
    with Ray). Writes hold :data:`vreact.jobs.CRITICAL`, so a worker whose parent died
    finishes its write before it exits."""

    def __init__(self, out: Path, slot: int, config: dict, min_free: int):
        self.out, self.slot, self.config, self.min_free = Path(out), slot, config, min_free
        self.name = shards.shard_name(slot)
        self._f = None

    def before(self, task: GenTask) -> None:
        check_free(self.out, self.min_free)  # before simulating for nothing

    def write(self, episode: dict) -> dict:
        check_free(self.out, self.min_free)
        with CRITICAL:
            if self._f is None:
                self._f = shards.open_shard(self.out / self.name, "a")
                shards.init_shard(self._f, self.config, self.name)
            shards.write_episode(self._f, episode)
        return record_of(episode["attrs"], self.name)

    def close(self) -> None:
        with CRITICAL:
            if self._f is not None:
                with contextlib.suppress(Exception):
                    self._f.close()
                self._f = None


def _recorder(spec: tuple) -> EpisodeRecorder:
    policy, agent_config, env_config, mix = spec[:4]
    return EpisodeRecorder(policy, agent_config, env_config, mix)


def _writer(spec: tuple, slot: int) -> ShardWriter:
    out, config, min_free = spec[4:]
    return ShardWriter(out, slot, config, min_free)


def recording_job(spec: tuple) -> Job:
    """The recording as a job of the engine: ``spec`` is (policy, AgentConfig, EnvConfig,
    MixConfig, out, dataset config, min free bytes). Workers ignore Ctrl-C (the caller
    stops the pool: the episodes in flight are finished and written), render on one
    llvmpipe thread, and outlive a killed parent only to finish the write they are in."""
    return Job(
        f"generate {spec[2].split}",
        _recorder,
        spec,
        sink=_writer,
        env=(("LP_NUM_THREADS", "1"),),
        ignore_sigint=True,
        watch_period=0.5,
    )


# ---------------------------------------------------------------------------- directory
def dataset_config(
    split: str,
    policy: str,
    seed: int,
    env_config: EnvConfig,
    agent_config: AgentConfig,
    mix: MixConfig,
    table_info: dict,
    categories,
) -> dict:
    """What defines the dataset's content (compared on resume), as plain JSON."""
    uses_agent = policy in ("oracle", "mixed", "learner")
    agent = dataclasses.asdict(agent_config) if uses_agent else None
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
            "env_config": dataclasses.asdict(env_config),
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
    )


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


# ---------------------------------------------------------------------------- entry points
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
) -> dict:
    """Record (or resume) a dataset in ``out`` and return its summary. All input is checked
    before any episode runs or any file is written. ``forecaster``: the run the ``learner``
    policy flies (default: the shipped checkpoint)."""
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
    agent_config = AgentConfig(
        n_samples=n_samples, horizon=horizon, seed=seed, forecaster=forecaster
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
        for note in notes:
            warnings.warn(f"{out}: {note}", stacklevel=2)
        if problems:
            raise _problem_error(out, problems)
        run.rewrite_journal(sorted(records, key=lambda r: r["episode"]))
        done = {r["episode"] for r in records}
        todo = [k for k in range(episodes) if k not in done]
        if todo:
            run.warn_if_mixed("episodes")
            check_free(out, min_free)
        throws = {k: t.throw(int(ids[k])).to_dict() for k in todo}
        tasks = make_tasks(seed, todo, throws)
        job = recording_job((policy, agent_config, env_config, mix, out, config, min_free))
        t0 = time.perf_counter()
        try:
            with contextlib.ExitStack() as stack:
                stream = run_tasks(job, tasks, workers, backend, ray_address)
                stack.callback(stream.close)
                bar = stack.enter_context(progress_bar(len(tasks), f"generate {split}", progress))
                for rec in stream:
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
        "outcome_share": shares("outcome", ("caught", "floor", "rest", "timeout")),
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
        "outcome: " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["outcome_share"].items()),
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
        cfg["image_size"] = image_size_for(c.image_size, model_runs("ours-uniform", c.forecaster))
    cfg = {k: v for k, v in cfg.items() if v is not None}
    summary = generate(**cfg)
    print(format_summary(summary))
    print(f"wrote {Path(c.out) / INDEX_FILE}")
    return summary
