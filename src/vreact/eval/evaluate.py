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
refused before anything is written, except more episodes or repeats: since an episode
depends only on (config, seed, r, i), a larger K or R extends the run (its records are the
first K x R of the larger run), and ``config.json`` then names the new counts; fewer are
refused (the records beyond them would stay in the summary).

**Lockstep batches.** ``batch_size`` B > 1 (default 8): each worker steps B episodes
together (:mod:`vreact.eval.batch`: B envs, one batched forecaster and sampler forward
per step), taking the tasks in chunks; the records are bit for bit those of B = 1
(row-exact batched forwards, :mod:`vreact.forecast.batch_exact`), so B is not part of the
config, like ``workers``.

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
import sys
from collections.abc import Iterable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from vreact import checks
from vreact.agents import AgentOptions, check_options, default_config, make_agent, registry
from vreact.agents.batch import CHUNKS_PER_WORKER, DEFAULT_BATCH_SIZE, check_batch_size
from vreact.agents.options import RUN_OPTIONS
from vreact.config import EnvConfig
from vreact.configs import from_dict
from vreact.eval import records
from vreact.eval.configs import EvaluateConfig
from vreact.eval.records import EpisodeTask, _distance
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
from vreact.log import note
from vreact.task.rules import MAX_STEPS
from vreact.task.splits import run_counts
from vreact.task.throws import sample_throw

__all__ = ["code_version", "config_diff", "episode_seeds", "evaluate", "main"]

PROTOCOL = 1  # version of the throw/seed derivation above (part of the config)
CONFIG_FILE, EPISODES_FILE, SUMMARY_FILE = "config.json", "episodes.jsonl", "summary.json"


# ---------------------------------------------------------------------------- episodes
DRAWS = ("seeded", "balanced")


def episode_throw(
    seed: int, episode: int, split: str, categories=None, draw: str = "seeded"
) -> dict:
    """Throw ``episode`` of a run with ``seed`` (the same in every repeat), as a dict.

    ``draw`` "seeded": ``sample_throw(default_rng([seed, episode]), split, categories)``,
    uniform over the categories, so a cell's categories are unbalanced (8 toasters and 37
    glass bottles among 500). "balanced": the same recipe with the category fixed to the
    ``episode % C``-th of the run's C categories, so K = 50 C throws hold exactly 50 of
    each (1,000 throws over all 20)."""
    if draw not in DRAWS:
        raise ValueError(f"--draw must be one of {', '.join(DRAWS)}, got {draw!r}")
    if draw == "balanced":
        from vreact.task.splits import resolve_categories

        cats = resolve_categories(categories)
        categories = (cats[episode % len(cats)],)
    return sample_throw(np.random.default_rng([seed, episode]), split, categories).to_dict()


