"""``vreact train sampler``: the learned action sampler, trained with actor-critic.

Reads top to bottom: frozen forecaster -> policy (plan.learned_sampler) -> a persistent pool
of rollout workers (each: envs + ``ours-full`` agents + teacher planners, playing groups of
:data:`LOCKSTEP` episodes in lockstep with one batched forecaster forward per step) -> per
update, ``episodes_per_update`` train-split episodes with the current weights -> returns
(gamma-discounted reward R = 1{success} - 0.01 * distance per step, the env's reward) ->
loss = policy gradient with advantage (R - V) + value loss + entropy bonus (+ imitation)
-> Adam, gradient clipping -> checkpoint every update (resume continues at the next
update, with the same episodes an uninterrupted run would have drawn) -> validation success
on the val split every ``val_every`` updates, best checkpoint kept as
``sampler.safetensors`` (``last.safetensors`` is the latest).

The executed action is the MPC's pick among the N sampled sequences; its log-density under
the sampler's mixture is what the policy gradient raises or lowers. ``imitation_weight``
adds the negative log-likelihood of a teacher's first action under the policy (the uniform
MPC with ``teacher_samples`` sequences on the same forecast): the teacher knows nothing
the agent does not (same forecast, same drone state), it only searches harder, so the
sampler learns where a large search would look. The paper preset uses the release's
constants without it; the cpu preset uses it (see docs/results.md).
"""

from __future__ import annotations

import contextlib
import json
import time
from dataclasses import MISSING, asdict
from pathlib import Path

import numpy as np
import torch

from vreact.configs import RunOn, check_keys, field_names
from vreact.jobs import Job, Pool, RunDir, check_backend, jsonable, one_torch_thread, write_json
from vreact.train.sampler_config import (  # re-exported
    LOCKSTEP,
    SamplerTrainConfig,
    lockstep,
)
from vreact.train.state import (
    STATE,
    read_json,
    read_state,
    rng_state,
    set_rng_state,
    write_rows,
    write_state,
)

STATE_KEYS = ("policy", "optimizer", "update", "best", "rng", "log")


# ---------------------------------------------------------------------------- rollouts
class Rollouts:
    """The rollout worker of the job engine (:mod:`vreact.jobs.engine`): per split envs,
    ``ours-full`` agents (sharing one forecaster and one policy) and teacher planners,
    built on first use; :meth:`run` plays one episode (a task tuple) or a lockstep group
    of them (a list of task tuples, see :func:`rollout_group`). Built without touching the
    caller's torch RNG (an in-process worker must leave the trainer's random stream as a
    worker process would)."""

    def __init__(self, cfg_dict: dict):
        self.cfg = SamplerTrainConfig(**cfg_dict)
        self._state: dict = {}

    def state(self, split: str):
        return self.states(split, 1)[0]

    def states(self, split: str, n: int) -> list:
        """``n`` (env, agent, teacher) slots of ``split``."""
        slots = self._state.setdefault(split, [])
        while len(slots) < n:
            with torch.random.fork_rng():
                shared = (slots[0][1].net, slots[0][1].sampler.policy) if slots else None
                slots.append(_build_state(self.cfg, split, shared))
        return slots[:n]

    def run(self, task: tuple | list) -> dict | list[dict]:
        if isinstance(task, list):
            return rollout_group(self, task)
        return _rollout(self, task)

    def close(self) -> None:
        for slots in self._state.values():
            for env, *_ in slots:
                env.close()
        self._state.clear()


def rollout_job(cfg: SamplerTrainConfig) -> Job:
    return Job("sampler rollouts", Rollouts, asdict(cfg))


