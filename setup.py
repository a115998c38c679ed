"""Build glue that pyproject.toml cannot express: the shipped checkpoints.

The checkpoints live at ``checkpoints/`` in the repository (docs and run records name them
``checkpoints/NAME``); the wheel carries them as package data of ``vreact.checkpoints``
(``package_dir`` maps that package onto the top-level folder), where
``vreact.agents.shipped_checkpoints`` finds them through ``importlib.resources``. All other
metadata is in pyproject.toml.
"""

from pathlib import Path

from setuptools import find_packages, setup

ROOT = Path(__file__).parent
CKPT_DIRS = sorted(p.name for p in (ROOT / "checkpoints").iterdir() if p.is_dir())

setup(
    packages=[
        *find_packages("src"),
        "vreact.checkpoints",
        *(f"vreact.checkpoints.{d}" for d in CKPT_DIRS),
    ],
    package_dir={"": "src", "vreact.checkpoints": "checkpoints"},
    package_data={
        "vreact.checkpoints": ["README.md"],
        **{f"vreact.checkpoints.{d}": ["*.json", "*.safetensors"] for d in CKPT_DIRS},
    },
)
