"""``vreact train modelfree``: the model-free baseline, A2C (synchronous A3C) or PPO from
pixels with stable-baselines3.

Reads top to bottom: config -> features extractor (the forecaster's backbone over the 3
stacked ego frames) -> vectorized envs -> SB3 algorithm -> learn in chunks of
``checkpoint_every`` env steps, each followed by a checkpoint (resume from it after an
interruption) and one learning-curve row -> summary and ``curve.png``.

The policy sees ``obs["frames"]`` only (no privileged state), as the paper's A3C baseline:
backbone -> 256 features (ReLU) -> a linear Gaussian policy over the 5 actions and a linear
value (the classic A3C head, ``net_arch=[]``), one backbone shared by both.

Presets: ``cpu``: the small CNN at 64 px, 2 envs (``SubprocVecEnv``, spawn), 300K env steps
(about 40-45 minutes at the 110-130 env steps/s measured for A2C with 2 spawned envs on 2
busy CPU cores, OMP_NUM_THREADS=1; one step is one ego frame). ``paper``: MobileNetV2 at
300 px, 16 envs, 12M env steps (the paper's ~12M frames).

Algorithms (SB3 defaults unless noted): ``a2c``: RMSprop (alpha 0.99, eps 1e-5), lr 7e-4,
n_steps 5, gamma 0.99, gae_lambda 1 (plain n-step returns, as A3C), entropy 0.01 (A3C;
SB3's default is 0; also used for ppo), value 0.5, gradient-norm clip 0.5 (SB3's and the
RL Zoo's A2C value; A3C implementations that clip at 40, e.g. universe-starter-agent, do
so on gradients summed, not averaged, over the rollout, which is not comparable). ``ppo``:
Adam, lr 2.5e-4, n_steps 128, 4 epochs over 4 minibatches, gae_lambda 0.95 (the Atari PPO
settings), clip 0.2 (SB3's default).

Normalization: the backbones use BatchNorm, which in RL makes the rollout policy (running
statistics) differ from the one being updated (batch statistics of one small rollout).
``norm="group"`` (default) swaps every BatchNorm2d for a GroupNorm (8 groups), the same
function in rollouts and updates; ``norm="batch"`` keeps the backbone as it is.

Run directory: ``config.json`` (this config), ``policy.safetensors`` (policy weights),
``state.pt`` (the checkpoint, loaded with ``weights_only=True``), ``progress.json``
(env steps, episodes, seconds, the recent episodes), ``curve.jsonl`` (one row per chunk:
frames, success rate and mean episode reward over the last 100 episodes), ``tb/``
(TensorBoard: SB3's own scalars plus ``catch/success_rate`` and ``catch/ep_reward``),
``summary.json`` and ``curve.png`` at the end. Nothing is pickled: SB3's zip format is not
used; :func:`vreact.modelfree.policy.load_policy` rebuilds the network from ``config.json``.

Resume: re-running with the same ``out`` rebuilds the model, loads the weights and the
optimizer state, sets ``num_timesteps`` and continues to ``total_timesteps`` (which, with
``checkpoint_every``, ``device`` and ``start_method``, may change between runs; any other
change is refused). The checkpoint is one ``state.pt`` (weights, optimizer state, progress,
curve rows; committed by an atomic rename, see :mod:`vreact.train.state`); the other files
are rewritten from it. Every chunk, in an uninterrupted run as in a resumed one, starts
with every RNG seeded from ``seed`` plus the steps done and fresh episodes in all envs, so
a resumed run repeats an uninterrupted one exactly and at most one chunk of work is lost.
Training stops at the first rollout boundary (``n_steps * n_envs`` env steps) at or past
``total_timesteps``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections import deque
from functools import partial
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from vreact.checks import HASH_KEY, record_hash
from vreact.config import EnvConfig
from vreact.configs import RunOn, arg, check_keys, field_names
from vreact.configs.base import CLI_KEYS
from vreact.jobs import RunDir
from vreact.modelfree.policy import (
    CONFIG,
    CURVE,
    CURVE_PNG,
    OPTIMIZER,
    PROGRESS,
    RESUMABLE_KEYS,
    SUMMARY,
    WEIGHTS,
    WINDOW,
    ModelFreeConfig,
    _load_weights,
    build_policy,
    env_config,
    policy_kwargs,
)
from vreact.train.remote import run_training
from vreact.train.state import STATE, read_state, write_rows, write_state


def _make_env(env_cfg: EnvConfig):
    from vreact.env import DroneCatchEnv

    return DroneCatchEnv(config=env_cfg)


def make_vec_env(cfg: ModelFreeConfig):
    """``n_envs`` envs (in-process for 1, else one ``SubprocVecEnv`` process each) in a
    ``VecMonitor``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    fns = [partial(_make_env, env_config(cfg)) for _ in range(cfg.n_envs)]
    if cfg.n_envs == 1:
        venv = DummyVecEnv(fns)
    else:
        venv = SubprocVecEnv(fns, start_method=cfg.start_method)
    return VecMonitor(venv)


