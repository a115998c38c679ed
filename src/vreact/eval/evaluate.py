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
'vreact[ray]'``) and every node needs vreact installed. Output,
resume and refusal are the run directory's (:class:`vreact.jobs.RunDir`); the backends
are the job engine's (:mod:`vreact.jobs.engine`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from vreact import checks
from vreact.agents import AGENT_NAMES, AgentConfig, default_config, make_agent
from vreact.config import EnvConfig
from vreact.eval.stats import summarize
from vreact.jobs import (
    ForeignRecordError,
    Job,
    RunDir,
    check_backend,
    code_version,
    config_diff,
    episode_seeds,
    jsonable,
    run_tasks,
    write_json,
)
from vreact.jobs import progress as progress_bar
from vreact.task.rules import MAX_STEPS
from vreact.task.splits import run_counts
from vreact.task.throws import sample_throw

__all__ = ["code_version", "config_diff", "episode_seeds", "evaluate", "main"]

PROTOCOL = 1  # version of the throw/seed derivation above (part of the config)
CONFIG_FILE, EPISODES_FILE, SUMMARY_FILE = "config.json", "episodes.jsonl", "summary.json"

EVAL_KEYS = ("agent", "split", "episodes", "repeats", "seed", "workers", "out", "backend")
EVAL_KEYS += ("ray_address", "progress")
AGENT_KEYS = ("n_samples", "horizon", "cost", "sampler", "height_offset", "position_model")
AGENT_KEYS += ("device", "forecaster", "sampler_run", "model", "policy_samples")
AGENT_KEYS += ("iterations", "time_weight", "fit_window", "long_head", "uncertainty_weight")
AGENT_KEYS += ("camera_aim",)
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


def _runner(spec: tuple) -> EpisodeRunner:
    """The engine's worker factory: ``spec`` is (agent name, AgentConfig, EnvConfig)."""
    return EpisodeRunner(*spec)


def episode_job(agent_name: str, agent_config: AgentConfig, env_config: EnvConfig) -> Job:
    """The evaluation as a job of the engine (:mod:`vreact.jobs.engine`): one runner per
    worker; a Ray task asks for a GPU when the planner runs on CUDA."""
    gpu = 1.0 if str(agent_config.device).startswith("cuda") else 0.0
    return Job(
        f"evaluate {agent_name}", _runner, (agent_name, agent_config, env_config), num_gpus=gpu
    )


def run_episodes(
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
    job = episode_job(agent_name, agent_config, env_config)
    prebuilt = None
    if agent is not None:
        if backend == "process" and min(workers, len(tasks)) == 1:
            prebuilt = EpisodeRunner(*job.spec, agent=agent)
        else:
            agent.close()
    return run_tasks(job, tasks, workers, backend, ray_address, prebuilt)


# ---------------------------------------------------------------------------- config & files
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


def _record_key(episodes: int, repeats: int, rec: dict) -> tuple[int, int]:
    """(repeat, episode) of a journal line; raises for a line of no or another run."""
    if not (all(isinstance(rec.get(k), int) for k in ("repeat", "episode")) and "caught" in rec):
        raise ValueError("not an episode record")
    key = (rec["repeat"], rec["episode"])
    if not (0 <= key[0] < repeats and 0 <= key[1] < episodes):
        raise ForeignRecordError(
            f"is (repeat, episode) {key}, outside the configured {repeats} repeats x "
            f"{episodes} episodes; the file does not belong to this run"
        )
    return key


def run_dir(out: str | Path, config: dict) -> RunDir:
    """The run directory of an evaluation (:class:`vreact.jobs.RunDir`)."""
    return RunDir(out, config, job="vreact evaluate", what="an evaluation")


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
    split = env_config.split if isinstance(env_config, EnvConfig) else "test"
    episodes, repeats, workers, seed = run_counts(split, episodes, repeats, workers, seed)
    check_backend(backend, ray_address)
    if not isinstance(agent, str):
        raise ValueError(f"agent must be a name ({', '.join(AGENT_NAMES)}), got {agent!r}")
    agent_config = agent_config if agent_config is not None else default_config(agent, seed=seed)
    env_config = env_config if env_config is not None else EnvConfig(split="test")
    if not isinstance(agent_config, AgentConfig) or not isinstance(env_config, EnvConfig):
        raise ValueError("agent_config must be an AgentConfig and env_config an EnvConfig")
    prebuilt = make_agent(agent, agent_config, env_config)  # unknown names fail here
    try:
        check_backend(backend, ray_address, connect=True)
        config = run_config(agent, agent_config, env_config, episodes, repeats, seed)
        run = run_dir(out, config) if out is not None else None
        if run is not None:
            run.check()
    except BaseException:
        prebuilt.close()
        raise

    meta: dict[str, Any] = {
        "config": config,
        "code_version": run.saved_version if run is not None else code_version(),
    }
    records: list[dict] = []
    try:
        with contextlib.ExitStack() as stack:
            if run is not None:
                stack.enter_context(run.open())
                records = run.load_journal(partial(_record_key, episodes, repeats))
            done = {(r["repeat"], r["episode"]) for r in records}
            tasks = make_tasks(seed, episodes, repeats, env_config, skip=done)
            if tasks and run is not None and run.warn_if_mixed():
                meta["code_version_resumed"] = run.version
            stream = run_episodes(
                agent, agent_config, env_config, tasks, workers, backend, ray_address, prebuilt
            )
            prebuilt = None  # run_episodes owns (and closes) it now
            stack.callback(stream.close)  # stop the workers if anything below fails
            bar = stack.enter_context(progress_bar(len(tasks), f"evaluate {agent}", progress))
            for rec in stream:
                if run is not None:
                    run.append(rec)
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
    seed = checks.count(cfg.get("seed", 0), "--seed", 0)
    run_counts(cfg.get("split", "test"), cfg.get("episodes", 100), cfg.get("repeats", 1))
    checks.out_dir(cfg["out"], create=False)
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
