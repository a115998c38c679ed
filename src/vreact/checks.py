"""Checks of user input shared by the subcommands: counts and sizes with bounds derived
from what a run can use, output paths, devices, and file content hashes.

Every check raises :class:`vreact.errors.UsageError` naming the flag (``--n-samples``) or
the file and saying how to fix it; the ``vreact`` CLI prints it and exits 2.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from vreact.errors import UsageError

MAX_STEPS = 50  # control steps per episode (vreact.task.rules.MAX_STEPS): the largest horizon
MAX_WORKERS = 1024  # processes: more is a typo on any machine this runs on
# bytes per planner sample: the (H, 3, N) float32 actions, plus per-sample rollout buffers
# (position, velocity, target, cost, ...) of about 16 float32 values
BYTES_PER_SAMPLE_STEP, BYTES_PER_SAMPLE = 12, 64


def _flag(name: str) -> str:
    """The flag spelling of ``name``, with the config key too when given one."""
    if name.startswith("-"):
        return name
    return f"--{name.replace('_', '-')} ({name})"


# the largest seed every consumer takes (HDF5 int64 attributes, torch.manual_seed, numpy):
# every command accepts and refuses seeds alike
SEED_MAX = 2**63 - 1


def count(value: Any, name: str, lo: int = 1, hi: int | None = None, why: str = "") -> int:
    """An integer in [lo, hi]; ``name`` is the flag (``--episodes``) or config key; a seed
    (a name with "seed") is at most :data:`SEED_MAX` unless ``hi`` says otherwise."""
    if hi is None and "seed" in name:
        hi = SEED_MAX
    ok = not isinstance(value, bool) and isinstance(value, int | np.integer)
    if not ok or value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise UsageError(
            f"{_flag(name)} must be an integer {rng}{why}, got {value!r}; pass a value {rng}"
        )
    return int(value)


def number(
    value: Any,
    name: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    unit: str = "",
) -> float:
    """A finite number in [lo, hi] (``lo_open``: lo itself excluded)."""
    ok = not isinstance(value, bool) and isinstance(value, int | float | np.number)
    v = float(value) if ok else math.nan
    bad = not (ok and math.isfinite(v))
    bad = bad or (lo is not None and (v <= lo if lo_open else v < lo))
    bad = bad or (hi is not None and v > hi)
    if bad:
        lo_s = "" if lo is None else (f"> {lo}" if lo_open else f">= {lo}")
        hi_s = "" if hi is None else f"<= {hi}"
        rng = " and ".join(s for s in (lo_s, hi_s) if s) or "finite"
        unit = f" {unit}" if unit else ""
        raise UsageError(f"{_flag(name)} must be a finite number {rng}{unit}, got {value!r}")
    return v


def workers(value: Any, name: str = "--workers", lo: int = 1) -> int:
    return count(value, name, lo, MAX_WORKERS, " (processes)")


def horizon(value: Any, name: str = "--horizon") -> int:
    return count(value, name, 1, MAX_STEPS, f" (an episode has at most {MAX_STEPS} steps)")


def available_memory() -> int:
    """Bytes of memory available to a new allocation (MemAvailable; else physical RAM)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 1 << 40


def planner_memory(n: int, h: int, name: str = "--n-samples", copies: int = 1) -> int:
    """Refuse an N x H planner that cannot fit in memory; returns the bytes it needs."""
    need = int(n) * (BYTES_PER_SAMPLE_STEP * int(h) + BYTES_PER_SAMPLE) * max(1, copies)
    avail = available_memory()
    if need > avail:
        raise UsageError(
            f"{_flag(name)} {n} with horizon {h} needs about {need / 2**30:.1f} GiB for the "
            f"planner's samples (x{copies} process(es)), more than the "
            f"{avail / 2**30:.1f} GiB available; lower {_flag(name)}"
        )
    return need


def device(name: Any, flag: str = "--device", allow_auto: bool = False) -> str:
    """A torch device present on this machine (``cpu``, ``cuda``, ``cuda:1``, ``mps``)."""
    import torch

    if allow_auto and name == "auto":
        return "auto"
    choices = "cpu, cuda, cuda:N" + (", auto" if allow_auto else "")
    try:
        dev = torch.device(str(name))
    except (RuntimeError, ValueError, TypeError):
        raise UsageError(f"{flag} {name!r} is not a device; use one of {choices}") from None
    if dev.type == "cpu":
        if dev.index not in (None, 0):
            raise UsageError(f"{flag} {name!r}: there is one cpu device; use --device cpu")
        return str(name)
    if dev.type == "cuda":
        n = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if n == 0:
            raise UsageError(f"{flag} {name!r}: no CUDA GPU on this machine; use --device cpu")
        if dev.index is not None and dev.index >= n:
            raise UsageError(
                f"{flag} {name!r}: this machine has {n} CUDA device(s) (cuda:0..cuda:{n - 1})"
            )
        return str(name)
    if dev.type == "mps":
        mps = getattr(torch.backends, "mps", None)
        if mps is None or not mps.is_available():
            raise UsageError(f"{flag} {name!r}: MPS is not available here; use --device cpu")
        return str(name)
    raise UsageError(f"{flag} {name!r} is not supported; use one of {choices}")


def not_empty(path: Any, flag: str = "--out") -> Path:
    """``path`` as a Path, refusing an empty one (``Path("")`` is the current directory: an
    empty ``--out ""`` would write there)."""
    if path is None or not str(path).strip():
        raise UsageError(
            f"{flag} is empty; name the path to write (an empty path would write into the "
            "current directory)"
        )
    return Path(path)


