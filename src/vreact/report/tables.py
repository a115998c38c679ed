"""The report's Markdown tables: this re-implementation's numbers (success %, mean ± std
over repeats or mean with its 95% interval) with the paper's under them."""

from __future__ import annotations

from vreact.experiments.catalogue import METHOD_LABELS
from vreact.report.paper import PAPER
from vreact.report.records import DIFFICULTIES, CellResult, ExperimentResult, object_masses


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


def one(cells: list[CellResult]) -> CellResult | None:
    return cells[0] if cells else None


def methods_of(e: ExperimentResult) -> list[str]:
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
    for m in methods_of(e):
        cells = e.by(method=m)
        paper = PAPER["main"].get(m, {})
        if m == "modelfree":
            c = one(cells)
            rows.append([METHOD_LABELS.get(m, m), *["-"] * len(ns), fmt_cell(c)])
            rows.append(["  paper", *["-"] * len(ns), _paper(paper.get(None))])
            continue
        vals = [one(e.by(method=m, n=n)) for n in ns]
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
    for m in methods_of(e):
        rows.append(
            [
                METHOD_LABELS.get(m, m),
                *[fmt_cell(one(e.by(method=m, **{axis: v}))) for v in values],
            ]
        )
        pm = (paper or {}).get(m)
        if paper is not None:
            rows.append(["  paper", *[_paper(pm.get(v)) if pm else "-" for v in values]])
    return _table(header, rows) + _caption(e)


def table_category(e: ExperimentResult) -> str:
    masses = object_masses()
    methods = methods_of(e)
    header = ["category", "mass kg", *[METHOD_LABELS.get(m, m) + " %" for m in methods]]
    per = {m: (one(e.by(method=m)) or CellResult("", "", {}, "not run")).summary for m in methods}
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
    methods = methods_of(e)
    rows = []
    first = next((c.summary for c in e.cells if c.summary), None)
    if first:
        pd = first["per_difficulty"]
        total = sum(v["count"] for v in pd.values()) or 1
        who = METHOD_LABELS.get(first["config"]["agent"], first["config"]["agent"])
        rows.append(
            [
                f"share of episodes % ({who}'s per-episode count)",
                *[f"{100 * pd[d]['count'] / total:.0f}" for d in DIFFICULTIES],
            ]
        )
    rows.append(["  paper", *[_paper(PAPER["difficulty"]["proportion"][d]) for d in DIFFICULTIES]])
    for m in methods:
        s = (one(e.by(method=m)) or CellResult("", "", {}, "not run")).summary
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


CONTROL_DT_S = 0.02  # s per control step (50 Hz): the unit step of the paper reading below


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
    units = "\nUnits: ours in m, m/s and m/s^2 (drone-start frame, the window's latest frame)."
    ours = next((c.errors for c in e.cells if c.axes["method"] == "ours" and c.errors), {})
    pm = PAPER["forecast-error"].get("ours", {})
    vel, acc = ours.get("l2_velocity"), ours.get("l2_acceleration")
    if vel is not None and acc is not None and pm.get("velocity") and pm.get("acceleration"):
        dt = CONTROL_DT_S
        units += (
            " The paper gives no units. Its velocity and acceleration errors are of the size "
            f"of ours per {dt} s control step: {vel:.2f} m/s x {dt} s = {vel * dt:.3f} m per "
            f"step (paper {pm['velocity']}), {acc:.1f} m/s^2 x {dt}^2 s^2 = "
            f"{acc * dt * dt:.4f} m per step^2 (paper {pm['acceleration']}), which suggests "
            "per-step (per-frame) units there: a reading, not a statement of the paper."
        )
    units += "\n"
    return _table(header, rows) + (f"\nRecordings: {data}.\n" if data else "") + units
