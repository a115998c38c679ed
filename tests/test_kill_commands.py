"""kill -9 of the long-running commands that record episodes (``vreact evaluate``,
``vreact experiment``; ``generate`` and the trainers have their own), at random points
several times: the resumed run ends with the records of an uninterrupted one."""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from killhelp import run_to_end, run_with_kills  # noqa: E402


def _records(path: Path) -> list[dict]:
    rows = [json.loads(x) for x in path.read_text().splitlines()]
    return sorted(rows, key=lambda r: (r["repeat"], r["episode"]))


def _same_summary(a: Path, b: Path) -> None:
    sa, sb = (json.loads(p.read_text()) for p in (a, b))
    for key in ("success_rate", "episodes_done", "per_repeat", "per_difficulty", "complete"):
        assert sa[key] == sb[key], key


def test_evaluate_killed_and_resumed_gives_the_uninterrupted_records(tmp_path):
    common = ["evaluate", "--agent", "random", "--episodes", "24", "--image-size", "16"]
    common += ["--repeats", "2", "--no-progress"]
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    run_to_end(common + ["--out", str(ref)])
    n = run_with_kills(common + ["--out", str(killed)], killed, "episodes.jsonl", 2, seed=4)
    assert n >= 1
    assert _records(ref / "episodes.jsonl") == _records(killed / "episodes.jsonl")
    assert len(_records(ref / "episodes.jsonl")) == 48
    _same_summary(ref / "summary.json", killed / "summary.json")


def test_experiment_killed_and_resumed_gives_the_uninterrupted_cell(tmp_path):
    common = ["experiment", "difficulty", "--only", "ours-uniform_N20", "--episodes", "8"]
    # one episode per journal commit, for the kills to land between (at the default batch
    # size the 8 episodes commit in 2 chunks; the evaluate test above kills lockstep chunks)
    common += ["--n-samples", "20", "--no-progress", "--batch-size", "1"]
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    run_to_end(common + ["--out", str(ref)])
    cell = "ours-uniform_N20"
    n = run_with_kills(common + ["--out", str(killed)], killed / cell, "episodes.jsonl", 2, seed=5)
    assert n >= 1
    assert _records(ref / cell / "episodes.jsonl") == _records(killed / cell / "episodes.jsonl")
    _same_summary(ref / cell / "summary.json", killed / cell / "summary.json")
