"""``vreact evaluate``: run an agent on K throws x R repeats, in parallel, resumably.

**Episodes.** Throw ``i`` (0 <= i < K) is ``sample_throw(np.random.default_rng([seed, i]),
split, categories)``, the same in every repeat; repeat ``r``, episode ``i`` resets the env and
the agent with the two seeds of ``np.random.SeedSequence([seed, r, i]).generate_state(2)``.
So an episode depends only on (config, seed, r, i), not on which worker runs it or when:
the same seed gives the same records with any number of workers or backend.

**Output** (``out``): ``config.json`` (what defines the run, plus the code version),
``episodes.jsonl`` (one JSON line per finished episode, appended and flushed as episodes
finish, in completion order) and ``summary.json`` (see :func:`vreact.eval.stats.summarize`,
computed from the records sorted by (repeat, episode)).

**Resume.** Running again on the same ``out`` with the same config runs only the missing
(repeat, episode) pairs; a last line cut short (the run was killed mid-write) is dropped
with a warning and the file truncated back to its last whole line. A different config is
refused before anything is written.

**Backends.** ``process`` (default): ``workers`` processes started with ``spawn``, each
building one env and one agent in its initializer (each owns an EGL renderer); one worker
runs in-process. ``ray``: the same episode function as Ray tasks, at most ``workers`` in
flight, on ``ray.init(address=ray_address)`` or a local Ray; Ray is optional (``pip install
ray``) and every node needs vreact installed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import multiprocessing
import multiprocessing.util
import os
import subprocess
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import vreact
from vreact.agents import AGENT_NAMES, AgentConfig, default_config, make_agent
from vreact.config import EnvConfig
from vreact.eval.stats import summarize
from vreact.jobs import (
    BACKENDS,
    check_int,
    exclusive_lock,
    import_ray,
    jsonable,
    one_torch_thread,
    run_pool,
    take,
    version_key,
    watch_parent,
    write_json,
)
from vreact.jobs import progress as progress_bar
from vreact.task.rules import MAX_STEPS
from vreact.task.throws import sample_throw

PROTOCOL = 1  # version of the throw/seed derivation above (part of the config)
CONFIG_FILE, EPISODES_FILE, SUMMARY_FILE = "config.json", "episodes.jsonl", "summary.json"

EVAL_KEYS = ("agent", "split", "episodes", "repeats", "seed", "workers", "out", "backend")
EVAL_KEYS += ("ray_address", "progress")
AGENT_KEYS = ("n_samples", "horizon", "cost", "sampler", "height_offset", "position_model")
AGENT_KEYS += ("device", "forecaster", "sampler_run", "model", "policy_samples")
AGENT_KEYS += ("iterations", "time_weight", "fit_window")
ENV_KEYS = ("image_size", "camera_mode", "mobility", "movement_noise", "categories")
ENV_KEYS += ("proprioception", "launch_tau")
IGNORED_KEYS = ("command", "fn")  # argparse bookkeeping from the CLI


# ---------------------------------------------------------------------------- episodes
@dataclass(frozen=True)
class EpisodeTask:
    """Everything one worker needs to run (repeat, episode)."""

    repeat: int
    episode: int
    throw: dict
    env_seed: int
    agent_seed: int


def episode_seeds(seed: int, repeat: int, episode: int) -> tuple[int, int]:
    """(env reset seed, agent reset seed) of repeat ``repeat``, episode ``episode``."""
    s = np.random.SeedSequence([seed, repeat, episode]).generate_state(2)
    return int(s[0]), int(s[1])


def episode_throw(seed: int, episode: int, split: str, categories=None) -> dict:
    """Throw ``episode`` of a run with ``seed`` (the same in every repeat), as a dict."""
    return sample_throw(np.random.default_rng([seed, episode]), split, categories).to_dict()


def make_tasks(
    seed: int,
    episodes: int,
    repeats: int,
    env_config: EnvConfig,
    skip: Iterable[tuple[int, int]] = (),
) -> list[EpisodeTask]:
    """The tasks of all (repeat, episode) pairs not in ``skip``, repeat-major."""
    skip = set(skip)
    throws: dict[int, dict] = {}
    tasks = []
    for r in range(repeats):
        for i in range(episodes):
            if (r, i) in skip:
                continue
            if i not in throws:
                throws[i] = episode_throw(seed, i, env_config.split, env_config.categories)
            tasks.append(EpisodeTask(r, i, throws[i], *episode_seeds(seed, r, i)))
    return tasks


def _distance(info: dict) -> float:
    d = np.asarray(info["drone_position"]) - np.asarray(info["object_position"])
    return float(np.linalg.norm(d))


class EpisodeRunner:
    """One env and one agent; :meth:`run` plays one episode and returns its record."""

    def __init__(
        self, agent_name: str, agent_config: AgentConfig, env_config: EnvConfig, agent=None
    ):
        from vreact.env import DroneCatchEnv

        self.env = DroneCatchEnv(config=env_config)
        self.agent = (
            agent if agent is not None else make_agent(agent_name, agent_config, env_config)
        )
        self._closed = False

    def run(self, task: EpisodeTask) -> dict:
        env, agent = self.env, self.agent
        obs, info = env.reset(seed=task.env_seed, options={"throw": task.throw})
        agent.reset(obs, info, seed=task.agent_seed)
        min_distance = _distance(info)
        total_reward = 0.0
        for _ in range(10 * MAX_STEPS):  # the env truncates after MAX_STEPS; this is a guard
            obs, reward, terminated, truncated, info = env.step(agent.act(obs))
            agent.observe(info)
            total_reward += float(reward)
            min_distance = min(min_distance, _distance(info))
            if terminated or truncated:
                break
        else:
            raise RuntimeError(f"episode {task} did not end after {10 * MAX_STEPS} steps")
        record = {
            "repeat": task.repeat,
            "episode": task.episode,
            "env_seed": task.env_seed,
            "agent_seed": task.agent_seed,
            "throw": info["throw"],
            "scene": info["throw"]["scene"],
            "category": info["category"],
            "difficulty": info["difficulty"],
            "collisions": info["collisions"],
            "caught": bool(info["caught"]),
            "steps": info["step"],
            "termination_reason": info["termination_reason"],
            "min_distance": min_distance,
            "total_reward": total_reward,
        }
        for key, value in (agent.episode_stats() or {}).items():
            record[key if key not in record else f"agent_{key}"] = value
        # exactly what episodes.jsonl will hold, so in-memory and reloaded summaries agree
        return json.loads(json.dumps(jsonable(record)))

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.agent.close()
            self.env.close()


# Worker-process state: one runner per process, built from a spec (agent, agent cfg, env cfg).
_SPEC: tuple | None = None
_RUNNER: EpisodeRunner | None = None
_RUNNER_SPEC: tuple | None = None


def _worker_runner(spec: tuple) -> EpisodeRunner:
    global _RUNNER, _RUNNER_SPEC
    if _RUNNER is None or _RUNNER_SPEC != spec:
        if _RUNNER is not None:
            _RUNNER.close()
            _RUNNER = None
        _RUNNER = EpisodeRunner(*spec)
        _RUNNER_SPEC = spec
        multiprocessing.util.Finalize(_RUNNER, _RUNNER.close, exitpriority=10)
    return _RUNNER


def _init_worker(spec: tuple, parent_pid: int) -> None:
    """Pool initializer: build this worker's env and agent. A failure here is not raised
    (it would only break the pool without the reason); the first task retries and raises
    it. The worker also exits by itself if the parent dies (e.g. ``kill -9``), which the
    pool cannot notice."""
    global _SPEC
    _SPEC = spec
    # one torch thread per worker: W workers x N threads oversubscribe the cores, and
    # torch's spinning threads then slow everything down by 10-100x
    import torch

    torch.set_num_threads(1)
    watch_parent(parent_pid, period=1.0)
    with contextlib.suppress(Exception):
        _worker_runner(spec)


def _pool_task(task: EpisodeTask) -> dict:
    return _worker_runner(_SPEC).run(task)


def _ray_task(spec: tuple, task: EpisodeTask) -> dict:
    return _worker_runner(spec).run(task)


def _run_in_process(spec: tuple, tasks: list[EpisodeTask], agent) -> Iterator[dict]:
    runner = EpisodeRunner(*spec, agent=agent)
    try:
        with one_torch_thread():  # as in a worker: the same episodes for any --workers
            for task in tasks:
                yield runner.run(task)
    finally:
        runner.close()


def _run_pool(spec: tuple, tasks: list[EpisodeTask], workers: int) -> Iterator[dict]:
    return run_pool(tasks, workers, _pool_task, _init_worker, (spec, os.getpid()))


def _run_ray(spec: tuple, tasks: list[EpisodeTask], workers: int, address: str | None):
    ray = import_ray()
    started = not ray.is_initialized()
    if started and address:
        ray.init(address=address)
    elif started:
        ray.init()
    try:
        remote = ray.remote(num_cpus=1)(_ray_task)
        spec_ref = ray.put(spec)
        todo = iter(tasks)
        pending = [remote.remote(spec_ref, t) for t in take(todo, workers)]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
            pending += [remote.remote(spec_ref, t) for t in take(todo, len(done))]
    finally:
        if started:
            ray.shutdown()


def run_tasks(
    agent_name: str,
    agent_config: AgentConfig,
    env_config: EnvConfig,
    tasks: list[EpisodeTask],
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
    agent=None,
) -> Iterator[dict]:
    """Episode records of ``tasks``, in completion order (``agent``: a prebuilt agent for
    the in-process case; it is closed at the end)."""
    spec = (agent_name, agent_config, env_config)
    if not tasks:
        if agent is not None:
            agent.close()
        return iter(())
    if backend == "ray":
        if agent is not None:
            agent.close()
        return _run_ray(spec, tasks, workers, ray_address)
    if workers == 1:
        return _run_in_process(spec, tasks, agent)
    if agent is not None:
        agent.close()
    return _run_pool(spec, tasks, workers)


# ---------------------------------------------------------------------------- config & files
def code_version() -> dict:
    """``vreact.__version__`` plus the git commit (and whether tracked files differ from it)
    when the package is a git checkout; git fields are None otherwise."""
    pkg = Path(vreact.__file__).resolve().parent
    commit = dirty = None

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(pkg), *args], capture_output=True, text=True, timeout=20
        )

    try:
        if git("ls-files", "--error-unmatch", "__init__.py").returncode == 0:
            r = git("rev-parse", "HEAD")
            commit = r.stdout.strip() if r.returncode == 0 else None
            r = git("status", "--porcelain", "--untracked-files=no")
            dirty = bool(r.stdout.strip()) if r.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return {"vreact": vreact.__version__, "git_commit": commit, "git_dirty": dirty}


def run_config(
    agent: str,
    agent_config: AgentConfig,
    env_config: EnvConfig,
    episodes: int,
    repeats: int,
    seed: int,
) -> dict:
    """What defines a run's results (compared on resume), as plain JSON."""
    return jsonable(
        {
            "agent": agent,
            "agent_config": agent_config.record(),
            "env_config": dataclasses.asdict(env_config),
            "split": env_config.split,
            "episodes": episodes,
            "repeats": repeats,
            "seed": seed,
            "protocol": PROTOCOL,
        }
    )


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


