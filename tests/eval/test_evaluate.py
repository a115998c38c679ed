"""``vreact.eval.evaluate``: deterministic episodes, parallel = serial, resume, refusal to
mix configs, and input checks before any work."""

import json
import shutil
import sys

import numpy as np
import pytest

import vreact
from vreact.agents import default_config
from vreact.agents.registry import shared_config
from vreact.config import EnvConfig
from vreact.eval import evaluate as ev
from vreact.jobs.rundir import LOCK_FILE
from vreact.task.throws import sample_throw

EPISODES, REPEATS = 3, 2


def run(out, agent="random", seed=0, workers=1, n_samples=4, image_size=16, **kw):
    return ev.evaluate(
        agent,
        shared_config(agent, n_samples=n_samples, horizon=2, seed=seed),
        EnvConfig(split="val", image_size=image_size),
        episodes=kw.pop("episodes", EPISODES),
        repeats=kw.pop("repeats", REPEATS),
        seed=seed,
        workers=workers,
        out=out,
        progress=False,
        **kw,
    )


def lines(out):
    return (out / ev.EPISODES_FILE).read_text().splitlines()


def no_version(summary):
    return {k: v for k, v in summary.items() if not k.startswith("code_version")}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One complete run (random agent, 3 episodes x 2 repeats): (dir, summary)."""
    out = tmp_path_factory.mktemp("eval") / "ref"
    return out, run(out)


@pytest.fixture
def copy_of(reference, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    return out


@pytest.fixture
def count_episodes(monkeypatch):
    """Counts the episodes actually played in-process (one at a time or in a lockstep
    batch: both make each finished episode's record with ``episode_record``)."""
    calls = []
    from vreact.eval import records

    original = records.episode_record

    def counting(task, *args):
        calls.append((task.repeat, task.episode))
        return original(task, *args)

    monkeypatch.setattr(records, "episode_record", counting)
    return calls


def test_run_writes_config_records_and_summary(reference):
    out, s = reference
    cfg = json.loads((out / ev.CONFIG_FILE).read_text())
    assert cfg["agent"] == "random" and cfg["split"] == "val" and cfg["seed"] == 0
    assert cfg["episodes"] == EPISODES and cfg["repeats"] == REPEATS
    # the random agent's own options only (it has no planner: no N, no H)
    assert cfg["agent_config"] == {"seed": 0, "device": "cpu"}
    assert cfg["env_config"]["image_size"] == 16
    assert cfg["code_version"]["vreact"] == vreact.__version__
    recs = [json.loads(line) for line in lines(out)]
    assert sorted((r["repeat"], r["episode"]) for r in recs) == [
        (r, i) for r in range(REPEATS) for i in range(EPISODES)
    ]
    for r in recs:
        assert r["termination_reason"] in {"caught", "floor", "rest", "timeout"}
        assert r["difficulty"] in {"easy", "medium", "difficult"}
        assert r["min_distance"] > 0 and 0 < r["steps"] <= 50
        assert r["caught"] == (r["termination_reason"] == "caught")
    saved = json.loads((out / ev.SUMMARY_FILE).read_text())
    assert saved == s
    assert s["complete"] and s["episodes_done"] == EPISODES * REPEATS
    assert s["config"] == {k: v for k, v in cfg.items() if k != "code_version"}
    assert sum(s["termination_share"].values()) == pytest.approx(1.0)
    assert sum(v["count"] for v in s["per_category"].values()) == EPISODES * REPEATS
    assert s["mean_min_distance"] == pytest.approx(np.mean([r["min_distance"] for r in recs]))


def test_throws_follow_the_seed_and_repeat_across_repeats(reference):
    recs = {(r["repeat"], r["episode"]): r for r in map(json.loads, lines(reference[0]))}
    for i in range(EPISODES):
        expected = sample_throw(np.random.default_rng([0, i]), "val", None).to_dict()
        expected["launcher_xy"] = list(expected["launcher_xy"])
        assert recs[0, i]["throw"] == recs[1, i]["throw"] == expected
        assert recs[0, i]["category"] == expected["category"]
        # but each repeat seeds the env and the (random) agent differently
        assert recs[0, i]["env_seed"] != recs[1, i]["env_seed"]
        for r in range(REPEATS):  # the documented derivation
            seeds = np.random.SeedSequence([0, r, i]).generate_state(2).tolist()
            assert [recs[r, i]["env_seed"], recs[r, i]["agent_seed"]] == seeds
    assert any(recs[0, i]["min_distance"] != recs[1, i]["min_distance"] for i in range(EPISODES))


def test_same_seed_same_records_other_seed_other_throws(reference, tmp_path):
    s = run(tmp_path / "again")
    assert sorted(lines(tmp_path / "again")) == sorted(lines(reference[0]))
    assert no_version(s) == no_version(reference[1])
    run(tmp_path / "seed1", seed=1, repeats=1)
    throws = {json.dumps(json.loads(x)["throw"]) for x in lines(tmp_path / "seed1")}
    ref_throws = {json.dumps(json.loads(x)["throw"]) for x in lines(reference[0])}
    assert not throws & ref_throws


def test_two_workers_give_the_same_records(reference, tmp_path):
    s = run(tmp_path / "w2", workers=2)
    assert sorted(lines(tmp_path / "w2")) == sorted(lines(reference[0]))
    assert no_version(s) == no_version(reference[1])


def test_resume_runs_only_the_missing_episodes(reference, copy_of, count_episodes):
    original = lines(copy_of)
    kept = [x for k, x in enumerate(original) if k not in (1, 3)]
    (copy_of / ev.EPISODES_FILE).write_text("".join(x + "\n" for x in kept))
    (copy_of / ev.SUMMARY_FILE).unlink()
    s = run(copy_of)
    missing = sorted(
        (json.loads(original[k])["repeat"], json.loads(original[k])["episode"]) for k in (1, 3)
    )
    assert sorted(count_episodes) == missing
    now = lines(copy_of)
    assert now[: len(kept)] == kept  # the old lines are untouched, new ones appended
    assert sorted(now) == sorted(original)
    assert s == reference[1]


def test_resume_drops_a_truncated_last_line(reference, copy_of, count_episodes):
    path = copy_of / ev.EPISODES_FILE
    original = lines(copy_of)
    text = path.read_text()
    path.write_text(text[: len(text) - len(original[-1]) // 2 - 1])  # killed mid-write
    with pytest.warns(UserWarning, match="cut short"):
        s = run(copy_of)
    last = json.loads(original[-1])
    assert count_episodes == [(last["repeat"], last["episode"])]
    now = lines(copy_of)
    assert all(json.loads(x) for x in now)  # every line whole again
    assert sorted(now) == sorted(original)
    assert path.read_text().endswith("\n")
    assert s == reference[1]


def test_resume_repairs_a_missing_final_newline(reference, copy_of, count_episodes):
    path = copy_of / ev.EPISODES_FILE
    path.write_text(path.read_text().rstrip("\n"))
    s = run(copy_of)
    assert count_episodes == []
    assert path.read_text().endswith("}\n") and sorted(lines(copy_of)) == sorted(
        lines(reference[0])
    )
    assert s == reference[1]


def test_damage_before_the_last_line_is_an_error(copy_of, count_episodes):
    path = copy_of / ev.EPISODES_FILE
    rows = lines(copy_of)
    rows[1] = rows[1][:20]
    path.write_text("".join(x + "\n" for x in rows))
    with pytest.raises(ValueError, match="line 2 .*damaged"):
        run(copy_of)
    assert count_episodes == []


@pytest.mark.parametrize("batch_size", [1, 2])
def test_an_interrupted_run_keeps_its_finished_episodes(
    reference, tmp_path, monkeypatch, batch_size
):
    """One at a time, the finished episodes are kept (a crash on the third); in lockstep
    chunks (B = 2: two chunks of 3 episodes), the finished chunk is (a crash on the
    second)."""
    from vreact.eval.batch import BatchRunner

    cls = ev.EpisodeRunner if batch_size == 1 else BatchRunner
    original = cls.run
    played = []

    def crash_on_third(self, task):
        if len(played) == (2 if batch_size == 1 else 1):
            raise KeyboardInterrupt
        played.append(task)
        return original(self, task)

    monkeypatch.setattr(cls, "run", crash_on_third)
    out = tmp_path / "crash"
    with pytest.raises(KeyboardInterrupt):
        run(out, batch_size=batch_size)
    kept = 2 if batch_size == 1 else sum(len(chunk) for chunk in played)
    assert len(lines(out)) == kept and not (out / ev.SUMMARY_FILE).exists()
    monkeypatch.setattr(cls, "run", original)
    assert run(out, batch_size=batch_size) == reference[1]
    assert sorted(lines(out)) == sorted(lines(reference[0]))


def test_a_different_config_is_refused_and_nothing_written(copy_of):
    before = {p.name: p.read_bytes() for p in copy_of.iterdir()}
    with pytest.raises(ValueError) as e:
        run(copy_of, seed=3, image_size=32)
    msg = str(e.value)
    assert "agent_config.seed" in msg and "env_config.image_size" in msg
    assert "--out" in msg and "delete" in msg
    assert "agent_config.horizon" not in msg
    with pytest.raises(
        ValueError, match=f"holds a run of {EPISODES} episodes.*--episodes {EPISODES}"
    ):
        run(copy_of, episodes=EPISODES - 1)  # fewer: the records beyond would stay
    with pytest.raises(ValueError, match="env_config.image_size"):
        run(copy_of, episodes=EPISODES + 1, image_size=32)  # more, but not only more
    assert {p.name: p.read_bytes() for p in copy_of.iterdir()} == before


def test_more_episodes_or_repeats_extend_a_run_as_a_larger_run_would(
    copy_of, tmp_path, count_episodes
):
    s = run(copy_of, episodes=EPISODES + 1, repeats=REPEATS + 1)
    new = {(r, e) for r in range(REPEATS + 1) for e in range(EPISODES + 1)}
    new -= {(r, e) for r in range(REPEATS) for e in range(EPISODES)}
    assert sorted(count_episodes) == sorted(new)  # only the added episodes were played
    fresh = run(tmp_path / "big", episodes=EPISODES + 1, repeats=REPEATS + 1)
    assert sorted(lines(copy_of)) == sorted(lines(tmp_path / "big"))
    assert no_version(s) == no_version(fresh) and s["complete"]
    cfg = json.loads((copy_of / ev.CONFIG_FILE).read_text())
    assert (cfg["episodes"], cfg["repeats"]) == (EPISODES + 1, REPEATS + 1)
    assert run(copy_of, episodes=EPISODES + 1, repeats=REPEATS + 1) == s  # resumes as any run


def test_records_without_a_config_are_refused(tmp_path):
    out = tmp_path / "orphan"
    out.mkdir()
    (out / ev.EPISODES_FILE).write_text("")
    with pytest.raises(ValueError, match="no config.json"):
        run(out)
    assert sorted(p.name for p in out.iterdir()) == [ev.EPISODES_FILE]


def test_a_complete_run_plays_nothing_again(reference, copy_of, count_episodes):
    assert run(copy_of) == reference[1]
    assert count_episodes == []


def base_cfg(out, **kw):
    return {
        "agent": "still",
        "split": "val",
        "episodes": 1,
        "image_size": 16,
        "out": str(out),
        "progress": False,
        **kw,
    }


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"agent": "nope"}, "unknown agent 'nope'"),
        ({"n_samples": 0}, "n_samples"),
        ({"horizon": 0}, "horizon"),
        ({"episodes": 0}, r"--episodes must be an integer in \[1, 5000\]"),
        ({"repeats": 0}, r"--repeats must be an integer in \[1, "),
        ({"workers": 0}, r"--workers must be an integer in \[1, "),
        ({"seed": -1}, "seed"),
        ({"backend": "mpi"}, "unknown backend"),
        ({"n_sample": 3}, "unknown evaluate options"),
        ({"camera_mode": "side"}, "camera_mode"),
    ],
)
def test_bad_input_fails_before_any_work(tmp_path, count_episodes, bad, match):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=match):
        ev.main(base_cfg(out, **bad))
    assert not out.exists()
    assert count_episodes == []


