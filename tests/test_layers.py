"""Layers point one way: no import cycle in src/vreact, no lower layer importing a higher one.

Every module of src/vreact is parsed with ``ast``; every ``import`` / ``from ... import`` of a
vreact module counts, at module level or inside a function (a function-local import is still
a dependency, only a later one). ``from vreact.pkg import name`` counts as an import of
``vreact.pkg.name`` when that is a module, else of ``vreact.pkg``.

The layer order, lowest first (a module may import its own layer or a lower one):

0. infrastructure: ``vreact`` (package root), ``errors``, ``checks``, ``extras``, ``jobs``,
   ``configs`` (the config machinery and the presets as data)
1. ``world``: physical things (rooms, furniture, objects, drone, launcher mechanics, rendering)
2. ``task``: throws, placements, splits, the throw table, catch rules, calibration, ``vreact
   scenes``, the task jobs' configs; ``config`` (the env's settings)
3. ``env``: the gymnasium environment
4. ``plan``: dynamics, samplers, MPC
5. policy packages: ``forecast``, ``modelfree``
6. ``agents``
7. ``data``: datasets and shards
8. ``export``: datasets to other formats
9. ``train``
10. ``eval``
11. ``experiments``
12. ``report``
13. ``demo``, ``view``, ``reproduce`` (the whole pipeline)
14. ``cli``
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"
PKG = SRC / "vreact"

LAYERS: list[tuple[str, ...]] = [
    ("vreact", "errors", "checks", "extras", "jobs", "configs", "log"),
    ("world",),
    ("task", "config"),
    ("env",),
    ("plan",),
    ("forecast", "modelfree"),
    ("agents",),
    ("data",),
    ("export",),
    ("train",),
    ("eval",),
    ("experiments",),
    ("report",),
    ("demo", "view", "reproduce"),
    ("cli",),
]
RANK = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> dict[str, Path]:
    mods = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _imports(module: str, path: Path) -> set[str]:
    """The vreact modules that ``module`` imports anywhere in its source."""
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".") if is_pkg else module.split(".")[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            names = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names
            ]
        else:
            continue
        for name in names:
            while name and name not in MODULES:
                name = name.rpartition(".")[0]
            if name and name != module and name.startswith("vreact"):
                out.add(name)
    return out


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def _layer(module: str) -> int:
    parts = module.split(".")
    key = parts[1] if len(parts) > 1 else "vreact"
    assert key in RANK, f"{module}: no layer assigned; add {key!r} to LAYERS in {__file__}"
    return RANK[key]


def _upward() -> set[tuple[str, str]]:
    return {(m, d) for m, deps in GRAPH.items() for d in deps if _layer(d) > _layer(m)}


def test_every_module_has_a_layer() -> None:
    for m in MODULES:
        _layer(m)


def test_no_lower_layer_imports_a_higher_one() -> None:
    bad = sorted(_upward())
    assert not bad, "lower layer imports a higher one:\n" + "\n".join(
        f"  {m} (layer {_layer(m)}) imports {d} (layer {_layer(d)})" for m, d in bad
    )


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle() -> None:
    cycles = _cycles()
    assert not cycles, "import cycles:\n" + "\n".join(
        "  "
        + ", ".join(cyc)
        + ": "
        + "; ".join(f"{a} imports {b}" for a in cyc for b in sorted(GRAPH[a]) if b in cyc)
        for cyc in cycles
    )


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from vreact.task import throws\n", {"vreact.task.throws"}),
        ("def f():\n    import vreact.agents.base\n", {"vreact.agents.base"}),
        ("from vreact.errors import UsageError\n", {"vreact.errors"}),
    ],
)
def test_parser_sees_imports(tmp_path: Path, source: str, expected: set[str]) -> None:
    path = tmp_path / "m.py"
    path.write_text(source)
    assert _imports("vreact.world.m", path) == expected


MAX_LINES = 500  # one concept per module
# Modules still over the limit, each with the work that splits it (shrink this, never grow it).
OVER_LIMIT: dict[str, str] = {}  # module -> the issue that splits it (none left)


def test_every_module_is_under_the_line_limit() -> None:
    sizes = {m: len(p.read_text().splitlines()) for m, p in MODULES.items()}
    over = {m: n for m, n in sizes.items() if n >= MAX_LINES and m not in OVER_LIMIT}
    assert not over, f"modules of {MAX_LINES} lines or more (split them by concept): " + ", ".join(
        f"{m} ({n})" for m, n in sorted(over.items())
    )
