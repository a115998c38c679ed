"""The time each step of ``vreact reproduce`` took: packed with the records, shown on the page.

``vreact reproduce --out OUT`` journals its finished steps in ``OUT/reproduce.jsonl`` and
writes the experiments to ``OUT/experiments``. ``vreact report pack`` copies that journal
(the file next to an experiment directory, when there is one) into the run's pack as
:data:`STEPS_FILE`, keeping each step's name and times, and the results page renders one
table of them (:func:`table`): the record behind every step time the docs quote.

A step record has ``step`` and ``seconds`` (its time over every invocation it took) and,
from the vreact that counts killed invocations too, ``seconds_last`` (the last
invocation's) and ``runs`` (how many). An older record has only ``seconds``, which is then
the time of the invocation that finished the step; the table marks it.
"""

from __future__ import annotations

import json
from pathlib import Path

from vreact.errors import UsageError

STEPS_FILE = "reproduce.jsonl"  # the name vreact.reproduce.JOURNAL gives it (a higher layer)
FIELDS = ("step", "seconds", "seconds_last", "runs")  # what a packed step record keeps


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and v >= 0


def read_steps(path: str | Path) -> list[dict]:
    """The step records of a reproduce journal, in order; an error names a line that is not
    one (a journal cut short by a kill ends in a whole line: reproduce writes it at once)."""
    path = Path(path)
    steps = []
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except ValueError as e:
            raise UsageError(
                f"{path}, line {i}: not JSON ({e}); remove the line or rerun the step"
            ) from None
        if not (
            isinstance(rec, dict)
            and isinstance(rec.get("step"), str)
            and _number(rec.get("seconds"))
            and all(_number(rec[k]) for k in ("seconds_last", "runs") if k in rec)
        ):
            raise UsageError(
                f"{path}, line {i}: not a step record (a step name and its seconds): "
                f"{line[:80]}; remove the line or rerun the step"
            )
        steps.append({k: rec[k] for k in FIELDS if k in rec})
    return steps


def pack_steps(run: Path, dest: Path) -> str | None:
    """Copy the step journal next to experiment directory ``run`` into ``dest``; its file
    name there, or None where ``run`` was not made by ``vreact reproduce``."""
    src = Path(run).parent / STEPS_FILE
    if not src.is_file():
        return None
    (dest / STEPS_FILE).write_text("".join(json.dumps(s) + "\n" for s in read_steps(src)))
    return STEPS_FILE


def table(packed: Path, index: dict) -> str | None:
    """The Markdown section of the packed runs' step times (None: no run has them)."""
    lines, old = [], False
    for entry in index.get("runs", []):
        name = entry.get("steps")
        if not name:
            continue
        steps = read_steps(packed / entry["run"] / name)
        for s in steps:
            runs = s.get("runs")
            old = old or runs is None
            lines.append(
                f"| `{entry['run']}` | `{s['step']}` | {s['seconds'] / 60:.1f} | "
                f"{runs if runs is not None else '-'} |"
            )
        if len(steps) > 1:  # the run's time here, every step summed
            total = sum(s["seconds"] for s in steps)
            lines.append(
                f"| `{entry['run']}` | **all {len(steps)} steps** | **{total / 60:.1f}** | |"
            )
    if not lines:
        return None
    out = [
        "## Step times\n",
        "The time each step of `vreact reproduce` took for the packed runs "
        f"(`{STEPS_FILE}` of each run in the pack, as `vreact reproduce` journaled it).\n",
        "| run | step | minutes | invocations |",
        "|---|---|---:|---:|",
        *lines,
    ]
    if old:
        out.append(
            "\nInvocations `-`: recorded by a vreact that timed only the invocation that "
            "finished the step, so a step resumed after a kill took longer than its minutes."
        )
    return "\n".join(out) + "\n"
