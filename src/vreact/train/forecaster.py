"""``vreact train forecaster``: supervised training of the forecaster (or the CPP baseline).

Reads top to bottom: data (decoded once into memory, :mod:`vreact.data.cache`, when it
fits) -> model (channels-last while it trains) -> optimizer -> loop (L1 on position, velocity and
acceleration with weights 1 / 0.1 / 0.1) -> validation every ``val_every`` iterations
(best checkpoint kept) -> checkpoint (resume from it after an interruption).

Presets: ``paper``: SGD lr 0.1 (momentum 0.9), divided by 10 every 15K iterations, batch
128, MobileNetV2, 300 px, the paper's world-frame heads. ``cpu``: Adam lr 1e-3 with cosine
decay, batch 64, the small CNN, 64 px, 4,000 iterations, and the ``ray`` heads (the object
detected by a heatmap and placed on its viewing ray: the paper's form reached 8-10 % success
here, the ray heads 57 %; docs/results.md): it trained in about 16 minutes on 2 cores
before the in-memory windows and channels-last layout, about half that now (docs/speed.md).

With ``frame="ray"`` the loss adds the heatmap's cross-entropy and the ray position's L1
(in-view samples only) and the visibility BCE (``RAY_WEIGHTS``); the ``position`` L1 then
trains the world-frame regression that covers out-of-view frames.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import ConcatDataset, DataLoader, Subset
from tqdm import tqdm

from vreact.config import EnvConfig
from vreact.configs import PRESET_NAMES, RunOn, arg, check_keys, field_names, preset_values
from vreact.errors import UsageError
from vreact.forecast.checkpoint import save_forecaster
from vreact.forecast.model import BACKBONES, FRAMES, STATE_INPUTS, Forecaster, ForecasterConfig
from vreact.jobs import RunDir, write_json
from vreact.train.remote import run_training
from vreact.train.state import read_state, write_rows, write_state

STATE_KEYS = ("model", "optimizer", "scheduler", "iteration", "best", "torch_rng")

HEADS_ALL = ("position", "velocity", "acceleration")


@dataclass(frozen=True)
class TrainConfig:
    """the forecaster (or the CPP baseline)

    Field defaults are the base; a preset (``vreact.configs.presets.FORECASTER``) changes
    some of them, and a value given explicitly wins over both."""

    data: str = arg(help="training recordings (vreact generate)")
    out: str = arg(help="run directory (resumed if it exists)")
    val_data: str | None = arg(
        None, "validation recordings (default: hold out 10%% of the episodes of --data)"
    )
    preset: str = arg("cpu", choices=PRESET_NAMES)
    heads: tuple[str, ...] = arg(
        HEADS_ALL, "'position' trains the CPP baseline (a comma list)", type=str
    )
    iterations: int = arg(3000)
    batch_size: int = arg(64)
    lr: float = arg(1e-3)
    optimizer: str = arg("adam", "adam (cosine decay) | sgd (step decay, the paper's)", cli=False)
    lr_step: int = arg(15000, "sgd: divide the lr by 10 every lr_step iterations", cli=False)
    weights: dict = arg(
        help="loss weight of each head",
        cli=False,
        default_factory=lambda: {"position": 1.0, "velocity": 0.1, "acceleration": 0.1},
    )
    val_every: int = arg(250)
    val_batches: int = arg(20, "batches of each validation")
    seed: int = arg(0)
    workers: int = arg(0, "DataLoader workers")
    backbone: str = arg("small_cnn", choices=BACKBONES)
    image_size: int = arg(EnvConfig.image_size, "frame size (px; must be the recordings')")
    init: str | None = arg(None, "start from this forecaster run (fine-tune)")
    frame: str = arg(
        "world",
        "output frame of the heads: world (the paper's direct regression), camera "
        "(regressed ray + depth on the known camera pose) or ray (a heatmap detects the "
        "object in the image; its ray + a regressed depth, blended with a world regression "
        "by a visibility logit)",
        choices=FRAMES,
    )
    state_inputs: str = arg(
        "pose",
        "drone-state entries the forecaster sees: pose (position, camera angles) or "
        "full (+ velocity, acceleration: the paper's)",
        choices=STATE_INPUTS,
    )
    device: str = arg(
        "cpu",
        "training device (cpu, cuda, cuda:N); a run may resume on another one (its weights "
        "then differ from an uninterrupted run's in the last bits)",
    )

    def __post_init__(self) -> None:
        from vreact import checks
        from vreact.config import IMAGE_SIZE_RANGE

        if self.optimizer not in ("adam", "sgd"):
            raise ValueError(f"unknown optimizer {self.optimizer!r}; allowed: adam, sgd")
        for name in ("iterations", "batch_size", "val_every", "val_batches", "lr_step"):
            checks.count(getattr(self, name), name)
        checks.count(self.seed, "seed", 0)
        checks.device(self.device, "--device")
        checks.workers(self.workers, "--workers", lo=0)
        checks.count(self.image_size, "image_size", *IMAGE_SIZE_RANGE, " px")
        checks.number(self.lr, "lr", 0, lo_open=True)
        bad = [h for h in self.heads if h not in HEADS_ALL]
        if bad or not self.heads or "position" not in self.heads:
            raise UsageError(
                f"--heads {','.join(self.heads)!r}: use a comma list of {', '.join(HEADS_ALL)} "
                "that includes position ('position' alone trains the CPP baseline)"
            )

    @classmethod
    def for_preset(cls, preset: str, **kw) -> TrainConfig:
        """The config of ``preset`` (its values over the field defaults); ``kw`` (None
        values ignored) wins."""
        base = preset_values("forecaster", preset)
        base.update({k: v for k, v in kw.items() if v is not None})
        return cls(preset=preset, **base)


def _datasets(cfg: TrainConfig):
    from vreact.data.dataset import ThrowWindows

    dirs = [d for d in str(cfg.data).split(",") if d]
    if len(dirs) > 1:  # e.g. the original recordings plus DAgger rounds
        if not cfg.val_data:
            raise ValueError(
                "training on several datasets needs --val-data (a held-out split of "
                "several datasets is ambiguous)"
            )
        return ConcatDataset([ThrowWindows(d, verify=True) for d in dirs]), ThrowWindows(
            cfg.val_data, verify=True
        )
    train = ThrowWindows(cfg.data, verify=True)  # every array's CRC first: refuse damage
    if cfg.val_data:
        return train, ThrowWindows(cfg.val_data, verify=True)
    # hold out whole episodes (windows of one throw are strongly correlated)
    episodes = np.asarray(train._row)  # the episode (row) of every window
    ids = np.unique(episodes)
    rng = np.random.default_rng(cfg.seed)
    held = set(rng.choice(ids, size=max(1, len(ids) // 10), replace=False).tolist())
    mask = np.isin(episodes, list(held))
    return Subset(train, np.flatnonzero(~mask).tolist()), Subset(
        train, np.flatnonzero(mask).tolist()
    )


TARGET_KEYS = {"position": "object_pos", "velocity": "object_vel", "acceleration": "object_acc"}


def to_device(batch: dict, device: torch.device | str) -> dict:
    """``batch`` with its tensors on ``device`` (the others as they are; on the cpu, the
    same tensors)."""
    return {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


def _targets(batch: dict) -> dict[str, torch.Tensor]:
    return {h: batch[k].float() for h, k in TARGET_KEYS.items() if k in batch}


RAY_WEIGHTS = {"heatmap": 1.0, "position_ray": 1.0, "visible": 0.1}


def ray_targets(model: Forecaster, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """Where the true object is in the latest frame (image point (B, 2)) and whether it is
    in view (B,), from the simulator's drone position and the camera angles."""
    from vreact.forecast.model import project_to_image

    state = batch["drone_state"].float()
    cam = batch["drone_pos_true"].float() + model.camera_offset
    uv, _, vis = project_to_image(batch["object_pos"].float(), cam, state[:, 9], state[:, 10])
    return uv, vis


