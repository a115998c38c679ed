"""The job engine: one way to run a job's independent tasks, in this process, in a pool of
worker processes, or as Ray tasks, with the same results on every backend.

A :class:`Job` names a **worker factory** (``worker(spec)``, a module-level callable that
spawned processes and Ray workers can import): it builds, once per process, what the
tasks need (an env, an agent, a loaded model); the worker's ``run(task)`` computes one
task's result and ``close()`` frees it. An optional **sink** (``sink(spec, slot)``) turns a
result into the record the caller receives, e.g. by writing it to a file of its own per
*slot* (one slot per worker: no two writers share a file). With the process backend the
sink lives in the worker (the worker writes where it runs); with Ray it lives in the
caller (results come back to the machine that owns the output). A sink may also have
``before(task)``, called before its task runs (e.g. a disk-space check).

**Backends** (:class:`Pool`). ``process`` with one worker runs in this process (torch on
one thread, as in a worker); with more, ``workers`` processes started with ``spawn``, each
building its worker in its initializer (a failure there is raised by its first task), on
one torch thread, exiting by itself when the caller dies (never while a sink holds
:data:`CRITICAL`). ``ray``: the same worker functions as Ray tasks (``num_cpus=1``, and
``num_gpus`` of the job: 1 under ``--device cuda``), at most ``workers`` in flight, on
``ray.init(address=ray_address)`` or a local Ray (:mod:`vreact.jobs.ray_backend`).

**Failures.** A worker process that dies (killed, out of memory) or a Ray node that is lost
ends the job with :class:`JobError`: one line saying the finished work is kept and to
rerun the same command to resume (the job's run directory, :mod:`vreact.jobs.rundir`,
makes that true). An exception raised by a task is re-raised as it is.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.util
import os
import signal
import threading
from collections.abc import Callable, Hashable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from vreact.errors import UsageError
from vreact.jobs.util import RESUME, JobError, one_torch_thread, take, watch_parent
from vreact.jobs.util import progress as progress_bar

BACKENDS = ("process", "ray")
CRITICAL = threading.Lock()  # held by a sink while it writes: the watchdog waits for it


@dataclass(frozen=True)
class Job:
    """What a parallel job runs (see the module docstring). ``name``: for messages;
    ``env``: environment variables set in each worker process before it builds its worker;
    ``ignore_sigint``: workers ignore Ctrl-C (the caller stops dispatching and lets the
    tasks in flight finish); ``num_gpus``: what each Ray task asks for."""

    name: str
    worker: Callable[[Any], Any]
    spec: Any
    sink: Callable[[Any, int], Any] | None = None
    env: tuple[tuple[str, str], ...] = ()
    ignore_sigint: bool = False
    num_gpus: float = 0.0
    watch_period: float = 1.0


def check_backend(backend: str, ray_address: str | None, connect: bool = False) -> None:
    """Refuse an unknown backend, or a Ray address without the ray backend; with
    ``connect``, also a missing Ray or an address nobody listens on (call it before the
    job writes anything)."""
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}")
    if ray_address is not None and backend != "ray":
        raise UsageError(
            f"--ray-address {ray_address} needs the ray backend: add --backend ray, or drop "
            "--ray-address"
        )
    if connect and backend == "ray":
        from vreact.jobs import ray_backend

        ray_backend.preflight(ray_address)


# ---------------------------------------------------------------------------- worker side
_STATE: dict[str, Any] = {}  # this process's job, slot, worker and sink


def _close_state() -> None:
    for key in ("sink", "worker"):
        obj = _STATE.pop(key, None)
        if obj is not None and hasattr(obj, "close"):
            with contextlib.suppress(Exception):
                obj.close()


def _state(job: Job, with_sink: bool) -> dict:
    """This process's worker (and sink) for ``job``, built on first use, rebuilt when the
    job changes (a Ray worker process runs the tasks of several jobs in turn)."""
    if _STATE.get("job") != job:
        _close_state()
        _STATE["job"] = job
    if "worker" not in _STATE:
        worker = job.worker(job.spec)
        _STATE["worker"] = worker
        if hasattr(worker, "close"):
            multiprocessing.util.Finalize(worker, worker.close, exitpriority=10)
    if with_sink and job.sink is not None and "sink" not in _STATE:
        sink = job.sink(job.spec, _STATE.get("slot", 0))
        _STATE["sink"] = sink
        if hasattr(sink, "close"):
            multiprocessing.util.Finalize(sink, sink.close, exitpriority=20)
    return _STATE


def _setup_process(job: Job) -> None:
    for k, v in job.env:
        os.environ.setdefault(k, v)
    # one torch thread per worker: W workers x N threads oversubscribe the cores (and a
    # multi-threaded sum would differ in its last bits from an in-process run)
    import torch

    torch.set_num_threads(1)


def _init_worker(job: Job, slots, parent_pid: int) -> None:
    """Pool initializer: take a slot, build the worker (a failure is raised by the first
    task instead: here it would only break the pool, without the reason)."""
    if job.ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _setup_process(job)
    _STATE["slot"] = slots.get()
    watch_parent(parent_pid, period=job.watch_period, lock=CRITICAL)
    with contextlib.suppress(Exception):
        _state(job, with_sink=True)


def _run_one(state: dict, task: Any) -> Any:
    sink = state.get("sink")
    if sink is not None and hasattr(sink, "before"):
        sink.before(task)
    result = state["worker"].run(task)
    return sink.write(result) if sink is not None else result


def _pool_task(task: Any) -> Any:
    return _run_one(_state(_STATE["job"], with_sink=True), task)


_RAY_WORKERS: list = []  # [(job, worker)], most recently used last (specs need not hash)
RAY_WORKERS_KEPT = 4  # a Ray worker process serves several jobs (concurrent cells) in turn


def _ray_task(job: Job, task: Any) -> Any:
    """A Ray task: the worker of ``job`` in this Ray worker process, built on first use and
    kept for the next tasks (of up to :data:`RAY_WORKERS_KEPT` jobs, least recently used
    closed first)."""
    # every task: the Ray worker process may have run a step on more threads just before
    _setup_process(job)
    hit = next((i for i, (j, _) in enumerate(_RAY_WORKERS) if j == job), None)
    if hit is None:
        worker = job.worker(job.spec)
    else:
        worker = _RAY_WORKERS.pop(hit)[1]
    _RAY_WORKERS.append((job, worker))
    while len(_RAY_WORKERS) > RAY_WORKERS_KEPT:
        old = _RAY_WORKERS.pop(0)[1]
        if hasattr(old, "close"):
            with contextlib.suppress(Exception):
                old.close()
    return worker.run(task)


# ---------------------------------------------------------------------------- caller side
class Pool:
    """Runs tasks of one job on one backend; reusable for several batches (the workers
    keep what they built). Use as a context manager, or call :meth:`close`.

    ``prebuilt``: a worker already built in this process, used (and closed) by the
    in-process backend, closed unused by the others.
    """

    def __init__(
        self,
        job: Job,
        workers: int = 1,
        backend: str = "process",
        ray_address: str | None = None,
        prebuilt: Any = None,
    ):
        check_backend(backend, ray_address)
        self.job, self.workers, self.backend = job, max(1, int(workers)), backend
        self.ray_address = ray_address
        self._prebuilt = prebuilt
        self._local: dict | None = None
        self._executor: ProcessPoolExecutor | None = None
        self._sinks: dict[int, Any] = {}
        self._ray = None
        if backend == "ray" or self.workers > 1:
            self._close_prebuilt()

    @property
    def in_process(self) -> bool:
        return self.backend == "process" and self.workers == 1

    def _close_prebuilt(self) -> None:
        if self._prebuilt is not None and hasattr(self._prebuilt, "close"):
            self._prebuilt.close()
        self._prebuilt = None

    # -- backends
    def _imap_local(self, tasks: list) -> Iterator:
        if self._local is None:
            worker = (
                self._prebuilt if self._prebuilt is not None else self.job.worker(self.job.spec)
            )
            self._prebuilt = None
            self._local = {"worker": worker}
            if self.job.sink is not None:
                self._local["sink"] = self.job.sink(self.job.spec, 0)
        with one_torch_thread():  # as in a worker: the same results for any --workers
            for task in tasks:
                yield _run_one(self._local, task)

    def _futures(self, tasks: list) -> list:
        if self._executor is None:
            slots = multiprocessing.get_context("spawn").Queue()  # one slot per worker
            for w in range(self.workers):
                slots.put(w)
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self.job, slots, os.getpid()),
            )
        return [self._executor.submit(_pool_task, task) for task in tasks]

    def _pool_results(self, futures: list, ordered: bool) -> Iterator:
        done = 0
        try:
            for future in futures if ordered else as_completed(futures):
                yield future.result()
                done += 1
        except BrokenProcessPool as e:
            raise JobError(
                f"a worker process of `{self.job.name}` died (killed, or out of memory) after "
                f"{done} of {len(futures)} tasks; {RESUME}"
            ) from e
        finally:
            for f in futures:
                f.cancel()

    def _start_ray(self):
        if self._ray is None:
            from vreact.jobs import ray_backend

            self._ray = ray_backend.session(self.ray_address)
            self._remote = self._ray.remote(num_cpus=1, num_gpus=self.job.num_gpus or None)(
                _ray_task
            )
            self._job_ref = self._ray.put(self.job)
        return self._ray

    def _imap_ray(self, tasks: list) -> Iterator:
        from vreact.jobs import ray_backend

        ray = self._start_ray()
        todo = iter(tasks)
        pending: dict = {}
        for slot, task in enumerate(take(todo, self.workers)):
            pending[self._submit(slot, task)] = slot
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                slot = pending.pop(ref)
                result = ray_backend.get(ref, self.job.name, done, len(tasks))
                sink = self._sink(slot)
                yield sink.write(result) if sink is not None else result
                done += 1
                for task in take(todo, 1):
                    pending[self._submit(slot, task)] = slot

    def _sink(self, slot: int):
        if self.job.sink is None:
            return None
        if slot not in self._sinks:
            self._sinks[slot] = self.job.sink(self.job.spec, slot)
        return self._sinks[slot]

    def _submit(self, slot: int, task: Any):
        sink = self._sink(slot)
        if sink is not None and hasattr(sink, "before"):
            sink.before(task)
        return self._remote.remote(self._job_ref, task)

    # -- API
    def imap(self, tasks: Iterable) -> Iterator:
        """Results (the sink's records, if the job has a sink) of ``tasks``, in completion
        order."""
        tasks = list(tasks)
        if not tasks:
            return iter(())
        if self.backend == "ray":
            return self._imap_ray(tasks)
        if self.workers == 1:
            return self._imap_local(tasks)
        return self._pool_results(self._futures(tasks), ordered=False)

    def map(self, tasks: Iterable) -> list:
        """Results of ``tasks``, in task order."""
        tasks = list(tasks)
        if not tasks:
            return []
        if self.backend == "ray":
            from vreact.jobs import ray_backend

            self._start_ray()
            if self.job.sink is not None:
                raise ValueError("map() is for jobs without a sink; use imap()")
            refs = [self._remote.remote(self._job_ref, t) for t in tasks]
            return [ray_backend.get(r, self.job.name, i, len(refs)) for i, r in enumerate(refs)]
        if self.workers == 1:
            return list(self._imap_local(tasks))
        return list(self._pool_results(self._futures(tasks), ordered=True))

    def close(self) -> None:
        """Stop the workers (the queued tasks are dropped, the running ones finish) and
        close the sinks and the in-process worker."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
        for sink in self._sinks.values():
            if hasattr(sink, "close"):
                sink.close()
        self._sinks.clear()
        if self._local is not None:
            for key in ("sink", "worker"):
                obj = self._local.get(key)
                if obj is not None and hasattr(obj, "close"):
                    obj.close()
            self._local = None
        self._close_prebuilt()

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_tasks(
    job: Job,
    tasks: list,
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
    prebuilt: Any = None,
) -> Iterator:
    """Results of ``tasks`` in completion order, on ``min(workers, len(tasks))`` workers;
    the workers stop when the iterator is exhausted or closed."""
    pool = Pool(job, min(workers, max(1, len(tasks))), backend, ray_address, prebuilt)

    def stream() -> Iterator:
        try:
            yield from pool.imap(tasks)
        finally:
            pool.close()

    return stream()


def run_journaled(
    job: Job,
    tasks: list,
    task_id: Callable[[Any], Hashable],
    record_id: Callable[[dict], Hashable],
    run: Any = None,
    *,
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
    progress: bool = True,
) -> dict:
    """``{id: record}`` of every task: with ``run`` (a :class:`~vreact.jobs.rundir.RunDir`,
    checked), the records its journal already holds (``record_id`` checks each and names
    its task, as :meth:`RunDir.load_journal` wants) and those of the other tasks, run by
    ``job`` and journaled one by one as they finish, so a killed job resumes without losing
    or repeating a task; without ``run``, every task, kept in memory only."""
    records: dict = {}
    with run.open() if run is not None else contextlib.nullcontext():
        if run is not None:
            records = {record_id(r): r for r in run.load_journal(record_id)}
        todo = [t for t in tasks if task_id(t) not in records]
        with progress_bar(len(todo), job.name, progress) as bar:
            for rec in run_tasks(job, todo, workers, backend, ray_address):
                if run is not None:
                    run.append(rec)
                records[record_id(rec)] = rec
                bar.update(1)
    return records
