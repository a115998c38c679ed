"""Lockstep evaluation: one worker steps B episodes together (``--batch-size B``).

A :class:`BatchRunner` owns B envs and a :class:`vreact.agents.batch.BatchedAgent` of B
agents (one set of networks). Its task is a *chunk* of episode tasks; it keeps B slots
busy: each slot plays an episode, and when that episode ends (episodes end at different
steps) the slot takes the chunk's next task; the batch shrinks only at the chunk's end.
Every step: one ``act_batch`` over the running slots (one forecaster forward, one
sampler forward, per-episode draws and plans), then each env steps.

The records are those of :class:`vreact.eval.evaluate.EpisodeRunner`, bit for bit: an
episode depends only on its task (the env and the agent of a slot are reset with the
task's seeds; the batched forwards are row-exact), not on B, the slot, the chunk or the
other episodes (tests/eval/test_batch_eval.py).
"""

from __future__ import annotations

from vreact.agents.batch import (  # noqa: F401  (re-exported: the batch-size settings)
    CHUNK_BATCHES,
    CHUNKS_PER_WORKER,
    DEFAULT_BATCH_SIZE,
    MAX_BATCH,
    check_batch_size,
    chunk_tasks,
)
from vreact.agents.options import AgentOptions
from vreact.config import EnvConfig
from vreact.task.rules import MAX_STEPS


class BatchRunner:
    """B envs and B agents stepping in lockstep; :meth:`run` plays a chunk of episodes."""

    def __init__(
        self, agent_name: str, agent_config: AgentOptions, env_config: EnvConfig, batch_size: int
    ):
        from vreact.agents.batch import BatchedAgent, make_agents
        from vreact.env import DroneCatchEnv

        self.batch_size = check_batch_size(batch_size)
        self.envs: list = []
        self.agent = None
        try:
            self.agent = BatchedAgent(
                make_agents(agent_name, agent_config, env_config, self.batch_size)
            )
            for _ in range(self.batch_size):
                self.envs.append(DroneCatchEnv(config=env_config))
        except BaseException:
            self.close()
            raise
        self._closed = False

    def run(self, tasks: list) -> list[dict]:
        """The records of ``tasks`` (EpisodeTasks), in completion order."""
        from vreact.eval import records as rec
        from vreact.eval.records import _distance

        todo = list(reversed(tasks))
        slots: dict[int, dict] = {}  # slot -> the running episode's state
        records: list[dict] = []

        def start(i: int) -> None:
            task = todo.pop()
            obs, info = self.envs[i].reset(seed=task.env_seed, options={"throw": task.throw})
            self.agent.reset(i, obs, info, seed=task.agent_seed)
            slots[i] = {"task": task, "obs": obs, "min": _distance(info), "reward": 0.0, "n": 0}

        for i in range(min(self.batch_size, len(todo))):
            start(i)
        while slots:
            running = sorted(slots)
            actions = self.agent.act_batch(running, [slots[i]["obs"] for i in running])
            for i, action in zip(running, actions, strict=True):
                ep = slots[i]
                obs, reward, terminated, truncated, info = self.envs[i].step(action)
                agent = self.agent.agents[i]
                agent.observe(info)
                ep["obs"], ep["n"] = obs, ep["n"] + 1
                ep["reward"] += float(reward)
                ep["min"] = min(ep["min"], _distance(info))
                if terminated or truncated:
                    ended = rec.episode_record(ep["task"], info, ep["min"], ep["reward"], agent)
                    records.append(ended)
                    del slots[i]
                    if todo:
                        start(i)
                elif ep["n"] >= 10 * MAX_STEPS:  # the env truncates after MAX_STEPS
                    raise RuntimeError(
                        f"episode {ep['task']} did not end after {10 * MAX_STEPS} steps"
                    )
        return records

    def close(self) -> None:
        if getattr(self, "_closed", False):
            return
        self._closed = True
        if self.agent is not None:
            self.agent.close()
        for env in self.envs:
            env.close()