def ray_losses(model: Forecaster, pred: dict, batch: dict) -> dict[str, torch.Tensor]:
    """The ``ray`` forecaster's extra terms: heatmap cross-entropy against the soft target
    and L1 of the ray position, both on in-view samples only; visibility BCE on all."""
    from vreact.forecast.model import heatmap_target

    uv, vis = ray_targets(model, batch)
    logits = pred["heatmap"].flatten(1)
    grid = pred["heatmap"].shape[-1]
    m = vis.float()
    n = m.sum().clamp_min(1.0)
    ce = -(heatmap_target(uv, grid) * torch.log_softmax(logits, dim=1)).sum(dim=1)
    l1 = (pred["position_ray"] - batch["object_pos"].float()).abs().sum(dim=1)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(pred["visible_logit"], m)
    return {"heatmap": (ce * m).sum() / n, "position_ray": (l1 * m).sum() / n, "visible": bce}


def loss_fn(out: dict, target: dict, weights: dict) -> tuple[torch.Tensor, dict]:
    terms = {h: (out[h] - target[h]).abs().sum(dim=1).mean() for h in out if h in target}
    total = sum(weights.get(h, 0.0) * v for h, v in terms.items())
    return total, {h: float(v.detach()) for h, v in terms.items()}


@torch.no_grad()
def validate(model: Forecaster, loader, max_batches: int) -> dict:
    """Mean L2 error (m, m/s, m/s^2) of each head on up to ``max_batches`` batches."""
    model.eval()
    sums: dict[str, float] = {}
    n = 0
    device = next(model.parameters()).device
    for i, batch in enumerate(loader):
        if i >= max_batches:
            break
        batch = to_device(batch, device)
        out = model(batch["frames"], batch["drone_state"].float())
        tgt = _targets(batch)
        for h in model.cfg.heads:
            sums[h] = sums.get(h, 0.0) + float(
                torch.linalg.vector_norm(out[h] - tgt[h], dim=1).sum()
            )
        if model.cfg.frame == "ray":  # the detector: image-point error (px) when in view
            uv, vis = ray_targets(model, batch)
            px = torch.linalg.vector_norm(out["keypoint"] - uv, dim=1) * model.cfg.image_size / 2
            sums["keypoint_px"] = sums.get("keypoint_px", 0.0) + float(px[vis].sum())
            sums["in_view"] = sums.get("in_view", 0.0) + float(vis.sum())
        n += batch["frames"].shape[0]
    model.train()
    res = {f"val_l2_{h}": v / max(n, 1) for h, v in sums.items() if h in model.cfg.heads}
    if "in_view" in sums:
        res["val_keypoint_px"] = sums["keypoint_px"] / max(sums["in_view"], 1.0)
        res["val_in_view"] = sums["in_view"] / max(n, 1)
    return res


