"""``vreact experiment NAME``: the command (:func:`main`, its :class:`ExperimentConfig`). It checks
the options, plans the experiment's cells (and retrain steps), records them in
``OUT/experiment.json`` and runs the plan (:mod:`vreact.experiments.runner`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vreact.configs import PRESET_NAMES, arg, backend_arg, check_keys, field_names, ray_address_arg
from vreact.configs import settings as given_settings
from vreact.errors import UsageError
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
from vreact.experiments.settings import SETTING_KEYS, resolve_settings
from vreact.jobs import check_backend, jsonable, write_json
from vreact.jobs.graph import Step as GraphStep
from vreact.jobs.graph import run_steps
from vreact.jobs.paths import portable, record_path
from vreact.log import note

DESCRIPTION = "``vreact experiment NAME``: every experiment of the paper, one command each."


@dataclass(frozen=True)
class ExperimentConfig:
    """run one experiment of the paper (all its evaluation cells, resumable)

    The settings left None (episodes, image_size, n_samples, seed, ...) are the preset's
    (``vreact.configs.presets.EXPERIMENT``)."""

    name: str = arg(help=", ".join(EXPERIMENT_NAMES), positional=True, choices=EXPERIMENT_NAMES)
    out: str = arg(help="experiment directory (resumed if it exists)")
    preset: str = arg("cpu", choices=PRESET_NAMES)
    workers: int = arg(1, "episode workers per cell")
    batch_size: int | None = arg(
        None, "episodes each worker steps in lockstep (the same results for any value)"
    )
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()
    device: str | None = arg(
        None,
        "device of the cells' forecaster and planner and of the retrained models' "
        "trainers (cpu, cuda; not part of any recipe)",
    )
    retrain: bool = arg(
        False, "mobility, noise, unseen: retrain the models under each condition first"
    )
    models_only: bool = arg(
        False,
        "with --retrain: train the models of the selected cells (their data, forecasters and "
        "samplers) and run no cell; a later run without it evaluates them",
    )
    published: str | None = arg(
        None,
        "with --retrain: a folder of published retrained models (CONDITION/forecaster, "
        "CONDITION/sampler-mobM: the checkout's models/retrained); each model found there is "
        "taken (copied, hash-checked on load) instead of trained, and a condition whose "
        "forecaster is there records no training data; the others are trained",
    )
    only: list[str] | None = arg(None, "cell names/patterns", nargs="+", metavar="CELL")
    agents: list[str] | None = arg(
        None,
        "more agents to run in the experiment's cells beside its methods: registered names, "
        "package.module:factory, or entry points of vreact.agents (docs/benchmark.md)",
        nargs="+",
        metavar="AGENT",
    )
    episodes: int | None = arg(None, "override the preset's episodes")
    image_size: int | None = arg(None, "frame size (px; default: the preset's)")
    n_samples: int | None = arg(None, "default N")
    seed: int | None = arg(None)
    train_seed: int | None = arg(
        None,
        "with --retrain: seed of the retrained models' recordings, forecaster and sampler "
        "(default: --seed); another one measures the training spread (the cells keep --seed's "
        "throws; use its own --out)",
    )
    forecaster: str | None = arg(None, "forecaster run (default: the preset's)")
    cpp: str | None = arg(None, "CPP run (default: the preset's)")
    sampler_run: str | None = arg(None, "sampler run")
    model: str | None = arg(None, "model-free run (default: the preset's)")
    data: str | None = arg(None, "forecast-error: recordings (vreact generate)")
    progress: bool = arg(True, flag="--no-progress")
    record_episodes: int | None = arg(None, "forecast-error: test episodes to record", cli=False)
    forecast_max_samples: int | None = arg(None, "forecast-error: samples", cli=False)
    train_episodes: int | None = arg(None, "--retrain: episodes per condition", cli=False)
    val_episodes: int | None = arg(None, "--retrain: sampler validation episodes", cli=False)
    retrain_options: dict | None = arg(None, "--retrain: extra trainer options", cli=False)
    train_camera_offset_deg: float | None = arg(
        None, "--retrain: the recordings' camera offset (deg)", cli=False
    )


CFG_KEYS = field_names(ExperimentConfig)
assert set(SETTING_KEYS) <= set(CFG_KEYS), "every preset setting is an ExperimentConfig field"


def check_agents(agents) -> tuple[str, ...]:
    """The ``--agents`` given, each a registered agent or one from outside (a factory path
    or an entry point); a UsageError naming one that is neither."""
    from vreact.agents import registry
    from vreact.agents.interface import is_external

    agents = tuple(agents or ())
    for a in agents:
        if not isinstance(a, str) or (a not in registry.names() and not is_external(a)):
            raise UsageError(
                f"--agents: unknown agent {a!r}; use {', '.join(registry.names())}, "
                "package.module:factory, or an entry point of vreact.agents"
            )
    return agents


def main(cfg: dict | ExperimentConfig) -> dict:
    """``vreact experiment``: ``cfg`` an :class:`ExperimentConfig` or a dict of its fields:
    name (or experiment), preset (cpu), out (required),
    workers, backend, ray_address, retrain, only (cell names / patterns), progress; model
    runs forecaster, cpp, sampler_run, model (default: the preset's); data (forecast-error
    recordings); settings overrides episodes, image_size, n_samples, seed, ... (see
    PRESET_SETTINGS). Returns {experiment, out, cells: {name: status}}."""
    cfg = given_settings(cfg)
    if "experiment" in cfg:
        cfg.setdefault("name", cfg.pop("experiment"))
    check_keys(cfg, CFG_KEYS, "experiment")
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
    if cfg.get("models_only") and not cfg.get("retrain"):
        raise UsageError("--models-only trains the retrained models: add --retrain")
    if cfg.get("batch_size") is not None:
        from vreact.eval.batch import check_batch_size

        check_batch_size(cfg["batch_size"])
    if cfg.get("seed") is not None:
        checks.count(cfg["seed"], "--seed", 0)
    if cfg.get("train_seed") is not None:
        if not cfg.get("retrain"):
            raise UsageError("--train-seed seeds the retrained models: add --retrain")
        checks.count(cfg["train_seed"], "--train-seed", 0)
    out = checks.out_dir(cfg["out"], create=False)
    check_backend(backend, cfg.get("ray_address"), connect=True)
    if cfg.get("image_size") is None:  # the frame size of the models given, if they agree
        from vreact.agents.models import image_size_for

        given = (("forecaster", "forecaster"), ("cpp", "cpp"), ("modelfree", "model"))
        runs = {role: Path(cfg[key]) for role, key in given if cfg.get(key)}
        if (size := image_size_for(None, runs)) is not None:
            cfg["image_size"] = size
    extra = check_agents(cfg.get("agents"))
    settings = resolve_settings(preset, cfg)
    if cfg.get("train_seed") is not None:  # only when set: other experiments' identity as before
        settings["train_seed"] = int(cfg["train_seed"])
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
        agents=extra,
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
    if cfg.get("batch_size") is not None:  # lockstep episodes per worker: speed only
        run_opts["batch_size"] = cfg["batch_size"]
    runtime = {"backend": backend, "ray_address": cfg.get("ray_address")}
    if cfg.get("published"):
        if not retrain:
            raise UsageError("--published takes published retrained models: add --retrain")
        from vreact import checks

        runtime["published"] = str(
            checks.in_dir(cfg["published"], "--published", "e.g. models/retrained").resolve()
        )
    if workers > 1:  # the sampler's rollout workers too (the records do not change)
        runtime["workers"] = workers
    if cfg.get("device"):  # the trainers' device too (where they run, not their recipe)
        runtime["device"] = cfg["device"]
    if not cfg.get("progress", True):  # --no-progress: the retrain steps' bars too
        runtime["progress"] = False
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
            out,
            selected,
            data_step,
            run_opts,
            runtime,
            cfg.get("device"),
            cells_too=not cfg.get("models_only"),
        )
        for c in selected:
            if c.skip:
                statuses[c.name] = f"skipped: {c.skip}"
                note(f"[experiment] {c.name}: skipped ({c.skip})")
            elif cell_done(out, c):
                statuses[c.name] = "done (skipped: finished before)"
                note(f"[experiment] {c.name}: finished before, skipped")
                entry["status"][c.name] = "done"
        kinds = {s.out: s for s in ([data_step] if data_step else []) + steps_of(selected)}

        def started(step: GraphStep) -> None:
            if step.key in kinds:
                s = kinds[step.key]
                record["retrain_steps"][s.out] = {"kind": s.kind, "status": "running"}
                if s is not data_step:
                    record["retrain_steps"][s.out]["cfg"] = jsonable(s.cfg)
            else:
                note(f"[experiment] {step.key}: {step.args[1].label}")
                entry["status"][step.key] = "running"
            save()

        def finished(step: GraphStep, result) -> None:
            if step.key in kinds:
                record["retrain_steps"][step.key]["status"] = "done"
                if result == "published":  # taken from --published, not trained here
                    record["retrain_steps"][step.key]["published"] = True
            else:
                entry["status"][step.key] = "done" if cell_done(out, step.args[1]) else "unfinished"
                statuses[step.key] = entry["status"][step.key]
            record["updated"] = now()
            save()

        run_steps(plan, backend, cfg.get("ray_address"), started, finished)
    note(f"[experiment] {key}: wrote {out / EXPERIMENT_FILE}; `vreact report {out}` tabulates")
    return {"experiment": name, "retrain": retrain, "out": str(out), "cells": statuses}


def parser_options() -> dict:
    """The ``experiment`` subcommand's description and epilog (its options are
    :class:`ExperimentConfig`'s fields)."""
    return {
        "description": DESCRIPTION,
        "epilog": "experiments: " + "; ".join(f"{e.name}: {e.title}" for e in EXPERIMENTS.values()),
    }
