"""Paired comparisons and bootstrap correlations (vreact.eval.paired)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vreact.eval import paired


def _exact_mcnemar(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value, written out from the binomial law."""
    n, k = b + c, min(b, c)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


def test_counts_difference_and_mcnemar_match_definition():
    rng = np.random.default_rng(3)
    a = rng.random(400) < 0.7
    b = rng.random(400) < 0.55
    r = paired.paired_difference(a, b, n_resamples=1999)
    assert r.n == 400
    assert r.a_only == int(np.sum(a & ~b)) and r.b_only == int(np.sum(~a & b))
    assert r.difference == pytest.approx(a.mean() - b.mean())
    assert r.p_value == pytest.approx(_exact_mcnemar(r.a_only, r.b_only), rel=1e-9)
    assert r.low < r.difference < r.high
    assert r.low > 0  # a 15-point gap on 400 throws is clear


def test_paired_interval_is_narrower_than_independent_one_for_correlated_outcomes():
    # B catches what A catches, minus a few throws: strongly paired outcomes
    rng = np.random.default_rng(0)
    a = rng.random(300) < 0.6
    b = a.copy()
    flip = rng.choice(np.flatnonzero(a), size=12, replace=False)
    b[flip] = False
    r = paired.paired_difference(a, b, n_resamples=1999)
    # independent (unpaired) normal interval of the difference of two proportions
    pa, pb, n = a.mean(), b.mean(), len(a)
    half = 1.96 * math.sqrt(pa * (1 - pa) / n + pb * (1 - pb) / n)
    assert (r.high - r.low) < half  # less than half the independent interval's width
    assert r.low > 0  # 12 of 12 discordant throws favour A
    assert paired.verdict(r.low, r.high) == "holds"


def test_identical_outcomes_give_a_zero_interval():
    a = [True, False, True, True]
    r = paired.paired_difference(a, a)
    assert (r.difference, r.low, r.high, r.p_value) == (0.0, 0.0, 0.0, 1.0)
    assert paired.verdict(r.low, r.high) == "fails"  # no positive effect left


def test_same_seed_same_interval_other_seed_differs():
    rng = np.random.default_rng(1)
    a, b = rng.random(200) < 0.5, rng.random(200) < 0.45
    r1 = paired.paired_difference(a, b, seed=5, n_resamples=999)
    r2 = paired.paired_difference(a, b, seed=5, n_resamples=999)
    r3 = paired.paired_difference(a, b, seed=6, n_resamples=999)
    assert (r1.low, r1.high) == (r2.low, r2.high)
    assert (r1.low, r1.high) != (r3.low, r3.high)


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        ([True, False], [True], "same throws"),
        ([True], [False], "at least 2"),
        ([0, 2, 1], [0, 1, 1], "booleans"),
        ([[True, False]], [[True, False]], "1-d"),
    ],
)
def test_bad_outcomes_are_refused(a, b, match):
    with pytest.raises(ValueError, match=match):
        paired.paired_difference(a, b)


def test_correlation_interval_covers_rho_and_separates_signal_from_noise():
    rng = np.random.default_rng(2)
    x = rng.normal(size=150)
    strong = paired.correlation(x, x + 0.5 * rng.normal(size=150), n_resamples=1999)
    assert strong.low < strong.rho < strong.high
    assert strong.low > 0.5
    noise = paired.correlation(x, rng.normal(size=150), n_resamples=1999)
    assert noise.low < 0 < noise.high
    assert paired.verdict(noise.low, noise.high) == "inconclusive"
    # the negative direction: y falling with x
    neg = paired.correlation(x, -x + 0.3 * rng.normal(size=150), n_resamples=999)
    assert paired.verdict(neg.low, neg.high, direction=-1) == "holds"
    assert paired.verdict(neg.low, neg.high, direction=1) == "fails"


def test_correlation_refuses_constant_or_short_input():
    with pytest.raises(ValueError, match="constant"):
        paired.correlation([1, 1, 1, 1], [1, 2, 3, 4])
    with pytest.raises(ValueError, match="at least 3"):
        paired.correlation([1, 2], [2, 1])


