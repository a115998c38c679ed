"""EnvConfig validation (the presets and job configs: test_configs.py)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from vreact.config import CAMERA_MODES, IMAGE_SIZE_RANGE, EnvConfig
from vreact.task.splits import SEEN_CATEGORIES


def test_defaults():
    c = EnvConfig()
    assert c.split == "train" and c.image_size == 64 and c.camera_mode == "agent"
    assert c.mobility == 1.0 and c.movement_noise == 0.0 and c.proprioception is False
    assert c.categories is None and c.launch_tau > 0
    assert CAMERA_MODES == ("agent", "fixed", "oracle")


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        EnvConfig().image_size = 32


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"split": "training"}, "training"),
        ({"image_size": 8}, "got 8"),
        ({"image_size": 1000}, "got 1000"),
        ({"image_size": 64.0}, r"got 64\.0"),
        ({"image_size": True}, "True"),
        ({"camera_mode": "chase"}, "chase"),
        ({"mobility": 0}, "mobility must be in .*got 0"),
        ({"mobility": 1.5}, r"got 1\.5"),
        ({"mobility": -0.5}, r"got -0\.5"),
        ({"mobility": math.nan}, "nan"),
        ({"movement_noise": -0.1}, r"got -0\.1"),
        ({"movement_noise": math.inf}, "inf"),
        ({"launch_tau": 0.0}, "launch_tau"),
        ({"launch_tau": 2.0}, "launch_tau"),
        ({"categories": ["frisbee"]}, "frisbee"),
        ({"categories": []}, "empty"),
    ],
)
def test_bad_values_raise_with_the_value_in_the_message(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        EnvConfig(**kwargs)


def test_error_messages_give_the_allowed_range():
    with pytest.raises(ValueError) as exc:
        EnvConfig(image_size=8)
    lo, hi = IMAGE_SIZE_RANGE
    assert f"[{lo}, {hi}]" in str(exc.value)
    with pytest.raises(ValueError) as exc:
        EnvConfig(camera_mode="chase")
    assert all(m in str(exc.value) for m in CAMERA_MODES)
    with pytest.raises(ValueError) as exc:
        EnvConfig(split="training")
    assert all(s in str(exc.value) for s in ("train", "val", "test"))


@pytest.mark.parametrize("size", [IMAGE_SIZE_RANGE[0], 64, 300, IMAGE_SIZE_RANGE[1]])
def test_image_size_bounds_are_inclusive(size):
    assert EnvConfig(image_size=size).image_size == size


def test_categories_are_canonicalised():
    assert EnvConfig(categories=["GlassBottle", "apple"]).categories == ("glass_bottle", "apple")
    assert EnvConfig(categories="seen").categories == SEEN_CATEGORIES
    assert EnvConfig(mobility=0.25).mobility == 0.25


def test_non_numeric_launch_tau_raises_value_error():
    with pytest.raises(ValueError, match="launch_tau"):
        EnvConfig(launch_tau="fast")
