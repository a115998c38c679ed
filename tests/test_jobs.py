"""``vreact.jobs``: the job engine (pools, a killed worker), the run directory (refusal,
lock, journal) and the shared helpers."""

import json
import os
import shutil

import pytest
import torch

from vreact.errors import UsageError
from vreact.jobs import Job, JobError, Pool, RunDir, code_version, one_torch_thread, run_tasks
from vreact.jobs.engine import RESUME


def test_one_torch_thread_runs_on_one_thread_and_restores_the_setting():
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with one_torch_thread():
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
        with pytest.raises(RuntimeError), one_torch_thread():
            raise RuntimeError("inside")
        assert torch.get_num_threads() == 2  # restored after an error too
    finally:
        torch.set_num_threads(before)


# ---------------------------------------------------------------------------- engine
class Doubler:
    """A worker: doubles its task; task -1 kills its own process (as ``kill -9`` would)."""

    def __init__(self, spec):
        self.spec = spec

    def run(self, task):
        if task == -1:
            os._exit(9)
        return task * self.spec


def test_every_backend_size_gives_the_tasks_results_in_task_order_by_map():
    job = Job("double", Doubler, 2)
    for workers in (1, 2):
        with Pool(job, workers) as pool:
            assert pool.map(range(5)) == [0, 2, 4, 6, 8]
            assert sorted(pool.imap([3, 4])) == [6, 8]  # the pool is reused


def test_a_killed_worker_is_a_one_line_error_that_says_to_resume():
    job = Job("double", Doubler, 2)
    with pytest.raises(JobError, match="worker process of `double` died.*work is kept: rerun"):
        list(run_tasks(job, [1, -1, 2, 3], workers=2))
    assert issubclass(JobError, UsageError)  # the CLI prints it on one line, exit 2


def test_the_cli_reports_a_killed_worker_without_a_traceback(tmp_path, monkeypatch, capsys):
    from vreact.cli import main as cli_main
    from vreact.eval import evaluate as ev

    def broken(*a, **k):
        raise JobError(f"a evaluate worker process died after 0 of 2 tasks; {RESUME}")

    monkeypatch.setattr(ev, "run_tasks", broken)
    argv = ["evaluate", "--agent", "still", "--episodes", "2", "--image-size", "16"]
    assert cli_main([*argv, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rerun the same command to resume" in err


# ---------------------------------------------------------------------------- run dir
def test_a_run_dir_refuses_another_config_naming_the_keys_but_not_paths_or_speed(tmp_path):
    cfg = {"seed": 0, "env": {"size": 16, "noise": 0.0}, "out": str(tmp_path / "a")}
    run = RunDir(tmp_path / "a", cfg, job="vreact test", what="a test run")
    assert run.check() is None
    with run.open():
        run.append({"k": 1})
    saved = json.loads((tmp_path / "a" / "config.json").read_text())
    assert saved["code_version"] == code_version()
    # moved, run with other workers: the same run
    shutil.move(tmp_path / "a", tmp_path / "b")
    moved = {**cfg, "out": str(tmp_path / "b"), "workers": 4}
    assert RunDir(tmp_path / "b", moved, job="t", what="a run").check()["seed"] == 0
    other = {**moved, "env": {"size": 32, "noise": 0.1}}
    with pytest.raises(UsageError) as e:
        RunDir(tmp_path / "b", other, job="t", what="a run").check()
    assert "env.size: 16 there, 32 now" in str(e.value) and "env.noise" in str(e.value)
    assert "seed" not in str(e.value).split("(")[0] and "delete" in str(e.value)


def test_a_run_dir_lets_a_resume_raise_a_growable_count_but_not_lower_it(tmp_path):
    cfg = {"seed": 0, "episodes": 10, "repeats": 2}

    def rundir(**changes):
        return RunDir(tmp_path, {**cfg, **changes}, job="t", what="a run", growable=("episodes",))

    with rundir().open():
        pass
    same = rundir()
    same.check()
    assert not same.grown
    more = rundir(episodes=12)
    assert more.check()["episodes"] == 10 and more.grown  # the saved config, to extend
    with more.open():
        pass
    assert json.loads((tmp_path / "config.json").read_text())["episodes"] == 12
    cfg = {**cfg, "episodes": 12}
    with pytest.raises(UsageError, match="holds a run of 12 episodes; --episodes 8.*--episodes 12"):
        rundir(episodes=8).check()
    with pytest.raises(UsageError, match="repeats: 2 there, 3 now"):
        rundir(repeats=3).check()  # not growable: any change is another run
    with pytest.raises(UsageError, match="seed: 0 there, 1 now"):
        rundir(episodes=14, seed=1).check()  # more, but not only more
    with pytest.raises(UsageError, match="episodes: 12 there, 'x' now"):
        rundir(episodes="x").check()  # not a count: the config diff names it


def test_a_run_dir_is_locked_and_its_journal_repairs_a_cut_last_line(tmp_path):
    run = RunDir(tmp_path, {"x": 1}, job="vreact test", what="a test run")
    run.check()
    with run.open():
        for k in range(3):
            run.append({"k": k})
        with pytest.raises(ValueError, match="another `vreact test` is writing"):
            with RunDir(tmp_path, {"x": 1}, job="vreact test", what="a test run").open():
                pass
    path = tmp_path / "episodes.jsonl"
    path.write_bytes(path.read_bytes()[:-4])  # killed in mid-write
    with pytest.warns(UserWarning, match="cut short"):
        recs = run.load_journal(lambda r: r["k"])
    assert [r["k"] for r in recs] == [0, 1] and path.read_text().endswith("}\n")


def test_the_code_version_follows_the_package_source_not_the_commit():
    from vreact.jobs.version import code_version, version_key

    v = code_version()
    other_commit = {**v, "git_commit": "0" * 40}  # a later commit of docs or tests only
    assert version_key(other_commit) == version_key(v) or v.get("source") is None
    assert version_key({**v, "source": "1" * 40}) != version_key(v)
    old = {"vreact": v["vreact"], "git_commit": "abc", "git_dirty": False}  # before `source`
    assert version_key(old) == (v["vreact"], "abc")


def test_config_diff_names_a_mapping_on_one_side_once():
    from vreact.jobs.version import MISSING, config_diff

    mix = {"p_oracle": 0.2, "noise": {"camera": 0.1}}
    a = {"policy": "mixed", "mix": mix, "seed": 0, "code_version": "x"}
    b = {"policy": "oracle", "mix": None, "seed": 0, "code_version": "y"}
    # one entry for the mapping the other side lacks, not one per key inside it
    assert config_diff(a, b) == {"mix": (mix, None), "policy": ("mixed", "oracle")}
    assert config_diff(a, {"policy": "mixed", "seed": 0}) == {"mix": (mix, MISSING)}
    # nested mappings on both sides still differ key by key
    c = {**a, "mix": {"p_oracle": 0.3, "noise": {"camera": 0.1}}}
    assert config_diff(a, c) == {"mix.p_oracle": (0.2, 0.3)}
    assert config_diff({"m": {}}, {}) == {}  # an empty mapping is none
    assert config_diff({"m": {}}, {"m": None}) == {"m": ({}, None)}
    assert config_diff(a, c, ignore=("code_version", "mix.p_oracle")) == {}
