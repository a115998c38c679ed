"""Cells: what :func:`build_cells` makes of an experiment for a preset. A cell is one
``vreact evaluate`` config (or one forecast-error measurement), a label, the settings that
define it (``axes``: what the report reads) and a name made of those settings, so
experiments run into the same ``OUT`` share equal cells and never collide."""

from __future__ import annotations

import fnmatch
import re
from dataclasses import dataclass, field
from pathlib import Path

from vreact.experiments.catalogue import (
    BASE,
    CAMERA_LABELS,
    EXPERIMENT_NAMES,
    EXPERIMENTS,
    LONG_METHODS,
    METHOD_LABELS,
    METHOD_ROLES,
    NO_N_METHODS,
    RETRAINABLE_METHODS,
    SENSING_DEFAULTS,
    fmt_value,
)
from vreact.experiments.models import sampler_mismatch
from vreact.experiments.retrain import retrain_steps
from vreact.jobs import jsonable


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


def cell_name(method: str, ev: dict, repeats: int, retrained: bool) -> str:
    """A name made of the settings that define the cell (shared cells share a name); an
    agent from outside is named by its factory path with its dots and colon as dashes."""
    parts = [re.sub(r"[^A-Za-z0-9_-]", "-", method)]
    if method not in NO_N_METHODS:
        parts.append(f"N{ev['n_samples']}")
    if ev["horizon"] != BASE["horizon"]:
        parts.append(f"H{ev['horizon']}")
    if ev["mobility"] != BASE["mobility"]:
        parts.append(f"mob{fmt_value(float(ev['mobility']))}")
    if ev["movement_noise"] != BASE["movement_noise"]:
        parts.append(f"noise{fmt_value(float(ev['movement_noise']))}")
    if ev["camera_mode"] != BASE["camera_mode"]:
        parts.append(f"cam-{ev['camera_mode']}")
    if ev.get("categories"):
        parts.append(f"cat-{ev['categories']}")
    if "latency_ms" in ev:
        parts.append(f"lat{fmt_value(float(ev['latency_ms']))}ms")
    if "camera_hz" in ev:
        parts.append(f"cam{fmt_value(float(ev['camera_hz']))}Hz")
    if ev.get("draw", "seeded") != "seeded":
        parts.append(f"{ev['draw']}{ev['episodes']}-s{ev['seed']}")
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
        bits.append(f"noise {fmt_value(float(ev['movement_noise']))}")
    if axis == "camera_mode":
        bits.append(f"camera {CAMERA_LABELS[ev['camera_mode']]}")
    if axis == "categories":
        bits.append(f"{ev['categories']} categories")
    if axis == "latency_ms":
        bits.append(f"latency {fmt_value(float(ev.get('latency_ms', 0.0)))} ms")
    if axis == "camera_hz":
        bits.append(f"camera {fmt_value(float(ev.get('camera_hz', 50.0)))} Hz")
    if ev.get("draw", "seeded") != "seeded":
        bits.append(f"{ev['draw']} draw of {ev['episodes']}, seed {ev['seed']}")
    return label + (f" ({', '.join(bits)})" if bits else "")


def evaluate_cfg(
    method: str,
    settings: dict,
    repeats: int,
    axis: str | None = None,
    value=None,
    fixed: dict | None = None,
) -> dict:
    """The ``vreact evaluate`` config of one cell, before its model runs are set: the
    preset's settings, the defaults of :data:`BASE`, the experiment's ``fixed`` settings
    (a draw: draw, seed, episodes), ``axis`` set to ``value`` (the sensor's timing only
    where it is not the default: :data:`SENSING_DEFAULTS`). The one place where a cell's
    evaluate settings are made."""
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
    if method in LONG_METHODS:  # their val-chosen planner, not the paper's H = 3 and N
        from vreact.agents.long import LONG_DEFAULTS

        ev["horizon"] = LONG_DEFAULTS[method]["horizon"]
        ev["n_samples"] = LONG_DEFAULTS[method]["n_samples"]
    ev.update(fixed or {})
    if axis in SENSING_DEFAULTS:
        if float(value) != SENSING_DEFAULTS[axis]:
            ev[axis] = float(value)
    elif axis:
        ev[axis] = value
    return ev


