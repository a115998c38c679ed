"""`vreact compare`: two runs paired on the throws both ran, throws as clusters of repeats;
runs on different throws refused, naming why."""

import json

import numpy as np
import pytest

from vreact.agents.registry import shared_config
from vreact.cli import main as cli
from vreact.config import EnvConfig
from vreact.errors import UsageError
from vreact.eval import evaluate as ev
from vreact.eval.paired import clustered_difference, paired_difference
from vreact.report.compare import compare


def run(out, agent, episodes=4, seed=0, repeats=2):
    return ev.evaluate(
        agent,
        shared_config(agent, n_samples=50, seed=seed),
        EnvConfig(split="val", image_size=16),
        episodes=episodes,
        repeats=repeats,
        seed=seed,
        out=out,
        progress=False,
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("cmp")
    run(d / "oracle", "oracle")
    run(d / "still", "still", episodes=6)  # longer: compared on the 4 throws both ran
    run(d / "seed1", "still", seed=1)
    return d


def test_two_runs_are_compared_on_the_throws_both_ran(runs, capsys):
    r = compare(runs / "oracle", runs / "still")
    assert r["throws"] == 4 and r["episodes_a"] == 8 and r["episodes_b"] == 8
    assert r["b"]["throws"] == 6 and r["rate_b"] == 0.0
    assert r["low"] <= r["difference"] <= r["high"]
    assert cli(["compare", str(runs / "oracle"), str(runs / "still"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == json.loads(json.dumps(r))
    assert cli(["compare", str(runs / "oracle"), str(runs / "still")]) == 0
    assert "throws both ran: 4" in capsys.readouterr().out


def test_runs_on_different_throws_are_refused_naming_why(runs, tmp_path):
    with pytest.raises(UsageError, match="they ran different throws.*seed 0 vs 1"):
        compare(runs / "oracle", runs / "seed1")
    with pytest.raises(UsageError, match="not a run"):
        compare(runs / "oracle", tmp_path)


def test_one_repeat_per_throw_is_mcnemar_and_clusters_resample_throws():
    rng = np.random.default_rng(0)
    a, b = rng.random(60) < 0.6, rng.random(60) < 0.4
    one = clustered_difference([[x] for x in a], [[x] for x in b])
    flat = paired_difference(a, b)
    assert (one.difference, one.a_only, one.b_only) == (flat.difference, flat.a_only, flat.b_only)
    assert one.p_value == pytest.approx(flat.p_value)
    # three repeats of each throw: the same outcome thrice is one throw's evidence, not
    # three throws', so the clustered interval is as wide as the single-repeat one
    three = clustered_difference([[x] * 3 for x in a], [[x] * 3 for x in b])
    assert (three.low, three.high) == pytest.approx((one.low, one.high))
    naive = paired_difference(np.repeat(a, 3), np.repeat(b, 3))
    assert naive.high - naive.low < 0.7 * (three.high - three.low)
    with pytest.raises(ValueError, match="the same throws"):
        clustered_difference([[True]], [[True], [False]])
