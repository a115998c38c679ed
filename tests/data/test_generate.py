"""``vreact generate``: layout and content, determinism, resume after damage or a kill,
refusal to mix, corrupt-shard detection and repair, full disk, bad input, backends."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest
from datahelpers import EPISODES, FAST, SPLIT, assert_same_content, dataset_content, run_gen

from vreact.cli import main as cli_main
from vreact.data import generate as gen
from vreact.data import shards
from vreact.data.shards import CorruptShardError, DiskFullError
from vreact.env import DroneCatchEnv
from vreact.task.table import canonical_table


def _shard_bytes(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in shards.shard_paths(out)}


def _last_group(out: Path) -> tuple[Path, str, int]:
    path = shards.shard_paths(out)[0]
    with h5py.File(path, "r") as f:
        k = max(int(g.attrs["episode"]) for g in f["data"].values())
    return path, f"/data/{shards.group_name(k)}", k


# ---------------------------------------------------------------------------- content
def test_layout_attributes_and_index(reference):
    cfg = json.loads((reference / gen.CONFIG_FILE).read_text())
    assert cfg["split"] == SPLIT and cfg["policy"] == "mixed" and cfg["seed"] == 0
    assert cfg["env_config"]["image_size"] == 16 and cfg["mix"]["p_oracle_noisy"] == 0.6
    assert cfg["throw_table"]["digest"] == canonical_table().digest()
    assert [p.name for p in shards.shard_paths(reference)] == ["shard_0.h5"]
    ids = canonical_table().split_ids(SPLIT)
    with h5py.File(reference / "shard_0.h5", "r") as f:
        assert f.attrs["format"] == shards.FORMAT
        assert json.loads(f.attrs["config"]) == {
            k: v for k, v in cfg.items() if k != "code_version"
        }
        groups = f["data"]
        assert sorted(groups) == sorted(shards.group_name(k) for k in range(EPISODES))
        for k in range(EPISODES):
            g = groups[shards.group_name(k)]
            a = g.attrs
            assert a["complete"] and a["episode"] == k and a["throw_id"] == ids[k]
            assert a["split"] == SPLIT and a["mode"] in ("oracle", "oracle_noisy", "still_tracking")
            assert a["difficulty"] in ("easy", "medium", "difficult")
            assert a["termination_reason"] in ("caught", "floor", "rest", "timeout")
            n = int(a["num_samples"])
            assert a["num_frames"] == n + 3 and 1 <= n <= 48
            frames = g["obs/frames"]
            assert frames.shape == (n + 3, 3, 16, 16) and frames.dtype == np.uint8
            assert frames.compression == "gzip" and frames.chunks[0] == shards.FRAME_CHUNK
            assert g["actions"].shape == (n, 5) and g["actions"].dtype == np.float32
            for key, (dtype, kind) in shards.ARRAYS.items():
                want = {"frames": n + 3, "obs": n + 1, "act": n}[kind]
                assert g[key].shape[0] == want and g[key].dtype == np.dtype(dtype), key
            assert shards.check_episode(g, deep=True) is None
            assert g["dones"][-1] and not g["dones"][:-1].any()
            assert bool(g["obs/caught"][-1]) == bool(a["caught"])
            assert int(g["obs/collisions"][-1]) == a["collisions"]
            assert json.loads(a["throw"])["throw_id"] == ids[k]
    index = pq.read_table(reference / gen.INDEX_FILE)
    assert index.column("episode").to_pylist() == list(range(EPISODES))
    assert index.column("throw_id").to_pylist() == [int(i) for i in ids[:EPISODES]]
    assert json.loads(index.schema.metadata[b"vreact.dataset"])["policy"] == "mixed"
    journal = gen.read_journal(reference)
    assert sorted(r["episode"] for r in journal) == list(range(EPISODES))


def test_recorded_steps_replay_in_the_env(reference):
    """The stored actions, replayed with the stored seed and throw, give the stored frames
    and states: the recording is faithful (and the dead-reckoned state integrates the
    commands)."""
    env = DroneCatchEnv(split=SPLIT, image_size=16)
    try:
        with h5py.File(reference / "shard_0.h5", "r") as f:
            for k in (0, EPISODES - 1):
                g = f["data"][shards.group_name(k)]
                arr = shards.read_episode(g)
                throw = json.loads(g.attrs["throw"])
                obs, info = env.reset(seed=int(g.attrs["env_seed"]), options={"throw": throw})
                np.testing.assert_array_equal(
                    obs["frames"], arr["obs/frames"][0:3].reshape(9, 16, 16)
                )
                vel = np.zeros(3)
                for t, a in enumerate(arr["actions"]):
                    obs, _, term, trunc, info = env.step(a)
                    j = t + 1
                    np.testing.assert_array_equal(
                        obs["frames"], arr["obs/frames"][j : j + 3].reshape(9, 16, 16)
                    )
                    np.testing.assert_array_equal(info["object_position"], arr["obs/object_pos"][j])
                    np.testing.assert_array_equal(info["object_velocity"], arr["obs/object_vel"][j])
                    np.testing.assert_array_equal(
                        info["object_acceleration"], arr["obs/object_acc"][j]
                    )
                    np.testing.assert_array_equal(info["drone_position"], arr["obs/drone_pos"][j])
                    assert arr["obs/camera"][j].tolist() == [
                        info["camera_pitch"],
                        info["camera_yaw"],
                    ]
                    assert arr["obs/collisions"][j] == info["collisions"]
                    acc = np.clip(a[:3].astype(np.float64), -1, 1) * 25.0
                    np.testing.assert_allclose(arr["obs/drone_acc_dr"][j], acc)
                    vel = vel + acc * 0.02
                    np.testing.assert_allclose(arr["obs/drone_vel_dr"][j], vel, atol=1e-12)
                    assert bool(term or trunc) == (t == len(arr["actions"]) - 1)
                assert info["termination_reason"] == g.attrs["termination_reason"]
    finally:
        env.close()


def test_same_seed_same_dataset_and_other_policies(reference, tmp_path):
    out = tmp_path / "again"
    run_gen(out)
    assert_same_content(reference, out)
    still = tmp_path / "still"
    run_gen(still, episodes=2, policy="still")
    with h5py.File(still / "shard_0.h5", "r") as f:
        for g in f["data"].values():
            assert g.attrs["mode"] == "still" and not g["actions"][()].any()
            assert not g["obs/drone_pos_dr"][()].any()
    rnd = tmp_path / "random"
    run_gen(rnd, episodes=2, policy="random")
    with h5py.File(rnd / "shard_0.h5", "r") as f:
        acts = np.concatenate([g["actions"][()] for g in f["data"].values()])
        assert acts.std() > 0.3


def test_two_workers_give_the_same_episodes(reference, tmp_path):
    out = tmp_path / "w2"
    s = run_gen(out, workers=2)
    assert s["complete"] and s["episodes_new"] == EPISODES
    assert [p.name for p in shards.shard_paths(out)] == ["shard_0.h5", "shard_1.h5"]
    assert_same_content(reference, out)
    # the training windows come in the same order, whichever shard holds an episode (so a
    # forecaster trained on either dataset is the same)
    from vreact.data.dataset import ThrowWindows

    a, b = ThrowWindows(reference), ThrowWindows(out)
    assert len(a) == len(b) > 0
    assert [a.locate(i)[1:] for i in range(len(a))] == [b.locate(i)[1:] for i in range(len(b))]
    assert any(b.locate(i)[0] != b.locate(0)[0] for i in range(len(b)))  # two shards used
    a.close()
    b.close()


# ---------------------------------------------------------------------------- resume
def test_rerun_is_a_no_op_and_more_episodes_extend(copy_of):
    out = copy_of()
    before = _shard_bytes(out)
    s = run_gen(out)
    assert s["episodes_new"] == 0 and s["complete"]
    assert _shard_bytes(out) == before
    s = run_gen(out, episodes=EPISODES + 1)
    assert s["episodes_new"] == 1 and s["episodes_done"] == EPISODES + 1


def test_unfinished_or_deleted_last_episode_is_redone(reference, copy_of):
    out = copy_of()
    path, group, k = _last_group(out)
    with h5py.File(path, "r+") as f:  # as a kill before the complete mark leaves it
        f[group].attrs["complete"] = False
        del f[group]["actions"]
    with pytest.warns(UserWarning, match="dropped 1 unfinished"):
        s = run_gen(out)
    assert s["episodes_new"] == 1
    assert_same_content(reference, out)
    with h5py.File(path, "r+") as f:
        del f[group]
    assert run_gen(out)["episodes_new"] == 1
    assert_same_content(reference, out)
    assert sorted(r["episode"] for r in gen.read_journal(out)) == list(range(EPISODES))


_KILL_SCRIPT = """
import sys
from vreact.data.generate import generate
generate({split!r}, {episodes}, "mixed", out=sys.argv[1], workers={workers}, **{fast!r})
"""


def _killed_run(out: Path, workers: int, after: int, episodes: int) -> None:
    script = _KILL_SCRIPT.format(split=SPLIT, episodes=episodes, workers=workers, fast=FAST)
    proc = subprocess.Popen([sys.executable, "-c", script, str(out)], start_new_session=False)
    journal = out / gen.JOURNAL_FILE
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and journal.read_bytes().count(b"\n") >= after:
                break
            time.sleep(0.01)
        time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()


@pytest.mark.parametrize("workers", [1, 2])
def test_kill_9_then_resume_gives_the_uninterrupted_dataset(reference, tmp_path, workers):
    out = tmp_path / "killed"
    _killed_run(out, workers, after=2, episodes=EPISODES)
    done = {r["episode"] for r in gen.read_journal(out)}
    assert 2 <= len(done) < EPISODES, "the run was not interrupted"
    # resume in-process: a killed parent's workers may still be finishing their write (the
    # shard's lock makes the resume wait for them)
    s = run_gen(out)
    assert s["complete"] and s["episodes_new"] <= EPISODES - len(done)
    assert_same_content(reference, out)
    index = pq.read_table(out / gen.INDEX_FILE).column("episode").to_pylist()
    assert index == list(range(EPISODES))


# ---------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    "change, key",
    [
        ({"policy": "oracle"}, "policy"),
        ({"image_size": 24}, "env_config.image_size"),
        ({"split": "test"}, "split"),
        ({"seed": 1}, "seed"),
        ({"n_samples": 64}, "agent_config.n_samples"),
    ],
)
def test_a_different_config_is_refused_and_nothing_is_touched(copy_of, change, key):
    out = copy_of()
    before = _shard_bytes(out), (out / gen.CONFIG_FILE).read_text()
    with pytest.raises(ValueError, match=f"different config.*{key}"):
        run_gen(out, **change)
    assert (_shard_bytes(out), (out / gen.CONFIG_FILE).read_text()) == before


def test_other_version_or_foreign_directories_are_refused(copy_of, tmp_path):
    out = copy_of()
    cfg = json.loads((out / gen.CONFIG_FILE).read_text())
    (out / gen.CONFIG_FILE).write_text(json.dumps({**cfg, "format_version": 99}))
    with pytest.raises(ValueError, match="format version 99"):
        run_gen(out)
    bare = copy_of("bare")
    (bare / gen.CONFIG_FILE).unlink()
    with pytest.raises(ValueError, match="no config.json"):
        run_gen(bare)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        run_gen(f)


# ---------------------------------------------------------------------------- damage
def test_truncated_shard_is_reported_with_its_episodes_and_repaired(reference, copy_of):
    out = copy_of()
    path = out / "shard_0.h5"
    os.truncate(path, path.stat().st_size // 2)
    with pytest.raises(CorruptShardError, match=r"shard_0\.h5.*truncated.*episode\(s\).*0, 1"):
        run_gen(out)
    with pytest.raises(CorruptShardError):
        from vreact.data.dataset import ThrowWindows

        ThrowWindows(out)
    with pytest.warns(UserWarning, match="moved to shard_0.h5.damaged"):
        s = run_gen(out, repair=True)
    assert s["episodes_new"] == EPISODES and (out / "shard_0.h5.damaged").exists()
    assert_same_content(reference, out)


def _damage_frames(path: Path, group: str) -> None:
    with h5py.File(path, "r") as f:
        info = f[group]["obs/frames"].id.get_chunk_info(0)
    with open(path, "r+b") as fh:
        fh.seek(info.byte_offset)
        fh.write(b"\xff" * min(info.size, 64))


def test_damaged_episode_is_named_and_repaired(reference, copy_of):
    out = copy_of()
    path, group, k = _last_group(out)
    _damage_frames(path, group)
    assert run_gen(out)["episodes_new"] == 0  # the light check reads no frames
    with pytest.raises(CorruptShardError, match=rf"shard_0\.h5, episode {k}: .*obs/frames"):
        run_gen(out, verify=True)
    from vreact.data.dataset import ThrowWindows

    ds = ThrowWindows(out)
    bad = next(i for i in range(len(ds)) if ds.locate(i)[1] == k)
    with pytest.raises(CorruptShardError, match=rf"shard_0\.h5, episode {k}"):
        ds[bad]
    ds.close()
    with pytest.warns(UserWarning, match=rf"deleted the damaged episode_{k} \(obs/frames"):
        s = run_gen(out, verify=True, repair=True)
    assert s["episodes_new"] == 1
    assert_same_content(reference, out)


# ---------------------------------------------------------------------------- disk
def test_full_disk_stops_cleanly_and_keeps_the_shards(reference, tmp_path, monkeypatch):
    out = tmp_path / "full"
    from vreact.data import writer

    real = writer.free_bytes
    calls = {"n": 0}

    def free(path):
        calls["n"] += 1
        return 10 * 2**20 if calls["n"] > 6 else real(path)

    monkeypatch.setattr(writer, "free_bytes", free)
    with pytest.raises(DiskFullError, match="MB free.*intact"):
        run_gen(out)
    content = dataset_content(out)
    assert 0 < len(content) < EPISODES
    index = pq.read_table(out / gen.INDEX_FILE).column("episode").to_pylist()
    assert index == sorted(content)
    monkeypatch.setattr(writer, "free_bytes", real)
    run_gen(out)
    assert_same_content(reference, out)


def test_disk_full_in_the_middle_of_a_write_leaves_no_partial_episode(
    reference, tmp_path, monkeypatch
):
    out = tmp_path / "enospc"
    real = shards.checksum
    calls = {"n": 0}

    def failing(a):
        calls["n"] += 1
        if calls["n"] == 3 * len(shards.ARRAYS) + 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(a)

    monkeypatch.setattr(shards, "checksum", failing)
    with pytest.raises(DiskFullError, match="disk full while writing episode_3"):
        run_gen(out)
    with h5py.File(out / "shard_0.h5", "r") as f:
        assert sorted(f["data"]) == [shards.group_name(k) for k in range(3)]
    monkeypatch.setattr(shards, "checksum", real)
    run_gen(out)
    assert_same_content(reference, out)


# ---------------------------------------------------------------------------- bad input
def test_bad_input_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "bad"
    with pytest.raises(ValueError, match="unknown split 'training'; allowed: train, val, test"):
        run_gen(out, split="training")
    with pytest.raises(ValueError, match="unknown policy 'expert'; allowed: oracle, still"):
        run_gen(out, policy="expert")
    with pytest.raises(ValueError, match="more than the 5000 throws"):
        run_gen(out, episodes=5001)
    with pytest.raises(ValueError, match="episodes must be an integer >= 1"):
        run_gen(out, episodes=0)
    with pytest.raises(ValueError, match="unknown backend"):
        run_gen(out, backend="dask")
    with pytest.raises(ValueError, match="image_size"):
        run_gen(out, image_size=8)
    assert not out.exists()


def test_cli_reports_bad_input_and_generates(tmp_path, capsys):
    out = tmp_path / "cli"
    with pytest.raises(SystemExit) as e:
        cli_main(["generate", "--out", str(out), "--policy", "expert"])
    assert e.value.code == 2 and "invalid choice: 'expert'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli_main(["generate", "--out", str(out), "--split", "training"])
    assert "invalid choice: 'training'" in capsys.readouterr().err
    assert gen.main({"out": str(out), "episodes": 1, "policy": None, **FAST})["complete"]
    with pytest.raises(ValueError, match="unknown policy"):
        gen.main({"out": str(out), "policy": "expert"})
    with pytest.raises(ValueError, match="unknown generate options"):
        gen.main({"out": str(out), "agent": "oracle"})
    args = ["generate", "--out", str(out), "--episodes", "1", "--split", "train"]
    args += ["--image-size", "16", "--no-progress"]
    assert cli_main(args) == 2
    assert "different config" in capsys.readouterr().err


def test_help_documents_the_mix(capsys):
    with pytest.raises(SystemExit):
        cli_main(["generate", "--help"])
    text = capsys.readouterr().out
    assert "oracle_noisy" in text and "60%" in text and "still_tracking" in text


# ---------------------------------------------------------------------------- backends
def test_ray_backend_needs_ray(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ValueError, match="pip install ray"):
        run_gen(tmp_path / "ray", backend="ray")


def test_shards_written_with_the_old_attribute_name_still_read(copy_of, reference):
    """Shards recorded before the rename spell the termination reason ``outcome``."""
    from vreact.data.stats import episode_rows
    from vreact.export.episodes import iter_episodes

    out = copy_of()
    for path in sorted(out.glob("shard_*.h5")):
        with h5py.File(path, "r+") as f:
            for g in f["data"].values():
                rec = json.loads(g.attrs["record"])
                rec["outcome"] = rec.pop("termination_reason")
                g.attrs["record"] = json.dumps(rec)
                g.attrs["outcome"] = g.attrs["termination_reason"]
                del g.attrs["termination_reason"]
    (out / "index.parquet").unlink()  # rebuilt from the shards by the next scan
    new = {r["episode"]: r["termination_reason"] for r in episode_rows(reference)}
    old = {r["episode"]: r["termination_reason"] for r in episode_rows(out)}
    assert old == new and set(new.values()) <= {"caught", "floor", "rest", "timeout"}
    eps = list(iter_episodes(out))
    assert [e.attrs["termination_reason"] for e in eps] == [new[e.index] for e in eps]
    s = run_gen(out)  # resume: nothing to redo, the old shards accepted
    assert s["episodes_new"] == 0 and s["complete"]


def test_a_damaged_journal_is_rebuilt_from_the_shards_with_a_warning(tmp_path):
    import warnings as _w

    from vreact.data import generate as gen

    out = tmp_path / "ds"
    gen.generate("val", 2, "still", out=out, image_size=16, n_samples=8, progress=False)
    journal = out / gen.JOURNAL_FILE
    with journal.open("ab") as f:
        f.write(b'{"episode": 1, "cut sh\n')
    with _w.catch_warnings(record=True) as caught:
        _w.simplefilter("always")
        gen.generate("val", 2, "still", out=out, image_size=16, n_samples=8, progress=False)
    msgs = [str(w.message) for w in caught if "rebuilt from the shards" in str(w.message)]
    assert len(msgs) == 1 and "1 damaged line(s)" in msgs[0]
    assert b"cut sh" not in journal.read_bytes()  # rebuilt: two whole lines
    assert len(journal.read_text().splitlines()) == 2
