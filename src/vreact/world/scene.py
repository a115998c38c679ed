"""Assemble one scene's MuJoCo model: room + launcher + drone + all 20 objects.

All 20 categories live in every scene's model; the one being thrown is "active" and the
others are parked below the floor with gravity compensation, no collisions and a hidden
geom group. Switching category is then a few array writes instead of a recompile.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from vreact.world import drone, launcher, object_shapes, objects
from vreact.world.room import FLOOR_GEOM_PREFIX, RoomLayout, build_room, generate_room

PHYSICS_TIMESTEP = 0.002  # seconds
CONTROL_TIMESTEP = 0.02  # seconds (50 Hz)
N_SUBSTEPS = round(CONTROL_TIMESTEP / PHYSICS_TIMESTEP)
MAX_RENDER_WIDTH, MAX_RENDER_HEIGHT = 640, 480  # offscreen framebuffer, px
PARK_DEPTH = -20.0  # m: parked objects wait below the floor
HIDDEN_GROUP = 5  # geom group that is never rendered

# geom kinds, for contact classification
KIND_OTHER, KIND_FLOOR, KIND_BASKET, KIND_DRONE, KIND_OBJECT = 0, 1, 2, 3, 4


@dataclass
class ObjectHandle:
    name: str
    body: int
    geoms: np.ndarray  # geom ids
    contype: np.ndarray  # contype of each geom when the object is active
    conaffinity: np.ndarray
    group: np.ndarray  # original render group of each geom
    qpos: int  # qpos address of the free joint
    dof: int  # dof address of the free joint
    park: np.ndarray  # parking position (world, m)


@dataclass
class SceneModel:
    """A compiled scene and the indices the world needs."""

    layout: RoomLayout
    model: mujoco.MjModel
    objects: dict[str, ObjectHandle]
    drone_body: int
    drone_qpos: np.ndarray  # 3 qpos addresses (x, y, z slides)
    drone_dof: np.ndarray
    launcher_mocap: int
    ego_camera: int
    geom_kind: np.ndarray  # KIND_* per geom
    geom_owner: np.ndarray  # body id per geom (for counting distinct contacts)


def build_spec(layout: RoomLayout) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = f"vreact_room{layout.index}"
    opt = spec.option
    opt.timestep = PHYSICS_TIMESTEP
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Air drag is per category (linear and angular damping of the free joint, set in
    # compile_scene) rather than MuJoCo's global fluid model, which would double the cost
    # of a physics step and cannot be tuned per object.
    opt.density = 0.0
    vis = spec.visual
    vis.global_.offwidth = MAX_RENDER_WIDTH
    vis.global_.offheight = MAX_RENDER_HEIGHT
    vis.quality.offsamples = 0  # no multisampling: 10x cheaper on the software renderer
    vis.quality.shadowsize = 0
    # coarse tessellation: vertex work dominates software rendering at small sizes
    vis.quality.numslices = 12
    vis.quality.numstacks = 6
    vis.quality.numquads = 1
    vis.headlight.ambient = [0.35, 0.35, 0.35]
    vis.headlight.diffuse = [0.35, 0.35, 0.35]
    vis.headlight.specular = [0.05, 0.05, 0.05]
    vis.map.znear = 0.01
    build_room(spec, layout)
    launcher.add_launcher(spec)
    drone.add_drone(spec)
    object_shapes.add_object_materials(spec)
    for i, name in enumerate(objects.CATEGORY_NAMES):
        body = spec.worldbody.add_body(name=f"obj_{name}", pos=[i * 1.0, 0.0, PARK_DEPTH])
        body.add_freejoint(name=f"obj_{name}_free")
        object_shapes.add_object_geoms(spec, body, objects.CATEGORIES[name])
    return spec


def compile_scene(layout: RoomLayout) -> SceneModel:
    """Compile a layout and apply the per-category physics the compiler cannot express."""
    spec = build_spec(layout)
    model = spec.compile()
    handles: dict[str, ObjectHandle] = {}
    for name in objects.CATEGORY_NAMES:
        cat = objects.CATEGORIES[name]
        b = model.body(f"obj_{name}").id
        # exact mass from the table, inertia scaled with it
        scale = cat.mass / model.body_mass[b]
        model.body_mass[b] = cat.mass
        model.body_inertia[b] *= scale
        j = model.body_jntadr[b]
        dof = model.jnt_dofadr[j]
        model.dof_damping[dof : dof + 3] = cat.drag * cat.mass
        model.dof_damping[dof + 3 : dof + 6] = cat.angular_drag * model.body_inertia[b]
        geoms = np.flatnonzero(model.geom_bodyid == b)
        handles[name] = ObjectHandle(
            name=name,
            body=b,
            geoms=geoms,
            contype=model.geom_contype[geoms].copy(),
            conaffinity=model.geom_conaffinity[geoms].copy(),
            group=model.geom_group[geoms].copy(),
            qpos=int(model.jnt_qposadr[j]),
            dof=int(dof),
            park=np.array(model.body_pos[b]),
        )
    mujoco.mj_setConst(model, mujoco.MjData(model))
    kinds = np.full(model.ngeom, KIND_OTHER, dtype=np.int8)
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name == FLOOR_GEOM_PREFIX or name.startswith(FLOOR_GEOM_PREFIX + "_"):
            kinds[g] = KIND_FLOOR
        elif name.startswith(drone.BASKET_PREFIX):
            kinds[g] = KIND_BASKET
        elif name.startswith("drone"):
            kinds[g] = KIND_DRONE
        elif name.startswith("obj_"):
            kinds[g] = KIND_OBJECT
    db = model.body(drone.BODY_NAME).id
    dj = [model.joint(f"drone_{a}").id for a in "xyz"]
    return SceneModel(
        layout=layout,
        model=model,
        objects=handles,
        drone_body=db,
        drone_qpos=np.array([model.jnt_qposadr[j] for j in dj]),
        drone_dof=np.array([model.jnt_dofadr[j] for j in dj]),
        launcher_mocap=int(model.body_mocapid[model.body(launcher.BODY_NAME).id]),
        ego_camera=model.camera(drone.EGO_CAMERA).id,
        geom_kind=kinds,
        geom_owner=model.geom_bodyid.copy(),
    )


@lru_cache(maxsize=8)
def _compiled(index: int) -> SceneModel:
    return compile_scene(generate_room(index))


def load_scene(index: int) -> SceneModel:
    """Scene ``index`` with a private copy of its model (compilation is cached per process;
    the world mutates its copy per throw, so worlds never share a model)."""
    base = _compiled(index)
    return dataclasses.replace(base, model=copy.copy(base.model))
