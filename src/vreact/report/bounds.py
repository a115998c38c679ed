"""Difficulty counted per throw, and the bounds the page names honestly.

**Per-throw difficulty.** The paper counts a throw's collisions in the agent's own episode,
so the count depends on the agent (a catch ends the episode early). The packed rows also
carry ``throw_difficulty``, from the throw's drone-free flight (:mod:`vreact.task.
throwfacts`): the same for every agent, so the shares of throws come from it.

**Bounds.** The paper's "upper bound" is the MPC oracle with a perfect forecast, uniform
samples and H = 3, which a learned sampler can beat (it proposes actions for the whole
episode, the oracle looks 3 steps ahead); ``oracle-long`` is the best planner found, not a
bound. There is no physical ceiling column: the reach check behind ``throw_reachable``
(does the object enter a per-axis box of 0.5 x 25 m/s^2 x t^2 about the drone's start)
ignores furniture in the drone's path, the drone's path itself, perception and catches
between control steps, and passes every throw, so a ceiling from it would be 100 % by
construction and "ours / ceiling" would repeat "ours". The section says so, with the count
of reachable throws."""

from __future__ import annotations

from vreact.experiments.catalogue import METHOD_LABELS
from vreact.report.paired_claims import Evidence
from vreact.report.records import DIFFICULTIES, ExperimentResult, pick
from vreact.report.tables import _table


def _per_throw(e: ExperimentResult, ev: Evidence):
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
    return throws, per_method


def per_throw_rates(e: ExperimentResult, ev: Evidence) -> dict[str, dict[str, float]]:
    """{method: {difficulty: success %}} by the per-throw difficulty ({} without rows)."""
    _, per_method = _per_throw(e, ev)
    return {
        m: {d: 100 * sum(v) / len(v) for d, v in by.items() if v} for m, by in per_method.items()
    }


def difficulty_per_throw(e: ExperimentResult, ev: Evidence) -> str:
    """The difficulty table by the drone-free (per-throw) difficulty; '' without rows."""
    throws, per_method = _per_throw(e, ev)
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
        f"for every agent; {n} throws), this page's difficulty:\n\n"
        + _table(["", *DIFFICULTIES], rows)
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
            ]
        )
    if not rows:
        return ""
    text = ["## Bounds\n"]
    text.append(
        "The paper's upper bound is the MPC oracle: a perfect forecast, uniform samples, "
        "H = 3. It is a short-sighted planner, not a bound on every agent: a learned sampler "
        "proposes actions for the whole episode and can beat it. "
        + (
            f"**No physical ceiling is given**: {ceiling:.1f}% of the {len(reach)} test "
            "throws pass the kinematic reach check (`vreact.task.throwfacts`: the object "
            "enters a per-axis box of 0.5 x 25 m/s^2 x t^2 about the drone's start in time), "
            "which ignores furniture in the drone's path, the drone's own path, perception "
            "and catches between control steps, so as a ceiling it tells nothing"
            + (": every throw is kinematically reachable." if ceiling == 100 else ".")
            if ceiling is not None
            else "No physical ceiling is given (no packed per-episode records)."
        )
        + (
            f" The strongest perfect-forecast planner found on val (over N and H; "
            f"docs/models.md, Long-horizon planning) is `oracle-long`, which plans to the "
            f"catch: **{upper:.1f}%** of the test throws (experiment beyond): the best "
            "planner found, not a bound.\n"
            if upper is not None
            else " The strongest perfect-forecast planner found on val (`oracle-long`): not "
            "run (experiment beyond).\n"
        )
    )
    header = ["", "Ours, full %", "oracle H = 3 %", "ours / oracle", "ours / oracle-long"]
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
