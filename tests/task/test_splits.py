"""Scene and category splits."""

from __future__ import annotations

import pytest

from vreact.task.splits import (
    SEEN_CATEGORIES,
    SPLITS,
    UNSEEN_CATEGORIES,
    resolve_categories,
    scenes_of,
    split_of_scene,
)
from vreact.world.objects import CATEGORY_NAMES


def test_scene_splits_partition_the_thirty_rooms():
    assert scenes_of("train") == tuple(range(20))
    assert scenes_of("val") == tuple(range(20, 25))
    assert scenes_of("test") == tuple(range(25, 30))
    every = [s for split in SPLITS.values() for s in split]
    assert sorted(every) == list(range(30))
    for split, scenes in SPLITS.items():
        assert all(split_of_scene(s) == split for s in scenes)


def test_unknown_split_raises_naming_it():
    with pytest.raises(ValueError, match="validation"):
        scenes_of("validation")


def test_seen_and_unseen_categories():
    assert len(UNSEEN_CATEGORIES) == 5 and len(SEEN_CATEGORIES) == 15
    assert set(SEEN_CATEGORIES) | set(UNSEEN_CATEGORIES) == set(CATEGORY_NAMES)
    assert not set(SEEN_CATEGORIES) & set(UNSEEN_CATEGORIES)


@pytest.mark.parametrize(
    "spec, expected",
    [
        (None, CATEGORY_NAMES),
        ("all", CATEGORY_NAMES),
        ("seen", SEEN_CATEGORIES),
        ("unseen", UNSEEN_CATEGORIES),
        ("apple", ("apple",)),
        ("Apple,GlassBottle", ("apple", "glass_bottle")),
        (["Basketball", "watering can"], ("basketball", "watering_can")),
        (("mug",), ("mug",)),
    ],
)
def test_resolve_categories(spec, expected):
    assert resolve_categories(spec) == tuple(expected)


@pytest.mark.parametrize("bad", [[], "", ","])
def test_empty_category_list_raises(bad):
    with pytest.raises(ValueError, match="empty"):
        resolve_categories(bad)


def test_unknown_category_raises_naming_it():
    with pytest.raises(ValueError, match="frisbee"):
        resolve_categories(["apple", "frisbee"])