def build_model(cfg: ModelFreeConfig, venv, seed: int | None = None):
    """The SB3 algorithm of ``cfg`` on ``venv`` (seeded with ``seed``, default cfg.seed)."""
    from stable_baselines3 import A2C, PPO

    common = dict(
        learning_rate=float(cfg.learning_rate),
        n_steps=cfg.n_steps,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        ent_coef=cfg.ent_coef,
        vf_coef=cfg.vf_coef,
        max_grad_norm=cfg.max_grad_norm,
        policy_kwargs=policy_kwargs(cfg),
        seed=cfg.seed if seed is None else seed,
        device=cfg.device,
        verbose=0,
    )
    if cfg.algo == "a2c":
        return A2C("MultiInputPolicy", venv, **common)
    return PPO("MultiInputPolicy", venv, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs, **common)


# ---------------------------------------------------------------------------- checkpoints
def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2))
    tmp.replace(path)


def save_checkpoint(model, run: Path, progress: dict, rows: list[dict] | None = None) -> None:
    """Commit ``state.pt`` (weights, optimizer state, progress record, curve rows: one
    atomic rename), then write what derives from it: ``policy.safetensors`` (its sha256 in
    ``config.json``), ``progress.json`` and ``curve.jsonl``."""
    write_state(
        run / STATE,
        {
            "policy": model.policy.state_dict(),
            "optimizer": model.policy.optimizer.state_dict(),
            "progress": json.dumps(progress),
            "curve": json.dumps(rows or []),
        },
    )
    _write_derived(model.policy, run, progress, rows)


def _write_derived(policy, run: Path, progress: dict, rows: list[dict] | None) -> None:
    from safetensors.torch import save_model

    tmp = run / f".{WEIGHTS}.tmp"
    save_model(policy, str(tmp), metadata={"num_timesteps": str(progress["num_timesteps"])})
    tmp.replace(run / WEIGHTS)
    cfg = json.loads((run / CONFIG).read_text())
    _write_json(run / CONFIG, record_hash(cfg, run / WEIGHTS))
    _write_json(run / PROGRESS, progress)
    if rows is not None:
        write_rows(run / CURVE, rows)


