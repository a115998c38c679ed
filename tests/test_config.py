"""EnvConfig validation and the YAML presets."""

from __future__ import annotations

import dataclasses
import math

import pytest

from vreact.config import CAMERA_MODES, IMAGE_SIZE_RANGE, EnvConfig, Preset, load_preset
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


def test_cpu_preset():
    p = load_preset("cpu")
    assert isinstance(p, Preset) and p.name == "cpu"
    assert p.env.image_size == 64
    assert p.env.camera_mode == "agent"
    assert load_preset() == p


def test_paper_preset():
    p = load_preset("paper")
    assert p.name == "paper"
    assert p.env.image_size == 300
    assert p.backbone != load_preset("cpu").backbone


def test_preset_from_a_file(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(
        "name: mine\nenv:\n  image_size: 48\n  camera_mode: oracle\n  categories: [apple, Mug]\n"
    )
    p = load_preset(str(f))
    assert p.name == "mine"
    assert p.env.image_size == 48 and p.env.camera_mode == "oracle"
    assert p.env.categories == ("apple", "mug")


def test_preset_file_without_name_is_named_after_its_path(tmp_path):
    f = tmp_path / "anon.yaml"
    f.write_text("env:\n  image_size: 32\n")
    p = load_preset(str(f))
    assert p.name == str(f) and p.env.image_size == 32


def test_empty_preset_file_gives_defaults(tmp_path):
    f = tmp_path / "empty.yaml"
    f.write_text("")
    assert load_preset(str(f)).env == EnvConfig()


def test_malformed_yaml_raises_value_error(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("env: {image_size: 64\n  camera_mode: [agent\n")
    with pytest.raises(ValueError, match="malformed YAML") as exc:
        load_preset(str(f))
    assert str(f) in str(exc.value)


def test_top_level_must_be_a_mapping(tmp_path):
    f = tmp_path / "list.yaml"
    f.write_text("- a\n- b\n")
    with pytest.raises(ValueError, match="mapping"):
        load_preset(str(f))


def test_unknown_env_key_raises_value_error(tmp_path):
    f = tmp_path / "typo.yaml"
    f.write_text("env:\n  image_sise: 64\n")
    with pytest.raises(ValueError) as exc:
        load_preset(str(f))
    msg = str(exc.value)
    assert "image_sise" in msg and "image_size" in msg  # the typo and the allowed keys


def test_unknown_top_level_key_raises_value_error(tmp_path):
    f = tmp_path / "typo.yaml"
    f.write_text("name: x\nbackbon: small_cnn\n")
    with pytest.raises(ValueError, match="backbon"):
        load_preset(str(f))


def test_bad_value_in_file_raises_value_error(tmp_path):
    f = tmp_path / "big.yaml"
    f.write_text("env:\n  image_size: 1000\n")
    with pytest.raises(ValueError, match="1000"):
        load_preset(str(f))


def test_non_mapping_env_section_raises_value_error(tmp_path):
    f = tmp_path / "scalar_env.yaml"
    f.write_text("env: 64\n")
    with pytest.raises(ValueError, match="env"):
        load_preset(str(f))


def test_unknown_preset_name_raises_value_error():
    with pytest.raises(ValueError, match="gpu-huge"):
        load_preset("gpu-huge")
