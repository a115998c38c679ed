"""``vreact report pack RUN [RUN ...] --into results/``: the committed records, the only
source of the results page (``vreact report results``).

Per experiment run ``RUN`` (an experiment directory, or a folder of them), ``INTO/<run>/``
gets its ``experiment.json`` and per cell ``cell.json``, ``config.json``, ``summary.json``
(``errors.json`` and plots of a forecast cell) with every path made relative
(:mod:`vreact.jobs.paths`; old records' absolute paths are rebased on their
``checkpoints/`` or on the run's own folder), and the episodes as compact rows in
``episodes.csv.gz`` (:data:`ROW_FIELDS`; gzip with a fixed mtime, so packing the same
records twice gives the same bytes). ``throw_id`` names a throw by content (the same throw
in two cells has the same id: methods are compared on it); ``throw_difficulty`` and
``throw_reachable`` come from the drone-free flight of the throw
(:mod:`vreact.task.throwfacts`), the same for every agent. ``INTO/index.json`` lists the
runs with their code versions and the kernel set each cell ran on
(:func:`vreact.jobs.kernels.kernel_set`); a run made by ``vreact reproduce`` keeps the time
of each of its steps (:mod:`vreact.report.steps`)."""

from __future__ import annotations

import csv
import gzip
import hashlib
import io
import json
import shutil
from pathlib import Path
from typing import Any

from vreact.errors import UsageError
from vreact.experiments.records import CELL_FILE, EXPERIMENT_FILE
from vreact.jobs.paths import SHIPPED, absolute_paths, portable, record_path
from vreact.log import note
from vreact.report.steps import pack_steps

INDEX_FILE, ROWS_FILE, PREAMBLE_FILE = "index.json", "episodes.csv.gz", "preamble.md"
FORMAT = 1
ROW_FIELDS = (
    "repeat",
    "episode",
    "throw_id",
    "scene",
    "category",
    "env_seed",
    "agent_seed",
    "throw_difficulty",
    "throw_reachable",
    "difficulty",
    "collisions",
    "caught",
    "termination_reason",
    "steps",
    "min_distance",
)
INT_FIELDS = ("repeat", "episode", "scene", "env_seed", "agent_seed", "collisions", "steps")


def throw_id(throw: dict) -> str:
    """A throw named by its content: the first 12 hex digits of the sha256 of its JSON."""
    t = {k: v for k, v in throw.items() if k != "throw_id"}
    return hashlib.sha256(json.dumps(t, sort_keys=True).encode()).hexdigest()[:12]


def dump(obj: Any) -> str:
    return json.dumps(obj, indent=1, sort_keys=True) + "\n"


def rebase(obj: Any, run: Path, file_dir: Path) -> Any:
    """A record of ``run`` (read in ``file_dir``) with no absolute path: paths under this
    tree as :func:`portable` writes them; an old record's paths by their last
    ``checkpoints`` folder (``checkpoints/NAME``) or by the run's folder name."""
    if isinstance(obj, str) and " /" in obj:  # paths inside prose (a cell's notes): each
        # word that is one, relative to the experiment dir (``models/<condition>``)
        return " ".join(rebase(w, run, run) if w.startswith("/") else w for w in obj.split(" "))
    obj = portable(obj, file_dir)
    if isinstance(obj, dict):
        return {k: rebase(v, run, file_dir) for k, v in obj.items()}
    if isinstance(obj, list):
        return [rebase(v, run, file_dir) for v in obj]
    if isinstance(obj, str) and obj.startswith("/") and absolute_paths(obj):
        parts = Path(obj).parts
        if SHIPPED in parts:
            i = len(parts) - 1 - parts[::-1].index(SHIPPED)
            return Path(*parts[i:]).as_posix()
        if run.name in parts:
            i = len(parts) - 1 - parts[::-1].index(run.name)
            return record_path(run.joinpath(*parts[i + 1 :]), file_dir)
    return obj


def read_json(path: Path) -> dict:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise UsageError(f"{path} is damaged ({e}); rerun the experiment to rewrite it") from e
    if not isinstance(d, dict):
        raise UsageError(f"{path} is not a JSON object; rerun the experiment to rewrite it")
    return d


