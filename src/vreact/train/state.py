"""The training checkpoint every trainer writes: one ``state.pt`` holding everything a
resumed run needs (weights, optimizer, RNG states, the step reached and the log rows so
far), written to a temporary file and renamed: the rename is the commit. Everything else
in a run directory (``log.jsonl``, the ``.safetensors`` weights, progress records) is
derived from it and rewritten on resume, so a kill at any point loses at most the work
since the last commit and never leaves a log that disagrees with the weights.

Loaded with ``torch.load(weights_only=True)``: tensors and plain Python values only.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch

from vreact.errors import UsageError

STATE = "state.pt"


def write_state(path: Path, state: dict) -> None:
    """Commit ``state`` to ``path`` atomically (temporary file, fsync, rename)."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_state(path: Path, keys: tuple[str, ...]) -> dict:
    """``path`` (a :func:`write_state` file), with an error naming it when it is cut short,
    damaged or lacks one of ``keys``."""
    fix = f"delete {path} to restart the run from its beginning (or use a new --out)"
    try:
        st = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(st, dict):
            raise TypeError("not a checkpoint dict")
        missing = [k for k in keys if k not in st]
        if missing:
            raise KeyError(f"lacks {missing}")
    except Exception as e:  # noqa: BLE001 - any failure to read it is damage
        raise UsageError(f"{path} is damaged ({type(e).__name__}: {e}); {fix}") from e
    return st


def read_json(path: Path, fix: str) -> dict:
    """A JSON object file, with an error naming it when it is cut short or damaged."""
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise UsageError(f"{path} is damaged ({e}); {fix}") from e
    if not isinstance(d, dict):
        raise UsageError(f"{path} is damaged (not a JSON object); {fix}")
    return d


def write_rows(path: Path, rows: list[dict]) -> None:
    """A JSON-lines log, rewritten atomically from the checkpoint's rows."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
    os.replace(tmp, path)


def rng_state() -> dict[str, Any]:
    """The global RNG states a training step may draw from (torch, numpy, random)."""
    import random

    import numpy as np

    np_state = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        "numpy": [np_state[0], torch.from_numpy(np_state[1].astype(np.int64)), *np_state[2:]],
        "random": json.dumps(random.getstate()),
    }


def set_rng_state(st: dict[str, Any]) -> None:
    import random

    import numpy as np

    torch.set_rng_state(st["torch"])
    kind, keys, pos, has_gauss, gauss = st["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), int(pos), int(has_gauss), gauss))
    v, internal, g = json.loads(st["random"])
    random.setstate((v, tuple(internal), g))
