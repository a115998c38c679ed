"""The 20 throwable household objects: shapes, looks and physical parameters.

Every category is a distinct shape built from MuJoCo primitives and, for the vase and the
bowl, a lathed mesh. The physical table below is the single source of truth; it is printed
by ``vreact objects``.

Units: mass in kg, sizes in m (full extents of the axis-aligned bounding box), ``drag`` and
``angular_drag`` in 1/s (Unity-style linear damping: the force is ``-drag * mass * v``, the
torque ``-angular_drag * I * omega``), ``restitution`` is the target coefficient of
restitution of a bounce on a hard surface (0: dead, 1: perfectly elastic), realised through
the contact ``solref`` damping ratio (see :func:`restitution_to_dampratio`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from vreact.world.drone import OBJECT_CONAFFINITY, OBJECT_CONTYPE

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


# --------------------------------------------------------------------------------------
# Shape builders. Each adds geoms to ``body`` (the object's free body) centred near the
# body origin. Geoms carry rgba colours; a few use textured materials made by the scene.
# --------------------------------------------------------------------------------------

_G = mujoco.mjtGeom


def _quat_axis(axis: str) -> list[float]:
    """Quaternion turning a geom's local z axis onto the given world axis."""
    s = math.sqrt(0.5)
    return {"x": [s, 0.0, s, 0.0], "y": [s, -s, 0.0, 0.0], "z": [1.0, 0.0, 0.0, 0.0]}[axis]


def _lathe(profile: list[tuple[float, float]], n: int = 16) -> tuple[list[float], list[int]]:
    """Vertices and faces of the surface of revolution of a (radius, z) polyline about z.

    The profile must start and end on the axis (radius 0) so the surface is closed.
    """
    verts: list[list[float]] = []
    rings: list[list[int] | int] = []
    for r, z in profile:
        if r <= 1e-9:
            rings.append(len(verts))
            verts.append([0.0, 0.0, z])
        else:
            idx = []
            for k in range(n):
                a = 2 * math.pi * k / n
                idx.append(len(verts))
                verts.append([r * math.cos(a), r * math.sin(a), z])
            rings.append(idx)
    faces: list[int] = []
    for lo, hi in zip(rings[:-1], rings[1:], strict=True):
        for k in range(n):
            k2 = (k + 1) % n
            if isinstance(lo, int) and isinstance(hi, list):
                faces += [lo, hi[k2], hi[k]]
            elif isinstance(lo, list) and isinstance(hi, int):
                faces += [lo[k], lo[k2], hi]
            elif isinstance(lo, list) and isinstance(hi, list):
                faces += [lo[k], lo[k2], hi[k2], lo[k], hi[k2], hi[k]]
    return [c for v in verts for c in v], faces


def _add_lathe_mesh(spec: mujoco.MjSpec, name: str, profile: list[tuple[float, float]]) -> str:
    if spec.mesh(name) is None:
        verts, faces = _lathe(profile)
        spec.add_mesh(name=name, uservert=verts, userface=faces)
    return name


def _alarm_clock(spec, body, add):
    add(
        type=_G.mjGEOM_CYLINDER, size=[0.06, 0.03, 0], quat=_quat_axis("y"), rgba=[0.8, 0.1, 0.1, 1]
    )
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.05, 0.002, 0],
        pos=[0, -0.031, 0],
        quat=_quat_axis("y"),
        rgba=[0.95, 0.95, 0.9, 1],
    )
    add(type=_G.mjGEOM_SPHERE, size=[0.02, 0, 0], pos=[-0.035, 0, 0.06], rgba=[0.85, 0.75, 0.2, 1])
    add(type=_G.mjGEOM_SPHERE, size=[0.02, 0, 0], pos=[0.035, 0, 0.06], rgba=[0.85, 0.75, 0.2, 1])
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.006, 0.01, 0],
        pos=[0, 0, -0.068],
        quat=_quat_axis("x"),
        rgba=[0.2, 0.2, 0.2, 1],
    )


