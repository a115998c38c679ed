"""Difficulty counted per throw, and the bounds the page names honestly.

**Per-throw difficulty.** The paper counts a throw's collisions in the agent's own episode,
so the count depends on the agent (a catch ends the episode early). The packed rows also
carry ``throw_difficulty``, from the throw's drone-free flight (:mod:`vreact.task.
throwfacts`): the same for every agent, so the shares of throws come from it.

**Bounds.** The paper's "upper bound" is the MPC oracle with a perfect forecast, uniform
samples and H = 3, which a learned sampler can beat (it proposes actions for the whole
episode, the oracle looks 3 steps ahead). The *physical ceiling* is the share of test
throws the drone's acceleration limit can reach in time with the basket's geometry
(``throw_reachable``): no agent can exceed it. Ours is given as a ratio of each."""

from __future__ import annotations

from vreact.experiments.catalogue import METHOD_LABELS
from vreact.report.paired_claims import Evidence
from vreact.report.records import DIFFICULTIES, ExperimentResult, pick
from vreact.report.tables import _table


def difficulty_per_throw(e: ExperimentResult, ev: Evidence) -> str:
    """The difficulty table by the drone-free (per-throw) difficulty; '' without rows."""
    throws: dict[str, str] = {}
    per_method: dict[str, dict[str, list[bool]]] = {}
    for c in e.cells:
        rows = ev.rows(e, c) if c.summary else None
        if not rows or not all(r.get("throw_difficulty") for r in rows.values()):
            continue
        for r in rows.values():
            throws[r["throw_id"]] = r["throw_difficulty"]
            per_method.setdefault(c.axes.get("method"), {}).setdefault(
                r["throw_difficulty"], []
            ).append(bool(r["caught"]))
    if not throws:
        return ""
    n = len(throws)
    share = [f"{100 * sum(v == d for v in throws.values()) / n:.0f}" for d in DIFFICULTIES]
    rows = [["share of throws % (per throw)", *share]]
    for m, by in sorted(per_method.items()):
        rows.append(
            [
                METHOD_LABELS.get(m, m) + " %",
                *[
                    f"{100 * sum(by[d]) / len(by[d]):.1f}" if by.get(d) else "-"
                    for d in DIFFICULTIES
                ],
            ]
        )
    return (
        "\nBy the per-throw difficulty (collisions in the throw's drone-free flight, the same "
        f"for every agent; {n} throws):\n\n" + _table(["", *DIFFICULTIES], rows)
    )


def strongest_planner(results: dict[str, ExperimentResult]) -> float | None:
    """Test success % of ``oracle-long`` at its val-chosen defaults (experiment beyond)."""
    e = pick(results, "beyond")
    if e is None:
        return None
    c = next(
        (c for c in e.by(method="oracle-long") if c.axes.get("measure") is None and c.summary),
        None,
    )
    return c.rate if c is not None else None


def bounds_section(results: dict[str, ExperimentResult]) -> str:
    """The bounds of the main table: the H = 3 oracle per N, the physical ceiling, and
    ours-full as a ratio of each; '' when the main experiment did not run."""
    e = pick(results, "main")
    if e is None:
        return ""
    ev = Evidence(results)
    by = {(c.axes.get("method"), c.axes.get("n")): c for c in e.cells}
    reach: dict[str, bool] = {}
    for c in e.cells:
        rows = ev.rows(e, c) if c.summary else None
        for r in (rows or {}).values():
            if r.get("throw_reachable") is not None:
                reach[r["throw_id"]] = bool(r["throw_reachable"])
    ceiling = 100 * sum(reach.values()) / len(reach) if reach else None
    upper = strongest_planner(results)
    ns = sorted({n for (m, n) in by if m == "ours-full" and n is not None})
    rows, beats = [], []
    for n in ns:
        ours, oc = by[("ours-full", n)].rate, by.get(("oracle", n))
        orc_rate = oc.rate if oc is not None else None
        if ours is None:
            continue
        if orc_rate is not None and ours > orc_rate:
            beats.append(f"N = {n}")
        rows.append(
            [
                f"N = {n}",
                f"{ours:.1f}",
                f"{orc_rate:.1f}" if orc_rate is not None else "not run",
                f"{ours / orc_rate:.2f}" if orc_rate else "-",
                f"{ours / upper:.2f}" if upper else "-",
                f"{ours / ceiling:.2f}" if ceiling else "-",
            ]
        )
    if not rows:
        return ""
    text = ["## Bounds\n"]
    text.append(
        "The paper's upper bound is the MPC oracle: a perfect forecast, uniform samples, "
        "H = 3. It is a short-sighted planner, not a bound on every agent: a learned sampler "
        "proposes actions for the whole episode and can beat it. The physical ceiling is the "
        "share of test throws that the drone's acceleration limit can reach in time with the "
        "basket's geometry (`vreact.task.throwfacts`): no agent can exceed it. "
        + (
            f"Physical ceiling: **{ceiling:.1f}%** of {len(reach)} test throws."
            if ceiling is not None
            else "Physical ceiling: not run (needs packed per-episode records)."
        )
        + (
            f" The strongest perfect-forecast planner found on val (over N and H; "
            f"docs/models.md, Long-horizon planning) is `oracle-long`, which plans to the "
            f"catch: **{upper:.1f}%** of the test throws (experiment beyond), the page's "
            "upper bound.\n"
            if upper is not None
            else " The strongest perfect-forecast planner found on val (`oracle-long`): not "
            "run (experiment beyond).\n"
        )
    )
    header = ["", "Ours, full %", "oracle H = 3 %", "ours / oracle", "ours / oracle-long"]
    header.append("ours / ceiling")
    text.append(_table(header, rows))
    if beats:
        text.append(
            f"Ours, full beats the H = 3 oracle at {', '.join(beats)}. Why: the oracle scores "
            "N uniform sequences 3 steps (0.06 s) ahead, so far from the object every sequence "
            "looks alike; ours-full draws its sequences from the learned sampler, trained with "
            "actor-critic on whole episodes, which proposes moves towards where the catch "
            "will be. With few samples that matters most.\n"
        )
    return "\n".join(text)