def test_verdicts_and_their_combination():
    assert paired.verdict(0.01, 0.2) == "holds"
    assert paired.verdict(-0.2, -0.01) == "fails"
    assert paired.verdict(-0.1, 0.1) == "inconclusive"
    assert paired.verdict(None, None) == "not run"
    assert paired.verdict(-0.2, -0.01, direction=-1) == "holds"
    assert paired.combine(["holds", "holds"]) == "holds"
    assert paired.combine(["holds", "inconclusive"]) == "inconclusive"
    assert paired.combine(["holds", "fails", "inconclusive"]) == "fails"
    assert paired.combine(["holds", "not run"]) == "not run"
    with pytest.raises(ValueError, match="unknown verdict"):
        paired.combine(["maybe"])
    with pytest.raises(ValueError, match="direction"):
        paired.verdict(0, 1, direction=0)


def test_gain_difference_separates_a_shrinking_gain_from_a_constant_one():
    rng = np.random.default_rng(7)
    n = 500
    # setting 1: A catches 60 %, B 20 %; setting 2: both about 55 %, on the same throws
    skill = rng.random(n)
    a1, b1 = skill < 0.6, skill < 0.2
    a2, b2 = skill < 0.56, skill < 0.55
    r = paired.gain_difference(a1, b1, a2, b2, n_resamples=1999)
    assert r.n == n
    assert r.gain_1 == pytest.approx(a1.mean() - b1.mean())
    assert r.gain_2 == pytest.approx(a2.mean() - b2.mean())
    assert r.difference == pytest.approx(r.gain_1 - r.gain_2)
    assert r.low < r.difference < r.high and r.low > 0.3  # a 39-point drop of the gain
    assert paired.verdict(r.low, r.high) == "holds"
    # the same gain in both settings (setting 2 = setting 1 with other throws' noise)
    c = paired.gain_difference(a1, b1, a1, b1)
    assert (c.difference, c.low, c.high) == (0.0, 0.0, 0.0)
    assert paired.verdict(c.low, c.high) == "fails"  # no larger gain in setting 1
    noisy = rng.random(n) < 0.4
    m = paired.gain_difference(noisy, rng.random(n) < 0.4, rng.random(n) < 0.4, noisy)
    assert m.low < 0 < m.high  # no real change of the gain: the interval straddles 0
    with pytest.raises(ValueError, match="same throws in all four"):
        paired.gain_difference(a1, b1, a2[:10], b2)
    with pytest.raises(ValueError, match="at least 2"):
        paired.gain_difference([True], [False], [True], [True])


def test_rate_ratio_interval_covers_the_ratio_and_shrinks_with_more_throws():
    rng = np.random.default_rng(11)
    a, b = rng.random(500) < 0.42, rng.random(600) < 0.5
    r = paired.rate_ratio(a, b, n_resamples=1999)
    assert (r.n_a, r.n_b) == (500, 600)
    assert r.ratio == pytest.approx(a.mean() / b.mean())
    assert r.low < r.ratio < r.high
    # a claim "A reaches at least 80 % of B": ~0.85 with about +-0.1 is inconclusive, while
    # ten times the throws put the whole interval above 0.8
    assert paired.verdict(r.low - 0.8, r.high - 0.8) == "inconclusive"
    big = paired.rate_ratio(rng.random(5000) < 0.46, rng.random(6000) < 0.5, n_resamples=999)
    assert big.high - big.low < (r.high - r.low) / 2
    assert paired.verdict(big.low - 0.8, big.high - 0.8) == "holds"
    low = paired.rate_ratio(rng.random(500) < 0.2, b, n_resamples=999)
    assert paired.verdict(low.low - 0.8, low.high - 0.8) == "fails"
    with pytest.raises(ValueError, match="caught no throw"):
        paired.rate_ratio(a, np.zeros(10, bool))
    with pytest.raises(ValueError, match="at least 2"):
        paired.rate_ratio([True], b)
