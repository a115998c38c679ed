"""``vreact experiment NAME``: every experiment of the paper, one command each.

An experiment is data (:data:`EXPERIMENTS`, in :mod:`~vreact.experiments.catalogue`): the
methods it compares, the setting it varies (``axis`` and ``values``), what the report reads
from each cell (its success rate, its ``per_category`` or ``per_difficulty`` breakdown, or
forecast errors) and how the report lays it out. A new experiment is one entry there.
:func:`build_cells` (:mod:`~vreact.experiments.cells`) turns it, for a preset, into
*cells*: one ``vreact evaluate`` config (or one forecast-error measurement) and a label
each.

**Modules.** ``catalogue`` (the experiments, methods, labels), ``settings`` (the presets),
``models`` (the model runs evaluated, and their checks), ``cells``, ``retrain`` (the
retrain plan), ``records`` (experiment.json and cell.json), ``runner`` (steps and cells
through :mod:`vreact.jobs.graph`), ``command`` (``main(cfg)`` and the CLI).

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

from vreact.experiments.catalogue import (
    BASE,
    CAMERA_LABELS,
    EXPERIMENT_NAMES,
    EXPERIMENTS,
    FRESH_SEED,
    METHOD_LABELS,
    METHOD_ROLES,
    N_VALUES,
    NO_N_METHODS,
    RETRAINABLE_METHODS,
    SENSING_DEFAULTS,
    Experiment,
    Plot,
)
from vreact.experiments.cells import Cell, build_cells, cell_label, cell_name, select_cells
from vreact.experiments.command import CFG_KEYS, ExperimentConfig, main, parser_options
from vreact.experiments.models import (
    MODEL_FILES,
    check_models,
    default_models,
    make_command,
    missing_model_files,
    model_image_size,
    sampler_mismatch,
)
from vreact.experiments.records import (
    CELL_FILE,
    EXPERIMENT_FILE,
    FORMAT,
    STATUS_KEYS,
    STEP_SUFFIX,
    cell_done,
    check_experiment_dir,
    experiment_dir,
    experiment_key,
)
from vreact.experiments.retrain import Step, forecast_data_plan, retrain_condition, retrain_steps
from vreact.experiments.runner import GPU_STEPS, STEP_CPUS, experiment_plan, run_cell, run_step
from vreact.experiments.settings import (
    DEFAULT_FORECAST_DATA,
    PRESET_NAMES,
    PRESET_SETTINGS,
    SETTING_KEYS,
    resolve_settings,
)

__all__ = [
    "BASE",
    "CAMERA_LABELS",
    "CELL_FILE",
    "CFG_KEYS",
    "DEFAULT_FORECAST_DATA",
    "EXPERIMENTS",
    "EXPERIMENT_FILE",
    "EXPERIMENT_NAMES",
    "FRESH_SEED",
    "FORMAT",
    "GPU_STEPS",
    "METHOD_LABELS",
    "METHOD_ROLES",
    "MODEL_FILES",
    "NO_N_METHODS",
    "N_VALUES",
    "PRESET_NAMES",
    "PRESET_SETTINGS",
    "RETRAINABLE_METHODS",
    "SENSING_DEFAULTS",
    "SETTING_KEYS",
    "STATUS_KEYS",
    "STEP_CPUS",
    "STEP_SUFFIX",
    "Cell",
    "Experiment",
    "Plot",
    "Step",
    "ExperimentConfig",
    "parser_options",
    "build_cells",
    "cell_done",
    "cell_label",
    "cell_name",
    "check_experiment_dir",
    "check_models",
    "default_models",
    "experiment_dir",
    "experiment_key",
    "experiment_plan",
    "forecast_data_plan",
    "main",
    "make_command",
    "missing_model_files",
    "model_image_size",
    "resolve_settings",
    "retrain_condition",
    "retrain_steps",
    "run_cell",
    "run_step",
    "sampler_mismatch",
    "select_cells",
]