def _build_state(cfg: SamplerTrainConfig, split: str, shared: tuple | None = None):
    """An env, agent and teacher for ``split``; ``shared``: the (forecaster, policy) of
    another slot, used instead of loading new ones."""
    from vreact.agents.learned import ours_full
    from vreact.agents.zoo.learned import OursFullConfig
    from vreact.env import DroneCatchEnv
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.forecast.inference import inference_form
    from vreact.plan.learned_sampler import SamplerPolicy
    from vreact.plan.mpc import MPC
    from vreact.plan.samplers import UniformSampler

    env_cfg = cfg.env_config(split)
    if shared is None:
        # as the agents run it, on the rollouts' device (--device)
        net = inference_form(load_forecaster(cfg.forecaster)).to(cfg.device)
        policy = SamplerPolicy(_sampler_config(cfg, net))
    else:
        net, policy = shared
    agent_cfg = OursFullConfig(
        n_samples=cfg.n_samples, horizon=cfg.horizon, seed=cfg.seed, device=cfg.device
    )
    agent = ours_full(agent_cfg, env_cfg, net, policy)
    teacher = MPC(
        agent.model,
        UniformSampler(agent.model.max_acceleration, cfg.seed),
        cfg.teacher_samples,
        cfg.horizon,
        agent_cfg.cost,
        agent_cfg.height_offset,
    )
    return DroneCatchEnv(config=env_cfg), agent, teacher


def _sampler_config(cfg: SamplerTrainConfig, net):
    from vreact.plan.dynamics import DroneModel
    from vreact.plan.learned_sampler import SamplerConfig, forecaster_fingerprint

    return SamplerConfig(
        horizon=cfg.horizon,
        max_acceleration=DroneModel.for_mobility(cfg.mobility).max_acceleration,
        std_floor=cfg.std_floor,
        uniform_share=cfg.uniform_share,
        forecaster_id=forecaster_fingerprint(net),
    )


def _rollout(worker: Rollouts, task: tuple) -> dict:
    """One episode with the given weights: the per-step inputs, actions, rewards."""
    weights, split, throw, env_seed, agent_seed, teach = task
    env, agent, teacher = worker.state(split)
    # a copy: Ray hands the weights over as read-only arrays
    agent.sampler.policy.load_state_dict({k: torch.tensor(v) for k, v in weights.items()})
    obs, info = env.reset(seed=env_seed, options={"throw": throw})
    agent.reset(obs, info, seed=agent_seed)
    teacher.sampler.seed(agent_seed + 1)
    rec = _new_record()
    while True:
        obs, info, done = _play_step(rec, env, agent, teacher, obs, teach)
        if done:
            return _finish(rec, info)


def _new_record() -> dict[str, list]:
    return {"inputs": [], "features": [], "actions": [], "rewards": [], "teacher": []}


def _play_step(rec: dict, env, agent, teacher, obs: dict, teach: bool) -> tuple:
    """One step of an episode (the agent's estimate already set up): the agent's action
    and its sampler's inputs into ``rec``, the teacher's plan when ``teach``, the env step.
    (next obs, info, episode over)."""
    pos, vel = (np.array(x, dtype=np.float64) for x in agent.drone_state(obs))
    action = agent.act(obs)
    d = agent.sampler.last
    rec["inputs"].append(d["inputs"].numpy())
    rec["features"].append(d["features"].numpy())
    rec["actions"].append(action[:3].astype(np.float32))
    if teach:
        plan = teacher.plan(pos, vel, agent.last_forecast)
        rec["teacher"].append((plan.acceleration / agent.model.max_acceleration).astype(np.float32))
    obs, reward, terminated, truncated, info = env.step(action)
    rec["rewards"].append(float(reward))
    return obs, info, terminated or truncated


def _finish(rec: dict, info: dict) -> dict:
    """An episode's record as arrays (the teacher's only when it taught) and its outcome."""
    out = {k: np.asarray(v, dtype=np.float32) for k, v in rec.items() if v}
    out["caught"] = bool(info["caught"])
    return out


def group_tasks(tasks: list[tuple], size: int | None = None) -> list[list[tuple]]:
    """``tasks`` in consecutive groups of ``size`` (default :data:`LOCKSTEP`; the last
    may be smaller)."""
    size = size or LOCKSTEP
    return [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]


def _batched_estimate(agent, out: dict, i: int):
    """A stand-in for ``agent.estimate`` that returns row ``i`` of a batched forward."""

    def estimate(obs: dict) -> dict:
        agent.features = out["features"][i].cpu()
        return {k: v[i].cpu().numpy().astype(np.float64) for k, v in out.items() if k != "features"}

    return estimate


