"""The locked environment: ``requirements.lock`` (every package at an exact version, with
hashes) and ``requirements-nodeps.lock`` (robomimic, which cannot share the lock's pins and is
installed ``--no-deps``).

``make install`` and CI install from these files only (``pip install --require-hashes
--no-deps``), then the project itself with ``--no-deps``; ``python tools/lock.py check``
then refuses a lock that does not satisfy ``pyproject.toml`` or an environment that is not
the lock's. ``make lock`` regenerates the lock with pip-tools (``pip-compile``), keeping
every pin that still satisfies pyproject; ``make lock UPGRADE="mujoco==4.2.0"`` moves one
package on purpose (docs/reproducibility.md, "The locked environment").

    python tools/lock.py check [--installed]   # lock vs pyproject (and vs this environment)
    python tools/lock.py nodeps                # rewrite requirements-nodeps.lock's hashes
"""

from __future__ import annotations

import argparse
import hashlib
import re
import subprocess
import sys
import tempfile
import tomllib
from importlib import metadata
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
LOCK = "requirements.lock"
NODEPS_LOCK = "requirements-nodeps.lock"
# the lock's extras (`all` only names these; the project itself is not in the lock)
EXTRAS = ("train", "ray", "dev")
# installed --no-deps beside the lock: their own pins clash with it (robomimic pins old
# torch-era packages; its egl_probe dependency needs a compiler)
NODEPS = {"robomimic": "0.3.0"}
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s\\;]+)")


class LockError(Exception):
    """The lock and pyproject (or this environment) disagree; the message names the fix."""


def read_pins(path: Path) -> dict[str, str]:
    """{canonical name: version} of a pip requirements file of exact pins."""
    if not path.is_file():
        raise LockError(f"{path.name} is missing: run `make lock` to write it")
    pins = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        m = PIN.match(line)
        if m:
            pins[canonicalize_name(m.group(1))] = m.group(2)
        elif line and not line.startswith((" ", "#", "\t")):
            raise LockError(
                f"{path.name} line {n}: {line.strip()!r} is not an exact pin (NAME==VERSION); "
                "run `make lock` to rewrite the file"
            )
    return pins


def requirements(pyproject: Path, extras: tuple[str, ...] = EXTRAS) -> list[Requirement]:
    """The dependencies pyproject asks for: the core ones and those of ``extras``."""
    project = tomllib.loads(pyproject.read_text())["project"]
    own = canonicalize_name(project["name"])
    reqs = [Requirement(r) for r in project.get("dependencies", [])]
    for extra in extras:
        reqs += [Requirement(r) for r in project.get("optional-dependencies", {})[extra]]
    return [r for r in reqs if canonicalize_name(r.name) != own]


def check_lock(root: Path = ROOT) -> list[str]:
    """Every way the lock fails pyproject: a dependency the lock does not pin, or pins at a
    version outside pyproject's range."""
    pins = read_pins(root / LOCK)
    problems = []
    for req in requirements(root / "pyproject.toml"):
        if req.marker is not None and not req.marker.evaluate():
            continue
        have = pins.get(canonicalize_name(req.name))
        if have is None:
            problems.append(
                f"{LOCK} does not pin {req.name!r}, which pyproject.toml asks for ({req}): "
                "run `make lock`"
            )
        elif not req.specifier.contains(have, prereleases=True):
            problems.append(
                f"{LOCK} pins {req.name}=={have}, outside pyproject.toml's {str(req)!r}: run "
                f'`make lock UPGRADE="{req.name}..."` with a version in the range'
            )
    nodeps = read_pins(root / NODEPS_LOCK)
    for name, version in NODEPS.items():
        if nodeps.get(name) != version:
            problems.append(
                f"{NODEPS_LOCK} pins {name}=={nodeps.get(name)}, tools/lock.py NODEPS asks for "
                f"{version}: run `python tools/lock.py nodeps`"
            )
    return problems


def check_installed(root: Path = ROOT) -> list[str]:
    """Every package of the locks whose installed version here is not the locked one."""
    problems = []
    for lock in (LOCK, NODEPS_LOCK):
        for name, version in read_pins(root / lock).items():
            try:
                have = metadata.version(name)
            except metadata.PackageNotFoundError:
                have = None
            if have != version:
                problems.append(
                    f"{name}: {lock} pins {version}, this environment has "
                    f"{have or 'none'}: run `make install`"
                )
    return problems


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_nodeps(root: Path = ROOT) -> None:
    """requirements-nodeps.lock from :data:`NODEPS`, each with the hash of its file."""
    lines = [
        "# Installed with --no-deps beside requirements.lock (tools/lock.py NODEPS).",
        "# Written by `python tools/lock.py nodeps`.",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for name, version in sorted(NODEPS.items()):
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pip",
                    "download",
                    "-q",
                    "--no-deps",
                    "-d",
                    tmp,
                    f"{name}=={version}",
                ],
                check=True,
            )
            (f,) = [
                p
                for p in Path(tmp).iterdir()
                if canonicalize_name(p.name).startswith(canonicalize_name(name))
            ]
            lines.append(f"{name}=={version} \\\n    --hash=sha256:{sha256(f)}")
            f.unlink()
    (root / NODEPS_LOCK).write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="tools/lock.py", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="the lock satisfies pyproject.toml")
    c.add_argument("--installed", action="store_true", help="and this environment is the lock's")
    sub.add_parser("nodeps", help="rewrite requirements-nodeps.lock")
    a = p.parse_args(argv)
    try:
        if a.cmd == "nodeps":
            write_nodeps()
            return 0
        problems = check_lock() + (check_installed() if a.installed else [])
    except LockError as e:
        problems = [str(e)]
    for line in problems:
        print(f"tools/lock.py: error: {line}", file=sys.stderr)
    if not problems:
        print(
            f"tools/lock.py: {LOCK} satisfies pyproject.toml"
            + (" and is what this environment has" if a.installed else "")
        )
    return 2 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
