"""A reproduction carried to another machine: ``vreact reproduce --snapshot`` keeps exactly
what had finished (cells, steps, the step clock), ``--restore`` goes on from it without
replaying a finished cell, and the records packed at the end are the same bytes."""

from __future__ import annotations

import json
import os
import time

import pytest

from vreact import experiments as E
from vreact import reproduce
from vreact.errors import UsageError
from vreact.report import snapshot as S
from vreact.report.integrity import TamperedRecords
from vreact.report.pack import ROWS_FILE, pack

DONE, LATE = "oracle_N10_x3", "oracle_N100_x3"  # two cells of main, tiny
TINY = {"name": "main", "episodes": 2, "image_size": 16, "progress": False}


def _pipeline(calls: list[str]):
    def pipeline(out, preset, parallel, models="train"):
        def step(name: str, cells: list[str]):
            def run() -> None:
                calls.append(name)
                E.main({**TINY, "out": str(out / "experiments"), "only": cells})

            return reproduce.Step(name, name, 1.0, "test", fn=run)

        return [step("exp-a", [DONE]), step("exp-b", [DONE, LATE])]

    return pipeline


def test_files_named_as_reproduce_names_them():
    assert (S.CONFIG_FILE, S.CLOCK_FILE) == ("reproduce_config.json", reproduce.CLOCK)
    assert S.REPRODUCE_FILES[1] == reproduce.JOURNAL


def test_a_snapshot_restored_elsewhere_goes_on_where_it_was(tmp_path, monkeypatch):
    calls: list[str] = []
    monkeypatch.setattr(reproduce, "pipeline", _pipeline(calls))
    out = tmp_path / "machine1" / "repro"
    reproduce.main({"out": str(out), "only": ["exp-a"], "models": "shipped"})
    assert calls == ["exp-a"]
    # exp-b is in flight (100 s on its clock); one of its cells finishes as the snapshot
    # is written (its summary is newer than the snapshot's moment): it is left out
    (out / reproduce.CLOCK).write_text(json.dumps({"step": "exp-b", "seconds": 100.0, "runs": 1}))
    E.main({**TINY, "out": str(out / "experiments"), "only": [LATE]})
    later = time.time() + 3600
    os.utime(out / "experiments" / LATE / "summary.json", (later, later))

    snap = tmp_path / "snap"
    got = reproduce.main({"out": str(out), "snapshot": str(snap)})
    assert got == {}  # it runs nothing
    assert calls == ["exp-a"]
    packed = snap / "results" / "experiments"
    assert (packed / DONE / ROWS_FILE).is_file() and not (packed / LATE).exists()
    status = json.loads((packed / "experiment.json").read_text())["experiments"]["main"]["status"]
    assert status[DONE] == "done" and status[LATE] == "pending"  # as of the snapshot's moment
    (snap / "README.md").write_text("kept\n")  # a file beside the snapshot survives the next
    S.snapshot(out, snap)
    assert (snap / "README.md").read_text() == "kept\n" and (packed / DONE).is_dir()
    assert json.loads((snap / "reproduce" / reproduce.CLOCK).read_text())["seconds"] == 100.0
    journal = (packed / reproduce.JOURNAL).read_text()
    assert [json.loads(x)["step"] for x in journal.splitlines()] == ["exp-a"]
    assert not list(snap.rglob("episodes.jsonl"))  # compact rows travel, not raw journals
    assert (packed / DONE / "test_looks.jsonl").is_file()  # the cell's look travels with it

    # on another machine: the snapshot becomes a new OUT; exp-a is not rerun, exp-b plays
    # only the cell that was not kept, and its time counts the 100 s of the lost machine
    out2 = tmp_path / "machine2" / "repro"
    played: list[str] = []
    real_run_cell = E.runner.run_cell

    def run_cell(o, cell, opts):
        played.append(cell.name)
        return real_run_cell(o, cell, opts)

    monkeypatch.setattr(E.runner, "run_cell", run_cell)
    assert reproduce.main({"out": str(out2), "restore": str(snap)}) == {}  # runs nothing
    assert calls == ["exp-a"] and played == []
    reproduce.main({"out": str(out2), "models": "shipped"})  # then goes on
    assert calls == ["exp-a", "exp-b"] and played == [LATE]
    assert not (out2 / "experiments" / DONE / "episodes.jsonl").exists()  # not replayed
    recs = [json.loads(x) for x in (out2 / reproduce.JOURNAL).read_text().splitlines()]
    assert [r["step"] for r in recs] == ["exp-a", "exp-b"]
    assert recs[1]["runs"] == 2 and recs[1]["seconds"] >= 100.0

    # packing the restored run gives the cell's records unchanged, rows byte for byte
    a, b = (
        pack([out / "experiments"], tmp_path / "p1"),
        pack([out2 / "experiments"], tmp_path / "p2"),
    )
    for f in (ROWS_FILE, "summary.json", "config.json", "cell.json"):
        assert (tmp_path / "p1" / "experiments" / DONE / f).read_bytes() == (
            tmp_path / "p2" / "experiments" / DONE / f
        ).read_bytes(), f
    assert a["runs"][0]["cells_without_episode_rows"] == []
    assert b["runs"][0]["cells_without_episode_rows"] == []


def test_snapshot_and_restore_refuse_what_they_cannot_carry(tmp_path, monkeypatch):
    monkeypatch.setattr(reproduce, "pipeline", _pipeline([]))
    out = tmp_path / "repro"
    reproduce.main({"out": str(out), "only": ["exp-a"], "models": "shipped"})
    snap = tmp_path / "snap"
    for bad in (out, tmp_path, out / "experiments"):  # the run, above it, inside it
        with pytest.raises(UsageError, match="pick a folder of its own"):
            S.snapshot(out, bad)
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(UsageError, match="holds files but no snapshot"):
        S.snapshot(out, tmp_path / "notes")
    assert (tmp_path / "notes" / "a.txt").read_text() == "mine" and out.is_dir()
    trained = tmp_path / "trained"
    reproduce.main({"out": str(trained), "only": ["exp-a"]})  # --models train (default)
    with pytest.raises(UsageError, match="carries records, not the models"):
        S.snapshot(trained, tmp_path / "snap-t")
    S.snapshot(out, snap)
    with pytest.raises(UsageError, match="already holds files; restore into a new --out"):
        S.restore(snap, out)
    with pytest.raises(UsageError, match="not a snapshot of a reproduction"):
        S.restore(tmp_path / "nothing", tmp_path / "new")
    with pytest.raises(UsageError, match="not a vreact reproduce run"):
        S.snapshot(out / "experiments", tmp_path / "snap2")
    with pytest.raises(UsageError, match="one at a time"):
        reproduce.main({"out": str(out), "snapshot": "a", "restore": "b"})
    with pytest.raises(UsageError, match="--restore runs nothing"):
        reproduce.main({"out": str(tmp_path / "n"), "restore": str(snap), "plan": True})
    (snap / "results" / "index.json").rename(snap / "index.json.bak")
    with pytest.raises(UsageError, match="cannot be checked against their hashes"):
        S.restore(snap, tmp_path / "new")
    (snap / "index.json.bak").rename(snap / "results" / "index.json")
    summary = snap / "results" / "experiments" / DONE / "summary.json"
    rec = json.loads(summary.read_text())
    summary.write_text(json.dumps({**rec, "success_rate": 0.999}))
    with pytest.raises(TamperedRecords):
        S.restore(snap, tmp_path / "new")
    assert not (tmp_path / "new").exists()  # refused before anything was written