def _apple(spec, body, add):
    add(type=_G.mjGEOM_ELLIPSOID, size=[0.04, 0.04, 0.036], rgba=[0.75, 0.08, 0.08, 1])
    add(type=_G.mjGEOM_CAPSULE, size=[0.004, 0.01, 0], pos=[0, 0, 0.045], rgba=[0.35, 0.2, 0.05, 1])
    add(
        type=_G.mjGEOM_ELLIPSOID,
        size=[0.012, 0.006, 0.002],
        pos=[0.01, 0, 0.048],
        rgba=[0.2, 0.6, 0.1, 1],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )


def _basketball(spec, body, add):
    add(type=_G.mjGEOM_SPHERE, size=[0.12, 0, 0], material="mat_basketball")


def _book(spec, body, add):
    add(type=_G.mjGEOM_BOX, size=[0.1, 0.075, 0.02], rgba=[0.1, 0.2, 0.55, 1])
    add(
        type=_G.mjGEOM_BOX,
        size=[0.095, 0.072, 0.016],
        pos=[0.007, 0, 0],
        rgba=[0.96, 0.94, 0.86, 1],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )


def _bowl(spec, body, add):
    profile = [
        (0.0, -0.035),
        (0.05, -0.035),
        (0.075, -0.01),
        (0.085, 0.035),
        (0.077, 0.035),
        (0.066, -0.004),
        (0.045, -0.027),
        (0.0, -0.027),
    ]
    add(
        type=_G.mjGEOM_MESH,
        meshname=_add_lathe_mesh(spec, "mesh_bowl", profile),
        rgba=[0.9, 0.85, 0.7, 1],
    )


def _bread(spec, body, add):
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.05, 0.08, 0],
        quat=_quat_axis("x"),
        rgba=[0.72, 0.45, 0.2, 1],
    )
    for x in (-0.05, 0.0, 0.05):
        add(
            type=_G.mjGEOM_BOX,
            size=[0.006, 0.035, 0.004],
            pos=[x, 0, 0.048],
            rgba=[0.9, 0.75, 0.5, 1],
            contype=0,
            conaffinity=0,
            mass=0.0,
        )


def _candle(spec, body, add):
    add(type=_G.mjGEOM_CYLINDER, size=[0.03, 0.06, 0], rgba=[0.95, 0.92, 0.8, 1])
    add(type=_G.mjGEOM_CAPSULE, size=[0.003, 0.006, 0], pos=[0, 0, 0.066], rgba=[0.1, 0.1, 0.1, 1])


def _cup(spec, body, add):
    add(type=_G.mjGEOM_CYLINDER, size=[0.04, 0.045, 0], rgba=[0.95, 0.95, 0.97, 1])
    add(
        type=_G.mjGEOM_BOX, size=[0.012, 0.006, 0.025], pos=[0.05, 0, 0], rgba=[0.95, 0.95, 0.97, 1]
    )
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.041, 0.008, 0],
        pos=[0, 0, 0.02],
        rgba=[0.2, 0.5, 0.8, 1],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )


def _glass_bottle(spec, body, add):
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.035, 0.075, 0],
        pos=[0, 0, -0.04],
        rgba=[0.1, 0.5, 0.2, 0.8],
    )
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.013, 0.045, 0],
        pos=[0, 0, 0.075],
        rgba=[0.1, 0.5, 0.2, 0.8],
    )
    add(type=_G.mjGEOM_CYLINDER, size=[0.015, 0.008, 0], pos=[0, 0, 0.115], rgba=[0.8, 0.7, 0.2, 1])


def _lettuce(spec, body, add):
    add(type=_G.mjGEOM_ELLIPSOID, size=[0.075, 0.075, 0.065], rgba=[0.45, 0.75, 0.25, 1])
    for a in range(5):
        ang = 2 * math.pi * a / 5
        add(
            type=_G.mjGEOM_ELLIPSOID,
            size=[0.04, 0.025, 0.05],
            pos=[0.05 * math.cos(ang), 0.05 * math.sin(ang), 0.0],
            rgba=[0.3, 0.6, 0.15, 1],
            contype=0,
            conaffinity=0,
            mass=0.0,
        )