_MISSING = "<missing>"


def config_diff(a: dict, b: dict, ignore: tuple[str, ...] = ("code_version",)) -> dict:
    """{dotted key: (value in a, value in b)} where two configs differ."""
    fa = _flatten({k: v for k, v in a.items() if k not in ignore})
    fb = _flatten({k: v for k, v in b.items() if k not in ignore})
    return {
        k: (fa.get(k, _MISSING), fb.get(k, _MISSING))
        for k in sorted(set(fa) | set(fb))
        if fa.get(k, _MISSING) != fb.get(k, _MISSING)
    }


def _check_existing(out: Path, config: dict) -> dict | None:
    """The saved config.json of ``out`` (None if there is none yet); raises if ``out``
    cannot be resumed with ``config``."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a directory")
    cfg_path, ep_path = out / CONFIG_FILE, out / EPISODES_FILE
    fresh = f"use a new --out, or delete {out} to start fresh"
    if not cfg_path.exists():
        if ep_path.exists():
            raise ValueError(
                f"{out} holds {EPISODES_FILE} but no {CONFIG_FILE}, so it cannot be resumed "
                f"safely; {fresh}"
            )
        return None
    try:
        saved = json.loads(cfg_path.read_text())
    except ValueError as e:
        raise ValueError(f"{cfg_path} is not valid JSON ({e}); {fresh}") from e
    if not isinstance(saved, dict):
        raise ValueError(f"{cfg_path} does not hold a config mapping; {fresh}")
    diff = config_diff(saved, config)
    if diff:
        shown = "; ".join(f"{k}: {a!r} there, {b!r} now" for k, (a, b) in diff.items())
        raise ValueError(
            f"{out} holds an evaluation with a different config, differing in "
            f"{', '.join(diff)} ({shown}); resuming would mix results: {fresh}"
        )
    return saved


def _parse_record(line: bytes) -> dict:
    rec = json.loads(line)
    if not (
        isinstance(rec, dict)
        and all(isinstance(rec.get(k), int) for k in ("repeat", "episode"))
        and "caught" in rec
    ):
        raise ValueError("not an episode record")
    return rec


def load_records(f, path: Path, episodes: int, repeats: int) -> list[dict]:
    """Records in the open episodes file ``f`` (binary, read/append). A last line cut short
    is dropped with a warning and the file truncated to its last whole line; damage before
    the last line, records out of range and duplicates raise or warn."""
    f.seek(0)
    data = f.read()
    chunks = data.split(b"\n")
    records: list[dict] = []
    seen: set[tuple[int, int]] = set()
    valid_end = offset = 0
    dropped = None
    for n, chunk in enumerate(chunks):
        start, offset = offset, offset + len(chunk) + 1
        if not chunk.strip():
            continue
        try:
            rec = _parse_record(chunk)
        except (ValueError, UnicodeDecodeError) as e:
            if any(c.strip() for c in chunks[n + 1 :]):
                raise ValueError(
                    f"{path}: line {n + 1} is not a valid episode record ({e}) and is not the "
                    "last line, so the file is damaged (not just cut short); fix or delete it"
                ) from e
            dropped = n + 1
            break
        key = (rec["repeat"], rec["episode"])
        if not (0 <= key[0] < repeats and 0 <= key[1] < episodes):
            raise ValueError(
                f"{path}: line {n + 1} is (repeat, episode) {key}, outside the configured "
                f"{repeats} repeats x {episodes} episodes; the file does not belong to this run"
            )
        if key in seen:
            warnings.warn(
                f"{path}: line {n + 1} repeats (repeat, episode) {key}; keeping the first",
                stacklevel=3,
            )
        else:
            seen.add(key)
            records.append(rec)
        valid_end = start + len(chunk)
    tail = data[valid_end:]
    if dropped is not None:
        warnings.warn(
            f"{path}: the last line ({dropped}) is cut short (the run was interrupted while "
            "writing it); dropped it, that episode will be run again",
            stacklevel=3,
        )
    if dropped is not None or (valid_end and not tail.startswith(b"\n")) or tail.strip():
        f.truncate(valid_end)
        if valid_end:
            f.write(b"\n")
        f.flush()
    return records


def _locked(path: Path):
    """``path`` opened for read + append, under an exclusive lock where the OS has one."""
    return exclusive_lock(
        path,
        f"another `vreact evaluate` is writing to {path.parent}; wait for it or use another --out",
    )


# ---------------------------------------------------------------------------- entry points
def evaluate(
    agent: str,
    agent_config: AgentConfig | None = None,
    env_config: EnvConfig | None = None,
    *,
    episodes: int = 100,
    repeats: int = 1,
    seed: int = 0,
    workers: int = 1,
    out: str | Path | None = None,
    backend: str = "process",
    ray_address: str | None = None,
    progress: bool = True,
) -> dict:
    """Evaluate ``agent`` and return the summary; with ``out``, write (or resume) the run
    there. All input is checked before any episode runs or any file is written."""
    episodes = check_int("episodes", episodes, 1)
    repeats = check_int("repeats", repeats, 1)
    workers = check_int("workers", workers, 1)
    seed = check_int("seed", seed, 0)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}")
    if ray_address is not None and backend != "ray":
        raise ValueError("a Ray address needs the ray backend (--backend ray)")
    if not isinstance(agent, str):
        raise ValueError(f"agent must be a name ({', '.join(AGENT_NAMES)}), got {agent!r}")
    agent_config = agent_config if agent_config is not None else default_config(agent, seed=seed)
    env_config = env_config if env_config is not None else EnvConfig(split="test")
    if not isinstance(agent_config, AgentConfig) or not isinstance(env_config, EnvConfig):
        raise ValueError("agent_config must be an AgentConfig and env_config an EnvConfig")
    prebuilt = make_agent(agent, agent_config, env_config)  # unknown names fail here
    try:
        if backend == "ray":
            import_ray()
        config = run_config(agent, agent_config, env_config, episodes, repeats, seed)
        version = code_version()
        saved = _check_existing(Path(out), config) if out is not None else None
    except BaseException:
        prebuilt.close()
        raise

    meta: dict[str, Any] = {"config": config, "code_version": version}
    if saved is not None:
        meta["code_version"] = saved.get("code_version")
    records: list[dict] = []
    try:
        with contextlib.ExitStack() as stack:
            f = None
            if out is not None:
                out = Path(out)
                out.mkdir(parents=True, exist_ok=True)
                if saved is None:
                    write_json(out / CONFIG_FILE, {**config, "code_version": version})
                f = stack.enter_context(_locked(out / EPISODES_FILE))
                records = load_records(f, out / EPISODES_FILE, episodes, repeats)
            done = {(r["repeat"], r["episode"]) for r in records}
            tasks = make_tasks(seed, episodes, repeats, env_config, skip=done)
            if (
                tasks
                and saved is not None
                and version_key(saved.get("code_version")) != (version_key(version))
            ):
                meta["code_version_resumed"] = version
                warnings.warn(
                    f"{out} was started with code version {saved.get('code_version')}, resumed "
                    f"with {version}: its records will mix code versions",
                    stacklevel=2,
                )
            stream = run_tasks(
                agent, agent_config, env_config, tasks, workers, backend, ray_address, prebuilt
            )
            prebuilt = None  # run_tasks owns (and closes) it now
            if hasattr(stream, "close"):  # stop the workers if anything below fails
                stack.callback(stream.close)
            bar = stack.enter_context(progress_bar(len(tasks), f"evaluate {agent}", progress))
            for rec in stream:
                if f is not None:
                    f.write((json.dumps(rec) + "\n").encode())
                    f.flush()
                records.append(rec)
                bar.update(1)
    finally:
        if prebuilt is not None:
            prebuilt.close()

    summary = summarize(records, **meta)
    summary["episodes_expected"] = episodes * repeats
    summary["complete"] = summary["episodes_done"] == episodes * repeats
    if out is not None:
        write_json(Path(out) / SUMMARY_FILE, summary)
    return summary


def format_summary(s: dict) -> str:
    c = s["config"]
    lo, hi = s["ci95"]
    lines = [
        f"{c['agent']} on {c['split']} (N={c['agent_config']['n_samples']}, "
        f"H={c['agent_config']['horizon']}): success {100 * s['success_rate']:.1f}% "
        f"± {100 * s['success_rate_std']:.1f} over {len(s['per_repeat'])} repeat(s), "
        f"95% CI [{100 * lo:.1f}, {100 * hi:.1f}], {s['episodes_done']} episodes",
        "by difficulty: "
        + ", ".join(
            f"{d} {100 * v['success_rate']:.1f}% (n={v['count']})"
            for d, v in s["per_difficulty"].items()
            if v["count"]
        ),
        "ends: " + ", ".join(f"{k} {100 * v:.1f}%" for k, v in s["termination_share"].items()),
    ]
    if s.get("mean_min_distance") is not None:
        lines.append(f"mean min drone-object distance: {s['mean_min_distance']:.3f} m")
    return "\n".join(lines)


def main(cfg: dict) -> dict:
    """``vreact evaluate``: cfg keys agent, out (required), split, episodes, repeats, seed,
    workers, backend, ray_address, progress; AgentConfig fields (n_samples, horizon, cost,
    sampler, height_offset, position_model, device); EnvConfig fields (image_size,
    camera_mode, mobility, movement_noise, categories, proprioception, launch_tau).
    None values take the defaults. Returns the summary."""
    cfg = {k: v for k, v in cfg.items() if k not in IGNORED_KEYS and v is not None}
    unknown = set(cfg) - set(EVAL_KEYS + AGENT_KEYS + ENV_KEYS)
    if unknown:
        raise ValueError(
            f"unknown evaluate options {sorted(unknown)}; allowed: "
            f"{sorted(EVAL_KEYS + AGENT_KEYS + ENV_KEYS)}"
        )
    for key in ("agent", "out"):
        if key not in cfg:
            raise ValueError(f"evaluate needs {key!r}")
    seed = check_int("seed", cfg.get("seed", 0), 0)
    agent_config = default_config(
        cfg["agent"], **{k: cfg[k] for k in AGENT_KEYS if k in cfg}, seed=seed
    )
    env_config = EnvConfig(
        split=cfg.get("split", "test"), **{k: cfg[k] for k in ENV_KEYS if k in cfg}
    )
    summary = evaluate(
        cfg["agent"],
        agent_config,
        env_config,
        episodes=cfg.get("episodes", 100),
        repeats=cfg.get("repeats", 1),
        seed=seed,
        workers=cfg.get("workers", 1),
        out=cfg["out"],
        backend=cfg.get("backend", "process"),
        ray_address=cfg.get("ray_address"),
        progress=cfg.get("progress", True),
    )
    print(format_summary(summary))
    print(f"wrote {Path(cfg['out']) / SUMMARY_FILE}")
    return summary
