"""The ``vreact`` command line: one subcommand per job; each calls a ``main(cfg)`` that is
also callable from Python with a plain dict or the job's config dataclass.

Every subcommand's options are generated from its job's config dataclass
(:mod:`vreact.configs`): the flag, its help, choices and default live in the dataclass
field, nowhere else. Only the subcommand that runs is built (its config module imported);
the top level (``vreact --help``, ``--version``, the command list) imports none of them, so
it starts at once, on a core install too (its one-line helps are :data:`SUMMARY`, kept equal
to the config classes' by a test).

Exits: 0 done; 2 a user error (one line, ``vreact CMD: error: ...``); 130 interrupted
(Ctrl-C: one line, and for a command that resumes, how to resume); a closed pipe on stdout
(``vreact objects | head``) ends quietly.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable

DESCRIPTION = (
    "vreact: Visual Reaction (learning to play catch with your drone) on MuJoCo. One "
    "subcommand per job; each is also callable from Python as vreact.<module>.main(cfg)."
)
# the top level's one-line help per command (each equals its config class's first
# docstring paragraph, or its spec's help: tests/test_cli.py checks)
SUMMARY = {
    "objects": "print the per-category physics table",
    "scenes": "print the 30 rooms (size, furniture) or render previews",
    "calibrate": "collision shares and reachability with a still drone",
    "throw-facts": "per-throw free-flight difficulty and physical ceiling of a split's throws",
    "demo": "ours-full, ours-uniform, cpp-kf, the oracle and the long-horizon agents "
    "(ours-long, oracle-long) on a few dozen test throws: success table + videos of a catch "
    "and a miss",
    "evaluate": "evaluate an agent on K throws x R repeats (resumable)",
    "view": "watch one agent's episode live in MuJoCo's viewer (pause, step and restart with keys)",
    "table": "markdown results table (method x N) from run directories",
    "compare": "paired comparison of two runs on the throws both ran (difference, interval, test)",
    "benchmark": "an agent on the standard suite (the page's test throws), or the leaderboard",
    "throws": "write the canonical throw table (30K throws, parquet)",
    "generate": "record episodes (frames + states) into HDF5 shards (parallel, resumable)",
    "stats": "per-category dataset statistics (text + PNG plots)",
    "export": "recorded episodes (vreact generate) as a robomimic HDF5 or a LeRobot dataset",
    "train": "train a model: forecaster (or CPP), sampler, modelfree, long-head",
    "evaluate-forecaster": "forecast errors (L2) and a forecast plot",
    "experiment": "run one experiment of the paper (all its evaluation cells, resumable)",
    "report": "Markdown results of every experiment under DIR, beside the paper's numbers",
    "reproduce": "the whole pipeline: data, models, every experiment, the report (resumable)",
}
# commands that pick up where a killed run stopped when run again with the same arguments
RESUMES = ("calibrate", "throw-facts", "evaluate", "generate", "train", "experiment")
RESUMES += ("reproduce",)

# name -> (config classes "module:Class", the job's main "module:function", parser options)
Spec = tuple[tuple[str, ...], str, dict]
COMMANDS: dict[str, Spec] = {
    "objects": (
        ("vreact.configs:NoOptions",),
        "vreact.world.objects:main",
        {"help": "print the per-category physics table"},
    ),
    "scenes": (("vreact.task.configs:ScenesConfig",), "vreact.task.scenes:main", {}),
    "calibrate": (("vreact.task.configs:CalibrateConfig",), "vreact.task.calibrate:main", {}),
    "throw-facts": (
        ("vreact.task.configs:ThrowFactsConfig",),
        "vreact.task.throwfacts:main",
        {},
    ),
    "demo": (("vreact.demo:DemoConfig",), "vreact.demo:main", {}),
    "evaluate": (("vreact.eval.configs:EvaluateConfig",), "vreact.eval.evaluate:main", {}),
    "view": (("vreact.view:ViewConfig",), "vreact.view:main", {}),
    "table": (("vreact.eval.configs:TableConfig",), "vreact.eval.table:main", {}),
    "compare": (("vreact.report.compare:CompareConfig",), "vreact.report.compare:main", {}),
    "benchmark": (
        ("vreact.report.leaderboard:BenchmarkConfig",),
        "vreact.report.leaderboard:main",
        {},
    ),
    "throws": (("vreact.task.configs:ThrowsConfig",), "vreact.task.table:main", {}),
    "generate": (
        ("vreact.data.configs:GenerateConfig",),
        "vreact.data.generate:main",
        {"epilog": "vreact.data.mix:__doc__", "formatter_class": "raw"},
    ),
    "stats": (("vreact.data.configs:StatsConfig",), "vreact.data.stats:main", {}),
    "export": (("vreact.export:ExportConfig",), "vreact.export:main", {}),
    "evaluate-forecaster": (
        ("vreact.eval.configs:EvaluateForecasterConfig",),
        "vreact.eval.forecaster:main",
        {},
    ),
    "experiment": (
        ("vreact.experiments:ExperimentConfig",),
        "vreact.experiments:main",
        {"options": "vreact.experiments:parser_options"},
    ),
    "report": (
        ("vreact.report.results:ReportConfig",),
        "vreact.report.results:main",
        {"options": "vreact.report.results:parser_options"},
    ),
    "reproduce": (("vreact.reproduce:ReproduceConfig",), "vreact.reproduce:main", {}),
}
TRAIN: dict[str, Spec] = {
    "forecaster": (
        ("vreact.train.forecaster:TrainConfig", "vreact.configs:RunOn"),
        "vreact.train.forecaster:main",
        {"help": "the forecaster (or the CPP baseline)"},
    ),
    "sampler": (
        ("vreact.train.sampler:SamplerTrainConfig", "vreact.configs:RolloutsOn"),
        "vreact.train.sampler:main",
        {"help": "the learned action sampler (actor-critic)"},
    ),
    "modelfree": (
        (
            "vreact.modelfree.policy:ModelFreeConfig",
            "vreact.train.modelfree:Progress",
            "vreact.configs:RunOn",
        ),
        "vreact.train.modelfree:main",
        {"help": "the model-free baseline (A2C / PPO, SB3)"},
    ),
    "long-head": (
        ("vreact.train.long_head:LongHeadTrainConfig",),
        "vreact.train.long_head:main",
        {},
    ),
}
TRAIN_HELP = "train a model: forecaster (or CPP), sampler, modelfree, long-head"
ORDER = ("objects", "scenes", "calibrate", "throw-facts", "demo", "evaluate", "view", "table")
ORDER += ("compare",)
ORDER += ("benchmark", "throws")
ORDER += ("generate",)
ORDER += ("stats", "export", "train", "evaluate-forecaster", "experiment", "report")
ORDER += ("reproduce",)


def _load(ref: str):
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def _runner(ref: str) -> Callable:
    def run(args: argparse.Namespace):
        from vreact.configs import settings

        return _load(ref)(settings(vars(args)))

    return run


def _docs(cls: type) -> tuple[str, str | None]:
    """A config class's docstring: its first paragraph (the subcommand's help) and the
    rest (its description)."""
    paras = [" ".join(p.split()) for p in (cls.__doc__ or "").strip().split("\n\n")]
    return paras[0], ("\n\n".join(paras[1:]) or None)


def _add(sub, name: str, spec: Spec) -> None:
    from vreact.configs import add_arguments

    refs, main_ref, opts = spec
    classes = [_load(r) for r in refs]
    help_, description = _docs(classes[0])
    kw = {"help": help_, "description": description or help_}
    opts = dict(opts)
    if "options" in opts:
        kw.update(_load(opts.pop("options"))())
    if opts.get("epilog"):
        kw["epilog"] = _load(opts.pop("epilog"))
    if opts.pop("formatter_class", None) == "raw":
        kw["formatter_class"] = argparse.RawDescriptionHelpFormatter
    kw.update(opts)
    if description is None and "help" in opts:  # e.g. objects: NoOptions says nothing of it
        kw["description"] = opts["help"]
    s = sub.add_parser(name, **kw)
    for cls in classes:
        add_arguments(s, cls)
    s.set_defaults(fn=_runner(main_ref))


def _wanted(argv: list[str]) -> str | None:
    """The subcommand ``argv`` runs (None: none named, e.g. ``vreact --help``)."""
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first in COMMANDS or first == "train" else None


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose errors are one line (``vreact CMD: error: ...`` and where
    to read the options) instead of the whole usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}; see `{self.prog} --help`\n")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``vreact`` parser; with ``argv`` only the subcommand it runs is built in full
    (the others are listed), without: every subcommand."""
    wanted = None if argv is None else _wanted(argv)
    p = _Parser(prog="vreact", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"vreact {_version()}")
    quiet = "warnings only (any command; also after it)"
    p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help=quiet)
    loud = "details too (any command; also after it)"
    p.add_argument("-v", action="store_true", default=argparse.SUPPRESS, help=loud)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in ORDER:
        if argv is not None and name != wanted:  # listed, not built: nothing imported
            sub.add_parser(name, help=SUMMARY[name])
        elif name == "train":
            s = sub.add_parser("train", help=TRAIN_HELP, description=TRAIN_HELP)
            tsub = s.add_subparsers(dest="what", required=True)
            for what, spec in TRAIN.items():
                _add(tsub, what, spec)
        else:
            _add(sub, name, COMMANDS[name])
    return p


