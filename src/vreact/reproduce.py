"""``vreact reproduce``: every result of the report, from nothing, at the current code.

One command runs the whole pipeline into one directory ``OUT``:

1. **data**: the training recordings (mixed behaviour policy, the camera's angular offset)
   and the validation recordings the trainers select their checkpoints on;
2. **models**: the forecaster, the CPP baseline and its Kalman-filter statistics, the
   learned action sampler (against the new forecaster), the model-free policy;
3. **throw facts**: per-throw free-flight difficulty and physical ceiling of the val and
   test throws (:mod:`vreact.task.throwfacts`);
4. **experiments**: every experiment of the catalogue (:data:`vreact.experiments.EXPERIMENTS`)
   with the new models, the ones the paper retrains (mobility, noise, unseen) with
   ``--retrain``; the forecast-error experiment records its own test recordings;
5. **report**: the page from the experiments' records.

Each step is one ``vreact`` command (``--plan`` prints them, with the time each took here),
run as its own process; each of those commands resumes when rerun, and ``OUT/reproduce.jsonl``
journals the steps that finished, so rerunning ``vreact reproduce`` after a kill skips
the finished steps and resumes the one in flight. A step's recorded time counts every
invocation it took: while a step runs, ``OUT/reproduce_clock.json`` holds its time so far
(rewritten every :data:`CLOCK_S` seconds), and the invocation that finishes it adds that
time of the killed ones to its own (``seconds``; ``seconds_last`` is the last invocation's,
``runs`` how many there were). Every path a step uses is inside
``OUT`` (as given: with a relative ``--out`` the steps get relative paths), so a copy of
``OUT`` continues on another machine, run from the same place relative to it.
``--snapshot DIR`` writes what ``OUT`` has finished as compact records that can be
committed, and ``--restore DIR`` makes a new ``OUT`` of them (both run nothing;
:mod:`vreact.report.snapshot`): a reproduction longer than a machine lasts goes on
elsewhere (rerun without the flag), its step times still counting every invocation.
``--models shipped`` leaves out the data and model steps: the experiments then evaluate the
shipped models (checkpoints/, each with the command that made it), and the retrained
experiments take the published retrained models of a checkout (``models/retrained``,
``vreact experiment --retrain --published``), training per condition only the ones not
published (an installed package has none: it trains them all). ``--only STEP [STEP ...]``
runs a subset (patterns like ``exp-*``), in pipeline order; a step whose inputs are missing
says which step makes them.
"""

from __future__ import annotations

import fnmatch
import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from vreact.configs import PRESET_NAMES, arg, backend_arg, ray_address_arg
from vreact.errors import UsageError
from vreact.jobs import ForeignRecordError, RunDir, write_json
from vreact.log import note


@dataclass(frozen=True)
class ReproduceConfig:
    """the whole pipeline: data, models, every experiment, the report (resumable)

    Runs every step of the reproduction into --out, one vreact command per step (--plan
    prints them with the time each takes here); rerun to resume after a kill."""

    out: str = arg(help="directory of the whole reproduction")
    preset: str = arg("cpu", choices=PRESET_NAMES)
    models: str = arg(
        "train",
        "train: every model from nothing (data, forecaster, CPP and its Kalman statistics, "
        "sampler, model-free); shipped: the experiments use checkpoints/ (the retrained "
        "experiments still retrain theirs)",
        choices=("train", "shipped"),
    )
    only: list[str] | None = arg(None, "steps or patterns (e.g. exp-*)", nargs="+", metavar="STEP")
    plan: bool = arg(False, "print the steps, their commands and times; run nothing")
    verbose: bool = arg(False, "--plan: where each time estimate comes from")
    workers: int | None = arg(None, "workers of the parallel steps (default: each command's)")
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()
    snapshot: str | None = arg(
        None,
        "write the compact records of what --out has finished into this folder (a few MB, "
        "to commit) and run nothing; safe while the reproduction runs",
        metavar="DIR",
    )
    restore: str | None = arg(
        None,
        "make a new --out from a snapshot (--snapshot) and run nothing; then rerun without "
        "it, at the code version that made the snapshot, to go on",
        metavar="DIR",
    )