def rollout_group(worker: Rollouts, tasks: list[tuple]) -> list[dict]:
    """The episodes of ``tasks`` (one weights and split) played in lockstep: per step one
    batched forecaster forward over the episodes still running, then each agent's MPC (its
    own sampler stream), its teacher and its env step, exactly as :func:`_rollout` does."""
    weights, split = tasks[0][0], tasks[0][1]
    slots = worker.states(split, len(tasks))
    policy = slots[0][1].sampler.policy  # shared by the slots
    policy.load_state_dict({k: torch.tensor(v) for k, v in weights.items()})
    net = slots[0][1].net
    obs_of, recs, results = [], [], [None] * len(tasks)
    for (env, agent, teacher), task in zip(slots, tasks, strict=True):
        _, _, throw, env_seed, agent_seed, teach = task
        obs, info = env.reset(seed=env_seed, options={"throw": throw})
        agent.reset(obs, info, seed=agent_seed)
        teacher.sampler.seed(agent_seed + 1)
        obs_of.append(obs)
        recs.append(_new_record())
    active = list(range(len(tasks)))
    try:
        while active:
            dev = worker.cfg.device
            frames = torch.stack([torch.as_tensor(obs_of[i]["frames"]) for i in active]).to(dev)
            state = torch.stack(
                [torch.as_tensor(slots[i][1].state_vector(obs_of[i])) for i in active]
            ).to(dev)
            with torch.no_grad():
                out = net(frames, state)
            still = []
            for j, i in enumerate(active):
                env, agent, teacher = slots[i]
                agent.estimate = _batched_estimate(agent, out, j)
                obs_of[i], info, done = _play_step(
                    recs[i], env, agent, teacher, obs_of[i], tasks[i][5]
                )
                if done:
                    results[i] = _finish(recs[i], info)
                else:
                    still.append(i)
            active = still
    finally:
        for _, agent, _ in slots:
            agent.__dict__.pop("estimate", None)  # the agent's own method again
    return results


def _episode_tasks(cfg, weights, split: str, ids: list[int], stream: int, teach: bool):
    from vreact.task.throws import sample_throw

    tasks = []
    for i in ids:
        ss = np.random.SeedSequence([cfg.seed, stream, i]).generate_state(2)
        rng = np.random.default_rng([cfg.seed, stream, i])
        throw = sample_throw(rng, split).to_dict()
        tasks.append((weights, split, throw, int(ss[0]), int(ss[1]), teach))
    return tasks


def _play(pool, tasks: list[tuple], size: int) -> list[dict]:
    """The episodes of ``tasks``, in order, played in lockstep groups of ``size`` on the
    pool."""
    return [e for group in pool.map(group_tasks(tasks, size)) for e in group]


def default_forecaster() -> str:
    """The shipped forecaster (what the benchmark trains a sampler against)."""
    from vreact.agents import DEFAULT_RUNS

    return str(DEFAULT_RUNS["forecaster"])


def _discounted(rewards: np.ndarray, gamma: float) -> np.ndarray:
    out = np.zeros_like(rewards)
    g = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + gamma * g
        out[t] = g
    return out


# ---------------------------------------------------------------------------- training
def _weights(policy) -> dict:
    return {k: v.detach().cpu().numpy().copy() for k, v in policy.state_dict().items()}


def update(policy, optimizer, episodes: list[dict], cfg: SamplerTrainConfig) -> dict:
    """``cfg.epochs`` actor-critic steps over a batch of episodes; returns the last loss
    terms. Advantages are normalized over the batch. Runs on one torch thread
    (:func:`vreact.jobs.one_torch_thread`): training amplifies a last-bit difference into
    another policy, so the same seed gives the same sampler for any thread count."""
    with one_torch_thread():
        for _ in range(cfg.epochs):
            terms = _update_step(policy, optimizer, episodes, cfg)
    return terms


