"""Throw-model calibration: collision shares and reachability with the drone holding still.

Runs throws on the physics alone (no rendering), with the same rules as the environment,
and reports (a) the share of throws with 0 / 1 / >1 collisions before the episode ends,
(b) the share of trajectories that pass within reach of the drone (given its acceleration
limit and the 3 passive frames), and flight statistics per category.

Throw ``i`` is the ``i``-th draw of ``np.random.default_rng(seed)`` (drawn in order here),
so the outcomes do not depend on how the throws are run: in this process, on ``workers``
processes or as Ray tasks (the job engine, :mod:`vreact.jobs.engine`). With ``out``, the
run directory (:class:`vreact.jobs.RunDir`) keeps one line per finished throw in
``throws.jsonl``; a rerun resumes there.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vreact.jobs import (
    ForeignRecordError,
    Job,
    RunDir,
    check_backend,
    jsonable,
    run_journaled,
    write_json,
)
from vreact.log import note
from vreact.task import rules
from vreact.task.configs import CalibrateConfig
from vreact.task.throws import sample_throw
from vreact.world.drone import BASKET_HEIGHT, DRONE_HALF, MAX_ACCELERATION
from vreact.world.launcher import LAUNCH_IMPULSE_DURATION
from vreact.world.mujoco_world import MujocoWorld

# Height of the basket's centre above the drone's centre (m): where the object must be.
BASKET_CENTRE = DRONE_HALF[2] + BASKET_HEIGHT / 2
JOURNAL = "throws.jsonl"  # one line per finished throw (in the run directory)


@dataclass
class ThrowOutcome:
    category: str
    scene: int
    collisions: int
    termination_reason: str  # caught | floor | rest | timeout
    steps: int
    reachable: bool
    min_reach_margin: float  # m: min over steps of (distance to target - reachable distance)
    speed: float  # m/s, mean object speed along the trajectory


def reach_margin(rel: np.ndarray, t: float, max_acceleration: float) -> float:
    """How far (m, > 0: out of reach) the target ``rel`` is from what the drone can cover in
    ``t`` s from rest: ``0.5 * a * t^2`` along a straight line with ``a`` the per-axis limit
    (conservative: along a diagonal the drone can accelerate up to sqrt(3) times more)."""
    reach = 0.5 * max_acceleration * max(t, 0.0) ** 2
    return float(np.linalg.norm(rel) - reach)


def run_throw(
    world: MujocoWorld, throw, max_acceleration: float = MAX_ACCELERATION
) -> ThrowOutcome:
    world.reset(throw)
    tracker = rules.EpisodeTracker()
    best = np.inf
    speeds = []
    offset = np.array([0.0, 0.0, BASKET_CENTRE])
    dt = world.control_timestep
    while True:
        ev = world.step(np.zeros(3))
        p = world.object_position()
        v = world.object_velocity()
        speeds.append(float(np.linalg.norm(v)))
        reason = tracker.update(
            new_hits=ev.new_hits,
            touched_floor=ev.touched_floor,
            rel_object=p - world.drone_position(),
            speed=speeds[-1],
            angular_speed=world.object_angular_speed(),
            entered_basket=ev.entered_basket,
        )
        t_move = (tracker.steps - (rules.N_PASSIVE_FRAMES - 1)) * dt
        if reason != rules.FLOOR:
            best = min(best, reach_margin(p - offset, t_move, max_acceleration))
        if reason is not None:
            break
    return ThrowOutcome(
        throw.category,
        throw.scene,
        tracker.collisions,
        reason,
        tracker.steps,
        bool(best <= 0.0),
        float(best),
        float(np.mean(speeds)),
    )


class Thrower:
    """The calibration's worker: one physics-only world (``spec``: its launch tau)."""

    def __init__(self, launch_tau: float | None):
        self.world = MujocoWorld(launch_tau=launch_tau)

    def run(self, task: tuple) -> dict:
        i, throw = task
        return {"throw": i, **jsonable(asdict(run_throw(self.world, throw)))}

    def close(self) -> None:
        self.world.close()