def _mug(spec, body, add):
    add(type=_G.mjGEOM_CYLINDER, size=[0.045, 0.05, 0], rgba=[0.55, 0.15, 0.5, 1])
    add(
        type=_G.mjGEOM_CAPSULE, size=[0.008, 0.025, 0], pos=[0.065, 0, 0], rgba=[0.55, 0.15, 0.5, 1]
    )
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.007, 0.01, 0],
        pos=[0.055, 0, 0.026],
        quat=_quat_axis("x"),
        rgba=[0.55, 0.15, 0.5, 1],
    )
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.007, 0.01, 0],
        pos=[0.055, 0, -0.026],
        quat=_quat_axis("x"),
        rgba=[0.55, 0.15, 0.5, 1],
    )


def _newspaper(spec, body, add):
    add(type=_G.mjGEOM_BOX, size=[0.15, 0.1, 0.008], material="mat_newspaper")


def _salt_shaker(spec, body, add):
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.022, 0.035, 0],
        pos=[0, 0, -0.012],
        rgba=[0.9, 0.9, 0.95, 0.9],
    )
    add(type=_G.mjGEOM_SPHERE, size=[0.022, 0, 0], pos=[0, 0, 0.025], rgba=[0.7, 0.7, 0.75, 1])


def _soap_bottle(spec, body, add):
    add(
        type=_G.mjGEOM_BOX,
        size=[0.035, 0.025, 0.055],
        pos=[0, 0, -0.02],
        rgba=[0.95, 0.6, 0.1, 0.9],
    )
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.008, 0.02, 0],
        pos=[0, 0, 0.055],
        rgba=[0.95, 0.95, 0.95, 1],
    )
    add(
        type=_G.mjGEOM_BOX,
        size=[0.02, 0.006, 0.005],
        pos=[0.012, 0, 0.075],
        rgba=[0.95, 0.95, 0.95, 1],
    )


def _statue(spec, body, add):
    bronze = [0.55, 0.4, 0.2, 1]
    add(type=_G.mjGEOM_BOX, size=[0.05, 0.05, 0.02], pos=[0, 0, -0.09], rgba=[0.2, 0.2, 0.2, 1])
    add(type=_G.mjGEOM_CAPSULE, size=[0.03, 0.045, 0], pos=[0, 0, -0.01], rgba=bronze)
    add(type=_G.mjGEOM_SPHERE, size=[0.028, 0, 0], pos=[0, 0, 0.08], rgba=bronze)
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.01, 0.03, 0],
        pos=[0.035, 0, 0.02],
        quat=[0.92, 0, 0.38, 0],
        rgba=bronze,
    )


def _tissue_box(spec, body, add):
    add(type=_G.mjGEOM_BOX, size=[0.06, 0.06, 0.065], material="mat_tissue")
    add(
        type=_G.mjGEOM_ELLIPSOID,
        size=[0.03, 0.02, 0.015],
        pos=[0, 0, 0.07],
        rgba=[1, 1, 1, 1],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )


def _toaster(spec, body, add):
    add(type=_G.mjGEOM_BOX, size=[0.14, 0.09, 0.085], rgba=[0.75, 0.75, 0.78, 1])
    for y in (-0.03, 0.03):
        add(
            type=_G.mjGEOM_BOX,
            size=[0.1, 0.012, 0.002],
            pos=[0, y, 0.086],
            rgba=[0.1, 0.1, 0.1, 1],
            contype=0,
            conaffinity=0,
            mass=0.0,
        )
    add(
        type=_G.mjGEOM_BOX,
        size=[0.006, 0.02, 0.006],
        pos=[0.146, 0, 0.04],
        rgba=[0.1, 0.1, 0.1, 1],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )


def _toilet_paper(spec, body, add):
    add(type=_G.mjGEOM_CYLINDER, size=[0.055, 0.05, 0], rgba=[0.98, 0.98, 0.96, 1])
    add(
        type=_G.mjGEOM_CYLINDER,
        size=[0.02, 0.0505, 0],
        rgba=[0.6, 0.45, 0.3, 1],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )


def _vase(spec, body, add):
    profile = [
        (0.0, -0.13),
        (0.045, -0.13),
        (0.065, -0.07),
        (0.07, -0.01),
        (0.05, 0.06),
        (0.03, 0.1),
        (0.04, 0.13),
        (0.0, 0.13),
    ]
    add(
        type=_G.mjGEOM_MESH,
        meshname=_add_lathe_mesh(spec, "mesh_vase", profile),
        rgba=[0.2, 0.35, 0.7, 1],
    )


