"""The claims judged with paired statistics (:mod:`vreact.eval.paired`) on the per-episode
records: every method of an experiment ran the same throws, so two cells are compared on
the episodes they share (same ``throw_id`` and repeat). **Throws are the clusters**: the
repeats of a throw are not independent samples, so every interval resamples throws with
all their repeats, and the test is the sign test on the per-throw differences of success
rates (McNemar's exact test when a throw has one repeat;
:func:`vreact.eval.paired.clustered_difference`).

**Difficulty** is the per-throw difficulty (collisions in the throw's drone-free flight,
the same for every agent; the paper's per-episode count ends early when the agent
catches): easy > medium > difficult is judged on the two adjacent pairs of groups of
throws, each a two-sample difference of per-throw success rates. **Mass** varies by
category, so "heavier is easier" is Spearman's rho over the categories (each category's
success rate against its mass) with a bootstrap over categories, and the text names the
light / mid / heavy bands so a relation that is not monotone shows.

A comparison *holds* where its interval excludes no effect (lies wholly on the claimed
side), *fails* where it excludes the claimed direction, and is *inconclusive* otherwise; a
claim made of several comparisons combines them (:func:`vreact.eval.paired.combine`).
A trend over levels (mobility, noise) is judged on its two ends, and fails as well where
any adjacent pair significantly goes the other way. The small-N gain (full over uniform
AS) is judged on the difference of gains (:func:`vreact.eval.paired.gain_difference`):
the gain at the smallest N must be positive and larger than at every other N. Unseen
categories play other throws than the seen ones, so that claim compares the ratio of the
two success rates with a two-sample bootstrap interval (:func:`vreact.eval.paired.rate_ratio`)
against its threshold. Claims with no per-episode records are left to the point estimates
(:mod:`vreact.report.claims`); the forecast-error claim is paired window by window there
where both forecasters' per-window errors are recorded (:mod:`vreact.eval.forecast_pairs`:
the interval resamples episodes)."""

from __future__ import annotations

import json
from pathlib import Path

from vreact.errors import UsageError
from vreact.eval import paired
from vreact.report.claims import FILTER, FILTER_BASE, ORDER, UNSEEN_MIN_RATIO
from vreact.report.pack import ROWS_FILE, read_rows, throw_id
from vreact.report.records import DIFFICULTIES, CellResult, ExperimentResult, object_masses, pick

Outcomes = dict[tuple[str, int], dict]  # (throw id, repeat) -> episode row