def _verbosity(argv: list[str]) -> list[str]:
    """Take ``-q`` / ``--quiet`` / ``-v`` (and ``--verbose``, except reproduce's own) out of
    ``argv``, wherever they stand, and set the messages' level (:mod:`vreact.log`)."""
    from vreact.log import set_verbosity

    own_verbose = _wanted(argv) == "reproduce"
    quiet = {"-q", "--quiet"}
    loud = {"-v"} | (set() if own_verbose else {"--verbose"})
    v = 0
    rest = []
    for a in argv:
        if a in quiet:
            v = -1
        elif a in loud:
            v = 1
        else:
            rest.append(a)
    set_verbosity(v)
    return rest


def _version() -> str:
    from vreact import __version__

    return __version__


def _os_error_message(e: OSError) -> str:
    """An OSError on a user's path, as one line naming the path."""
    what = e.strerror or str(e)
    if e.filename2 is not None:
        return f"{e.filename} -> {e.filename2}: {what}; check the paths"
    return f"{e.filename}: {what}; check the path (it must exist, or be a writable location)"


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand. User errors (:class:`vreact.errors.UsageError`, any
    ``ValueError``, a missing extra, and an ``OSError`` on a named path) print one line,
    ``vreact CMD: error: ...``, and return 2; anything else is a bug and keeps its
    traceback."""
    from vreact.extras import extras_required

    argv = sys.argv[1:] if argv is None else list(argv)
    argv = _verbosity(argv)
    command = _wanted(argv) or ""
    try:
        with extras_required(f"vreact {command}".strip()):  # building its parser imports it
            args, unknown = build_parser(argv).parse_known_args(argv)
            if getattr(args, "what", None) is not None:
                command = f"train {args.what}"
            if unknown:  # named by the subcommand they were given to, not by `vreact`
                print(
                    f"vreact {command}: error: unrecognized arguments: {' '.join(unknown)}; "
                    f"see `vreact {command} --help`",
                    file=sys.stderr,
                )
                return 2
            args.fn(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"vreact {command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        top = command.split()[0] if command else ""
        again = "; rerun the same command to resume" if top in RESUMES else ""
        print(f"\nvreact {command}: interrupted{again}".rstrip(), file=sys.stderr)
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except OSError as e:
        if e.filename is None:
            raise
        print(f"vreact {command}: error: {_os_error_message(e)}", file=sys.stderr)
        return 2
    try:
        sys.stdout.flush()  # a pipe closed after the last write fails here, not at exit
    except BrokenPipeError:
        _quiet_stdout()
    return 0


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's flush at exit does not raise
    again on the closed pipe (Python's documented way; ``vreact objects | head``)."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