def _watering_can(spec, body, add):
    green = [0.15, 0.55, 0.35, 1]
    add(type=_G.mjGEOM_CYLINDER, size=[0.07, 0.08, 0], pos=[-0.03, 0, -0.03], rgba=green)
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.012, 0.07, 0],
        pos=[0.08, 0, 0.02],
        quat=[0.88, 0, 0.47, 0],
        rgba=green,
    )
    add(
        type=_G.mjGEOM_CAPSULE,
        size=[0.01, 0.05, 0],
        pos=[-0.03, 0, 0.09],
        quat=_quat_axis("x"),
        rgba=[0.1, 0.1, 0.1, 1],
    )


_BUILDERS: dict[str, Callable] = {
    "alarm_clock": _alarm_clock,
    "apple": _apple,
    "basketball": _basketball,
    "book": _book,
    "bowl": _bowl,
    "bread": _bread,
    "candle": _candle,
    "cup": _cup,
    "glass_bottle": _glass_bottle,
    "lettuce": _lettuce,
    "mug": _mug,
    "newspaper": _newspaper,
    "salt_shaker": _salt_shaker,
    "soap_bottle": _soap_bottle,
    "statue": _statue,
    "tissue_box": _tissue_box,
    "toaster": _toaster,
    "toilet_paper": _toilet_paper,
    "vase": _vase,
    "watering_can": _watering_can,
}


def add_object_materials(spec: mujoco.MjSpec) -> None:
    """Textured materials the object shapes refer to (added once per scene)."""
    tex = mujoco.mjtTexture.mjTEXTURE_2D
    spec.add_texture(
        name="tex_basketball",
        type=tex,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.85, 0.4, 0.08],
        rgb2=[0.7, 0.3, 0.05],
        width=32,
        height=32,
        mark=mujoco.mjtMark.mjMARK_EDGE,
        markrgb=[0.1, 0.05, 0.0],
    )
    news = spec.add_texture(name="tex_newspaper", type=tex, width=64, height=64, nchannel=3)
    news.data = _newsprint(64).tobytes()
    spec.add_texture(
        name="tex_tissue",
        type=tex,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.4, 0.7, 0.9],
        rgb2=[0.95, 0.95, 1.0],
        width=32,
        height=32,
    )
    role = mujoco.mjtTextureRole.mjTEXROLE_RGB
    for name, repeat in (("basketball", [2, 2]), ("newspaper", [1, 1]), ("tissue", [2, 2])):
        mat = spec.add_material(name=f"mat_{name}", texrepeat=repeat)
        mat.textures[role] = f"tex_{name}"


def _newsprint(n: int) -> np.ndarray:
    """A deterministic newspaper-like texture: grey columns of 'text' lines and a headline."""
    img = np.full((n, n, 3), 225, dtype=np.uint8)
    rng = np.random.default_rng(7)
    for row in range(10, n - 2, 3):
        for col0 in (2, n // 3 + 1, 2 * n // 3 + 1):
            length = int(rng.integers(n // 5, n // 3 - 2))
            img[row, col0 : col0 + length] = 90
    img[2:7, 2 : n - 2] = 30
    return img


def add_object_geoms(spec: mujoco.MjSpec, body: mujoco.MjsBody, category: ObjectCategory) -> None:
    """Add the category's geoms to ``body`` with its contact parameters.

    Object geoms get ``priority=1`` so that their ``solref`` (bounciness) and friction
    decide every contact they take part in. Purely decorative geoms have no collision and
    no mass.
    """
    dampratio = restitution_to_dampratio(category.restitution)

    def add(**kw):
        decorative = kw.get("contype", 1) == 0
        if not decorative:
            kw["contype"], kw["conaffinity"] = OBJECT_CONTYPE, OBJECT_CONAFFINITY
        kw.setdefault("priority", 1)
        kw.setdefault("friction", [category.friction, 0.005, 0.0001])
        kw.setdefault("solref", [CONTACT_TIMECONST, dampratio])
        kw.setdefault("condim", 3)
        if decorative:
            kw.pop("mass", None)
            kw["density"] = 0.0
        body.add_geom(name=f"{body.name}_g{len(body.geoms)}", **kw)

    _BUILDERS[category.name](spec, body, add)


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
