"""The claims judged with paired statistics (:mod:`vreact.eval.paired`) on the per-episode
records: every method of an experiment ran the same throws, so two cells are compared on
the episodes they share (same ``throw_id`` and repeat), with McNemar's exact test and a
95 % paired bootstrap interval of the difference; trends against a per-episode quantity
(object mass, difficulty) get Spearman's rho with a bootstrap interval.

A comparison *holds* where its interval excludes no effect (lies wholly on the claimed
side), *fails* where it excludes the claimed direction, and is *inconclusive* otherwise; a
claim made of several comparisons combines them (:func:`vreact.eval.paired.combine`).
A trend over levels (mobility, noise) is judged on its two ends, and fails as well where
any adjacent pair significantly goes the other way. The small-N gain (full over uniform
AS) is judged on the difference of gains (:func:`vreact.eval.paired.gain_difference`):
the gain at the smallest N must be positive and larger than at every other N. Unseen
categories play other throws than the seen ones, so that claim compares the ratio of the
two success rates with a two-sample bootstrap interval (:func:`vreact.eval.paired.rate_ratio`)
against its threshold. Claims with no per-episode records (or not of this kind: forecast
errors, recorded as means) are left to the point estimates (:mod:`vreact.report.claims`)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from vreact.eval import paired
from vreact.report.claims import ORDER, UNSEEN_MIN_RATIO
from vreact.report.pack import ROWS_FILE, read_rows, throw_id
from vreact.report.records import DIFFICULTIES, CellResult, ExperimentResult, object_masses, pick

Outcomes = dict[tuple[str, int], dict]  # (throw id, repeat) -> episode row


def episode_rows(cell_dir: Path) -> Outcomes | None:
    """A cell's episodes by (throw id, repeat): from a pack's rows or a run's journal."""
    if (cell_dir / ROWS_FILE).is_file():
        rows = read_rows(cell_dir / ROWS_FILE)
    elif (cell_dir / "episodes.jsonl").is_file():
        rows = [
            {**r, "throw_id": throw_id(r["throw"])}
            for r in map(json.loads, (cell_dir / "episodes.jsonl").read_text().splitlines())
        ]
    else:
        return None
    return {(r["throw_id"], int(r["repeat"])): r for r in rows}


class Evidence:
    """Per-episode rows of the cells of the experiments the claims read (cached)."""

    def __init__(self, results: dict[str, ExperimentResult]) -> None:
        self.results = results
        self._rows: dict[Path, Outcomes | None] = {}

    def rows(self, e: ExperimentResult, c: CellResult) -> Outcomes | None:
        d = e.directory / c.name
        if d not in self._rows:
            self._rows[d] = episode_rows(d)
        return self._rows[d]

    def cells(self, name: str) -> tuple[ExperimentResult | None, list[CellResult]]:
        e = pick(self.results, name)
        return e, ([c for c in e.cells if c.summary] if e else [])


def compare(a: Outcomes, b: Outcomes, la: str, lb: str) -> tuple[str, str] | None:
    """(verdict that A beats B, the difference with its interval), on the shared throws."""
    keys = sorted(set(a) & set(b))
    if len(keys) < 2:
        return None
    d = paired.paired_difference([a[k]["caught"] for k in keys], [b[k]["caught"] for k in keys])
    text = (
        f"{la} - {lb} {100 * d.difference:+.1f} [{100 * d.low:+.1f}, {100 * d.high:+.1f}] "
        f"(n={d.n}, McNemar p={d.p_value:.2g})"
    )
    return paired.verdict(d.low, d.high), text


def trend(rows: Outcomes, x: Callable[[dict], float], label: str, direction: int):
    """Spearman's rho of caught against ``x(row)``, with its verdict for ``direction``."""
    xs = [x(r) for r in rows.values()]
    ys = [float(r["caught"]) for r in rows.values()]
    try:
        c = paired.correlation(xs, ys)
    except ValueError as e:
        return "inconclusive", f"{label}: {e}"
    text = f"{label} rho {c.rho:+.2f} [{c.low:+.2f}, {c.high:+.2f}] (n={c.n})"
    return paired.verdict(c.low, c.high, direction), text


