"""``vreact experiment NAME``: every experiment of the paper, one command each.

An experiment is data (:data:`EXPERIMENTS`): the methods it compares, the setting it varies
(``axis`` and ``values``) and what the report reads from each cell (its success rate, its
``per_category`` or ``per_difficulty`` breakdown, or forecast errors). :func:`build_cells`
turns it, for a preset, into *cells*: one ``vreact evaluate`` config (or one forecast-error
measurement) and a label each.

**Layout.** ``OUT/experiment.json`` records the preset, the code version
(:func:`vreact.jobs.code_version`), the settings, the model runs used and, per
experiment run into ``OUT``, its cells and their status. Every cell writes into
``OUT/<cell>/`` through ``vreact.eval.evaluate.main`` (so a cell resumes per episode) plus a
``cell.json`` saying which models it used (shipped or retrained); ``summary.json`` gets the
same record under ``experiment_cell``. Cell names are derived from the settings that define
a cell (``ours-full_N1000_mob0.6``), so experiments run into the same ``OUT`` share equal
cells (``category`` and ``difficulty`` read the same two cells) and never collide.

**Resume.** Re-running skips finished cells and resumes unfinished ones. An ``OUT`` made
with another preset, code version (``vreact`` version + git commit; uncommitted edits are
not compared), settings or model runs is refused, with how to start fresh.

**Order.** Cells run one after another, each with ``workers`` episode workers (the
simplest correct use of the machine: a cell's episodes are independent, and one pool at a
time never oversubscribes the cores). ``--only CELL ...`` (names or shell patterns) runs a
subset. With ``--backend ray [--ray-address ADDR]`` every retrain step and every cell is a
Ray task (:mod:`vreact.jobs.graph`) that starts when the steps it reads are done, so
independent conditions and cells run side by side on the cluster, each fanning its
episodes out as Ray tasks; a training step and every episode task ask for a GPU under
``--device cuda``. On a
cluster of several machines ``--out`` must be on a file system all nodes share.

**--retrain** (``mobility``, ``noise``, ``unseen``): the paper retrained its models under
each changed condition. The plan per condition: record training data under it
(``vreact generate``: movement noise, categories) -> train the forecaster -> (ours-full)
train the action sampler against it (with the condition's mobility) into
``OUT/models/<condition>/``; the cells of that condition evaluate those models. Steps are
shared where their inputs are equal (the recorder has no mobility setting, so every
mobility level shares the default data and forecaster and retrains only the sampler), and
each finished step is skipped on re-run. The sampler's rollouts run under the condition
too (its movement noise; for ``unseen``, the 15 seen categories only). The
``default`` condition (mobility 100%, no noise) is retrained too, so all levels share a
recipe. Without ``--retrain`` the shipped models are evaluated under the changed condition
(cheaper; a shipped sampler trained at 100% mobility cannot fly another mobility, so those
ours-full cells are skipped with that reason).

**Methods.** ``main``: CPP, CPP + KF, model-free (one cell: it samples no actions),
ME, ours-uniform, ours-full and the oracle (the MPC upper bound) at every N; ``horizon``:
ours-uniform only (a learned sampler reads forecasts of the H it was trained for, 3);
``forecast-error``: ``vreact evaluate-forecaster`` of the forecaster and the CPP on
recordings (``--data``; default ``runs/data/val2`` for the cpu preset, else a small test
recording made into ``OUT/data/forecast-test``); the others: ours-uniform and ours-full.
``--workers`` also sets the recorder's workers of a retrain plan and, above 1, the
sampler trainer's rollout workers (else its preset's); neither changes a record.

**Presets.** ``cpu``: 500 test episodes per cell (3 repeats for ``main``, 1 elsewhere),
N = 1000 where N is not varied, 64 px, the shipped ``checkpoints/*_cpu`` models. ``paper``:
5000 episodes, 300 px, N = 100000 where N is not varied (the paper's camera experiment
states N = 1e5; its mobility, difficulty and camera numbers match its N = 1e5 column),
3 repeats for ``main`` and ``unseen``, models ``checkpoints/*_paper`` (train them first).
"""

from __future__ import annotations

import copy
import fnmatch
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vreact.configs import (
    PRESET_NAMES,
    arg,
    backend_arg,
    check_keys,
    field_names,
    presets,
    ray_address_arg,
)
from vreact.configs import settings as given_settings
from vreact.jobs import RunDir, check_backend, jsonable, read_json_dict, write_json
from vreact.jobs.graph import Step as GraphStep
from vreact.jobs.graph import run_steps
from vreact.jobs.rundir import LOCK_FILE
from vreact.task.splits import run_counts

