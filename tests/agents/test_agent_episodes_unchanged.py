"""Every shipped agent plays the same episodes as before the agent registry: 20 val throws
each, against the records that commit c0447fe made (tests/agents/data/, on an AVX-512
machine). Exact where this machine has the recording's kernel set. With another (an AVX2
CPU), the last bits drift and through the planner's argmin an episode can end a step or
two apart or, rarely, flip: then nearly every episode keeps its outcome and length, and
the catches stay within two of the recorded ones."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vreact.agents import default_config, registry
from vreact.config import EnvConfig
from vreact.eval import evaluate as ev
from vreact.jobs.kernels import kernel_set, same_kernels

BEFORE = json.loads((Path(__file__).parent / "data" / "episodes_before_registry.json").read_text())


def test_every_agent_shipped_before_the_registry_is_still_registered():
    assert set(BEFORE["agents"]) <= set(registry.names())  # later agents have no "before"


@pytest.mark.parametrize("name", sorted(BEFORE["agents"]))
def test_the_agent_plays_the_episodes_it_played_before(name, tmp_path):
    from vreact.agents.models import image_size_for, model_runs

    cfg = default_config(name, seed=0)
    size = image_size_for(None, model_runs(name, cfg))
    env = EnvConfig(split="val", **({} if size is None else {"image_size": size}))
    ev.evaluate(name, cfg, env, episodes=20, seed=0, out=tmp_path, progress=False)
    fields = BEFORE["fields"]
    rows = [json.loads(line) for line in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    now = sorted([r["episode"], *(r[k] for k in fields[1:])] for r in rows)
    before = sorted(BEFORE["agents"][name])
    if same_kernels(BEFORE["kernel_set"], kernel_set()):
        assert now == before
    else:  # another CPU's float kernels: the last bits drift
        same = [a[:3] == b[:3] for a, b in zip(now, before, strict=True)]
        close = [a[1] == b[1] and abs(a[2] - b[2]) <= 2 for a, b in zip(now, before, strict=True)]
        assert sum(same) >= len(now) - 3, (now, before)  # an agent changed, not a kernel
        assert sum(close) >= len(now) - 2, (now, before)
        caught = (sum(r[1] for r in now), sum(r[1] for r in before))
        assert abs(caught[0] - caught[1]) <= 2, caught
