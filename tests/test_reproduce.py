"""``vreact reproduce``: the pipeline's steps, its plan, resume and subsets."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from vreact import reproduce
from vreact.errors import UsageError
from vreact.experiments import EXPERIMENTS


def test_every_step_is_a_valid_vreact_command(tmp_path):
    from vreact import cli

    steps = reproduce.pipeline(tmp_path / "r", "cpu", ["--workers", "2"])
    names = [s.name for s in steps]
    assert len(names) == len(set(names))
    for name in EXPERIMENTS:
        assert f"exp-{name}" in names
    for s in steps:
        for need in s.needs:
            assert names.index(need) < names.index(s.name), (s.name, need)
        if s.argv:
            args = cli.build_parser().parse_args(list(s.argv))  # exits 2 on a bad flag
            assert args.command == s.argv[0]
        else:
            assert s.fn is not None
    # the retrained experiments retrain, the models are the pipeline's own
    exp = {s.name: s.argv for s in steps if s.name.startswith("exp-")}
    for name in reproduce.RETRAINED:
        assert "--retrain" in exp[f"exp-{name}"]
    assert "--retrain" not in exp["exp-main"]
    i = exp["exp-main"].index("--forecaster")
    assert exp["exp-main"][i + 1] == str(tmp_path / "r" / "models" / "forecaster")


def test_plan_prints_commands_and_times_without_running(tmp_path, capsys):
    out = tmp_path / "r"
    reproduce.main({"out": str(out), "plan": True, "only": ["exp-*"]})
    text = capsys.readouterr().out
    assert "exp-main" in text and "vreact experiment main" in text
    assert "data-train" not in text  # --only
    assert "left: ~" in text
    assert not out.exists()  # a plan writes nothing


def _fake_pipeline(log):
    def make(name, needs=()):
        def fn():
            log.append(name)

        return reproduce.Step(name, name, 1.0, "test", needs=needs, fn=fn)

    def pipeline(out, preset, parallel, models="train"):
        return [make("a"), make("b", ("a",)), make("c", ("b",))]

    return pipeline


def test_resume_skips_finished_steps_and_only_checks_inputs(tmp_path, monkeypatch, capsys):
    log: list[str] = []
    monkeypatch.setattr(reproduce, "pipeline", _fake_pipeline(log))
    out = tmp_path / "r"
    with pytest.raises(UsageError, match="needs a first"):
        reproduce.main({"out": str(out), "only": ["b"]})
    assert log == []
    reproduce.main({"out": str(out), "only": ["a"]})
    assert log == ["a"]
    reproduce.main({"out": str(out)})  # a is done: b and c run
    assert log == ["a", "b", "c"]
    reproduce.main({"out": str(out)})  # nothing left
    assert log == ["a", "b", "c"]
    lines = (out / reproduce.JOURNAL).read_text().splitlines()
    assert [json.loads(x)["step"] for x in lines] == ["a", "b", "c"]
    summary = json.loads((out / "reproduce.json").read_text())
    assert set(summary["steps"]) == {"a", "b", "c"}
    reproduce.main({"out": str(out), "plan": True})
    assert "done in" in capsys.readouterr().out


def test_a_failed_step_is_not_journaled(tmp_path, monkeypatch):
    calls = []

    def boom():
        calls.append(1)
        if len(calls) == 1:
            raise UsageError("disk full")

    def pipeline(out, preset, parallel, models="train"):
        return [reproduce.Step("x", "x", 1.0, "test", fn=boom)]

    monkeypatch.setattr(reproduce, "pipeline", pipeline)
    out = tmp_path / "r"
    with pytest.raises(UsageError, match="disk full"):
        reproduce.main({"out": str(out)})
    assert not (out / reproduce.JOURNAL).exists() or not (out / reproduce.JOURNAL).read_text()
    reproduce.main({"out": str(out)})  # reruns the step
    assert len(calls) == 2


def test_a_step_resumed_after_a_kill_counts_the_time_of_every_run(tmp_path, monkeypatch, capsys):
    seen = []

    def work():
        seen.append(json.loads((out / reproduce.CLOCK).read_text()))  # written as it starts
        time.sleep(0.35)
        seen.append(json.loads((out / reproduce.CLOCK).read_text()))  # rewritten while it runs

    def pipeline(out, preset, parallel, models="train"):
        return [
            reproduce.Step("x", "x", 1.0, "test", fn=work),
            reproduce.Step("y", "y", 1.0, "t", fn=lambda: None),
        ]

    monkeypatch.setattr(reproduce, "pipeline", pipeline)
    monkeypatch.setattr(reproduce, "CLOCK_S", 0.1)
    out = tmp_path / "r"
    out.mkdir()
    # a killed invocation left 100 s of step x on the clock
    (out / reproduce.CLOCK).write_text(json.dumps({"step": "x", "seconds": 100.0, "runs": 1}))
    reproduce.main({"out": str(out)})
    assert seen[0]["step"] == "x" and seen[0]["runs"] == 2 and 100.0 <= seen[0]["seconds"] < 100.2
    assert seen[1]["seconds"] >= 100.2  # the clock ran on while the step worked
    recs = {
        r["step"]: r for r in map(json.loads, (out / reproduce.JOURNAL).read_text().splitlines())
    }
    assert recs["x"]["runs"] == 2 and recs["x"]["seconds_last"] >= 0.3
    assert recs["x"]["seconds"] == pytest.approx(100.0 + recs["x"]["seconds_last"], abs=0.11)
    assert (
        recs["y"]["runs"] == 1 and recs["y"]["seconds"] < 1
    )  # another step's clock is not carried
    assert not (out / reproduce.CLOCK).exists()  # no step in flight
    reproduce.main({"out": str(out), "plan": True})
    assert "(2 runs)" in capsys.readouterr().out


def test_a_failed_step_keeps_its_time_on_the_clock(tmp_path, monkeypatch):
    def boom():
        raise UsageError("disk full")

    monkeypatch.setattr(
        reproduce, "pipeline", lambda *a, **k: [reproduce.Step("x", "x", 1.0, "t", fn=boom)]
    )
    out = tmp_path / "r"
    for _ in range(2):
        with pytest.raises(UsageError, match="disk full"):
            reproduce.main({"out": str(out)})
    clock = json.loads((out / reproduce.CLOCK).read_text())
    assert clock["step"] == "x" and clock["runs"] == 2
    (out / reproduce.CLOCK).write_text('{"step": "x", "seco')  # torn by a kill: starts over
    monkeypatch.setattr(
        reproduce, "pipeline", lambda *a, **k: [reproduce.Step("x", "x", 1.0, "t", fn=lambda: None)]
    )
    reproduce.main({"out": str(out)})
    rec = json.loads((out / reproduce.JOURNAL).read_text())
    assert rec["runs"] == 1 and rec["seconds"] < 1


def test_bad_input(tmp_path):
    with pytest.raises(UsageError, match="--out"):
        reproduce.main({})
    with pytest.raises(UsageError, match="--preset"):
        reproduce.main({"out": str(tmp_path / "r"), "preset": "gpu"})
    with pytest.raises(UsageError, match="matches no step"):
        reproduce.main({"out": str(tmp_path / "r"), "only": ["exp-nothing"], "plan": True})
    reproduce.main({"out": str(tmp_path / "r"), "only": ["data-val"], "plan": True})
    with pytest.raises(UsageError, match="different config"):
        (tmp_path / "r2").mkdir()
        (tmp_path / "r2" / "reproduce_config.json").write_text('{"preset": "paper"}')
        reproduce.main({"out": str(tmp_path / "r2"), "only": ["kf"]})


def test_shipped_models_leave_out_the_model_steps(tmp_path):
    from vreact import cli

    steps = reproduce.pipeline(tmp_path / "r", "cpu", [], "shipped")
    names = [s.name for s in steps]
    assert not set(reproduce.MODEL_STEPS) & set(names)
    assert [n for n in names if n.startswith("exp-")] == [f"exp-{e}" for e in EXPERIMENTS]
    for s in steps:
        assert not s.needs or s.name == "report", s.name
        if s.argv and s.argv[0] == "experiment":
            assert not {"--forecaster", "--cpp", "--sampler-run", "--model"} & set(s.argv)
            cli.build_parser().parse_args(list(s.argv))
    retrained = [s for s in steps if s.name in {f"exp-{n}" for n in reproduce.RETRAINED}]
    assert retrained and all("--retrain" in s.argv for s in retrained)
    # from a checkout: the published retrained models, named relative to where it runs
    pub = reproduce.published_models()
    assert pub is not None and (pub / "default" / "forecaster").is_dir()
    for s in retrained:
        i = s.argv.index("--published")
        assert Path(s.argv[i + 1]).resolve() == pub
    others = [s for s in steps if s.argv and s.argv[0] == "experiment" and s not in retrained]
    assert others and not any("--published" in s.argv for s in others)
    trained = reproduce.pipeline(tmp_path / "r2", "cpu", [], "train")
    assert not any("--published" in s.argv for s in trained if s.argv)
    with pytest.raises(UsageError, match="--models"):
        reproduce.pipeline(tmp_path / "r", "cpu", [], "borrowed")


def test_a_run_dir_keeps_its_model_source(tmp_path, monkeypatch):
    out = tmp_path / "r"
    monkeypatch.setattr(reproduce, "pipeline", lambda *a: [])
    reproduce.main({"out": str(out), "models": "shipped"})
    assert json.loads((out / "reproduce.json").read_text())["models"] == "shipped"
    with pytest.raises(Exception, match="models"):
        reproduce.main({"out": str(out)})  # the same dir, other models: refused


def test_the_plans_estimates_are_the_committed_regenerations_step_times():
    """--plan's minutes (MEASURED) are the page's regeneration journal's, not guesses."""
    journal = Path(__file__).resolve().parents[1] / "results" / "experiments" / "reproduce.jsonl"
    if not journal.is_file():
        pytest.skip("no committed regeneration journal")
    steps = [json.loads(x) for x in journal.read_text().splitlines() if x.strip()]
    got = {s["step"]: round(s["seconds"] / 60, 1) for s in steps if s["step"] != "report"}
    assert reproduce.MEASURED == got
