"""A reproduction carried across machines: ``vreact reproduce --out OUT --snapshot DIR``
writes the compact records of what ``OUT`` has finished, ``--restore DIR`` makes a new
``OUT`` of them and goes on.

A full ``vreact reproduce`` takes longer than one session on a small machine, and a run
directory holds raw journals too large to commit. A **snapshot** is what can travel in a
repository (a few MB): the finished experiment cells packed (:func:`vreact.report.pack.pack`:
compact rows, relative paths; each cell with its own test-look record), the step journal
and the step clock (``reproduce.jsonl``, ``reproduce_clock.json``: the time of every
invocation so far), the run's identity (``reproduce_config.json``) and the throw-facts
summaries. Everything in it is consistent as of one moment ``t``: the journal and clock
are read first, and only the cells that had finished by ``t`` are kept (a cell that
finishes while the snapshot is written is left to the next one), so a restored
reproduction neither skips unfinished work nor counts a finished cell's time twice. Work
done after the last snapshot on a machine that is then lost is redone, and its time
counted again by the invocations that redo it (the steps' times can only be over, never
under, the time the surviving work took, apart from the seconds between the last clock
write and the snapshot).

Layout of ``DIR``: ``reproduce/`` (the three reproduce files), ``results/`` (a pack of
``OUT/experiments``, sealed; its ``experiments/reproduce.jsonl`` is the journal as of
``t``) and ``throws/<split>/`` (``config.json``, ``throw_facts.json``).

A restored ``OUT`` is a run directory ``vreact reproduce`` resumes like any other, at the
same code version (the experiment records refuse another): each restored cell is finished
(``summary.json`` complete), so the experiments skip it, and the report and
``vreact report pack`` read packed cells as they read raw ones."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

from vreact.errors import UsageError
from vreact.experiments.records import CELL_FILE, EXPERIMENT_FILE
from vreact.log import note
from vreact.report.pack import INDEX_FILE, pack, seal
from vreact.report.steps import STEPS_FILE

# the files of a reproduce run directory (vreact.reproduce, a higher layer, names them)
CONFIG_FILE, CLOCK_FILE = "reproduce_config.json", "reproduce_clock.json"
REPRODUCE_FILES = (CONFIG_FILE, STEPS_FILE, CLOCK_FILE)
EXPERIMENTS = "experiments"  # OUT/experiments: every experiment of the reproduction
THROWS = "throws"  # OUT/throws/<split>: the throw-facts steps' runs
THROW_FILES = ("config.json", "throw_facts.json")  # their summaries (not the raw journal)
LOOK_FILE = "test_looks.jsonl"  # a cell's own look record (vreact.eval.looks.LOOK_FILE)


def finished_file(cell: Path) -> Path | None:
    """The file that says ``cell`` finished (a complete summary.json, a forecast cell's
    errors.json, a timing cell's timing.json), or None while it has not."""
    for name in ("errors.json", "timing.json"):
        if (cell / name).is_file():
            return cell / name
    try:
        summary = json.loads((cell / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return cell / "summary.json" if isinstance(summary, dict) and summary.get("complete") else None


def _read(path: Path) -> str | None:
    return path.read_text() if path.is_file() else None


def snapshot(out: str | Path, dest: str | Path) -> dict:
    """Write the snapshot of reproduction ``out`` into ``dest`` (replacing one there);
    ``{"cells": kept, "dropped": unfinished, "steps": finished steps}``."""
    out, dest = Path(out), Path(dest)
    if not (out / CONFIG_FILE).is_file():
        raise UsageError(
            f"{out} is not a vreact reproduce run (no {CONFIG_FILE}); pass the --out of "
            "`vreact reproduce`"
        )
    t = time.time()  # the moment of the snapshot: the journal and clock as of now
    held = {name: _read(out / name) for name in REPRODUCE_FILES}
    tmp = dest.with_name(dest.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "reproduce").mkdir(parents=True)
    for name, text in held.items():
        if text is not None:
            (tmp / "reproduce" / name).write_text(text)
    kept, dropped = [], []
    exp = out / EXPERIMENTS
    if (exp / EXPERIMENT_FILE).is_file():
        res = tmp / "results"
        pack([exp], res)
        packed = res / EXPERIMENTS
        for cell in sorted(p.parent for p in packed.glob(f"*/{CELL_FILE}")):
            done = finished_file(exp / cell.name)
            if done is None or done.stat().st_mtime > t:
                shutil.rmtree(cell)
                dropped.append(cell.name)
                continue
            kept.append(cell.name)
            if (exp / cell.name / LOOK_FILE).is_file():  # travels with its cell
                shutil.copyfile(exp / cell.name / LOOK_FILE, cell / LOOK_FILE)
        (res / LOOK_FILE).unlink(missing_ok=True)  # the cells' own records are the log
        if held[STEPS_FILE] is not None and (packed / STEPS_FILE).is_file():
            (packed / STEPS_FILE).write_text(held[STEPS_FILE])  # the journal as of t
        seal(res)
    for split in sorted(p for p in (out / THROWS).glob("*") if p.is_dir()):
        (tmp / THROWS / split.name).mkdir(parents=True)
        for name in THROW_FILES:
            if (split / name).is_file():
                shutil.copyfile(split / name, tmp / THROWS / split.name / name)
    old = dest.with_name(dest.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if dest.exists():
        dest.rename(old)
    tmp.rename(dest)
    shutil.rmtree(old, ignore_errors=True)
    steps = [json.loads(line)["step"] for line in (held[STEPS_FILE] or "").splitlines() if line]
    size = sum(p.stat().st_size for p in dest.rglob("*") if p.is_file())
    note(
        f"[snapshot] {dest}: {len(steps)} finished step(s), {len(kept)} finished cell(s) "
        f"({len(dropped)} unfinished left out), {size / 1e6:.2f} MB"
    )
    return {"cells": kept, "dropped": dropped, "steps": steps}


def restore(src: str | Path, out: str | Path) -> dict:
    """Make the run directory ``out`` (new, or empty) from snapshot ``src``; what it holds
    (as :func:`snapshot` returns it)."""
    src, out = Path(src), Path(out)
    if not (src / "reproduce" / CONFIG_FILE).is_file():
        raise UsageError(
            f"{src} is not a snapshot of a reproduction (no reproduce/{CONFIG_FILE}); make "
            "one with `vreact reproduce --out OUT --snapshot DIR`"
        )
    if out.exists() and any(out.iterdir()):
        raise UsageError(
            f"--restore: {out} already holds files; restore into a new --out (a snapshot "
            "starts a run directory, it does not merge into one)"
        )
    res = src / "results"
    if (res / INDEX_FILE).is_file():
        from vreact.report.integrity import verify

        verify(res)  # a snapshot edited by hand is refused, not resumed
    out.mkdir(parents=True, exist_ok=True)
    for name in REPRODUCE_FILES:
        if (src / "reproduce" / name).is_file():
            shutil.copyfile(src / "reproduce" / name, out / name)
    cells = []
    if (res / EXPERIMENTS / EXPERIMENT_FILE).is_file():
        shutil.copytree(res / EXPERIMENTS, out / EXPERIMENTS)
        (out / EXPERIMENTS / STEPS_FILE).unlink(missing_ok=True)  # OUT's own journal is above
        cells = sorted(p.parent.name for p in (out / EXPERIMENTS).glob(f"*/{CELL_FILE}"))
    if (src / THROWS).is_dir():
        shutil.copytree(src / THROWS, out / THROWS)
    journal = _read(out / STEPS_FILE) or ""
    steps = [json.loads(line)["step"] for line in journal.splitlines() if line]
    note(f"[restore] {out}: {len(steps)} finished step(s), {len(cells)} finished cell(s)")
    return {"cells": cells, "dropped": [], "steps": steps}