def _read_progress(run: Path) -> dict | None:
    """The last checkpoint's progress record, or None when the run has none yet."""
    path = run / PROGRESS
    if not path.exists():
        return None
    try:
        progress = json.loads(path.read_text())
        int(progress["num_timesteps"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ValueError(
            f"corrupt {path}: {e}; delete {run} (or use another --out) to start fresh"
        ) from e
    return progress


def restore_checkpoint(model, run: Path) -> dict:
    """Load the run's last checkpoint into ``model`` (weights, optimizer, num_timesteps);
    returns the saved progress record (with the committed curve rows under ``curve``)."""
    if (run / STATE).is_file():
        st = read_state(run / STATE, ("policy", "optimizer", "progress", "curve"))
        model.policy.load_state_dict(st["policy"])
        model.policy.optimizer.load_state_dict(st["optimizer"])
        progress = json.loads(st["progress"])
        rows = json.loads(st["curve"])
        model.num_timesteps = int(progress["num_timesteps"])
        _write_derived(model.policy, run, progress, rows)  # a kill may have cut them
        return {**progress, "curve": rows}
    progress = _read_progress(run)
    if progress is None:
        raise FileNotFoundError(f"no checkpoint in {run}: {run / PROGRESS} is missing")
    steps = int(progress["num_timesteps"])
    _load_weights(model.policy, run / WEIGHTS, device=str(model.device))
    opt_path = run / OPTIMIZER
    if not opt_path.is_file():
        raise FileNotFoundError(
            f"optimizer state missing: {opt_path}; delete {run} (or use another --out) to "
            "start fresh"
        )
    try:
        state = torch.load(opt_path, map_location=model.device, weights_only=True)
        model.policy.optimizer.load_state_dict(state)
    except Exception as e:  # noqa: BLE001 - any unreadable state is reported the same way
        raise ValueError(
            f"corrupt optimizer state {opt_path}: {e}; delete {run} to start fresh"
        ) from e
    model.num_timesteps = steps
    return progress


def _read_committed(run: Path) -> dict | None:
    """The last commit's progress record (``state.pt``; else an older run's
    ``progress.json``), or None when the run has none yet."""
    if (run / STATE).is_file():
        st = read_state(run / STATE, ("policy", "optimizer", "progress", "curve"))
        return {**json.loads(st["progress"]), "curve": json.loads(st["curve"])}
    return _read_progress(run)


def _fresh_start(model, seed: int) -> None:
    """Seed every RNG from ``seed`` and start fresh episodes in all envs."""
    model.set_random_seed(seed)
    model._last_obs = model.env.reset()
    model._last_episode_starts = np.ones((model.env.num_envs,), dtype=bool)


def _check_config(run: Path, cfg: ModelFreeConfig) -> None:
    """The run directory's refusal (:class:`vreact.jobs.RunDir`) of another config;
    :data:`RESUMABLE_KEYS` may change on resume; the weights' hash is no
    part of the config."""
    RunDir(
        run,
        json.loads(json.dumps(cfg.to_dict())),
        job="vreact train modelfree",
        what="a model-free run",
        config_file=CONFIG,
        journal=CURVE,
        ignore=(*RESUMABLE_KEYS, HASH_KEY),
    ).check()


def _read_curve(run: Path) -> list[dict]:
    path = run / CURVE
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line torn by an interruption
    return rows


def _sync_curve(run: Path, progress: dict | None) -> list[dict]:
    """Keep the curve rows up to the checkpoint (one per step count) and restore the
    checkpoint's own row if an interruption lost it."""
    steps = int(progress["num_timesteps"]) if progress else 0
    by_step: dict[int, dict] = {}
    for row in _read_curve(run):
        n = int(row.get("num_timesteps", -1))
        if 0 < n <= steps:
            by_step[n] = row
    if progress and progress.get("curve_row") and steps not in by_step:
        by_step[steps] = progress["curve_row"]
    rows = [by_step[k] for k in sorted(by_step)]
    tmp = run / f".{CURVE}.tmp"
    tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
    tmp.replace(run / CURVE)
    return rows


# ---------------------------------------------------------------------------- training
class CatchCallback(BaseCallback):
    """Collects finished episodes (``caught``, episode reward from VecMonitor) and drives
    the progress bar; logs the success rate and reward to TensorBoard."""

    def __init__(self, recent: list | None = None, episodes: int = 0, bar=None):
        super().__init__()
        self.recent: deque = deque(recent or [], maxlen=WINDOW)  # (caught, reward)
        self.episodes = episodes
        self.chunk: list[tuple[bool, float]] = []
        self.bar = bar

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for info, done in zip(infos, dones, strict=True):
            if done and "episode" in info:
                ep = (bool(info.get("caught", False)), float(info["episode"]["r"]))
                self.recent.append(ep)
                self.chunk.append(ep)
                self.episodes += 1
        if self.chunk and any(dones):
            rate, reward = self.stats()
            self.logger.record("catch/success_rate", rate)
            self.logger.record("catch/ep_reward", reward)
        if self.bar is not None:
            self.bar.update(len(dones))
        return True

    def stats(self) -> tuple[float | None, float | None]:
        if not self.recent:
            return None, None
        caught, reward = zip(*self.recent, strict=True)
        return float(np.mean(caught)), float(np.mean(reward))


def _plot_curve(rows: list[dict], path: Path, algo: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [(r["frames"], r["success_rate"]) for r in rows if r.get("success_rate") is not None]
    chunk = [(r["frames"], r.get("chunk_success_rate")) for r in rows]
    chunk = [(x, y) for x, y in chunk if y is not None]
    fig, ax = plt.subplots(figsize=(6, 4))
    if pts:
        x, y = zip(*pts, strict=True)
        ax.plot(x, np.asarray(y) * 100, marker="o" if len(pts) < 30 else None, label="last 100")
    if chunk:
        x, y = zip(*chunk, strict=True)
        ax.plot(x, np.asarray(y) * 100, ls="--", label="episodes of each chunk")
        ax.legend()
    pts = pts + chunk
    ax.set_xlabel("frames (env steps)")
    ax.set_ylabel("training success rate (%)")
    top = max([5.0] + [100 * y for _, y in pts])  # low rates stay readable
    ax.set_ylim(0, min(100.0, 1.2 * top))
    ax.grid(alpha=0.3)
    ax.set_title(f"model-free baseline ({algo.upper()})")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def train(cfg: ModelFreeConfig, progress: bool = True) -> dict:
    """Train (or resume) the run in ``cfg.out``; returns the summary."""
    from stable_baselines3.common.logger import configure

    run = Path(cfg.out)
    run.mkdir(parents=True, exist_ok=True)
    _check_config(run, cfg)
    if cfg.checkpoint_every < 10 * 50 * cfg.n_envs:  # 50: the steps of an episode
        import warnings

        warnings.warn(
            f"checkpoint_every {cfg.checkpoint_every} is short: every chunk starts fresh "
            "episodes (what makes a resume exact), so chunks of a few episodes cut many "
            f"short; prefer >= {10 * 50 * cfg.n_envs} env steps",
            stacklevel=2,
        )
    _write_json(run / CONFIG, cfg.to_dict())
    saved = _read_committed(run)
    start = int(saved["num_timesteps"]) if saved else 0
    rows = saved["curve"] if saved and "curve" in saved else _sync_curve(run, saved)
    prior_seconds = float(saved.get("seconds", 0.0)) if saved else 0.0

    t0 = time.time()
    venv = make_vec_env(cfg)
    bar = None
    try:
        # a resumed run reseeds from the steps done, so it does not replay the same throws
        model = build_model(cfg, venv, seed=cfg.seed + start)
        if saved:
            restore_checkpoint(model, run)
            saved.pop("curve", None)
        model.set_logger(configure(str(run / "tb"), ["tensorboard"]))
        bar = tqdm(
            total=cfg.total_timesteps,
            initial=min(start, cfg.total_timesteps),
            disable=not progress,
            desc=f"train modelfree ({cfg.algo})",
            unit="step",
        )
        cb = CatchCallback(
            recent=[tuple(e) for e in saved.get("recent", [])] if saved else None,
            episodes=int(saved.get("episodes", 0)) if saved else 0,
            bar=bar,
        )
        # SB3 dumps its rollout/time scalars every log_interval updates of one learn() call
        updates = max(1, cfg.checkpoint_every // (cfg.n_steps * cfg.n_envs))
        log_interval = min(100, updates) if cfg.algo == "a2c" else 1
        while model.num_timesteps < cfg.total_timesteps:
            chunk = min(cfg.checkpoint_every, cfg.total_timesteps - model.num_timesteps)
            cb.chunk = []
            # every chunk starts as a resumed run does: RNGs seeded from the steps done,
            # fresh episodes; so a resumed run repeats an uninterrupted one exactly
            _fresh_start(model, cfg.seed + int(model.num_timesteps))
            model.learn(
                chunk,
                callback=cb,
                reset_num_timesteps=False,
                log_interval=log_interval,
                progress_bar=False,
            )
            rate, reward = cb.stats()
            chunk_rate = float(np.mean([c for c, _ in cb.chunk])) if cb.chunk else None
            seconds = prior_seconds + time.time() - t0
            row = {
                "num_timesteps": int(model.num_timesteps),
                "frames": int(model.num_timesteps),
                "episodes": cb.episodes,
                "chunk_episodes": len(cb.chunk),
                "success_rate": rate,
                "chunk_success_rate": chunk_rate,
                "mean_reward": reward,
                "seconds": seconds,
            }
            record = {
                "num_timesteps": int(model.num_timesteps),
                "episodes": cb.episodes,
                "seconds": seconds,
                "recent": [list(e) for e in cb.recent],
                "curve_row": row,
            }
            rows.append(row)
            save_checkpoint(model, run, record, rows)
            model.logger.dump(model.num_timesteps)
            bar.set_postfix(success=f"{rate:.1%}" if rate is not None else "-")
        final_steps = int(model.num_timesteps)
        recent = cb.stats()
        episodes = cb.episodes
    finally:
        if bar is not None:
            bar.close()
        venv.close()
    this_steps = final_steps - start
    wall = time.time() - t0
    summary = {
        "algo": cfg.algo,
        "preset": cfg.preset,
        "num_timesteps": final_steps,
        "frames": final_steps,
        "episodes": episodes,
        "success_rate": recent[0],
        "mean_reward": recent[1],
        "window": WINDOW,
        "resumed_from": start,
        "seconds": prior_seconds + wall,
        "steps_per_second": this_steps / wall if this_steps > 0 else None,
        "curve_rows": len(rows),
    }
    _write_json(run / SUMMARY, summary)
    _plot_curve(rows, run / CURVE_PNG, cfg.algo)
    return summary


# ---------------------------------------------------------------------------- loading
def init_run(cfg: ModelFreeConfig) -> Path:
    """Write an untrained run (``config.json`` and freshly initialised
    ``policy.safetensors``, no env needed) to ``cfg.out``: a loadable placeholder for
    tests and smoke checks. ``train`` on it starts from scratch."""
    from safetensors.torch import save_model

    run = Path(cfg.out)
    run.mkdir(parents=True, exist_ok=True)
    _check_config(run, cfg)
    _write_json(run / CONFIG, cfg.to_dict())
    torch.manual_seed(cfg.seed)
    save_model(build_policy(cfg), str(run / WEIGHTS), metadata={"num_timesteps": "0"})
    return run


@dataclasses.dataclass(frozen=True)
class Progress:
    """Whether training shows a progress bar (not part of the config)."""

    progress: bool = arg(True, flag="--no-progress")


def main(cfg: dict | ModelFreeConfig) -> dict:
    """``vreact train modelfree``; ``cfg``: a :class:`ModelFreeConfig`, or a dict of its
    fields (``preset``'s values fill the ones not given; None: the preset's) plus
    ``progress``, ``backend`` and ``ray_address``."""
    if isinstance(cfg, ModelFreeConfig):
        cfg = cfg.to_dict()
    cfg = {k: v for k, v in dict(cfg).items() if v is not None and k not in CLI_KEYS}
    preset = cfg.pop("preset", "cpu") or "cpu"
    show = bool(cfg.pop("progress", True))
    run_on = RunOn.pop(cfg)
    backend, ray_address = run_on.backend, run_on.ray_address
    check_keys(cfg, set(field_names(ModelFreeConfig)) - {"preset"}, "model-free training")
    if not cfg.get("out"):
        raise ValueError("train modelfree needs --out (the run directory)")
    mcfg = ModelFreeConfig.for_preset(preset, **cfg)
    procs = mcfg.n_envs if mcfg.n_envs > 1 else 0  # SubprocVecEnv's env processes
    summary = run_training(train, (mcfg, show), backend, ray_address, procs, mcfg.device)
    print(json.dumps(summary))
    return summary
