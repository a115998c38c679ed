"""``vreact train long-head``: record ours-long's own decisions, then fit the long head.

1. **Record** (resumable, chunk by chunk). ``ours-long`` (``--record-head``: ``none``, the
   ballistic agent, by default) flies ``--episodes`` throws of the train split and
   ``--val-episodes`` of the val split (throws and seeds as ``vreact evaluate`` draws them
   from ``--seed``). At every decision it keeps the head's input row
   (:func:`vreact.forecast.long_head.head_inputs`: the frozen forecaster's embedding, state
   estimate and drone state) and the target: the throw's true free flight (the oracle's,
   :func:`vreact.agents.oracle.free_flight`, so a catch does not cut the future short)
   at steps t+1..t+H minus the ballistic rollout of the estimate; steps after the object
   first touches the floor are masked. The viewpoints are the agent's own (its camera
   aimed at its own forecast), as at test time. Each chunk of ``--chunk`` episodes is one
   ``data/{split}_{c}.npz`` written atomically: a kill loses at most one chunk.
2. **Fit** (seconds to minutes): the MLP of :mod:`vreact.forecast.long_head`, Adam, masked
   MSE of the residual (scaled; ``--loss l2``: the per-step distance, whose minimizer is a
   median, robust to the estimate's outliers) plus the Gaussian NLL of the per-step std
   (mean detached); every ``--val-every`` iterations the mean position error over the val
   decisions' valid steps; the best is kept (``long_head.safetensors`` +
   ``long_head.json``). ``--extra-data RUN,...`` adds other runs' recordings (e.g. a first
   round's, recorded by the ballistic agent, to a round recorded by the agent with its
   first head: DAgger-like). The state
   (weights, optimizer, batch generator, best so far, log) is committed to ``state.pt`` at
   every validation, so a killed fit resumes; the same seed gives the same weights.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import torch

from vreact import checks
from vreact.configs import arg
from vreact.errors import UsageError
from vreact.forecast.long_head import (
    LongHead,
    LongHeadConfig,
    save_long_head,
)
from vreact.train.state import STATE, read_state, write_rows, write_state


@dataclass(frozen=True)
class LongHeadTrainConfig:
    """ours-long's learned correction to its ballistic rollout (records, then fits)"""

    out: str = arg(help="run directory (resumed if it exists)")
    forecaster: str | None = arg(None, "frozen forecaster (default: shipped)")
    episodes: int = arg(1000, "train-split throws recorded")
    val_episodes: int = arg(100, "val-split throws recorded (selection)")
    chunk: int = arg(50, "episodes per data file")
    categories: str | None = arg(
        None,
        "the categories thrown in the recordings, train and val (seen, unseen or a comma "
        "list; default: all 20): seen trains the head of the unseen experiment's protocol",
    )
    record_head: str = arg(
        "none", "long head of the ours-long that flies while recording (none: ballistic)"
    )
    record_camera_aim: str = arg(
        "forecast",
        "where the recording agent's camera looks (with --record-head; ours-long's --camera-aim)",
        choices=("forecast", "ballistic"),
    )
    extra_data: str | None = arg(
        None, "comma list of other long-head runs whose recordings join the fit"
    )
    horizon: int = arg(48, "steps corrected")
    hidden: int = arg(128)
    iterations: int = arg(3000)
    batch_size: int = arg(256)
    lr: float = arg(1e-3)
    weight_decay: float = arg(1e-4)
    nll_weight: float = arg(0.1)
    loss: str = arg(
        "mse",
        "of the residual: mse (a mean) or l2 (the per-step distance: a median)",
        choices=("mse", "l2"),
    )
    val_every: int = arg(250)
    seed: int = arg(0)
    device: str = arg(
        "cpu",
        "where the recording agent's forecaster and planner run (cpu, cuda, cuda:N; the "
        "fit, a small MLP, stays on the cpu); not part of the run's identity",
    )
    progress: bool = arg(True, flag="--no-progress")


# every default once: the config's fields
DEFAULTS = {f.name: f.default for f in fields(LongHeadTrainConfig) if f.name != "out"}
RECORD_KEYS = ("episodes", "val_episodes", "seed", "chunk", "horizon", "forecaster")
RECORD_KEYS += ("record_head", "record_camera_aim", "categories")


# ---------------------------------------------------------------------------- recording
@dataclass(frozen=True)
class _Task:
    episode: int
    throw: dict
    env_seed: int
    agent_seed: int