def episode_rows(cell_dir: Path) -> Outcomes | None:
    """A cell's episodes by (throw id, repeat): from a pack's rows or a run's journal."""
    if (cell_dir / ROWS_FILE).is_file():
        rows = read_rows(cell_dir / ROWS_FILE)
    elif (cell_dir / "episodes.jsonl").is_file():
        rows = []
        journal = cell_dir / "episodes.jsonl"
        for n, line in enumerate(journal.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                r = json.loads(line)
                rows.append({**r, "throw_id": throw_id(r["throw"])})
            except (ValueError, KeyError, TypeError) as e:
                raise UsageError(
                    f"{journal} line {n}: not an episode record ({e}); resume the run to repair it"
                ) from None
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


def clusters(*cells: Outcomes) -> list[list[list[bool]]]:
    """Per cell, the outcomes of each throw all ``cells`` share, over the repeats they all
    ran (throws in one order for every cell)."""
    keys = set.intersection(*(set(c) for c in cells))
    throws: dict[str, list[int]] = {}
    for t, rep in sorted(keys):
        throws.setdefault(t, []).append(rep)
    return [
        [[bool(c[(t, r)]["caught"]) for r in reps] for t, reps in throws.items()] for c in cells
    ]


def compare(a: Outcomes, b: Outcomes, la: str, lb: str) -> tuple[str, str] | None:
    """(verdict that A beats B, the difference with its interval), on the shared throws,
    each throw a cluster of its repeats."""
    ga, gb = clusters(a, b)
    if len(ga) < 2:
        return None
    d = paired.clustered_difference(ga, gb)
    reps = sum(len(x) for x in ga)
    n = f"n={d.n} throws" + (f" x {reps / d.n:g} repeats" if reps != d.n else "")
    test = "sign test" if reps != d.n else "McNemar"
    text = (
        f"{la} - {lb} {100 * d.difference:+.1f} [{100 * d.low:+.1f}, {100 * d.high:+.1f}] "
        f"({n}, {test} p={d.p_value:.2g})"
    )
    return paired.verdict(d.low, d.high), text


def _judge(parts: list[tuple[str, str]]) -> tuple[str, str] | None:
    if not parts:
        return None
    return paired.combine([v for v, _ in parts]), "; ".join(t for _, t in parts)


def ordering(ev: Evidence) -> tuple[str, str] | None:
    return main_pairs(ev, [*zip(ORDER, ORDER[1:], strict=False), ("ours-full", "modelfree")])


def main_pairs(ev: Evidence, pairs: list[tuple[str, str]]) -> tuple[str, str] | None:
    """A beats B for every (A, B) of ``pairs``, at every N of main both ran (model-free:
    its one cell), each on the throws they share."""
    e, cells = ev.cells("main")
    by = {(c.axes.get("method"), c.axes.get("n")): c for c in cells}
    parts = []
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
        four = clusters(rows[(a, lo_n)], rows[(b, lo_n)], rows[(a, n)], rows[(b, n)])
        if len(four[0]) < 2:
            continue
        d = paired.clustered_gain_difference(*four)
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
            r = paired.rate_ratio(throw_rates(ru), throw_rates(rs))  # throws: the clusters
        except ValueError as err:
            parts.append(("inconclusive", f"{method}: {err}"))
            continue
        v = paired.verdict(r.low - UNSEEN_MIN_RATIO, r.high - UNSEEN_MIN_RATIO)
        parts.append(
            (
                v,
                f"{method} unseen / seen {r.ratio:.2f} [{r.low:.2f}, {r.high:.2f}] "
                f"(n={r.n_a} / {r.n_b} throws, two-sample bootstrap over throws)",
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


def throw_rates(rows: Outcomes, keep=None) -> list[float]:
    """Each throw's success rate over its repeats (of the rows ``keep`` passes)."""
    by: dict[str, list[bool]] = {}
    for (t, _), r in sorted(rows.items()):
        if keep is None or keep(r):
            by.setdefault(t, []).append(bool(r["caught"]))
    return [sum(v) / len(v) for v in by.values()]


def difficulty(ev: Evidence, name: str = "difficulty") -> tuple[str, str] | None:
    """Easy > medium > difficult by the per-throw difficulty: per method, each adjacent pair
    of difficulty groups (different throws) compared by a two-sample difference of per-throw
    success rates; holds where both pairs hold, fails where either fails."""
    e, cells = ev.cells(name)
    parts = []
    for c in cells:
        rows = ev.rows(e, c)
        if not rows or not all(r.get("throw_difficulty") for r in rows.values()):
            continue
        groups = {
            d: throw_rates(rows, lambda r, d=d: r["throw_difficulty"] == d) for d in DIFFICULTIES
        }
        verdicts, texts = [], []
        for hi, lo in zip(DIFFICULTIES, DIFFICULTIES[1:], strict=False):
            try:
                d = paired.two_sample_difference(groups[hi], groups[lo])
            except ValueError as err:
                verdicts.append("inconclusive")
                texts.append(f"{hi} - {lo}: {err}")
                continue
            verdicts.append(paired.verdict(d.low, d.high))
            texts.append(
                f"{hi} - {lo} {100 * d.difference:+.1f} [{100 * d.low:+.1f}, {100 * d.high:+.1f}]"
            )
        rates = " / ".join(f"{100 * sum(g) / len(g):.1f}" if g else "-" for g in groups.values())
        sizes = " / ".join(str(len(g)) for g in groups.values())
        parts.append(
            (
                paired.combine(verdicts),
                f"{c.axes.get('method')} per throw {rates} % (n={sizes} throws): "
                + ", ".join(texts),
            )
        )
    return _judge(parts)


MASS_BANDS = ((0.0, 0.4, "light < 0.4 kg"), (0.4, 0.8, "mid"), (0.8, 99.0, "heavy >= 0.8 kg"))


def heavier(ev: Evidence, masses: dict[str, float], name: str = "category"):
    """Success rises with mass, where mass varies: Spearman's rho of the categories' success
    rates against their masses, with a bootstrap over categories; the mass bands' rates
    beside it (a relation that is not monotone shows there)."""
    e, cells = ev.cells(name)
    parts = []
    for c in cells:
        rows = ev.rows(e, c)
        if not rows:
            continue
        by: dict[str, list[bool]] = {}
        for r in rows.values():
            by.setdefault(r["category"], []).append(bool(r["caught"]))
        cats = sorted(k for k in by if k in masses)
        if len(cats) < 3:
            continue
        xs = [masses[k] for k in cats]
        ys = [sum(by[k]) / len(by[k]) for k in cats]
        label = f"{c.axes.get('method')} over {len(cats)} categories"
        try:
            cor = paired.correlation(xs, ys)
        except ValueError as err:
            parts.append(("inconclusive", f"{label}: {err}"))
            continue
        bands, band_rates = [], []
        for lo, hi, what in MASS_BANDS:
            got = [b for k in cats if lo <= masses[k] < hi for b in by[k]]
            if got:
                band_rates.append(sum(got) / len(got))
                bands.append(f"{what} {100 * band_rates[-1]:.0f} %")
        if band_rates != sorted(band_rates):
            bands.append("not monotone in mass")
        parts.append(
            (
                paired.verdict(cor.low, cor.high, 1),
                f"{label} rho {cor.rho:+.2f} [{cor.low:+.2f}, {cor.high:+.2f}] "
                f"({', '.join(bands)})",
            )
        )
    return _judge(parts)


# how a claim's intervals are made where it is not a paired comparison of the same throws
KINDS = {
    "unseen": "two-sample",
    "difficulty": "two-sample, per throw",
    "heavier": "over categories",
}


def paired_verdicts(results: dict[str, ExperimentResult]) -> dict[str, tuple[str, str]]:
    """{claim name (:data:`vreact.report.claims.CLAIM_NAMES`): (verdict, intervals)} for
    the claims that per-episode records can judge."""
    ev = Evidence(results)
    masses = object_masses()
    judges = {
        "ordering": lambda: ordering(ev),
        "sampler": lambda: small_n_gain(ev),
        "filter": lambda: main_pairs(ev, [(FILTER, FILTER_BASE)]),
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
        "heavier": lambda: heavier(ev, masses),
        "difficulty": lambda: difficulty(ev),
    }
    out = {}
    for name, judge in judges.items():
        got = judge()
        if got is not None:
            out[name] = got
    return out
