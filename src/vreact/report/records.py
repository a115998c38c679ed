"""What the report reads: the experiment directories under DIR (``experiment.json``, each
cell's ``summary.json`` or ``errors.json``) as :class:`ExperimentResult` objects, and the
numbers the claims judge (:func:`numbers_from`, driven by the experiment catalogue)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vreact.errors import UsageError
from vreact.experiments.catalogue import EXPERIMENTS, SENSING_DEFAULTS
from vreact.experiments.records import EXPERIMENT_FILE
from vreact.jobs import read_json_dict

DIFFICULTIES = ("easy", "medium", "difficult")


def find_experiment_dirs(root: str | Path) -> list[Path]:
    """Directories holding an experiment.json: ``root`` itself and two levels below."""
    root = Path(root)
    found = []
    for pattern in (EXPERIMENT_FILE, f"*/{EXPERIMENT_FILE}", f"*/*/{EXPERIMENT_FILE}"):
        found += sorted(p.parent for p in root.glob(pattern))
    return found


@dataclass
class CellResult:
    name: str
    label: str
    axes: dict
    status: str  # done | unfinished | not run | skipped: ...
    summary: dict | None = None  # summary.json (evaluate cells)
    errors: dict | None = None  # errors.json (forecast cells)
    timing: dict | None = None  # timing.json (decision-time cells)
    models_source: str = "shipped"
    notes: tuple = ()

    @property
    def rate(self) -> float | None:
        """Success rate in %."""
        if self.summary is None or self.summary.get("success_rate") is None:
            return None
        return 100.0 * self.summary["success_rate"]


@dataclass
class ExperimentResult:
    key: str  # experiment name, plus " (retrained)"
    name: str
    retrain: bool
    directory: Path
    record: dict
    cells: list[CellResult]
    shown: str | None = None  # how the page names the directory (packed results: relative)

    def by(self, **axes) -> list[CellResult]:
        return [c for c in self.cells if all(c.axes.get(k) == v for k, v in axes.items())]

    @property
    def n_done(self) -> int:
        """Cells finished (or skipped for a recorded reason)."""
        return sum(c.status == "done" or c.status.startswith("skipped") for c in self.cells)

    @property
    def complete(self) -> bool:
        return self.n_done == len(self.cells)


def load_experiment(directory: Path, key: str, record: dict) -> ExperimentResult:
    entry = record["experiments"][key]
    cells = []
    for name in entry.get("cells", []):
        meta = record.get("cells", {}).get(name, {})
        d = directory / name
        kind = meta.get("kind", "evaluate")
        summary = _read_result(d / "summary.json") if kind == "evaluate" else None
        errors = _read_result(d / "errors.json") if kind == "forecast" else None
        timing = _read_result(d / "timing.json") if kind == "timing" else None
        status = str(entry.get("status", {}).get(name, "not run"))
        if summary is not None:
            check_same_code(directory, d, record, summary)
        elif status == "done" and kind == "evaluate":
            raise UsageError(
                f"{d / 'summary.json'} is missing, but {directory / EXPERIMENT_FILE} records "
                "the cell done (a damaged or partly copied run); copy the whole directory, "
                "or rerun the experiment with the same command"
            )
        if summary is not None:
            status = "done" if summary.get("complete", True) else "unfinished"
        elif errors is not None or timing is not None:
            status = "done"
        elif not status.startswith("skipped"):
            status = "not run"
        cells.append(
            CellResult(
                name=name,
                label=meta.get("label", name),
                # the sensor's timing where the cell left it at the default
                axes={**SENSING_DEFAULTS, **meta.get("axes", {"method": name})},
                status=status,
                summary=summary,
                errors=errors,
                timing=timing,
                models_source=meta.get("models_source", "shipped"),
                notes=tuple(meta.get("notes") or ()),
            )
        )
    return ExperimentResult(
        key, entry.get("name", key), bool(entry.get("retrain")), directory, record, cells
    )


def forecast_paired(e: ExperimentResult) -> dict | None:
    """The forecaster's minus the CPP's position error, paired window by window
    (:func:`vreact.eval.forecast_pairs.paired`), where both cells recorded their windows."""
    cells = {c.axes.get("method"): c for c in e.cells if c.errors}
    files = {}
    for m in ("ours", "cpp"):
        c = cells.get(m)
        name = (c.errors or {}).get("windows") if c else None
        if not name or not (e.directory / c.name / name).is_file():
            return None
        files[m] = e.directory / c.name / name
    from vreact.eval.forecast_pairs import paired

    return paired(files["ours"], files["cpp"])


def check_same_code(directory: Path, cell_dir: Path, record: dict, summary: dict) -> None:
    """Refuse a cell made (or resumed) by other code than its experiment: its numbers would
    mix code behaviour."""
    from vreact.jobs.version import version_key

    want = version_key(record.get("code_version"))
    if want == (None, None):
        return  # an experiment record of before code versions
    cfg = _read_result(cell_dir / "config.json") or {}
    for where, v in (
        (cell_dir / "config.json", cfg.get("code_version")),
        (cell_dir / "summary.json", summary.get("code_version_resumed")),
    ):
        if v is not None and version_key(v) != want:
            raise UsageError(
                f"{where} was made by code {version_key(v)}, but "
                f"{directory / EXPERIMENT_FILE} by {want}: the records mix code behaviour; "
                "rerun that cell into a fresh --out with one code version"
            )


def _read_result(path: Path) -> dict | None:
    """A cell's result file: None when it is not there (the cell did not finish); a file
    that is there but not a JSON object is damage, not "not run"."""
    if not path.exists():
        return None
    d = read_json_dict(path)
    if d is None:
        raise UsageError(
            f"{path} is damaged (not a whole JSON object); rerun the experiment with the "
            "same command to rewrite it"
        )
    return d


def roots_of(root) -> list[Path]:
    return [Path(r) for r in root] if isinstance(root, list | tuple) else [Path(root)]


def load_all(root, packed: Path | None = None) -> tuple[dict[str, ExperimentResult], list[str]]:
    """{experiment key: result} of every experiment under ``root`` (a directory or a list
    of them; the first directory in order wins a key found twice), and notes about what
    was ignored. ``packed``: the packed results folder ``root`` is (the page names its
    runs relative to the folder's parent)."""
    results: dict[str, ExperimentResult] = {}
    notes = []

    def shown(d: Path) -> str | Path:
        return Path(packed.name, d.relative_to(packed)).as_posix() if packed else d

    for d in [d for r in roots_of(root) for d in find_experiment_dirs(r)]:
        record = read_json_dict(d / EXPERIMENT_FILE)
        if not record or not isinstance(record.get("experiments"), dict):
            raise UsageError(
                f"{d / EXPERIMENT_FILE} is damaged (not a readable experiment record); "
                "rerun `vreact experiment` on that directory or remove it from DIR"
            )
        for key in record["experiments"]:
            if key in results:
                first = results[key].shown or results[key].directory
                notes.append(f"{key} in {shown(d)} ignored: already read from {first}")
                continue
            results[key] = load_experiment(d, key, record)
            if packed:
                results[key].shown = str(shown(d))
    return results, notes


def pick(results: dict[str, ExperimentResult], name: str) -> ExperimentResult | None:
    """The retrained variant of ``name`` where it is complete (the paper's protocol), else
    the shipped-model one (else an unfinished retrained run, if that is all there is)."""
    retrained, shipped = results.get(f"{name} (retrained)"), results.get(name)
    if retrained is not None and (retrained.complete or shipped is None):
        return retrained
    return shipped


def numbers_from(results: dict[str, ExperimentResult]) -> dict:
    """The numbers the claims read, in % (None where an experiment was not run), per
    experiment of the catalogue: a success rate per method and value of the varied setting
    (``axis``), a rate per category or difficulty (``per_category``, ``per_difficulty``), or
    the L2 errors per method (``forecast``)."""
    num: dict[str, Any] = {}
    for exp in EXPERIMENTS.values():
        e = pick(results, exp.name)
        if e is None:
            continue
        d: dict = {}
        if exp.readout == "forecast":
            d = {
                c.axes["method"]: {
                    k[3:]: v for k, v in c.errors.items() if k.startswith("l2_") and v is not None
                }
                for c in e.cells
                if c.errors
            }
            paired = forecast_paired(e)
            if paired is not None:
                d["paired"] = paired
        elif exp.readout in ("per_category", "per_difficulty"):
            for c in e.cells:
                if c.summary and c.summary.get(exp.readout):
                    d[c.axes["method"]] = {
                        k: 100.0 * v["success_rate"]
                        for k, v in c.summary[exp.readout].items()
                        if v.get("count") and v.get("success_rate") is not None
                    }
        elif exp.column:
            for c in e.cells:
                if c.rate is not None:
                    d.setdefault(c.axes["method"], {})[c.axes.get(exp.column)] = c.rate
        num[exp.name] = d
    return num


def object_masses() -> dict[str, float]:
    from vreact.world.objects import CATEGORIES

    return {name: c.mass for name, c in CATEGORIES.items()}
