"""Per-throw facts of the throw table that no agent changes: the free-flight difficulty and
whether the drone could physically catch the throw at all.

For throw ``i`` of a split of the canonical throw table (:mod:`vreact.task.table`), the
drone-free flight (:mod:`vreact.task.freeflight`) gives

- ``collisions`` / ``difficulty``: contacts with anything but the floor before the flight
  ends (floor, rest or the 50 steps), so easy / medium / difficult is the same for every
  agent (the paper's count, made in each agent's own episode, depends on the agent);
- ``reachable``, ``first_reachable_step``, ``reach_gap_m``: the *physical ceiling*. The
  drone starts at rest, holds still for the passive frames, then accelerates by at most
  ``MAX_ACCELERATION`` per axis; after ``tau`` s of motion its centre can be anywhere within
  ``R = 0.5 a tau^2`` of the start on each axis (bang-bang per axis). The throw is
  reachable when at some control step before the object touches the floor (and before the
  flight ends) some such drone position has the object's centre inside the basket's volume
  (|dx|, |dy| <= 0.14 m, dz in [0.07, 0.27] m above the drone's centre). The room's
  furniture and walls, the speed cap (40 m/s; 25 sqrt(3) m/s^2 x 0.96 s = 41.6 m/s, so it
  can bind only on an exact diagonal in the last steps) and the camera are ignored, so this
  is an upper bound on any agent's success. ``reach_gap_m`` is the smallest amount by
  which the catch box misses the reachable box over those steps (0: reachable; None: the
  object lands before the drone may move).

Throw ``i`` is always the same row of the table, so the facts do not depend on how they are
computed (in this process, on ``workers`` processes, as Ray tasks). With ``out`` the run
directory keeps one line per finished throw in ``throws.jsonl``; a rerun resumes there, and
``throw_facts.json`` holds the summary.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vreact.errors import UsageError
from vreact.jobs import ForeignRecordError, Job, RunDir, check_backend, run_journaled, write_json
from vreact.task import rules
from vreact.task.freeflight import FreeFlight, free_flight
from vreact.task.splits import SPLITS
from vreact.task.table import canonical_table
from vreact.world.drone import BASKET_HEIGHT, BASKET_INNER_HALF, DRONE_HALF, MAX_ACCELERATION
from vreact.world.mujoco_world import MujocoWorld

JOURNAL = "throws.jsonl"  # one line per finished throw (in the run directory)
SUMMARY = "throw_facts.json"
# the catch volume relative to the drone's centre (m): |dx|, |dy| <= half; dz in [lo, hi]
CATCH_HALF = BASKET_INNER_HALF
CATCH_Z = (DRONE_HALF[2], DRONE_HALF[2] + BASKET_HEIGHT)


@dataclass(frozen=True)
class ThrowFacts:
    throw_id: int
    category: str
    collisions: int  # in the drone-free flight, until it ends
    difficulty: str  # easy / medium / difficult from collisions
    end: str  # floor, rest or timeout
    end_step: int  # control step in which the free flight ends
    landing: int  # control step of the first floor contact (51: none)
    reachable: bool  # the physical ceiling: some drone could catch it (see module docstring)
    first_reachable_step: int  # earliest such control step (-1: none)
    reach_gap_m: float | None  # m, closest the catch box comes to the reachable box (0: in)


def reach_gap(rel: np.ndarray, reach: float) -> float:
    """How far (m; <= 0: reachable) the object at ``rel`` (m, drone-start frame) is from any
    catch by a drone whose centre can be anywhere in the cube of half-width ``reach``: the
    largest per-axis gap between the positions the catch needs and those the drone has."""
    gx = abs(rel[0]) - CATCH_HALF - reach
    gy = abs(rel[1]) - CATCH_HALF - reach
    # the drone's z must lie in [z - hi, z - lo]; the gap to [-reach, reach]
    zlo, zhi = rel[2] - CATCH_Z[1], rel[2] - CATCH_Z[0]
    gz = max(zlo - reach, -reach - zhi)
    return float(max(gx, gy, gz))


def facts_of(throw_id: int, category: str, flight: FreeFlight, dt: float) -> ThrowFacts:
    """The facts of one throw from its free flight (control timestep ``dt`` s)."""
    first, best = -1, np.inf
    last = min(flight.end_step, flight.landing - 1)
    for k in range(rules.N_PASSIVE_FRAMES, last + 1):
        tau = (k - (rules.N_PASSIVE_FRAMES - 1)) * dt
        gap = reach_gap(flight.trajectory[k], 0.5 * MAX_ACCELERATION * tau * tau)
        best = min(best, gap)
        if gap <= 0 and first < 0:
            first = k
    return ThrowFacts(
        throw_id=int(throw_id),
        category=category,
        collisions=flight.collisions,
        difficulty=flight.difficulty,
        end=flight.end,
        end_step=flight.end_step,
        landing=flight.landing,
        reachable=first >= 0,
        first_reachable_step=first,
        reach_gap_m=max(0.0, float(best)) if np.isfinite(best) else None,
    )


class FreeFlyer:
    """The job's worker: one physics-only world."""

    def __init__(self, launch_tau: float | None = None) -> None:
        self.world = MujocoWorld(launch_tau=launch_tau)
        self.table = canonical_table()

    def run(self, throw_id: int) -> dict:
        throw = self.table.throw(throw_id)
        flight = free_flight(self.world, throw)
        return asdict(facts_of(throw_id, throw.category, flight, self.world.control_timestep))

    def close(self) -> None:
        self.world.close()