JOURNAL = "reproduce.jsonl"  # one line per finished step
CLOCK = "reproduce_clock.json"  # the step in flight and its time so far, over invocations
CLOCK_S = 15.0  # seconds between two writes of CLOCK (what a kill can lose of a step's time)
PRESETS = PRESET_NAMES
MODEL_SOURCES = ("train", "shipped")
MODEL_STEPS = ("data-train", "data-val", "forecaster", "cpp", "kf", "sampler", "modelfree")
# experiments the paper retrains under each condition (`vreact experiment NAME --retrain`)
RETRAINED = ("mobility", "noise", "unseen")
# minutes per step here (2 workers): the page's regeneration; RETRAINING: retraining them
REGENERATION = "results/experiments/reproduce.jsonl (the page's regeneration, 2 workers)"
MEASURED = {"throw-facts-val": 1.2, "throw-facts-test": 1.3, "exp-main": 74.0}
MEASURED |= {"exp-category": 0.6, "exp-difficulty": 0.0, "exp-mobility": 3.8}
MEASURED |= {"exp-noise": 2.8, "exp-unseen": 1.1, "exp-camera": 1.1, "exp-horizon": 1.7}
MEASURED |= {"exp-forecast-error": 0.4, "exp-beyond": 0.9, "exp-beyond-horizon": 2.4}
MEASURED |= {"exp-beyond-n": 2.2, "exp-beyond-fresh": 1.0, "exp-beyond-latency": 1.8}
MEASURED["exp-beyond-camera-rate"] = 1.1
RETRAINING = {"mobility": 40.0, "noise": 180.0, "unseen": 35.0}  # docs/scaling.md


@dataclass(frozen=True)
class Step:
    """One step of the pipeline: a ``vreact`` command line (``argv``) or a Python function
    (``fn``, for what has no command of its own), the steps whose outputs it reads, and
    how long it took here (2 cores, process backend, the cpu preset)."""

    name: str
    what: str
    minutes: float  # measured here (see ``basis``)
    basis: str  # where the estimate comes from
    needs: tuple[str, ...] = ()
    argv: tuple[str, ...] = ()
    fn: Callable[[], None] | None = None
    makes: tuple[str, ...] = field(default=())  # paths (inside OUT) the step writes

    def command(self) -> str:
        if self.argv:
            return "vreact " + " ".join(self.argv)
        return f"(python) {self.what}"


def _kf_step(cpp: Path, data: Path) -> Callable[[], None]:
    def run() -> None:
        from vreact.agents.learned import KF_STATS
        from vreact.data.kf_stats import kf_statistics

        if not (cpp / "forecaster.json").is_file():
            raise UsageError(f"no CPP run at {cpp}: run the step 'cpp' first")
        stats = kf_statistics(str(data))
        stats["data"] = str(data.name)  # relative to the run: records travel
        write_json(cpp / KF_STATS, stats)

    return run