def _judge(parts: list[tuple[str, str]]) -> tuple[str, str] | None:
    if not parts:
        return None
    return paired.combine([v for v, _ in parts]), "; ".join(t for _, t in parts)


def ordering(ev: Evidence) -> tuple[str, str] | None:
    e, cells = ev.cells("main")
    by = {(c.axes.get("method"), c.axes.get("n")): c for c in cells}
    parts = []
    pairs = [*zip(ORDER, ORDER[1:], strict=False), ("ours-full", "modelfree")]
    for a, b in pairs:
        for (ma, n), ca in sorted(by.items(), key=lambda kv: str(kv[0])):
            if ma != a:
                continue
            cb = by.get((b, n)) or (by.get((b, None)) if b == "modelfree" else None)
            ra, rb = (ev.rows(e, ca), ev.rows(e, cb)) if cb else (None, None)
            if ra and rb:
                got = compare(ra, rb, f"{a}", f"{b}")
                if got:
                    parts.append((got[0], f"N={n}: {got[1]}"))
    return _judge(parts)


def small_n_gain(ev: Evidence, a: str = "ours-full", b: str = "ours-uniform"):
    """A's gain over B is positive at the smallest N and larger there than at every other N
    (each on the throws and repeats all four cells share)."""
    e, cells = ev.cells("main")
    by = {(c.axes.get("method"), c.axes.get("n")): c for c in cells}
    rows = {k: ev.rows(e, c) for k, c in by.items() if k[0] in (a, b) and k[1] is not None}
    ns = sorted({n for m, n in rows if rows.get((a, n)) and rows.get((b, n))})
    if len(ns) < 2:
        return None
    lo_n, parts = ns[0], []
    got = compare(rows[(a, lo_n)], rows[(b, lo_n)], a, b)
    if got:
        parts.append((got[0], f"N={lo_n}: {got[1]}"))
    for n in ns[1:]:
        four = [rows[(a, lo_n)], rows[(b, lo_n)], rows[(a, n)], rows[(b, n)]]
        keys = sorted(set.intersection(*(set(r) for r in four)))
        if len(keys) < 2:
            continue
        d = paired.gain_difference(*([r[k]["caught"] for k in keys] for r in four))
        parts.append(
            (
                paired.verdict(d.low, d.high),
                f"gain N={lo_n} - gain N={n} {100 * d.difference:+.1f} "
                f"[{100 * d.low:+.1f}, {100 * d.high:+.1f}] (n={d.n})",
            )
        )
    return _judge(parts)


def per_method(cells: list[CellResult], key: str):
    """(method, {the cell's ``key`` axis: cell}) for each method of ``cells``, in order."""
    for method in sorted({c.axes.get("method") for c in cells}):
        yield method, {c.axes.get(key): c for c in cells if c.axes.get("method") == method}


def unseen(ev: Evidence):
    """Per method: unseen success / seen success >= UNSEEN_MIN_RATIO (different throws)."""
    e, cells = ev.cells("unseen")
    parts = []
    for method, by in per_method(cells, "categories"):
        if "seen" not in by or "unseen" not in by:
            continue
        rs, ru = ev.rows(e, by["seen"]), ev.rows(e, by["unseen"])
        if not rs or not ru:
            continue
        try:
            r = paired.rate_ratio(
                [x["caught"] for x in ru.values()], [x["caught"] for x in rs.values()]
            )
        except ValueError as err:
            parts.append(("inconclusive", f"{method}: {err}"))
            continue
        v = paired.verdict(r.low - UNSEEN_MIN_RATIO, r.high - UNSEEN_MIN_RATIO)
        parts.append(
            (
                v,
                f"{method} unseen / seen {r.ratio:.2f} [{r.low:.2f}, {r.high:.2f}] "
                f"(n={r.n_a} / {r.n_b}, two-sample bootstrap)",
            )
        )
    return _judge(parts)


