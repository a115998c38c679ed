"""Lockstep batches of agents: B episodes step together, each with its own agent.

:class:`BatchedAgent` holds B agents of one kind (built by :func:`make_agents`: one set of
networks shared by all) and acts for any subset of them in one call::

    batch = BatchedAgent(make_agents("ours-full", agent_cfg, env_cfg, count=8))
    batch.reset(i, obs, info, seed)                  # episode start in slot i
    actions = batch.act_batch([0, 3, 5], [obs0, obs3, obs5])   # slots still running

One step is: one forward per shared network over the agents that request one
(``forward_request``: the forecaster of the learned agents), each agent's first half
(``prepare``: its forecast), one forward per shared sampler policy (the planner's
``forward_request``: ours-full's learned sampler), then each agent's own draws, plan and
second half (``finish``). An agent without these optional methods of the interface
(:mod:`vreact.agents.interface`, Lockstep: the model-free policy, still, random, an agent
from outside, a subclass with its own ``act``) simply acts inside the call.

**Results do not depend on B.** Each slot's agent keeps its own state and its own sampler
generator (re-seeded per episode), and the batched forwards run on :func:`batch_exact`
views, whose rows are bit for bit what one-row forwards give (or, for a forecaster in the
``invariant`` form, on the network itself: :mod:`vreact.forecast.batch_invariant`), so an
episode is the same alone, in any batch and in any slot (tests/agents/test_batch.py).
``act_batch`` of one slot is ``agent.act`` exactly.

Used by lockstep evaluation (``vreact evaluate --batch-size B``,
:class:`vreact.eval.batch.BatchRunner`); reusable by any loop that steps several
episodes at once (the sampler trainer's rollouts, recording).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from vreact.agents.base import Agent
from vreact.agents.options import AgentOptions
from vreact.config import EnvConfig
from vreact.errors import UsageError
from vreact.forecast.batch_exact import batch_exact

__all__ = ["DEFAULT_BATCH_SIZE", "BatchedAgent", "check_batch_size", "chunk_tasks", "make_agents"]

DEFAULT_BATCH_SIZE = 8  # chosen by benchmarks/eval_throughput.py --batch-sizes (docs/speed.md)
MAX_BATCH = 256  # episodes in one worker's lockstep batch (each slot owns an env and renderer)
CHUNKS_PER_WORKER = 2  # a worker's tasks come in at least this many chunks (when there are enough)
CHUNK_BATCHES = 8  # at most this many batches' worth of episodes in a chunk (what a kill loses)


def check_batch_size(value, flag: str = "--batch-size") -> int:
    """``value`` as a batch size, or a UsageError that names the fix."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_BATCH:
        raise UsageError(
            f"{flag} must be an integer from 1 to {MAX_BATCH} (episodes stepped together per "
            f"worker; 1: one at a time), got {value!r}"
        )
    return value


def chunk_tasks(tasks: list, batch_size: int, workers: int) -> list[list]:
    """``tasks`` in chunks for lockstep workers: at most ``CHUNK_BATCHES`` batches' worth
    each, small enough that every worker gets ``CHUNKS_PER_WORKER`` chunks, never smaller
    than a batch."""
    per_worker = math.ceil(len(tasks) / max(1, workers) / CHUNKS_PER_WORKER)
    size = max(batch_size, min(CHUNK_BATCHES * batch_size, per_worker))
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def make_agents(
    name: str, agent_cfg: AgentOptions | None, env_cfg: EnvConfig | None, count: int
) -> list[Agent]:
    """``count`` agents ``name``, each as ``make_agent`` builds it, sharing one set of
    networks (loaded once: eval-mode networks hold no per-episode state)."""
    from vreact.agents import make_agent

    loaded: dict = {}
    return [make_agent(name, agent_cfg, env_cfg, loaded=loaded) for _ in range(count)]


