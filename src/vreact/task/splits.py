"""Scene and category splits (as the paper: rooms 0-19 train, 20-24 val, 25-29 test)."""

from __future__ import annotations

from vreact.world.objects import CATEGORY_NAMES, get_category

SPLITS: dict[str, tuple[int, ...]] = {
    "train": tuple(range(0, 20)),
    "val": tuple(range(20, 25)),
    "test": tuple(range(25, 30)),
}
# The paper's unseen-category experiment: train on 15 categories, test on these 5.
UNSEEN_CATEGORIES: tuple[str, ...] = ("basketball", "bowl", "bread", "candle", "watering_can")
SEEN_CATEGORIES: tuple[str, ...] = tuple(c for c in CATEGORY_NAMES if c not in UNSEEN_CATEGORIES)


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