def _update_step(policy, optimizer, episodes: list[dict], cfg: SamplerTrainConfig) -> dict:
    cat = {
        k: torch.from_numpy(np.concatenate([e[k] for e in episodes]))
        for k in episodes[0]
        if isinstance(episodes[0][k], np.ndarray)
    }
    returns = torch.from_numpy(
        np.concatenate([_discounted(e["rewards"], cfg.gamma) for e in episodes])
    )
    policy.train()
    mean, std, value = policy(cat["inputs"], cat["features"])
    advantage = (returns - value).detach()
    if len(advantage) > 1:
        advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
    logp = policy.log_prob(mean, std, cat["actions"])
    policy_loss = -(logp * advantage).mean()
    value_loss = (returns - value).pow(2).mean()
    entropy = policy.entropy(std).mean()
    loss = policy_loss + cfg.value_weight * value_loss - cfg.entropy_weight * entropy
    imitation = torch.zeros(())
    if cfg.imitation_weight > 0 and "teacher" in cat:
        # the teacher's action's negative log-likelihood: the mean moves to where a large
        # search would look, the std to how far from it that search still lands
        teacher = cat["teacher"].clamp(-0.999, 0.999)
        imitation = -torch.distributions.Normal(mean, std).log_prob(teacher).sum(-1).mean()
        loss = loss + cfg.imitation_weight * imitation
    optimizer.zero_grad()
    loss.backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(policy.parameters(), cfg.grad_clip)
    optimizer.step()
    policy.eval()
    return {
        "loss": float(loss.detach()),
        "policy_loss": float(policy_loss.detach()),
        "value_loss": float(value_loss.detach()),
        "entropy": float(entropy.detach()),
        "imitation": float(imitation.detach()),
        "grad_norm": float(grad_norm),
        "std": float(std.mean().detach()),
    }


def run_dir(out: Path, cfg: SamplerTrainConfig) -> RunDir:
    """The run directory (:class:`vreact.jobs.RunDir`): ``train_config.json`` holds the
    config; ``updates`` may grow (a resume trains on), and options added since a run
    started take their defaults."""
    fields = SamplerTrainConfig.__dataclass_fields__
    defaults = {k: f.default for k, f in fields.items() if not isinstance(f.default, type(MISSING))}
    return RunDir(
        out,
        jsonable(asdict(cfg)),
        job="vreact train sampler",
        what="a sampler run",
        config_file="train_config.json",
        journal="log.jsonl",
        ignore=("updates", "device"),  # device: where it runs, not what it computes
        defaults=jsonable(defaults),
    )


def _check_existing(out: Path, cfg: SamplerTrainConfig) -> None:
    run_dir(out, cfg).check()


