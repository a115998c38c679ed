"""The wheel runs everything: built from a copy of the source, installed into a fresh venv
and run from outside the repository, it finds its checkpoints as package data.

The fresh venv gets the wheel with ``--no-deps``; its dependencies come from this test's own
interpreter through a path (.pth) entry, so nothing is downloaded and torch is not
reinstalled (~2 min). That path holds no importable vreact (an editable install of the
checkout is a .pth or finder, which a path entry does not run), and the test checks where
``vreact`` was imported from.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE")


def _run(cmd: list[str], cwd: Path, env: dict | None = None, timeout: int = 300):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{cmd} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("build")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    shutil.copytree(ROOT / "src", src / "src", ignore=ignore)
    shutil.copytree(ROOT / "checkpoints", src / "checkpoints", ignore=ignore)
    # sdist first, then the wheel from the sdist: both must carry the checkpoints
    _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(tmp / "dist"), "."], src)
    (whl,) = (tmp / "dist").glob("vreact-*.whl")
    return whl


def test_the_wheel_carries_checkpoints_presets_license_and_extras(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        meta = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    shipped = {
        str(p.relative_to(ROOT)).replace("checkpoints/", "vreact/checkpoints/", 1)
        for p in (ROOT / "checkpoints").rglob("*")
        if p.is_file()
    }
    assert shipped and shipped <= names, shipped - names
    assert "vreact/configs/presets.py" in names  # the presets, as data
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "License-Expression: MIT" in meta
    requires = [line for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    core = [r for r in requires if "extra ==" not in r]
    assert not any("torch" in r or "stable-baselines3" in r for r in core), core
    for extra, pkg in (("train", "torch"), ("train", "stable-baselines3"), ("ray", "ray")):
        assert any(pkg in r and f'extra == "{extra}"' in r for r in requires), (extra, pkg)


def test_the_wheel_runs_the_demo_in_a_fresh_venv(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path)
    py = venv / "bin" / "python"
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        tmp_path,
    )
    site = Path(
        _run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp_path
        ).stdout.strip()
    )
    # the dependencies: this interpreter's site-packages, after the venv's own
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    where = _run(
        [
            str(py),
            "-c",
            "import json, vreact, vreact.agents as a; "
            "print(json.dumps([vreact.__file__, str(a.CHECKPOINTS)]))",
        ],
        work,
        env,
    )
    module, ckpt = json.loads(where.stdout)
    assert Path(module).is_relative_to(site) and Path(ckpt).is_relative_to(site)
    out = work / "demo"
    r = _run(
        [
            str(venv / "bin" / "vreact"),
            "demo",
            "--throws",
            "1",
            "--n-samples",
            "100",
            "--agents",
            "ours-full,cpp-kf,oracle",
            "--out",
            str(out),
        ],
        work,
        env,
        timeout=600,
    )
    print(r.stdout)
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert [x["agent"] for x in recs] == ["ours-full", "cpp-kf", "oracle"]
    assert "| ours-full |" in r.stdout and "| oracle |" in r.stdout
    # recording and exporting run from the wheel too
    vreact = str(venv / "bin" / "vreact")
    _run(
        [
            vreact,
            "generate",
            "--split",
            "val",
            "--episodes",
            "1",
            "--policy",
            "still",
            "--image-size",
            "32",
            "--out",
            "data",
            "--no-progress",
        ],
        work,
        env,
    )
    _run([vreact, "export", "--format", "robomimic", "data", "throws.hdf5"], work, env)
    assert (work / "throws.hdf5").stat().st_size > 0
