"""The 20 throwable household objects: shapes, looks and physical parameters.

Every category is a distinct shape (:mod:`vreact.world.object_shapes`: MuJoCo primitives
and, for the vase and the bowl, a lathed mesh). The physical table below is the single
source of truth; it is printed by ``vreact objects``.

Units: mass in kg, sizes in m (full extents of the axis-aligned bounding box), ``drag`` and
``angular_drag`` in 1/s (Unity-style linear damping: the force is ``-drag * mass * v``, the
torque ``-angular_drag * I * omega``), ``restitution`` is the target coefficient of
restitution of a bounce on a hard surface (0: dead, 1: perfectly elastic), realised through
the contact ``solref`` damping ratio (see :func:`restitution_to_dampratio`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Contact time constant of every object contact (seconds). MuJoCo needs it to be at least
# twice the physics timestep (0.002 s); 0.01 s let the basketball gain energy on contact
# (speeds of 100s of m/s), 0.02 s is stable for every category (tested).
CONTACT_TIMECONST = 0.02  # seconds


@dataclass(frozen=True)
class ObjectCategory:
    """Physical and visual parameters of one throwable category."""

    name: str
    mass: float  # kg (REFERENCE.md, as in the paper's release)
    restitution: float  # target coefficient of restitution, in [0, 1)
    friction: float  # sliding friction coefficient
    drag: float  # 1/s, linear damping
    angular_drag: float  # 1/s, angular damping
    size: tuple[float, float, float]  # m, full bounding-box extents (x, y, z)


# name, mass, restitution, friction, drag, angular_drag, size
_TABLE: list[tuple[str, float, float, float, float, float, tuple[float, float, float]]] = [
    ("alarm_clock", 0.8, 0.30, 0.6, 0.05, 0.05, (0.12, 0.06, 0.16)),
    ("apple", 0.2, 0.35, 0.7, 0.05, 0.05, (0.08, 0.08, 0.10)),
    ("basketball", 0.6, 0.80, 0.9, 0.08, 0.05, (0.24, 0.24, 0.24)),
    ("book", 0.5, 0.15, 0.6, 0.05, 0.10, (0.20, 0.15, 0.04)),
    ("bowl", 0.47, 0.35, 0.5, 0.05, 0.05, (0.17, 0.17, 0.07)),
    ("bread", 0.7, 0.10, 0.8, 0.10, 0.20, (0.26, 0.10, 0.10)),
    ("candle", 0.2, 0.20, 0.6, 0.05, 0.05, (0.06, 0.06, 0.14)),
    ("cup", 0.4, 0.35, 0.5, 0.05, 0.05, (0.10, 0.08, 0.09)),
    ("glass_bottle", 0.2, 0.40, 0.4, 0.05, 0.05, (0.07, 0.07, 0.24)),
    ("lettuce", 0.47, 0.10, 0.9, 0.30, 0.30, (0.17, 0.15, 0.13)),
    ("mug", 1.0, 0.35, 0.5, 0.05, 0.05, (0.12, 0.09, 0.10)),
    ("newspaper", 0.2, 0.05, 0.8, 0.80, 0.80, (0.30, 0.20, 0.016)),
    ("salt_shaker", 0.4, 0.30, 0.5, 0.05, 0.05, (0.044, 0.044, 0.10)),
    ("soap_bottle", 0.4, 0.30, 0.5, 0.05, 0.05, (0.07, 0.05, 0.16)),
    ("statue", 1.0, 0.20, 0.6, 0.05, 0.05, (0.12, 0.10, 0.22)),
    ("tissue_box", 0.35, 0.20, 0.6, 0.40, 0.30, (0.12, 0.12, 0.15)),
    ("toaster", 1.0, 0.25, 0.5, 0.05, 0.05, (0.29, 0.18, 0.17)),
    ("toilet_paper", 0.2, 0.30, 0.8, 0.50, 0.30, (0.11, 0.11, 0.10)),
    ("vase", 1.0, 0.30, 0.5, 0.05, 0.05, (0.14, 0.14, 0.26)),
    ("watering_can", 1.0, 0.25, 0.5, 0.10, 0.10, (0.26, 0.14, 0.21)),
]

CATEGORIES: dict[str, ObjectCategory] = {
    row[0]: ObjectCategory(*row[:6], size=row[6]) for row in _TABLE
}
CATEGORY_NAMES: tuple[str, ...] = tuple(CATEGORIES)

# Names as the paper writes them, accepted as aliases everywhere a category is named.
_ALIASES = {c.replace("_", ""): c for c in CATEGORY_NAMES}


def get_category(name: str) -> ObjectCategory:
    """Look a category up by name (``glass_bottle``, ``GlassBottle`` or ``glass bottle``)."""
    key = str(name).strip().lower().replace(" ", "_")
    key = _ALIASES.get(key.replace("_", ""), key)
    if key not in CATEGORIES:
        raise ValueError(f"unknown object category {name!r}; allowed: {', '.join(CATEGORY_NAMES)}")
    return CATEGORIES[key]


def restitution_to_dampratio(restitution: float) -> float:
    """Damping ratio of a linear spring-damper contact whose bounce has this restitution.

    For an underdamped oscillator the velocity ratio after half a period is
    ``e = exp(-zeta * pi / sqrt(1 - zeta**2))``, hence ``zeta = -ln e / sqrt(pi^2 + ln^2 e)``.
    MuJoCo's soft contacts lose a little more than this, so measured bounces are lower; the
    ordering between categories is preserved (tested).
    """
    e = min(max(restitution, 1e-3), 0.999)
    log_e = math.log(e)
    return -log_e / math.sqrt(math.pi**2 + log_e**2)


def format_table() -> str:
    """The per-category physics table, as ``vreact objects`` prints it."""
    head = (
        f"{'category':<14}{'mass kg':>8}{'size m (x y z)':>20}{'bounce':>8}{'dampratio':>10}"
        f"{'friction':>9}{'drag 1/s':>9}{'ang.drag':>9}"
    )
    rows = [head, "-" * len(head)]
    for c in CATEGORIES.values():
        size = " ".join(f"{v:.2f}" for v in c.size)
        rows.append(
            f"{c.name:<14}{c.mass:8.2f}{size:>20}{c.restitution:8.2f}"
            f"{restitution_to_dampratio(c.restitution):10.3f}{c.friction:9.2f}"
            f"{c.drag:9.2f}{c.angular_drag:9.2f}"
        )
    return "\n".join(rows)


def main(cfg: dict | None = None) -> None:
    """``vreact objects`` (no options)."""
    from vreact.configs import NoOptions, from_dict

    from_dict(NoOptions, cfg or {}, "objects")
    print(format_table())
