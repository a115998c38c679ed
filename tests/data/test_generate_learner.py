"""The ``learner`` behavior policy flies the learned agent (DAgger-style recordings)."""

import json

from vreact.data.generate import main as generate


def test_learner_policy_records_the_learned_agent(tmp_path):
    out = tmp_path / "learner"
    summary = generate(
        {
            "out": str(out),
            "split": "train",
            "episodes": 2,
            "policy": "learner",
            "image_size": 64,
            "workers": 1,
            "progress": False,
            "n_samples": 100,
        }
    )
    assert summary["episodes_done"] == 2
    assert summary["mode_share"] == {"learner": 1.0}
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(recs) == 2