def test_ray_backend_without_ray_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` fail
    out = tmp_path / "never"
    with pytest.raises(ImportError, match="pip install ray") as e:
        ev.main(base_cfg(out, backend="ray", workers=2))
    assert isinstance(e.value, ValueError)  # so the CLI reports it as an error, exit 2
    assert not out.exists()


def test_agent_episode_stats_are_merged_into_the_record():
    from vreact.agents.simple import StillAgent

    class StatsAgent(StillAgent):
        def episode_stats(self):
            return {"forecast_error": np.float32(0.5), "caught": 3, "undefined": float("nan")}

    env_config = EnvConfig(split="val", image_size=16)
    runner = ev.EpisodeRunner("still", default_config("still"), env_config, agent=StatsAgent())
    try:
        (task,) = ev.make_tasks(0, 1, 1, env_config)
        rec = runner.run(task)
    finally:
        runner.close()
    assert rec["forecast_error"] == 0.5 and type(rec["forecast_error"]) is float
    assert rec["agent_caught"] == 3 and isinstance(rec["caught"], bool)  # no clobbering
    assert rec["undefined"] is None  # strict JSON: NaN -> null
    assert json.loads(json.dumps(rec, allow_nan=False)) == rec


def test_resuming_with_other_code_warns_and_records_both_versions(copy_of, count_episodes):
    cfg_path = copy_of / ev.CONFIG_FILE
    cfg = json.loads(cfg_path.read_text())
    cfg["code_version"]["git_commit"] = "0" * 40
    if cfg["code_version"].get("source"):  # a git checkout: other code is another source tree
        cfg["code_version"]["source"] = "1" * 40
    cfg_path.write_text(json.dumps(cfg))
    rows = lines(copy_of)
    (copy_of / ev.EPISODES_FILE).write_text("".join(x + "\n" for x in rows[:-1]))
    with pytest.warns(UserWarning, match="mix code versions"):
        s = run(copy_of)
    assert len(count_episodes) == 1
    assert s["code_version"]["git_commit"] == "0" * 40
    assert s["code_version_resumed"] == ev.code_version()


def test_a_directory_in_use_is_refused(copy_of):
    fcntl = pytest.importorskip("fcntl")
    with open(copy_of / LOCK_FILE, "a+b") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ValueError, match="another `vreact evaluate`"):
            run(copy_of)
