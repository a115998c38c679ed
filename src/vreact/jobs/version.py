"""What identifies a job's results: the code version, the seeds of an episode, and the
difference between two configs (what a run directory compares on resume)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

import vreact


def code_version() -> dict:
    """``vreact.__version__`` plus, when the package is a git checkout, the git commit, the
    git tree of the package's own source (``source``: what behaviour depends on, so a commit
    that changes only docs or tests keeps it) and whether tracked files of the package differ
    from it (``git_dirty``); git fields are None otherwise."""
    pkg = Path(vreact.__file__).resolve().parent
    commit = dirty = source = None

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(pkg), *args], capture_output=True, text=True, timeout=20
        )

    try:
        if git("ls-files", "--error-unmatch", "__init__.py").returncode == 0:
            r = git("rev-parse", "HEAD")
            commit = r.stdout.strip() if r.returncode == 0 else None
            r = git("rev-parse", "HEAD:./")  # run in the package dir: its tree
            source = r.stdout.strip() if r.returncode == 0 else None
            r = git("status", "--porcelain", "--untracked-files=no", "--", ".")
            dirty = bool(r.stdout.strip()) if r.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return {
        "vreact": vreact.__version__,
        "git_commit": commit,
        "source": source,
        "git_dirty": dirty,
    }


def version_key(v) -> tuple:
    """The part of a code version that must match for results to mix: the package version
    and its source tree (records from before ``source`` was kept: the commit); not
    ``git_dirty``."""
    v = v if isinstance(v, dict) else {}
    return v.get("vreact"), v.get("source") or v.get("git_commit")


def episode_seeds(seed: int, repeat: int, episode: int) -> tuple[int, int]:
    """(env reset seed, agent or policy reset seed) of repeat ``repeat``, episode
    ``episode`` of a job run with ``seed``: ``SeedSequence([seed, repeat, episode])``."""
    s = np.random.SeedSequence([seed, repeat, episode]).generate_state(2)
    return int(s[0]), int(s[1])


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested mappings as one mapping of dotted keys."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


MISSING = "<missing>"


def config_diff(a: dict, b: dict, ignore: tuple[str, ...] = ("code_version",)) -> dict:
    """{dotted key: (value in a, value in b)} where two configs differ; top-level keys in
    ``ignore`` (and dotted keys equal to one) do not count. A mapping on one side only (the
    other has none, or no such key) is one difference, named by its key, not one per entry
    (an empty mapping equals none)."""
    out: dict = {}

    def walk(x: dict, y: dict, prefix: str) -> None:
        for k in sorted(set(x) | set(y)):
            key = f"{prefix}{k}"
            if key in ignore:
                continue
            va, vb = x.get(k, MISSING), y.get(k, MISSING)
            if isinstance(va, dict) and isinstance(vb, dict):
                walk(va, vb, f"{key}.")
            elif isinstance(va, dict) or isinstance(vb, dict):
                one, other = (va, vb) if isinstance(va, dict) else (vb, va)
                if flatten(one) or other is not MISSING:
                    out[key] = (va, vb)
            elif va != vb:
                out[key] = (va, vb)

    walk(a, b, "")
    return out
