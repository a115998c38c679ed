"""`vreact benchmark`: an agent from outside on (a few throws of) the standard suite, its
entry paired with the reference agent of the committed page, and the leaderboard rendered
from entries with the shipped agents first and the oracles marked privileged."""

import json
import shutil
from pathlib import Path

import pytest

from vreact.agents.interface import entry_points
from vreact.cli import main as cli
from vreact.report.leaderboard import REFERENCE

REPO = Path(__file__).resolve().parents[2]


def test_the_example_agent_is_benchmarked_and_its_entry_renders(tmp_path, capsys):
    if "servo" not in entry_points() or not (REPO / "results" / "index.json").is_file():
        pytest.skip("needs examples/vreact_servo installed and results/ committed")
    args = ["benchmark", "--agent", "servo", "--out", str(tmp_path / "bm"), "--no-progress"]
    args += ["--episodes", "4", "--repeats", "1", "--results", str(REPO / "results")]
    assert cli(args) == 0
    e = json.loads((tmp_path / "bm" / "entry.json").read_text())
    assert e["agent"] == "servo" and e["suite"] == {
        "split": "test",
        "seed": 0,
        "episodes": 4,
        "repeats": 1,
    }
    assert e["vs_reference"]["reference"].endswith("/" + REFERENCE)  # the run that holds it
    assert e["vs_reference"]["throws"] == 4
    assert sum(v["count"] for v in e["per_throw_difficulty"].values()) == 4
    # a user's benchmark run is not a look of this project's agents: its run only
    (look,) = [json.loads(x) for x in (tmp_path / "bm" / "run" / "test_looks.jsonl").open()]
    assert look["kind"] == "benchmark"
    board = tmp_path / "board"
    board.mkdir()
    shutil.copy(tmp_path / "bm" / "entry.json", board / "servo.json")
    out = tmp_path / "leaderboard.md"
    argv = ["benchmark", "--leaderboard", str(board), "--out", str(out)]
    assert cli([*argv, "--results", str(REPO / "results")]) == 0
    md = out.read_text()
    from vreact.report.leaderboard import find_cell
    from vreact.report.pack import read_rows

    rows = read_rows(find_cell(REPO / "results", REFERENCE) / "episodes.csv.gz")
    rate = 100 * sum(bool(r["caught"]) for r in rows) / len(rows)  # the page's cell, its rows
    first = md.index(f"| ours-long (N = 16, H = 48) | 500 x 1 (shipped) | {rate:.1f} |")
    assert first < md.index("| `servo` | 4 x 1 |")
    assert "| oracle (N = 1000, H = 3) (privileged: true object state) |" in md
    (board / "bad.json").write_text("{oops")
    assert cli([*argv, "--results", str(REPO / "results")]) == 2
    assert "bad.json: not a leaderboard entry" in capsys.readouterr().err


def test_the_committed_leaderboard_is_rendered_from_the_committed_entries(tmp_path):
    if not (REPO / "leaderboard").is_dir() or not (REPO / "results" / "index.json").is_file():
        pytest.skip("no committed leaderboard entries or results")
    out = tmp_path / "leaderboard.md"
    argv = ["benchmark", "--leaderboard", str(REPO / "leaderboard"), "--out", str(out)]
    assert cli([*argv, "--results", str(REPO / "results")]) == 0
    assert out.read_text() == (REPO / "docs" / "leaderboard.md").read_text()
