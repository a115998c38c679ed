"""The configs of the task jobs ``vreact calibrate``, ``vreact scenes`` and ``vreact
throws`` (fields, help and defaults: the command line is generated from them, see
:mod:`vreact.configs`)."""

from __future__ import annotations

from dataclasses import dataclass

from vreact.configs import arg, backend_arg, ray_address_arg
from vreact.task.splits import SPLITS


@dataclass(frozen=True)
class CalibrateConfig:
    """collision shares and reachability with a still drone"""

    split: str = arg("val", choices=SPLITS)
    throws: int = arg(1000)
    seed: int = arg(0)
    launch_tau: float | None = arg(None, "launcher force duration (s; default: the env's)")
    out: str | None = arg(None, "directory for calibration.json (resumable)")
    workers: int = arg(1, "parallel throws (1: in-process)")
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()

    def __post_init__(self) -> None:
        from vreact import checks
        from vreact.errors import UsageError
        from vreact.task.splits import run_counts

        if self.split not in SPLITS:
            raise UsageError(
                f"--split {self.split!r} is not a split; use one of {', '.join(SPLITS)}"
            )
        run_counts(self.split, self.throws, 1, 1, self.seed, "--throws")
        if self.launch_tau is not None:
            checks.number(self.launch_tau, "--launch-tau", 0, 1, lo_open=True, unit="s")
        checks.workers(self.workers)


@dataclass(frozen=True)
class ScenesConfig:
    """print the 30 rooms (size, furniture) or render previews"""

    render: str | None = arg(None, "write a PNG preview of each room here", metavar="DIR")


@dataclass(frozen=True)
class ThrowsConfig:
    """write the canonical throw table (30K throws, parquet)

    Write the throw table: 20K train / 5K val / 5K test throws (ids 0-19999, 20000-24999,
    25000-29999), uniform over the 20 categories, plus the unseen-category split (column
    unseen_split). Deterministic from --seed (0: the canonical table)."""

    out: str = arg(help="parquet file to write")
    seed: int | None = arg(None, "default: the canonical table's (0)")


@dataclass(frozen=True)
class ThrowFactsConfig:
    """per-throw free-flight difficulty and physical ceiling of a split's throws

    For every throw of the split (the canonical throw table), its flight with no drone in
    the room: the collisions before it ends (the per-throw difficulty, the same for every
    agent) and whether the drone's acceleration limit lets any drone catch it in time (the
    physical ceiling). Resumable in --out (throws.jsonl, throw_facts.json)."""

    split: str = arg("test", choices=SPLITS)
    throws: int | None = arg(None, "the first K throws of the split (default: all)")
    out: str | None = arg(None, "run directory (throws.jsonl, throw_facts.json; resumable)")
    workers: int = arg(1, "parallel throws (1: in-process)")
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()
