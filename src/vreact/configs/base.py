"""The machinery every job config shares: fields with their help text and flag, the
``vreact`` subcommand generated from a config's fields, and building a config from a plain
dict (unknown keys are refused, naming the allowed ones).

A job config is a frozen dataclass whose fields are made with :func:`arg`. The field's
default is the only default of that setting: the generated command line leaves an option
it was not given out of the dict it hands to ``main(cfg)`` (``argparse.SUPPRESS``), so
``main`` fills it from the dataclass (or from a preset, see :mod:`vreact.configs.presets`).
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from vreact.errors import UsageError
from vreact.jobs.engine import BACKENDS

T = TypeVar("T")
# the command line's own keys (and the top level's -q / -v, vreact.log), never a job's settings
CLI_KEYS = ("command", "fn", "what", "train_fn", "cls", "quiet", "v")


def arg(
    default: Any = dataclasses.MISSING,
    help: str | None = None,
    *,
    flag: str | None = None,
    choices: tuple | list | None = None,
    positional: bool = False,
    nargs: str | None = None,
    metavar: str | None = None,
    type: Callable | None = None,
    cli: bool = True,
    required: bool = False,
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """A config field: its ``default`` (the only one), ``help`` (the flag's help text and
    the field's documentation), the ``flag`` spelling (default ``--field-name``; a flag
    ``--no-x`` on a bool field stores False), ``choices``, ``positional`` (an argument
    without a flag), ``nargs``/``metavar``, the command line's ``type`` (default: the
    field's), ``cli=False`` for settings offered from Python only, ``required`` for a flag
    that must be given (its field then has no default either)."""
    meta = {
        "help": help,
        "flag": flag,
        "choices": tuple(choices) if choices is not None else None,
        "positional": positional,
        "nargs": nargs,
        "metavar": metavar,
        "type": type,
        "cli": cli,
        "required": required,
    }
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def backend_arg(default: str | None = "process", help: str | None = None) -> Any:
    """``--backend`` of every parallel command (one definition for all of them)."""
    return arg(default, help, choices=BACKENDS)


def ray_address_arg() -> Any:
    """``--ray-address`` of every parallel command."""
    return arg(None, "HOST:PORT")


@dataclasses.dataclass(frozen=True)
class NoOptions:
    """A job without options."""


TRAIN_BACKEND_HELP = (
    "ray: the whole training runs as one Ray task (a CPU per torch thread and process, for "
    "modelfree a GPU under --device cuda) on this process's torch threads (the same "
    "weights); on a cluster, --out and the data must be on a path every node mounts"
)


@dataclasses.dataclass(frozen=True)
class RunOn:
    """Where a trainer runs (not part of its config: the same weights either way)."""

    backend: str | None = backend_arg(None, TRAIN_BACKEND_HELP)
    ray_address: str | None = ray_address_arg()

    @classmethod
    def pop(cls, cfg: dict) -> RunOn:
        """Take ``backend`` / ``ray_address`` out of ``cfg`` (default: in-process)."""
        return cls(cfg.pop("backend", None) or "process", cfg.pop("ray_address", None))


@dataclasses.dataclass(frozen=True)
class RolloutsOn(RunOn):
    """Where ``train sampler``'s rollouts run."""

    backend: str | None = backend_arg(None, "rollouts on")


def _hints(cls: type) -> dict[str, Any]:
    import sys

    return typing.get_type_hints(cls, vars(sys.modules[cls.__module__]))


def _base_type(t: Any) -> Any:
    """``int | None`` -> int; ``tuple[str, ...]`` -> tuple."""
    origin = typing.get_origin(t)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(t) if a is not type(None)]
        return _base_type(args[0]) if len(args) == 1 else str
    return origin or t


def _help(f: dataclasses.Field) -> str | None:
    """The field's help, with its default where that says something."""
    text, d = f.metadata["help"], f.default
    if d is dataclasses.MISSING or d is None or isinstance(d, bool):
        return text
    if text and "default" in text:
        return text
    shown = ",".join(d) if isinstance(d, tuple) else d
    return f"{text} (default: {shown})" if text else f"default: {shown}"


def cli_fields(cls: type) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if f.metadata.get("cli", False)]


