"""``vreact view``: watch one agent's episode live in MuJoCo's viewer.

The episode is episode ``--episode`` (repeat 0) of ``vreact evaluate --agent A --split S
--seed SEED``: the same throw and seeds, so what you watch is a row of that run's records.
The window shows the room from a third-person camera (the free camera starts where the
demo's videos look from; drag to move it), with the object's path (yellow spheres), the
drone's (blue), the agent's latest forecast (red) and the basket's catch volume (a green
box). The episode plays at real time (50 control steps per second; ``--speed`` scales it).

Keys (besides the viewer's own):

    space        pause / resume
    right arrow  one control step (0.02 s) while paused
    R            restart the episode (the same throw and seeds: the same episode again)
    close window end

A machine without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``) gets a clear message
and nothing else: run it on a desktop, over ``ssh -X``, or under ``xvfb-run``; or record
videos with ``vreact demo``. Not a test look (:mod:`vreact.eval.looks`): watching an
episode is no evaluation, but its default split is val all the same.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from vreact.configs import arg, from_dict
from vreact.errors import UsageError
from vreact.log import note
from vreact.task.splits import SPLIT_SIZES, run_counts

CONTROL_DT_S = 0.02  # s per control step (50 Hz)
KEY_SPACE, KEY_RIGHT, KEY_R = 32, 262, 82  # GLFW key codes
OBJECT_RGBA = (1.0, 0.85, 0.1, 0.9)
DRONE_RGBA = (0.2, 0.5, 1.0, 0.9)
FORECAST_RGBA = (1.0, 0.15, 0.1, 0.9)
BASKET_RGBA = (0.1, 0.9, 0.2, 0.25)
PATH_RADIUS_M, FORECAST_RADIUS_M = 0.02, 0.03
MAX_MARKERS = 400  # user_scn geoms drawn (paths thinned to fit)


@dataclass(frozen=True)
class ViewConfig:
    """watch one agent's episode live in MuJoCo's viewer (pause, step and restart with keys)

    The episode is episode --episode (repeat 0) of `vreact evaluate` with the same agent,
    split and seed. Keys: space pauses or resumes, the right arrow steps one control step
    while paused, R restarts the episode; close the window to end. Needs a display."""

    agent: str = arg("ours-full", "agent to watch (a registered name or package.module:factory)")
    split: str = arg("val", "throw split", choices=tuple(SPLIT_SIZES))
    episode: int = arg(0, "episode index of the evaluate run (its throw)")
    seed: int = arg(0, "evaluate's --seed (throw and seeds of the episode)")
    n_samples: int | None = arg(None, "N of the paper's planner (default: the agent's own)")
    speed: float = arg(1.0, "playback speed (1 = real time: 50 control steps per second)")
    paused: bool = arg(False, "start paused (step with the right arrow)")

    def __post_init__(self) -> None:
        from vreact.agents import registry
        from vreact.agents.interface import is_external

        n = SPLIT_SIZES[self.split]
        run_counts(self.split, 1, 1, 1, self.seed)
        from vreact import checks

        checks.count(self.episode, "--episode", 0, n - 1, f" (the {self.split} split has {n})")
        if self.agent not in registry.names() and not is_external(self.agent):
            raise UsageError(
                f"--agent {self.agent!r}: unknown; use one of {', '.join(registry.names())} "
                "or package.module:factory"
            )
        if self.n_samples is not None:
            checks.count(self.n_samples, "--n-samples", 1)
        if not (float(self.speed) > 0 and np.isfinite(float(self.speed))):
            raise UsageError(f"--speed must be > 0 (1 = real time), got {self.speed}")


def display_problem() -> str | None:
    """Why no window can open here, or None. Linux and the BSDs need an X or Wayland
    display; macOS and Windows have one."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd")):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            return "no DISPLAY or WAYLAND_DISPLAY is set (a headless machine)"
    return None


