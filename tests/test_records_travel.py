"""Records that travel: a real (tiny) experiment holds no absolute path in any record, and
a copy of its directory elsewhere resumes (no work redone), reports and replays a strip."""

import json
import shutil
from pathlib import Path

import pytest

from vreact import experiments as E
from vreact.experiments import runner as ER
from vreact.jobs.paths import absolute_paths, load_path, portable, record_path

CELL = "ours-uniform_N10"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("made_here") / "exp"
    cfg = {"name": "difficulty", "out": str(out), "episodes": 2, "n_samples": 10}
    E.main({**cfg, "only": ["ours-uniform*"], "progress": False})
    return out, cfg


def test_no_record_holds_an_absolute_path(tiny):
    out, _ = tiny
    files = sorted(p for p in out.rglob("*") if p.suffix in (".json", ".jsonl"))
    assert {p.name for p in files} >= {"experiment.json", "cell.json", "config.json"}
    for p in files:
        for line in p.read_text().splitlines() if p.suffix == ".jsonl" else [p.read_text()]:
            assert absolute_paths(json.loads(line)) == [], p
    rec = json.loads((out / "experiment.json").read_text())
    assert rec["models"]["forecaster"] == "checkpoints/forecaster_cpu"
    assert len(rec["model_weights"]["forecaster"]) == 64
    ac = json.loads((out / CELL / "config.json").read_text())["agent_config"]
    assert ac["forecaster"] == "checkpoints/forecaster_cpu"


def test_a_copied_run_resumes_reports_and_replays(tiny, tmp_path, monkeypatch):
    from vreact.report.results import render
    from vreact.report.strips import replay_strip

    out, cfg = tiny
    copy = tmp_path / "elsewhere" / "exp"
    shutil.copytree(out, copy)

    def redo(_cfg):
        raise AssertionError("a finished cell of the copied run was run again")

    monkeypatch.setattr(ER, "run_evaluate", redo)
    got = E.main({**cfg, "out": str(copy), "only": ["ours-uniform*"], "progress": False})
    assert got["cells"] == {CELL: "done (skipped: finished before)"}
    res = render(copy, tmp_path / "page" / "results.md")
    assert res["experiments"] == ["difficulty"]
    page = (tmp_path / "page" / "results.md").read_text()
    row = next(r for r in page.splitlines() if r.startswith("| Ours, uniform AS %"))
    assert row.count("not run") < 3  # the copied cell's numbers are on the page
    first = json.loads((copy / CELL / "episodes.jsonl").read_text().splitlines()[0])
    strip = replay_strip(copy / CELL, bool(first["caught"]), tmp_path / "strip.png")
    assert strip is not None and (tmp_path / "strip.png").stat().st_size > 0


def test_paths_are_recorded_relative_and_found_again(tmp_path):
    from vreact.agents import CHECKPOINTS

    assert record_path(CHECKPOINTS / "sampler_cpu", tmp_path) == "checkpoints/sampler_cpu"
    run = tmp_path / "exp" / "models" / "default" / "forecaster"
    run.mkdir(parents=True)
    cell = tmp_path / "exp" / "cell"
    assert record_path(run, cell) == "../models/default/forecaster"
    assert load_path("../models/default/forecaster", cell).resolve() == run
    assert load_path("checkpoints/sampler_cpu", cell) == CHECKPOINTS / "sampler_cpu"
    rec = {"models": {"forecaster": str(run)}, "elsewhere": "/opt/data", "n": 3}
    assert portable(rec, tmp_path / "exp") == {
        "models": {"forecaster": "models/default/forecaster"},
        "elsewhere": "/opt/data",  # not ours to move: left as it is
        "n": 3,
    }


def test_evaluate_records_model_runs_relative_but_resumes_an_old_absolute_record(tmp_path):
    from vreact.agents import CHECKPOINTS, default_config
    from vreact.eval.evaluate import model_paths

    fc = CHECKPOINTS / "forecaster_cpu"
    ac = default_config("ours-uniform", forecaster=str(fc))
    recorded, loaded = model_paths(ac, tmp_path / "new")
    assert recorded.forecaster == "checkpoints/forecaster_cpu" and loaded.forecaster == str(fc)
    old = tmp_path / "old"
    old.mkdir()
    (old / "config.json").write_text(json.dumps({"agent_config": {"forecaster": str(fc)}}))
    recorded, _ = model_paths(ac, old)
    assert recorded.forecaster == str(fc)  # as that run recorded it: it resumes


def test_a_path_inside_a_note_is_made_relative_to_the_run(tmp_path):
    from vreact.jobs.paths import absolute_paths
    from vreact.report.pack import rebase

    run = (tmp_path / "exp").resolve()
    note = f"retrained under condition default into {run}/models/default"
    for file_dir in (run, run / "ours-full_N1000_retrained"):  # experiment.json, a cell's
        out = rebase({"notes": [note]}, run, file_dir)
        assert out == {"notes": ["retrained under condition default into models/default"]}
        assert not absolute_paths(out)


def test_no_committed_record_holds_a_machine_path():
    """Every JSON record the repository commits (the packed results, the look log, the
    val studies, the models' and checkpoints' JSON) names files relative to the checkout."""

    repo = Path(__file__).resolve().parents[1]
    found = []
    for top in ("results", "docs", "models", "checkpoints", "leaderboard"):
        for p in sorted((repo / top).rglob("*")):
            if p.suffix == ".json":
                found += [
                    f"{p.relative_to(repo)}: {a}" for a in absolute_paths(json.loads(p.read_text()))
                ]
            elif p.suffix == ".jsonl":
                for i, line in enumerate(p.read_text().splitlines()):
                    if line.strip():
                        found += [
                            f"{p.relative_to(repo)}:{i + 1}: {a}"
                            for a in absolute_paths(json.loads(line))
                        ]
    assert found == [], "\n".join(found[:20])
