"""Test looks (vreact.eval.looks): a finished evaluation on the test split leaves a look
record in its run and in the look log, once per reading; other splits leave none."""

import json
from pathlib import Path

import pytest

from vreact.agents import default_config
from vreact.config import EnvConfig
from vreact.errors import UsageError
from vreact.eval import evaluate as ev
from vreact.eval import looks

REPO = Path(__file__).resolve().parents[2]


def run(out, split="test", episodes=2, seed=3):
    return ev.evaluate(
        "random",
        default_config("random", seed=seed),
        EnvConfig(split=split, image_size=16),
        episodes=episodes,
        seed=seed,
        out=out,
        progress=False,
    )


def lines(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()] if path.is_file() else []


def test_a_test_evaluation_is_logged_once_per_reading(tmp_path, monkeypatch):
    log = tmp_path / "log" / "test_looks.jsonl"
    monkeypatch.setenv(looks.LOG_ENV, str(log))
    s = run(tmp_path / "a")
    (rec,) = lines(log)
    assert lines(tmp_path / "a" / looks.LOOK_FILE) == [rec]
    assert rec["agent"] == "random" and rec["seed"] == 3 and rec["throws"] == 2
    assert rec["episodes"] == 2 and rec["success"] == s["success_rate"]
    assert rec["settings"]["seed"] == 3 and "split" not in rec["env"]
    assert rec["date"].endswith("Z") and len(rec["throws_sha"]) == 16
    assert not Path(rec["out"]).is_absolute()
    run(tmp_path / "a")  # the finished run again: nothing played, the same reading
    assert len(lines(log)) == 1
    run(tmp_path / "a", episodes=3)  # extended: a new reading
    assert [r["episodes"] for r in lines(log)] == [2, 3]
    assert lines(log)[1]["throws_sha"] != rec["throws_sha"]
    run(tmp_path / "b", episodes=2)  # another run of the same draw is another look
    assert len(lines(log)) == 3 and lines(log)[2]["throws_sha"] == rec["throws_sha"]


def test_a_look_names_its_models_without_a_machine_path(tmp_path):
    """An agent config that holds a shipped checkpoint's absolute path (as the experiments'
    cells pass the long head) is logged as ``checkpoints/NAME``, a run under the output's
    folder relative to it: the look log is committed."""
    from vreact.jobs.paths import absolute_paths, checkpoints_dir

    ship = checkpoints_dir().resolve() / "long_head_cpu"
    mine = (tmp_path / "cell" / "models" / "f").resolve()
    summary = {
        "config": {
            "agent": "ours-long",
            "agent_config": {"long_head": str(ship), "forecaster": str(mine)},
        },
        "episodes_done": 1,
    }
    rec = looks.look_record(summary, [], tmp_path / "cell")
    assert rec["settings"] == {"long_head": "checkpoints/long_head_cpu", "forecaster": "models/f"}
    assert absolute_paths(rec) == []


def test_val_runs_are_not_looks_and_an_empty_log_path_logs_nowhere(tmp_path, monkeypatch):
    log = tmp_path / "test_looks.jsonl"
    monkeypatch.setenv(looks.LOG_ENV, str(log))
    run(tmp_path / "v", split="val")
    assert not log.exists() and not (tmp_path / "v" / looks.LOOK_FILE).exists()
    monkeypatch.setenv(looks.LOG_ENV, "")
    assert looks.log_path() is None
    run(tmp_path / "t")
    assert len(lines(tmp_path / "t" / looks.LOOK_FILE)) == 1 and not log.exists()


def test_the_checkouts_log_is_results_test_looks_jsonl(monkeypatch):
    monkeypatch.delenv(looks.LOG_ENV, raising=False)
    assert looks.checkout_log() == REPO / "results" / "test_looks.jsonl"
    assert looks.log_path() == looks.checkout_log()


def test_a_damaged_log_line_is_named(tmp_path):
    p = tmp_path / "test_looks.jsonl"
    p.write_text('{"agent": "x"}\n{oops\n')
    with pytest.raises(UsageError, match=r"test_looks.jsonl line 2: not a look record"):
        looks.read_looks(p)
    assert looks.read_looks(tmp_path / "none.jsonl") == []


def test_a_balanced_draw_holds_each_category_equally_and_replays(tmp_path, monkeypatch):
    from collections import Counter

    from vreact.task.splits import CATEGORY_NAMES, UNSEEN_CATEGORIES

    throws = [ev.episode_throw(7, i, "test", None, "balanced") for i in range(1000)]
    assert Counter(t["category"] for t in throws) == {c: 50 for c in CATEGORY_NAMES}
    assert sum(t["category"] in UNSEEN_CATEGORIES for t in throws) == 250
    seeded = [ev.episode_throw(7, i, "test") for i in range(1000)]
    assert max(Counter(t["category"] for t in seeded).values()) > 60  # unbalanced
    assert throws[:3] == [ev.episode_throw(7, i, "test", None, "balanced") for i in range(3)]
    with pytest.raises(ValueError, match="--draw must be one of seeded, balanced"):
        ev.episode_throw(7, 0, "test", None, "other")
    # through evaluate: the draw is part of the run's config and of its look record
    monkeypatch.setenv(looks.LOG_ENV, str(tmp_path / "log.jsonl"))
    s = ev.evaluate(
        "random",
        default_config("random", seed=1),
        EnvConfig(split="test", image_size=16, categories=("apple", "mug")),
        episodes=4,
        seed=7,
        out=tmp_path / "b",
        progress=False,
        draw="balanced",
    )
    assert s["config"]["draw"] == "balanced"
    assert {c: v["count"] for c, v in s["per_category"].items() if v["count"]} == {
        "apple": 2,
        "mug": 2,
    }
    (rec,) = lines(tmp_path / "log.jsonl")
    assert rec["draw"] == "balanced"
    plain = ev.run_config("random", default_config("random"), EnvConfig(), 4, 1, 0)
    assert "draw" not in plain  # runs from before draws existed keep their config
