"""Scene and category splits (as the paper: rooms 0-19 train, 20-24 val, 25-29 test)."""

from __future__ import annotations

from typing import Any

from vreact import checks
from vreact.world.objects import CATEGORY_NAMES, get_category
from vreact.world.room import N_SCENES

SPLITS: dict[str, tuple[int, ...]] = {
    "train": tuple(range(0, 20)),
    "val": tuple(range(20, 25)),
    "test": tuple(range(25, 30)),
}
# throws per split in the canonical throw table (:mod:`vreact.task.table`)
SPLIT_SIZES: dict[str, int] = {"train": 20_000, "val": 5_000, "test": 5_000}
# The paper's unseen-category experiment: train on 15 categories, test on these 5.
UNSEEN_CATEGORIES: tuple[str, ...] = ("basketball", "bowl", "bread", "candle", "watering_can")
SEEN_CATEGORIES: tuple[str, ...] = tuple(c for c in CATEGORY_NAMES if c not in UNSEEN_CATEGORIES)


def split_of_scene(index: int) -> str:
    """The split of scene ``index``: 0-19 train, 20-24 val, 25-29 test."""
    for split, scenes in SPLITS.items():
        if index in scenes:
            return split
    raise ValueError(f"scene index {index} out of range; allowed: 0..{N_SCENES - 1}")


def scenes_of(split: str) -> tuple[int, ...]:
    """Scene indices of a split."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; allowed: {', '.join(SPLITS)}")
    return SPLITS[split]


def resolve_categories(categories: str | list[str] | tuple[str, ...] | None) -> tuple[str, ...]:
    """Canonical category names; ``None`` or ``"all"`` is all 20, ``"seen"`` and ``"unseen"``
    the paper's 15 / 5 split."""
    if categories is None or categories == "all":
        return CATEGORY_NAMES
    if categories == "seen":
        return SEEN_CATEGORIES
    if categories == "unseen":
        return UNSEEN_CATEGORIES
    if isinstance(categories, str):
        categories = [c for c in categories.split(",") if c.strip()]
    try:
        names = tuple(get_category(c).name for c in categories)
    except ValueError as e:
        raise ValueError(f"--categories {','.join(map(str, categories))!r}: {e}") from e
    if not names:
        raise ValueError(
            "--categories: the category list is empty; name at least one category "
            "(a comma list, seen, unseen or all)"
        )
    return names


MAX_REPEATS = 100  # R: repeats of the same K throws (the paper reports 3)


def run_counts(
    split: str,
    episodes: Any,
    repeats: Any = 1,
    workers_: Any = 1,
    seed: Any = 0,
    flag: str = "--episodes",
) -> tuple[int, int, int, int]:
    """(episodes, repeats, workers, seed) of an evaluation or recording on ``split``:
    at most the split's throws (the throw table's sizes), at least 1 each."""
    n = SPLIT_SIZES.get(split)
    why = f" (the {split} split has {n} throws)" if n else ""
    return (
        checks.count(episodes, flag, 1, n, why),
        checks.count(repeats, "--repeats", 1, MAX_REPEATS),
        checks.workers(workers_),
        checks.count(seed, "--seed", 0),
    )
