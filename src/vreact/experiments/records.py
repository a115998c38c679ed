"""The bookkeeping of an experiment directory ``OUT``: ``experiment.json`` (the run's
identity, and the status of every experiment, cell and retrain step run into it) and each
cell's ``cell.json``. A directory of another identity is refused, with how to start fresh."""

from __future__ import annotations

import time
from pathlib import Path

from vreact.experiments.catalogue import EXPERIMENTS
from vreact.experiments.cells import Cell
from vreact.jobs import RunDir, jsonable, read_json_dict, write_json
from vreact.jobs.paths import portable
from vreact.jobs.rundir import LOCK_FILE

EXPERIMENT_FILE, CELL_FILE = "experiment.json", "cell.json"
# experiment.json entries that are the run's status, not its identity
STATUS_KEYS = ("experiments", "cells", "retrain_steps", "updated", "forecast_data")
STEP_SUFFIX = ".step.json"  # OUT/models/<condition>/<step>.step.json: the step finished
FORMAT = 1


def fresh(out: Path) -> str:
    """How to start over in ``out``."""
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
                f"{out / EXPERIMENT_FILE} is not a readable vreact experiment record; {fresh(out)}"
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


def cell_record(out: Path, cell: Cell) -> dict:
    """``cell``'s record (cell.json, experiment.json): its paths relative to ``out``."""
    return portable(cell.record(), out)


def same_cfg(out: Path, rec: dict, cell: Cell) -> bool:
    """Whether a saved cell record has ``cell``'s definition (old records: absolute paths)."""
    return portable(rec.get("cfg"), out) == cell_record(out, cell)["cfg"]


def finished_file(d: Path, kind: str) -> Path | None:
    """The file that says the cell of ``kind`` in ``d`` finished (a forecast cell's
    errors.json, a timing cell's timing.json, else a complete summary.json), or None."""
    if kind in ("forecast", "timing"):
        f = d / ("errors.json" if kind == "forecast" else "timing.json")
        return f if f.is_file() else None
    s = read_json_dict(d / "summary.json")
    return d / "summary.json" if s and s.get("complete") else None


def cell_done(out: Path, cell: Cell) -> bool:
    """Whether ``cell`` finished in ``out`` with the same definition."""
    d = out / cell.name
    rec = read_json_dict(d / CELL_FILE)
    if rec is None or not same_cfg(out, rec, cell):
        return False
    return finished_file(d, cell.kind) is not None


def check_cell_dir(out: Path, cell: Cell) -> None:
    """Refuse a cell directory that holds a cell with another definition."""
    rec = read_json_dict(out / cell.name / CELL_FILE)
    if rec is not None and not same_cfg(out, rec, cell):
        raise ValueError(
            f"{out / cell.name} holds a cell with another definition; {fresh(out / cell.name)}"
        )


def now() -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S")


def new_record(identity: dict) -> dict:
    """A fresh experiment.json: the identity, no experiment run yet."""
    return {
        "format": FORMAT,
        **jsonable(identity),
        "experiments": {},
        "cells": {},
        "retrain_steps": {},
    }


def register_experiment(
    record: dict, out: Path, key: str, name: str, retrain: bool, cells: list[Cell]
) -> dict:
    """Enter experiment ``name`` and its cells (with their status as found in ``out``)
    into ``record``; returns its entry."""
    entry = record["experiments"].setdefault(
        key,
        {"name": name, "retrain": retrain, "title": EXPERIMENTS[name].title, "status": {}},
    )
    entry["cells"] = [c.name for c in cells]
    entry["paper"] = EXPERIMENTS[name].paper
    for c in cells:
        record["cells"][c.name] = cell_record(out, c)
        status = entry["status"].get(c.name)
        if c.skip:
            entry["status"][c.name] = f"skipped: {c.skip}"
        elif cell_done(out, c):
            entry["status"][c.name] = "done"
        elif status is None or status.startswith("skipped"):
            entry["status"][c.name] = "pending"
    record["updated"] = now()
    return entry


def write_cell_result(d: Path, rec: dict) -> None:
    """After a cell ran: its cell.json again, and its summary.json's ``experiment_cell``."""
    write_json(d / CELL_FILE, rec)
    spath = d / "summary.json"
    if spath.is_file():
        s = read_json_dict(spath) or {}
        s["experiment_cell"] = {k: rec[k] for k in ("label", "models_source", "condition")}
        s["experiment_cell"]["notes"] = rec["notes"]
        write_json(spath, s)