EXPERIMENT_FILE, CELL_FILE = "experiment.json", "cell.json"
# experiment.json entries that are the run's status, not its identity
STATUS_KEYS = ("experiments", "cells", "retrain_steps", "updated", "forecast_data")
STEP_SUFFIX = ".step.json"  # OUT/models/<condition>/<step>.step.json: the step finished
FORMAT = 1
N_VALUES = (10, 100, 1000, 10000, 100000)
NO_N_METHODS = ("modelfree",)  # no action sampler: one cell, whatever the N axis
RETRAINABLE_METHODS = ("ours-uniform", "ours-full")

METHOD_LABELS = {
    "cpp": "CPP",
    "cpp-kf": "CPP + Kalman filter",
    "modelfree": "Model-free",
    "me-uniform": "Ours, ME, uniform AS",
    "ours-uniform": "Ours, uniform AS",
    "ours-full": "Ours, full",
    "oracle": "MPC upper bound (oracle)",
    "ours": "Ours (forecaster)",
}

# What each preset fixes. Overridable from cfg (recorded in experiment.json).
PRESET_SETTINGS: dict[str, dict[str, Any]] = presets.EXPERIMENT  # vreact.configs.presets
SETTING_KEYS = tuple(PRESET_SETTINGS["cpu"])
DEFAULT_FORECAST_DATA = presets.EXPERIMENT_FORECAST_DATA

# Evaluate defaults of a cell (what an axis changes).
BASE = {"horizon": 3, "camera_mode": "agent", "mobility": 1.0, "movement_noise": 0.0}


@dataclass(frozen=True)
class Experiment:
    """One experiment of the paper. ``axis``: the evaluate key it varies (None: none);
    ``readout``: what the report reads per cell; ``repeats``: per preset."""

    name: str
    title: str
    methods: tuple[str, ...]
    axis: str | None = None
    values: tuple = ()
    readout: str = "success"  # success | per_category | per_difficulty | forecast
    repeats: dict = field(default_factory=lambda: {"cpu": 1, "paper": 1})
    retrain: bool = False  # --retrain allowed
    paper: str = ""  # where the paper's numbers are (REFERENCE.md)


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "main",
            "Success vs number of sampled action sequences N (H = 3)",
            ("cpp", "cpp-kf", "modelfree", "me-uniform", "ours-uniform", "ours-full", "oracle"),
            axis="n_samples",
            values=N_VALUES,
            repeats={"cpu": 3, "paper": 3},
            paper="REFERENCE.md, Headline results",
        ),
        Experiment(
            "category",
            "Per-category success",
            ("ours-uniform", "ours-full"),
            readout="per_category",
            paper="REFERENCE.md, Other results (per-category range)",
        ),
        Experiment(
            "difficulty",
            "Success by difficulty (collisions before the catch)",
            ("ours-uniform", "ours-full"),
            readout="per_difficulty",
            paper="REFERENCE.md, Other results (difficulty)",
        ),
        Experiment(
            "mobility",
            "Success vs mobility (share of the maximum acceleration)",
            ("ours-uniform", "ours-full"),
            axis="mobility",
            values=(1.0, 0.8, 0.6, 0.4, 0.2),
            retrain=True,
            paper="REFERENCE.md, Other results (mobility)",
        ),
        Experiment(
            "noise",
            "Success vs movement noise (std of the Gaussian drone displacement, m)",
            ("ours-uniform", "ours-full"),
            axis="movement_noise",
            values=(0.0, 0.01, 0.05, 0.1, 0.15),
            retrain=True,
            paper="the paper's noise figure (no numbers in REFERENCE.md)",
        ),
        Experiment(
            "unseen",
            "Unseen categories (train on 15, test on the 5 others)",
            ("ours-uniform", "ours-full"),
            axis="categories",
            values=("seen", "unseen"),
            repeats={"cpu": 1, "paper": 3},
            retrain=True,
            paper="REFERENCE.md, Other results (unseen categories)",
        ),
        Experiment(
            "camera",
            "Camera: ground-truth angles (GT), estimated (active), fixed",
            ("ours-uniform", "ours-full"),
            axis="camera_mode",
            values=("oracle", "agent", "fixed"),
            paper="REFERENCE.md, Other results (camera)",
        ),
        Experiment(
            "horizon",
            "Success vs planning horizon H",
            ("ours-uniform",),
            axis="horizon",
            values=(1, 2, 3, 4, 5, 6),
            paper="the paper's horizon figure (longer than H = 3 did worse)",
        ),
        Experiment(
            "forecast-error",
            "Forecast errors (L2) of position, velocity, acceleration: ours vs CPP",
            ("ours", "cpp"),
            readout="forecast",
            paper="REFERENCE.md, Other results (forecast error)",
        ),
    )
}
EXPERIMENT_NAMES = tuple(EXPERIMENTS)
CAMERA_LABELS = {"oracle": "GT", "agent": "estimated", "fixed": "fixed"}


