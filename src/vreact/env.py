"""The Gymnasium front end: ``vreact/DroneCatch-v0``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vreact.config import EnvConfig
from vreact.task import rules
from vreact.task.sensing import SensorBuffer
from vreact.task.throws import Throw, sample_throw
from vreact.world import drone as drone_mod
from vreact.world.base import World, look_at_angles
from vreact.world.drone import PITCH_SCALE, YAW_SCALE  # the camera action's scales

GRAVITY = 9.81  # m/s^2
PROPRIO_SIZE = 11  # position (3), velocity (3), acceleration (3), camera pitch, yaw
RESET_OPTIONS = frozenset({"throw", "throw_id"})


def initial_camera_angles() -> tuple[float, float]:
    """(pitch, yaw) in rad of the ego camera at reset: it looks at the launcher (2 m ahead,
    0.3 m higher), which the agent knows, as it knows where it starts."""
    return look_at_angles(np.array([2.0, 0.0, 0.3]))


class DroneCatchEnv(gym.Env):
    """Catch a thrown object with a basket-carrying drone, from its ego camera.

    A launcher throws one of 20 household objects across a MuJoCo living room; the drone,
    2 m away and facing the launcher, must get the object into its basket before it touches
    the floor or comes to rest.

    **Frame.** Positions are in the *drone-start frame*: origin at the drone's centre at the
    start, x horizontally towards the launcher, z up, y to the left (m, m/s, m/s^2).

    **Observation** (``Dict``):

    - ``frames``: ``Box(0, 255, (9, S, S), uint8)``, the 3 most recent ego RGB frames stacked
      along channels, oldest first (channels-first, so SB3 and others see an image).
    - ``camera`` (only in ``oracle`` camera mode, where the env turns the camera):
      ``Box(-pi, pi, (2,), float32)``, the camera pitch and yaw (rad) of the latest frame.
    - ``proprio`` (only with ``proprioception=True``): ``Box(-inf, inf, (11,), float32)``,
      the true drone position, velocity, acceleration and the camera pitch and yaw (rad).
      By default, as in the paper, the agent knows only its own commands.
    - ``frame_steps`` (only with a ``latency_ms`` or ``camera_hz`` other than the default):
      ``Box(-1, 50, (3,), int32)``, the control step each stacked frame was taken in (oldest
      first; -1: none yet, the frame black). With them the frames, ``camera`` and
      ``proprio`` are those a delayed or slower sensor gives (:mod:`vreact.task.sensing`).

    **Action**: ``Box(-1, 1, (5,), float32)``: ``[ax, ay, az]`` times the maximum
    acceleration ``25 * mobility`` m/s^2 (each axis clipped; gravity is compensated; speed is
    capped at 40 m/s), then the camera's absolute pitch (times pi/2 rad, > 0 looks up) and
    yaw (times pi rad, 0 looks at the launcher, > 0 to the left). The camera entries are
    ignored in ``fixed`` (looks straight ahead) and ``oracle`` (always points at the true
    object) camera modes. Values outside [-1, 1] are clipped. Strict input: an action of
    another shape than ``(5,)`` (e.g. ``(5, 1)``) or with NaN/infinite values raises
    ``ValueError``; one of a non-real dtype (complex, bool, strings, objects) raises
    ``TypeError``.

    **Reward** (the paper's): ``1{caught} - 0.01 * ||drone - object||`` per step; the terms
    are in ``info["reward_terms"]``.

    **Episode.** ``reset`` launches the object and observes 3 frames while the drone holds
    still (2 passive control steps); each ``step`` is one control step of 0.02 s (10 physics
    steps of 2 ms). It *terminates* when the object is inside the basket (``caught``), touches
    the floor (``floor``) or is at rest for 0.1 s (``rest``), and is *truncated* after 50
    control steps in all (1 s, the passive steps included: ``timeout``).

    **Info** (privileged ground truth, never in ``frames``): ``object_position``,
    ``object_velocity``, ``object_acceleration`` (finite differences over the control step, as
    the paper), ``object_velocity_true``, ``drone_position``, ``drone_velocity``,
    ``drone_acceleration``, ``camera_pitch``, ``camera_yaw``, ``category``, ``collisions``
    (distinct contacts with anything but the floor and the basket so far), ``difficulty``,
    ``caught``, ``termination_reason`` (None until the end), ``step``, ``throw`` (dict).

    **Arguments** (also through ``gymnasium.make("vreact/DroneCatch-v0", ...)``):
    ``split`` (train/val/test scenes), ``image_size`` (px, default 64 for CPU speed, 300 in
    the paper preset), ``camera_mode`` (agent/fixed/oracle), ``mobility`` in (0, 1],
    ``movement_noise`` (m, std per step), ``proprioception``, ``categories`` (names, or
    "seen"/"unseen"), ``throw`` (a :class:`~vreact.task.throws.Throw` or dict used for
    every reset; ``reset(options={"throw": ...})`` overrides it once), ``throw_table`` (where
    ``reset(options={"throw_id": N})`` looks throw ``N`` up: None for the canonical table of
    :mod:`vreact.task.table`, a parquet path or a ``ThrowTable``; an unknown id raises
    ``ValueError``), ``render_mode``
    (``rgb_array``: third-person view), ``render_size`` (width, height of that view),
    ``launch_tau`` (s, the launcher's force-to-velocity model), ``world`` (a backend),
    ``latency_ms`` (ms, a multiple of 20: the decision at step t sees what was sensed at
    step t - latency; default 0) and ``camera_hz`` (50 / k Hz: a frame every k control
    steps; default 50): the sensor's timing, :mod:`vreact.task.sensing`.

    **Strictness.** ``reset`` options other than ``throw`` and ``throw_id`` raise
    ``ValueError``; so do constructor arguments of the wrong type (``proprioception`` must
    be a bool, ``render_size`` two positive ints). ``step`` before ``reset`` and ``reset`` or
    ``step`` after ``close`` raise ``RuntimeError``; ``close`` may be called more than once.

    The same seed and throw give bit-identical frames and states.

    **Version history**: v0, initial release; ``latency_ms`` and ``camera_hz`` added later
    in v0 (at their defaults the env is unchanged, bit for bit).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        split: str = "train",
        image_size: int = 64,
        camera_mode: str = "agent",
        mobility: float = 1.0,
        movement_noise: float = 0.0,
        proprioception: bool = False,
        categories: Any = None,
        throw: Throw | dict | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (320, 240),
        launch_tau: float = 0.03,
        world: World | None = None,
        config: EnvConfig | None = None,
        throw_table: Any = None,
        latency_ms: float = 0.0,
        camera_hz: float = 50.0,
    ):
        super().__init__()
        self.config = config or EnvConfig(
            split=split,
            image_size=image_size,
            camera_mode=camera_mode,
            mobility=mobility,
            movement_noise=movement_noise,
            proprioception=proprioception,
            categories=categories,
            launch_tau=launch_tau,
            latency_ms=latency_ms,
            camera_hz=camera_hz,
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; allowed: rgb_array or None")
        self.render_mode = render_mode
        size = tuple(render_size) if isinstance(render_size, list | tuple) else ()
        if len(size) != 2 or not all(
            isinstance(v, int | np.integer) and not isinstance(v, bool) and 0 < v <= 4096
            for v in size
        ):
            raise ValueError(f"render_size must be (width, height) in px, got {render_size!r}")
        self.render_size = tuple(int(v) for v in size)
        self._closed = False
        self._fixed_throw = _as_throw(throw) if throw is not None else None
        self._throw_table_arg = throw_table
        self._throw_table = None  # loaded on the first reset that names a throw id
        if world is None:
            from vreact.world.mujoco_world import MujocoWorld

            world = MujocoWorld(launch_tau=self.config.launch_tau)
        self.world = world
        s = self.config.image_size
        obs = {"frames": spaces.Box(0, 255, (9, s, s), dtype=np.uint8)}
        if self.config.proprioception:
            obs["proprio"] = spaces.Box(-np.inf, np.inf, (PROPRIO_SIZE,), dtype=np.float32)
        if self.config.camera_mode == "oracle":
            # the env, not the agent, turns the camera: its angles are observed
            obs["camera"] = spaces.Box(-np.pi, np.pi, (2,), dtype=np.float32)
        timing = self.config.sensor_timing()
        # the paper's sensing (the default) keeps its own path; another timing senses
        # through a buffer (vreact.task.sensing)
        self._sensor = None if timing.default else SensorBuffer(timing, (3, s, s))
        if self._sensor is not None:
            obs["frame_steps"] = spaces.Box(-1, rules.MAX_STEPS, (3,), dtype=np.int32)
        self.observation_space = spaces.Dict(obs)
        self.action_space = spaces.Box(-1.0, 1.0, (5,), dtype=np.float32)
        self.max_acceleration = drone_mod.MAX_ACCELERATION * self.config.mobility
        self._frames: list[np.ndarray] = []
        self.throw: Throw | None = None

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if self._closed:
            raise RuntimeError("reset() on a closed DroneCatchEnv; make a new env")
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options or {}) - RESET_OPTIONS)
        if unknown:
            raise ValueError(
                f"unknown reset options {unknown}; allowed: {', '.join(sorted(RESET_OPTIONS))}"
            )
        super().reset(seed=seed)
        options = options or {}
        if options.get("throw_id") is not None:
            if options.get("throw") is not None:
                raise ValueError("reset options name both a throw and a throw_id; give one")
            throw = self._table_throw(options["throw_id"])
        elif options.get("throw") is not None:
            throw = _as_throw(options["throw"])
        elif self._fixed_throw is not None:
            throw = self._fixed_throw
        else:
            throw = sample_throw(self.np_random, self.config.split, self.config.categories)
        self.throw = throw
        self._throw_dict = throw.to_dict()
        self.world.reset(throw)
        self.tracker = rules.EpisodeTracker()
        # finite-difference object state (the paper's targets); free flight at the start
        self._prev_obj_pos = self.world.object_position()
        self._obj_vel = self.world.object_velocity()
        self._obj_acc = np.array([0.0, 0.0, -GRAVITY])
        self._prev_drone_vel = np.zeros(3)
        self._drone_acc = np.zeros(3)
        # the camera starts on the launcher (the agent knows where it is)
        self._pitch, self._yaw = initial_camera_angles()
        self._update_camera(None)
        self._last_terms = {"success": 0.0, "distance": 0.0}
        if self._sensor is not None:
            self._sensor.reset()
            self._sense()
            for _ in range(rules.N_PASSIVE_FRAMES - 1):
                self._advance(np.zeros(3))
                self._update_camera(None)
                self._sense()
            return self._observation(), self._info()
        self._frames = [self._render_frame()]
        for _ in range(rules.N_PASSIVE_FRAMES - 1):
            self._advance(np.zeros(3))
            self._update_camera(None)
            self._frames.append(self._render_frame())
        return self._observation(), self._info()

    def step(self, action):
        if self._closed:
            raise RuntimeError("step() on a closed DroneCatchEnv; make a new env")
        if self.throw is None:
            raise RuntimeError("call reset() before step()")
        raw = np.asarray(action)
        if raw.dtype.kind not in "iuf":
            raise TypeError(
                f"action must be real numbers (float32 in [-1, 1]), got dtype {raw.dtype}"
            )
        if raw.shape != (5,):
            raise ValueError(
                f"action must have shape (5,): 5 entries (ax, ay, az, pitch, yaw), got {raw.shape}"
            )
        a = raw.astype(np.float64)
        if not np.all(np.isfinite(a)):
            raise ValueError(
                f"action contains NaN or infinite values: {a.tolist()}; "
                "actions must be finite, in [-1, 1]"
            )
        a = np.clip(a, -1.0, 1.0)
        if self.tracker.termination_reason is None:
            self._advance(a[:3] * self.max_acceleration)
        self._update_camera(a[3:])
        if self._sensor is not None:
            self._sense()
        else:
            self._frames = [*self._frames[1:], self._render_frame()]
        caught = self.tracker.termination_reason == rules.CAUGHT
        r, self._last_terms = rules.reward(
            caught, self.world.drone_position(), self.world.object_position()
        )
        reason = self.tracker.termination_reason
        terminated = reason in (rules.CAUGHT, rules.FLOOR, rules.REST)
        truncated = reason == rules.TIMEOUT
        return self._observation(), r, terminated, truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        w, h = self.render_size
        return self.world.render_third_person(w, h)

    def close(self):
        if not self._closed:
            self._closed = True
            self.world.close()

    # ------------------------------------------------------------------ internals
    def _table_throw(self, throw_id) -> Throw:
        if self._throw_table is None:
            from vreact.task.table import load_throw_table

            self._throw_table = load_throw_table(self._throw_table_arg)
        return self._throw_table.throw(throw_id)

    def _advance(self, accel: np.ndarray) -> None:
        ev = self.world.step(accel)
        if self.config.movement_noise > 0:
            self.world.displace_drone(self.np_random.normal(0.0, self.config.movement_noise, 3))
        dt = self.world.control_timestep
        p = self.world.object_position()
        v = (p - self._prev_obj_pos) / dt
        self._obj_acc = (v - self._obj_vel) / dt
        self._obj_vel, self._prev_obj_pos = v, p
        dv = self.world.drone_velocity()
        self._drone_acc = (dv - self._prev_drone_vel) / dt
        self._prev_drone_vel = dv
        rel = p - self.world.drone_position()
        speed = float(np.linalg.norm(self.world.object_velocity()))
        self.tracker.update(
            new_hits=ev.new_hits,
            touched_floor=ev.touched_floor,
            rel_object=rel,
            speed=speed,
            angular_speed=self.world.object_angular_speed(),
            entered_basket=ev.entered_basket,
        )

    def _update_camera(self, angles: np.ndarray | None) -> None:
        mode = self.config.camera_mode
        if mode == "fixed":
            self._pitch, self._yaw = 0.0, 0.0
        elif mode == "oracle":
            rel = self.world.object_position() - (
                self.world.drone_position() + np.array(drone_mod.CAMERA_OFFSET)
            )
            self._pitch, self._yaw = look_at_angles(rel)
        elif angles is not None:
            self._pitch = float(angles[0]) * PITCH_SCALE
            self._yaw = float(angles[1]) * YAW_SCALE

    def _render_frame(self) -> np.ndarray:
        img = self.world.render_ego(self._pitch, self._yaw, self.config.image_size)
        return np.ascontiguousarray(img.transpose(2, 0, 1))

    def _proprio(self) -> np.ndarray:
        return np.concatenate(
            [
                self.world.drone_position(),
                self.world.drone_velocity(),
                self._drone_acc,
                [self._pitch, self._yaw],
            ]
        ).astype(np.float32)

    def _sense(self) -> None:
        """What this control step senses, into the sensor buffer: a frame where the camera
        takes one (the others are not rendered), the camera angles, the proprioception."""
        step = self.tracker.steps
        frame = self._render_frame() if self._sensor.timing.takes_frame(step) else None
        proprio = self._proprio() if self.config.proprioception else None
        self._sensor.add(step, frame, (self._pitch, self._yaw), proprio)

    def _observation(self) -> dict:
        if self._sensor is not None:
            seen = self._sensor.observe(self.tracker.steps)
            obs = {"frames": seen["frames"], "frame_steps": seen["frame_steps"]}
            if self.config.proprioception:
                obs["proprio"] = seen["proprio"]
            if self.config.camera_mode == "oracle":
                obs["camera"] = seen["camera"]
            return obs
        obs = {"frames": np.concatenate(self._frames, axis=0)}
        if self.config.proprioception:
            obs["proprio"] = self._proprio()
        if self.config.camera_mode == "oracle":
            obs["camera"] = np.array([self._pitch, self._yaw], dtype=np.float32)
        return obs

    def _info(self) -> dict:
        w, t = self.world, self.tracker
        return {
            "object_position": w.object_position(),
            "object_velocity": self._obj_vel.copy(),
            "object_velocity_true": w.object_velocity(),
            "object_acceleration": self._obj_acc.copy(),
            "drone_position": w.drone_position(),
            "drone_velocity": w.drone_velocity(),
            "drone_acceleration": self._drone_acc.copy(),
            "camera_pitch": self._pitch,
            "camera_yaw": self._yaw,
            "category": self.throw.category,
            "collisions": t.collisions,
            "difficulty": rules.difficulty(t.collisions),
            "caught": t.termination_reason == rules.CAUGHT,
            "termination_reason": t.termination_reason,
            "step": t.steps,
            "reward_terms": dict(self._last_terms),
            "throw": dict(self._throw_dict),
        }


def _as_throw(throw: Throw | dict) -> Throw:
    if isinstance(throw, Throw):
        return throw
    if isinstance(throw, dict):
        return Throw.from_dict(throw)
    raise TypeError(f"throw must be a vreact Throw or a dict, got {type(throw).__name__}")
