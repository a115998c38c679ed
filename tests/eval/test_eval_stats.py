"""Summary math on synthetic records: pooled rate, std over repeats, Wilson interval,
per-category / per-difficulty breakdowns and termination shares."""

import math

import pytest

from vreact.eval.stats import sample_std, summarize, wilson_interval


def rec(repeat, episode, caught, category="apple", difficulty="easy", reason=None, **extra):
    return {
        "repeat": repeat,
        "episode": episode,
        "category": category,
        "difficulty": difficulty,
        "caught": caught,
        "termination_reason": reason or ("caught" if caught else "floor"),
        "min_distance": 0.0 if caught else 1.0,
        "total_reward": 1.0 if caught else -0.5,
        "steps": 20,
        **extra,
    }


def test_wilson_interval_matches_known_values():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(1 - 0.2775, abs=1e-4)
    lo, hi = wilson_interval(81, 263)  # textbook example: 0.2553-0.3662
    assert lo == pytest.approx(0.2553, abs=1e-4) and hi == pytest.approx(0.3662, abs=1e-4)
    with pytest.raises(ValueError):
        wilson_interval(0, 0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_sample_std():
    assert sample_std([0.5]) == 0.0
    assert sample_std([0.5, 0.25]) == pytest.approx(math.sqrt(2) * 0.125)
    assert sample_std([0.5, 0.25], ddof=0) == pytest.approx(0.125)


def test_summary_pools_repeats_and_breaks_down():
    records = [
        # repeat 0: 2 of 4 caught; repeat 1: 1 of 4
        rec(0, 0, True, "apple", "easy"),
        rec(0, 1, True, "bowl", "medium"),
        rec(0, 2, False, "bowl", "medium"),
        rec(0, 3, False, "apple", "difficult", reason="timeout"),
        rec(1, 0, True, "apple", "easy"),
        rec(1, 1, False, "bowl", "medium"),
        rec(1, 2, False, "bowl", "medium"),
        rec(1, 3, False, "apple", "difficult", reason="rest"),
    ]
    s = summarize(records[::-1], config={"agent": "x"})  # order must not matter
    assert s["config"] == {"agent": "x"}
    assert s["episodes_done"] == 8 and s["successes"] == 3
    assert s["success_rate"] == pytest.approx(3 / 8)
    assert [p["success_rate"] for p in s["per_repeat"]] == [0.5, 0.25]
    assert [p["repeat"] for p in s["per_repeat"]] == [0, 1]
    assert s["success_rate_std"] == pytest.approx(math.sqrt(2) * 0.125)  # sample std
    assert s["ci95"] == pytest.approx(list(wilson_interval(3, 8)))
    assert s["ci95"][0] < s["success_rate"] < s["ci95"][1]
    assert s["per_category"] == {
        "apple": {"success_rate": 0.5, "count": 4},
        "bowl": {"success_rate": 0.25, "count": 4},
    }
    assert s["per_difficulty"]["easy"] == {"success_rate": 1.0, "count": 2}
    assert s["per_difficulty"]["medium"] == {"success_rate": 0.25, "count": 4}
    assert s["per_difficulty"]["difficult"] == {"success_rate": 0.0, "count": 2}
    assert s["termination_share"] == {
        "caught": 3 / 8,
        "floor": 3 / 8,
        "rest": 1 / 8,
        "timeout": 1 / 8,
    }
    assert s["mean_min_distance"] == pytest.approx(5 / 8)
    assert summarize(records, config={"agent": "x"}) == s


def test_single_repeat_has_zero_std_and_missing_difficulties_are_empty():
    s = summarize([rec(0, 0, True), rec(0, 1, False)])
    assert s["success_rate"] == 0.5 and s["success_rate_std"] == 0.0
    assert s["per_difficulty"]["medium"] == {"success_rate": None, "count": 0}


def test_agent_stats_are_averaged_ignoring_missing_values():
    s = summarize(
        [
            rec(0, 0, True, forecast_error=0.1),
            rec(0, 1, False, forecast_error=0.3),
            rec(0, 2, False, forecast_error=None),
        ]
    )
    assert s["agent_stats_mean"] == {"forecast_error": pytest.approx(0.2)}


def test_no_records_is_an_error():
    with pytest.raises(ValueError, match="no episode records"):
        summarize([])
