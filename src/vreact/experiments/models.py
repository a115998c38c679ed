"""The model runs an experiment evaluates: the preset's defaults, the commands that make a
missing one, and the checks that refuse a missing, wrong-size or unfit one."""

from __future__ import annotations

from pathlib import Path

from vreact.experiments.catalogue import METHOD_ROLES
from vreact.experiments.settings import PRESET_SETTINGS
from vreact.jobs import read_json_dict

MODEL_FILES = {
    "forecaster": ("forecaster.json", "forecaster.safetensors"),
    "cpp": ("forecaster.json", "forecaster.safetensors"),
    "sampler": ("sampler.json", "sampler.safetensors"),
    "modelfree": ("config.json", "policy.safetensors"),
    "long_head": ("long_head.json", "long_head.safetensors"),
}


def default_models(preset: str) -> dict[str, str]:
    """The model runs a preset evaluates by default (role -> run directory)."""
    from vreact.agents import CHECKPOINTS, DEFAULT_RUNS

    if preset == "cpu":
        return {role: str(path) for role, path in DEFAULT_RUNS.items()}
    return {role: str(CHECKPOINTS / f"{role}_paper") for role in DEFAULT_RUNS}


def make_command(role: str, run: str, preset: str, models: dict) -> str:
    """The command(s) that produce model run ``run`` for ``role``."""
    size = PRESET_SETTINGS[preset]["image_size"]
    train, val = (
        ("runs/data/train", "runs/data/val")
        if preset == "cpu"
        else (
            "runs/data/train_paper",
            "runs/data/val_paper",
        )
    )
    episodes = (2000, 300) if preset == "cpu" else (20000, 5000)
    data = (
        f"vreact generate --split train --episodes {episodes[0]} --image-size {size} "
        f"--workers 2 --out {train} && vreact generate --split val --episodes {episodes[1]} "
        f"--image-size {size} --workers 2 --out {val} && "
    )
    fc = f"vreact train forecaster --data {train} --val-data {val} --preset {preset}"
    if role == "forecaster":
        return data + f"{fc} --out {run}"
    if role == "cpp":
        return data + f"{fc} --heads position --out {run}"
    if role == "long_head":
        fc_run = models["forecaster"]
        return (
            f"vreact train long-head --forecaster {fc_run} --episodes 2000 --val-episodes 200 "
            f"--seed 1 --loss l2 --out {run}"
        )
    if role == "sampler":
        fc_run = models["forecaster"]
        return f"vreact train sampler --forecaster {fc_run} --preset {preset} --out {run}"
    return f"vreact train modelfree --preset {preset} --image-size {size} --out {run}"


def model_weights(models: dict) -> dict:
    """role -> sha256 of its weights file (the ``weights_sha256`` its JSON records, else
    hashed here; None when the run is missing): models identified by content."""
    from vreact.checks import HASH_KEY, sha256

    out = {}
    for role, run in models.items():
        cfg_name, w_name = MODEL_FILES[role]
        meta = read_json_dict(Path(run) / cfg_name) or {}
        rec = meta.get(HASH_KEY)
        rec = rec.get(w_name) if isinstance(rec, dict) else rec
        w = Path(run) / w_name
        out[role] = rec if isinstance(rec, str) else (sha256(w) if w.is_file() else None)
    return out


def missing_model_files(run: str, role: str) -> list[str]:
    return [str(Path(run) / f) for f in MODEL_FILES[role] if not (Path(run) / f).is_file()]


def model_image_size(run: str, role: str) -> int | None:
    """The frame size a model run was trained on, where its config says."""
    if role in ("forecaster", "cpp"):
        d = read_json_dict(Path(run) / "forecaster.json") or {}
        return (d.get("model") or {}).get("image_size")
    if role == "modelfree":
        return (read_json_dict(Path(run) / "config.json") or {}).get("image_size")
    return None


def sampler_mismatch(run: str, mobility: float, horizon: int) -> str | None:
    """Why the sampler in ``run`` cannot fly (mobility, horizon), or None."""
    from vreact.world.drone import MAX_ACCELERATION

    cfg = (read_json_dict(Path(run) / "sampler.json") or {}).get("sampler") or {}
    acc = cfg.get("max_acceleration")
    if acc is not None and abs(float(acc) - MAX_ACCELERATION * mobility) > 1e-6:
        return (
            f"the sampler {run} was trained for {float(acc):g} m/s^2 "
            f"({float(acc) / MAX_ACCELERATION:.0%} mobility), this cell flies {mobility:.0%}: "
            "run with --retrain to train a sampler for it"
        )
    h = cfg.get("horizon")
    if h is not None and int(h) != int(horizon):
        return f"the sampler {run} reads H = {h} forecasts, this cell plans with H = {horizon}"
    return None


def check_models(cells: list, models: dict, preset: str, image_size: int) -> None:
    """Refuse missing (or wrong-size) model runs the selected cells (:class:`Cell` list)
    evaluate, naming the command that makes each; runs a retrain step makes are not
    checked."""
    produced = {s.out for c in cells for s in c.steps}
    needed: dict[tuple[str, str], list[str]] = {}
    for c in cells:
        methods = (c.axes["method"],)
        for role in (r for m in methods for r in METHOD_ROLES.get(m, ())):
            run = models[role]
            if c.models_source == "retrained" and role in ("forecaster", "sampler"):
                continue
            if run in produced:
                continue
            needed.setdefault((role, run), []).append(c.name)
    problems = []
    for (role, run), names in needed.items():
        missing = missing_model_files(run, role)
        if missing:
            problems.append(
                f"the {role} run {run} is missing ({', '.join(missing)}), needed by "
                f"{', '.join(names[:3])}{' ...' if len(names) > 3 else ''}; make it with: "
                f"{make_command(role, run, preset, models)}"
            )
            continue
        size = model_image_size(run, role)
        if size is not None and int(size) != int(image_size):
            raise ValueError(
                f"the {role} run {run} was trained on {size} px frames but the {preset} preset "
                f"renders {image_size} px; pass models of that preset (--forecaster, --cpp, "
                f"--sampler-run, --model) or --image-size {size}"
            )
    if problems:
        raise FileNotFoundError("missing model runs: " + "; ".join(problems))
