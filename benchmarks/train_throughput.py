"""Training throughput (issue 16): forecaster iterations/s and sampler updates/s, the
pipelines of commit cd35d01 ("old") against today's ("new"), in the same run.

Forecaster (the cpu preset's network, batch 64, Adam), per block of ``--iterations``
iterations from a fresh network:

- ``old``: a ``DataLoader`` over :class:`vreact.data.dataset.ThrowWindows` (per-sample HDF5
  reads, ``default_collate``; ``--workers 0`` as the preset) and the NCHW network;
- ``new``: what ``vreact train forecaster`` does now: the windows decoded once into memory
  (:mod:`vreact.data.cache`, the same batches bit for bit) and the channels-last network
  (:func:`vreact.train.forecaster.prepare`).

Each repeat times ``old`` then ``new``; the report gives per variant the median over
repeats of iterations/s (wall and per CPU second of this process), the data and step
milliseconds per iteration, and the within-repeat ratio new / old.

Sampler (the cpu preset: N = 10, teacher 10,000 sequences, 16 episodes per update, 4
epochs), in this process on one torch thread (as a rollout worker): ``old`` plays the
episodes one by one (:func:`vreact.train.sampler._rollout`), ``new`` plays them in lockstep
groups (:func:`vreact.train.sampler.rollout_group`); then the update. Updates/s is
``1 / (16 episodes / (workers * episodes/s) + update s)`` for the preset's 2 workers
(``--sampler-workers``): derived from in-process figures, labelled ``derived``.

Without ``--data`` a small training set is recorded first (``--episodes``, 64 px, mixed
policy) into a temporary directory. ``--quick``: a few seconds' smoke run (tests use it).

    PYTHONPATH=src python benchmarks/train_throughput.py --data runs/data/train_off
    PYTHONPATH=src python benchmarks/train_throughput.py --quick

Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from dataclasses import asdict

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402


def _load() -> list[float]:
    try:
        return list(os.getloadavg())
    except OSError:  # pragma: no cover
        return []


def record(out: str, episodes: int, image_size: int) -> None:
    from vreact.data.generate import main as generate

    generate(
        {
            "out": out,
            "split": "train",
            "episodes": episodes,
            "image_size": image_size,
            "workers": 1,
            "progress": False,
            "camera_offset_deg": 12.0,
        }
    )


# ---------------------------------------------------------------------------- forecaster
def _forecaster_block(variant: str, data: str, iterations: int, image_size: int) -> dict:
    from torch.utils.data import DataLoader

    from vreact.data.cache import cache_windows
    from vreact.data.dataset import ThrowWindows
    from vreact.forecast.model import Forecaster, ForecasterConfig
    from vreact.train import forecaster as tf

    cfg = tf.TrainConfig.for_preset("cpu", data=data, out="-", image_size=image_size)
    torch.manual_seed(cfg.seed)
    ds = ThrowWindows(data)
    order = tf.EpochBatches(len(ds), cfg.batch_size, cfg.seed, 0)
    t_build = time.perf_counter()
    if variant == "old":
        batches = iter(DataLoader(ds, batch_sampler=order, num_workers=0))
    else:
        cache = cache_windows(ds)
        batches = (cache.batch(i) for i in order)
    build_s = time.perf_counter() - t_build
    fcfg = ForecasterConfig(cfg.backbone, cfg.image_size, cfg.heads, cfg.frame, cfg.state_inputs)
    model = Forecaster(fcfg)
    if variant == "new":
        tf.prepare(model)
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    tf.train_step(model, opt, next(batches), cfg.weights)  # warm-up (allocator, kernels)
    data_s = step_s = 0.0
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(iterations):
        t0 = time.perf_counter()
        batch = next(batches)
        t1 = time.perf_counter()
        tf.train_step(model, opt, batch, cfg.weights)
        step_s += time.perf_counter() - t1
        data_s += t1 - t0
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    ds.close()
    return {
        "it_per_s": iterations / wall,
        "cpu_it_per_s": iterations / cpu,  # per CPU second of this process (all threads)
        "data_ms": 1e3 * data_s / iterations,
        "step_ms": 1e3 * step_s / iterations,
        "setup_s": build_s,
        "windows": len(ds),
    }


# ---------------------------------------------------------------------------- sampler
def _sampler_block(variant: str, episodes: int, group: int) -> dict:
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.jobs import one_torch_thread
    from vreact.plan.learned_sampler import SamplerPolicy
    from vreact.train import sampler as ts

    cfg = ts.SamplerTrainConfig.for_preset("cpu", forecaster=ts.default_forecaster(), out="-")
    torch.manual_seed(cfg.seed)
    net = load_forecaster(cfg.forecaster)
    policy = SamplerPolicy(ts._sampler_config(cfg, net))
    opt = torch.optim.Adam(policy.parameters(), lr=cfg.lr)
    worker = ts.Rollouts(asdict(cfg))
    ids = list(range(episodes + group))
    tasks = ts._episode_tasks(cfg, ts._weights(policy), "train", ids, 0, True)
    warm, tasks = tasks[episodes:], tasks[:episodes]
    with one_torch_thread():
        # warm-up, untimed: builds the worker's env(s) and renderer(s), as once per training
        worker.run(warm[0]) if variant == "old" else worker.run(warm)
        w0, c0 = time.perf_counter(), time.process_time()
        if variant == "old":
            eps = [worker.run(t) for t in tasks]
        else:
            eps = [e for g in ts.group_tasks(tasks, group) for e in worker.run(g)]
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        steps = sum(len(e["rewards"]) for e in eps)
        batch = (eps * (cfg.episodes_per_update // len(eps) + 1))[: cfg.episodes_per_update]
        u0 = time.perf_counter()
        ts.update(policy, opt, batch, cfg)
        update_s = time.perf_counter() - u0
    worker.close()
    return {
        "episodes_per_s": episodes / wall,
        "steps_per_s": steps / wall,
        "cpu_steps_per_s": steps / cpu,
        "ms_per_step": 1e3 * wall / steps,
        "update_s": update_s,
        "steps": steps,
    }


def _summary(blocks: list[dict], keys: tuple[str, ...]) -> dict:
    return {k: statistics.median(b[k] for b in blocks) for k in keys}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", help="training dataset directory (default: record one)")
    ap.add_argument("--episodes", type=int, default=60, help="episodes to record without --data")
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--iterations", type=int, default=20, help="forecaster iterations per block")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sampler-episodes", type=int, default=16, help="episodes per block")
    ap.add_argument("--sampler-workers", type=int, default=2, help="for the derived updates/s")
    ap.add_argument("--group", type=int, default=None, help="lockstep group (default: preset)")
    ap.add_argument("--skip-sampler", action="store_true")
    ap.add_argument("--skip-forecaster", action="store_true")
    ap.add_argument("--quick", action="store_true", help="tiny smoke run (seconds)")
    a = ap.parse_args(argv)
    if a.quick:
        a.episodes, a.iterations, a.repeats, a.sampler_episodes = 6, 1, 1, 1
        a.image_size = 16  # the sampler still plays at 64 px (the shipped forecaster)
        a.group = a.group or 2
    from vreact.train import sampler as ts

    group = a.group or ts.LOCKSTEP
    load_before = _load()
    res: dict = {"benchmark": "train_throughput", "torch_threads": torch.get_num_threads()}
    with tempfile.TemporaryDirectory() as tmp:
        data = a.data
        if not a.skip_forecaster and data is None:
            data = os.path.join(tmp, "data")
            record(data, a.episodes, a.image_size)
        fkeys = ("it_per_s", "cpu_it_per_s", "data_ms", "step_ms")
        skeys = ("episodes_per_s", "steps_per_s", "cpu_steps_per_s", "ms_per_step", "update_s")
        blocks: dict[str, list[dict]] = {"old": [], "new": []}
        sblocks: dict[str, list[dict]] = {"old": [], "new": []}
        for _ in range(a.repeats):
            for v in ("old", "new"):
                if not a.skip_forecaster:
                    blocks[v].append(_forecaster_block(v, data, a.iterations, a.image_size))
            for v in ("old", "new"):
                if not a.skip_sampler:
                    sblocks[v].append(_sampler_block(v, a.sampler_episodes, group))
    if not a.skip_forecaster:
        f = {v: _summary(b, fkeys) for v, b in blocks.items()}
        pairs = list(zip(blocks["old"], blocks["new"], strict=True))
        ratios = [n["it_per_s"] / o["it_per_s"] for o, n in pairs]
        cpu_r = [n["cpu_it_per_s"] / o["cpu_it_per_s"] for o, n in pairs]
        res["forecaster"] = {
            **f,
            "ratio_new_old": statistics.median(ratios),
            "ratio_per_repeat": ratios,
            "cpu_ratio_new_old": statistics.median(cpu_r),
            "windows": blocks["old"][0]["windows"],
            "cache_setup_s": statistics.median(b["setup_s"] for b in blocks["new"]),
            "iterations_per_block": a.iterations,
            # the cpu preset's 4,000 iterations at the measured rate (minutes)
            "preset_minutes": {v: 4000 / f[v]["it_per_s"] / 60 for v in f},
        }
        res["forecaster_it_per_s"] = {v: f[v]["it_per_s"] for v in f}
    if not a.skip_sampler:
        s = {v: _summary(b, skeys) for v, b in sblocks.items()}
        from vreact.configs import preset_values

        per_update = preset_values("sampler", "cpu").get(
            "episodes_per_update", ts.SamplerTrainConfig.episodes_per_update
        )
        for v in s:  # derived: the preset's workers play an update's episodes in parallel
            s[v]["updates_per_s_derived"] = 1.0 / (
                per_update / (a.sampler_workers * s[v]["episodes_per_s"]) + s[v]["update_s"]
            )
        pairs = list(zip(sblocks["old"], sblocks["new"], strict=True))
        ratios = [n["steps_per_s"] / o["steps_per_s"] for o, n in pairs]
        res["sampler"] = {
            **s,
            "ratio_new_old": statistics.median(ratios),
            "ratio_per_repeat": ratios,
            "group": group,
            "episodes_per_block": a.sampler_episodes,
        }
        res["sampler_updates_per_s"] = {v: s[v]["updates_per_s_derived"] for v in s}
    res["repeats"] = a.repeats
    res["load_avg"] = {"before": load_before, "after": _load()}
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