def glfw_problem() -> str | None:
    """Why GLFW (the viewer's window library) cannot start here, or None. MuJoCo's viewer
    ends the process when GLFW fails, so this asks GLFW first."""
    import warnings

    try:
        import glfw
    except ImportError as e:  # mujoco depends on it; a broken install
        return f"the glfw package does not import ({e})"
    errors: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = glfw.init()
        errors = [str(w.message) for w in caught]
    if not ok:
        return "GLFW could not open the display" + (f" ({errors[0]})" if errors else "")
    glfw.terminate()
    return None


def headless_message(why: str) -> str:
    return (
        f"vreact view needs a display: {why}. Run it on a desktop, over `ssh -X`, or "
        "under a virtual display (`xvfb-run -s '-screen 0 1280x720x24' vreact view ...`); "
        "for videos instead, `vreact demo --out DIR` writes a catch and a miss per agent"
    )


class EpisodePlayer:
    """One episode, one control step at a time: the env and agent as ``vreact evaluate``
    runs them, and the markers the viewer draws. Knows no window (tests drive it)."""

    def __init__(self, c: ViewConfig):
        from vreact.agents import default_config, make_agent
        from vreact.agents.models import image_size_for, model_runs
        from vreact.config import EnvConfig
        from vreact.demo import agent_config
        from vreact.env import DroneCatchEnv
        from vreact.eval.evaluate import episode_throw
        from vreact.jobs.version import episode_seeds

        cfg = default_config(c.agent, seed=c.seed)
        if c.n_samples is not None:
            cfg = agent_config(c.agent, c.n_samples, c.seed)
        size = image_size_for(None, model_runs(c.agent))
        self.env_config = EnvConfig(split=c.split, **({} if size is None else {"image_size": size}))
        self.env = DroneCatchEnv(config=self.env_config)
        self.agent = make_agent(c.agent, cfg, self.env_config)
        self.throw = episode_throw(c.seed, c.episode, c.split)
        self.env_seed, self.agent_seed = episode_seeds(c.seed, 0, c.episode)
        self.restart()

    def restart(self) -> None:
        obs, info = self.env.reset(seed=self.env_seed, options={"throw": self.throw})
        self.agent.reset(obs, info, seed=self.agent_seed)
        self.obs, self.info, self.done = obs, info, False
        self.first_step = self.steps
        self.object_path = [np.asarray(info["object_position"])]
        self.drone_path = [np.asarray(info["drone_position"])]

    def step(self) -> bool:
        """One control step; False once the episode has ended."""
        if self.done:
            return False
        obs, _, term, trunc, info = self.env.step(self.agent.act(self.obs))
        self.agent.observe(info)
        self.obs, self.info = obs, info
        self.done = bool(term or trunc)
        self.object_path.append(np.asarray(info["object_position"]))
        self.drone_path.append(np.asarray(info["drone_position"]))
        return not self.done

    @property
    def steps(self) -> int:
        """The env's step count (``info["step"]``, as evaluate's records count it; the
        reset's warm-up frames count too)."""
        return int(self.info["step"])

    def markers(self) -> list[tuple[np.ndarray, float, tuple]]:
        """(world position, radius m, rgba) spheres: paths, then the latest forecast."""
        w = self.env.world
        out = [(w.to_world(p), PATH_RADIUS_M, OBJECT_RGBA) for p in self.object_path]
        out += [(w.to_world(p), PATH_RADIUS_M, DRONE_RGBA) for p in self.drone_path]
        forecast = getattr(self.agent, "last_forecast", None)
        if forecast is not None:
            out += [(w.to_world(p), FORECAST_RADIUS_M, FORECAST_RGBA) for p in forecast]
        return out[-MAX_MARKERS:]

    def status(self) -> str:
        i = self.info
        if not self.done:
            return f"step {self.steps}"
        outcome = "caught" if i["caught"] else f"missed ({i['termination_reason']})"
        return f"step {self.steps}: {outcome}"

    def close(self) -> None:
        self.agent.close()
        self.env.close()


