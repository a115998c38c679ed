"""Paired statistics for comparing methods that saw the same throws.

Every method of an experiment is evaluated on the same throws (episode k of a cell is throw
k of the split), so two methods give *paired* binary outcomes. The right comparison is the
difference of their success rates with a paired interval, and McNemar's exact test on the
discordant throws (those one method caught and the other did not), not two independent
intervals. Correlations (e.g. success against object mass) get a bootstrap interval, and
a difference of two such differences (A's gain over B at one setting against its gain at
another, all four cells on the same throws) a paired bootstrap interval too. Cells on
different throws (unseen categories against seen ones) compare by the ratio of their
success rates, with a two-sample (unpaired) bootstrap interval.

All of it is scipy.stats: ``binomtest`` (McNemar's exact test is a binomial test on the
discordant pairs), ``bootstrap`` (paired resampling of throws, BCa interval) and
``spearmanr``. Resampling draws from an explicit seed, so a report is reproducible to the
bit on one numpy/scipy version.

Verdicts (:func:`verdict`): a claim that the effect is positive *holds* when the whole 95 %
interval is above 0, *fails* when none of it is (the interval lies at or below 0), and is
*inconclusive* otherwise.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

CONFIDENCE = 0.95  # two-sided level of every interval
N_RESAMPLES = 9999  # bootstrap resamples (odd: the percentile ends fall on samples)
SEED = 0  # default seed of the bootstrap's generator
VERDICTS = ("holds", "fails", "inconclusive", "not run")


@dataclass(frozen=True)
class PairedDifference:
    """Success of method A minus method B over the same throws."""

    n: int  # throws both methods ran
    rate_a: float  # A's success rate on them
    rate_b: float  # B's success rate on them
    difference: float  # rate_a - rate_b
    low: float  # 95 % paired bootstrap interval of the difference
    high: float
    a_only: int  # throws A caught and B missed
    b_only: int  # throws B caught and A missed
    p_value: float  # McNemar's exact two-sided test (binomial on the discordant throws)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Correlation:
    """Spearman's rank correlation with a paired bootstrap interval."""

    n: int
    rho: float
    low: float
    high: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class GainDifference:
    """(A1 - B1) - (A2 - B2) over the same throws: how much larger A's gain over B is in
    setting 1 than in setting 2 (e.g. the learned sampler over uniform at N = 10 and at
    N = 100000)."""

    n: int  # throws all four cells ran
    gain_1: float  # rate(A1) - rate(B1)
    gain_2: float  # rate(A2) - rate(B2)
    difference: float  # gain_1 - gain_2
    low: float  # 95 % paired bootstrap interval of the difference
    high: float

    def to_dict(self) -> dict:
        return asdict(self)


