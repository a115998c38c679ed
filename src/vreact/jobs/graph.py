"""Dependent steps (an experiment's retrain plan and cells): in order in this process, or
as Ray tasks that start when their inputs are done.

A :class:`Step` is a module-level function with its arguments, the keys of the steps it
needs first, and the resources a Ray task of it asks for. With the ``process`` backend the
steps run one after another in the given order (which must list a step after its
dependencies). With ``ray`` every step is submitted at once as a task with its
``num_cpus`` and ``num_gpus``, its dependencies passed as object references, so Ray starts
it when they are done and runs independent steps (other conditions, other cells) side by
side on the cluster. A step that fans its own work out as Ray tasks (an evaluation, a
recording) holds its CPU only until it blocks on them (Ray lends a blocked task's CPU).
Steps read and write files: on a cluster of several machines, ``--out`` must be on a file
system every node mounts at the same path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from vreact.jobs.engine import check_backend


@dataclass(frozen=True)
class Step:
    key: str
    fn: Callable[..., Any]
    args: tuple = ()
    deps: tuple[str, ...] = ()
    num_cpus: float = 1.0
    num_gpus: float = 0.0


def _call(fn: Callable, args: tuple, threads: int, *_deps: Any) -> Any:
    """A Ray task's body: torch on the task's CPUs (a reused Ray worker process may have
    been left on one thread by an episode task); the dependencies' results only order
    it."""
    import torch

    torch.set_num_threads(max(1, int(threads)))
    return fn(*args)


def run_steps(
    steps: list[Step],
    backend: str = "process",
    ray_address: str | None = None,
    on_start: Callable[[Step], None] | None = None,
    on_done: Callable[[Step, Any], None] | None = None,
) -> dict[str, Any]:
    """Run ``steps`` (see the module docstring); {key: result}. ``on_start`` is called
    when a step starts (process) or is submitted (ray), ``on_done`` when it finished, in
    this process."""
    check_backend(backend, ray_address)
    keys = [s.key for s in steps]
    for i, s in enumerate(steps):
        missing = [d for d in s.deps if d not in keys[:i]]
        if missing:
            raise ValueError(f"step {s.key} needs {missing}, which do not come before it")
    results: dict[str, Any] = {}
    if backend == "process":
        for s in steps:
            if on_start:
                on_start(s)
            results[s.key] = s.fn(*s.args)
            if on_done:
                on_done(s, results[s.key])
        return results

    from vreact.jobs import ray_backend

    ray = ray_backend.session(ray_address)
    remote = ray.remote(_call)
    most_cpus = max((n["Resources"].get("CPU", 1) for n in ray.nodes() if n["Alive"]), default=1)
    refs: dict[str, Any] = {}
    by_ref: dict[Any, Step] = {}
    for s in steps:
        opts = {"num_cpus": min(s.num_cpus, most_cpus)}
        if s.num_gpus:
            opts["num_gpus"] = s.num_gpus
        deps = [refs[d] for d in s.deps]
        ref = remote.options(**opts).remote(s.fn, s.args, opts["num_cpus"], *deps)
        refs[s.key] = ref
        by_ref[ref] = s
        if on_start:
            on_start(s)
    pending = list(by_ref)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for ref in ready:
            s = by_ref[ref]
            results[s.key] = ray_backend.get(ref, f"step {s.key}", len(results), len(steps))
            if on_done:
                on_done(s, results[s.key])
    return results
