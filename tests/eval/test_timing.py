"""``vreact.eval.timing``: decision times of an agent over real episodes, written beside
(never into) the records."""

import json

import pytest

from vreact.eval import timing


def test_decision_times_of_the_long_oracle(tmp_path):
    got = timing.main({"agent": "oracle-long", "out": str(tmp_path), "episodes": 1})
    saved = json.loads((tmp_path / "timing.json").read_text())
    assert saved["agent"] == "oracle-long" and saved["threads"] == 1
    assert (got["horizon"], got["n_samples"], got["iterations"]) == (48, 256, 3)  # its defaults
    assert 0 < got["decisions"] <= timing.MAX_STEPS_TIMED
    assert 0 < got["ms"] <= got["p90_ms"]


def test_overrides_reach_the_agent_and_bad_counts_are_refused(tmp_path):
    got = timing.decision_times("oracle", episodes=1, overrides={"n_samples": 10, "horizon": 2})
    assert (got["n_samples"], got["horizon"]) == (10, 2)
    with pytest.raises(ValueError, match="episodes"):
        timing.decision_times("oracle", episodes=0)