def make_tasks(
    seed: int,
    episodes: int,
    repeats: int,
    env_config: EnvConfig,
    skip: Iterable[tuple[int, int]] = (),
    draw: str = "seeded",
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
                throws[i] = episode_throw(seed, i, env_config.split, env_config.categories, draw)
            tasks.append(EpisodeTask(r, i, throws[i], *episode_seeds(seed, r, i)))
    return tasks


class EpisodeRunner:
    """One env and one agent; :meth:`run` plays one episode and returns its record."""

    def __init__(
        self, agent_name: str, agent_config: AgentOptions, env_config: EnvConfig, agent=None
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
        return records.episode_record(task, info, min_distance, total_reward, agent)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.agent.close()
            self.env.close()


def _runner(spec: tuple):
    """The engine's worker factory: ``spec`` is (agent name, AgentOptions, EnvConfig,
    batch size): an EpisodeRunner (one episode per task) for a batch of 1, else a
    lockstep BatchRunner (a chunk of episodes per task)."""
    if len(spec) > 3 and spec[3] > 1:
        from vreact.eval.batch import BatchRunner

        return BatchRunner(*spec)
    return EpisodeRunner(*spec[:3])


def episode_job(
    agent_name: str, agent_config: AgentOptions, env_config: EnvConfig, batch_size: int = 1
) -> Job:
    """The evaluation as a job of the engine (:mod:`vreact.jobs.engine`): one runner per
    worker; a Ray task asks for a GPU when the planner runs on CUDA."""
    gpu = 1.0 if str(agent_config.device).startswith("cuda") else 0.0
    spec = (agent_name, agent_config, env_config) + ((batch_size,) if batch_size > 1 else ())
    return Job(f"evaluate {agent_name}", _runner, spec, num_gpus=gpu)


def run_episodes(
    agent_name: str,
    agent_config: AgentOptions,
    env_config: EnvConfig,
    tasks: list[EpisodeTask],
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
    agent=None,
    batch_size: int = 1,
) -> Iterator[dict]:
    """Episode records of ``tasks``, in completion order (``agent``: a prebuilt agent for
    the in-process case; it is closed at the end). ``batch_size`` B > 1: each worker
    steps B episodes in lockstep (:mod:`vreact.eval.batch`; the same records as B = 1),
    taking the tasks in chunks (records arrive a chunk at a time); never more than half a
    worker's share of the tasks (at least two chunks per worker)."""
    # at most a worker's share of the tasks over CHUNKS_PER_WORKER (journal commits)
    share = -(-len(tasks) // (max(1, workers) * CHUNKS_PER_WORKER))
    batch_size = min(batch_size, max(1, share))
    if batch_size > 1:
        from vreact.agents.batch import chunk_tasks

        if agent is not None:
            agent.close()
        job = episode_job(agent_name, agent_config, env_config, batch_size)
        chunks = chunk_tasks(tasks, batch_size, workers)
        stream = run_tasks(job, chunks, workers, backend, ray_address)

        def flat() -> Iterator[dict]:
            try:
                for chunk in stream:
                    yield from chunk
            finally:
                stream.close()

        return flat()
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
    agent_config: AgentOptions,
    env_config: EnvConfig,
    episodes: int,
    repeats: int,
    seed: int,
    draw: str = "seeded",
) -> dict:
    """What defines a run's results (compared on resume), as plain JSON (``draw`` only when
    not the default, so runs from before draws existed keep their config)."""
    cfg = {
        "agent": agent,
        "agent_config": agent_config.record(),
        "env_config": env_config.record(),
        "split": env_config.split,
        "episodes": episodes,
        "repeats": repeats,
        "seed": seed,
        "protocol": PROTOCOL,
    }
    if draw != "seeded":
        cfg["draw"] = draw
    return jsonable(cfg)


MODEL_KEYS = RUN_OPTIONS  # the options that name a model's run directory


def model_paths(agent_config: AgentOptions, out: str | Path | None) -> tuple:
    """(the config as config.json records it: model runs relative to ``out`` or
    ``checkpoints/NAME``; the config the agents load: the same runs, resolved)."""
    from vreact.jobs import read_json_dict
    from vreact.jobs.paths import load_path, record_path

    runs = {k: getattr(agent_config, k) for k in MODEL_KEYS if getattr(agent_config, k, None)}
    loaded = {k: str(load_path(v, Path.cwd()).resolve()) for k, v in runs.items()}
    if out is None:
        return agent_config, agent_config.replace(**loaded)
    recorded = {k: record_path(v, out) for k, v in loaded.items()}
    # a run recorded before paths were relative keeps its absolute ones (so it resumes)
    old = (read_json_dict(Path(out) / CONFIG_FILE) or {}).get("agent_config") or {}
    for k, v in loaded.items():
        if str(old.get(k, "")).startswith("/") and Path(old[k]).resolve() == Path(v):
            recorded[k] = old[k]
    return agent_config.replace(**recorded), agent_config.replace(**loaded)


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


GROWABLE = ("episodes", "repeats")  # counts a resume may raise (the module docstring)


def run_dir(out: str | Path, config: dict) -> RunDir:
    """The run directory of an evaluation (:class:`vreact.jobs.RunDir`); a resume may raise
    the counts of :data:`GROWABLE` (extending the run), never lower them."""
    return RunDir(
        out,
        config,
        job="vreact evaluate",
        what="an evaluation",
        growable=GROWABLE,
        normalize=normalized_config,
    )


def normalized_config(saved: dict) -> dict:
    """A saved evaluation config as this code writes it: an ``agent_config`` recorded
    before the agent registry (one shared set of fields for every agent) holds only the
    agent's own options (:func:`vreact.agents.registry.normalized_record`)."""
    from vreact.agents import registry

    agent, ac = saved.get("agent"), saved.get("agent_config")
    if agent in registry.names() and isinstance(ac, dict):
        try:
            saved = {**saved, "agent_config": registry.normalized_record(agent, ac)}
        except (TypeError, ValueError):
            pass  # the config diff names what differs
    return saved


# ---------------------------------------------------------------------------- entry points
def evaluate(
    agent: str,
    agent_config: AgentOptions | None = None,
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
    batch_size: int = DEFAULT_BATCH_SIZE,
    draw: str = "seeded",
    look: str | None = None,
) -> dict:
    """Evaluate ``agent`` and return the summary; with ``out``, write (or resume) the run
    there. All input is checked before any episode runs or any file is written.
    ``batch_size``: episodes each worker steps in lockstep (:mod:`vreact.eval.batch`); the
    records do not depend on it (nor on ``workers``), so it is not part of the config.
    ``look``: the kind of the look record a finished run on test writes
    (:func:`vreact.eval.looks.log_look`; "benchmark": the run's folder only)."""
    split = env_config.split if isinstance(env_config, EnvConfig) else "test"
    episodes, repeats, workers, seed = run_counts(split, episodes, repeats, workers, seed)
    batch_size = check_batch_size(batch_size)
    check_backend(backend, ray_address)
    if not isinstance(agent, str):
        raise ValueError(f"agent must be a name ({', '.join(registry.names())}), got {agent!r}")
    agent_config = agent_config if agent_config is not None else default_config(agent, seed=seed)
    env_config = env_config if env_config is not None else EnvConfig(split="test")
    if not isinstance(agent_config, AgentOptions) or not isinstance(env_config, EnvConfig):
        raise ValueError("agent_config must be an AgentOptions and env_config an EnvConfig")
    # records: model runs relative to out (or checkpoints/NAME); the agents load them resolved
    recorded, agent_config = model_paths(agent_config, out)
    prebuilt = make_agent(agent, agent_config, env_config)  # unknown names fail here
    try:
        check_backend(backend, ray_address, connect=True)
        config = run_config(agent, recorded, env_config, episodes, repeats, seed, draw)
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
                stack.enter_context(run.open())  # a raised count is saved here
                records = run.load_journal(partial(_record_key, episodes, repeats))
            done = {(r["repeat"], r["episode"]) for r in records}
            tasks = make_tasks(seed, episodes, repeats, env_config, skip=done, draw=draw)
            if done and progress:
                left = f"{len(tasks)} to play" if tasks else "finished before, nothing to play"
                print(
                    f"resuming {out}: {len(done)} of {episodes * repeats} episodes "
                    f"recorded, {left}",
                    file=sys.stderr,
                )
            if tasks and run is not None and run.warn_if_mixed():
                meta["code_version_resumed"] = run.version
            stream = run_episodes(
                agent,
                agent_config,
                env_config,
                tasks,
                workers,
                backend,
                ray_address,
                prebuilt,
                batch_size=batch_size,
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

    from vreact.jobs.kernels import kernel_set, versions

    summary = summarize(records, **meta)
    summary["kernels"] = kernel_set()  # the float kernels: exact replay needs the same set
    summary["versions"] = versions()  # mujoco, numpy, torch: a record of another is stale
    summary["episodes_expected"] = episodes * repeats
    summary["complete"] = summary["episodes_done"] == episodes * repeats
    if out is not None:
        write_json(Path(out) / SUMMARY_FILE, summary)
    from vreact.eval.looks import log_look

    log_look(summary, records, out, look)  # a finished run on test is a look (eval/looks.py)
    return summary


def format_summary(s: dict) -> str:
    c = s["config"]
    lo, hi = s["ci95"]
    lines = [
        f"{c['agent']} on {c['split']} (N={c['agent_config'].get('n_samples', '-')}, "
        f"H={c['agent_config'].get('horizon', '-')}): success {100 * s['success_rate']:.1f}% "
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


def main(cfg: dict | EvaluateConfig) -> dict:
    """``vreact evaluate``: ``cfg`` an :class:`~vreact.eval.configs.EvaluateConfig` or a dict
    of its fields (agent and out required; None values take the defaults: the agent's
    planner settings, the env's, and the frame size its model's checkpoint records).
    Returns the summary."""
    from vreact.agents.models import image_size_for, model_runs

    c = from_dict(EvaluateConfig, cfg, "evaluate")  # validates the counts and sizes
    seed = c.seed
    checks.out_dir(c.out, create=False)
    agent_config = default_config(c.agent, **c.agent_overrides(), seed=seed)
    check_options(c.agent, agent_config)  # before anything is written
    env = c.env_overrides()
    image_size = image_size_for(c.image_size, model_runs(c.agent, agent_config))
    if image_size is not None:
        env["image_size"] = image_size
    env_config = EnvConfig(split=c.split, **env)
    summary = evaluate(
        c.agent,
        agent_config,
        env_config,
        episodes=c.episodes,
        repeats=c.repeats,
        seed=seed,
        workers=c.workers,
        out=c.out,
        backend=c.backend,
        ray_address=c.ray_address,
        progress=c.progress,
        batch_size=c.batch_size if c.batch_size is not None else DEFAULT_BATCH_SIZE,
        draw=c.draw,
    )
    print(format_summary(summary))
    note(f"wrote {Path(c.out) / SUMMARY_FILE}")
    return summary