def pipeline(out: Path, preset: str, parallel: list[str], models: str = "train") -> list[Step]:
    """The steps of ``vreact reproduce --preset PRESET --out OUT`` in order; ``parallel``:
    the ``--workers`` / ``--backend`` / ``--ray-address`` flags the parallel commands take;
    ``models``: ``train`` (the model steps first) or ``shipped`` (no model steps: the
    experiments read checkpoints/)."""
    from vreact.experiments import EXPERIMENTS

    d, m = out / "data", out / "models"
    fc, cpp, smp, mf = m / "forecaster", m / "cpp", m / "sampler", m / "modelfree"
    pre = ("--preset", preset)
    if models not in MODEL_SOURCES:
        raise UsageError(f"--models {models!r}: use one of {', '.join(MODEL_SOURCES)}")
    shipped = models == "shipped"
    model_flags = ("--forecaster", str(fc), "--cpp", str(cpp), "--sampler-run", str(smp))
    model_flags = () if shipped else model_flags + ("--model", str(mf))
    w = tuple(parallel)
    steps = [
        Step(
            "data-train",
            "training recordings (2,000 train throws, mixed policy, 12 deg camera offset)",
            4.0,
            "checkpoints/README.md: 2.5-5 min on 2 workers",
            argv=("generate", "--split", "train", "--episodes", "2000")
            + ("--camera-offset-deg", "12", "--out", str(d / "train"), *w),
            makes=(str(d / "train"),),
        ),
        Step(
            "data-val",
            "validation recordings (300 val throws) for checkpoint selection",
            0.6,
            "scaled from data-train (300 / 2,000 episodes)",
            argv=("generate", "--split", "val", "--episodes", "300", "--out", str(d / "val"), *w),
            makes=(str(d / "val"),),
        ),
        Step(
            "forecaster",
            "the forecaster (cpu preset recipe)",
            17.0,
            "checkpoints/README.md: 16 min; docs/scaling.md: 16-19 min",
            needs=("data-train", "data-val"),
            argv=("train", "forecaster", "--data", str(d / "train"), "--val-data", str(d / "val"))
            + (*pre, "--out", str(fc)),
            makes=(str(fc),),
        ),
        Step(
            "cpp",
            "the CPP baseline (position heads only)",
            16.0,
            "checkpoints/README.md: 16 min",
            needs=("data-train", "data-val"),
            argv=("train", "forecaster", "--data", str(d / "train"), "--val-data", str(d / "val"))
            + (*pre, "--heads", "position", "--out", str(cpp)),
            makes=(str(cpp),),
        ),
        Step(
            "kf",
            "the cpp-kf filter's statistics from the training recordings (cpp/kf.json)",
            0.2,
            "reads the 2,000 recorded trajectories",
            needs=("cpp", "data-train"),
            fn=_kf_step(cpp, d / "train"),
            makes=(str(cpp / "kf.json"),),
        ),
        Step(
            "sampler",
            "the learned action sampler, against the new forecaster",
            8.0,
            "checkpoints/README.md: 7.4 min; docs/scaling.md: 7.4-10 min",
            needs=("forecaster",),
            argv=("train", "sampler", "--forecaster", str(fc), *pre, "--out", str(smp), *w),
            makes=(str(smp),),
        ),
        Step(
            "modelfree",
            "the model-free A2C policy (150,000 timesteps)",
            57.0,
            "docs/scaling.md: 57 min",
            argv=("train", "modelfree", "--algo", "a2c", *pre, "--total-timesteps", "150000")
            + ("--out", str(mf)),
            makes=(str(mf),),
        ),
    ]
    if shipped:
        steps = [s for s in steps if s.name not in MODEL_STEPS]
    for split in ("val", "test"):
        steps.append(
            Step(
                f"throw-facts-{split}",
                f"free-flight difficulty and physical ceiling of the 5,000 {split} throws",
                MEASURED[f"throw-facts-{split}"],
                REGENERATION,
                argv=("throw-facts", "--split", split, "--out", str(out / "throws" / split), *w),
                makes=(str(out / "throws" / split),),
            )
        )
    published = published_models() if shipped else None
    for name in EXPERIMENTS:
        flags = ("--retrain",) if name in RETRAINED else ()
        if flags and published is not None:  # the published retrained models, not retraining
            flags += ("--published", _shown(published))
        steps.append(
            Step(
                f"exp-{name}",
                f"experiment {name}" + (" (retrained per condition)" if flags else ""),
                RETRAINING[name]
                if flags and published is None
                else MEASURED.get(f"exp-{name}", 10.0),
                "docs/scaling.md (retraining its models)"
                if flags and published is None
                else (REGENERATION if f"exp-{name}" in MEASURED else "a guess"),
                needs=() if shipped else ("forecaster", "cpp", "kf", "sampler", "modelfree"),
                argv=("experiment", name, *pre, "--out", str(out / "experiments"), *model_flags)
                + flags
                + w,
            )
        )
    steps.append(
        Step(
            "report",
            "the report page from the experiments' records",
            0.5,
            "renders records, plots",
            needs=tuple(f"exp-{n}" for n in EXPERIMENTS),
            argv=("report", str(out / "experiments"), "--out", str(out / "results.md")),
        )
    )
    return steps