def levels(ev: Evidence, name: str, key: str, order: list, fmt=str) -> tuple[str, str] | None:
    """Success falls along ``order``: judged on the ends, failing on any adjacent rise."""
    e, cells = ev.cells(name)
    parts = []
    for method, by in per_method(cells, key):
        xs = [x for x in order if x in by and ev.rows(e, by[x])]
        if len(xs) < 2:
            continue
        ends = compare(ev.rows(e, by[xs[0]]), ev.rows(e, by[xs[-1]]), fmt(xs[0]), fmt(xs[-1]))
        if ends is None:
            continue
        v = ends[0]
        for hi, lo in zip(xs, xs[1:], strict=False):
            step = compare(ev.rows(e, by[hi]), ev.rows(e, by[lo]), fmt(hi), fmt(lo))
            if step and step[0] == "fails":
                v = "fails"
        parts.append((v, f"{method} {ends[1]}"))
    return _judge(parts)


def chain(ev: Evidence, name: str, key: str, keys: tuple, labels: tuple):
    e, cells = ev.cells(name)
    parts = []
    for method, by in per_method(cells, key):
        for (ka, la), (kb, lb) in zip(
            zip(keys, labels, strict=True), list(zip(keys, labels, strict=True))[1:], strict=False
        ):
            if ka in by and kb in by and ev.rows(e, by[ka]) and ev.rows(e, by[kb]):
                got = compare(ev.rows(e, by[ka]), ev.rows(e, by[kb]), la, lb)
                if got:
                    parts.append((got[0], f"{method} {got[1]}"))
    return _judge(parts)


def horizon(ev: Evidence):
    e, cells = ev.cells("horizon")
    parts = []
    for method, by in per_method(cells, "horizon"):
        if 3 not in by or not ev.rows(e, by[3]):
            continue
        for h in sorted(k for k in by if k and k > 3):
            got = ev.rows(e, by[h]) and compare(
                ev.rows(e, by[3]), ev.rows(e, by[h]), "H=3", f"H={h}"
            )
            if got:
                parts.append((got[0], f"{method} {got[1]}"))
    return _judge(parts)


def per_episode_trend(ev: Evidence, name: str, x, label: str, direction: int):
    e, cells = ev.cells(name)
    parts = []
    for c in cells:
        rows = ev.rows(e, c)
        if rows and len(rows) >= 3:
            parts.append(trend(rows, x, f"{c.axes.get('method')} {label}", direction))
    return _judge(parts)


UNPAIRED = ("unseen",)  # claims judged on different throws: two-sample, not paired, intervals


def paired_verdicts(results: dict[str, ExperimentResult]) -> dict[str, tuple[str, str]]:
    """{claim name (:data:`vreact.report.claims.CLAIM_NAMES`): (verdict, intervals)} for
    the claims that per-episode records can judge."""
    ev = Evidence(results)
    masses = object_masses()
    rank = {d: i for i, d in enumerate(DIFFICULTIES)}
    judges = {
        "ordering": lambda: ordering(ev),
        "sampler": lambda: small_n_gain(ev),
        "unseen": lambda: unseen(ev),
        "mobility": lambda: levels(
            ev, "mobility", "mobility", [1.0, 0.8, 0.6, 0.4, 0.2], lambda x: f"{x:.0%}"
        ),
        "noise": lambda: levels(
            ev, "noise", "noise", [0.0, 0.01, 0.05, 0.1, 0.15], lambda x: f"noise {x:g}"
        ),
        "horizon": lambda: horizon(ev),
        "camera": lambda: chain(
            ev, "camera", "camera", ("oracle", "agent", "fixed"), ("GT", "estimated", "fixed")
        ),
        "heavier": lambda: per_episode_trend(
            ev, "category", lambda r: masses.get(r["category"], 0.0), "mass", 1
        ),
        "difficulty": lambda: per_episode_trend(
            ev, "difficulty", lambda r: rank[r["difficulty"]], "difficulty rank", -1
        ),
    }
    out = {}
    for name, judge in judges.items():
        got = judge()
        if got is not None:
            out[name] = got
    return out