class BatchedAgent:
    """B agents stepping B episodes in lockstep (see the module docstring)."""

    def __init__(self, agents: list[Agent]):
        if not agents:
            raise ValueError("a BatchedAgent needs at least one agent")
        self.agents = list(agents)
        self._views: dict[int, torch.nn.Module] = {}  # id(network) -> its batch_exact view

    def __len__(self) -> int:
        return len(self.agents)

    def _view(self, net: torch.nn.Module) -> torch.nn.Module:
        if getattr(net, "batch_invariant", False):
            return net  # its rows are the same in any batch (vreact.forecast.batch_invariant)
        if id(net) not in self._views:
            self._views[id(net)] = batch_exact(net)
        return self._views[id(net)]

    def reset(self, i: int, obs: dict, info: dict, seed: int | None = None) -> None:
        self.agents[i].reset(obs, info, seed=seed)

    def batched_forward(self, net: torch.nn.Module, rows: list[tuple]) -> dict:
        """One forward of ``net`` over the agents' input ``rows`` (each a tuple of one-row
        tensors), on its row-exact form (benchmarks/eval_throughput.py --profile times it)."""
        with torch.inference_mode():
            return self._view(net)(*(torch.cat(parts) for parts in zip(*rows, strict=True)))

    def act_batch(self, slots: list[int], obs_list: list[dict]) -> list[np.ndarray]:
        """The actions of the agents in ``slots`` for their observations, in that order,
        through the optional lockstep methods of the interface (:mod:`vreact.agents.interface`,
        Lockstep) where an agent has them, its own ``act`` where it has not."""
        from vreact.plan.learned_sampler import prefetch_distributions

        agents = [self.agents[i] for i in slots]
        if len(agents) == 1:
            return [agents[0].act(obs_list[0])]
        # 1. one forward per shared network, over the agents that request one this step
        groups = _by_network(
            (k, getattr(a, "forward_request", None), obs_list[k]) for k, a in enumerate(agents)
        )
        for items in groups.values():
            if len(items) < 2:
                continue  # alone: the agent runs its own forward
            net, rows = items[0][1][0], [req[1] for _, req in items]
            out = self.batched_forward(net, rows)
            for j, (k, _) in enumerate(items):
                agents[k].prefetch({key: v[j : j + 1] for key, v in out.items()})
        # 2. each agent's first half (its forecast); the others act here, one by one
        actions: list[np.ndarray | None] = [None] * len(agents)
        prepared: dict[int, tuple] = {}
        for k, a in enumerate(agents):
            if getattr(a, "lockstep_halves", False):
                prepared[k] = a.prepare(obs_list[k])
            else:
                actions[k] = a.act(obs_list[k])
        # 3. one sampler-network forward per shared policy, then each agent's own plan
        contexts = {
            k: agents[k].planner.context(*p)
            for k, p in prepared.items()
            if callable(getattr(agents[k].planner, "context", None))
        }
        policies = _by_network(
            (k, getattr(agents[k].planner, "forward_request", None), ctx)
            for k, ctx in contexts.items()
        )
        for items in policies.values():
            if len(items) > 1:
                prefetch_distributions(
                    self._view(items[0][1][0]),
                    [got[1] for _, got in items],
                    [contexts[k] for k, _ in items],
                )
        for k, p in prepared.items():
            planner = agents[k].planner
            plan = planner.plan_context(contexts[k]) if k in contexts else planner.plan(*p)
            actions[k] = agents[k].finish(p[0], p[1], p[2], plan)
        return actions  # type: ignore[return-value]

    def close(self) -> None:
        for a in self.agents:
            a.close()


def _by_network(requests) -> dict[int, list[tuple[int, tuple]]]:
    """{id(network): [(slot, (network, ...))]} of the ``(slot, forward_request, argument)``
    whose request asks for a forward (an agent's for its observation, a planner's for its
    context)."""
    groups: dict[int, list[tuple[int, tuple]]] = {}
    for k, req, arg in requests:
        got = req(arg) if callable(req) else None
        if got is not None:
            groups.setdefault(id(got[0]), []).append((k, got))
    return groups
