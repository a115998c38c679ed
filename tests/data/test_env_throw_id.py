"""DroneCatchEnv looks throws up by id in the throw table."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.task import table as tb


def test_reset_with_a_throw_id_uses_the_canonical_throw(make_env):
    env = make_env(split="test")
    _, info = env.reset(seed=0, options={"throw_id": 20_003})
    want = tb.throw_by_id(20_003)
    assert env.throw == want and info["throw"] == want.to_dict()
    assert info["throw"]["throw_id"] == 20_003
    # the same episode as passing the throw itself
    obs_a, _ = env.reset(seed=1, options={"throw_id": 7})
    obs_b, _ = env.reset(seed=1, options={"throw": tb.throw_by_id(7)})
    np.testing.assert_array_equal(obs_a["frames"], obs_b["frames"])


def test_unknown_or_conflicting_throw_ids_raise(make_env):
    env = make_env()
    with pytest.raises(ValueError, match="unknown throw id 30000"):
        env.reset(options={"throw_id": 30_000})
    with pytest.raises(ValueError, match="integer"):
        env.reset(options={"throw_id": "3"})
    with pytest.raises(ValueError, match="both"):
        env.reset(options={"throw_id": 3, "throw": tb.throw_by_id(4)})


def test_throw_table_kwarg_takes_a_file(make_env, tmp_path):
    small = tb.make_throw_table(5, {"train": 20, "val": 0, "test": 0})
    path = tb.write_throw_table(small, tmp_path / "small.parquet")
    env = make_env(throw_table=str(path))
    _, info = env.reset(options={"throw_id": 19})
    assert env.throw == tb.load_throw_table(path).throw(19)
    assert env.throw != tb.throw_by_id(19)
    with pytest.raises(ValueError, match="unknown throw id 20.*0..19"):
        env.reset(options={"throw_id": 20})
