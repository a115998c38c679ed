"""The job engine shared by every parallel job (evaluate, generate, the sampler's
rollouts, experiment cells and retrain steps, calibrate): :mod:`~vreact.jobs.engine`
(tasks, workers, the ``process`` and ``ray`` backends), :mod:`~vreact.jobs.rundir` (the one
run-directory type: config, lock, code version, journal), :mod:`~vreact.jobs.version`
(code version, episode seeds, config differences), :mod:`~vreact.jobs.ray_backend` and
small helpers (:mod:`~vreact.jobs.util`). Each job keeps only its own task function."""

from vreact.jobs.engine import (
    BACKENDS,
    CRITICAL,
    Job,
    JobError,
    Pool,
    check_backend,
    run_journaled,
    run_tasks,
)
from vreact.jobs.ray_backend import import_ray
from vreact.jobs.rundir import NOT_CONFIG, ForeignRecordError, RunDir
from vreact.jobs.util import (
    check_int,
    exclusive_lock,
    jsonable,
    one_torch_thread,
    progress,
    read_json_dict,
    take,
    watch_parent,
    write_json,
)
from vreact.jobs.version import code_version, config_diff, episode_seeds, version_key

__all__ = [
    "BACKENDS",
    "CRITICAL",
    "NOT_CONFIG",
    "ForeignRecordError",
    "Job",
    "JobError",
    "Pool",
    "RunDir",
    "check_backend",
    "check_int",
    "code_version",
    "config_diff",
    "episode_seeds",
    "exclusive_lock",
    "import_ray",
    "jsonable",
    "one_torch_thread",
    "progress",
    "read_json_dict",
    "run_journaled",
    "run_tasks",
    "take",
    "version_key",
    "watch_parent",
    "write_json",
]
