"""The MuJoCo backend of :class:`vreact.world.base.World`."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vreact.world import drone as drone_mod
from vreact.world import objects
from vreact.world.base import Launch, StepEvents, World, camera_axes
from vreact.world.launcher import launch_velocity
from vreact.world.scene import (
    CONTROL_TIMESTEP,
    HIDDEN_GROUP,
    KIND_BASKET,
    KIND_FLOOR,
    KIND_OBJECT,
    MAX_RENDER_HEIGHT,
    MAX_RENDER_WIDTH,
    N_SUBSTEPS,
    SceneModel,
    load_scene,
)

CONTACT_GAP_SUBSTEPS = 10  # physics steps (20 ms) without contact before a re-contact counts


def _yaw_quat(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


class MujocoWorld(World):
    """Rooms, drone, launcher and objects simulated by MuJoCo, rendered offscreen.

    Args:
        launch_tau: seconds the launcher's force acts (the force-to-velocity model).
    """

    control_timestep = CONTROL_TIMESTEP

    def __init__(self, launch_tau: float | None = None):
        from vreact.world.launcher import LAUNCH_IMPULSE_DURATION

        self.launch_tau = LAUNCH_IMPULSE_DURATION if launch_tau is None else launch_tau
        self._scenes: dict[int, SceneModel] = {}
        self._sm: SceneModel | None = None
        self._data: mujoco.MjData | None = None
        self._renderer = None
        self._active: objects.ObjectCategory | None = None
        self._last_touch: dict[int, int] = {}
        self._substep = 0
        self._origin = np.zeros(3)
        self._rot = np.eye(3)
        self._third_cam = mujoco.MjvCamera()
        self._ego_cam = mujoco.MjvCamera()
        self.throw: Launch | None = None

    # ------------------------------------------------------------------ set-up
    @property
    def model(self) -> mujoco.MjModel:
        assert self._sm is not None, "call reset() first"
        return self._sm.model

    @property
    def data(self) -> mujoco.MjData:
        assert self._data is not None, "call reset() first"
        return self._data

    @property
    def scene(self) -> SceneModel:
        assert self._sm is not None, "call reset() first"
        return self._sm

    def _load(self, index: int) -> None:
        if self._sm is not None and self._sm.layout.index == index:
            return
        if index not in self._scenes:
            if len(self._scenes) >= 6:  # bound memory: drop the oldest scene
                self._scenes.pop(next(iter(self._scenes)))
            self._scenes[index] = load_scene(index)
        self._sm = self._scenes[index]
        self._data = mujoco.MjData(self._sm.model)

    def _activate(self, name: str) -> None:
        sm, m, d = self.scene, self.model, self.data
        for h in sm.objects.values():
            active = h.name == name
            m.geom_contype[h.geoms] = h.contype if active else 0
            m.geom_conaffinity[h.geoms] = h.conaffinity if active else 0
            m.geom_group[h.geoms] = h.group if active else HIDDEN_GROUP
            m.body_gravcomp[h.body] = 0.0 if active else 1.0
            d.qpos[h.qpos : h.qpos + 3] = h.park
            d.qpos[h.qpos + 3 : h.qpos + 7] = [1, 0, 0, 0]
            d.qvel[h.dof : h.dof + 6] = 0
        self._active = objects.get_category(name)
        self._handle = sm.objects[name]

    def reset(self, throw: Launch) -> None:
        self._load(throw.scene)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._activate(throw.category)
        self.throw = throw
        # drone-start frame: x from the drone towards the launcher, z up
        face = throw.heading + math.pi
        self._origin = throw.drone_start
        c, s = math.cos(face), math.sin(face)
        self._rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        sm = self.scene
        m.body_pos[sm.drone_body] = self._origin
        m.body_quat[sm.drone_body] = _yaw_quat(face)
        d.qpos[sm.drone_qpos] = 0.0
        d.qvel[sm.drone_dof] = 0.0
        d.mocap_pos[sm.launcher_mocap] = throw.launcher_pos
        d.mocap_quat[sm.launcher_mocap] = _yaw_quat(throw.heading + math.radians(throw.azimuth))
        h = self._handle
        v0 = launch_velocity(
            throw.force,
            self._active.mass,
            throw.heading,
            throw.elevation,
            throw.azimuth,
            self.launch_tau,
        )
        d.qpos[h.qpos : h.qpos + 3] = throw.launcher_pos
        d.qpos[h.qpos + 3 : h.qpos + 7] = _yaw_quat(throw.heading + math.radians(throw.azimuth))
        d.qvel[h.dof : h.dof + 3] = v0
        self._drone_mass = float(m.body_mass[sm.drone_body])
        self._last_touch: dict[int, int] = {}
        self._substep = 0
        mujoco.mj_forward(m, d)
        self._place_third_person_camera()

    # ------------------------------------------------------------------ dynamics
    def step(self, acceleration: np.ndarray) -> StepEvents:
        m, d, sm = self.model, self.data, self.scene
        a = np.asarray(acceleration, dtype=np.float64)
        force = self._drone_mass * a
        dof = sm.drone_dof
        kinds, owners = sm.geom_kind, sm.geom_owner
        obj_geoms = self._handle.geoms
        lo, hi = obj_geoms[0], obj_geoms[-1]
        ev = StepEvents()
        h = self._handle
        rot_t = self._rot.T
        for _ in range(N_SUBSTEPS):
            d.qfrc_applied[dof] = force
            mujoco.mj_step(m, d)
            rel = rot_t @ (d.qpos[h.qpos : h.qpos + 3] - self._origin) - d.qpos[sm.drone_qpos]
            if drone_mod.in_basket(rel):
                ev.entered_basket = True
                break
            v = d.qvel[dof]
            speed = float(np.sqrt(v @ v))
            if speed > drone_mod.MAX_SPEED:
                d.qvel[dof] = v * (drone_mod.MAX_SPEED / speed)
            touching: set[int] = set()
            if d.ncon:
                g1, g2 = d.contact.geom1, d.contact.geom2
                for a_, b_ in zip(g1.tolist(), g2.tolist(), strict=True):
                    if lo <= a_ <= hi:
                        other = b_
                    elif lo <= b_ <= hi:
                        other = a_
                    else:
                        continue
                    kind = kinds[other]
                    if kind == KIND_FLOOR:
                        ev.touched_floor = True
                    elif kind == KIND_BASKET:
                        ev.touched_basket = True
                    elif kind != KIND_OBJECT:
                        body = int(owners[other])
                        touching.add(body if body != 0 else -1 - other)
            # a contact is a new event only if that body was out of contact for at least
            # CONTACT_GAP_SUBSTEPS: resting contacts flicker between substeps
            self._substep += 1
            for body in touching:
                if self._substep - self._last_touch.get(body, -(10**9)) > CONTACT_GAP_SUBSTEPS:
                    ev.new_hits += 1
                self._last_touch[body] = self._substep
        d.qfrc_applied[dof] = 0.0
        mujoco.mj_forward(m, d)  # bring positions, cameras and contacts up to date
        return ev

    def displace_drone(self, delta: np.ndarray) -> None:
        self.data.qpos[self.scene.drone_qpos] += np.asarray(delta, dtype=np.float64)
        mujoco.mj_kinematics(self.model, self.data)

    # ------------------------------------------------------------------ state (start frame)
    def to_start_frame(self, p_world: np.ndarray) -> np.ndarray:
        return self._rot.T @ (np.asarray(p_world) - self._origin)

    def to_world(self, p_start: np.ndarray) -> np.ndarray:
        return self._origin + self._rot @ np.asarray(p_start)

    def drone_position(self) -> np.ndarray:
        return self.data.qpos[self.scene.drone_qpos].copy()

    def drone_velocity(self) -> np.ndarray:
        return self.data.qvel[self.scene.drone_dof].copy()

    def object_position(self) -> np.ndarray:
        h = self._handle
        return self.to_start_frame(self.data.qpos[h.qpos : h.qpos + 3])

    def object_velocity(self) -> np.ndarray:
        h = self._handle
        return self._rot.T @ self.data.qvel[h.dof : h.dof + 3]

    def object_angular_speed(self) -> float:
        h = self._handle
        return float(np.linalg.norm(self.data.qvel[h.dof + 3 : h.dof + 6]))

    # ------------------------------------------------------------------ rendering
    def _ensure_renderer(self):
        """The process's shared renderer (:func:`vreact.world.render.shared_renderer`),
        set to this world's scene (its uploaded assets are shared with every world of the
        process that renders the same scene)."""
        if self._renderer is None:
            from vreact.world.render import shared_renderer

            self._renderer = shared_renderer(MAX_RENDER_WIDTH, MAX_RENDER_HEIGHT)
        self._renderer.set_model(self.model, HIDDEN_GROUP, key=("scene", self.scene.layout.index))
        return self._renderer

    def render_ego(self, pitch: float, yaw: float, size: int) -> np.ndarray:
        r = self._ensure_renderer()
        m, d, sm = self.model, self.data, self.scene
        cid = sm.ego_camera
        pos = self.to_world(self.drone_position() + np.array(drone_mod.CAMERA_OFFSET))
        axes = self._rot @ camera_axes(pitch, yaw)
        d.cam_xpos[cid] = pos
        d.cam_xmat[cid] = axes.ravel()
        cam = self._ego_cam
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = cid
        # Frustum culling: software rendering pays ~9 us per drawn geom, so geoms whose
        # bounding sphere lies outside the camera's view cone are hidden for this frame.
        groups = m.geom_group.copy()
        m.geom_group[:] = np.where(
            self._in_view(pos, -axes[:, 2], float(m.cam_fovy[cid])), groups, HIDDEN_GROUP
        )
        try:
            return r.render(d, cam, size, size)
        finally:
            m.geom_group[:] = groups

    def _in_view(self, pos: np.ndarray, forward: np.ndarray, fovy_deg: float) -> np.ndarray:
        """Per geom: whether its bounding sphere may intersect the square view cone.

        A sphere of radius r at distance d is visible iff d <= r or its angle to the axis is
        at most ``half + asin(r / d)`` (``half``: the half diagonal field of view), i.e.
        ``rel . forward >= cos(half) sqrt(d^2 - r^2) - sin(half) r``: no trigonometry per geom.
        """
        m, d = self.model, self.data
        key = (id(m), fovy_deg)
        if getattr(self, "_cull_key", None) != key:
            half = math.atan(math.tan(math.radians(fovy_deg) / 2) * math.sqrt(2.0))
            rb = m.geom_rbound.copy()
            self._cull = (
                math.cos(half),
                math.sin(half),
                rb,
                rb * rb,
                (m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE) | (rb <= 0),
            )
            self._cull_key = key
        ch, sh, rb, rb2, always = self._cull
        rel = d.geom_xpos - pos
        d2 = np.einsum("ij,ij->i", rel, rel)
        dot = rel @ forward
        inside = dot >= ch * np.sqrt(np.maximum(d2 - rb2, 0.0)) - sh * rb
        return inside | (d2 <= rb2) | always

    def _place_third_person_camera(self) -> None:
        """A high spot in the room (a corner or a wall's middle) that sees the launcher and
        the drone side by side: far from the throw, and looking across the throw line."""
        t = self.throw
        layout = self.scene.layout
        mid = (t.launcher_pos + t.drone_start) / 2
        mid[2] = 1.3
        line = np.array([math.cos(t.heading), math.sin(t.heading), 0.0])
        hw, hd = layout.width / 2 - 0.15, layout.depth / 2 - 0.15
        z = min(layout.height - 0.15, 2.5)
        candidates = [
            np.array([x, y, z])
            for x in (-hw, 0.0, hw)
            for y in (-hd, 0.0, hd)
            if (x, y) != (0.0, 0.0)
        ]

        def score(p: np.ndarray) -> float:
            v = mid - p
            dist = float(np.linalg.norm(v[:2]))
            u = v[:2] / max(dist, 1e-6)
            across = abs(float(line[0] * u[1] - line[1] * u[0]))  # sin of the angle
            return min(dist, 4.0) * (0.3 + across)

        p = max(candidates, key=score)
        v = mid - p
        cam = self._third_cam
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = mid
        cam.distance = float(np.linalg.norm(v))
        cam.azimuth = math.degrees(math.atan2(v[1], v[0]))
        cam.elevation = math.degrees(math.atan2(v[2], math.hypot(v[0], v[1])))

    def render_third_person(
        self, width: int, height: int, markers: list[tuple[np.ndarray, float, tuple]] | None = None
    ) -> np.ndarray:
        r = self._ensure_renderer()
        world_markers = [(self.to_world(p), rad, np.asarray(c)) for p, rad, c in markers or ()]
        return r.render(self.data, self._third_cam, width, height, world_markers)

    def close(self) -> None:
        if self._renderer is not None:
            from vreact.world.render import release_shared

            release_shared(self._renderer)
            self._renderer = None