def summarize(facts: list[ThrowFacts], **meta) -> dict:
    n = len(facts)
    diff = Counter(f.difficulty for f in facts)
    per_cat: dict[str, list[ThrowFacts]] = {}
    for f in facts:
        per_cat.setdefault(f.category, []).append(f)
    return {
        **meta,
        "throws": n,
        "difficulty_share": {k: diff.get(k, 0) / n for k in rules.DIFFICULTIES},
        "reachable_share": sum(f.reachable for f in facts) / n,
        "end_share": {k: v / n for k, v in sorted(Counter(f.end for f in facts).items())},
        "per_category_reachable": {
            c: sum(f.reachable for f in v) / len(v) for c, v in sorted(per_cat.items())
        },
    }


def throw_facts(
    split: str = "test",
    throws: int | None = None,
    *,
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
    out: str | Path | None = None,
    progress: bool = True,
) -> tuple[list[ThrowFacts], dict]:
    """The facts of the first ``throws`` throws of ``split`` (None: all of them) and their
    summary; with ``out``, resumable there."""
    check_backend(backend, ray_address, connect=True)
    ids = [int(i) for i in canonical_table().split_ids(split)]
    if throws is not None:
        ids = ids[:throws]
    run = None
    if out is not None:
        config = {"split": split, "throws": len(ids)}
        run = RunDir(out, config, job="vreact throw-facts", what="throw facts", journal=JOURNAL)
        run.check()
    wanted = set(ids)

    def key(rec: dict) -> int:
        i = rec.get("throw_id")
        if not isinstance(i, int) or not set(ThrowFacts.__dataclass_fields__) <= set(rec):
            raise ValueError("not a throw-facts record")
        if i not in wanted:
            raise ForeignRecordError(f"is throw {i}, not one of the configured throws")
        return i

    job = Job(f"throw facts {split}", FreeFlyer, None)
    records = run_journaled(
        job,
        ids,
        int,
        key,
        run,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        progress=progress,
    )
    facts = [ThrowFacts(**records[i]) for i in ids]
    s = summarize(facts, split=split)
    if out is not None:
        write_json(Path(out) / SUMMARY, s)
    return facts, s


def main(cfg: dict) -> dict:
    """``vreact throw-facts``: cfg keys split, throws (None: the whole split), out, workers,
    backend, ray_address."""
    from vreact import checks
    from vreact.configs import from_dict
    from vreact.task.configs import ThrowFactsConfig

    c = from_dict(ThrowFactsConfig, cfg, "throw-facts")
    split = c.split
    if split not in SPLITS:
        raise UsageError(f"--split {split!r} is not a split; use one of {', '.join(SPLITS)}")
    n = c.throws
    if n is not None:
        n = checks.count(n, "--throws", hi=len(canonical_table().split_ids(split)))
    out = checks.out_dir(c.out, create=False) if c.out else None
    _, s = throw_facts(
        split,
        n,
        workers=checks.workers(c.workers),
        backend=c.backend,
        ray_address=c.ray_address,
        out=out,
    )
    d = s["difficulty_share"]
    print(
        f"{split}: {s['throws']} throws; free-flight difficulty "
        + " / ".join(f"{k} {100 * d[k]:.1f}%" for k in rules.DIFFICULTIES)
        + f"; physically reachable {100 * s['reachable_share']:.1f}%"
    )
    return s
