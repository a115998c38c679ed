"""The locked environment: requirements.lock satisfies pyproject.toml and is what this venv
holds (`make install` installs from it); a lock that does not match pyproject is a clear
error naming the file and the fix."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("lock", REPO / "tools" / "lock.py")
lock = importlib.util.module_from_spec(spec)
spec.loader.exec_module(lock)


def test_the_committed_lock_satisfies_pyproject_and_is_installed_here():
    assert lock.check_lock(REPO) == []
    assert lock.check_installed(REPO) == []
    pins = lock.read_pins(REPO / lock.LOCK)
    # torch stays pinned as the Makefile installs it; the records' MuJoCo is the lock's
    make = (REPO / "Makefile").read_text()
    assert f"torch=={pins['torch']}" in make and f"torchvision=={pins['torchvision']}" in make
    assert "vreact" not in pins  # the project itself is installed --no-deps on top
    text = (REPO / lock.LOCK).read_text()
    assert "/work/" not in text and "file://" not in text  # no machine path
    assert all("--hash=sha256:" in block for block in text.split("==")[1:])


def _copy(tmp_path: Path) -> Path:
    for f in ("pyproject.toml", lock.LOCK, lock.NODEPS_LOCK):
        shutil.copy(REPO / f, tmp_path / f)
    return tmp_path


def test_a_lock_that_does_not_match_pyproject_is_refused_naming_the_file(tmp_path):
    root = _copy(tmp_path)
    text = (root / lock.LOCK).read_text()
    pins = lock.read_pins(root / lock.LOCK)
    # a pin outside pyproject's range
    (root / lock.LOCK).write_text(text.replace(f"numpy=={pins['numpy']}", "numpy==1.0.0"))
    (problem,) = lock.check_lock(root)
    assert "requirements.lock pins numpy==1.0.0, outside pyproject.toml's" in problem
    assert "make lock" in problem
    # a dependency pyproject asks for that the lock does not pin
    py = (root / "pyproject.toml").read_text()
    (root / lock.LOCK).write_text(text)
    (root / "pyproject.toml").write_text(py.replace('"tqdm>=4.60",', '"tqdm>=4.60", "nopkg>=1",'))
    (problem,) = lock.check_lock(root)
    assert "requirements.lock does not pin 'nopkg'" in problem
    # a line that is not an exact pin
    (root / "pyproject.toml").write_text(py)
    (root / lock.LOCK).write_text(text + "scipy>=1\n")
    with pytest.raises(lock.LockError, match=r"requirements.lock line \d+: 'scipy>=1'"):
        lock.check_lock(root)
    (root / lock.LOCK).unlink()
    with pytest.raises(lock.LockError, match="requirements.lock is missing: run `make lock`"):
        lock.check_lock(root)


def test_an_environment_that_is_not_the_locks_is_named(tmp_path):
    root = _copy(tmp_path)
    text = (root / lock.LOCK).read_text()
    pins = lock.read_pins(root / lock.LOCK)
    (root / lock.LOCK).write_text(text.replace(f"mujoco=={pins['mujoco']}", "mujoco==4.2.0"))
    (problem,) = lock.check_installed(root)
    assert problem == (
        f"mujoco: requirements.lock pins 4.2.0, this environment has {pins['mujoco']}: "
        "run `make install`"
    )


def test_the_cli_exits_2_with_the_problem(tmp_path, capsys, monkeypatch):
    root = _copy(tmp_path)
    monkeypatch.setattr(lock, "ROOT", root)
    monkeypatch.setattr(lock, "check_lock", lambda r=root: ["requirements.lock does not pin 'x'"])
    assert lock.main(["check"]) == 2
    assert "tools/lock.py: error: requirements.lock does not pin 'x'" in capsys.readouterr().err


def test_the_version_is_one_everywhere():
    """`vreact --version`, the package metadata and CITATION.cff name one version, which
    CHANGELOG.md describes."""
    import tomllib

    import vreact

    v = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    assert vreact.__version__ == v
    assert f"\nversion: {v}\n" in (REPO / "CITATION.cff").read_text()
    assert f"## {v}" in (REPO / "CHANGELOG.md").read_text()
