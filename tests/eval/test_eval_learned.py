"""The learned agents run end to end in the harness with the shipped checkpoints."""

import json

import pytest

from vreact.eval.evaluate import main as evaluate


@pytest.mark.parametrize("agent", ["ours-uniform", "cpp-kf", "me-uniform"])
def test_learned_agent_with_shipped_checkpoint(agent, tmp_path):
    summary = evaluate(
        {
            "agent": agent,
            "split": "test",
            "episodes": 2,
            "n_samples": 100,
            "image_size": 64,
            "workers": 1,
            "out": str(tmp_path),
            "progress": False,
        }
    )
    assert summary["episodes_done"] == 2
    recs = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    # the harness logged the agent's forecast error against the truth
    assert all(r["forecast_position_l2"] >= 0 for r in recs)
    assert summary["agent_stats_mean"]["forecast_position_l2"] > 0