class Keys:
    """The viewer's key callback (run on the viewer's thread): flags the loop reads."""

    def __init__(self, paused: bool):
        self.paused, self.steps, self.restart = paused, 0, False

    def __call__(self, key: int) -> None:
        if key == KEY_SPACE:
            self.paused = not self.paused
        elif key == KEY_RIGHT:
            self.steps += 1
        elif key == KEY_R:
            self.restart = True


def draw(viewer, player: EpisodePlayer) -> None:
    """Put the player's markers and the basket into the viewer's user scene."""
    import mujoco

    scn = viewer.user_scn
    markers = player.markers()[: scn.maxgeom - 1]
    eye = np.eye(3).reshape(-1)
    for k, (pos, radius, rgba) in enumerate(markers):
        mujoco.mjv_initGeom(
            scn.geoms[k],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([radius, 0.0, 0.0]),
            np.asarray(pos, dtype=np.float64),
            eye,
            np.asarray(rgba, dtype=np.float32),
        )
    basket = player.env.world.to_world(np.asarray(player.info["drone_position"]))
    from vreact.world.drone import BASKET_INNER_HALF

    mujoco.mjv_initGeom(
        scn.geoms[len(markers)],
        mujoco.mjtGeom.mjGEOM_BOX,
        np.array([BASKET_INNER_HALF, BASKET_INNER_HALF, 0.1]),
        basket + np.array([0.0, 0.0, 0.17]),
        eye,
        np.asarray(BASKET_RGBA, dtype=np.float32),
    )
    scn.ngeom = len(markers) + 1


def play(viewer, player: EpisodePlayer, keys: Keys, speed: float, clock=time) -> None:
    """The loop: step at ``speed`` x real time unless paused (then one step per right
    arrow), redraw, until the window closes."""
    next_t = clock.monotonic()
    while viewer.is_running():
        if keys.restart:
            keys.restart = False
            player.restart()
        run = not keys.paused or keys.steps > 0
        if run and not player.done:
            if keys.paused:
                keys.steps -= 1
            with viewer.lock():
                player.step()
                draw(viewer, player)
        elif keys.paused:
            keys.steps = 0  # a step asked for after the end is dropped
        if hasattr(viewer, "set_texts"):
            viewer.set_texts((None, None, "vreact view", player.status()))
        viewer.sync()
        next_t += CONTROL_DT_S / speed
        clock.sleep(max(0.0, next_t - clock.monotonic()))
        next_t = max(next_t, clock.monotonic() - CONTROL_DT_S)


def main(cfg: dict | ViewConfig) -> dict:
    """Open the viewer on the episode of :class:`ViewConfig` (or a dict of its fields);
    returns the episode's outcome when the window closes."""
    c = from_dict(ViewConfig, cfg, "view")
    why = display_problem() or glfw_problem()
    if why:
        raise UsageError(headless_message(why))
    import mujoco
    import mujoco.viewer

    from vreact.world.scene import HIDDEN_GROUP

    player = EpisodePlayer(c)
    keys = Keys(bool(c.paused))
    w = player.env.world
    try:
        try:
            viewer = mujoco.viewer.launch_passive(w.model, w.data, key_callback=keys)
        except Exception as e:  # noqa: BLE001 - GLFW's reasons vary by platform
            raise UsageError(headless_message(f"the window did not open ({e})")) from e
        with viewer:
            viewer.opt.geomgroup[HIDDEN_GROUP] = 0
            third = getattr(w, "_third_cam", None)
            if third is not None:
                viewer.cam.lookat[:] = third.lookat
                viewer.cam.distance = third.distance
                viewer.cam.azimuth, viewer.cam.elevation = third.azimuth, third.elevation
            note(
                f"viewing {c.agent} on {c.split} episode {c.episode} (seed {c.seed}): "
                "space pauses, right arrow steps, R restarts; close the window to end"
            )
            draw(viewer, player)
            play(viewer, player, keys, float(c.speed))
        return {"steps": player.steps, "done": player.done, "caught": player.info["caught"]}
    finally:
        player.close()