def _outcomes(values: Sequence, name: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-d sequence of outcomes, got shape {arr.shape}")
    if arr.dtype != bool:
        if not np.isin(arr, (0, 1)).all():
            raise ValueError(f"{name} must hold booleans (caught or not), got {arr[:5]!r}...")
        arr = arr.astype(bool)
    return arr


@dataclass(frozen=True)
class RateRatio:
    """Success rate of A over that of B, each cell on its own throws (not paired)."""

    n_a: int
    n_b: int
    rate_a: float
    rate_b: float
    ratio: float  # rate_a / rate_b
    low: float  # 95 % two-sample bootstrap interval of the ratio
    high: float

    def to_dict(self) -> dict:
        return asdict(self)


def _bootstrap(
    data: tuple[np.ndarray, ...], statistic, seed: int, n_resamples: int, paired: bool = True
):
    """The bootstrap's 95 % interval (``paired``: the samples are resampled together, else
    each on its own): BCa, or the percentile interval where BCa's jackknife is degenerate
    (a statistic that barely varies: scipy warns, returns nan)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for method in ("BCa", "percentile"):
            res = stats.bootstrap(
                data,
                statistic,
                paired=paired,
                vectorized=True,
                confidence_level=CONFIDENCE,
                n_resamples=n_resamples,
                method=method,
                rng=np.random.default_rng(seed),
            )
            lo, hi = res.confidence_interval
            if math.isfinite(lo) and math.isfinite(hi):
                break
    return float(lo), float(hi)


def _mean_interval(d: np.ndarray, seed: int, n_resamples: int) -> tuple[float, float]:
    """The bootstrap interval of the mean of the per-throw values ``d`` (a constant ``d``:
    every resample gives the same mean, so the interval is that point)."""
    if np.ptp(d) == 0:
        return float(d[0]), float(d[0])
    return _bootstrap((d,), lambda x, axis=-1: np.mean(x, axis=axis), seed, n_resamples)


def paired_difference(
    a: Sequence[bool],
    b: Sequence[bool],
    *,
    seed: int = SEED,
    n_resamples: int = N_RESAMPLES,
) -> PairedDifference:
    """A's success rate minus B's over the same throws (``a[i]``, ``b[i]``: throw i)."""
    xa, xb = _outcomes(a, "a"), _outcomes(b, "b")
    if len(xa) != len(xb):
        raise ValueError(
            f"paired outcomes need the same throws: {len(xa)} outcomes for A, {len(xb)} for B"
        )
    n = len(xa)
    if n < 2:
        raise ValueError(f"a paired comparison needs at least 2 throws, got {n}")
    a_only = int(np.sum(xa & ~xb))
    b_only = int(np.sum(~xa & xb))
    diff = (a_only - b_only) / n
    lo, hi = _mean_interval(xa.astype(float) - xb.astype(float), seed, n_resamples)
    # identical outcomes on every throw (no discordant pair): nothing to test
    p = float(stats.binomtest(a_only, a_only + b_only, 0.5).pvalue) if a_only + b_only else 1.0
    return PairedDifference(
        n=n,
        rate_a=float(xa.mean()),
        rate_b=float(xb.mean()),
        difference=float(diff),
        low=lo,
        high=hi,
        a_only=a_only,
        b_only=b_only,
        p_value=p,
    )


def clustered_difference(
    a: Sequence[Sequence[bool]],
    b: Sequence[Sequence[bool]],
    *,
    seed: int = SEED,
    n_resamples: int = N_RESAMPLES,
) -> PairedDifference:
    """A's success rate minus B's over the same throws, each throw a cluster of repeats:
    ``a[i]`` holds A's outcomes of every repeat of throw i (any count, at least one).

    The interval resamples throws, all repeats of a throw together (the bootstrap of the
    mean per-throw difference of the throws' success rates); the test is the sign test on
    the per-throw differences (a binomial test on the throws where A's rate is above B's,
    among those where they differ), which is McNemar's exact test when each throw has one
    repeat. ``a_only`` / ``b_only`` count those throws; ``rate_a`` / ``rate_b`` are the means
    of the throws' success rates (each throw weighs the same, as in the difference, which is
    ``rate_a - rate_b``; with the same repeats everywhere they are the rates over episodes)."""
    if len(a) != len(b):
        raise ValueError(f"paired outcomes need the same throws: {len(a)} for A, {len(b)} for B")
    if len(a) < 2:
        raise ValueError(f"a paired comparison needs at least 2 throws, got {len(a)}")
    ra = [_outcomes(x, f"a[{i}]") for i, x in enumerate(a)]
    rb = [_outcomes(x, f"b[{i}]") for i, x in enumerate(b)]
    if any(len(x) == 0 for x in ra + rb):
        raise ValueError("every throw needs at least one outcome on each side")
    ma = np.array([x.mean() for x in ra])
    mb = np.array([x.mean() for x in rb])
    d = ma - mb
    a_only, b_only = int(np.sum(d > 0)), int(np.sum(d < 0))
    lo, hi = _mean_interval(d, seed, n_resamples)
    p = float(stats.binomtest(a_only, a_only + b_only, 0.5).pvalue) if a_only + b_only else 1.0
    rate_a, rate_b = float(ma.mean()), float(mb.mean())
    return PairedDifference(
        n=len(a),
        rate_a=rate_a,
        rate_b=rate_b,
        difference=float(d.mean()),
        low=lo,
        high=hi,
        a_only=a_only,
        b_only=b_only,
        p_value=p,
    )


def _cluster_means(groups: Sequence[Sequence[bool]], name: str) -> np.ndarray:
    """The success rate of each cluster (a throw's repeats)."""
    xs = [_outcomes(x, f"{name}[{i}]") for i, x in enumerate(groups)]
    if any(len(x) == 0 for x in xs):
        raise ValueError(f"every throw of {name} needs at least one outcome")
    return np.array([x.mean() for x in xs])


def clustered_gain_difference(
    a1: Sequence[Sequence[bool]],
    b1: Sequence[Sequence[bool]],
    a2: Sequence[Sequence[bool]],
    b2: Sequence[Sequence[bool]],
    *,
    seed: int = SEED,
    n_resamples: int = N_RESAMPLES,
) -> GainDifference:
    """(A1 - B1) - (A2 - B2), index i of each holding the outcomes of every repeat of throw
    i, with a bootstrap interval that resamples throws (the four cells' repeats of a throw
    together): the mean over throws of the per-throw difference of gains."""
    ms = [_cluster_means(v, k) for v, k in ((a1, "a1"), (b1, "b1"), (a2, "a2"), (b2, "b2"))]
    n = len(ms[0])
    if any(len(m) != n for m in ms) or n < 2:
        raise ValueError(
            "a difference of gains needs the same throws (at least 2) in all four cells, got "
            + ", ".join(str(len(m)) for m in ms)
        )
    g1, g2 = ms[0] - ms[1], ms[2] - ms[3]
    lo, hi = _mean_interval(g1 - g2, seed, n_resamples)
    return GainDifference(
        n=n,
        gain_1=float(g1.mean()),
        gain_2=float(g2.mean()),
        difference=float((g1 - g2).mean()),
        low=lo,
        high=hi,
    )


@dataclass(frozen=True)
class TwoSampleDifference:
    """Mean success of group A minus that of group B, on different throws (e.g. easy throws
    against medium ones), each throw's rate one sample."""

    n_a: int
    n_b: int
    rate_a: float
    rate_b: float
    difference: float
    low: float  # 95 % two-sample bootstrap interval (throws of each group resampled)
    high: float

    def to_dict(self) -> dict:
        return asdict(self)


def _unit_rates(values: Sequence[float], name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or not ((arr >= 0) & (arr <= 1)).all():
        raise ValueError(f"{name} must be 1-d success rates in [0, 1]")
    return arr


def two_sample_difference(
    a: Sequence[float], b: Sequence[float], *, seed: int = SEED, n_resamples: int = N_RESAMPLES
) -> TwoSampleDifference:
    """mean(a) - mean(b) of per-throw success rates of two groups of different throws,
    with a two-sample (unpaired) bootstrap interval."""
    xa, xb = _unit_rates(a, "a"), _unit_rates(b, "b")
    if len(xa) < 2 or len(xb) < 2:
        raise ValueError(f"each group needs at least 2 throws, got {len(xa)} and {len(xb)}")
    diff = float(xa.mean() - xb.mean())
    if np.ptp(xa) == 0 and np.ptp(xb) == 0:
        lo = hi = diff
    else:
        lo, hi = _bootstrap(
            (xa, xb),
            lambda x, y, axis=-1: np.mean(x, axis=axis) - np.mean(y, axis=axis),
            seed,
            n_resamples,
            paired=False,
        )
    return TwoSampleDifference(len(xa), len(xb), float(xa.mean()), float(xb.mean()), diff, lo, hi)


def gain_difference(
    a1: Sequence[bool],
    b1: Sequence[bool],
    a2: Sequence[bool],
    b2: Sequence[bool],
    *,
    seed: int = SEED,
    n_resamples: int = N_RESAMPLES,
) -> GainDifference:
    """(A1 - B1) - (A2 - B2), index i of each being throw i, with a paired bootstrap interval
    (the four outcomes of a throw are resampled together)."""
    xs = [_outcomes(v, k) for v, k in ((a1, "a1"), (b1, "b1"), (a2, "a2"), (b2, "b2"))]
    n = len(xs[0])
    if any(len(x) != n for x in xs):
        raise ValueError(
            "a difference of gains needs the same throws in all four cells, got "
            + ", ".join(str(len(x)) for x in xs)
            + " outcomes"
        )
    if n < 2:
        raise ValueError(f"a difference of gains needs at least 2 throws, got {n}")
    f = [x.astype(float) for x in xs]
    d = (f[0] - f[1]) - (f[2] - f[3])  # per throw; its mean is the difference of gains
    g1, g2 = float(np.mean(f[0] - f[1])), float(np.mean(f[2] - f[3]))
    lo, hi = _mean_interval(d, seed, n_resamples)
    return GainDifference(n=n, gain_1=g1, gain_2=g2, difference=g1 - g2, low=lo, high=hi)


def rate_ratio(
    a: Sequence[bool],
    b: Sequence[bool],
    *,
    seed: int = SEED,
    n_resamples: int = N_RESAMPLES,
) -> RateRatio:
    """A's success rate over B's, A and B on different throws, with a two-sample bootstrap
    interval (each cell's throws resampled on their own). ``a``, ``b``: outcomes, or each
    throw's success rate over its repeats (the throw a cluster: resampled whole)."""
    xa, xb = _unit_rates(a, "a"), _unit_rates(b, "b")
    if len(xa) < 2 or len(xb) < 2:
        raise ValueError(f"a ratio of rates needs at least 2 throws each, got {len(xa)}, {len(xb)}")
    if not xb.any():
        raise ValueError("B caught no throw: the ratio of rates is undefined")
    ratio = float(xa.mean() / xb.mean())

    def stat(ra, rb, axis=-1):
        mb = rb.mean(axis=axis)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(mb > 0, ra.mean(axis=axis) / mb, np.inf)

    if np.ptp(xa) == 0 and np.ptp(xb) == 0:
        lo = hi = ratio  # every resample gives the same rates
    else:
        lo, hi = _bootstrap((xa, xb), stat, seed, n_resamples, paired=False)
    return RateRatio(len(xa), len(xb), float(xa.mean()), float(xb.mean()), ratio, lo, hi)


def correlation(
    x: Sequence[float],
    y: Sequence[float],
    *,
    seed: int = SEED,
    n_resamples: int = N_RESAMPLES,
) -> Correlation:
    """Spearman's rho of ``y`` against ``x`` with a paired (x, y) bootstrap interval."""
    xs, ys = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if xs.shape != ys.shape or xs.ndim != 1:
        raise ValueError(f"x and y must be 1-d of equal length, got {xs.shape} and {ys.shape}")
    if len(xs) < 3:
        raise ValueError(f"a correlation needs at least 3 points, got {len(xs)}")
    if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
        raise ValueError("x and y must be finite")
    if np.ptp(xs) == 0 or np.ptp(ys) == 0:
        raise ValueError("a correlation needs x and y that vary (one of them is constant)")
    rho = float(stats.spearmanr(xs, ys).statistic)

    def stat(xb, yb, axis=-1):
        # Spearman's rho of each resample (rows): Pearson's r of the ranks. A resample in
        # which one side is constant has no rank correlation: it counts as 0.
        rx, ry = stats.rankdata(xb, axis=axis), stats.rankdata(yb, axis=axis)
        rx = rx - rx.mean(axis=axis, keepdims=True)
        ry = ry - ry.mean(axis=axis, keepdims=True)
        den = np.sqrt((rx * rx).sum(axis=axis) * (ry * ry).sum(axis=axis))
        with np.errstate(invalid="ignore", divide="ignore"):
            r = (rx * ry).sum(axis=axis) / den
        return np.where(den > 0, r, 0.0)

    lo, hi = _bootstrap((xs, ys), stat, seed, n_resamples)
    return Correlation(n=len(xs), rho=rho, low=lo, high=hi)


def verdict(low: float | None, high: float | None, direction: int = 1) -> str:
    """``holds`` / ``fails`` / ``inconclusive`` for a claim that the effect has the sign of
    ``direction`` (+1: positive, -1: negative), from its 95 % interval; ``not run`` when
    there is no interval."""
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if low is None or high is None:
        return "not run"
    lo, hi = (low, high) if direction == 1 else (-high, -low)
    if lo > 0:
        return "holds"
    if hi <= 0:
        return "fails"
    return "inconclusive"


def combine(verdicts: Sequence[str]) -> str:
    """One verdict for a claim made of several comparisons (e.g. one per N): it holds only
    if every part holds, fails if any part fails, is ``not run`` if any part is, and is
    otherwise inconclusive."""
    for v in verdicts:
        if v not in VERDICTS:
            raise ValueError(f"unknown verdict {v!r}; allowed: {', '.join(VERDICTS)}")
    if not verdicts or "not run" in verdicts:
        return "not run"
    if "fails" in verdicts:
        return "fails"
    if all(v == "holds" for v in verdicts):
        return "holds"
    return "inconclusive"