@dataclass
class Cell:
    """One evaluation (``kind`` evaluate: ``cfg`` is an evaluate cfg without out/workers)
    or one forecast-error measurement (``kind`` forecast: cfg run, data, max_samples)."""

    name: str
    label: str
    kind: str
    cfg: dict
    axes: dict
    models_source: str = "shipped"  # shipped | retrained
    condition: str | None = None  # retrain condition (OUT/models/<condition>)
    notes: list = field(default_factory=list)
    skip: str | None = None  # why this cell cannot run (it is reported, not run)
    steps: list = field(default_factory=list)  # retrain steps it needs (outs)

    def record(self) -> dict:
        return jsonable(
            {
                "label": self.label,
                "kind": self.kind,
                "cfg": self.cfg,
                "axes": self.axes,
                "models_source": self.models_source,
                "condition": self.condition,
                "notes": self.notes,
            }
        )


@dataclass
class Step:
    """One retrain step: ``kind`` generate | forecaster | sampler, its trainer cfg."""

    kind: str
    out: str
    cfg: dict


# ---------------------------------------------------------------------------- models
def default_models(preset: str) -> dict[str, str]:
    """The model runs a preset evaluates by default (role -> run directory)."""
    from vreact.agents import CHECKPOINTS, DEFAULT_RUNS

    if preset == "cpu":
        return {role: str(path) for role, path in DEFAULT_RUNS.items()}
    return {role: str(CHECKPOINTS / f"{role}_paper") for role in DEFAULT_RUNS}


MODEL_FILES = {
    "forecaster": ("forecaster.json", "forecaster.safetensors"),
    "cpp": ("forecaster.json", "forecaster.safetensors"),
    "sampler": ("sampler.json", "sampler.safetensors"),
    "modelfree": ("config.json", "policy.safetensors"),
}
METHOD_ROLES = {
    "cpp": ("cpp",),
    "cpp-kf": ("cpp",),
    "me-uniform": ("forecaster",),
    "ours-uniform": ("forecaster",),
    "ours-full": ("forecaster", "sampler"),
    "modelfree": ("modelfree",),
    "oracle": (),
    "ours": ("forecaster",),
}


def make_command(role: str, run: str, preset: str, models: dict) -> str:
    """The command(s) that produce model run ``run`` for ``role``."""
    size = PRESET_SETTINGS[preset]["image_size"]
    train, val = (
        ("runs/data/train", "runs/data/val")
        if preset == "cpu"
        else (
            "runs/data/train_paper",
            "runs/data/val_paper",
        )
    )
    episodes = (2000, 300) if preset == "cpu" else (20000, 5000)
    data = (
        f"vreact generate --split train --episodes {episodes[0]} --image-size {size} "
        f"--workers 2 --out {train} && vreact generate --split val --episodes {episodes[1]} "
        f"--image-size {size} --workers 2 --out {val} && "
    )
    fc = f"vreact train forecaster --data {train} --val-data {val} --preset {preset}"
    if role == "forecaster":
        return data + f"{fc} --out {run}"
    if role == "cpp":
        return data + f"{fc} --heads position --out {run}"
    if role == "sampler":
        fc_run = models["forecaster"]
        return f"vreact train sampler --forecaster {fc_run} --preset {preset} --out {run}"
    return f"vreact train modelfree --preset {preset} --image-size {size} --out {run}"


def missing_model_files(run: str, role: str) -> list[str]:
    return [str(Path(run) / f) for f in MODEL_FILES[role] if not (Path(run) / f).is_file()]


def model_image_size(run: str, role: str) -> int | None:
    """The frame size a model run was trained on, where its config says."""
    if role in ("forecaster", "cpp"):
        d = read_json_dict(Path(run) / "forecaster.json") or {}
        return (d.get("model") or {}).get("image_size")
    if role == "modelfree":
        return (read_json_dict(Path(run) / "config.json") or {}).get("image_size")
    return None


def sampler_mismatch(run: str, mobility: float, horizon: int) -> str | None:
    """Why the sampler in ``run`` cannot fly (mobility, horizon), or None."""
    from vreact.world.drone import MAX_ACCELERATION

    cfg = (read_json_dict(Path(run) / "sampler.json") or {}).get("sampler") or {}
    acc = cfg.get("max_acceleration")
    if acc is not None and abs(float(acc) - MAX_ACCELERATION * mobility) > 1e-6:
        return (
            f"the sampler {run} was trained for {float(acc):g} m/s^2 "
            f"({float(acc) / MAX_ACCELERATION:.0%} mobility), this cell flies {mobility:.0%}: "
            "run with --retrain to train a sampler for it"
        )
    h = cfg.get("horizon")
    if h is not None and int(h) != int(horizon):
        return f"the sampler {run} reads H = {h} forecasts, this cell plans with H = {horizon}"
    return None


