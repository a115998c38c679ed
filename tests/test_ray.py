"""The ray backend against a real Ray (the ``vreact[ray]`` extra, which ``make test``
installs): a local instance with 2 CPUs, then a 2-node cluster started on 127.0.0.1
(``ray start --head`` plus one ``ray start --address`` worker node, stopped at the end).
Evaluations, a recording and a tiny experiment give the same records as the process
backend; an address nobody listens on is a fast one-line error."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import ray

import vreact
from vreact import experiments as E
from vreact.cli import main as cli_main
from vreact.data import generate as gen
from vreact.data import shards
from vreact.eval import evaluate as ev
from vreact.jobs import ray_backend

RAY = str(Path(sys.executable).with_name("ray"))
SRC = str(Path(vreact.__file__).resolve().parents[1])  # what the nodes must import
EVAL = ["--agent", "random", "--split", "val", "--episodes", "3", "--repeats", "2"]
EVAL += ["--image-size", "16", "--no-progress"]  # random has no planner: no N, no H


def journal(out: Path) -> list[dict]:
    """episodes.jsonl in (repeat, episode) order."""
    rows = [json.loads(x) for x in (out / ev.EPISODES_FILE).read_text().splitlines()]
    return sorted(rows, key=lambda r: (r["repeat"], r["episode"]))


def assert_same_records(a: Path, b: Path) -> None:
    ra, rb = journal(a), journal(b)
    assert len(ra) == len(rb) > 0
    for x, y in zip(ra, rb, strict=True):
        key = ("repeat", "episode", "caught", "steps", "min_distance")
        assert [x[k] for k in key] == [y[k] for k in key]
        assert x == y  # and everything else: throw, seeds, reward, collisions


@pytest.fixture(scope="module")
def process_eval(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("proc") / "eval"
    assert cli_main(["evaluate", *EVAL, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def local_ray():
    ray_backend.shutdown()
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="WARNING")
    yield
    ray.shutdown()


def test_local_ray_evaluates_the_same_records(local_ray, process_eval, tmp_path):
    assert ray.cluster_resources()["CPU"] == 2
    out = tmp_path / "ray"
    argv = ["evaluate", *EVAL, "--workers", "2", "--backend", "ray", "--out", str(out)]
    assert cli_main(argv) == 0
    assert_same_records(process_eval, out)
    s = json.loads((out / ev.SUMMARY_FILE).read_text())
    ref = json.loads((process_eval / ev.SUMMARY_FILE).read_text())
    assert s["success_rate"] == ref["success_rate"] and s["complete"]


def _dataset(out: Path) -> dict:
    content = {}
    for path in shards.shard_paths(out):
        import h5py

        with h5py.File(path, "r") as f:
            for g in f["data"].values():
                arrays = shards.read_episode(g)
                content[int(g.attrs["episode"])] = {
                    k: v.tobytes() for k, v in arrays.items() if hasattr(v, "tobytes")
                }
    return content


def test_local_ray_records_the_same_dataset(local_ray, tmp_path):
    kw = dict(image_size=16, n_samples=32, progress=False)
    a = gen.generate("val", 4, "mixed", out=tmp_path / "proc", **kw)
    b = gen.generate("val", 4, "mixed", out=tmp_path / "ray", workers=2, backend="ray", **kw)
    assert a["complete"] and b["complete"]
    assert [p.name for p in shards.shard_paths(tmp_path / "ray")] == ["shard_0.h5", "shard_1.h5"]
    da, db = _dataset(tmp_path / "proc"), _dataset(tmp_path / "ray")
    assert sorted(da) == sorted(db) == [0, 1, 2, 3]
    assert da == db


def test_an_unreachable_cluster_is_a_fast_clear_error(tmp_path, capsys):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nobody listens there now
    out = tmp_path / "never"
    t0 = time.monotonic()
    argv = ["evaluate", *EVAL, "--backend", "ray", "--ray-address", f"127.0.0.1:{port}"]
    assert cli_main([*argv, "--out", str(out)]) == 2
    assert time.monotonic() - t0 < ray_backend.CONNECT_TIMEOUT_S + 5
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"cannot reach a Ray cluster at --ray-address 127.0.0.1:{port}" in err
    assert not out.exists()


# ---------------------------------------------------------------------------- training
def _weights(path: Path) -> dict:
    from safetensors.torch import load_file

    return {k: v.numpy().tobytes() for k, v in load_file(path).items()}


@pytest.fixture(scope="module")
def train_data(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("data")
    kw = dict(image_size=16, n_samples=32, progress=False)
    assert gen.generate("train", 4, "mixed", out=out, **kw)["complete"]
    return out


def test_forecaster_on_ray_trains_and_resumes_to_the_same_weights(
    local_ray, train_data, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)  # relative --out: the task trains in this directory
    argv = ["train", "forecaster", "--data", str(train_data), "--image-size", "16"]
    argv += ["--batch-size", "16", "--val-every", "5", "--seed", "3"]
    runs = {"proc": ("process", "process"), "mixed": ("process", "ray"), "ray": ("ray", "ray")}
    for out, backends in runs.items():
        for iterations, backend in zip(("5", "10"), backends, strict=True):
            run = [*argv, "--out", out, "--backend", backend, "--iterations", iterations]
            assert cli_main(run) == 0  # the second resumes from iteration 5
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])  # printed here
    assert summary["iterations"] == 10
    log = [json.loads(x) for x in Path("ray/log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in log] == [5, 10]
    ref = json.loads(Path("proc/summary.json").read_text())
    assert summary["torch_threads"] == ref["torch_threads"]
    assert summary["best_val_l2_position"] == ref["best_val_l2_position"]
    ref_weights = _weights(Path("proc/last.safetensors"))
    assert _weights(Path("ray/last.safetensors")) == ref_weights
    assert _weights(Path("mixed/last.safetensors")) == ref_weights  # resumed on the other


def test_modelfree_on_ray_gives_the_same_weights(local_ray, tmp_path):
    argv = ["train", "modelfree", "--image-size", "16", "--n-envs", "1", "--n-steps", "8"]
    argv += ["--total-timesteps", "16", "--checkpoint-every", "16", "--no-progress"]
    assert cli_main([*argv, "--out", str(tmp_path / "proc")]) == 0
    assert cli_main([*argv, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    a, b = (json.loads((tmp_path / r / "summary.json").read_text()) for r in ("proc", "ray"))
    assert a["num_timesteps"] == b["num_timesteps"] == 16
    w = [_weights(tmp_path / r / "policy.safetensors") for r in ("proc", "ray")]
    assert w[0] == w[1]


@pytest.mark.parametrize("what", ["forecaster", "modelfree"])
def test_training_against_an_unreachable_cluster_is_a_clear_error(
    what, train_data, tmp_path, capsys
):
    address = f"127.0.0.1:{_free_port()}"  # nobody listens there
    out = tmp_path / "never"
    argv = ["train", what, "--out", str(out), "--backend", "ray", "--ray-address", address]
    assert cli_main([*argv, *(["--data", str(train_data)] if what == "forecaster" else [])]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"vreact train {what}: error: cannot reach a Ray cluster at")
    assert not out.exists()


# ---------------------------------------------------------------------------- cluster
def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _stop(proc: subprocess.Popen) -> None:
    """Stop one `ray start --block` and the node processes it started (its own session)."""
    for sig, wait in ((signal.SIGTERM, 3), (signal.SIGKILL, 10)):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=wait)
            break
        except subprocess.TimeoutExpired:
            continue
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # what is left of the node's session


@pytest.fixture(scope="module")
def cluster():
    """A head node and one worker node (1 CPU each) on 127.0.0.1; yields the address."""
    ray.shutdown()
    ray_backend.shutdown()
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": SRC, "RAY_USAGE_STATS_ENABLED": "0"}
    common = ["--block", "--num-cpus=1", "--node-ip-address=127.0.0.1", "--disable-usage-stats"]
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [RAY, "start", "--head", f"--port={port}", "--include-dashboard=false", *common],
                env=env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        address = f"127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "the head node did not start"
                time.sleep(0.2)
        procs.append(
            subprocess.Popen(
                [RAY, "start", f"--address={address}", *common],
                env=env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        ray.init(address=address, logging_level="WARNING")
        while len([n for n in ray.nodes() if n["Alive"]]) < 2:
            assert time.monotonic() < deadline, "the worker node did not join"
            time.sleep(0.2)
        yield address
    finally:
        ray.shutdown()
        for p in reversed(procs):
            _stop(p)


def test_a_two_node_cluster_evaluates_the_same_records(cluster, process_eval, tmp_path):
    nodes = [n for n in ray.nodes() if n["Alive"]]
    assert len(nodes) == 2 and ray.cluster_resources()["CPU"] == 2
    out = tmp_path / "cluster"
    argv = ["evaluate", *EVAL, "--workers", "2", "--backend", "ray", "--ray-address", cluster]
    assert cli_main([*argv, "--out", str(out)]) == 0
    assert_same_records(process_eval, out)


def test_a_tiny_experiment_on_the_cluster_matches_the_process_backend(cluster, tmp_path):
    argv = ["experiment", "main", "--only", "oracle_N10_x3", "oracle_N100_x3", "--episodes", "2"]
    argv += ["--image-size", "16", "--no-progress", "--workers", "2"]
    assert cli_main([*argv, "--out", str(tmp_path / "proc")]) == 0
    ray_argv = [*argv, "--backend", "ray", "--ray-address", cluster]
    assert cli_main([*ray_argv, "--out", str(tmp_path / "ray")]) == 0
    for cell in ("oracle_N10_x3", "oracle_N100_x3"):
        assert_same_records(tmp_path / "proc" / cell, tmp_path / "ray" / cell)
    rec = json.loads((tmp_path / "ray" / E.EXPERIMENT_FILE).read_text())
    assert set(rec["experiments"]["main"]["status"].values()) >= {"done"}
    assert rec["experiments"]["main"]["status"]["oracle_N10_x3"] == "done"
