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
from vreact.eval.looks import LOOK_FILE  # a cell's own look record
from vreact.experiments.records import CELL_FILE, EXPERIMENT_FILE, STEP_SUFFIX, finished_file
from vreact.jobs.version import version_key
from vreact.log import note
from vreact.report.pack import INDEX_FILE, dump, pack, read_index, read_json, seal
from vreact.report.steps import STEPS_FILE

# the files of a reproduce run directory (vreact.reproduce, a higher layer, names them)
CONFIG_FILE, CLOCK_FILE = "reproduce_config.json", "reproduce_clock.json"
REPRODUCE_FILES = (CONFIG_FILE, STEPS_FILE, CLOCK_FILE)
EXPERIMENTS = "experiments"  # OUT/experiments: every experiment of the reproduction
THROWS = "throws"  # OUT/throws/<split>: the throw-facts steps' runs
THROW_FILES = ("config.json", "throw_facts.json")  # their summaries (not the raw journal)
PARTS = ("reproduce", "results", THROWS)  # what a snapshot holds (other files are kept)


def _read(path: Path) -> str | None:
    return path.read_text() if path.is_file() else None


def _whole_lines(text: str | None) -> str | None:
    """A journal's text without a last line cut short by a kill (as the run reads it)."""
    if text is None:
        return None
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        try:
            json.loads(lines[-1])
        except ValueError:
            lines = lines[:-1]
    return "".join(lines)


def _steps(journal: str | None) -> list[str]:
    return [json.loads(line)["step"] for line in (journal or "").splitlines() if line.strip()]


def _check_dest(out: Path, dest: Path) -> None:
    """Refuse a ``dest`` that would destroy a run or a folder that is not a snapshot."""
    o, d = out.resolve(), dest.resolve()
    if d == o or d in o.parents or o in d.parents:
        raise UsageError(
            f"--snapshot {dest}: it is (or holds, or lies inside) the run {out}; pick a "
            "folder of its own, e.g. docs/records/regeneration"
        )
    if d.exists() and not d.is_dir():
        raise UsageError(f"--snapshot {dest} exists and is not a directory; pick another path")
    if d.is_dir() and any(d.iterdir()) and not (d / "reproduce" / CONFIG_FILE).is_file():
        raise UsageError(
            f"--snapshot {dest} holds files but no snapshot (no reproduce/{CONFIG_FILE}); a "
            "snapshot replaces only an earlier one: pick an empty or new folder"
        )


def _check_models(out: Path) -> None:
    """A snapshot carries records, not models: refuse a run whose models it would lose."""
    config = json.loads((out / CONFIG_FILE).read_text())
    if config.get("models") != "shipped":
        raise UsageError(
            f"{out} trains its own models (--models {config.get('models')}); a snapshot "
            "carries records, not the models they were made with: snapshot a --models "
            "shipped reproduction, or copy the whole run directory instead"
        )
    trained = []
    for marker in sorted((out / EXPERIMENTS / "models").glob(f"*/*{STEP_SUFFIX}")):
        rec = json.loads(marker.read_text())
        if marker.name.startswith("generate"):
            continue  # recordings: the models made from them are what matter
        if not (isinstance(rec.get("result"), dict) and "published" in rec["result"]):
            trained.append(marker.relative_to(out).as_posix())
    if trained:
        raise UsageError(
            f"{out} trained retrained models of its own ({', '.join(trained[:3])}): a "
            "snapshot would lose them and the cells left to run would use others; copy "
            "the run directory instead (or run with the published models)"
        )


def _drop_from_pack(res: Path, dropped: list[str], journal: str | None) -> None:
    """The pack's records as of the snapshot's moment: the dropped cells back to pending in
    experiment.json and out of the index's kernels; the journal as it was then."""
    packed = res / EXPERIMENTS
    rec = read_json(packed / EXPERIMENT_FILE)
    for exp in rec.get("experiments", {}).values():
        status = exp.get("status", {})
        for name in dropped:
            if name in status:
                status[name] = "pending"
    (packed / EXPERIMENT_FILE).write_text(dump(rec))
    index = read_index(res)
    for entry in index["runs"]:
        for name in dropped:
            entry.get("kernels", {}).pop(name, None)
        if entry["run"] == EXPERIMENTS:
            entry["steps"] = STEPS_FILE if journal is not None else None
    (res / INDEX_FILE).write_text(dump(index))
    if journal is None:
        (packed / STEPS_FILE).unlink(missing_ok=True)
    else:
        (packed / STEPS_FILE).write_text(journal)


