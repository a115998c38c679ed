"""Lockstep evaluation (--batch-size): the same episodes as one at a time, for every agent
family, with episodes ending at different steps, slots refilled, a batch larger than the
episodes, and through `vreact evaluate` (episodes.jsonl)."""

from __future__ import annotations

import json

import pytest

from vreact.agents import default_config
from vreact.config import EnvConfig
from vreact.eval.batch import BatchRunner, chunk_tasks
from vreact.eval.evaluate import EpisodeRunner, evaluate, make_tasks
from vreact.jobs import one_torch_thread

ENV = EnvConfig(split="val")
FIELDS = ("caught", "steps", "min_distance", "total_reward", "termination_reason")


def _key(rec: dict) -> tuple:
    return rec["repeat"], rec["episode"]


def _one_at_a_time(agent: str, cfg, tasks) -> dict:
    runner = EpisodeRunner(agent, cfg, ENV)
    try:
        with one_torch_thread():
            return {_key(r): r for r in map(runner.run, tasks)}
    finally:
        runner.close()


def _lockstep(agent: str, cfg, tasks, batch_size: int) -> dict:
    runner = BatchRunner(agent, cfg, ENV, batch_size)
    try:
        with one_torch_thread():
            return {_key(r): r for r in runner.run(tasks)}
    finally:
        runner.close()


# (agent, planner samples N, throws): N is small to keep the test fast; B-independence
# does not depend on N (each episode draws its own N with its own generator)
FAMILIES = [
    ("oracle", 200, 3),
    ("ours-uniform", 200, 2),
    ("ours-full", 1000, 3),
    ("cpp-kf", 200, 2),
    ("cpp-kf-ballistic", 200, 2),
    ("me-uniform", 200, 2),
    ("oracle-long", 100, 2),
    ("ours-long", 100, 2),
]  # modelfree acts one by one inside act_batch (no batched forward): left out for time


@pytest.mark.parametrize(("agent", "n", "throws"), FAMILIES, ids=[f[0] for f in FAMILIES])
def test_lockstep_batch_gives_the_same_episodes_as_one_at_a_time(agent, n, throws):
    cfg = default_config(agent, n_samples=n, seed=0)
    tasks = make_tasks(0, throws, 1, ENV)
    alone = _one_at_a_time(agent, cfg, tasks)
    # B = 2 with 3 throws: the third starts in the slot of whichever ended first
    batched = _lockstep(agent, cfg, tasks, 2)
    assert alone.keys() == batched.keys()
    for k in alone:
        assert alone[k] == batched[k], (k, {f: (alone[k][f], batched[k][f]) for f in FIELDS})


def test_episodes_ending_at_different_steps_refill_slots_and_keep_their_records():
    cfg = default_config("ours-full", seed=0)
    tasks = make_tasks(0, 5, 1, ENV)
    alone = _one_at_a_time("ours-full", cfg, tasks)
    assert len({r["steps"] for r in alone.values()}) > 1  # they do end at different steps
    for b in (2, 7):  # 7 > 5 episodes: slots that never get an episode stay idle
        assert _lockstep("ours-full", cfg, tasks, b) == alone


def test_chunks_cover_the_tasks_once_in_order():
    tasks = list(range(37))
    for b, w in [(1, 1), (4, 1), (8, 2), (16, 3), (64, 1)]:
        chunks = chunk_tasks(tasks, b, w)
        assert [t for c in chunks for t in c] == tasks
        assert all(len(c) >= min(b, len(tasks)) for c in chunks[:-1])


def test_evaluate_writes_the_same_episodes_for_batch_size_1_and_the_default(tmp_path):
    kw = dict(episodes=3, seed=3, progress=False)
    env = EnvConfig(split="val")
    cfg = default_config("ours-full", seed=3)
    a = evaluate("ours-full", cfg, env, out=tmp_path / "b1", batch_size=1, **kw)
    b = evaluate("ours-full", cfg, env, out=tmp_path / "dflt", **kw)

    def lines(d):
        recs = [json.loads(x) for x in (tmp_path / d / "episodes.jsonl").read_text().splitlines()]
        return sorted(recs, key=_key)

    assert lines("b1") == lines("dflt")
    assert a["success_rate"] == b["success_rate"]
    # the batch size is not part of the run's config: either resumes the other
    assert json.loads((tmp_path / "b1" / "config.json").read_text()) == json.loads(
        (tmp_path / "dflt" / "config.json").read_text()
    )


def test_an_agent_with_its_own_act_acts_alone_in_a_batch_with_the_same_episodes():
    """The lockstep halves are an optional part of the interface: a subclass that writes
    its own act() (here: the oracle's act, then a nudge to the camera) is no longer run in
    halves, and a batch of it plays what it plays alone."""
    import numpy as np

    from vreact.agents.batch import BatchedAgent
    from vreact.agents.oracle import OracleAgent

    class Nudged(OracleAgent):
        def act(self, obs):
            return np.clip(super().act(obs) + np.float32([0, 0, 0, 0.05, 0]), -1, 1)

    assert OracleAgent.lockstep_halves and not Nudged.lockstep_halves
    cfg = default_config("oracle", n_samples=50, seed=0)
    from vreact.env import DroneCatchEnv

    envs = [DroneCatchEnv(config=ENV) for _ in range(2)]
    alone, together = Nudged(cfg, ENV), BatchedAgent([Nudged(cfg, ENV), Nudged(cfg, ENV)])
    try:
        for i, env in enumerate(envs):
            obs, info = env.reset(seed=i)
            together.reset(i, obs, info, seed=i)
        obs0, info0 = envs[0].reset(seed=0)
        alone.reset(obs0, info0, seed=0)
        obs1, _ = envs[1].reset(seed=1)
        a0, _ = together.act_batch([0, 1], [obs0, obs1])
        assert np.array_equal(a0, alone.act(obs0))
    finally:
        alone.close()
        together.close()
        for env in envs:
            env.close()
