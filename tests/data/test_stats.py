"""``vreact stats DIR``: per-category table, PNG plots and JSON."""

from __future__ import annotations

import json

import pytest
from datahelpers import EPISODES

from vreact.cli import main as cli_main
from vreact.data import stats
from vreact.world.objects import CATEGORIES, CATEGORY_NAMES


def test_stats_prints_plots_and_saves(reference, tmp_path, capsys):
    out = tmp_path / "stats"
    assert cli_main(["stats", str(reference), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "mass" in text and "bounce" in text and "0/1/2/3/4+ collisions" in text
    assert f"{EPISODES} episodes; difficulty: easy" in text
    for name in ("stats.png", "collisions.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    s = json.loads((out / "stats.json").read_text())
    assert s["episodes"] == EPISODES and list(s["per_category"]) == list(CATEGORY_NAMES)
    assert sum(c["episodes"] for c in s["per_category"].values()) == EPISODES
    assert abs(sum(s["difficulty_share"].values()) - 1) < 1e-9
    for name, c in s["per_category"].items():
        phys = CATEGORIES[name]
        assert (c["mass"], c["bounciness"], c["drag"], c["angular_drag"]) == (
            phys.mass,
            phys.restitution,
            phys.drag,
            phys.angular_drag,
        )
        assert sum(c["collisions_histogram"].values()) == c["episodes"]
        if c["episodes"]:
            assert c["mean_speed"] > 0 and c["mean_acceleration"] > 0


def test_stats_of_a_missing_directory_is_an_error(tmp_path, capsys):
    assert cli_main(["stats", str(tmp_path / "nope")]) == 2
    assert "nope: no such directory" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="no shards"):
        stats.dataset_stats(tmp_path)
