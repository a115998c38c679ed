"""`vreact view`: the headless message (no display here), and the viewer's loop driven by a
stand-in viewer: paused, stepped, resumed and restarted by keys, it plays exactly the
episode `vreact evaluate` records for the same agent, split, seed and episode."""

from __future__ import annotations

import contextlib
import os

import mujoco
import numpy as np
import pytest

from vreact import view
from vreact.cli import main

EPISODE, N = 2, 50


def test_headless_message(monkeypatch, tmp_path, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    assert main(["view", "--agent", "oracle"]) == 2
    err = capsys.readouterr().err
    assert "needs a display" in err and "no DISPLAY or WAYLAND_DISPLAY" in err
    assert "xvfb-run" in err and "vreact demo" in err
    assert list(tmp_path.iterdir()) == []  # nothing written (no MUJOCO_LOG.TXT either)


@pytest.mark.skipif(bool(os.environ.get("DISPLAY")), reason="a display exists here")
def test_unreachable_display_is_a_message_not_an_exit(monkeypatch, tmp_path, capsys):
    """MuJoCo's viewer ends the process when GLFW fails; view asks GLFW first."""
    monkeypatch.setenv("DISPLAY", ":987")
    monkeypatch.chdir(tmp_path)
    assert main(["view", "--agent", "oracle"]) == 2
    err = capsys.readouterr().err
    assert "GLFW could not open the display" in err and ":987" in err
    assert list(tmp_path.iterdir()) == []


def test_bad_options_refused(capsys):
    assert main(["view", "--episode", "5000"]) == 2
    assert "--episode" in capsys.readouterr().err
    assert main(["view", "--speed", "0"]) == 2
    assert "--speed must be > 0" in capsys.readouterr().err
    assert main(["view", "--agent", "nobody"]) == 2
    assert "unknown" in capsys.readouterr().err


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def monotonic(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.t += s


class FakeViewer:
    """What play() uses of mujoco.viewer.Handle; ``script`` presses keys before sync k."""

    def __init__(self, model, keys, script: dict[int, list[int]], syncs: int):
        self.user_scn = mujoco.MjvScene(model, maxgeom=view.MAX_MARKERS + 10)
        self.keys, self.script, self.syncs, self.k = keys, script, syncs, 0
        self.trace: list[int] = []  # the player's step count at each sync
        self.player = None
        self.texts = None

    def is_running(self) -> bool:
        return self.k < self.syncs

    def lock(self):
        return contextlib.nullcontext()

    def set_texts(self, texts) -> None:
        self.texts = texts

    def sync(self) -> None:
        self.trace.append(self.player.steps)
        self.k += 1
        for key in self.script.get(self.k, []):
            self.keys(key)


def _evaluated_episode() -> dict:
    from vreact.agents import default_config
    from vreact.config import EnvConfig
    from vreact.eval.evaluate import EpisodeRunner, make_tasks

    env_cfg = EnvConfig(split="val")
    cfg = default_config("oracle", seed=0).replace(n_samples=N)
    task = make_tasks(0, EPISODE + 1, 1, env_cfg)[EPISODE]
    runner = EpisodeRunner("oracle", cfg, env_cfg)
    try:
        return runner.run(task)
    finally:
        runner.close()


def test_keys_pause_step_resume_restart_and_the_same_episode():
    want = _evaluated_episode()
    c = view.ViewConfig(agent="oracle", split="val", episode=EPISODE, n_samples=N, paused=True)
    player = view.EpisodePlayer(c)
    try:
        keys = view.Keys(paused=True)
        # 3 idle syncs (paused), 2 steps by the right arrow, then run to the end, restart
        script = {3: [view.KEY_RIGHT], 4: [view.KEY_RIGHT], 6: [view.KEY_SPACE]}
        end = 6 + want["steps"]
        script[end] = [view.KEY_R]
        viewer = FakeViewer(player.env.world.model, keys, script, end + 5)
        viewer.player = player
        clock = FakeClock()
        view.play(viewer, player, keys, speed=2.0, clock=clock)
        t, s0, n = viewer.trace, player.first_step, want["steps"]
        assert t[:3] == [s0] * 3  # paused: no step
        assert t[3:6] == [s0 + 1, s0 + 2, s0 + 2]  # a step per right arrow, paused again
        # resumed after sync 6: one step per sync, to the episode's end (evaluate's count)
        assert t[6 : 6 + n - s0 - 2] == list(range(s0 + 3, n + 1))
        assert t[end - 1] == n  # the end holds
        assert t[end] == s0 + 1  # R: the same episode from the start, still playing
        assert clock.t == pytest.approx(len(t) * view.CONTROL_DT_S / 2.0)  # 2x real time
    finally:
        player.close()
    # played to the end once more: the same episode as evaluate's record
    again = view.EpisodePlayer(c)
    try:
        while again.step():
            pass
        assert again.steps == want["steps"]
        assert bool(again.info["caught"]) == want["caught"]
        assert again.info["termination_reason"] == want["termination_reason"]
        assert again.status().endswith("caught" if want["caught"] else ")")
    finally:
        again.close()


def test_markers_in_the_world_frame():
    c = view.ViewConfig(agent="oracle", split="val", episode=EPISODE, n_samples=N)
    player = view.EpisodePlayer(c)
    try:
        for _ in range(5):
            player.step()
        viewer = FakeViewer(player.env.world.model, view.Keys(False), {}, 0)
        view.draw(viewer, player)
        markers = player.markers()
        scn = viewer.user_scn
        assert scn.ngeom == len(markers) + 1  # paths, forecast, and the basket
        w = player.env.world
        np.testing.assert_allclose(scn.geoms[0].pos, w.to_world(player.object_path[0]))
        np.testing.assert_allclose(
            scn.geoms[len(player.object_path)].pos, w.to_world(player.drone_path[0])
        )
        n_paths = len(player.object_path) + len(player.drone_path)
        assert len(markers) > n_paths  # the oracle's forecast is drawn too
        assert scn.geoms[len(markers)].type == mujoco.mjtGeom.mjGEOM_BOX
    finally:
        player.close()
