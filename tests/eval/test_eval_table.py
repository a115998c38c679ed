"""``vreact.eval.table``: method x N markdown from run directories."""

import dataclasses
import json

import pytest

from vreact.agents.registry import shared_config
from vreact.config import EnvConfig
from vreact.eval import table
from vreact.eval.evaluate import run_config


def fake_run(root, name, agent, n, rate, std, complete=True, **env):
    config = run_config(
        agent, shared_config(agent, n_samples=n), EnvConfig(split="test", **env), 10, 3, seed=0
    )
    d = root / name
    d.mkdir()
    summary = {
        "config": config,
        "success_rate": rate,
        "success_rate_std": std,
        "complete": complete,
    }
    (d / "summary.json").write_text(json.dumps(summary))
    return str(d)


def test_table_rows_methods_columns_n(tmp_path):
    dirs = [
        fake_run(tmp_path, "a", "oracle", 10, 0.25, 0.0125),
        fake_run(tmp_path, "b", "oracle", 1000, 0.5, 0.02),
        fake_run(tmp_path, "c", "still", 10, 0.0, 0.0),
        fake_run(tmp_path, "d", "oracle", 1000, 0.4, 0.01, camera_mode="fixed", mobility=0.5),
        fake_run(tmp_path, "e", "oracle", 100, 0.333, 0.0, complete=False, movement_noise=0.01),
    ]
    md = table.main({"dirs": dirs})
    rows = md.splitlines()
    # still has no planner: its run has no N and sits in the column of its own
    assert rows[0] == "| method | no N | N=10 | N=100 | N=1000 |"
    assert rows[1] == "|---|---:|---:|---:|---:|"
    assert rows[2] == "| oracle |  | 25.0 ± 1.2 |  | 50.0 ± 2.0 |"
    assert rows[3] == "| still | 0.0 ± 0.0 |  |  |  |"
    assert rows[4] == "| oracle (camera=fixed, mobility=0.5) |  |  |  | 40.0 ± 1.0 |"
    assert rows[5] == "| oracle (noise=0.01) |  |  | 33.3 ± 0.0* |  |"
    assert "split test" in md and "10 x 3" in md and "unfinished" in md


def test_two_runs_in_one_cell_are_an_error(tmp_path):
    a = fake_run(tmp_path, "a", "oracle", 10, 0.25, 0.0)
    b = fake_run(tmp_path, "b", "oracle", 10, 0.30, 0.0)
    cfg = json.loads((tmp_path / "b" / "summary.json").read_text())
    cfg["config"]["agent_config"]["height_offset"] = 0.5
    (tmp_path / "b" / "summary.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match="agent_config.height_offset"):
        table.main({"dirs": [a, b]})


def test_missing_summary_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such run directory"):
        table.main({"dirs": [str(tmp_path / "nowhere")]})
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="summary.json not found.*vreact evaluate"):
        table.main({"dirs": [str(tmp_path / "empty")]})
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "episodes.jsonl").write_text("")
    with pytest.raises(FileNotFoundError, match="interrupted"):
        table.main({"dirs": [str(tmp_path / "half")]})
    with pytest.raises(ValueError, match="at least one"):
        table.main({"dirs": []})


def test_method_label_defaults():
    cfg = {"agent": "oracle", "env_config": dataclasses.asdict(EnvConfig())}
    assert table.method_label(cfg) == "oracle"
    cfg["env_config"]["camera_mode"] = "oracle"
    assert table.method_label(cfg) == "oracle (camera=oracle)"
    cfg["agent_config"] = {"horizon": 48}  # a long planner's row says its H, 3's does not
    assert table.method_label(cfg) == "oracle (H=48, camera=oracle)"
    cfg["agent_config"] = {"horizon": 3}
    assert table.method_label(cfg) == "oracle (camera=oracle)"
