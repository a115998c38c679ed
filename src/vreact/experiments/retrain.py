"""The retrain plan (``--retrain``): per changed condition, record training data under it,
train the forecaster, and (ours-full) train the action sampler against it, into
``OUT/models/<condition>/``. Steps are shared where their inputs are equal; the forecast-
error experiment's test recording is a step too."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vreact.experiments.catalogue import Experiment, fmt_value
from vreact.experiments.settings import DEFAULT_FORECAST_DATA
from vreact.jobs import jsonable


@dataclass
class Step:
    """One retrain step: ``kind`` generate | forecaster | sampler, its trainer cfg."""

    kind: str
    out: str
    cfg: dict


def retrain_condition(exp: Experiment, ev: dict) -> tuple[str, dict]:
    """(condition directory name, {movement_noise, categories}) of the training data."""
    noise = float(ev["movement_noise"])
    cats = "seen" if exp.name == "unseen" else None
    parts = []
    if noise:
        parts.append(f"noise-{fmt_value(noise)}")
    if cats:
        parts.append("seen-categories")
    return ("_".join(parts) or "default"), {"movement_noise": noise, "categories": cats}


def retrain_steps(
    exp: Experiment, method: str, ev: dict, settings: dict, out: Path, preset: str, workers: int
) -> tuple[str, list[Step], dict, list[str]]:
    """(condition, steps, model runs, notes) that retrain ``method`` for the cell ``ev``."""
    cond, data = retrain_condition(exp, ev)
    root = (out / "models" / cond).resolve()
    size = settings["image_size"]
    # the training seed (--train-seed: data, forecaster and sampler; the training spread);
    # by default the experiment's seed, and then the recipes as they always were
    train_seed = settings.get("train_seed")
    seed = settings["seed"] if train_seed is None else train_seed
    steps = []
    for split, n in (("train", settings["train_episodes"]), ("val", settings["val_episodes"])):
        gcfg = {
            "split": split,
            "episodes": n,
            "policy": "mixed",
            "workers": workers,
            "seed": seed,
            "image_size": size,
            "movement_noise": data["movement_noise"],
            "categories": data["categories"],
            "out": str(root / f"data-{split}"),
        }
        if split == "train" and settings["train_camera_offset_deg"]:
            gcfg["camera_offset_deg"] = settings["train_camera_offset_deg"]
        steps.append(Step("generate", gcfg["out"], gcfg))
    fcfg = {
        "data": str(root / "data-train"),
        "val_data": str(root / "data-val"),
        "preset": preset,
        "image_size": size,
        **settings["retrain_options"]["forecaster"],
        **({} if train_seed is None else {"seed": train_seed}),
        "out": str(root / "forecaster"),
    }
    steps.append(Step("forecaster", fcfg["out"], fcfg))
    models = {"forecaster": fcfg["out"]}
    # relative to the experiment dir, like every recorded path (a copied dir stays true)
    notes = [f"retrained under condition {cond} into models/{cond}"]
    if method == "ours-full":
        mob = float(ev["mobility"])
        scfg = {
            "forecaster": fcfg["out"],
            "preset": preset,
            "mobility": mob,
            "image_size": size,
            "seed": seed,
            **settings["retrain_options"]["sampler"],
            "out": str(root / f"sampler-mob{fmt_value(mob)}"),
        }
        if data["movement_noise"]:  # only when set: the default condition's recipe unchanged
            scfg["movement_noise"] = data["movement_noise"]
        if data["categories"]:
            scfg["categories"] = data["categories"]
        steps.append(Step("sampler", scfg["out"], scfg))
        models["sampler"] = scfg["out"]
    return cond, steps, models, notes


def forecast_data_plan(
    cfg: dict, out: Path, preset: str, settings: dict, saved: dict | None
) -> tuple[str, Step | None]:
    """(recordings dir, generate step or None) of the forecast-error experiment."""
    if cfg.get("data"):
        if not Path(cfg["data"]).exists():
            raise FileNotFoundError(
                f"no recordings at {cfg['data']}; record some with `vreact "
                "generate --split test --episodes 200 --out DIR`"
            )
        return str(Path(cfg["data"]).resolve()), None
    if saved and saved.get("forecast_data"):
        return saved["forecast_data"], None
    default = DEFAULT_FORECAST_DATA[preset]
    if default and Path(default).exists():
        return str(Path(default).resolve()), None
    target = (out / "data" / "forecast-test").resolve()
    gcfg = {
        "split": "test",
        "episodes": int(cfg.get("episodes") or settings["record_episodes"]),
        "policy": "mixed",
        "workers": int(cfg.get("workers") or 1),
        "seed": settings["seed"],
        "image_size": settings["image_size"],
        "out": str(target),
    }
    return str(target), Step("generate", str(target), gcfg)


def steps_of(cells: list) -> list[Step]:
    """The retrain steps the runnable ``cells`` (:class:`Cell` list) need, each once, in
    plan order."""
    steps: dict[str, Step] = {}
    for c in cells:
        if c.skip:
            continue
        for s in c.steps:
            if s.out in steps and jsonable(steps[s.out].cfg) != jsonable(s.cfg):
                raise AssertionError(f"two retrain steps write {s.out} differently")
            steps.setdefault(s.out, s)
    return list(steps.values())
