"""The canonical throw table: 20K train / 5K val / 5K test throws, one row per throw.

**Ids.** ``0-19999`` train, ``20000-24999`` val, ``25000-29999`` test (a table made with other
sizes numbers its splits consecutively in the order train, val, test).

**Balance.** Within a split, every (scene, category) pair occurs equally often: the rows are
a Latin square (block ``b``, category ``c`` -> scene ``(b + c) mod n_scenes``) repeated,
truncated to the split's size and shuffled with a seeded permutation; so each category has
exactly ``n / 20`` throws (at most one apart when ``n`` is not a multiple of 20) and each
scene ``n / n_scenes`` (50 per (scene, category) pair in the canonical table).

**Per throw** (REFERENCE.md; :mod:`vreact.task.throws`): the launcher and the drone start
(2 m apart, the drone facing the launcher) are drawn uniformly from the scene's valid
placements (inside the room, clear of the walls and off the furniture;
:func:`~vreact.task.throws.sample_placement`), then force ~ U[40, 60] N, elevation
~ U[45, 60] deg, azimuth ~ U[-30, 30] deg.

**Unseen-category split** (column ``unseen_split``): ``"train"`` for the train-split throws
of the 15 seen categories (15,000), ``"test"`` for the test-split throws of basketball,
bowl, bread, candle and watering can (1,250), ``""`` otherwise.

**File.** Parquet (pyarrow; pandas and polars read it directly). The schema metadata key
``vreact.throw_table`` holds JSON: the format version, the seed and every generator
parameter. Columns: ``throw_id`` (int64), ``split``, ``scene`` (int32), ``category``,
``launcher_x``, ``launcher_y`` (m, room frame), ``heading`` (rad), ``force`` (N),
``elevation``, ``azimuth`` (deg), ``drone_x``, ``drone_y`` (m, derived: the drone's start),
``unseen_split``. :func:`row_to_throw` (``Throw(**throw_kwargs(row))``) turns a row (a dict,
e.g. from ``table.to_pylist()`` or pandas' ``to_dict("records")``) back into the exact
:class:`~vreact.task.throws.Throw` (float64 columns: bit-exact).

The whole table is a pure function of the seed (and the code of the rooms); the canonical one
(seed 0) is generated in-process in about two seconds and cached.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import vreact
from vreact.log import note
from vreact.task import throws as throw_sampler
from vreact.task.configs import ThrowsConfig
from vreact.task.splits import (
    SPLIT_SIZES,
    SPLITS,
    UNSEEN_CATEGORIES,
    resolve_categories,
    scenes_of,
)
from vreact.task.throws import Throw
from vreact.world import launcher as launcher_mod
from vreact.world.drone import START_HEIGHT
from vreact.world.objects import CATEGORY_NAMES

TABLE_FORMAT_VERSION = 1
METADATA_KEY = b"vreact.throw_table"
CANONICAL_SEED = 0

SCHEMA = pa.schema(
    [
        ("throw_id", pa.int64()),
        ("split", pa.string()),
        ("scene", pa.int32()),
        ("category", pa.string()),
        ("launcher_x", pa.float64()),
        ("launcher_y", pa.float64()),
        ("heading", pa.float64()),
        ("force", pa.float64()),
        ("elevation", pa.float64()),
        ("azimuth", pa.float64()),
        ("drone_x", pa.float64()),
        ("drone_y", pa.float64()),
        ("unseen_split", pa.string()),
    ]
)
COLUMNS = tuple(SCHEMA.names)


def generator_parameters(seed: int, sizes: dict[str, int]) -> dict:
    """Everything the table is a function of (stored in the file's metadata)."""
    return {
        "format_version": TABLE_FORMAT_VERSION,
        "seed": int(seed),
        "sizes": {s: int(sizes[s]) for s in SPLITS},
        "id_offsets": _offsets(sizes),
        "split_scenes": {s: list(SPLITS[s]) for s in SPLITS},
        "categories": list(CATEGORY_NAMES),
        "unseen_categories": list(UNSEEN_CATEGORIES),
        "force_range": list(throw_sampler.FORCE_RANGE),
        "elevation_range": list(throw_sampler.ELEVATION_RANGE),
        "azimuth_range": list(throw_sampler.AZIMUTH_RANGE),
        "launch_distance": launcher_mod.LAUNCH_DISTANCE,
        "launcher_height": launcher_mod.LAUNCHER_HEIGHT,
        "drone_start_height": START_HEIGHT,
        "placement_grid": throw_sampler.PLACEMENT_GRID,
        "placement_headings": throw_sampler.PLACEMENT_HEADINGS,
        "wall_margin_launcher": throw_sampler.WALL_MARGIN_LAUNCHER,
        "wall_margin_drone": throw_sampler.WALL_MARGIN_DRONE,
        "furniture_margin_launcher": throw_sampler.FURNITURE_MARGIN_LAUNCHER,
        "furniture_margin_drone": throw_sampler.FURNITURE_MARGIN_DRONE,
        "balance": "latin square of (scene, category) per split, seeded permutation",
        "vreact": vreact.__version__,
    }


def _offsets(sizes: dict[str, int]) -> dict[str, int]:
    out, start = {}, 0
    for s in SPLITS:
        out[s] = start
        start += int(sizes[s])
    return out


def _check_sizes(sizes: dict[str, int] | None) -> dict[str, int]:
    sizes = dict(SPLIT_SIZES if sizes is None else sizes)
    unknown = set(sizes) - set(SPLITS)
    if unknown:
        raise ValueError(f"unknown splits {sorted(unknown)} in sizes; allowed: {', '.join(SPLITS)}")
    for s in SPLITS:
        n = sizes.setdefault(s, 0)
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise ValueError(f"size of split {s!r} must be an integer >= 0, got {n!r}")
    return {s: int(sizes[s]) for s in SPLITS}


def _balanced_cells(n: int, n_scenes: int, n_cats: int) -> tuple[np.ndarray, np.ndarray]:
    """(scene index, category index) of ``n`` rows, before shuffling: a Latin square."""
    blocks = -(-n // n_cats)
    cat = np.tile(np.arange(n_cats), blocks)[:n]
    block = np.repeat(np.arange(blocks), n_cats)[:n]
    return (block + cat) % n_scenes, cat


def make_throw_table(seed: int = CANONICAL_SEED, sizes: dict[str, int] | None = None) -> pa.Table:
    """The throw table of ``seed`` with ``sizes`` rows per split (default 20K / 5K / 5K), as a
    pyarrow Table with the generator parameters in its schema metadata."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    sizes = _check_sizes(sizes)
    offsets = _offsets(sizes)
    cols: dict[str, list] = {c: [] for c in COLUMNS}
    for split_index, split in enumerate(SPLITS):
        n = sizes[split]
        scenes = scenes_of(split)
        scene_i, cat_i = _balanced_cells(n, len(scenes), len(CATEGORY_NAMES))
        rng = np.random.default_rng([int(seed), split_index, 0x7A0B1E])
        order = rng.permutation(n)
        for row, k in enumerate(order):
            scene = int(scenes[scene_i[k]])
            category = CATEGORY_NAMES[cat_i[k]]
            (lx, ly), heading = throw_sampler.sample_placement(throw_sampler._layout(scene), rng)
            force = float(rng.uniform(*throw_sampler.FORCE_RANGE))
            elevation = float(rng.uniform(*throw_sampler.ELEVATION_RANGE))
            azimuth = float(rng.uniform(*throw_sampler.AZIMUTH_RANGE))
            d = launcher_mod.LAUNCH_DISTANCE
            if split == "train" and category not in UNSEEN_CATEGORIES:
                unseen = "train"
            elif split == "test" and category in UNSEEN_CATEGORIES:
                unseen = "test"
            else:
                unseen = ""
            for c, v in (
                ("throw_id", offsets[split] + row),
                ("split", split),
                ("scene", scene),
                ("category", category),
                ("launcher_x", lx),
                ("launcher_y", ly),
                ("heading", heading),
                ("force", force),
                ("elevation", elevation),
                ("azimuth", azimuth),
                ("drone_x", lx + d * math.cos(heading)),
                ("drone_y", ly + d * math.sin(heading)),
                ("unseen_split", unseen),
            ):
                cols[c].append(v)
    meta = {METADATA_KEY: json.dumps(generator_parameters(seed, sizes)).encode()}
    return pa.Table.from_pydict(cols, schema=SCHEMA.with_metadata(meta))


def throw_kwargs(row: dict) -> dict:
    """The :class:`Throw` keyword arguments of a table row: ``Throw(**throw_kwargs(row))``."""
    return {
        "scene": int(row["scene"]),
        "category": str(row["category"]),
        "launcher_xy": (float(row["launcher_x"]), float(row["launcher_y"])),
        "heading": float(row["heading"]),
        "force": float(row["force"]),
        "elevation": float(row["elevation"]),
        "azimuth": float(row["azimuth"]),
        "throw_id": int(row["throw_id"]),
    }


def row_to_throw(row: dict) -> Throw:
    """The :class:`Throw` of a table row (a dict with at least the Throw columns)."""
    return Throw(**throw_kwargs(row))


def throw_to_row(throw: Throw) -> dict:
    """The Throw columns of ``throw`` (inverse of :func:`row_to_throw`)."""
    d = dataclasses.asdict(throw)
    lx, ly = d.pop("launcher_xy")
    return {**d, "launcher_x": float(lx), "launcher_y": float(ly)}


class ThrowTable:
    """A validated throw table (a pyarrow Table) with lookups by id and by split."""

    def __init__(self, table: pa.Table, source: str = "<in memory>"):
        self.source = source
        missing = [c for c in COLUMNS if c not in table.column_names]
        if missing:
            raise ValueError(f"{source}: not a vreact throw table (missing columns {missing})")
        raw = (table.schema.metadata or {}).get(METADATA_KEY)
        if raw is None:
            raise ValueError(
                f"{source}: no vreact throw-table metadata (key {METADATA_KEY.decode()}); "
                "write the table with `vreact throws --out PATH`"
            )
        self.params: dict = json.loads(raw)
        version = self.params.get("format_version")
        if version != TABLE_FORMAT_VERSION:
            raise ValueError(
                f"{source}: throw table format version {version!r}; this vreact reads version "
                f"{TABLE_FORMAT_VERSION}: regenerate it with `vreact throws --out PATH`"
            )
        self.table = table.select(list(COLUMNS))
        self._cols = {c: self.table.column(c).to_pylist() for c in COLUMNS}
        ids = np.asarray(self._cols["throw_id"], dtype=np.int64)
        if len(np.unique(ids)) != len(ids):
            raise ValueError(f"{source}: duplicate throw ids")
        self._ids = ids
        self._row_of = {int(i): r for r, i in enumerate(ids)}

    @property
    def seed(self) -> int:
        return int(self.params["seed"])

    def __len__(self) -> int:
        return len(self._ids)

    def __contains__(self, throw_id: object) -> bool:
        return isinstance(throw_id, int | np.integer) and int(throw_id) in self._row_of

    @property
    def ids(self) -> np.ndarray:
        return self._ids.copy()

    def _row_index(self, throw_id: int) -> int:
        if isinstance(throw_id, bool) or not isinstance(throw_id, int | np.integer):
            raise ValueError(f"a throw id is an integer, got {throw_id!r}")
        r = self._row_of.get(int(throw_id))
        if r is None:
            lo, hi = (int(self._ids.min()), int(self._ids.max())) if len(self) else (0, -1)
            raise ValueError(
                f"unknown throw id {throw_id!r}: {self.source} has {len(self)} throws with ids "
                f"{lo}..{hi}"
            )
        return r

    def row(self, throw_id: int) -> dict:
        r = self._row_index(throw_id)
        return {c: self._cols[c][r] for c in COLUMNS}

    def throw(self, throw_id: int) -> Throw:
        return row_to_throw(self.row(throw_id))

    def split_ids(self, split: str, categories: Any = None) -> np.ndarray:
        """Throw ids of ``split`` (in table order), optionally only ``categories``
        (names, ``"seen"`` or ``"unseen"``)."""
        scenes_of(split)  # unknown splits raise
        keep = np.asarray([s == split for s in self._cols["split"]], dtype=bool)
        if categories is not None:
            cats = set(resolve_categories(categories))
            keep &= np.asarray([c in cats for c in self._cols["category"]], dtype=bool)
        return self._ids[keep]

    def throws(self, ids: Iterable[int]) -> list[Throw]:
        return [self.throw(int(i)) for i in ids]

    def digest(self) -> str:
        """SHA-256 of the table's content (columns and parameters), 16 hex digits."""
        return _digest(self.table, self.params)

    def write(self, path: str | Path) -> Path:
        return write_throw_table(self.table, path)


def _digest(table: pa.Table, params: dict) -> str:
    h = hashlib.sha256(json.dumps(params, sort_keys=True).encode())
    for c in COLUMNS:
        h.update(c.encode())
        h.update(json.dumps(table.column(c).to_pylist()).encode())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=4)
def _made(seed: int) -> ThrowTable:
    return ThrowTable(make_throw_table(seed), source=f"the canonical throw table (seed {seed})")


def canonical_table() -> ThrowTable:
    """The canonical table (seed 0, 20K / 5K / 5K), generated once per process."""
    return _made(CANONICAL_SEED)


def load_throw_table(path: str | Path | ThrowTable | None = None) -> ThrowTable:
    """The throw table in ``path`` (parquet), or the canonical in-memory one for None."""
    if path is None:
        return canonical_table()
    if isinstance(path, ThrowTable):
        return path
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no throw table at {p}; write one with `vreact throws --out {p}`")
    try:
        table = pq.read_table(p)
    except (pa.ArrowInvalid, OSError) as e:
        raise ValueError(f"{p} is not a readable parquet file ({e})") from e
    return ThrowTable(table, source=str(p))


def throw_by_id(throw_id: int, table: str | Path | ThrowTable | None = None) -> Throw:
    """The Throw with this id in ``table`` (default: the canonical table)."""
    return load_throw_table(table).throw(throw_id)


def write_throw_table(table: pa.Table, path: str | Path) -> Path:
    """Write ``table`` as parquet, atomically (a temporary file renamed over ``path``)."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"--out {p} is a directory; give a file name such as {p}/throws.parquet")
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    pq.write_table(table, tmp, compression="zstd")
    tmp.replace(p)
    return p


def summary_lines(t: ThrowTable) -> list[str]:
    lines = [f"{len(t)} throws (format version {TABLE_FORMAT_VERSION}, seed {t.seed})"]
    splits = t._cols["split"]
    cats = t._cols["category"]
    for s in SPLITS:
        idx = [i for i, v in enumerate(splits) if v == s]
        if not idx:
            continue
        counts = {c: 0 for c in CATEGORY_NAMES}
        for i in idx:
            counts[cats[i]] += 1
        ids = t._ids[idx]
        lines.append(
            f"  {s}: {len(idx)} throws, ids {ids.min()}..{ids.max()}, per category "
            f"{min(counts.values())}..{max(counts.values())}"
        )
    unseen = t._cols["unseen_split"]
    lines.append(
        f"  unseen-category split: train {unseen.count('train')} (15 seen categories), "
        f"test {unseen.count('test')} ({', '.join(UNSEEN_CATEGORIES)})"
    )
    return lines


def main(cfg: dict | ThrowsConfig) -> Path:
    """``vreact throws``: ``cfg`` a :class:`~vreact.task.configs.ThrowsConfig` or a dict of
    its fields ``out`` (required), ``seed`` (default: the canonical table's)."""
    from vreact import checks
    from vreact.configs import as_dict, from_dict

    cfg = as_dict(from_dict(ThrowsConfig, cfg, "throws"))
    out = cfg["out"]
    if not out:
        raise ValueError("throws needs --out PATH (a .parquet file)")

    seed = cfg.get("seed")
    seed = CANONICAL_SEED if seed is None else checks.count(seed, "--seed", 0)
    checks.out_file(out, suffix=".parquet")
    t = canonical_table() if seed == CANONICAL_SEED else ThrowTable(make_throw_table(seed))
    path = t.write(out)
    for line in summary_lines(t):
        print(line)
    note(f"wrote {path} (digest {t.digest()})")
    return path