def write_rows(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, ROW_FIELDS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k) for k in ROW_FIELDS})
    with open(path, "wb") as f, gzip.GzipFile("", "wb", 9, f, mtime=0) as g:
        g.write(buf.getvalue().encode())


def read_rows(path: Path) -> list[dict]:
    """The rows of an ``episodes.csv.gz``: ints, floats and booleans as such."""
    try:
        text = gzip.decompress(path.read_bytes()).decode()
    except (OSError, EOFError, ValueError) as e:
        raise UsageError(f"{path} is damaged ({e}); pack the run again") from e
    rows = []
    for n, r in enumerate(csv.DictReader(io.StringIO(text)), 2):  # line 1: the header
        try:
            for k in INT_FIELDS:
                r[k] = int(r[k]) if r[k] != "" else None
            if r["caught"] not in ("True", "False"):
                raise ValueError(f"caught is {r['caught']!r}, not True or False")
            r["caught"] = r["caught"] == "True"
            tr = r["throw_reachable"]
            r["throw_reachable"] = tr == "True" if tr else None
            r["min_distance"] = float(r["min_distance"]) if r["min_distance"] != "" else None
        except (KeyError, TypeError, ValueError) as e:
            what = f"no column {e}" if isinstance(e, KeyError) else str(e)
            raise UsageError(
                f"{path} row {n}: not an episode row ({what}); pack the run again "
                "(`vreact report pack`)"
            ) from None
        rows.append(r)
    return rows


class ThrowFactsCache:
    """The drone-free facts of the throws met (one physics-only world, made when needed)."""

    def __init__(self) -> None:
        self.world, self.facts = {}, {}

    def __call__(self, throw: dict, launch_tau: float | None) -> tuple[str, bool]:
        from vreact.task.freeflight import free_flight
        from vreact.task.throwfacts import facts_of
        from vreact.task.throws import Throw
        from vreact.world.mujoco_world import MujocoWorld

        key = (throw_id(throw), launch_tau)
        if key not in self.facts:
            if launch_tau not in self.world:
                self.world[launch_tau] = MujocoWorld(launch_tau=launch_tau)
            w = self.world[launch_tau]
            flight = free_flight(w, Throw.from_dict(throw))
            f = facts_of(-1, throw["category"], flight, w.control_timestep)
            self.facts[key] = (f.difficulty, f.reachable)
        return self.facts[key]

    def close(self) -> None:
        for w in self.world.values():
            w.close()


