"""``vreact experiment NAME``: the command (:func:`main`, :func:`add_parser`). It checks
the options, plans the experiment's cells (and retrain steps), records them in
``OUT/experiment.json`` and runs the plan (:mod:`vreact.experiments.runner`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from vreact.experiments import runner
from vreact.experiments.catalogue import EXPERIMENT_NAMES, EXPERIMENTS
from vreact.experiments.cells import build_cells, select_cells
from vreact.experiments.models import check_models, default_models, model_weights
from vreact.experiments.records import (
    EXPERIMENT_FILE,
    cell_done,
    check_cell_dir,
    experiment_dir,
    experiment_key,
    new_record,
    now,
    register_experiment,
)
from vreact.experiments.retrain import forecast_data_plan, steps_of
from vreact.experiments.settings import PRESET_NAMES, SETTING_KEYS, resolve_settings
from vreact.jobs import BACKENDS, check_backend, jsonable, write_json
from vreact.jobs.graph import Step as GraphStep
from vreact.jobs.graph import run_steps
from vreact.jobs.paths import portable, record_path

DESCRIPTION = "``vreact experiment NAME``: every experiment of the paper, one command each."

CFG_KEYS = ("name", "preset", "out", "workers", "backend", "ray_address", "retrain", "only")
CFG_KEYS += ("device",)
CFG_KEYS += ("progress", "forecaster", "cpp", "sampler_run", "model", "data") + SETTING_KEYS


def main(cfg: dict) -> dict:
    """``vreact experiment``: cfg keys name (or experiment), preset (cpu), out (required),
    workers, backend, ray_address, retrain, only (cell names / patterns), progress; model
    runs forecaster, cpp, sampler_run, model (default: the preset's); data (forecast-error
    recordings); settings overrides episodes, image_size, n_samples, seed, ... (see
    PRESET_SETTINGS). Returns {experiment, out, cells: {name: status}}."""
    cfg = {k: v for k, v in cfg.items() if k not in ("command", "fn") and v is not None}
    if "experiment" in cfg:
        cfg.setdefault("name", cfg.pop("experiment"))
    unknown = set(cfg) - set(CFG_KEYS)
    if unknown:
        raise ValueError(f"unknown experiment options {sorted(unknown)}; allowed: {CFG_KEYS}")
    name = cfg.get("name")
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; allowed: {', '.join(EXPERIMENT_NAMES)}")
    preset = cfg.get("preset", "cpu")
    if preset not in PRESET_NAMES:
        raise ValueError(f"unknown preset {preset!r}; allowed: {', '.join(PRESET_NAMES)}")
    if not cfg.get("out"):
        raise ValueError("experiment needs --out DIR")
    backend = cfg.get("backend", "process")
    from vreact import checks

    workers = checks.workers(cfg.get("workers", 1))
    if cfg.get("seed") is not None:
        checks.count(cfg["seed"], "--seed", 0)
    out = checks.out_dir(cfg["out"], create=False)
    check_backend(backend, cfg.get("ray_address"), connect=True)
    settings = resolve_settings(preset, cfg)
    models = default_models(preset)
    for role, key in (("forecaster", "forecaster"), ("cpp", "cpp"), ("sampler", "sampler_run")):
        if cfg.get(key):
            models[role] = str(Path(cfg[key]).resolve())
    if cfg.get("model"):
        models["modelfree"] = str(Path(cfg["model"]).resolve())
    identity = {
        "preset": preset,
        "code_version": runner.current_code_version(),
        "settings": settings,
        # relative to OUT (or checkpoints/NAME: shipped), and by content
        "models": {role: record_path(p, out) for role, p in models.items()},
        "model_weights": model_weights(models),
    }
    run = experiment_dir(out, identity)
    saved = run.check()

    retrain = bool(cfg.get("retrain"))
    data_step = None
    forecast_data = None
    if EXPERIMENTS[name].readout == "forecast":
        forecast_data, data_step = forecast_data_plan(cfg, out, preset, settings, saved)
    cells = build_cells(
        name,
        preset,
        settings,
        models,
        retrain=retrain,
        out=out,
        workers=workers,
        forecast_data=forecast_data,
    )
    selected = select_cells(cells, cfg.get("only"))
    check_models(selected, models, preset, settings["image_size"])
    for role, model_run in models.items():  # the weights are the ones their JSON records
        checks.verify_weights(model_run, role)
    for c in selected:
        check_cell_dir(out, c)

    key = experiment_key(name, retrain)
    run_opts = {"workers": workers, "backend": backend, "progress": cfg.get("progress", True)}
    if cfg.get("ray_address"):
        run_opts["ray_address"] = cfg["ray_address"]
    if cfg.get("device"):
        run_opts["device"] = cfg["device"]
    runtime = {"backend": backend, "ray_address": cfg.get("ray_address")}
    if workers > 1:  # the sampler's rollout workers too (the records do not change)
        runtime["workers"] = workers
    with run.open():
        record = (run.read_saved() if saved else None) or new_record(identity)
        if forecast_data:
            record["forecast_data"] = forecast_data
        entry = register_experiment(record, out, key, name, retrain, cells)

        def save() -> None:
            write_json(out / EXPERIMENT_FILE, portable(record, out))

        save()
        statuses: dict[str, str] = {}
        plan = runner.experiment_plan(
            out, selected, data_step, run_opts, runtime, cfg.get("device")
        )
        for c in selected:
            if c.skip:
                statuses[c.name] = f"skipped: {c.skip}"
                print(f"[experiment] {c.name}: skipped ({c.skip})", flush=True)
            elif cell_done(out, c):
                statuses[c.name] = "done (skipped: finished before)"
                print(f"[experiment] {c.name}: finished before, skipped", flush=True)
                entry["status"][c.name] = "done"
        kinds = {s.out: s for s in ([data_step] if data_step else []) + steps_of(selected)}

        def started(step: GraphStep) -> None:
            if step.key in kinds:
                s = kinds[step.key]
                record["retrain_steps"][s.out] = {"kind": s.kind, "status": "running"}
                if s is not data_step:
                    record["retrain_steps"][s.out]["cfg"] = jsonable(s.cfg)
            else:
                print(f"[experiment] {step.key}: {step.args[1].label}", flush=True)
                entry["status"][step.key] = "running"
            save()

        def finished(step: GraphStep, result) -> None:
            if step.key in kinds:
                record["retrain_steps"][step.key]["status"] = "done"
            else:
                entry["status"][step.key] = "done" if cell_done(out, step.args[1]) else "unfinished"
                statuses[step.key] = entry["status"][step.key]
            record["updated"] = now()
            save()

        run_steps(plan, backend, cfg.get("ray_address"), started, finished)
    print(f"[experiment] {key}: wrote {out / EXPERIMENT_FILE}; `vreact report {out}` tabulates")
    return {"experiment": name, "retrain": retrain, "out": str(out), "cells": statuses}


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``experiment`` to the ``vreact`` subcommands (``sub``: argparse subparsers)."""
    s = sub.add_parser(
        "experiment",
        help="run one experiment of the paper (all its evaluation cells, resumable)",
        description=DESCRIPTION,
        epilog="experiments: " + "; ".join(f"{e.name}: {e.title}" for e in EXPERIMENTS.values()),
    )
    s.add_argument(
        "name", metavar="NAME", choices=EXPERIMENT_NAMES, help=", ".join(EXPERIMENT_NAMES)
    )
    s.add_argument("--preset", default="cpu", choices=PRESET_NAMES)
    s.add_argument("--out", required=True, help="experiment directory (resumed if it exists)")
    s.add_argument("--workers", type=int, default=1, help="episode workers per cell")
    s.add_argument("--backend", default="process", choices=BACKENDS)
    s.add_argument("--ray-address", dest="ray_address", default=None)
    s.add_argument("--device", default=None, help="planner device of the cells (cpu, cuda)")
    s.add_argument(
        "--retrain",
        action="store_true",
        help="mobility, noise, unseen: retrain the models under each condition first",
    )
    s.add_argument("--only", nargs="+", metavar="CELL", default=None, help="cell names/patterns")
    s.add_argument("--episodes", type=int, default=None, help="override the preset's episodes")
    s.add_argument("--image-size", dest="image_size", type=int, default=None)
    s.add_argument("--n-samples", dest="n_samples", type=int, default=None, help="default N")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--forecaster", default=None, help="forecaster run (default: the preset's)")
    s.add_argument("--cpp", default=None, help="CPP run (default: the preset's)")
    s.add_argument("--sampler-run", dest="sampler_run", default=None, help="sampler run")
    s.add_argument("--model", default=None, help="model-free run (default: the preset's)")
    s.add_argument("--data", default=None, help="forecast-error: recordings (vreact generate)")
    s.add_argument("--no-progress", dest="progress", action="store_false", default=None)
    s.set_defaults(fn=_cli)
    return s


def _cli(args) -> None:
    main(vars(args))