def snapshot(out: str | Path, dest: str | Path) -> dict:
    """Write the snapshot of reproduction ``out`` into ``dest`` (replacing an earlier
    snapshot there, other files beside it kept); ``{"cells": kept, "dropped": unfinished,
    "steps": finished steps}``."""
    out, dest = Path(out), Path(dest)
    if not (out / CONFIG_FILE).is_file():
        raise UsageError(
            f"{out} is not a vreact reproduce run (no {CONFIG_FILE}); pass the --out of "
            "`vreact reproduce`"
        )
    _check_dest(out, dest)
    _check_models(out)
    # the moment: the clock first, then the journal (a step that ends in between is in the
    # journal, its clock gone), then t (every cell finished by then is in the journal's
    # steps or the clock's)
    clock = _read(out / CLOCK_FILE)
    journal = _whole_lines(_read(out / STEPS_FILE))
    t = time.time()
    held = {CONFIG_FILE: _read(out / CONFIG_FILE), STEPS_FILE: journal, CLOCK_FILE: clock}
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
            kind = read_json(exp / cell.name / CELL_FILE).get("kind", "evaluate")
            done = finished_file(exp / cell.name, kind)
            if done is None or done.stat().st_mtime > t:
                shutil.rmtree(cell)
                dropped.append(cell.name)
                continue
            kept.append(cell.name)
            if (exp / cell.name / LOOK_FILE).is_file():  # travels with its cell
                shutil.copyfile(exp / cell.name / LOOK_FILE, cell / LOOK_FILE)
        (res / LOOK_FILE).unlink(missing_ok=True)  # the cells' own records are the log
        _drop_from_pack(res, dropped, journal)
        seal(res)
    for split in sorted(p for p in (out / THROWS).glob("*") if p.is_dir()):
        (tmp / THROWS / split.name).mkdir(parents=True)
        for name in THROW_FILES:
            if (split / name).is_file():
                shutil.copyfile(split / name, tmp / THROWS / split.name / name)
    if dest.is_dir():  # files beside the snapshot (a README) stay
        for p in dest.iterdir():
            if p.name not in PARTS:
                (shutil.copytree if p.is_dir() else shutil.copy2)(p, tmp / p.name)
    old = dest.with_name(dest.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if dest.exists():
        dest.rename(old)
    tmp.rename(dest)
    shutil.rmtree(old, ignore_errors=True)
    steps = _steps(journal)
    size = sum(p.stat().st_size for p in dest.rglob("*") if p.is_file())
    note(
        f"[snapshot] {dest}: {len(steps)} finished step(s), {len(kept)} finished cell(s) "
        f"({len(dropped)} unfinished left out), {size / 1e6:.2f} MB"
    )
    return {"cells": kept, "dropped": dropped, "steps": steps}


def snapshot_version(src: Path) -> dict | None:
    """The code version that made the snapshot's experiment records (None: it has none)."""
    path = src / "results" / EXPERIMENTS / EXPERIMENT_FILE
    return read_json(path).get("code_version") if path.is_file() else None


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
    if (res / EXPERIMENTS).is_dir():
        if not (res / INDEX_FILE).is_file():
            raise UsageError(
                f"{res} has no {INDEX_FILE}, so its records cannot be checked against their "
                "hashes; make the snapshot again (`vreact reproduce --snapshot`)"
            )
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
    steps = _steps(_read(out / STEPS_FILE))
    note(f"[restore] {out}: {len(steps)} finished step(s), {len(cells)} finished cell(s)")
    return {"cells": cells, "dropped": [], "steps": steps}


def same_code(version: dict | None, current: dict) -> bool:
    """Whether a snapshot made by code ``version`` resumes at the ``current`` code."""
    return version is None or version_key(version) == version_key(current)


def restore_and_tell(src: str | Path, out: Path) -> None:
    """``--restore``: make ``out`` from the snapshot ``src`` and say how to go on (at the
    code version that made it: the experiment records refuse another)."""
    from vreact.experiments.runner import current_code_version

    made = snapshot_version(Path(src))
    restore(src, out)
    config = json.loads((out / CONFIG_FILE).read_text())
    go_on = (
        f"vreact reproduce --preset {config.get('preset')} --models {config.get('models')} "
        f"--out {out}"
    )
    if same_code(made, current_code_version()):
        note(f"[restore] to go on: {go_on}")
    else:
        commit = (made or {}).get("git_commit", "?")
        note(
            f"[restore] its records were made by code version {made}, not this one: go on "
            f"in a worktree at that commit (git worktree add ../at-{commit[:7]} {commit}), "
            f"with its code: PYTHONPATH=src python -m vreact.cli {go_on.removeprefix('vreact ')}"
        )