def calibrate(
    split: str = "test",
    throws: int = 1000,
    seed: int = 0,
    launch_tau: float | None = None,
    progress: bool = True,
    *,
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
    out: str | Path | None = None,
) -> dict:
    """The calibration summary of ``throws`` throws of ``split`` (see the module
    docstring); with ``out``, resumable there."""
    check_backend(backend, ray_address, connect=True)
    tau = LAUNCH_IMPULSE_DURATION if launch_tau is None else launch_tau
    rng = np.random.default_rng(seed)
    todo = [(i, sample_throw(rng, split)) for i in range(throws)]
    run = None
    if out is not None:
        config = {"split": split, "throws": throws, "seed": seed, "launch_tau": tau}
        run = RunDir(out, config, job="vreact calibrate", what="a calibration", journal=JOURNAL)
        run.check()
    job = Job(f"calibrate {split}", Thrower, launch_tau)
    records = run_journaled(
        job,
        todo,
        lambda t: t[0],
        _throw_key(throws),
        run,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        progress=progress,
    )
    outcomes = [
        ThrowOutcome(**{k: v for k, v in records[i].items() if k != "throw"}) for i in range(throws)
    ]
    s = summarize(outcomes, split=split, seed=seed, launch_tau=tau)
    if out is not None:
        write_json(Path(out) / "calibration.json", s)
    return s


def _throw_key(throws: int):
    def key(rec: dict) -> int:
        i = rec["throw"]
        if not isinstance(i, int) or not set(ThrowOutcome.__dataclass_fields__) <= set(rec):
            raise ValueError("not a throw record")
        if not 0 <= i < throws:
            raise ForeignRecordError(f"is throw {i}, outside the configured {throws} throws")
        return i

    return key


def summarize(outcomes: list[ThrowOutcome], **meta) -> dict:
    n = len(outcomes)
    diff = Counter(rules.difficulty(o.collisions) for o in outcomes)
    reasons = Counter(o.termination_reason for o in outcomes)
    per_cat: dict[str, list[ThrowOutcome]] = defaultdict(list)
    for o in outcomes:
        per_cat[o.category].append(o)
    return {
        **meta,
        "throws": n,
        "difficulty_share": {k: diff.get(k, 0) / n for k in rules.DIFFICULTIES},
        "paper_difficulty_share": {"easy": 0.43, "medium": 0.33, "difficult": 0.24},
        "termination_share": {k: v / n for k, v in sorted(reasons.items())},
        "reachable_share": sum(o.reachable for o in outcomes) / n,
        "mean_flight_steps": float(np.mean([o.steps for o in outcomes])),
        "per_category": {
            c: {
                "throws": len(v),
                "reachable": sum(o.reachable for o in v) / len(v),
                "mean_collisions": float(np.mean([o.collisions for o in v])),
                "mean_speed": float(np.mean([o.speed for o in v])),
                "mean_steps": float(np.mean([o.steps for o in v])),
            }
            for c, v in sorted(per_cat.items())
        },
    }


def format_report(s: dict) -> str:
    d, p = s["difficulty_share"], s["paper_difficulty_share"]
    lines = [
        f"split={s['split']} throws={s['throws']} seed={s['seed']} launch_tau={s['launch_tau']} s",
        "collisions  ours    paper",
        *(f"{k:<10} {100 * d[k]:5.1f}%  {100 * p[k]:5.1f}%" for k in rules.DIFFICULTIES),
        f"reachable within the episode: {100 * s['reachable_share']:.1f}%",
        "ends: " + ", ".join(f"{k} {100 * v:.1f}%" for k, v in s["termination_share"].items()),
        f"mean episode length: {s['mean_flight_steps']:.1f} steps",
        "",
        f"{'category':<14}{'reach%':>7}{'coll':>6}{'speed':>7}{'steps':>7}",
    ]
    for c, v in s["per_category"].items():
        lines.append(
            f"{c:<14}{100 * v['reachable']:7.1f}{v['mean_collisions']:6.2f}"
            f"{v['mean_speed']:7.2f}{v['mean_steps']:7.1f}"
        )
    return "\n".join(lines)


def main(cfg: dict | CalibrateConfig) -> dict:
    """``vreact calibrate``: ``cfg`` a :class:`~vreact.task.configs.CalibrateConfig` or a
    dict of its fields (split, throws, seed, launch_tau, out, workers, backend,
    ray_address)."""
    from vreact import checks
    from vreact.configs import from_dict

    c = from_dict(CalibrateConfig, cfg, "calibrate")  # validates the counts
    out = checks.out_dir(c.out, create=False) if c.out else None
    s = calibrate(
        c.split,
        c.throws,
        c.seed,
        c.launch_tau,
        workers=c.workers,
        backend=c.backend,
        ray_address=c.ray_address,
        out=out,
    )
    print(format_report(s))
    if out is not None:
        note(f"wrote {out / 'calibration.json'}")
    return s