def _record_chunk(agent, world, env, tasks, horizon: int) -> dict[str, np.ndarray]:
    from vreact.agents.learned import _rollout
    from vreact.agents.oracle import free_flight
    from vreact.task.rules import MAX_STEPS
    from vreact.task.throws import Throw

    xs, res, masks, eps, steps = [], [], [], [], []
    cats: list[str] = []
    j = np.arange(1, horizon + 1)
    for task in tasks:
        traj, landing = free_flight(world, Throw.from_dict(task.throw))
        last = min(landing, MAX_STEPS)
        obs, info = env.reset(seed=task.env_seed, options={"throw": task.throw})
        agent.reset(obs, info, seed=task.agent_seed)
        for _ in range(10 * MAX_STEPS):
            k = agent.step_index
            action = agent.act(obs)
            idx = k + j
            base = _rollout(agent.last_estimate, horizon)
            truth = traj[np.minimum(idx, len(traj) - 1)]
            xs.append(agent.last_inputs)
            res.append((truth - base).astype(np.float32))
            masks.append(idx <= last)
            eps.append(task.episode)
            steps.append(k)
            cats.append(info["category"])
            obs, _, terminated, truncated, info = env.step(action)
            agent.observe(info)
            if terminated or truncated:
                break
    return {
        "x": np.asarray(xs, dtype=np.float32).reshape(-1, agent.last_inputs.shape[0]),
        "residual": np.asarray(res, dtype=np.float32).reshape(-1, horizon, 3),
        "mask": np.asarray(masks, dtype=bool).reshape(-1, horizon),
        "episode": np.asarray(eps, dtype=np.int64),
        "step": np.asarray(steps, dtype=np.int64),
        "category": np.asarray(cats, dtype=np.str_),
    }


