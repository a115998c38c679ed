"""Two forecasters' errors on the same recorded windows, paired: the mean difference of
their L2 errors with a 95 % interval that resamples episodes (a window's errors are not
independent of its episode's other windows: one throw, one flight), and a sign test on
the per-episode mean differences.

Reads the ``window_errors.csv.gz`` that ``vreact evaluate-forecaster`` writes beside its
``errors.json``; the report's forecast claim is judged on this.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from vreact.errors import UsageError

RESAMPLES = 10_000  # bootstrap resamples of the episodes
SEED = 0  # the bootstrap's seed: the same records give the same interval


def read_windows(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a ``window_errors.csv.gz``."""
    path = Path(path)
    try:
        with gzip.open(path, "rt") as f:
            header = f.readline().strip().split(",")
            rows = [line.strip().split(",") for line in f if line.strip()]
    except (OSError, EOFError) as e:
        raise UsageError(
            f"{path}: not a readable window_errors.csv.gz ({e}); rerun `vreact "
            "evaluate-forecaster` for it"
        ) from e
    if header[:2] != ["episode", "t"] or any(len(r) != len(header) for r in rows):
        raise UsageError(f"{path}: malformed window errors (columns {header}); rerun it")
    try:
        return {
            c: np.array([r[i] for r in rows], dtype=np.int64 if i < 2 else np.float64)
            for i, c in enumerate(header)
        }
    except ValueError as e:
        raise UsageError(f"{path}: a non-numeric window error ({e}); rerun it") from e


def paired(
    a: str | Path,
    b: str | Path,
    head: str = "position",
    resamples: int = RESAMPLES,
    seed: int = SEED,
) -> dict:
    """``a``'s minus ``b``'s mean L2 ``head`` error over the windows both measured (they
    must be the same windows), with its episode-resampled 95 % interval and the sign test
    over episodes (two-sided)."""
    from scipy.stats import binomtest

    wa, wb = read_windows(a), read_windows(b)
    col = f"l2_{head}"
    for path, w in ((a, wa), (b, wb)):
        if col not in w:
            raise UsageError(f"{path} has no {head} errors (columns {sorted(w)})")
    ka = list(zip(wa["episode"].tolist(), wa["t"].tolist(), strict=True))
    kb = list(zip(wb["episode"].tolist(), wb["t"].tolist(), strict=True))
    if sorted(ka) != sorted(kb):
        raise UsageError(
            f"{a} and {b} hold different windows ({len(set(ka) ^ set(kb))} differ): "
            "measure both forecasters on the same recordings with the same --max-samples"
        )
    order_b = {k: i for i, k in enumerate(kb)}
    diff = wa[col] - wb[col][[order_b[k] for k in ka]]
    episodes, inverse = np.unique(wa["episode"], return_inverse=True)
    sums = np.bincount(inverse, weights=diff)
    counts = np.bincount(inverse).astype(np.float64)
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(episodes), size=(resamples, len(episodes)))
    boot = sums[pick].sum(axis=1) / counts[pick].sum(axis=1)
    lo, hi = np.quantile(boot, [0.025, 0.975])
    per_episode = sums / counts
    better, worse = int((per_episode < 0).sum()), int((per_episode > 0).sum())
    p = binomtest(better, better + worse).pvalue if better + worse else 1.0
    return {
        "head": head,
        "windows": int(len(diff)),
        "episodes": int(len(episodes)),
        "mean_a": float(wa[col].mean()),
        "mean_b": float(wb[col].mean()),
        "difference": float(diff.mean()),
        "ci95": [float(lo), float(hi)],
        "episodes_a_better": better,
        "episodes_b_better": worse,
        "p_sign": float(p),
        "resamples": int(resamples),
    }
