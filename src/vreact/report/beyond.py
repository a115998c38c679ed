"""The report's "Beyond the paper" section (issue 18): the agents that plan to the catch
(``oracle-long``, ``ours-long``) beside the paper's H = 3 agents on the same test throws.

One table of success with its 95 % interval and each method as a ratio of the strongest
perfect-forecast planner (``oracle-long``, chosen on val: docs/models.md) and of the paper's
H = 3 oracle; the paired differences that matter (McNemar and a paired bootstrap interval on
the shared throws, :mod:`vreact.report.paired_claims`); success by per-throw and per-episode
difficulty and per category; and each agent's decision time where the experiment measured
it (its ``decision-time`` cells)."""

from __future__ import annotations

from vreact.experiments.catalogue import METHOD_LABELS
from vreact.report.bounds import difficulty_per_throw
from vreact.report.paired_claims import Evidence, compare
from vreact.report.records import ExperimentResult
from vreact.report.tables import _caption, _table, fmt_cell, methods_of, one

# (A, B): the paired differences the section states, where both ran
PAIRS = (
    ("ours-long", "ours-full"),
    ("ours-long", "oracle"),
    ("oracle-long", "oracle"),
    ("oracle-long", "ours-long"),
)


def _label(m: str) -> str:
    return METHOD_LABELS.get(m, m)


def _ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.2f}" if a is not None and b else "-"


def table_beyond(e: ExperimentResult) -> str:
    """Success per method at its defaults (H, N), as a ratio of oracle-long and of the
    paper's H = 3 oracle."""
    runs = [c for c in e.cells if c.axes.get("measure") is None]
    cells = {m: one([c for c in runs if c.axes.get("method") == m]) for m in methods_of(e)}
    timed = {c.axes["method"]: c.timing for c in e.cells if c.timing}
    upper, h3 = cells.get("oracle-long"), cells.get("oracle")
    up_rate = upper.rate if upper is not None else None
    h3_rate = h3.rate if h3 is not None else None
    rows = []
    for m, c in cells.items():
        axes = c.axes if c is not None else {}
        rows.append(
            [
                _label(m),
                str(axes.get("horizon", "-")),
                str(axes.get("n", "-")),
                fmt_cell(c),
                _ratio(c.rate if c else None, up_rate),
                _ratio(c.rate if c else None, h3_rate),
                _ms(timed.get(m)),
            ]
        )
    header = ["method", "H", "N", "success %", "/ oracle-long", "/ oracle H = 3"]
    header.append("decision ms (p90)")
    text = _table(header, rows) + _caption(e)
    if timed:
        t = next(iter(timed.values()))
        text += (
            f"\nDecision time: median (90th percentile) of one `act` over every decision of "
            f"{t.get('episodes')} {t.get('split')} episodes, one thread, on the machine that ran "
            "the experiment at its load then (`vreact.eval.timing`); a measurement, not a "
            "record: `report --check` does not replay it.\n"
        )
    return text


def _ms(t: dict | None) -> str:
    return f"{t['ms']:.1f} ({t['p90_ms']:.1f})" if t else "not run"


def paired_lines(e: ExperimentResult, ev: Evidence) -> str:
    """The paired differences of :data:`PAIRS`, each with its verdict ('' when none ran)."""
    rows = {}
    for c in e.cells:
        if c.summary and c.axes.get("method") not in rows:
            r = ev.rows(e, c)
            if r:
                rows[c.axes["method"]] = r
    lines = []
    for a, b in PAIRS:
        if a in rows and b in rows:
            got = compare(rows[a], rows[b], _label(a), _label(b))
            if got is not None:
                verdict, text = got
                lines.append(f"- {_label(a)} beats {_label(b)}: **{verdict}**; {text}")
    if not lines:
        return ""
    return (
        "\nPaired on the shared test throws (difference in points, 95 % paired bootstrap "
        "interval, McNemar's exact test):\n\n" + "\n".join(lines) + "\n"
    )


def beyond_section_text(e: ExperimentResult) -> list[str]:
    """The section's Markdown blocks."""
    from vreact.report.tables import table_category, table_difficulty

    ev = Evidence({})
    blocks = [table_beyond(e)]
    if paired := paired_lines(e, ev):
        blocks.append(paired)
    if per_throw := difficulty_per_throw(e, ev):
        blocks.append(per_throw)
    blocks.append(
        "\nBy the paper's per-episode difficulty (collisions in each agent's own "
        "episode):\n\n" + table_difficulty(e)
    )
    blocks.append("\nPer category:\n\n" + table_category(e))
    return blocks
