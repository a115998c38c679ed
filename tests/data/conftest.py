"""Fixtures of the dataset tests (helpers in datahelpers.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from datahelpers import run_gen


@pytest.fixture(scope="session")
def reference(tmp_path_factory) -> Path:
    """A complete dataset (6 val episodes, mixed policy, one worker) to compare against."""
    out = tmp_path_factory.mktemp("data") / "ref"
    run_gen(out)
    return out


@pytest.fixture
def copy_of(reference, tmp_path):
    def copy(name="ds"):
        dest = tmp_path / name
        shutil.copytree(reference, dest)
        return dest

    return copy
