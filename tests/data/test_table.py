"""The throw table: determinism, sizes and balance, valid placements, the unseen-category
split, the parquet file (round trip, metadata) and look-ups by id."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from vreact.cli import main as cli_main
from vreact.task import table as tb
from vreact.task.splits import SEEN_CATEGORIES, SPLITS, UNSEEN_CATEGORIES
from vreact.task.throws import (
    AZIMUTH_RANGE,
    ELEVATION_RANGE,
    FORCE_RANGE,
    FURNITURE_MARGIN_DRONE,
    FURNITURE_MARGIN_LAUNCHER,
    WALL_MARGIN_DRONE,
    WALL_MARGIN_LAUNCHER,
    Throw,
    _layout,
)
from vreact.world.launcher import LAUNCH_DISTANCE
from vreact.world.objects import CATEGORY_NAMES

SMALL = {"train": 60, "val": 25, "test": 45}


@pytest.fixture(scope="module")
def small():
    return tb.make_throw_table(3, SMALL)


@pytest.fixture(scope="module")
def canonical():
    return tb.canonical_table()


def test_small_table_is_deterministic_and_depends_on_the_seed(small):
    assert tb.make_throw_table(3, SMALL).equals(small, check_metadata=True)
    other = tb.make_throw_table(4, SMALL)
    assert not other.equals(small)
    assert other.column("throw_id").equals(small.column("throw_id"))


def test_small_table_sizes_ids_and_balance(small):
    assert small.num_rows == sum(SMALL.values())
    rows = small.to_pylist()
    assert [r["throw_id"] for r in rows] == list(range(small.num_rows))
    start = 0
    for split, n in SMALL.items():
        part = [r for r in rows if r["split"] == split]
        assert [r["throw_id"] for r in part] == list(range(start, start + n))
        start += n
        counts = Counter(r["category"] for r in part)
        want = {c: n // 20 + (1 if i < n % 20 else 0) for i, c in enumerate(CATEGORY_NAMES)}
        assert sorted(counts.values()) == sorted(want.values())  # at most one apart
        assert {r["scene"] for r in part} <= set(SPLITS[split])


def test_canonical_table_counts(canonical):
    assert len(canonical) == 30_000
    assert canonical.seed == 0
    rows = canonical.table.to_pylist()
    offsets = {"train": 0, "val": 20_000, "test": 25_000}
    for split, n in tb.SPLIT_SIZES.items():
        ids = canonical.split_ids(split)
        assert len(ids) == n and list(ids) == list(range(offsets[split], offsets[split] + n))
        part = [r for r in rows if r["split"] == split]
        cats = Counter(r["category"] for r in part)
        assert set(cats) == set(CATEGORY_NAMES) and set(cats.values()) == {n // 20}
        scenes = Counter(r["scene"] for r in part)
        assert set(scenes) == set(SPLITS[split])
        assert set(scenes.values()) == {n // len(SPLITS[split])}
        pairs = Counter((r["scene"], r["category"]) for r in part)
        assert set(pairs.values()) == {50}  # every (scene, category) pair equally often


def test_canonical_parameters_are_in_range_and_placements_valid(canonical):
    rows = canonical.table.to_pylist()
    f = np.array([r["force"] for r in rows])
    el = np.array([r["elevation"] for r in rows])
    az = np.array([r["azimuth"] for r in rows])
    for values, (lo, hi) in ((f, FORCE_RANGE), (el, ELEVATION_RANGE), (az, AZIMUTH_RANGE)):
        assert values.min() >= lo and values.max() <= hi
        assert values.min() < lo + 0.01 * (hi - lo) and values.max() > hi - 0.01 * (hi - lo)
    for r in rows:
        layout = _layout(r["scene"])
        lx, ly, h = r["launcher_x"], r["launcher_y"], r["heading"]
        dx, dy = r["drone_x"], r["drone_y"]
        assert math.isclose(math.hypot(dx - lx, dy - ly), LAUNCH_DISTANCE, abs_tol=1e-9)
        assert math.isclose(math.atan2(dy - ly, dx - lx), h, abs_tol=1e-9)
        assert layout.contains(lx, ly, WALL_MARGIN_LAUNCHER)
        assert layout.contains(dx, dy, WALL_MARGIN_DRONE)
        assert not layout.blocked(lx, ly, FURNITURE_MARGIN_LAUNCHER)
        assert not layout.blocked(dx, dy, FURNITURE_MARGIN_DRONE)
        # the drone starts on the heading, so it faces back along it, at the launcher
        throw = tb.row_to_throw(r)
        assert np.allclose(throw.drone_start[:2], [dx, dy])


def test_unseen_category_split(canonical):
    rows = canonical.table.to_pylist()
    train = [r for r in rows if r["unseen_split"] == "train"]
    test = [r for r in rows if r["unseen_split"] == "test"]
    assert len(train) == 15_000 and len(test) == 1_250
    assert {r["split"] for r in train} == {"train"} and {r["split"] for r in test} == {"test"}
    assert {r["category"] for r in train} == set(SEEN_CATEGORIES)
    assert {r["category"] for r in test} == set(UNSEEN_CATEGORIES)
    assert all(r["unseen_split"] == "" for r in rows if r["split"] == "val")
    assert list(canonical.split_ids("train", "seen")) == [r["throw_id"] for r in train]
    assert list(canonical.split_ids("test", "unseen")) == [r["throw_id"] for r in test]


def test_parquet_round_trip_keeps_rows_metadata_and_throws(small, tmp_path):
    path = tb.write_throw_table(small, tmp_path / "t.parquet")
    back = pq.read_table(path)
    assert back.equals(small)
    meta = json.loads(back.schema.metadata[tb.METADATA_KEY])
    assert meta["format_version"] == tb.TABLE_FORMAT_VERSION and meta["seed"] == 3
    assert meta["sizes"] == SMALL and meta["force_range"] == list(FORCE_RANGE)
    t = tb.load_throw_table(path)
    assert t.digest() == tb.ThrowTable(small).digest()
    for row in back.to_pylist():
        throw = t.throw(row["throw_id"])
        assert throw == tb.row_to_throw(row)
        assert Throw(**tb.throw_kwargs(row)) == throw
        assert tb.throw_to_row(throw) == {k: row[k] for k in tb.throw_to_row(throw)}
        assert Throw.from_dict(throw.to_dict()) == throw


def test_lookup_by_id_and_unknown_ids(canonical):
    assert tb.throw_by_id(20_000).throw_id == 20_000
    assert tb.throw_by_id(20_000).scene in SPLITS["val"]
    assert canonical.throw(29_999) == tb.row_to_throw(canonical.row(29_999))
    for bad in (30_000, -1):
        with pytest.raises(ValueError, match=f"unknown throw id {bad}.*0..29999"):
            canonical.throw(bad)
    with pytest.raises(ValueError, match="integer"):
        canonical.throw(True)
    with pytest.raises(ValueError, match="unknown split"):
        canonical.split_ids("training")


def test_bad_files_are_refused(small, tmp_path):
    with pytest.raises(FileNotFoundError, match="vreact throws"):
        tb.load_throw_table(tmp_path / "missing.parquet")
    plain = tmp_path / "plain.parquet"
    pq.write_table(small.replace_schema_metadata(None), plain)
    with pytest.raises(ValueError, match="metadata"):
        tb.load_throw_table(plain)
    meta = json.loads(small.schema.metadata[tb.METADATA_KEY])
    old = tmp_path / "old.parquet"
    meta["format_version"] = 0
    pq.write_table(small.replace_schema_metadata({tb.METADATA_KEY: json.dumps(meta)}), old)
    with pytest.raises(ValueError, match="format version 0"):
        tb.load_throw_table(old)
    junk = tmp_path / "junk.parquet"
    junk.write_text("not parquet")
    with pytest.raises(ValueError, match="not a readable parquet"):
        tb.load_throw_table(junk)
    no_col = tmp_path / "nocol.parquet"
    pq.write_table(small.drop(["force"]), no_col)
    with pytest.raises(ValueError, match="missing columns"):
        tb.load_throw_table(no_col)
    with pytest.raises(ValueError, match="seed"):
        tb.make_throw_table(-1, SMALL)
    with pytest.raises(ValueError, match="unknown splits"):
        tb.make_throw_table(0, {"training": 3})


def test_cli_throws_writes_the_canonical_table(tmp_path, capsys, canonical):
    out = tmp_path / "throws.parquet"
    assert cli_main(["throws", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "train: 20000 throws" in text and "test 1250" in text
    back = pq.read_table(out)
    assert back.num_rows == 30_000 and back.schema.names == list(tb.COLUMNS)
    assert back.column("throw_id").equals(canonical.table.column("throw_id"))
    assert tb.load_throw_table(out).digest() == canonical.digest()
    assert pa.types.is_string(back.schema.field("category").type)
    assert cli_main(["throws", "--out", str(tmp_path)]) == 2  # a directory
