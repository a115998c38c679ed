"""A newcomer's first step, as the README writes it: a fresh venv outside the repository,
`pip install .` from a copy of the clone (the core install: no torch), then `vreact --help`
and `--version` work, and a command that needs the `train` extra says which install line
gives it. (How fast the top level starts: benchmarks/cli_start.py.)"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import vreact

ROOT = Path(__file__).resolve().parents[2]
COPY = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE")


def _run(cmd, cwd, timeout=900):
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_the_readme_core_install_runs_the_cli_without_torch(tmp_path):
    clone = tmp_path / "clone"
    clone.mkdir()
    for name in COPY:
        shutil.copy2(ROOT / name, clone / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    shutil.copytree(ROOT / "src", clone / "src", ignore=ignore)
    shutil.copytree(ROOT / "checkpoints", clone / "checkpoints", ignore=ignore)
    venv = tmp_path / "venv"
    r = _run([sys.executable, "-m", "venv", str(venv)], tmp_path)
    assert r.returncode == 0, r.stderr
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    r = _run([*pip, "."], clone)  # the README's line, run in the clone
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    exe = str(venv / "bin" / "vreact")
    r = _run([exe, "--help"], tmp_path)
    assert r.returncode == 0 and "evaluate" in r.stdout, r.stderr
    r = _run([exe, "--version"], tmp_path)
    assert r.stdout.strip() == f"vreact {vreact.__version__}"
    r = _run([str(venv / "bin" / "python"), "-c", "import torch"], tmp_path)
    assert r.returncode != 0  # a core install: no torch
    r = _run([exe, "demo", "--throws", "1", "--out", str(tmp_path / "d")], tmp_path)
    assert r.returncode == 2 and "train" in r.stderr and "Traceback" not in r.stderr
