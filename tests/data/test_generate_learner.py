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


def test_learner_recordings_do_not_depend_on_the_batch_size(tmp_path):
    """Lockstep recording (3 episodes, B = 2: a slot is refilled) writes the same episodes,
    array for array, as one at a time, and either batch size resumes the other's dataset."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from datahelpers import assert_same_content, dataset_content

    base = {"split": "val", "episodes": 3, "policy": "learner", "image_size": 64}
    base.update({"progress": False, "n_samples": 100})
    generate({**base, "out": str(tmp_path / "b1"), "batch_size": 1})
    generate({**base, "out": str(tmp_path / "b2"), "batch_size": 2})
    assert_same_content(tmp_path / "b1", tmp_path / "b2")
    lengths = {int(c["actions"].shape[0]) for c in dataset_content(tmp_path / "b2").values()}
    assert len(lengths) > 1  # the episodes ended at different steps
    s = generate({**base, "episodes": 4, "out": str(tmp_path / "b2"), "batch_size": 1})
    assert s["episodes_new"] == 1 and s["episodes_done"] == 4
