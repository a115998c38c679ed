"""kill -9 at random points, then resume: every trainer ends with the weights and the log of
an uninterrupted run, byte for byte (tiny settings; each trainer runs as ``vreact train``
in a subprocess that is killed with SIGKILL a few times, then left to finish)."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from killhelp import run_to_end as _run
from killhelp import run_with_kills  # noqa: E402


def _same_bytes(a: Path, b: Path, names: list[str]) -> None:
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    from vreact.data.generate import generate

    out = tmp_path_factory.mktemp("kr") / "data"
    generate("train", 4, "still", out=out, image_size=16, n_samples=8, progress=False)
    return out


def test_forecaster_training_killed_and_resumed_is_exact(data, tmp_path):
    common = ["train", "forecaster", "--data", str(data), "--image-size", "16"]
    common += ["--batch-size", "8", "--iterations", "60", "--val-every", "4"]
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    _run(common + ["--out", str(ref)])
    n = run_with_kills(common + ["--out", str(killed)], killed, "state.pt", 3, seed=1)
    assert n >= 2
    _same_bytes(ref, killed, ["last.safetensors", "forecaster.safetensors", "log.jsonl"])
    assert len((ref / "log.jsonl").read_text().splitlines()) == 15


def test_a_moved_forecaster_run_resumes(data, tmp_path):
    common = ["train", "forecaster", "--data", str(data), "--image-size", "16"]
    common += ["--batch-size", "8", "--val-every", "4"]
    _run(common + ["--iterations", "4", "--out", str(tmp_path / "a")])
    shutil.move(tmp_path / "a", tmp_path / "b")
    _run(common + ["--iterations", "8", "--out", str(tmp_path / "b")])
    rows = [json.loads(x) for x in (tmp_path / "b" / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [4, 8]


def _tiny_forecaster(path: Path) -> Path:
    import torch

    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    torch.manual_seed(0)
    save_forecaster(Forecaster(ForecasterConfig(image_size=32)), path)
    return path


def test_sampler_training_killed_and_resumed_is_exact(tmp_path):
    fc = _tiny_forecaster(tmp_path / "fc")
    common = ["train", "sampler", "--forecaster", str(fc)]  # 32 px: read from its JSON
    common += ["--updates", "6", "--episodes-per-update", "2", "--workers", "1"]
    common += ["--n-samples", "4", "--teacher-samples", "16", "--val-every", "3"]
    common += ["--val-episodes", "2"]
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    _run(common + ["--out", str(ref)])
    n = run_with_kills(common + ["--out", str(killed)], killed, "state.pt", 2, seed=2)
    assert n >= 1
    _same_bytes(ref, killed, ["last.safetensors", "sampler.safetensors", "log.jsonl"])


def _curve_without_clock(run: Path) -> list[dict]:
    rows = [json.loads(x) for x in (run / "curve.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def test_modelfree_training_killed_and_resumed_is_exact(tmp_path):
    common = ["train", "modelfree", "--image-size", "32", "--n-envs", "1", "--n-steps", "4"]
    common += ["--total-timesteps", "96", "--checkpoint-every", "16", "--no-progress"]
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    _run(common + ["--out", str(ref)])
    n = run_with_kills(common + ["--out", str(killed)], killed, "state.pt", 2, seed=3)
    assert n >= 1
    # the weights tensor by tensor, bit for bit, and the same metadata (safetensors writes
    # SB3's shared-tensor aliases in a per-process hash order: the headers' bytes differ)
    from safetensors import safe_open

    with safe_open(ref / "policy.safetensors", "pt") as a:
        with safe_open(killed / "policy.safetensors", "pt") as b:
            assert a.metadata() == b.metadata() and sorted(a.keys()) == sorted(b.keys())
            for k in a.keys():
                ta, tb = a.get_tensor(k), b.get_tensor(k)
                assert ta.numpy().tobytes() == tb.numpy().tobytes(), k
    # the curve rows agree in everything but the wall-clock seconds
    assert _curve_without_clock(ref) == _curve_without_clock(killed)
    assert len(_curve_without_clock(ref)) == 6
