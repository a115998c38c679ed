"""Running an experiment's plan through the job engine (:mod:`vreact.jobs.graph`): every
retrain step and every cell is a step that starts when the steps it reads are done (one
after another under ``--backend process``, side by side as Ray tasks under ``ray``).

The jobs a step or a cell calls (:func:`run_evaluate`, :func:`run_generate`, ...) are
module-level so the tests can replace them (monkeypatch) with fast fakes."""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Callable
from pathlib import Path

from vreact.experiments.cells import Cell
from vreact.experiments.models import missing_model_files
from vreact.experiments.records import (
    CELL_FILE,
    EXPERIMENT_FILE,
    STEP_SUFFIX,
    cell_done,
    cell_record,
    write_cell_result,
)
from vreact.experiments.retrain import Step, steps_of
from vreact.jobs import jsonable, read_json_dict, write_json
from vreact.jobs.graph import Step as GraphStep
from vreact.jobs.paths import portable
from vreact.log import note


# ---------------------------------------------------------------------------- the jobs
def run_evaluate(cfg: dict) -> dict:
    from vreact.eval import evaluate
    from vreact.eval.configs import own_options

    return evaluate.main(own_options(cfg))


def run_forecast_errors(cfg: dict) -> dict:
    from vreact.eval import forecaster as evaluate

    return evaluate.main(cfg)


def run_decision_time(cfg: dict) -> dict:
    from vreact.eval import timing

    return timing.main(cfg)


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


def step_job(kind: str) -> Callable[[dict], dict]:
    """The job a retrain step of ``kind`` runs (looked up when called: the tests' fakes)."""
    return {
        "generate": run_generate,
        "forecaster": run_train_forecaster,
        "sampler": run_train_sampler,
    }[kind]


# ---------------------------------------------------------------------------- steps, cells
RUNTIME_KEYS = ("workers", "progress", "backend", "ray_address", "device")  # not the recipe
# the steps that run on --device (the recorder's planner stays on the cpu)
DEVICE_STEPS = ("forecaster", "sampler")


def run_step(step: Step, runtime: dict | None = None) -> str:
    """Run one retrain step unless it finished before; 'done' or 'ran'. ``runtime``:
    backend and Ray address for the steps that fan out (recording, sampler rollouts)."""
    out = Path(step.out)
    marker_path = out.parent / (out.name + STEP_SUFFIX)
    marker = read_json_dict(marker_path)
    # workers only set the speed (the recorder resumes with any number of them)
    # paths relative to the experiment directory: a copied OUT skips its finished steps
    root = next((p for p in out.parents if (p / EXPERIMENT_FILE).is_file()), out.parent)
    cfg = portable(jsonable({k: v for k, v in step.cfg.items() if k not in RUNTIME_KEYS}), root)
    if marker is not None:
        if portable(marker.get("cfg"), root) != cfg:
            raise ValueError(
                f"{out} was trained with another recipe ({marker.get('cfg')}); delete it to retrain"
            )
        return "done"
    runtime = dict(runtime or {})
    published = runtime.pop("published", None)
    device = runtime.pop("device", None)
    progress = runtime.pop("progress", None)  # --no-progress: the trainers' bars too
    source = published_source(step, Path(published)) if published else None
    if source is not None:
        what = take_published(step, source, out)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_json(marker_path, {"cfg": cfg, "result": {"published": what}})
        note(f"[experiment] retrain step {step.kind}: {out} from the published {what}")
        return "published"
    note(f"[experiment] retrain step {step.kind}: {out}")
    # run in the experiment directory with paths relative to it, so that what the trainer
    # and recorder write (train_config.json, sampler.json) holds no absolute path either
    call = portable(dict(step.cfg), root)
    if step.kind in ("generate", "sampler") and runtime:
        call.update({k: v for k, v in runtime.items() if v is not None})
    if device and step.kind in DEVICE_STEPS:
        call["device"] = device
    if progress is not None:
        call["progress"] = bool(progress)
    with contextlib.chdir(root):
        result = step_job(step.kind)(call)
    if step.kind != "generate":
        role = "forecaster" if step.kind == "forecaster" else "sampler"
        missing = missing_model_files(str(out), role)
        if missing:
            raise FileNotFoundError(
                f"the {step.kind} training into {out} ended without {', '.join(missing)}"
            )
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(marker_path, {"cfg": cfg, "result": portable(jsonable(result), root)})
    return "ran"