class EpochBatches(torch.utils.data.Sampler):
    """Batches of ``batch_size`` indices of ``n`` samples, forever, from iteration
    ``start`` on: epoch ``e`` is the permutation drawn from a generator seeded with
    (seed, e), and iteration ``i`` is batch ``i mod (n // batch_size)`` of epoch
    ``i // (n // batch_size)`` (the rest of each epoch is dropped). The data order is a
    function of the iteration alone, so a resumed run sees exactly the batches an
    uninterrupted one would."""

    def __init__(self, n: int, batch_size: int, seed: int, start: int = 0):
        self.n, self.batch_size, self.seed, self.start = n, batch_size, seed, start
        self.per_epoch = n // batch_size

    def __iter__(self):
        it = self.start
        while True:
            epoch, k = divmod(it, self.per_epoch)
            g = torch.Generator().manual_seed(int(self.seed) * 1_000_003 + epoch)
            perm = torch.randperm(self.n, generator=g)
            for j in range(k, self.per_epoch):
                yield perm[j * self.batch_size : (j + 1) * self.batch_size].tolist()
            it = (epoch + 1) * self.per_epoch

    def __len__(self) -> int:  # pragma: no cover - infinite; DataLoader asks only if sized
        return 2**62


def _loaders(cfg: TrainConfig, train_set, val_set, start: int):
    """(iterator of the training batches from iteration ``start`` on, the validation
    batches). The windows are decoded once into memory (:mod:`vreact.data.cache`: the same
    batches as the per-sample reader, bit for bit, at a fraction of the cost) when their
    frames fit; otherwise a ``DataLoader`` over the HDF5 shards (``cfg.workers`` workers)."""
    from vreact.data.cache import CachedLoader, cache_windows

    order = EpochBatches(len(train_set), cfg.batch_size, cfg.seed, start)
    n_val = min(len(val_set), cfg.val_batches * cfg.batch_size)  # all validation reads
    cache = cache_windows(train_set)
    val_cache = cache_windows(val_set, range(n_val)) if cache is not None else None
    if cache is not None and val_cache is not None:
        return (cache.batch(idx) for idx in order), CachedLoader(val_cache, cfg.batch_size)
    loader = DataLoader(
        train_set,
        batch_sampler=order,
        generator=torch.Generator().manual_seed(cfg.seed),  # worker seeds; not the global RNG
        num_workers=cfg.workers,
        persistent_workers=cfg.workers > 0,
    )
    val_loader = DataLoader(val_set, batch_size=cfg.batch_size, shuffle=False, num_workers=0)
    return iter(loader), val_loader


# the layout of the network's weights and activations while it trains: on this CPU the
# convolutions run ~1.3x faster channels-last than NCHW (benchmarks/train_throughput.py); the
# sums run in another order, so the weights differ from an NCHW run in the last bits and then
# more (the same seed still gives the same weights); saved weights are layout-free
MEMORY_FORMAT = torch.channels_last