def cell_axes(method: str, ev: dict, retrained: bool) -> dict:
    """The settings that define a cell, as the report reads them."""
    return {
        "method": method,
        "n": ev["n_samples"] if method not in NO_N_METHODS else None,
        "horizon": ev["horizon"],
        "mobility": ev["mobility"],
        "noise": ev["movement_noise"],
        "camera": ev["camera_mode"],
        "categories": ev.get("categories"),
        "retrained": retrained,
        # only where a cell sets them (the records made before they existed match)
        **{k: float(ev[k]) for k in SENSING_DEFAULTS if k in ev},
        **({"draw": ev["draw"], "seed": ev["seed"]} if "draw" in ev else {}),
    }


def _forecast_cells(exp, settings: dict, models: dict, forecast_data: str | None) -> list[Cell]:
    cells = []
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


TIMING_EPISODES = 10  # val episodes a decision-time cell times (every decision of each)


# The agent-config key under which each model role's run reaches the agent (CPP's run is
# the forecaster it reads positions from).
ROLE_KEYS = {
    "forecaster": "forecaster",
    "cpp": "forecaster",
    "sampler": "sampler_run",
    "modelfree": "model",
    "long_head": "long_head",
}


def model_keys(runs: dict) -> dict:
    """``{role: run}`` (METHOD_ROLES order) as agent-config entries ``{key: run}``."""
    return {ROLE_KEYS[role]: run for role, run in runs.items()}


def _timing_cells(exp, settings: dict, models: dict) -> list[Cell]:
    """One decision-time cell per method of ``exp.timing``: the method at its cell's planner
    settings, timed over every decision of a few val episodes (no test throw is read)."""
    cells = []
    for method in exp.timing:
        ev = evaluate_cfg(method, settings, 1)
        cfg = {
            "agent": method,
            "episodes": TIMING_EPISODES,
            "split": "val",
            "image_size": settings["image_size"],
            "horizon": ev["horizon"],
            "n_samples": ev["n_samples"],
        }
        cfg.update(model_keys({role: models[role] for role in METHOD_ROLES.get(method, ())}))
        cells.append(
            Cell(  # named by its settings, as the evaluate cells are (no repeats, shipped)
                name=f"decision-time_{cell_name(method, ev, 1, False)}",
                label=f"{METHOD_LABELS.get(method, method)} decision time",
                kind="timing",
                cfg=cfg,
                axes={"method": method, "measure": "decision-time"},
            )
        )
    return cells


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
    agents: tuple[str, ...] = (),
) -> list[Cell]:
    """The cells of experiment ``name`` under ``preset`` (``settings``: resolved preset
    settings, ``models``: role -> run directory); ``agents``: more methods beside the
    experiment's own (any registered agent or one from outside: they get the cells of the
    experiment's axis, and the shipped models only where their roles ask for them)."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; allowed: {', '.join(EXPERIMENT_NAMES)}")
    exp = EXPERIMENTS[name]
    if retrain and not exp.retrain:
        allowed = ", ".join(e.name for e in EXPERIMENTS.values() if e.retrain)
        raise ValueError(f"--retrain applies to {allowed}, not to {name}")
    out = Path(out)
    repeats = exp.repeats[preset]
    if exp.readout == "forecast":
        return _forecast_cells(exp, settings, models, forecast_data)
    cells: list[Cell] = []
    for method in exp.methods + tuple(a for a in agents if a not in exp.methods):
        values = exp.values if exp.axis else (None,)
        if exp.axis == "n_samples" and method in NO_N_METHODS:
            values = (settings["n_samples"],)
        for value in values:
            ev = evaluate_cfg(method, settings, repeats, exp.axis, value, exp.fixed)
            runs = {role: models[role] for role in METHOD_ROLES.get(method, ())}
            retrained = retrain and method in RETRAINABLE_METHODS
            cell = Cell(
                name=cell_name(method, ev, repeats, retrained),
                label=cell_label(method, ev, exp.axis),
                kind="evaluate",
                cfg={},
                axes=cell_axes(method, ev, retrained),
            )
            if retrained:
                cond, steps, runs, notes = retrain_steps(
                    exp, method, ev, settings, out, preset, workers
                )
                cell.models_source = "retrained"
                cell.condition = cond + (
                    f"/sampler-mob{fmt_value(float(ev['mobility']))}"
                    if method == "ours-full"
                    else ""
                )
                cell.steps, cell.notes = steps, notes
                cell.label += " [retrained]"
            elif method == "ours-full":
                cell.skip = sampler_mismatch(runs["sampler"], ev["mobility"], ev["horizon"])
            ev.update(model_keys(runs))
            if ev.get("categories") is None:
                ev.pop("categories", None)
            cell.cfg = ev
            cells.append(cell)
    return cells + _timing_cells(exp, settings, models)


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