def record(cfg: dict, out: Path, split: str, episodes: int) -> list[Path]:
    """Record ``episodes`` throws of ``split`` into ``out/data`` (resumes: existing chunk
    files are kept). Returns the chunk files in order."""
    from vreact.agents import default_config, make_agent
    from vreact.config import EnvConfig
    from vreact.env import DroneCatchEnv
    from vreact.jobs.version import episode_seeds
    from vreact.task.splits import resolve_categories
    from vreact.task.throws import sample_throw
    from vreact.world.mujoco_world import MujocoWorld

    data = out / "data"
    data.mkdir(parents=True, exist_ok=True)
    agent_cfg = default_config(
        "ours-long",
        seed=cfg["seed"],
        horizon=cfg["horizon"],
        forecaster=cfg["forecaster"],
        long_head=cfg["record_head"],
        camera_aim=cfg["record_camera_aim"],
        device=cfg["device"],
        forward=None,  # torch's own arithmetic, as its recordings before the option (resume)
    )
    env_cfg = EnvConfig(split=split)
    cats = resolve_categories(cfg["categories"]) if cfg.get("categories") else None
    tasks = [  # as vreact evaluate draws them (eval/evaluate.py, make_tasks)
        _Task(i, sample_throw(np.random.default_rng([cfg["seed"], i]), split, cats).to_dict(),
              *episode_seeds(cfg["seed"], 0, i))
        for i in range(episodes)
    ]  # fmt: skip
    n_chunks = -(-episodes // cfg["chunk"])
    paths = [data / f"{split}_{c:04d}.npz" for c in range(n_chunks)]
    todo = [c for c in range(n_chunks) if not paths[c].is_file()]
    if not todo:
        return paths
    agent = make_agent("ours-long", agent_cfg, env_cfg)
    agent.record_inputs = True
    env = DroneCatchEnv(config=env_cfg)
    world = MujocoWorld(launch_tau=env_cfg.launch_tau)
    t0 = time.time()
    try:
        for n, c in enumerate(todo):
            part = tasks[c * cfg["chunk"] : (c + 1) * cfg["chunk"]]
            arrays = _record_chunk(agent, world, env, part, cfg["horizon"])
            tmp = paths[c].with_name(f".{paths[c].stem}.tmp.npz")
            np.savez(tmp, **arrays)
            tmp.replace(paths[c])
            if cfg["progress"]:
                print(
                    f"recorded {split} chunk {c + 1}/{n_chunks} ({len(arrays['x'])} decisions, "
                    f"{time.time() - t0:.0f} s for {n + 1} of {len(todo)} this run)",
                    flush=True,
                )
    finally:
        world.close()
        env.close()
        agent.close()
    return paths


def load_chunks(paths: list[Path]) -> dict[str, np.ndarray]:
    """The recorded arrays of ``paths`` concatenated; a damaged file is named."""
    parts = []
    for p in paths:
        try:
            with np.load(p, allow_pickle=False) as z:
                parts.append({k: z[k] for k in ("x", "residual", "mask", "episode")})
        except (OSError, ValueError, KeyError) as e:
            raise UsageError(f"{p} is damaged ({e}); delete it to record it again") from e
    return {k: np.concatenate([d[k] for d in parts]) for k in parts[0]}


# ---------------------------------------------------------------------------- fitting
def position_error(
    model: LongHead, x: torch.Tensor, residual: torch.Tensor, mask: torch.Tensor
) -> float:
    """Mean L2 (m) of the corrected rollout against the truth over the valid steps."""
    with torch.no_grad():
        pred = torch.cat([model(x[i : i + 4096])[0] for i in range(0, len(x), 4096)])
    err = torch.linalg.vector_norm(residual - pred, dim=-1)
    return float((err * mask).sum() / mask.sum().clamp(min=1))


def fit(cfg: dict, train: dict, val: dict, out: Path) -> dict:
    """Fit the head on ``train`` (arrays of :func:`load_chunks`), select on ``val``; writes
    ``out/long_head.*``, ``out/log.jsonl`` and ``out/state.pt``. Returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg["seed"])
    x, r, m = (torch.from_numpy(train[k]) for k in ("x", "residual", "mask"))
    xv, rv, mv = (torch.from_numpy(val[k]) for k in ("x", "residual", "mask"))
    m, mv = m.float(), mv.float()
    hcfg = LongHeadConfig(horizon=cfg["horizon"], hidden=cfg["hidden"], inputs=x.shape[1])
    model = LongHead(hcfg)
    model.set_normalization(x, r, m)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg["lr"], weight_decay=cfg["weight_decay"])
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg["iterations"])
    gen = torch.Generator().manual_seed(cfg["seed"])
    ballistic = float((torch.linalg.vector_norm(rv, dim=-1) * mv).sum() / mv.sum())
    step, rows = 0, []
    best = {"val_position_l2": float("inf"), "iteration": 0}
    best_state = {k: v.clone() for k, v in model.state_dict().items()}
    state_path = out / STATE
    if state_path.is_file():
        st = read_state(state_path, ("model", "optimizer", "scheduler", "generator", "step"))
        model.load_state_dict(st["model"])
        opt.load_state_dict(st["optimizer"])
        sched.load_state_dict(st["scheduler"])
        gen.set_state(st["generator"])
        step, rows, best, best_state = st["step"], st["rows"], st["best"], st["best_state"]
    scale2 = float(model.out_scale) ** 2
    while step < cfg["iterations"]:
        idx = torch.randint(0, len(x), (cfg["batch_size"],), generator=gen)
        mean, sigma = model(x[idx])
        err2 = ((mean - r[idx]) ** 2).sum(dim=-1)  # (B, H)
        mb = m[idx]
        denom = mb.sum().clamp(min=1)
        if cfg["loss"] == "l2":  # the distance itself: robust to the estimate's outliers
            mse = (torch.sqrt(err2 + 1e-6) * mb).sum() / denom / scale2**0.5
        else:
            mse = (err2 * mb).sum() / denom / scale2
        e2 = err2.detach()
        nll = ((e2 / (2 * sigma**2) + 3 * torch.log(sigma)) * mb).sum() / denom
        loss = mse + cfg["nll_weight"] * nll
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        step += 1
        if step % cfg["val_every"] == 0 or step == cfg["iterations"]:
            model.eval()
            val_l2 = position_error(model, xv, rv, mv)
            model.train()
            row = {"iteration": step, "loss": float(loss.detach()), "val_position_l2": val_l2}
            rows.append(row)
            if val_l2 < best["val_position_l2"]:
                best = {"val_position_l2": val_l2, "iteration": step}
                best_state = {k: v.clone() for k, v in model.state_dict().items()}
            write_state(
                state_path,
                {
                    "model": model.state_dict(),
                    "optimizer": opt.state_dict(),
                    "scheduler": sched.state_dict(),
                    "generator": gen.get_state(),
                    "step": step,
                    "rows": rows,
                    "best": best,
                    "best_state": best_state,
                },
            )
            write_rows(out / "log.jsonl", rows)
            if cfg["progress"]:
                print(
                    f"iteration {step}/{cfg['iterations']}: loss {row['loss']:.4f}, val "
                    f"position L2 {val_l2:.3f} m (ballistic {ballistic:.3f} m)",
                    flush=True,
                )
    model.load_state_dict(best_state)
    model.eval()
    summary = {
        "val_position_l2": best["val_position_l2"],
        "val_ballistic_l2": ballistic,
        "best_iteration": best["iteration"],
        "train_decisions": len(x),
        "val_decisions": len(xv),
    }
    return summary


def main(cfg: dict) -> dict:
    """``vreact train long-head``: cfg keys out (required) and those of :data:`DEFAULTS`
    (None: the default). Returns the summary (also in ``long_head.json``)."""
    from vreact.agents import DEFAULT_RUNS
    from vreact.configs import settings
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.plan.learned_sampler import forecaster_fingerprint

    cfg = {k: v for k, v in settings(cfg).items() if v is not None}
    unknown = set(cfg) - set(DEFAULTS) - {"out"}
    if unknown:
        raise UsageError(
            f"unknown train long-head options {sorted(unknown)}; allowed: "
            f"{sorted([*DEFAULTS, 'out'])}"
        )
    if "out" not in cfg:
        raise UsageError("train long-head needs --out DIR")
    cfg = {**DEFAULTS, **cfg}
    for key in ("episodes", "val_episodes", "chunk", "horizon", "hidden", "iterations"):
        checks.count(cfg[key], f"--{key.replace('_', '-')}", 1)
    checks.count(cfg["batch_size"], "--batch-size", 1)
    checks.count(cfg["val_every"], "--val-every", 1)
    checks.count(cfg["seed"], "--seed", 0)
    checks.horizon(cfg["horizon"], "--horizon")
    checks.device(cfg["device"], "--device")
    if cfg["loss"] not in ("mse", "l2"):
        raise UsageError(f"--loss must be mse or l2, got {cfg['loss']!r}")
    if cfg["categories"] is not None:  # one spelling per set (the run's identity)
        from vreact.task.splits import (
            CATEGORY_NAMES,
            SEEN_CATEGORIES,
            UNSEEN_CATEGORIES,
            resolve_categories,
        )

        try:
            cats = set(resolve_categories(cfg["categories"]))
        except ValueError as e:
            raise UsageError(str(e)) from None
        named = {"seen": SEEN_CATEGORIES, "unseen": UNSEEN_CATEGORIES}
        same = [k for k, v in named.items() if cats == set(v)]
        if cats == set(CATEGORY_NAMES):
            cfg["categories"] = None
        else:
            cfg["categories"] = same[0] if same else ",".join(sorted(cats))
    out = checks.out_dir(cfg["out"])
    run_cfg = {k: cfg[k] for k in RECORD_KEYS}
    cfg_path = out / "train_config.json"
    fit_keys = ("hidden", "iterations", "batch_size", "lr", "weight_decay", "nll_weight")
    fit_keys += ("extra_data", "loss")
    full = {**run_cfg, **{k: cfg[k] for k in (*fit_keys, "val_every")}}
    if cfg_path.is_file():
        old = json.loads(cfg_path.read_text())
        diff = sorted(k for k in full if old.get(k) != full[k])
        if diff:
            raise UsageError(
                f"{out} holds a long-head run with other settings ({', '.join(diff)}); "
                "rerun with its settings to resume, or use a new --out"
            )
    else:
        cfg_path.write_text(json.dumps(full, indent=2) + "\n")
    frun = Path(cfg["forecaster"]) if cfg["forecaster"] else DEFAULT_RUNS["forecaster"]
    net = load_forecaster(frun)
    train_paths = record(cfg, out, "train", cfg["episodes"])
    val_paths = record(cfg, out, "val", cfg["val_episodes"])
    for extra in str(cfg["extra_data"] or "").split(","):
        if extra.strip():  # e.g. the recordings of an earlier round (another record head)
            d = checks.in_dir(Path(extra.strip()) / "data", "--extra-data")
            train_paths += sorted(d.glob("train_*.npz"))
            val_paths += sorted(d.glob("val_*.npz"))
    train, val = load_chunks(train_paths), load_chunks(val_paths)
    summary = fit(cfg, train, val, out)
    hcfg = LongHeadConfig(horizon=cfg["horizon"], hidden=cfg["hidden"], inputs=train["x"].shape[1])
    model = LongHead(hcfg)
    st = read_state(out / STATE, ("best_state",))
    model.load_state_dict(st["best_state"])
    extra = {
        "forecaster_id": forecaster_fingerprint(net),
        "train": {k: full[k] for k in full if k != "forecaster"},
        "summary": summary,
    }
    save_long_head(model, out, extra)
    if cfg["progress"]:
        print(
            f"long head: val position L2 {summary['val_position_l2']:.3f} m (ballistic "
            f"{summary['val_ballistic_l2']:.3f} m) at iteration {summary['best_iteration']}; "
            f"wrote {out}",
            flush=True,
        )
    return summary