def prepare(model: Forecaster) -> Forecaster:
    """``model`` in the training layout (:data:`MEMORY_FORMAT`), in place."""
    return model.to(memory_format=MEMORY_FORMAT)


def train_step(model: Forecaster, opt, batch: dict, weights: dict) -> tuple[torch.Tensor, dict]:
    """One gradient step on ``batch``: (the loss, its terms)."""
    pred = model(batch["frames"], batch["drone_state"].float())
    heads = {h: pred[h] for h in model.cfg.heads}
    if model.cfg.frame == "ray" and "position" in heads:
        heads["position"] = pred["position_reg"]  # the blend is not trained directly
    loss, terms = loss_fn(heads, _targets(batch), weights)
    if model.cfg.frame == "ray":
        extra = ray_losses(model, pred, batch)
        loss = loss + sum(RAY_WEIGHTS[k] * v for k, v in extra.items())
        terms.update({k: float(v.detach()) for k, v in extra.items()})
    if not torch.isfinite(loss):
        from vreact.errors import UsageError

        eps = sorted({int(e) for e in batch["episode"]})[:5]
        raise UsageError(
            f"the training loss is not finite ({float(loss)}) on a batch of episodes "
            f"{eps}: the weights would be ruined; check the data (vreact generate --verify) "
            "or lower the learning rate"
        )
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    return loss, terms