def add_arguments(parser: argparse.ArgumentParser, cls: type) -> argparse.ArgumentParser:
    """Add one argument per command-line field of config class ``cls`` to ``parser``.
    Options not given stay out of the namespace (``argparse.SUPPRESS``): their default is
    the field's, applied when ``main`` builds the config."""
    hints = _hints(cls)
    for f in cli_fields(cls):
        m = f.metadata
        kw: dict[str, Any] = {"help": _help(f)}
        base = _base_type(hints[f.name])
        if base is bool and m["type"] is None:
            flag = m["flag"] or "--" + f.name.replace("_", "-")
            kw["action"] = "store_false" if flag.startswith("--no-") else "store_true"
        else:
            if m["type"] is not None:
                kw["type"] = m["type"]
            elif base in (int, float):
                kw["type"] = base
            for key in ("choices", "nargs", "metavar"):
                if m[key] is not None:
                    kw[key] = m[key]
        if m["positional"]:
            kw.setdefault("metavar", f.name.upper())
            if f.default is not dataclasses.MISSING and kw.get("nargs") is None:
                kw["nargs"] = "?"
            if f.default is not dataclasses.MISSING or kw.get("nargs") in ("*", "?"):
                kw["default"] = argparse.SUPPRESS
            parser.add_argument(f.name, **kw)
            continue
        flag = m["flag"] or "--" + f.name.replace("_", "-")
        if m["required"] or (
            f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        ):
            kw["required"] = True
        else:
            kw["default"] = argparse.SUPPRESS
        parser.add_argument(flag, dest=f.name, **kw)
    return parser


def add_command(
    sub, name: str, classes: type | tuple[type, ...], fn: Callable, **parser_kw
) -> argparse.ArgumentParser:
    """A subcommand ``name`` whose options are the fields of ``classes`` (a config class,
    or several: a trainer's config and :class:`RunOn`); running it calls ``fn(cfg)`` with
    the dict of the options given."""
    classes = classes if isinstance(classes, tuple) else (classes,)
    parser_kw.setdefault("help", (classes[0].__doc__ or "").strip().split("\n")[0])
    s = sub.add_parser(name, **parser_kw)
    for cls in classes:
        add_arguments(s, cls)
    s.set_defaults(fn=fn)
    return s


def settings(cfg: Mapping[str, Any] | Any) -> dict[str, Any]:
    """The settings of ``cfg`` (a config dataclass or a plain dict, e.g. the command line's
    namespace as a dict) as a dict without the command line's own keys and None values
    (None: take the default)."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        cfg = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}
    if not isinstance(cfg, Mapping):
        raise UsageError(f"a config must be a dict or a config dataclass, got {type(cfg)!r}")
    return {k: v for k, v in cfg.items() if k not in CLI_KEYS and v is not None}


def check_keys(cfg: Mapping[str, Any], allowed, what: str) -> None:
    """Refuse keys outside ``allowed``, naming them and the allowed ones."""
    unknown = set(cfg) - set(allowed)
    if unknown:
        raise UsageError(f"unknown {what} options {sorted(unknown)}; allowed: {sorted(allowed)}")


def field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def from_dict(cls: type[T], cfg: Mapping[str, Any] | Any, what: str, **base: Any) -> T:
    """Config ``cls`` from ``cfg`` (a dict, or an instance of ``cls`` returned as is):
    unknown keys are refused; None values and missing keys take ``base`` (a preset's
    values), then the field's default; a missing required field names its flag."""
    if isinstance(cfg, cls):
        return cfg
    given = settings(cfg)
    check_keys(given, field_names(cls), what)
    merged = {**{k: v for k, v in base.items() if v is not None}, **given}
    for f in dataclasses.fields(cls):
        if (
            f.name not in merged
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        ):
            flag = f.metadata.get("flag") or "--" + f.name.replace("_", "-")
            name = f.name.upper() if f.metadata.get("positional") else flag
            raise UsageError(f"{what} needs {f.name!r} ({name})")
    return cls(**merged)


def as_dict(cfg: Any) -> dict[str, Any]:
    """A config's fields as a plain dict (``main(cfg)`` of the lower layers)."""
    return {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}
