"""Which trained runs an agent loads, and the model shape (frame size) their checkpoint
JSON records: the env an agent runs in takes its frame size from there, never from a
second setting (a conflicting explicit ``--image-size`` is refused)."""

from __future__ import annotations

import json
from pathlib import Path

from vreact.errors import UsageError

# the JSON of each kind of run and where in it the frame size is
_SHAPE_FILES = {"forecaster": "forecaster.json", "cpp": "forecaster.json"}


def model_runs(name: str, agent_cfg=None, *, forecaster=None, model=None) -> dict[str, Path]:
    """The runs agent ``name`` loads whose frame size matters (role -> run directory): its
    forecaster (or CPP), or the model-free policy: the ones ``forecaster`` / ``model`` or
    ``agent_cfg`` name (default: the shipped ones). {} for an agent without models (or
    from outside)."""
    given_runs = {"forecaster": forecaster, "model": model}
    from vreact.agents import DEFAULT_RUNS, registry

    if name not in registry.names():
        return {}
    spec = registry.get(name)
    out = {}
    for option in ("forecaster", "model"):
        role = spec.role_of(option)
        if role is not None:
            given = given_runs[option] or getattr(agent_cfg, option, None)
            out[role] = Path(given) if given else DEFAULT_RUNS[role]
    return out


def recorded_shape(run: str | Path, role: str) -> dict:
    """The model shape (image_size, backbone, heads, ...) that run ``run`` of ``role``
    records in its JSON; {} when the file is missing or unreadable (loading the run then
    names the problem)."""
    path = Path(run) / _SHAPE_FILES.get(role, "config.json")
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(d, dict):
        return {}
    shape = d.get("model") if role in _SHAPE_FILES else d
    return shape if isinstance(shape, dict) else {}


def recorded_image_size(run: str | Path, role: str) -> int | None:
    size = recorded_shape(run, role).get("image_size")
    return size if isinstance(size, int) and not isinstance(size, bool) else None


def image_size_for(
    given: int | None, runs: dict[str, Path], flag: str = "--image-size"
) -> int | None:
    """The frame size of an env that runs the models ``runs`` (role -> run): theirs; a
    ``given`` size that differs is refused (the checkpoint knows what it was trained on).
    Without models (or recorded sizes): ``given`` (None: the env's default)."""
    sizes = {role: s for role, run in runs.items() if (s := recorded_image_size(run, role))}
    if not sizes:
        return given
    if len(set(sizes.values())) > 1:
        raise UsageError(
            "the models were trained on different frame sizes ("
            + ", ".join(f"{role} {runs[role]}: {s} px" for role, s in sizes.items())
            + "); pass models trained on the same size"
        )
    role, size = next(iter(sizes.items()))
    if given is not None and given != size:
        raise UsageError(
            f"{flag} {given} conflicts with the {role} {runs[role]}, trained on {size} px "
            f"frames; drop {flag} (the frame size is read from the checkpoint)"
        )
    return size