def episode_rows(journal: Path, launch_tau: float | None, facts: ThrowFactsCache) -> list[dict]:
    rows = []
    for n, line in enumerate(journal.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            r = json.loads(line)
        except ValueError as e:
            raise UsageError(f"{journal}:{n} is damaged ({e}); resume the cell to repair it") from e
        diff, reach = facts(r["throw"], launch_tau)
        rows.append(
            {**r, "throw_id": throw_id(r["throw"]), "throw_difficulty": diff,
             "throw_reachable": reach}
        )  # fmt: skip
    rows.sort(key=lambda r: (r["repeat"], r["episode"]))
    return rows


def _same_weights(a: Path, b: Path) -> bool:
    """Whether model runs ``a`` and ``b`` hold the same weights files, byte for byte."""
    names = sorted(p.name for p in b.glob("*.safetensors") if p.name != "last.safetensors")
    if not names:
        return False
    from vreact.checks import sha256

    return all((a / n).is_file() and sha256(a / n) == sha256(b / n) for n in names)


def published_models(config: dict, cell_dir: Path) -> dict:
    """A cell's config.json with each model run of its own experiment (``../models/<condition>
    /<model>``) that is published in this checkout (``models/retrained/<condition>/<model>``,
    the same weights byte for byte) recorded as the published one, so that the packed cell
    replays from the checkout (``vreact report results --check``) without its run."""
    from vreact.jobs.paths import PUBLISHED, load_path, published_dir
    from vreact.report.strips import MODEL_KEYS

    ac = config.get("agent_config")
    if not isinstance(ac, dict) or not published_dir().is_dir():
        return config
    out = dict(ac)
    for key in MODEL_KEYS:
        value = ac.get(key)
        if not isinstance(value, str) or Path(value).parts[:2] == PUBLISHED:
            continue
        here = load_path(value, cell_dir)
        if not here.is_dir():
            continue
        try:  # a run made on the published models themselves
            rest = here.resolve().relative_to(published_dir().resolve()).parts
        except ValueError:
            parts = here.resolve().parts
            if "models" not in parts:
                continue
            rest = parts[len(parts) - parts[::-1].index("models") :]
        published = published_dir().joinpath(*rest)
        if published.is_dir() and _same_weights(here, published):
            out[key] = Path(*PUBLISHED, *rest).as_posix()
    return {**config, "agent_config": out}


def pack_run(run: Path, dest: Path, facts: ThrowFactsCache) -> dict:
    """Pack one experiment directory ``run`` into ``dest``; its index entry."""
    record = read_json(run / EXPERIMENT_FILE)
    if not isinstance(record.get("experiments"), dict) or not isinstance(record.get("cells"), dict):
        raise UsageError(f"{run / EXPERIMENT_FILE} is not an experiment record; rerun it")
    dest.mkdir(parents=True, exist_ok=True)
    (dest / EXPERIMENT_FILE).write_text(dump(rebase(record, run, run)))
    kernels, rows_missing = {}, []
    for name in sorted(record["cells"]):
        src = run / name
        if not src.is_dir():
            continue
        out = dest / name
        out.mkdir(exist_ok=True)
        for f in (CELL_FILE, "config.json", "summary.json", "errors.json", "timing.json"):
            if (src / f).is_file():
                rec = rebase(read_json(src / f), run, src)
                if f == "config.json":
                    rec = published_models(rec, src)
                (out / f).write_text(dump(rec))
        for png in sorted(src.glob("*.png")):
            shutil.copyfile(png, out / png.name)
        if (src / "window_errors.csv.gz").is_file():  # a forecast cell's per-window errors
            shutil.copyfile(src / "window_errors.csv.gz", out / "window_errors.csv.gz")
        summary = read_json(src / "summary.json") if (src / "summary.json").is_file() else None
        if summary is not None:
            kernels[name] = summary.get("kernels")
            if (src / "episodes.jsonl").is_file():
                tau = (read_json(src / "config.json").get("env_config") or {}).get("launch_tau")
                write_rows(out / ROWS_FILE, episode_rows(src / "episodes.jsonl", tau, facts))
            elif (src / ROWS_FILE).is_file():  # a packed cell (a restored snapshot's) as it is
                shutil.copyfile(src / ROWS_FILE, out / ROWS_FILE)
            else:
                rows_missing.append(name)
    left = [
        f"{p.relative_to(dest)}: {a}"
        for p in sorted(dest.rglob("*.json"))
        for a in absolute_paths(json.loads(p.read_text()))
    ]
    if left:
        raise UsageError(
            f"{run}: these paths cannot be made relative (outside the repository and the "
            f"run): {'; '.join(left[:5])}; move what they name under the run or the repository"
        )
    return {
        "run": dest.name,
        "steps": pack_steps(run, dest),
        "code_version": record.get("code_version"),
        "preset": record.get("preset"),
        "kernels": kernels,
        "cells_without_episode_rows": rows_missing,
    }


def pack(
    runs: list[str | Path],
    into: str | Path,
    preamble: str | Path | None = None,
    add: bool = False,
) -> dict:
    """Pack experiment runs into ``into`` (see the module docstring); returns the index.
    ``add``: keep the runs ``into`` already holds (its index's entries), the new ones
    added after them or in place of the one of their name; else the index lists ``runs``
    alone."""
    from vreact.report.records import find_experiment_dirs

    into = Path(into)
    dirs: list[Path] = []
    for r in runs:
        found = find_experiment_dirs(r) if Path(r).is_dir() else []
        if not found:
            raise UsageError(
                f"{r}: no experiment ({EXPERIMENT_FILE}) there or two levels below; pass "
                "directories that `vreact experiment --out` wrote"
            )
        dirs += found
    names = [d.name for d in dirs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UsageError(f"two runs are both named {', '.join(dup)}; rename one folder")
    if preamble is not None and not Path(preamble).is_file():
        raise UsageError(f"--preamble {preamble}: no such file")
    kept: list[dict] = []
    if add:
        kept = packed_runs(into, exclude=set(names))
    into.mkdir(parents=True, exist_ok=True)
    facts = ThrowFactsCache()
    try:
        entries = []
        for d in dirs:
            if (into / d.name).exists():
                shutil.rmtree(into / d.name)
            entries.append(pack_run(d, into / d.name, facts))
            collect_looks(d, into)
            note(f"[pack] {d} -> {into / d.name}")
    finally:
        facts.close()
    index = {"format": FORMAT, "runs": kept + entries}
    (into / INDEX_FILE).write_text(dump(index))
    if preamble is not None:
        shutil.copyfile(preamble, into / PREAMBLE_FILE)
    index = seal(into)  # every file's sha256 (vreact.report.integrity checks them)
    size = sum(p.stat().st_size for p in into.rglob("*") if p.is_file())
    note(f"[pack] wrote {into} ({len(entries)} run(s), {size / 1e6:.2f} MB)")
    return index


def packed_runs(into: Path, exclude: set[str]) -> list[dict]:
    """The index entries of the runs packed in ``into`` but those named in ``exclude``
    (``vreact report pack --add`` checks the pack against its hashes first:
    :func:`vreact.report.integrity.verify`, so that it never seals an edited pack anew)."""
    index = read_index(into)
    if index is None:
        raise UsageError(
            f"--add: {into} holds no packed results ({INDEX_FILE}); pack without --add"
        )
    return [r for r in index.get("runs", []) if r.get("run") not in exclude]


def collect_looks(run: Path, into: Path) -> int:
    """Add the look records of ``run``'s cells (``CELL/test_looks.jsonl``, written by
    :mod:`vreact.eval.looks`) to the pack's look log ``into/test_looks.jsonl``, each reading
    once; the number added."""
    from vreact.eval.looks import LOOK_FILE, append_look, read_looks

    added = 0
    for f in sorted(Path(run).glob(f"*/{LOOK_FILE}")):
        for rec in read_looks(f):
            added += append_look(into / LOOK_FILE, rec)
    return added


UNSEALED = ("test_looks.jsonl",)  # not hashed anywhere: the look log grows by itself


def file_hashes(root: Path, index: dict | None = None) -> dict[str, str]:
    """{path relative to ``root``: sha256} of the files the page is made from: every file of
    the index's runs (but look logs) and the preamble. Other files beside them (a page
    rendered into the folder, a nested pack, results/val_redo) are not part of the pack."""
    root = Path(root)
    index = read_index(root) if index is None else index
    files = [root / PREAMBLE_FILE] if (root / PREAMBLE_FILE).is_file() else []
    for entry in (index or {}).get("runs", []):
        files += [p for p in sorted((root / entry["run"]).rglob("*")) if p.is_file()]
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(files)
        if p.name not in UNSEALED
    }


def seal(root: str | Path) -> dict:
    """Record every file's sha256 in ``root``'s index; the index."""
    root = Path(root)
    index = read_index(root)
    if index is None:
        raise UsageError(f"{root} is not a packed results folder (no {INDEX_FILE})")
    index["sha256"] = file_hashes(root, index)
    (root / INDEX_FILE).write_text(dump(index))
    note(f"[seal] {root / INDEX_FILE}: {len(index['sha256'])} file(s) hashed")
    return index


def read_index(root: Path) -> dict | None:
    """``root``'s index.json (None: ``root`` is not a packed results folder)."""
    p = Path(root) / INDEX_FILE
    if not p.exists():
        return None
    d = read_json(p)
    if d.get("format") != FORMAT or not isinstance(d.get("runs"), list):
        raise UsageError(f"{p} is not a results index of this vreact; pack the runs again")
    return d