# ---------------------------------------------------------------------------- cells
def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def cell_name(method: str, ev: dict, repeats: int, retrained: bool) -> str:
    """A name made of the settings that define the cell (shared cells share a name)."""
    parts = [method]
    if method not in NO_N_METHODS:
        parts.append(f"N{ev['n_samples']}")
    if ev["horizon"] != BASE["horizon"]:
        parts.append(f"H{ev['horizon']}")
    if ev["mobility"] != BASE["mobility"]:
        parts.append(f"mob{_fmt(float(ev['mobility']))}")
    if ev["movement_noise"] != BASE["movement_noise"]:
        parts.append(f"noise{_fmt(float(ev['movement_noise']))}")
    if ev["camera_mode"] != BASE["camera_mode"]:
        parts.append(f"cam-{ev['camera_mode']}")
    if ev.get("categories"):
        parts.append(f"cat-{ev['categories']}")
    if repeats != 1:
        parts.append(f"x{repeats}")
    if retrained:
        parts.append("retrained")
    return "_".join(parts)


def cell_label(method: str, ev: dict, axis: str | None) -> str:
    label = METHOD_LABELS.get(method, method)
    bits = []
    if method not in NO_N_METHODS:
        bits.append(f"N={ev['n_samples']}")
    if axis == "horizon" or ev["horizon"] != BASE["horizon"]:
        bits.append(f"H={ev['horizon']}")
    if axis == "mobility":
        bits.append(f"mobility {float(ev['mobility']):.0%}")
    if axis == "movement_noise":
        bits.append(f"noise {_fmt(float(ev['movement_noise']))}")
    if axis == "camera_mode":
        bits.append(f"camera {CAMERA_LABELS[ev['camera_mode']]}")
    if axis == "categories":
        bits.append(f"{ev['categories']} categories")
    return label + (f" ({', '.join(bits)})" if bits else "")


def retrain_condition(exp: Experiment, ev: dict) -> tuple[str, dict]:
    """(condition directory name, {movement_noise, categories}) of the training data."""
    noise = float(ev["movement_noise"])
    cats = "seen" if exp.name == "unseen" else None
    parts = []
    if noise:
        parts.append(f"noise-{_fmt(noise)}")
    if cats:
        parts.append("seen-categories")
    return ("_".join(parts) or "default"), {"movement_noise": noise, "categories": cats}


def retrain_steps(
    exp: Experiment, method: str, ev: dict, settings: dict, out: Path, preset: str, workers: int
) -> tuple[str, list[Step], dict, list[str]]:
    """(condition, steps, model runs, notes) that retrain ``method`` for the cell ``ev``."""
    cond, data = retrain_condition(exp, ev)
    root = (out / "models" / cond).resolve()
    size = settings["image_size"]
    steps = []
    for split, n in (("train", settings["train_episodes"]), ("val", settings["val_episodes"])):
        gcfg = {
            "split": split,
            "episodes": n,
            "policy": "mixed",
            "workers": workers,
            "seed": settings["seed"],
            "image_size": size,
            "movement_noise": data["movement_noise"],
            "categories": data["categories"],
            "out": str(root / f"data-{split}"),
        }
        if split == "train" and settings["train_camera_offset_deg"]:
            gcfg["camera_offset_deg"] = settings["train_camera_offset_deg"]
        steps.append(Step("generate", gcfg["out"], gcfg))
    fcfg = {
        "data": str(root / "data-train"),
        "val_data": str(root / "data-val"),
        "preset": preset,
        "image_size": size,
        **settings["retrain_options"]["forecaster"],
        "out": str(root / "forecaster"),
    }
    steps.append(Step("forecaster", fcfg["out"], fcfg))
    models = {"forecaster": fcfg["out"]}
    notes = [f"retrained under condition {cond} into {root}"]
    if method == "ours-full":
        mob = float(ev["mobility"])
        scfg = {
            "forecaster": fcfg["out"],
            "preset": preset,
            "mobility": mob,
            "image_size": size,
            "seed": settings["seed"],
            **settings["retrain_options"]["sampler"],
            "out": str(root / f"sampler-mob{_fmt(mob)}"),
        }
        if data["movement_noise"]:  # only when set: the default condition's recipe unchanged
            scfg["movement_noise"] = data["movement_noise"]
        if data["categories"]:
            scfg["categories"] = data["categories"]
        steps.append(Step("sampler", scfg["out"], scfg))
        models["sampler"] = scfg["out"]
    return cond, steps, models, notes


def resolve_settings(preset: str, cfg: dict) -> dict:
    settings = copy.deepcopy(PRESET_SETTINGS[preset])
    for key in SETTING_KEYS:
        if cfg.get(key) is not None:
            if key == "retrain_options":
                for k in ("forecaster", "sampler"):
                    settings[key][k].update(cfg[key].get(k) or {})
            else:
                settings[key] = cfg[key]
    from vreact import checks
    from vreact.config import IMAGE_SIZE_RANGE

    run_counts("test", settings["episodes"])
    checks.count(settings["image_size"], "image_size", *IMAGE_SIZE_RANGE, " px")
    checks.count(settings["n_samples"], "n_samples", 1)
    checks.planner_memory(settings["n_samples"], 3, "n_samples")
    run_counts("train", settings["train_episodes"], flag="train_episodes")
    run_counts("val", settings["val_episodes"], flag="val_episodes")
    return settings