def published_source(step: Step, published: Path) -> Path | None:
    """Where ``published`` (``--published``: CONDITION/forecaster, CONDITION/sampler-mobM)
    holds the model of ``step``, or None (then it is trained). A generate step of a
    condition whose forecaster is published has nothing to feed: its source is that
    forecaster (no recording is made)."""
    out = Path(step.out)
    cond = published / out.parent.name
    if step.kind == "generate" and out.name.startswith("data-"):
        return cond / "forecaster" if (cond / "forecaster").is_dir() else None
    if step.kind == "forecaster" and (cond / out.name).is_dir():
        return cond / out.name
    # a sampler learned against its condition's published forecaster, and only with it
    if step.kind == "sampler" and (cond / out.name).is_dir() and (cond / "forecaster").is_dir():
        return cond / out.name
    return None


def take_published(step: Step, source: Path, out: Path) -> str:
    """Copy the published model ``source`` into ``out`` (what its trainer would have
    written; the weights' hashes are checked when it loads); its name, CONDITION/MODEL.
    A generate step copies nothing."""
    what = f"{source.parent.name}/{source.name}"
    if step.kind == "generate":
        return what + " (no recording needed)"
    role = "forecaster" if step.kind == "forecaster" else "sampler"
    missing = missing_model_files(str(source), role)
    if missing:
        raise FileNotFoundError(
            f"the published {role} {source} lacks {', '.join(missing)}; restore it "
            "(git checkout models/) or drop --published to train it"
        )
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(source, out)
    return what


def run_cell(out: Path, cell: Cell, run_opts: dict) -> dict:
    """Run one cell into ``out/<cell>`` (``run_opts``: workers, backend, progress, ...:
    how it runs, not what it measures)."""
    d = out / cell.name
    d.mkdir(parents=True, exist_ok=True)
    rec = cell_record(out, cell)
    write_json(d / CELL_FILE, rec)  # before running: a rerun with another definition is refused
    if cell.kind == "forecast":
        result = run_forecast_errors({**cell.cfg, "out": str(d)})
        write_json(d / CELL_FILE, rec)
        return result
    if cell.kind == "timing":  # a measurement of this machine, beside the records
        return run_decision_time({**cell.cfg, "out": str(d)})
    summary = run_evaluate({**cell.cfg, **run_opts, "out": str(d)})
    write_cell_result(d, rec)
    return summary


# ---------------------------------------------------------------------------- the plan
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
    cells_too: bool = True,
) -> list[GraphStep]:
    """The retrain steps and the cells to run, as steps of :mod:`vreact.jobs.graph`: a
    step after the steps whose outputs it reads, a cell after its models' steps (and the
    forecast-error recording). Under ``--backend ray`` each is a Ray task with the
    resources of :data:`STEP_CPUS` (and a GPU under ``--device cuda``). ``cells_too``
    False: the retrain steps only (``--models-only``)."""
    cuda = bool(device) and str(device).startswith("cuda")

    def gpus(kind: str) -> float:
        return 1.0 if cuda and kind in GPU_STEPS else 0.0

    steps = ([data_step] if data_step else []) + steps_of(cells)
    outs = {s.out for s in steps}
    plan = []
    for s in steps:
        deps = tuple(v for v in jsonable(s.cfg).values() if v in outs and v != s.out)
        plan.append(GraphStep(s.out, run_step, (s, runtime), deps, STEP_CPUS[s.kind], gpus(s.kind)))
    for c in cells if cells_too else ():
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