def published_models() -> Path | None:
    """The checkout's published retrained models (``models/retrained``: models/README.md),
    or None (an installed package has none: its retrained experiments train theirs)."""
    import vreact

    path = Path(vreact.__file__).resolve().parents[2] / "models" / "retrained"
    return path if path.is_dir() else None


def _shown(path: Path) -> str:
    """``path`` relative to the current directory where it lies below it (a step's command
    line holds no machine path then), else as it is."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def select(steps: list[Step], only: list[str] | None) -> list[Step]:
    """The steps named by ``only`` (names or fnmatch patterns; None: all), in order."""
    if not only:
        return steps
    names = [s.name for s in steps]
    for pat in only:
        if not fnmatch.filter(names, pat):
            raise UsageError(f"--only {pat!r} matches no step; the steps: {', '.join(names)}")
    return [s for s in steps if any(fnmatch.fnmatch(s.name, p) for p in only)]


def format_plan(steps: list[Step], done: dict[str, dict]) -> str:
    """The plan: each step, its command, its estimated (or, when finished, measured) time."""
    lines, total = [], 0.0
    for s in steps:
        rec = done.get(s.name)
        if rec is not None:
            t = f"done in {rec['seconds'] / 60:.1f} min"
            if rec.get("runs", 1) > 1:
                t += f" ({rec['runs']} runs)"
        else:
            t = f"~{s.minutes:g} min"
            total += s.minutes
        lines.append(f"{s.name:<22} {t:<18} {s.what}")
        lines.append(f"{'':<22} {s.command()}")
    lines.append(f"left: ~{total / 60:.1f} h here (2 cores; sources: --plan --verbose)")
    return "\n".join(lines)


class StepClock:
    """Times one step over every invocation that works on it (see the module docstring).

    ``with StepClock(out, name) as clock:`` carries the time that ``OUT/CLOCK`` holds for
    ``name`` (killed invocations), rewrites it every :data:`CLOCK_S` seconds while the step
    runs, and on leaving writes the time so far (a failed step's too: its finished work is
    kept and resumed). :meth:`record` is the journal record of the finished step."""

    def __init__(self, out: Path, step: str):
        self.path, self.step = out / CLOCK, step
        self.carried, self.runs = 0.0, 1
        try:
            held = json.loads(self.path.read_text())
        except (OSError, ValueError):
            held = None  # none, or torn by a kill mid-write: the time before is lost, no more
        if isinstance(held, dict) and held.get("step") == step:
            try:
                self.carried, self.runs = float(held["seconds"]), int(held["runs"]) + 1
            except (KeyError, TypeError, ValueError):
                self.carried, self.runs = 0.0, 1  # not this file's shape: start the count over
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, daemon=True)

    def _now(self) -> float:
        return time.perf_counter() - self.t0

    def _write(self) -> None:
        rec = {"step": self.step, "seconds": round(self.carried + self._now(), 1)}
        write_json(self.path, rec | {"runs": self.runs})

    def _tick(self) -> None:
        while not self._stop.wait(CLOCK_S):
            self._write()

    def __enter__(self) -> StepClock:
        self.t0 = time.perf_counter()
        self._write()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._write()

    def record(self) -> dict:
        """``{step, seconds (all invocations), seconds_last, runs}``."""
        last = self._now()
        return {
            "step": self.step,
            "seconds": round(self.carried + last, 1),
            "seconds_last": round(last, 1),
            "runs": self.runs,
        }


def _run_argv(argv: tuple[str, ...]) -> None:
    """Run one ``vreact`` command in its own process (as a user would type it: a fresh
    interpreter per step, its memory returned when it ends)."""
    rc = subprocess.run([sys.executable, "-m", "vreact.cli", *argv], check=False).returncode
    if rc:
        raise UsageError(f"step failed (exit {rc}): vreact {' '.join(argv)}")


def reproduce(
    out: str | Path,
    preset: str = "cpu",
    *,
    models: str = "train",
    only: list[str] | None = None,
    plan: bool = False,
    verbose: bool = False,
    workers: int | None = None,
    backend: str = "process",
    ray_address: str | None = None,
) -> dict[str, dict]:
    """Run (or with ``plan``, print) the pipeline into ``out``; the finished steps' records."""
    if preset not in PRESETS:
        raise UsageError(f"--preset {preset!r}: use one of {', '.join(PRESETS)}")
    if verbose and not plan:  # it changes only what --plan prints; alone it would start hours
        raise UsageError("--verbose applies to --plan (the estimates' sources); add --plan")
    out = Path(out)
    parallel = ["--workers", str(workers)] if workers else []
    if backend != "process":
        parallel += ["--backend", backend]
    if ray_address:
        parallel += ["--ray-address", ray_address]
    steps = pipeline(out, preset, parallel, models)
    chosen = select(steps, only)
    run = RunDir(
        out,
        {"preset": preset, "models": models},
        job="vreact reproduce",
        what="a reproduction",
        config_file="reproduce_config.json",
        journal=JOURNAL,
    )
    names = {s.name for s in steps}

    def key(rec: dict) -> str:
        if rec.get("step") not in names:
            raise ForeignRecordError(f"is step {rec.get('step')!r}, not one of this pipeline")
        return rec["step"]

    if plan:
        done = {r["step"]: r for r in run.load_journal(key)} if out.is_dir() else {}
        text = format_plan(chosen, done)
        if verbose:
            text += "\n" + "\n".join(f"{s.name}: {s.basis}" for s in chosen)
        print(text)
        return done
    run.check()
    with run.open():
        done = {r["step"]: r for r in run.load_journal(key)}
        for s in chosen:
            if s.name in done:
                note(f"[reproduce] {s.name}: done ({done[s.name]['seconds'] / 60:.1f} min)")
                continue
            missing = [n for n in s.needs if n not in done and n not in {c.name for c in chosen}]
            if missing:
                raise UsageError(
                    f"step {s.name} needs {', '.join(missing)} first: run `vreact reproduce "
                    f"--out {out} --only {' '.join(missing)}` (or without --only)"
                )
            note(f"[reproduce] {s.name}: {s.command()}")
            with StepClock(out, s.name) as clock:
                if s.argv:
                    _run_argv(s.argv)
                else:
                    assert s.fn is not None
                    s.fn()
                rec = clock.record()
            run.append(rec)
            clock.path.unlink(missing_ok=True)
            done[s.name] = rec
    write_json(out / "reproduce.json", {"preset": preset, "models": models, "steps": done})
    return done