def not_inside(out: Any, inputs: dict[str, Any], flag: str = "--out") -> Path:
    """Refuse an output that is one of the ``inputs`` ({flag: path}), lies inside one, or
    holds one (writing there would replace or mix with what is read)."""
    o = Path(out).resolve()
    for name, path in inputs.items():
        if path is None or not str(path).strip():
            continue
        i = Path(path).resolve()
        if o == i or i in o.parents or o in i.parents:
            where = "is" if o == i else ("is inside" if i in o.parents else "holds")
            raise UsageError(
                f"{flag} {out} {where} the input {name} {path}; write the output somewhere "
                "outside what is read"
            )
    return Path(out)


def out_dir(path: Any, flag: str = "--out", create: bool = True) -> Path:
    """Create (or accept) the output directory ``path`` now, with a clear error when it
    cannot be one (an empty path, an existing file, a path under a file, no permission).
    ``create=False`` only checks (nothing is written while the rest of the input is
    checked)."""
    p = not_empty(path, flag)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{flag} {p} exists and is not a directory; pick another path")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"{flag} {p}: {parent} is a file, not a directory")
            if not p.exists() and not os.access(parent, os.W_OK | os.X_OK):
                raise UsageError(f"{flag} {p} cannot be created: {parent} is not writable")
            break
    if not create:
        if p.exists():
            if not os.access(p, os.W_OK | os.X_OK):
                raise UsageError(f"{flag} {p} is not writable; pick a writable path")
            return p
        made = []
        try:  # a probe: create the missing folders, then remove them again
            for d in reversed([p, *[q for q in p.parents if not q.exists()]]):
                d.mkdir()
                made.append(d)
        except OSError as e:
            raise UsageError(
                f"{flag} {p} cannot be created ({e.strerror or e}); pick a writable path"
            ) from None
        finally:
            for d in reversed(made):
                d.rmdir()
        return p
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(
            f"{flag} {p} cannot be created ({e.strerror or e}); pick a writable path"
        ) from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {p} is not writable; pick a writable path")
    return p


def out_file(path: Any, flag: str = "--out", suffix: str | None = None) -> Path:
    """An output file: its folder created now (clear errors as :func:`out_dir`); with
    ``suffix`` (e.g. ``".parquet"``), a name that ends in it (the file's format is fixed, and
    a name that says another would mislead whoever opens it)."""
    p = not_empty(path, flag)
    if p.is_dir():
        raise UsageError(f"{flag} {p} is a directory; give a file name")
    if suffix is not None and p.suffix.lower() != suffix:
        raise UsageError(
            f"{flag} {p}: the file written is {suffix[1:]}, so its name must end in {suffix} "
            f"(e.g. {p.with_suffix(suffix) if p.suffix else p.with_name(p.name + suffix)})"
        )
    out_dir(p.parent, flag=f"{flag} {p}: folder")
    return p


def in_dir(path: Any, flag: str, fix: str = "") -> Path:
    """An existing input directory."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{flag} {p}: no such directory" + (f"; {fix}" if fix else ""))
    if not p.is_dir():
        raise UsageError(f"{flag} {p} is a file, not a directory" + (f"; {fix}" if fix else ""))
    return p


# ---------------------------------------------------------------------------- file hashes
HASH_KEY = "weights_sha256"  # the JSON field of every checkpoint: sha256 of its weights file


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def check_hash(weights: Path, meta: dict, config: Path) -> None:
    """Refuse ``weights`` whose sha256 differs from the one ``config`` records under
    ``weights_sha256`` (a dict {file name: hash}, or one hash for the main weights file)."""
    rec = meta.get(HASH_KEY)
    if isinstance(rec, dict):
        rec = rec.get(weights.name)
    if rec is None:
        return  # recorded before hashes existed (a run's own last/intermediate weights)
    got = sha256(weights)
    if got != rec:
        raise UsageError(
            f"{weights}: sha256 {got[:12]}... differs from the {rec[:12]}... recorded in "
            f"{config} (the weights were changed or damaged); restore or retrain them"
        )


WEIGHT_FILES = {  # role -> (config JSON, weights) of a checkpoint folder
    "forecaster": ("forecaster.json", "forecaster.safetensors"),
    "cpp": ("forecaster.json", "forecaster.safetensors"),
    "sampler": ("sampler.json", "sampler.safetensors"),
    "modelfree": ("config.json", "policy.safetensors"),
}


def verify_weights(run: str | Path, role: str) -> None:
    """Check the sha256 of a checkpoint folder's weights against its JSON, if both are
    there (a missing run is reported by whoever needs it)."""
    import json

    if role not in WEIGHT_FILES:
        return
    cfg_name, w_name = WEIGHT_FILES[role]
    cfg, w = Path(run) / cfg_name, Path(run) / w_name
    if not (cfg.is_file() and w.is_file()):
        return
    try:
        meta = json.loads(cfg.read_text())
    except (OSError, ValueError) as e:
        raise UsageError(f"{cfg} is damaged ({e}); restore or retrain the {role}") from e
    if isinstance(meta, dict):
        check_hash(w, meta, cfg)


def check_finite(state: dict, path: Path) -> None:
    """Refuse weights holding NaN or inf (a diverged or damaged run)."""
    import torch

    for k, v in state.items():
        if torch.is_floating_point(v) and not bool(torch.isfinite(v).all()):
            raise UsageError(
                f"{path}: weight {k} holds NaN or inf values (a diverged or damaged "
                "checkpoint); restore or retrain it"
            )


def record_hash(meta: dict, weights: Path) -> dict:
    """``meta`` with the sha256 of ``weights`` added under ``weights_sha256``."""
    rec = meta.get(HASH_KEY)
    rec = dict(rec) if isinstance(rec, dict) else {}
    rec[weights.name] = sha256(weights)
    return {**meta, HASH_KEY: rec}