def train(
    cfg: SamplerTrainConfig,
    progress: bool = True,
    backend: str = "process",
    ray_address: str | None = None,
) -> dict:
    """Train (or resume) the sampler in ``cfg.out``; the rollouts run on ``cfg.workers``
    workers of the job engine's ``backend``."""
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from vreact import checks
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.plan.learned_sampler import (
        SamplerPolicy,
        load_sampler,
        save_sampler,
    )

    check_backend(backend, ray_address, connect=True)
    checks.not_inside(checks.not_empty(cfg.out), {"--forecaster": cfg.forecaster})
    out = checks.out_dir(cfg.out)
    run = run_dir(out, cfg)
    run.check()
    state_path, progress_path = out / STATE, out / "progress.json"
    st = read_state(state_path, STATE_KEYS) if state_path.is_file() else None
    torch.manual_seed(cfg.seed)
    # after the seed, as always: building the forecaster draws from torch's RNG before the
    # policy's initial weights do
    net = load_forecaster(cfg.forecaster)  # also checks that it exists
    policy = SamplerPolicy(_sampler_config(cfg, net))
    optimizer = torch.optim.Adam(policy.parameters(), lr=cfg.lr)
    start, best, history = 0, -1.0, []
    if st is not None:  # resume from the last commit
        policy.load_state_dict(st["policy"])
        optimizer.load_state_dict(st["optimizer"])
        start, best, history = int(st["update"]), float(st["best"]), list(st["log"])
        set_rng_state(st["rng"])
    elif progress_path.is_file() and (out / "last.safetensors").is_file():  # older runs
        prog = read_json(progress_path, f"delete {out} to start fresh")
        policy.load_state_dict(load_sampler(out, "last.safetensors").state_dict())
        opt_path = out / "optimizer.pt"
        optimizer.load_state_dict(torch.load(opt_path, map_location="cpu", weights_only=True))
        start, best = int(prog["update"]), float(prog["best_val_success"])
    extra = {"forecaster": str(cfg.forecaster), "train_config": asdict(cfg)}
    stack = contextlib.ExitStack()
    stack.enter_context(run.open())
    run.save()  # the latest config (``updates`` may have grown)
    if st is not None:  # what derives from the commit (a kill may have come before it)
        save_sampler(policy, out, "last.safetensors", extra=extra)
        write_json(progress_path, {"update": start, "best_val_success": best})
    tb = SummaryWriter(str(out / "tb"), purge_step=start)
    write_rows(out / "log.jsonl", history)  # the committed rows (a kill may have cut it)
    pool = stack.enter_context(Pool(rollout_job(cfg), cfg.workers, backend, ray_address))
    t0 = time.time()
    bar = tqdm(total=cfg.updates, initial=start, desc="train sampler", disable=not progress)
    metrics: dict = {}
    try:
        for u in range(start, cfg.updates):
            ids = list(range(u * cfg.episodes_per_update, (u + 1) * cfg.episodes_per_update))
            tasks = _episode_tasks(cfg, _weights(policy), "train", ids, 0, cfg.imitation_weight > 0)
            episodes = _play(pool, tasks, lockstep(cfg))
            terms = update(policy, optimizer, episodes, cfg)
            success = float(np.mean([e["caught"] for e in episodes]))
            reward = float(np.mean([e["rewards"].sum() for e in episodes]))
            metrics = {"update": u + 1, "train_success": success, "train_reward": reward, **terms}
            if (u + 1) % cfg.val_every == 0 or u + 1 == cfg.updates:
                val_tasks = _episode_tasks(
                    cfg, _weights(policy), "val", list(range(cfg.val_episodes)), 1, False
                )
                val = float(np.mean([e["caught"] for e in _play(pool, val_tasks, lockstep(cfg))]))
                metrics["val_success"] = val
                tb.add_scalar("val/success", val, u + 1)
                if val > best:
                    best = val
                    save_sampler(policy, out, extra={**extra, "val_success": val, "update": u + 1})
            for k, v in metrics.items():
                if k != "update":
                    tb.add_scalar(f"train/{k}", v, u + 1)
            history.append(metrics)
            # the commit (everything a resume needs), then what derives from it: a kill
            # before the commit redoes this update exactly
            write_state(
                state_path,
                {
                    "policy": policy.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "update": u + 1,
                    "best": best,
                    "rng": rng_state(),
                    "log": history,
                },
            )
            save_sampler(policy, out, "last.safetensors", extra=extra)
            if not (out / "sampler.safetensors").is_file():
                save_sampler(policy, out, extra=extra)
            write_json(progress_path, {"update": u + 1, "best_val_success": best})
            write_rows(out / "log.jsonl", history)
            bar.update(1)
            bar.set_postfix(success=f"{success:.2f}", std=f"{terms['std']:.2f}")
    finally:
        bar.close()
        tb.close()
        stack.close()  # the rollout workers, the directory's lock
    summary = {
        "updates": cfg.updates,
        "best_val_success": best,
        "seconds": time.time() - t0,
        **{k: v for k, v in metrics.items() if k != "update"},
    }
    write_json(out / "summary.json", summary)
    return summary


def main(cfg: dict | SamplerTrainConfig) -> dict:
    """``vreact train sampler``; ``cfg``: a :class:`SamplerTrainConfig`, or a dict of its
    fields (``preset``'s values fill the ones not given) plus ``backend`` /
    ``ray_address`` and ``progress`` (False: no progress bar). The rollouts' frame size is
    the forecaster's (its checkpoint JSON); a different ``image_size`` is refused."""
    from vreact.agents.models import image_size_for

    if isinstance(cfg, SamplerTrainConfig):
        cfg = {f: getattr(cfg, f) for f in field_names(SamplerTrainConfig)}
    cfg = {k: v for k, v in dict(cfg).items() if k not in ("command", "fn", "what", "train_fn")}
    preset = cfg.pop("preset", "cpu") or "cpu"
    progress = bool(cfg.pop("progress", True))  # the bar only, not the recipe
    run_on = RunOn.pop(cfg)
    check_keys(cfg, field_names(SamplerTrainConfig), "sampler")
    if not cfg.get("forecaster"):
        raise ValueError("--forecaster RUN is required (a trained forecaster run directory)")
    cfg["image_size"] = image_size_for(
        cfg.get("image_size"), {"forecaster": Path(cfg["forecaster"])}, "image_size"
    )
    scfg = SamplerTrainConfig.for_preset(preset, **cfg)
    summary = train(scfg, progress, run_on.backend, run_on.ray_address)
    print(json.dumps(summary))
    return summary