def main(cfg: dict) -> dict:
    """``vreact reproduce``: cfg keys out, preset, models, only, plan, verbose, workers, backend,
    ray_address, snapshot, restore."""
    from vreact import checks
    from vreact.configs import from_dict

    c = from_dict(ReproduceConfig, cfg, "reproduce")
    if c.snapshot and c.restore:
        raise UsageError(
            "--snapshot and --restore go one at a time: snapshot on the old machine, "
            "restore on the new one"
        )
    if c.snapshot:
        from vreact.report.snapshot import snapshot

        if c.plan or c.only:
            raise UsageError("--snapshot runs nothing: drop --plan and --only")
        snapshot(checks.out_dir(c.out, create=False), c.snapshot)
        return {}
    if c.restore:
        if c.plan or c.only:
            raise UsageError("--restore runs nothing: drop --plan and --only")
        from vreact.report.snapshot import restore_and_tell

        restore_and_tell(c.restore, checks.out_dir(c.out, create=False))
        return {}
    workers = checks.workers(c.workers) if c.workers is not None else None
    return reproduce(
        checks.out_dir(c.out, create=False),
        c.preset,
        models=c.models,
        only=c.only,
        plan=c.plan,
        verbose=c.verbose,
        workers=workers,
        backend=c.backend,
        ray_address=c.ray_address,
    )
