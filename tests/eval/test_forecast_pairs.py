"""Per-window forecast errors (`vreact evaluate-forecaster` writes window_errors.csv.gz)
and the paired comparison of two forecasters on the same windows that the report's
forecast claim is judged on (vreact.eval.forecast_pairs)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from vreact.cli import main
from vreact.errors import UsageError
from vreact.eval.forecast_pairs import paired, read_windows
from vreact.eval.forecaster import WINDOWS_FILE, write_windows
from vreact.report.claims import claim_forecast

CKPT = Path(__file__).resolve().parents[2] / "checkpoints"


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    from vreact.data import generate as gen

    root = tmp_path_factory.mktemp("fpairs")
    data = root / "data"
    gen.generate("val", 3, "random", out=data, image_size=64, progress=False)
    out = {}
    for name, run in (("ours", "forecaster_cpu"), ("cpp", "cpp_cpu")):
        out[name] = root / name
        argv = ["evaluate-forecaster", "--run", str(CKPT / run), "--data", str(data)]
        assert main(argv + ["--out", str(out[name])]) == 0
    return out


def test_windows_recorded_beside_the_means(measured):
    for d in measured.values():
        errors = json.loads((d / "errors.json").read_text())
        assert errors["windows"] == WINDOWS_FILE
        w = read_windows(d / WINDOWS_FILE)
        assert len(w["episode"]) == errors["samples"]
        assert w["l2_position"].mean() == pytest.approx(errors["l2_position"], abs=1e-6)
        assert set(w["episode"].tolist()) == {0, 1, 2}
    ours = read_windows(measured["ours"] / WINDOWS_FILE)
    assert ours["l2_velocity"].mean() > 0  # the forecaster's three heads, the CPP's one
    assert "l2_velocity" not in read_windows(measured["cpp"] / WINDOWS_FILE)


def test_paired_on_real_windows(measured):
    a, b = measured["ours"] / WINDOWS_FILE, measured["cpp"] / WINDOWS_FILE
    ab, ba = paired(a, b), paired(b, a)
    assert ab["difference"] == pytest.approx(ab["mean_a"] - ab["mean_b"], abs=1e-9)
    assert ba["difference"] == pytest.approx(-ab["difference"], abs=1e-9)
    lo, hi = ab["ci95"]
    assert lo <= ab["difference"] <= hi
    assert ab["episodes"] == 3
    assert ab["episodes_a_better"] == ba["episodes_b_better"]
    assert paired(a, b) == ab  # seeded: the same records give the same interval


def _write(path: Path, episodes, errors) -> Path:
    t = np.concatenate([np.arange(np.sum(episodes == e)) for e in np.unique(episodes)])
    w = {"episode": episodes, "t": t, "l2_position": np.asarray(errors, dtype=np.float64)}
    return write_windows(path, w)


def test_clusters_and_sign_test(tmp_path):
    eps = np.repeat(np.arange(20), 10)
    base = np.random.default_rng(0).uniform(0.2, 0.6, eps.size)
    # better by 0.05 m in every window: the interval is that, every episode better
    a = _write(tmp_path / "a.csv.gz", eps, base - 0.05)
    b = _write(tmp_path / "b.csv.gz", eps, base)
    r = paired(a, b)
    assert r["difference"] == pytest.approx(-0.05, abs=1e-6)
    assert r["ci95"][1] < 0 and r["episodes_a_better"] == 20 and r["p_sign"] < 1e-5
    # one episode much better, the rest equal: the windows look many, the episodes few
    one = base.copy()
    one[eps == 0] -= 1.0
    r = paired(_write(tmp_path / "c.csv.gz", eps, one), b)
    assert r["ci95"][0] < r["difference"] and r["ci95"][1] == pytest.approx(0.0, abs=1e-6)
    assert r["episodes_a_better"] == 1 and r["p_sign"] == 1.0
    claim = claim_forecast({"ours": {"position": 0.3}, "cpp": {"position": 0.35}, "paired": r})
    assert claim.holds is False and claim.basis == "paired windows"  # not below 0
    good = paired(a, b)
    claim = claim_forecast({"ours": {"position": 0.3}, "cpp": {"position": 0.35}, "paired": good})
    assert claim.holds is True and "episodes resampled" in claim.detail


def test_other_windows_or_damaged_files_are_refused(tmp_path):
    eps = np.repeat(np.arange(3), 4)
    a = _write(tmp_path / "a.csv.gz", eps, np.ones(eps.size))
    b = _write(tmp_path / "b.csv.gz", eps + 1, np.ones(eps.size))
    with pytest.raises(UsageError, match="different windows"):
        paired(a, b)
    bad = tmp_path / "bad.csv.gz"
    bad.write_bytes(b"not gzip")
    with pytest.raises(UsageError, match="not a readable"):
        read_windows(bad)
    with gzip.open(tmp_path / "nan.csv.gz", "wt") as f:
        f.write("episode,t,l2_position\n0,0,x\n")
    with pytest.raises(UsageError, match="non-numeric"):
        read_windows(tmp_path / "nan.csv.gz")