def build_cells(
    name: str,
    preset: str,
    settings: dict,
    models: dict,
    *,
    retrain: bool = False,
    out: str | Path = ".",
    workers: int = 1,
    forecast_data: str | None = None,
) -> list[Cell]:
    """The cells of experiment ``name`` under ``preset`` (``settings``: resolved preset
    settings, ``models``: role -> run directory)."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; allowed: {', '.join(EXPERIMENT_NAMES)}")
    exp = EXPERIMENTS[name]
    if retrain and not exp.retrain:
        allowed = ", ".join(e.name for e in EXPERIMENTS.values() if e.retrain)
        raise ValueError(f"--retrain applies to {allowed}, not to {name}")
    out = Path(out)
    repeats = exp.repeats[preset]
    cells: list[Cell] = []
    if exp.readout == "forecast":
        for method in exp.methods:
            role = "forecaster" if method == "ours" else "cpp"
            cfg = {
                "run": models[role],
                "data": forecast_data,
                "max_samples": settings["forecast_max_samples"],
            }
            cells.append(
                Cell(
                    name=f"forecast-error_{method}",
                    label=f"{METHOD_LABELS[method]} forecast errors",
                    kind="forecast",
                    cfg=cfg,
                    axes={"method": method},
                )
            )
        return cells
    for method in exp.methods:
        values = exp.values if exp.axis else (None,)
        if exp.axis == "n_samples" and method in NO_N_METHODS:
            values = (settings["n_samples"],)
        for value in values:
            ev = {
                "agent": method,
                "split": "test",
                "episodes": settings["episodes"],
                "repeats": repeats,
                "seed": settings["seed"],
                "n_samples": settings["n_samples"],
                "image_size": settings["image_size"],
                **BASE,
            }
            if exp.axis:
                ev[exp.axis] = value
            runs = {role: models[role] for role in METHOD_ROLES[method]}
            retrained = retrain and method in RETRAINABLE_METHODS
            cell = Cell(
                name=cell_name(method, ev, repeats, retrained),
                label=cell_label(method, ev, exp.axis),
                kind="evaluate",
                cfg={},
                axes={
                    "method": method,
                    "n": ev["n_samples"] if method not in NO_N_METHODS else None,
                    "horizon": ev["horizon"],
                    "mobility": ev["mobility"],
                    "noise": ev["movement_noise"],
                    "camera": ev["camera_mode"],
                    "categories": ev.get("categories"),
                    "retrained": retrained,
                },
            )
            if retrained:
                cond, steps, runs, notes = retrain_steps(
                    exp, method, ev, settings, out, preset, workers
                )
                cell.models_source = "retrained"
                cell.condition = cond + (
                    f"/sampler-mob{_fmt(float(ev['mobility']))}" if method == "ours-full" else ""
                )
                cell.steps, cell.notes = steps, notes
                cell.label += " [retrained]"
            elif method == "ours-full":
                cell.skip = sampler_mismatch(runs["sampler"], ev["mobility"], ev["horizon"])
            if "forecaster" in runs or "cpp" in runs:
                ev["forecaster"] = runs.get("forecaster") or runs.get("cpp")
            if "sampler" in runs:
                ev["sampler_run"] = runs["sampler"]
            if "modelfree" in runs:
                ev["model"] = runs["modelfree"]
            if ev.get("categories") is None:
                ev.pop("categories", None)
            cell.cfg = ev
            cells.append(cell)
    return cells


def select_cells(cells: list[Cell], only: list[str] | None) -> list[Cell]:
    """The cells whose name or label matches one of ``only`` (shell patterns)."""
    if not only:
        return cells
    picked, unmatched = [], []
    for pattern in only:
        hits = [c for c in cells if fnmatch.fnmatchcase(c.name, pattern) or c.label == pattern]
        if not hits:
            unmatched.append(pattern)
        picked += [c for c in hits if c not in picked]
    if unmatched:
        raise ValueError(
            f"--only {', '.join(unmatched)} matches no cell; the cells: "
            + ", ".join(c.name for c in cells)
        )
    return [c for c in cells if c in picked]


def check_models(cells: list[Cell], models: dict, preset: str, image_size: int) -> None:
    """Refuse missing (or wrong-size) model runs the selected cells evaluate, naming the
    command that makes each; runs a retrain step makes are not checked."""
    produced = {s.out for c in cells for s in c.steps}
    needed: dict[tuple[str, str], list[str]] = {}
    for c in cells:
        methods = (c.axes["method"],)
        for role in (r for m in methods for r in METHOD_ROLES[m]):
            run = models[role]
            if c.models_source == "retrained" and role in ("forecaster", "sampler"):
                continue
            if run in produced:
                continue
            needed.setdefault((role, run), []).append(c.name)
    problems = []
    for (role, run), names in needed.items():
        missing = missing_model_files(run, role)
        if missing:
            problems.append(
                f"the {role} run {run} is missing ({', '.join(missing)}), needed by "
                f"{', '.join(names[:3])}{' ...' if len(names) > 3 else ''}; make it with: "
                f"{make_command(role, run, preset, models)}"
            )
            continue
        size = model_image_size(run, role)
        if size is not None and int(size) != int(image_size):
            raise ValueError(
                f"the {role} run {run} was trained on {size} px frames but the {preset} preset "
                f"renders {image_size} px; pass models of that preset (--forecaster, --cpp, "
                f"--sampler-run, --model) or --image-size {size}"
            )
    if problems:
        raise FileNotFoundError("missing model runs: " + "; ".join(problems))


# ---------------------------------------------------------------------------- runners
# Module-level so the tests can replace them (monkeypatch) with fast fakes.
def run_evaluate(cfg: dict) -> dict:
    from vreact.eval import evaluate

    return evaluate.main(cfg)


def run_forecast_errors(cfg: dict) -> dict:
    from vreact.eval import forecaster as evaluate

    return evaluate.main(cfg)


def run_generate(cfg: dict) -> dict:
    from vreact.data import generate

    return generate.main(cfg)


def run_train_forecaster(cfg: dict) -> dict:
    from vreact.train import forecaster

    return forecaster.main(cfg)


def run_train_sampler(cfg: dict) -> dict:
    from vreact.train import sampler

    return sampler.main(cfg)


def current_code_version() -> dict:
    from vreact.jobs import code_version

    return code_version()


STEP_RUNNERS = {
    "generate": "run_generate",
    "forecaster": "run_train_forecaster",
    "sampler": "run_train_sampler",
}


# ---------------------------------------------------------------------------- files
def _fresh(out: Path) -> str:
    return f"use a new --out, or delete {out} to start fresh"


def experiment_dir(out: Path, identity: dict) -> RunDir:
    """The run directory of ``out`` (:class:`vreact.jobs.RunDir`): experiment.json holds
    the identity (format, preset, settings, model runs; the code version must match too)
    and the status of every experiment and cell run into it."""
    ident = {k: v for k, v in jsonable(identity).items() if k != "code_version"}
    config = {"format": FORMAT, **ident}

    def validate(saved: dict) -> None:
        if saved.get("format") != FORMAT:
            raise ValueError(
                f"{out / EXPERIMENT_FILE} is not a readable vreact experiment record; {_fresh(out)}"
            )

    run = RunDir(
        out,
        config,
        job="vreact experiment",
        what="an experiment record",
        config_file=EXPERIMENT_FILE,
        ignore=STATUS_KEYS,
        strict_version=True,
        validate=validate,
        owned=lambda d: any(p.name != LOCK_FILE for p in d.iterdir()),
    )
    run.version = identity["code_version"]
    return run


def check_experiment_dir(out: Path, identity: dict) -> dict | None:
    """The saved experiment.json of ``out`` (None when there is none); raises when ``out``
    belongs to another preset, code version, settings or model runs."""
    return experiment_dir(out, identity).check()


def experiment_key(name: str, retrain: bool) -> str:
    return f"{name} (retrained)" if retrain else name


def cell_done(out: Path, cell: Cell) -> bool:
    """Whether ``cell`` finished in ``out`` with the same definition."""
    d = out / cell.name
    rec = read_json_dict(d / CELL_FILE)
    if rec is None or rec.get("cfg") != jsonable(cell.cfg):
        return False
    if cell.kind == "forecast":
        return (d / "errors.json").is_file()
    s = read_json_dict(d / "summary.json")
    return bool(s and s.get("complete"))


def _check_cell_dir(out: Path, cell: Cell) -> None:
    rec = read_json_dict(out / cell.name / CELL_FILE)
    if rec is not None and rec.get("cfg") != jsonable(cell.cfg):
        raise ValueError(
            f"{out / cell.name} holds a cell with another definition; {_fresh(out / cell.name)}"
        )


RUNTIME_KEYS = ("workers", "progress", "backend", "ray_address")  # speed, not the recipe


def run_step(step: Step, runtime: dict | None = None) -> str:
    """Run one retrain step unless it finished before; 'done' or 'ran'. ``runtime``:
    backend and Ray address for the steps that fan out (recording, sampler rollouts)."""
    out = Path(step.out)
    marker_path = out.parent / (out.name + STEP_SUFFIX)
    marker = read_json_dict(marker_path)
    # workers only set the speed (the recorder resumes with any number of them)
    cfg = jsonable({k: v for k, v in step.cfg.items() if k not in RUNTIME_KEYS})
    if marker is not None:
        if marker.get("cfg") != cfg:
            raise ValueError(
                f"{out} was trained with another recipe ({marker.get('cfg')}); delete it to retrain"
            )
        return "done"
    print(f"[experiment] retrain step {step.kind}: {out}", flush=True)
    call = dict(step.cfg)
    if step.kind in ("generate", "sampler") and runtime:
        call.update({k: v for k, v in runtime.items() if v is not None})
    result = globals()[STEP_RUNNERS[step.kind]](call)
    if step.kind != "generate":
        role = "forecaster" if step.kind == "forecaster" else "sampler"
        missing = missing_model_files(str(out), role)
        if missing:
            raise FileNotFoundError(
                f"the {step.kind} training into {out} ended without {', '.join(missing)}"
            )
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(marker_path, {"cfg": cfg, "result": jsonable(result)})
    return "ran"


def run_cell(out: Path, cell: Cell, run_opts: dict) -> dict:
    d = out / cell.name
    d.mkdir(parents=True, exist_ok=True)
    rec = cell.record()
    write_json(d / CELL_FILE, rec)  # before running: a rerun with another definition is refused
    if cell.kind == "forecast":
        result = run_forecast_errors({**cell.cfg, "out": str(d)})
        write_json(d / CELL_FILE, rec)
        return result
    summary = run_evaluate({**cell.cfg, **run_opts, "out": str(d)})
    write_json(d / CELL_FILE, rec)
    spath = d / "summary.json"
    if spath.is_file():
        s = read_json_dict(spath) or {}
        s["experiment_cell"] = {k: rec[k] for k in ("label", "models_source", "condition")}
        s["experiment_cell"]["notes"] = rec["notes"]
        write_json(spath, s)
    return summary


def forecast_data_plan(cfg: dict, out: Path, preset: str, settings: dict, saved: dict | None):
    """(recordings dir, generate step or None) of the forecast-error experiment."""
    if cfg.get("data"):
        if not Path(cfg["data"]).exists():
            raise FileNotFoundError(
                f"no recordings at {cfg['data']}; record some with `vreact "
                "generate --split test --episodes 200 --out DIR`"
            )
        return str(Path(cfg["data"]).resolve()), None
    if saved and saved.get("forecast_data"):
        return saved["forecast_data"], None
    default = DEFAULT_FORECAST_DATA[preset]
    if default and Path(default).exists():
        return str(Path(default).resolve()), None
    target = (out / "data" / "forecast-test").resolve()
    gcfg = {
        "split": "test",
        "episodes": int(cfg.get("episodes") or settings["record_episodes"]),
        "policy": "mixed",
        "workers": int(cfg.get("workers") or 1),
        "seed": settings["seed"],
        "image_size": settings["image_size"],
        "out": str(target),
    }
    return str(target), Step("generate", str(target), gcfg)


def _steps_of(cells: list[Cell]) -> list[Step]:
    """The retrain steps the runnable ``cells`` need, each once, in plan order."""
    steps: dict[str, Step] = {}
    for c in cells:
        if c.skip:
            continue
        for s in c.steps:
            if s.out in steps and jsonable(steps[s.out].cfg) != jsonable(s.cfg):
                raise AssertionError(f"two retrain steps write {s.out} differently")
            steps.setdefault(s.out, s)
    return list(steps.values())


# CPUs a step's Ray task asks for: recording, sampler training and evaluation fan their
# episodes out as Ray tasks of their own (one CPU each) and only coordinate; forecaster
# training runs torch on the task's CPUs (capped at the largest node's).
STEP_CPUS = {"generate": 1, "forecaster": 4, "sampler": 1, "evaluate": 1}
# Ask for a GPU under --device cuda. Not a cell: it only coordinates, and its episode tasks
# ask for one each (a blocked task lends its CPU, not its GPU: the cell would starve them).
GPU_STEPS = ("forecaster", "sampler")


def experiment_plan(
    out: Path,
    cells: list[Cell],
    data_step: Step | None,
    run_opts: dict,
    runtime: dict,
    device: str | None,
) -> list[GraphStep]:
    """The retrain steps and the cells to run, as steps of :mod:`vreact.jobs.graph`: a
    step after the steps whose outputs it reads, a cell after its models' steps (and the
    forecast-error recording). Under ``--backend ray`` each is a Ray task with the
    resources of :data:`STEP_CPUS` (and a GPU under ``--device cuda``)."""
    cuda = bool(device) and str(device).startswith("cuda")

    def gpus(kind: str) -> float:
        return 1.0 if cuda and kind in GPU_STEPS else 0.0

    steps = ([data_step] if data_step else []) + _steps_of(cells)
    outs = {s.out for s in steps}
    plan = []
    for s in steps:
        deps = tuple(v for v in jsonable(s.cfg).values() if v in outs and v != s.out)
        plan.append(GraphStep(s.out, run_step, (s, runtime), deps, STEP_CPUS[s.kind], gpus(s.kind)))
    for c in cells:
        if c.skip or cell_done(out, c):
            continue
        deps = tuple(s.out for s in c.steps)
        if c.kind == "forecast" and data_step is not None:
            deps += (data_step.out,)
        plan.append(
            GraphStep(
                c.name, run_cell, (out, c, run_opts), deps, STEP_CPUS["evaluate"], gpus("evaluate")
            )
        )
    return plan


# ---------------------------------------------------------------------------- entry point
@dataclass(frozen=True)
class ExperimentConfig:
    """run one experiment of the paper (all its evaluation cells, resumable)

    The settings left None (episodes, image_size, n_samples, seed, ...) are the preset's
    (``vreact.configs.presets.EXPERIMENT``)."""

    name: str = arg(help=", ".join(EXPERIMENT_NAMES), positional=True, choices=EXPERIMENT_NAMES)
    out: str = arg(help="experiment directory (resumed if it exists)")
    preset: str = arg("cpu", choices=PRESET_NAMES)
    workers: int = arg(1, "episode workers per cell")
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()
    device: str | None = arg(None, "planner device of the cells (cpu, cuda)")
    retrain: bool = arg(
        False, "mobility, noise, unseen: retrain the models under each condition first"
    )
    only: list[str] | None = arg(None, "cell names/patterns", nargs="+", metavar="CELL")
    episodes: int | None = arg(None, "override the preset's episodes")
    image_size: int | None = arg(None, "frame size (px; default: the preset's)")
    n_samples: int | None = arg(None, "default N")
    seed: int | None = arg(None)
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
    check_keys(cfg, field_names(ExperimentConfig), "experiment")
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
    if cfg.get("image_size") is None:  # the frame size of the models given, if they agree
        from vreact.agents.models import image_size_for

        given = (("forecaster", "forecaster"), ("cpp", "cpp"), ("modelfree", "model"))
        runs = {role: Path(cfg[key]) for role, key in given if cfg.get(key)}
        if (size := image_size_for(None, runs)) is not None:
            cfg["image_size"] = size
    settings = resolve_settings(preset, cfg)
    models = default_models(preset)
    for role, key in (("forecaster", "forecaster"), ("cpp", "cpp"), ("sampler", "sampler_run")):
        if cfg.get(key):
            models[role] = str(Path(cfg[key]).resolve())
    if cfg.get("model"):
        models["modelfree"] = str(Path(cfg["model"]).resolve())
    identity = {
        "preset": preset,
        "code_version": current_code_version(),
        "settings": settings,
        "models": models,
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
        _check_cell_dir(out, c)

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
        record = (run.read_saved() if saved else None) or {
            "format": FORMAT,
            **jsonable(identity),
            "experiments": {},
            "cells": {},
            "retrain_steps": {},
        }
        if forecast_data:
            record["forecast_data"] = forecast_data
        entry = record["experiments"].setdefault(
            key,
            {"name": name, "retrain": retrain, "title": EXPERIMENTS[name].title, "status": {}},
        )
        entry["cells"] = [c.name for c in cells]
        entry["paper"] = EXPERIMENTS[name].paper
        for c in cells:
            record["cells"][c.name] = c.record()
            status = entry["status"].get(c.name)
            if c.skip:
                entry["status"][c.name] = f"skipped: {c.skip}"
            elif cell_done(out, c):
                entry["status"][c.name] = "done"
            elif status is None or status.startswith("skipped"):
                entry["status"][c.name] = "pending"
        record["updated"] = time.strftime("%Y-%m-%d %H:%M:%S")

        def save() -> None:
            write_json(out / EXPERIMENT_FILE, record)

        save()
        statuses: dict[str, str] = {}
        plan = experiment_plan(out, selected, data_step, run_opts, runtime, cfg.get("device"))
        for c in selected:
            if c.skip:
                statuses[c.name] = f"skipped: {c.skip}"
                print(f"[experiment] {c.name}: skipped ({c.skip})", flush=True)
            elif cell_done(out, c):
                statuses[c.name] = "done (skipped: finished before)"
                print(f"[experiment] {c.name}: finished before, skipped", flush=True)
                entry["status"][c.name] = "done"
        kinds = {s.out: s for s in ([data_step] if data_step else []) + _steps_of(selected)}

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
            record["updated"] = time.strftime("%Y-%m-%d %H:%M:%S")
            save()

        run_steps(plan, backend, cfg.get("ray_address"), started, finished)
    print(f"[experiment] {key}: wrote {out / EXPERIMENT_FILE}; `vreact report {out}` tabulates")
    return {"experiment": name, "retrain": retrain, "out": str(out), "cells": statuses}


# ---------------------------------------------------------------------------- CLI
def parser_options() -> dict:
    """The ``experiment`` subcommand's description and epilog (its options are
    :class:`ExperimentConfig`'s fields)."""
    return {
        "description": __doc__.split("\n\n")[0],
        "epilog": "experiments: " + "; ".join(f"{e.name}: {e.title}" for e in EXPERIMENTS.values()),
    }
