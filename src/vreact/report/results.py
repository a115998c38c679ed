"""``vreact report DIR --out docs/results.md``: every experiment found under DIR, as
Markdown tables beside the paper's numbers, PNG plots, and a "Claims" section that checks
each of the paper's claims on the numbers.

DIR is an experiment directory (``vreact experiment NAME --out DIR``: it holds
``experiment.json``) or a folder of them (searched two levels down). Experiments not found
are listed as "not run"; cells not finished are starred, cells not run say so.

A claim is judged on the point estimates (success rates in %): "holds" or "does not hold",
with the numbers it was judged on. Differences smaller than the 95% intervals shown in the
tables are not statistically meaningful; the report says so rather than hiding a verdict.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vreact.configs import arg, check_keys, field_names, settings
from vreact.errors import UsageError
from vreact.experiments import (
    CAMERA_LABELS,
    EXPERIMENT_FILE,
    EXPERIMENT_NAMES,
    EXPERIMENTS,
    METHOD_LABELS,
    N_VALUES,
)
from vreact.jobs import read_json_dict

# The paper's numbers (success rates in %, errors in m, m/s, m/s^2), typed from
# /work/shared/REFERENCE.md.
PAPER: dict[str, Any] = {
    # REFERENCE.md "Headline results" table (the paper's Tab. "Quantitative results"):
    # method -> N -> (mean, std over 3 runs); model-free: only its best.
    "main": {
        "cpp": {
            100000: (22.92, 2.3),
            10000: (22.57, 2.0),
            1000: (21.04, 1.2),
            100: (18.72, 1.8),
            10: (10.86, 0.5),
        },
        "cpp-kf": {
            100000: (23.22, 1.29),
            10000: (22.78, 0.90),
            1000: (21.88, 0.79),
            100: (19.29, 0.81),
            10: (12.17, 1.2),
        },
        "modelfree": {None: (4.54, 2.3)},
        "me-uniform": {
            100000: (6.12, 0.7),
            10000: (6.11, 0.7),
            1000: (6.00, 0.5),
            100: (5.99, 0.5),
            10: (5.12, 1.0),
        },
        "ours-uniform": {
            100000: (26.01, 1.3),
            10000: (25.47, 1.3),
            1000: (23.61, 1.5),
            100: (20.65, 0.93),
            10: (10.58, 1.1),
        },
        "ours-full": {
            100000: (29.34, 0.9),
            10000: (29.26, 1.4),
            1000: (29.12, 0.8),
            100: (29.14, 0.8),
            10: (24.72, 1.6),
        },
        "oracle": {
            100000: (68.67, 1.9),
            10000: (76.00, 0.0),
            1000: (78.67, 1.9),
            100: (66.00, 3.3),
            10: (49.33, 10.5),
        },
    },
    # REFERENCE.md "Other results": difficulty (Ours uniform AS / Ours full), and the
    # share of test throws per difficulty (REFERENCE.md "World": 43% / 33% / 24%)
    "difficulty": {
        "proportion": {"easy": 43.0, "medium": 33.0, "difficult": 24.0},
        "ours-uniform": {"easy": 46.4, "medium": 18.4, "difficult": 1.2},
        "ours-full": {"easy": 51.9, "medium": 20.7, "difficult": 1.6},
    },
    # REFERENCE.md "Other results": mobility 100/80/60/40/20% of the maximum acceleration
    "mobility": {
        "ours-uniform": {1.0: 26.0, 0.8: 23.6, 0.6: 16.0, 0.4: 10.5, 0.2: 3.3},
        "ours-full": {1.0: 29.3, 0.8: 25.1, 0.6: 18.4, 0.4: 10.5, 0.2: 3.5},
    },
    # REFERENCE.md "Other results": camera GT / Est / Fixed (camera modes oracle/agent/fixed)
    "camera": {
        "ours-uniform": {"oracle": 54.7, "agent": 26.0, "fixed": 18.6},
        "ours-full": {"oracle": 59.3, "agent": 29.3, "fixed": 20.2},
    },
    # REFERENCE.md "Other results": unseen categories (the full model), mean +- std
    "unseen": {"ours-full": {"unseen": (29.12, 0.9)}},
    # REFERENCE.md "Other results": forecast error (L2), ours vs CPP
    "forecast-error": {
        "ours": {"position": 0.644, "velocity": 0.037, "acceleration": 0.007},
        "cpp": {"position": 0.686, "velocity": 0.148, "acceleration": 0.007},
    },
    # REFERENCE.md "Other results": per-category success of the full model ranged over
    # [0.0, 65.9] (the paper's per-category table has icons, not names, as column heads)
    "category": {"ours-full": {"range": (0.0, 65.9)}},
    # REFERENCE.md: "Longer horizons than H = 3 did worse"; the noise and horizon results
    # are figures in the paper, with no numbers
    "horizon": None,
    "noise": None,
}

DIFFICULTIES = ("easy", "medium", "difficult")


# ---------------------------------------------------------------------------- loading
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
        summary = _read_result(d / "summary.json") if meta.get("kind") != "forecast" else None
        errors = _read_result(d / "errors.json") if meta.get("kind") == "forecast" else None
        status = str(entry.get("status", {}).get(name, "not run"))
        if summary is not None:
            status = "done" if summary.get("complete", True) else "unfinished"
        elif errors is not None:
            status = "done"
        elif not status.startswith("skipped"):
            status = "not run"
        cells.append(
            CellResult(
                name=name,
                label=meta.get("label", name),
                axes=meta.get("axes", {"method": name}),
                status=status,
                summary=summary,
                errors=errors,
                models_source=meta.get("models_source", "shipped"),
                notes=tuple(meta.get("notes") or ()),
            )
        )
    return ExperimentResult(
        key, entry.get("name", key), bool(entry.get("retrain")), directory, record, cells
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
            "same command to rewrite it, or delete the file to report the cell as not run"
        )
    return d


def _roots(root) -> list[Path]:
    return [Path(r) for r in root] if isinstance(root, list | tuple) else [Path(root)]


def load_all(root) -> tuple[dict[str, ExperimentResult], list[str]]:
    """{experiment key: result} of every experiment under ``root`` (a directory or a list
    of them; the first directory in order wins a key found twice), and notes about what
    was ignored."""
    results: dict[str, ExperimentResult] = {}
    notes = []
    for d in [d for r in _roots(root) for d in find_experiment_dirs(r)]:
        record = read_json_dict(d / EXPERIMENT_FILE)
        if not record or not isinstance(record.get("experiments"), dict):
            raise UsageError(
                f"{d / EXPERIMENT_FILE} is damaged (not a readable experiment record); "
                "rerun `vreact experiment` on that directory or remove it from DIR"
            )
        for key in record["experiments"]:
            if key in results:
                notes.append(f"{key} in {d} ignored: already read from {results[key].directory}")
                continue
            results[key] = load_experiment(d, key, record)
    return results, notes


def pick(results: dict[str, ExperimentResult], name: str) -> ExperimentResult | None:
    """The retrained variant of ``name`` where it is complete (the paper's protocol), else
    the shipped-model one (else an unfinished retrained run, if that is all there is)."""
    retrained, shipped = results.get(f"{name} (retrained)"), results.get(name)
    if retrained is not None and (retrained.complete or shipped is None):
        return retrained
    return shipped


# ---------------------------------------------------------------------------- numbers
def numbers_from(results: dict[str, ExperimentResult]) -> dict:
    """The numbers the claims read, in % (None where an experiment was not run)."""
    num: dict[str, Any] = {}
    e = results.get("main")
    if e:
        num["main"] = {}
        for c in e.cells:
            if c.rate is not None:
                num["main"].setdefault(c.axes["method"], {})[c.axes.get("n")] = c.rate
    for name, axis in (("mobility", "mobility"), ("noise", "noise"), ("horizon", "horizon")):
        e = pick(results, name)
        if e:
            d: dict = {}
            for c in e.cells:
                if c.rate is not None:
                    d.setdefault(c.axes["method"], {})[c.axes[axis]] = c.rate
            num[name] = d
    e = results.get("camera")
    if e:
        num["camera"] = {}
        for c in e.cells:
            if c.rate is not None:
                num["camera"].setdefault(c.axes["method"], {})[c.axes["camera"]] = c.rate
    for name, field in (("category", "per_category"), ("difficulty", "per_difficulty")):
        e = results.get(name)
        if e:
            num[name] = {}
            for c in e.cells:
                if c.summary and c.summary.get(field):
                    num[name][c.axes["method"]] = {
                        k: 100.0 * v["success_rate"]
                        for k, v in c.summary[field].items()
                        if v.get("count") and v.get("success_rate") is not None
                    }
    e = pick(results, "unseen")
    if e:
        num["unseen"] = {}
        for c in e.cells:
            if c.rate is not None:
                num["unseen"].setdefault(c.axes["method"], {})[c.axes["categories"]] = c.rate
    e = results.get("forecast-error")
    if e:
        num["forecast-error"] = {
            c.axes["method"]: {
                k[3:]: v for k, v in c.errors.items() if k.startswith("l2_") and v is not None
            }
            for c in e.cells
            if c.errors
        }
    return num


# ---------------------------------------------------------------------------- claims
@dataclass
class Claim:
    title: str
    holds: bool | None  # None: not run / nothing to judge
    detail: str
    paper: str = ""

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "does not hold", None: "not run"}[self.holds]


def _p(x: float) -> str:
    return f"{x:.1f}"


def _best(per_n: dict) -> float:
    return max(per_n.values())


ORDER = ("ours-full", "ours-uniform", "cpp-kf", "cpp", "me-uniform")


def claim_ordering(main: dict | None) -> Claim:
    """ours-full > ours-uniform > cpp-kf > cpp > me-uniform and ours-full > model-free
    (each method's best over N)."""
    title = (
        "Method ordering: Ours full > Ours uniform AS > CPP+KF > CPP > ME, and full > model-free"
    )
    paper = "29.34 > 26.01 > 23.22 > 22.92 > 6.12; model-free 4.54 (best over N)"
    if not main:
        return Claim(title, None, "main not run", paper)
    best = {m: _best(v) for m, v in main.items() if v}
    pairs = [(a, b) for a, b in zip(ORDER, ORDER[1:], strict=False)] + [("ours-full", "modelfree")]
    checked = [(a, b) for a, b in pairs if a in best and b in best]
    if not checked:
        return Claim(title, None, "not enough methods run", paper)
    bad = [(a, b) for a, b in checked if not best[a] > best[b]]
    missing = sorted({m for p in pairs for m in p} - set(best))
    detail = ", ".join(f"{m} {_p(best[m])}" for m in (*ORDER, "modelfree") if m in best)
    if bad:
        detail += "; violated: " + ", ".join(f"{a} <= {b}" for a, b in bad)
    if missing:
        detail += f"; not run: {', '.join(missing)}"
    return Claim(title, not bad, "best over N: " + detail, paper)


def claim_sampler_small_n(main: dict | None) -> Claim:
    """The learned sampler's gain over uniform (full - uniform) is largest at the smallest N
    (and positive there)."""
    title = "The learned sampler helps most at small N (gain of full over uniform AS)"
    paper = "gain 14.1 at N=10 vs 3.3 at N=1e5"
    full, uni = (main or {}).get("ours-full") or {}, (main or {}).get("ours-uniform") or {}
    ns = sorted(n for n in full if n in uni and n is not None)
    if len(ns) < 2:
        return Claim(title, None, "needs ours-full and ours-uniform at two N or more", paper)
    gain = {n: full[n] - uni[n] for n in ns}
    holds = gain[ns[0]] > 0 and all(gain[ns[0]] >= g for g in gain.values())
    detail = "gain: " + ", ".join(f"N={n} {gain[n]:+.1f}" for n in ns)
    return Claim(title, holds, detail, paper)


def _monotone(
    title: str, paper: str, data: dict | None, order: list, what: str, fmt=lambda x: f"{x:g}"
) -> Claim:
    """Each method's success is non-increasing along ``order`` and lower at its end."""
    if not data:
        return Claim(title, None, f"{what} not run", paper)
    parts, verdicts, short = [], [], []
    for method, vals in sorted(data.items()):
        xs = [x for x in order if x in vals]
        if len(xs) < 2:
            short.append(method)
            continue
        ys = [vals[x] for x in xs]
        ok = all(a >= b for a, b in zip(ys, ys[1:], strict=False)) and ys[0] > ys[-1]
        verdicts.append(ok)
        seq = " -> ".join(f"{fmt(x)}: {_p(y)}" for x, y in zip(xs, ys, strict=True))
        parts.append(f"{method} {seq}{'' if ok else ' (not monotone)'}")
    if not verdicts:
        return Claim(title, None, f"{what}: fewer than two levels run", paper)
    if short:
        parts.append(f"not judged (fewer than two levels run): {', '.join(short)}")
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def claim_mobility(data: dict | None) -> Claim:
    return _monotone(
        "Success falls with less mobility",
        "full 29.3 -> 25.1 -> 18.4 -> 10.5 -> 3.5 (100% -> 20%)",
        data,
        [1.0, 0.8, 0.6, 0.4, 0.2],
        "mobility",
        fmt=lambda x: f"{x:.0%}",
    )


def claim_noise(data: dict | None) -> Claim:
    return _monotone(
        "Success falls with more movement noise",
        "figure: decreases with more noise",
        data,
        [0.0, 0.01, 0.05, 0.1, 0.15],
        "noise",
    )


def claim_horizon(data: dict | None) -> Claim:
    """Every horizon longer than 3 does worse than H = 3."""
    title = "Horizons longer than H = 3 do worse"
    paper = "figure: performance decreases for H > 3"
    if not data:
        return Claim(title, None, "horizon not run", paper)
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        longer = sorted(h for h in vals if h > 3)
        if 3 not in vals or not longer:
            continue
        ok = all(vals[h] < vals[3] for h in longer)
        verdicts.append(ok)
        parts.append(f"{method} " + ", ".join(f"H={h}: {_p(vals[h])}" for h in sorted(vals)))
    if not verdicts:
        return Claim(title, None, "needs H = 3 and a longer horizon", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def _chain(title, paper, data, keys, labels, what) -> Claim:
    if not data:
        return Claim(title, None, f"{what} not run", paper)
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        if not all(k in vals for k in keys):
            continue
        ys = [vals[k] for k in keys]
        ok = all(a > b for a, b in zip(ys, ys[1:], strict=False))
        verdicts.append(ok)
        parts.append(
            f"{method} " + " / ".join(f"{lab} {_p(y)}" for lab, y in zip(labels, ys, strict=True))
        )
    if not verdicts:
        return Claim(title, None, f"{what}: not every level run", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def claim_camera(data: dict | None) -> Claim:
    return _chain(
        "Camera: GT > estimated > fixed",
        "full 59.3 / 29.3 / 20.2",
        data,
        ("oracle", "agent", "fixed"),
        ("GT", "estimated", "fixed"),
        "camera",
    )


def claim_difficulty(data: dict | None) -> Claim:
    return _chain(
        "Easy > medium > difficult",
        "full 51.9 / 20.7 / 1.6",
        data,
        DIFFICULTIES,
        DIFFICULTIES,
        "difficulty",
    )


def _ranks(xs: list[float]) -> list[float]:
    order = sorted(range(len(xs)), key=lambda i: xs[i])
    ranks = [0.0] * len(xs)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and xs[order[j + 1]] == xs[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2.0
        i = j + 1
    return ranks


def spearman(xs: list[float], ys: list[float]) -> float | None:
    """Spearman's rank correlation (ties averaged); None when a side is constant."""
    rx, ry = _ranks(xs), _ranks(ys)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sx = math.sqrt(sum((r - mx) ** 2 for r in rx))
    sy = math.sqrt(sum((r - my) ** 2 for r in ry))
    if sx == 0 or sy == 0:
        return None
    return sum((a - mx) * (b - my) for a, b in zip(rx, ry, strict=True)) / (sx * sy)


def object_masses() -> dict[str, float]:
    from vreact.world.objects import CATEGORIES

    return {name: c.mass for name, c in CATEGORIES.items()}


def claim_heavier(data: dict | None, masses: dict[str, float] | None = None) -> Claim:
    """Success rises with object mass: Spearman rank correlation of (mass, success) > 0."""
    title = "Heavier objects are easier (success rises with mass)"
    paper = "stated in the per-category analysis"
    if not data:
        return Claim(title, None, "category not run", paper)
    masses = masses or object_masses()
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        cats = [c for c in vals if c in masses]
        if len(cats) < 3:
            continue
        rho = spearman([masses[c] for c in cats], [vals[c] for c in cats])
        heavy = [vals[c] for c in cats if masses[c] >= 0.8]
        light = [vals[c] for c in cats if masses[c] <= 0.35]
        ok = rho is not None and rho > 0
        verdicts.append(ok)
        txt = f"{method} Spearman rho {rho:+.2f}" if rho is not None else f"{method} rho n/a"
        if heavy and light:
            txt += (
                f" (mean over >= 0.8 kg {_p(sum(heavy) / len(heavy))}, "
                f"<= 0.35 kg {_p(sum(light) / len(light))})"
            )
        parts.append(txt)
    if not verdicts:
        return Claim(title, None, "fewer than three categories with results", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


UNSEEN_MIN_RATIO = 0.8  # "close": unseen success at least 80% of seen success


def claim_unseen(data: dict | None) -> Claim:
    """Unseen categories reach at least UNSEEN_MIN_RATIO of the seen categories' success."""
    title = "Unseen categories are close to seen ones (unseen >= 80% of seen)"
    paper = "unseen 29.12 vs 29.34 on all categories (full)"
    if not data:
        return Claim(title, None, "unseen not run", paper)
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        if "seen" not in vals or "unseen" not in vals:
            continue
        seen, unseen = vals["seen"], vals["unseen"]
        if seen <= 0:
            parts.append(f"{method} seen 0.0: nothing to compare")
            continue
        ok = unseen >= UNSEEN_MIN_RATIO * seen
        verdicts.append(ok)
        parts.append(f"{method} seen {_p(seen)} / unseen {_p(unseen)} ({unseen / seen:.0%})")
    if not verdicts:
        return Claim(title, None, "; ".join(parts) or "needs seen and unseen cells", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def claim_forecast(data: dict | None) -> Claim:
    """Our forecaster's position error is below the CPP's."""
    title = "The forecaster estimates the object position better than CPP (L2)"
    paper = "0.644 vs 0.686 m"
    ours, cpp = (data or {}).get("ours") or {}, (data or {}).get("cpp") or {}
    if "position" not in ours or "position" not in cpp:
        return Claim(title, None, "forecast-error not run", paper)
    holds = ours["position"] < cpp["position"]
    return Claim(
        title, holds, f"ours {ours['position']:.3f} m vs CPP {cpp['position']:.3f} m", paper
    )


CLAIM_NAMES = (
    "ordering",
    "sampler",
    "mobility",
    "noise",
    "horizon",
    "camera",
    "heavier",
    "difficulty",
    "unseen",
    "forecast",
)


def claims(num: dict) -> list[Claim]:
    """Every claim, in CLAIM_NAMES order."""
    return [
        claim_ordering(num.get("main")),
        claim_sampler_small_n(num.get("main")),
        claim_mobility(num.get("mobility")),
        claim_noise(num.get("noise")),
        claim_horizon(num.get("horizon")),
        claim_camera(num.get("camera")),
        claim_heavier(num.get("category")),
        claim_difficulty(num.get("difficulty")),
        claim_unseen(num.get("unseen")),
        claim_forecast(num.get("forecast-error")),
    ]


# ---------------------------------------------------------------------------- tables
def fmt_cell(c: CellResult | None) -> str:
    """Success %: mean ± std with repeats, else mean (95% interval); * unfinished."""
    if c is None:
        return "not run"
    if c.status.startswith("skipped"):
        return "skipped"
    if c.rate is None:
        return "not run"
    s = c.summary
    if len(s.get("per_repeat") or []) > 1:
        text = f"{c.rate:.1f} ± {100 * s['success_rate_std']:.1f}"
    elif s.get("ci95"):
        lo, hi = s["ci95"]
        text = f"{c.rate:.1f} ({100 * lo:.0f}-{100 * hi:.0f})"
    else:
        text = f"{c.rate:.1f}"
    return text + ("*" if c.status == "unfinished" else "")


def _paper(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, tuple):
        return f"{v[0]:.2f} ± {v[1]:.2f}"
    return f"{v:g}"


def _one(cells: list[CellResult]) -> CellResult | None:
    return cells[0] if cells else None


def _methods(e: ExperimentResult) -> list[str]:
    out = []
    for c in e.cells:
        if c.axes["method"] not in out:
            out.append(c.axes["method"])
    return out


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * (len(header) - 1)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _caption(e: ExperimentResult) -> str:
    summaries = [c.summary for c in e.cells if c.summary]
    if not summaries:
        return ""
    sizes = sorted(
        {
            (s["config"].get("episodes"), s["config"].get("repeats"))
            for s in summaries
            if "config" in s
        }
    )
    models = sorted({c.models_source for c in e.cells})
    txt = (
        "Success %, test split; episodes x repeats "
        + ", ".join(f"{a} x {b}" for a, b in sizes)
        + "; mean ± std over repeats, or mean (95% interval) with one repeat; models: "
        + ", ".join(models)
        + "."
    )
    if any(c.status == "unfinished" for c in e.cells):
        txt += " * unfinished (rerun the same `vreact experiment` command)."
    skipped = [c for c in e.cells if c.status.startswith("skipped")]
    for c in skipped:
        txt += f"\n\n{c.name}: {c.status}."
    notes = sorted({n for c in e.cells for n in c.notes if "trainer has no" in n})
    for n in notes:
        txt += f"\n\nNote: {n}."
    return "\n" + txt + "\n"


def table_main(e: ExperimentResult) -> str:
    ns = sorted({c.axes.get("n") for c in e.cells if c.axes.get("n") is not None}, reverse=True)
    header = ["method", *[f"N={n}" for n in ns], "best"]
    rows = []
    for m in _methods(e):
        cells = e.by(method=m)
        paper = PAPER["main"].get(m, {})
        if m == "modelfree":
            c = _one(cells)
            rows.append([METHOD_LABELS[m], *["-"] * len(ns), fmt_cell(c)])
            rows.append(["  paper", *["-"] * len(ns), _paper(paper.get(None))])
            continue
        vals = [_one(e.by(method=m, n=n)) for n in ns]
        rates = [c.rate for c in vals if c is not None and c.rate is not None]
        rows.append(
            [
                METHOD_LABELS.get(m, m),
                *[fmt_cell(c) for c in vals],
                f"{max(rates):.1f}" if rates else "-",
            ]
        )
        prow = [_paper(paper.get(n)) for n in ns]
        best = max((v[0] for v in paper.values()), default=None)
        rows.append(["  paper", *prow, f"{best:.2f}" if best is not None else "-"])
    return _table(header, rows) + _caption(e)


def table_axis(e: ExperimentResult, axis: str, values: list, labels: list[str], paper) -> str:
    header = ["method", *labels]
    rows = []
    for m in _methods(e):
        rows.append(
            [
                METHOD_LABELS.get(m, m),
                *[fmt_cell(_one(e.by(method=m, **{axis: v}))) for v in values],
            ]
        )
        pm = (paper or {}).get(m)
        if paper is not None:
            rows.append(["  paper", *[_paper(pm.get(v)) if pm else "-" for v in values]])
    return _table(header, rows) + _caption(e)


def table_category(e: ExperimentResult) -> str:
    masses = object_masses()
    methods = _methods(e)
    header = ["category", "mass kg", *[METHOD_LABELS.get(m, m) + " %" for m in methods]]
    per = {m: (_one(e.by(method=m)) or CellResult("", "", {}, "not run")).summary for m in methods}
    rows = []
    for cat in sorted(masses, key=lambda c: (-masses[c], c)):
        row = [cat, f"{masses[cat]:g}"]
        for m in methods:
            v = ((per[m] or {}).get("per_category") or {}).get(cat)
            row.append(
                f"{100 * v['success_rate']:.1f} (n={v['count']})"
                if v and v.get("count")
                else "not run"
            )
        rows.append(row)
    ranges = []
    for m in methods:
        vals = [
            100 * v["success_rate"]
            for v in ((per[m] or {}).get("per_category") or {}).values()
            if v.get("count")
        ]
        if vals:
            ranges.append(f"{METHOD_LABELS.get(m, m)} {min(vals):.1f}-{max(vals):.1f}")
    lo, hi = PAPER["category"]["ours-full"]["range"]
    txt = _table(header, rows) + _caption(e)
    txt += f"\nRange over categories: {'; '.join(ranges) or 'not run'}; paper (full): {lo}-{hi}.\n"
    return txt


def table_difficulty(e: ExperimentResult) -> str:
    header = ["", *DIFFICULTIES]
    methods = _methods(e)
    rows = []
    first = next((c.summary for c in e.cells if c.summary), None)
    if first:
        pd = first["per_difficulty"]
        total = sum(v["count"] for v in pd.values()) or 1
        rows.append(
            ["share of throws %", *[f"{100 * pd[d]['count'] / total:.0f}" for d in DIFFICULTIES]]
        )
    rows.append(["  paper", *[_paper(PAPER["difficulty"]["proportion"][d]) for d in DIFFICULTIES]])
    for m in methods:
        s = (_one(e.by(method=m)) or CellResult("", "", {}, "not run")).summary
        pd = (s or {}).get("per_difficulty") or {}
        rows.append(
            [
                METHOD_LABELS.get(m, m) + " %",
                *[
                    f"{100 * pd[d]['success_rate']:.1f}"
                    if d in pd and pd[d].get("count")
                    else "not run"
                    for d in DIFFICULTIES
                ],
            ]
        )
        pm = PAPER["difficulty"].get(m)
        rows.append(["  paper", *[_paper(pm[d]) if pm else "-" for d in DIFFICULTIES]])
    return _table(header, rows) + _caption(e)


def table_unseen(e: ExperimentResult) -> str:
    header = ["method", "seen categories", "unseen categories"]
    rows = []
    for m in _methods(e):
        rows.append(
            [METHOD_LABELS.get(m, m)]
            + [fmt_cell(_one(e.by(method=m, categories=v))) for v in ("seen", "unseen")]
        )
        pm = PAPER["unseen"].get(m)
        rows.append(["  paper", "-", _paper(pm["unseen"]) if pm else "-"])
    return _table(header, rows) + _caption(e)


def table_forecast(e: ExperimentResult) -> str:
    heads = ("position", "velocity", "acceleration")
    header = ["", "position m", "velocity m/s", "acceleration m/s^2", "samples"]
    rows = []
    for c in e.cells:
        m = c.axes["method"]
        err = c.errors or {}
        rows.append(
            [METHOD_LABELS.get(m, m)]
            + [f"{err[f'l2_{h}']:.3f}" if err.get(f"l2_{h}") is not None else "-" for h in heads]
            + [str(err.get("samples", "not run" if not c.errors else "-"))]
        )
        pm = PAPER["forecast-error"].get(m, {})
        rows.append(["  paper", *[_paper(pm.get(h)) for h in heads], "-"])
    data = next((c.errors.get("data") for c in e.cells if c.errors and c.errors.get("data")), None)
    data = data or e.record.get("forecast_data")
    return _table(header, rows) + (f"\nRecordings: {data}.\n" if data else "")


# ---------------------------------------------------------------------------- plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_lines(
    e: ExperimentResult,
    axis: str,
    values: list,
    path: Path,
    xlabel: str,
    paper: dict | None = None,
    logx: bool = False,
    xvalues: list | None = None,
) -> Path | None:
    """Success vs ``axis`` per method (solid), the paper's where it has numbers (dashed)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.5, 4))
    xs_all = xvalues or values
    drew = False
    for i, m in enumerate(_methods(e)):
        color = f"C{i}"
        pts = [
            (x, c.rate)
            for v, x in zip(values, xs_all, strict=True)
            if (c := _one(e.by(method=m, **{axis: v}))) is not None and c.rate is not None
        ]
        if m == "modelfree":
            c = _one(e.by(method=m))
            if c is not None and c.rate is not None:
                ax.axhline(c.rate, color=color, label=METHOD_LABELS[m])
                drew = True
            continue
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-", color=color, label=METHOD_LABELS.get(m, m))
            drew = True
        pm = (paper or {}).get(m)
        if pm:
            ppts = [
                (x, pm[v][0] if isinstance(pm[v], tuple) else pm[v])
                for v, x in zip(values, xs_all, strict=True)
                if v in pm
            ]
            if ppts:
                ax.plot(
                    *zip(*ppts, strict=True),
                    "--",
                    color=color,
                    alpha=0.6,
                    label=f"{METHOD_LABELS.get(m, m)} (paper)",
                )
    if not drew:
        plt.close(fig)
        return None
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success %")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_categories(e: ExperimentResult, path: Path) -> Path | None:
    plt = _plt()
    masses = object_masses()
    cats = sorted(masses, key=lambda c: (-masses[c], c))
    methods = _methods(e)
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / max(1, len(methods))
    drew = False
    for i, m in enumerate(methods):
        s = (_one(e.by(method=m)) or CellResult("", "", {}, "")).summary or {}
        pc = s.get("per_category") or {}
        ys = [100 * pc[c]["success_rate"] if pc.get(c, {}).get("count") else 0.0 for c in cats]
        if pc:
            ax.bar(
                [j + i * width for j in range(len(cats))], ys, width, label=METHOD_LABELS.get(m, m)
            )
            drew = True
    if not drew:
        plt.close(fig)
        return None
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(cats))])
    ax.set_xticklabels([f"{c} ({masses[c]:g})" for c in cats], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("success %")
    ax.set_title("per category, heaviest first (mass kg)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------- report
SECTION_ORDER = EXPERIMENT_NAMES


def _rel(path: Path, start: Path) -> str:
    return os.path.relpath(path, start).replace(os.sep, "/")


def section(e: ExperimentResult, figures: Path, md_dir: Path) -> tuple[str, list[Path]]:
    """Markdown of one experiment and the figures it wrote."""
    name = e.name
    title = EXPERIMENTS[name].title if name in EXPERIMENTS else name
    suffix = " (models retrained per condition)" if e.retrain else ""
    lines = [
        f"### {name}: {title}{suffix}\n",
        f"From `{e.directory}`; paper: "
        f"{EXPERIMENTS[name].paper if name in EXPERIMENTS else '-'}.\n",
    ]
    figs: list[Path] = []
    tag = name + ("-retrained" if e.retrain else "")

    def fig(p: Path | None, alt: str) -> None:
        if p is not None:
            figs.append(p)
            lines.append(f"\n![{alt}]({_rel(p, md_dir)})\n")

    if name == "main":
        lines.append(table_main(e))
        fig(
            plot_lines(
                e,
                "n",
                list(N_VALUES),
                figures / "success_vs_n.png",
                "N (log)",
                PAPER["main"],
                logx=True,
            ),
            "success vs N",
        )
    elif name == "mobility":
        vals = list(EXPERIMENTS[name].values)
        lines.append(table_axis(e, "mobility", vals, [f"{v:.0%}" for v in vals], PAPER["mobility"]))
        fig(
            plot_lines(
                e,
                "mobility",
                vals,
                figures / f"success_vs_{tag}.png",
                "mobility (share of max acceleration)",
                PAPER["mobility"],
            ),
            "success vs mobility",
        )
    elif name == "noise":
        vals = list(EXPERIMENTS[name].values)
        lines.append(table_axis(e, "noise", vals, [f"{v:g}" for v in vals], None))
        lines.append("\nPaper: a figure (success decreases with more noise), no numbers.\n")
        fig(
            plot_lines(
                e, "noise", vals, figures / f"success_vs_{tag}.png", "movement noise std (m)"
            ),
            "success vs noise",
        )
    elif name == "horizon":
        vals = list(EXPERIMENTS[name].values)
        lines.append(table_axis(e, "horizon", vals, [f"H={v}" for v in vals], None))
        lines.append("\nPaper: a figure (longer than H = 3 did worse), no numbers.\n")
        fig(
            plot_lines(e, "horizon", vals, figures / "success_vs_horizon.png", "horizon H"),
            "success vs horizon",
        )
    elif name == "camera":
        vals = list(EXPERIMENTS[name].values)
        lines.append(
            table_axis(e, "camera", vals, [CAMERA_LABELS[v] for v in vals], PAPER["camera"])
        )
    elif name == "category":
        lines.append(table_category(e))
        fig(plot_categories(e, figures / "per_category.png"), "per-category success")
    elif name == "difficulty":
        lines.append(table_difficulty(e))
    elif name == "unseen":
        lines.append(table_unseen(e))
        if not e.retrain:
            lines.append(
                "\nShipped models: they were trained on all 20 categories, so the 'unseen' "
                "ones were seen in training; run with --retrain for the paper's protocol.\n"
            )
    elif name == "forecast-error":
        lines.append(table_forecast(e))
        for c in e.cells:  # the forecast-vs-truth plot `evaluate-forecaster` drew, per model
            src = e.directory / c.name / "forecast.png"
            if c.status == "done" and src.is_file():
                figures.mkdir(parents=True, exist_ok=True)
                dst = figures / f"forecast_vs_truth_{c.axes.get('method', c.name)}.png"
                shutil.copyfile(src, dst)
                fig(dst, f"forecast vs truth, {c.label}")
    return "\n".join(lines), figs


STRIP_AGENT = "ours-full"


def strip_cell(results: dict[str, ExperimentResult]) -> Path | None:
    """The evaluation cell whose episodes the strips replay: the full model at the default
    setting (N = 1000 preferred, agent camera, mobility 1, no noise), from ``main`` first."""
    best = None
    for e in sorted(results.values(), key=lambda e: (e.name != "main", e.retrain, e.key)):
        for c in e.cells:
            a = c.axes
            if (
                a.get("method") == STRIP_AGENT
                and c.status == "done"
                and a.get("camera", "agent") == "agent"
                and a.get("mobility", 1.0) == 1.0
                and not a.get("noise")
                and a.get("categories") is None
                and a.get("horizon", 3) == 3
            ):
                score = (a.get("n") != 1000, e.name != "main")
                if best is None or score < best[0]:
                    best = (score, e.directory / c.name)
    return None if best is None else best[1]


def strips_section(results: dict[str, ExperimentResult], figures: Path, md_dir: Path) -> str:
    """Replay a caught and a missed throw of the full model and embed their frame strips."""
    from vreact.report.strips import replay_strip

    cell = strip_cell(results)
    if cell is None:
        return ""
    lines = [
        "## A caught and a missed throw\n",
        f"Replayed from `{cell}` (the same throw, env seed and agent seed as recorded); "
        "five frames evenly spaced over the episode, each the third-person view (object "
        "path yellow, drone path blue, the agent's forecast red) beside the 64 px ego frame "
        "the agent saw.\n",
    ]
    for caught, tag in ((True, "catch"), (False, "miss")):
        got = replay_strip(cell, caught, figures / f"strip_{tag}.png")
        if got is None:
            lines.append(f"- no {tag} in that cell\n")
            continue
        lines.append(
            f"\n{tag.capitalize()}: episode {got['episode']}, {got['category']}, "
            f"{got['difficulty']}, {got['steps']} steps, ends: {got['reason']}\n"
        )
        lines.append(f"\n![{tag}]({_rel(Path(got['path']), md_dir)})\n")
    return "\n".join(lines)


def videos_section(roots: list[Path], md_dir: Path) -> str:
    vids = []
    for d in [d for r in roots for d in (r / "videos", *sorted(r.glob("*/videos")))]:
        if d.is_dir():
            vids += sorted(p for p in d.iterdir() if p.suffix.lower() in (".mp4", ".gif"))
    if not vids:
        return ""
    lines = ["## Videos\n"]
    for v in vids:
        rel = _rel(v, md_dir)
        lines.append(
            f"- ![{v.stem}]({rel})" if v.suffix.lower() == ".gif" else f"- [{v.name}]({rel})"
        )
    return "\n".join(lines) + "\n"


def render(
    root,
    out: str | Path,
    figures: str | Path | None = None,
    strips: bool = False,
    preamble: str | Path | None = None,
) -> dict:
    """Write the report of every experiment under ``root`` (a directory or a list of them:
    experiments of several runs, each with its own code version) to ``out`` (Markdown) and its
    plots to ``figures`` (default: a ``figures`` folder next to ``out``). ``strips``: also
    replay a caught and a missed throw of the full model into frame strips (needs its
    models); ``preamble``: a Markdown file put after the title (how the models were made)."""
    from vreact import checks

    roots, out = _roots(root), Path(out)
    for r in roots:
        if not r.is_dir():
            raise FileNotFoundError(f"{r}: no such directory (run `vreact experiment` first)")
    if preamble and not Path(preamble).is_file():
        raise FileNotFoundError(f"--preamble {preamble}: no such file")
    results, notes = load_all(roots)
    if not results:
        raise UsageError(
            f"no experiment ({EXPERIMENT_FILE}) in {', '.join(map(str, roots))} or two levels "
            "below; run `vreact experiment NAME --out DIR` first"
        )
    checks.out_file(out)
    figures = checks.out_dir(figures if figures else out.parent / "figures", "--figures")
    md_dir = out.parent
    parts = ["# Results: every experiment of the paper\n"]
    if preamble:
        pre = Path(preamble)
        if not pre.is_file():
            raise FileNotFoundError(f"--preamble {pre}: no such file")
        parts.append(pre.read_text().rstrip() + "\n")
    presets = sorted({str(e.record.get("preset")) for e in results.values()})
    versions = sorted(
        {json.dumps(e.record.get("code_version"), sort_keys=True) for e in results.values()}
    )
    parts.append(
        f"Generated by `vreact report {' '.join(map(str, roots))}` from {len(results)} "
        "experiment run(s); "
        f"preset(s): {', '.join(presets) or '-'}; code version(s): "
        f"{'; '.join(versions) or '-'}. Each table puts this re-implementation's numbers "
        "(MuJoCo world, see README.md and docs/calibration.md) above the paper's "
        "(AI2-THOR, REFERENCE.md). "
        "Cells say `not run` where no result exists yet.\n"
    )
    num = numbers_from(results)
    cl = claims(num)
    by = dict(zip(CLAIM_NAMES, cl, strict=True))
    for name in ("mobility", "noise", "unseen"):
        e = pick(results, name)
        if e is not None and by[name].holds is not None and (e.retrain or name != "unseen"):
            by[name].detail += f" [{'retrained' if e.retrain else 'shipped'} models]"
        r = results.get(f"{name} (retrained)")
        if r is not None and r is not e and by[name].holds is not None:
            by[name].detail += (
                f" (the retrained run is unfinished, {r.n_done} of {len(r.cells)} cells: "
                "judged on the shipped models)"
            )
    e = pick(results, "unseen")
    if e is not None and not e.retrain and by["unseen"].holds is not None:
        by["unseen"].detail += (
            " [shipped models, trained on all 20 categories: the 'unseen' ones were seen in "
            "training, so this does not test generalization; run `unseen --retrain`]"
        )
    parts.append("## Claims\n")
    parts.append(
        "Judged on the point estimates below (success %); differences inside the tables' "
        "95% intervals are within sampling noise. Where an experiment ran with both shipped "
        "and retrained models, the retrained run is used once all its cells are done.\n"
    )
    for c in cl:
        parts.append(f"- **{c.title}**: **{c.verdict}**. {c.detail}. Paper: {c.paper}.")
    parts.append("\n## Experiments\n")
    figs: list[Path] = []
    not_run = []
    for name in SECTION_ORDER:
        found = [e for k, e in results.items() if e.name == name]
        if not found:
            not_run.append(name)
            continue
        for e in sorted(found, key=lambda e: e.retrain):
            text, f = section(e, figures, md_dir)
            parts.append(text)
            figs += f
    if not_run:
        parts.append("### Not run\n")
        parts.append(
            "\n".join(f"- {n}: not run (`vreact experiment {n} --out DIR`)" for n in not_run) + "\n"
        )
    vids = videos_section(roots, md_dir)
    if vids:
        parts.append(vids)
    if strips:
        text = strips_section(results, figures, md_dir)
        if text:
            parts.append(text)
    if notes:
        parts.append("## Notes\n\n" + "\n".join(f"- {n}" for n in notes) + "\n")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(parts).rstrip() + "\n")
    print(f"wrote {out} ({len(results)} experiment run(s), {len(figs)} figure(s) in {figures})")
    return {
        "out": str(out),
        "figures": [str(p) for p in figs],
        "experiments": sorted(results),
        "not_run": not_run,
        "claims": [{"title": c.title, "verdict": c.verdict, "detail": c.detail} for c in cl],
    }


@dataclass(frozen=True)
class ReportConfig:
    """Markdown results of every experiment under DIR, beside the paper's numbers"""

    dir: list[str] = arg(
        help="experiment directories, or folders of them", positional=True, nargs="+"
    )
    out: str | None = arg(None, "Markdown file (default: DIR/results.md)")
    figures: str | None = arg(None, "PNG folder (default: next to --out)")
    strips: bool = arg(
        False, "replay a caught and a missed throw of the full model into frame strips"
    )
    preamble: str | None = arg(None, "Markdown file put after the title (e.g. methods)")


def main(cfg: dict | ReportConfig) -> dict:
    """``vreact report``: ``cfg`` a :class:`ReportConfig` or a dict of its fields: dir
    (required: a directory or a list of them), out (default: the first DIR/results.md),
    figures, strips, preamble."""
    cfg = settings(cfg)
    check_keys(cfg, field_names(ReportConfig), "report")
    root = cfg.get("dir")
    if not root:
        raise ValueError("report needs DIR (an experiment directory or a folder of them)")
    out = cfg.get("out") or _roots(root)[0] / "results.md"
    return render(root, out, cfg.get("figures"), bool(cfg.get("strips")), cfg.get("preamble"))


def parser_options() -> dict:
    """The ``report`` subcommand's description (its options are :class:`ReportConfig`'s)."""
    return {"description": __doc__.split("\n\n")[0]}
