"""Offscreen rendering through one EGL (or OSMesa) context per process.

One :class:`Renderer` keeps one GL context and rebuilds only the model-dependent
``MjrContext`` when the scene changes. Images come back as ``(H, W, 3)`` uint8 arrays.

The worlds of a process share one renderer (:func:`shared_renderer`): a worker's lockstep
envs render through one GL context, and each scene's textures and meshes are uploaded
once per process (its ``MjrContext``, keyed by the scene, serves every world's private copy
of that scene's model), not once per env. The frames are the same, bit for bit
(tests/world/test_shared_renderer.py).
"""

from __future__ import annotations

import importlib
import os

import mujoco
import numpy as np


def _preload_triton() -> None:
    """Import triton (if installed) before the first GL context exists.

    Mesa's llvmpipe and triton each bring their own LLVM; loading triton's library after an
    EGL context has pulled in Mesa's LLVM segfaults the process (seen with the CUDA build of
    torch, where torchvision and torch.compile import triton). Loaded first, both coexist.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        try:
            import triton  # noqa: F401
        except Exception:  # noqa: BLE001 - a broken triton is torch's business, not ours
            pass


def _gl_context_class():
    """The GL context for ``MUJOCO_GL`` (default ``egl``), chosen explicitly so that
    rendering works even if ``mujoco`` was imported before ``vreact`` set the variable."""
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend not in ("egl", "osmesa", "glfw"):
        raise ValueError(
            f"MUJOCO_GL={backend!r} is not supported; use egl (default), osmesa or glfw"
        )
    if backend != "glfw":
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return importlib.import_module(f"mujoco.{backend}").GLContext


# the process that created a GL context here, and its llvmpipe thread count then: a fork of
# it inherits Mesa's state but not its threads, and hangs on its first frame unless the
# count was 0 (vreact's default, see vreact/__init__.py)
_gl_owner: tuple[int, str] | None = None


def _check_fork_safe() -> None:
    global _gl_owner
    pid, threads = os.getpid(), os.environ.get("LP_NUM_THREADS", "")
    if _gl_owner is not None and _gl_owner[0] != pid and _gl_owner[1] != "0":
        from vreact.errors import UsageError

        raise UsageError(
            "this process was forked from one that had rendered with llvmpipe threads "
            f"(LP_NUM_THREADS={_gl_owner[1] or 'unset'}), and would hang on its first frame; "
            "start workers with spawn or forkserver (e.g. gymnasium.make_vec(..., "
            "vectorization_mode='async', vector_kwargs={'context': 'spawn'})), or leave "
            "LP_NUM_THREADS at 0"
        )
    if _gl_owner is None or _gl_owner[0] != pid:
        _gl_owner = (pid, threads)


MAX_CACHED_CONTEXTS = 6  # scenes whose GPU-side resources stay uploaded


def release_freed_memory() -> None:
    """Hand memory freed by the C allocator back to the OS (glibc ``malloc_trim``).

    Switching scenes frees one ``MjrContext`` (its textures, a few MB) and allocates
    another; glibc keeps the freed pages in its arenas, where they fragment, and the
    process's RSS crept up by about 2 MB per 1,000 env steps with resets
    (benchmarks/soak.py). Trimming after each eviction keeps it flat. No-op elsewhere."""
    global _trim
    if _trim is None:
        try:
            import ctypes

            _trim = ctypes.CDLL("libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _trim = False
    if _trim:
        _trim(0)


_trim = None
_current: Renderer | None = None  # the renderer whose GL context is current in this process


class Renderer:
    def __init__(self, max_width: int, max_height: int, max_geom: int = 3000):
        _preload_triton()
        _check_fork_safe()
        self._gl = _gl_context_class()(max_width, max_height)
        global _current
        self._gl.make_current()
        _current = self
        self._max = (max_width, max_height)
        self._max_geom = max_geom
        self._model: mujoco.MjModel | None = None
        self._con: mujoco.MjrContext | None = None
        self._scn: mujoco.MjvScene | None = None
        self.option = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        # ("key", scene) or ("model", id(model)) -> (model, MjrContext, MjvScene)
        self._contexts: dict[tuple, tuple] = {}
        self._key: tuple | None = None
        self._buffers: dict[tuple[int, int], tuple[mujoco.MjrRect, np.ndarray]] = {}

    def _make_current(self) -> None:
        """Make this renderer's context current, unless it already is (switching costs)."""
        global _current
        if _current is not self:
            self._gl.make_current()
            _current = self

    def set_model(self, model: mujoco.MjModel, hidden_group: int | None = None, key=None) -> None:
        """Render ``model`` from now on. ``key``: what identifies its rendering assets
        (textures, meshes, materials; e.g. its scene), so that the copies of one model
        share one uploaded ``MjrContext``; None: the model object itself."""
        if model is self._model:
            return
        cache_key = ("key", key) if key is not None else ("model", id(model))
        if key is not None and self._key == cache_key:  # another copy of the same scene
            self._model = model
            return
        self._make_current()
        # one MjrContext (textures uploaded) per recently used scene: switching scenes
        # between episodes (or between the lockstep envs of a worker) then costs nothing
        # instead of ~15 ms
        cached = self._contexts.pop(cache_key, None)
        if cached is not None and (key is not None or cached[0] is model):
            _, self._con, self._scn = cached
        else:
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
            self._scn = mujoco.MjvScene(model, maxgeom=self._max_geom)
            self._scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self._scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            self._scn.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        self._contexts[cache_key] = (model, self._con, self._scn)
        evicted = False
        while len(self._contexts) > MAX_CACHED_CONTEXTS:
            _, con, _ = self._contexts.pop(next(iter(self._contexts)))
            con.free()
            evicted = True
        if evicted:
            release_freed_memory()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        if hidden_group is not None:
            self.option.geomgroup[hidden_group] = 0
        self._model, self._key = model, cache_key

    def render(
        self,
        data: mujoco.MjData,
        camera: mujoco.MjvCamera,
        width: int,
        height: int,
        markers: list[tuple[np.ndarray, float, np.ndarray]] | None = None,
    ) -> np.ndarray:
        """Render ``camera``'s view; ``markers`` are (position, radius, rgba) spheres drawn on top
        of the scene (trajectories, forecasts)."""
        if width > self._max[0] or height > self._max[1]:
            raise ValueError(
                f"image {width}x{height} exceeds the framebuffer {self._max[0]}x{self._max[1]}"
            )
        assert self._model is not None and self._scn is not None and self._con is not None
        self._make_current()
        mujoco.mjv_updateScene(
            self._model,
            data,
            self.option,
            self._pert,
            camera,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scn,
        )
        for pos, radius, rgba in markers or ():
            if self._scn.ngeom >= self._scn.maxgeom:
                break
            g = self._scn.geoms[self._scn.ngeom]
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([radius, 0, 0]),
                np.asarray(pos, dtype=np.float64),
                np.eye(3).ravel(),
                np.asarray(rgba, dtype=np.float32),
            )
            self._scn.ngeom += 1
        key = (width, height)
        if key not in self._buffers:
            self._buffers[key] = (
                mujoco.MjrRect(0, 0, width, height),
                np.empty((height, width, 3), dtype=np.uint8),
            )
        rect, buf = self._buffers[key]
        mujoco.mjr_render(rect, self._scn, self._con)
        mujoco.mjr_readPixels(buf, None, rect, self._con)
        return buf[::-1].copy()

    def close(self) -> None:
        global _current
        if self._gl is not None:
            self._make_current()
        for _, con, _ in self._contexts.values():
            con.free()
        self._contexts.clear()
        self._con, self._model, self._key = None, None, None
        if self._gl is not None:
            self._gl.free()
            self._gl = None
        if _current is self:
            _current = None


# the process's shared renderer: (pid, renderer, users); a forked child makes its own
_shared: tuple[int, Renderer, int] | None = None


def shared_renderer(max_width: int, max_height: int) -> Renderer:
    """The renderer the worlds of this process share (one GL context, one cache of
    uploaded scenes), made on first use; give it back with :func:`release_shared`."""
    global _shared
    pid = os.getpid()
    if _shared is not None and _shared[0] == pid:
        r = _shared[1]
        if max_width > r._max[0] or max_height > r._max[1]:
            raise ValueError(
                f"the shared renderer's framebuffer is {r._max[0]}x{r._max[1]}, smaller than "
                f"{max_width}x{max_height}; make every world with the same maximum size"
            )
        _shared = (pid, r, _shared[2] + 1)
        return r
    r = Renderer(max_width, max_height)
    _shared = (pid, r, 1)
    return r


def release_shared(renderer: Renderer) -> None:
    """A world is done with the shared renderer; the last one closes it."""
    global _shared
    if _shared is None or _shared[1] is not renderer or _shared[0] != os.getpid():
        renderer.close()  # not (or no longer) this process's shared one
        return
    pid, r, users = _shared
    if users > 1:
        _shared = (pid, r, users - 1)
        return
    _shared = None
    r.close()
