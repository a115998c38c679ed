"""The Ray side of the job engine: the optional import, one session per process, and Ray's
failures turned into one-line errors.

**Session.** :func:`session` starts a new local Ray (all this machine's CPUs) or joins
``address`` (``host:port`` of a head node started with ``ray start --head``, ``auto``, or
``ray://host:port``), once per process: the next job reuses it (an experiment's cells,
the sampler's updates), one asking for another address reconnects. A session the caller
started (``ray.init`` before) is used as it is. Before connecting, a ``host:port`` address
is probed with a TCP connection (at most :data:`CONNECT_TIMEOUT_S`): Ray itself waits for
minutes on an address nobody listens on.

**Nodes.** Every node needs vreact (``pip install 'vreact[ray]'``) and, for a job whose
tasks read or write files (models, ``--retrain`` steps), the same paths: a shared file
system. Episode tasks of ``evaluate`` and ``generate`` only return records, written by the
caller.
"""

from __future__ import annotations

import logging
import socket
from typing import Any

from vreact.errors import MissingExtraError
from vreact.jobs.util import RESUME, JobError

CONNECT_TIMEOUT_S = 5.0
_SESSION: dict[str, Any] = {}  # {"address": what we connected to} while ours is up


def import_ray():
    """The ``ray`` module, or a clear error naming the extra that installs it."""
    try:
        import ray
    except ImportError as e:
        raise MissingExtraError(
            "the ray backend needs Ray, which is not installed: pip install 'vreact[ray]' "
            "(or pip install ray), or use --backend process"
        ) from e
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    a = address.removeprefix("ray://")
    host, sep, port = a.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return host.strip("[]") or "127.0.0.1", int(port)


def check_reachable(address: str) -> None:
    """Raise :class:`~vreact.jobs.util.JobError` when nothing listens at ``address``."""
    hp = _host_port(address)
    if hp is None:
        return
    try:
        with socket.create_connection(hp, timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as e:
        raise JobError(
            f"cannot reach a Ray cluster at --ray-address {address} ({e.strerror or e}); "
            "start one there (`ray start --head --port PORT` on the head node) or fix the "
            "address; nothing was run"
        ) from e


def preflight(address: str | None) -> None:
    """Before a job writes anything: Ray is installed and ``address`` is reachable."""
    import_ray()
    if address:
        check_reachable(address)


def session(address: str | None):
    """The ``ray`` module with a session up (see the module docstring)."""
    ray = import_ray()
    if ray.is_initialized():
        if "address" not in _SESSION or _SESSION["address"] == address:
            return ray  # the caller's own session, or ours for the same address
        ray.shutdown()
        _SESSION.clear()
    if address:
        check_reachable(address)
    try:
        if address:
            ray.init(address=address, logging_level=logging.WARNING)
        else:
            # "local": a new instance, even where `ray start` left a cluster record
            ray.init(address="local", include_dashboard=False, logging_level=logging.WARNING)
    except (ConnectionError, TimeoutError, RuntimeError) as e:
        raise JobError(
            f"cannot start or join Ray{f' at {address}' if address else ''}: "
            f"{str(e).splitlines()[0] if str(e) else type(e).__name__}; nothing was run"
        ) from e
    _SESSION["address"] = address
    return ray


def shutdown() -> None:
    """End the session this module started (a caller's own session is left alone)."""
    if "address" in _SESSION:
        import ray

        ray.shutdown()
        _SESSION.clear()


def get(ref, job: str, done: int, total: int) -> Any:
    """``ray.get(ref)``: a task's own exception re-raised as it is, a lost worker or node
    as :class:`~vreact.jobs.util.JobError`."""
    import ray

    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as e:
        cause = getattr(e, "cause", None)
        if isinstance(cause, BaseException):
            raise cause from None
        raise
    except (
        ray.exceptions.WorkerCrashedError,
        ray.exceptions.NodeDiedError,
        ray.exceptions.ObjectLostError,
        ray.exceptions.RaySystemError,
        ray.exceptions.ActorDiedError,
    ) as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise JobError(
            f"a Ray task of `{job}` was lost ({type(e).__name__}: {first}) after {done} of "
            f"{total} tasks; {RESUME}"
        ) from e