def train(cfg: TrainConfig, progress: bool = True) -> dict:
    from vreact import checks

    dirs = [d for d in str(cfg.data).split(",") if d]
    inputs = {("--data" if len(dirs) == 1 else f"--data ({i + 1})"): d for i, d in enumerate(dirs)}
    checks.not_inside(checks.not_empty(cfg.out), {**inputs, "--val-data": cfg.val_data})
    out = checks.out_dir(cfg.out)
    cfg_file = out / "train_config.json"
    state_file = out / "state.pt"
    # the run directory's refusal (vreact.jobs.RunDir): 'out' may differ (a moved run
    # directory resumes), iterations may grow; the DataLoader workers count (each seeds its
    # own augmentation)
    RunDir(
        out,
        json.loads(json.dumps(asdict(cfg))),
        job="vreact train forecaster",
        what="a forecaster run",
        config_file="train_config.json",
        journal="log.jsonl",
        ignore=("iterations", "device"),  # device: where it trains (a resume may move)
        keep=("workers",),
    ).check()
    st = read_state(state_file, STATE_KEYS) if state_file.exists() else None
    start_net = None
    if cfg.init:
        from vreact.forecast.checkpoint import load_forecaster

        start_net = load_forecaster(cfg.init)
    write_json(cfg_file, asdict(cfg))
    torch.manual_seed(cfg.seed)
    train_set, val_set = _datasets(cfg)
    for ds in (train_set, val_set):
        base = ds.dataset if isinstance(ds, Subset) else ds
        for part in getattr(base, "datasets", [base]):
            part.check_image_size(cfg.image_size, f"--image-size {cfg.image_size}")
    if len(train_set) < cfg.batch_size:  # drop_last would leave no batch: the loop would spin
        raise ValueError(
            f"{cfg.data} has {len(train_set)} training windows, fewer than one batch "
            f"({cfg.batch_size}); record more episodes or lower --batch-size"
        )
    start = int(st["iteration"]) if st is not None else 0
    batches, val_loader = _loaders(cfg, train_set, val_set, start)
    model = Forecaster(
        ForecasterConfig(
            cfg.backbone, cfg.image_size, tuple(cfg.heads), cfg.frame, cfg.state_inputs
        )
    )
    if start_net is not None:
        if start_net.cfg != model.cfg:
            raise ValueError(f"--init {cfg.init} is a {start_net.cfg} forecaster, not {model.cfg}")
        model.load_state_dict(start_net.state_dict())
    prepare(model)
    model.to(cfg.device)
    if cfg.optimizer == "sgd":
        opt = torch.optim.SGD(model.parameters(), lr=cfg.lr, momentum=0.9)
        sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_step, gamma=0.1)
    else:
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
        sched = torch.optim.lr_scheduler.LambdaLR(
            opt,
            lambda i: (
                0.05
                + 0.95 * 0.5 * (1 + math.cos(math.pi * min(i, cfg.iterations) / cfg.iterations))
            ),
        )
    best, rows = math.inf, []
    if st is not None:  # resume
        model.load_state_dict(st["model"])
        opt.load_state_dict(st["optimizer"])
        sched.load_state_dict(st["scheduler"])
        best, rows = float(st["best"]), list(st.get("log", []))
        torch.set_rng_state(st["torch_rng"])
        before = st.get("torch_threads")
        if before is not None and int(before) != torch.get_num_threads():
            warnings.warn(
                f"{out} was trained on {before} torch threads and resumes on "
                f"{torch.get_num_threads()}: the weights will differ from an uninterrupted run "
                f"in the last digits and then more (set OMP_NUM_THREADS={before} to match)",
                stacklevel=2,
            )
    from torch.utils.tensorboard import SummaryWriter

    tb = SummaryWriter(str(out / "tb"), purge_step=start)
    write_rows(out / "log.jsonl", rows)  # the rows of the checkpoint (a kill may have cut the file)
    model.train()
    bar = tqdm(
        range(start, cfg.iterations),
        initial=start,
        total=cfg.iterations,
        disable=not progress,
        desc="train forecaster",
        unit="it",
    )
    t0, metrics = time.time(), {}
    for it in bar:
        loss, terms = train_step(model, opt, to_device(next(batches), cfg.device), cfg.weights)
        sched.step()
        if it % 25 == 0:
            tb.add_scalar("train/loss", float(loss.detach()), it)
            for h, v in terms.items():
                tb.add_scalar(f"train/l1_{h}", v, it)
            tb.add_scalar("train/lr", opt.param_groups[0]["lr"], it)
            bar.set_postfix(loss=f"{float(loss.detach()):.3f}")
        if (it + 1) % cfg.val_every == 0 or it + 1 == cfg.iterations:
            metrics = validate(model, val_loader, cfg.val_batches)
            for k, v in metrics.items():
                tb.add_scalar(f"val/{k[7:]}", v, it + 1)
            score = metrics.get("val_l2_position", math.inf)
            if score < best:
                best = score
                save_forecaster(model, out, extra={"iteration": it + 1, **metrics})
            save_forecaster(model, out, name="last.safetensors")
            rows.append({"iteration": it + 1, "loss": float(loss.detach()), **metrics})
            write_state(
                state_file,
                {
                    "model": model.state_dict(),
                    "optimizer": opt.state_dict(),
                    "scheduler": sched.state_dict(),
                    "iteration": it + 1,
                    "best": best,
                    "torch_rng": torch.get_rng_state(),
                    "torch_threads": torch.get_num_threads(),
                    "log": rows,
                },
            )  # the commit; then what derives from it
            write_rows(out / "log.jsonl", rows)
    tb.close()
    summary = {
        "iterations": cfg.iterations,
        "best_val_l2_position": best,
        "seconds": time.time() - t0,
        # a multi-threaded sum adds in a thread-count dependent order, and training
        # amplifies the last bit: the same seed repeats only on the same thread count
        "torch_threads": torch.get_num_threads(),
        "device": cfg.device,
        **metrics,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def main(cfg: dict | TrainConfig) -> dict:
    """``vreact train forecaster``; ``cfg``: a :class:`TrainConfig`, or a dict of its fields
    (``preset``'s values fill the ones not given) plus ``backend`` / ``ray_address``
    and ``progress`` (False: no progress bar)."""
    if isinstance(cfg, TrainConfig):
        cfg = {f: getattr(cfg, f) for f in field_names(TrainConfig)}
    cfg = {k: v for k, v in dict(cfg).items() if k not in ("command", "fn", "what", "train_fn")}
    preset = cfg.pop("preset", "cpu") or "cpu"
    progress = bool(cfg.pop("progress", True))  # the bar only, not the recipe
    run_on = RunOn.pop(cfg)
    if cfg.get("heads") and isinstance(cfg["heads"], str):
        cfg["heads"] = tuple(h for h in cfg["heads"].split(",") if h)
    check_keys(cfg, field_names(TrainConfig), "training")
    missing = [d for d in str(cfg.get("data") or "").split(",") if d and not Path(d).is_dir()]
    if cfg.get("val_data") and not Path(cfg["val_data"]).is_dir():
        missing.append(cfg["val_data"])
    if not cfg.get("data") or missing:
        raise FileNotFoundError(
            f"no dataset directory at {', '.join(missing) or repr(cfg.get('data'))}; record "
            "one with `vreact generate --split train --episodes 2000 --out DIR`"
        )
    tcfg = TrainConfig.for_preset(preset, **cfg)
    summary = run_training(
        train,
        (tcfg, progress),
        run_on.backend,
        run_on.ray_address,
        procs=tcfg.workers,
        device=tcfg.device,
    )
    print(json.dumps(summary))
    return summary
