"""A tiny recorded dataset (3 val episodes, random policy: the camera moves every step)."""

from __future__ import annotations

from pathlib import Path

import pytest
from exporthelpers import EPISODES, IMAGE

from vreact.data import generate as gen


@pytest.fixture(scope="session")
def recorded(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export") / "data"
    gen.generate("val", EPISODES, "random", out=out, image_size=IMAGE, progress=False)
    return out
