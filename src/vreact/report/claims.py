"""The paper's claims, each judged on the numbers (:func:`vreact.report.records.numbers_from`):
"holds" or "does not hold" on the point estimates, with the numbers it was judged on.
:data:`CLAIMS` lists them, each with the experiment it reads."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from vreact.experiments.catalogue import EXPERIMENTS
from vreact.report.records import DIFFICULTIES, ExperimentResult, object_masses, pick


@dataclass
class Claim:
    title: str
    holds: bool | None  # None: not run / nothing to judge
    detail: str
    paper: str = ""
    basis: str = "point estimates"  # what it was judged on, as the page labels it

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "does not hold", None: "not run"}[self.holds]


def _p(x: float) -> str:
    return f"{x:.1f}"


def _best(per_n: dict) -> float:
    return max(per_n.values())


ORDER = ("ours-full", "ours-uniform", "cpp-kf", "cpp", "me-uniform")


def claim_ordering(main: dict | None) -> Claim:
    """ours-full > ours-uniform > cpp-kf > cpp > me-uniform and ours-full > model-free
    (each method's best over N)."""
    title = (
        "Method ordering: Ours full > Ours uniform AS > CPP+KF > CPP > ME, and full > model-free"
    )
    paper = "29.34 > 26.01 > 23.22 > 22.92 > 6.12; model-free 4.54 (best over N)"
    if not main:
        return Claim(title, None, "main not run", paper)
    best = {m: _best(v) for m, v in main.items() if v}
    pairs = [(a, b) for a, b in zip(ORDER, ORDER[1:], strict=False)] + [("ours-full", "modelfree")]
    checked = [(a, b) for a, b in pairs if a in best and b in best]
    if not checked:
        return Claim(title, None, "not enough methods run", paper)
    bad = [(a, b) for a, b in checked if not best[a] > best[b]]
    missing = sorted({m for p in pairs for m in p} - set(best))
    detail = ", ".join(f"{m} {_p(best[m])}" for m in (*ORDER, "modelfree") if m in best)
    if bad:
        detail += "; violated: " + ", ".join(f"{a} <= {b}" for a, b in bad)
    if missing:
        detail += f"; not run: {', '.join(missing)}"
    return Claim(title, not bad, "best over N: " + detail, paper)


FILTER, FILTER_BASE = "cpp-kf-ballistic", "cpp"  # the filter done right, and what it filters


def claim_filter(main: dict | None) -> Claim:
    """This project's, not the paper's (issue 31, item 5): the ballistic Kalman filter on
    the CPP (cpp-kf-ballistic: gravity in its state model, measurement noise from the CPP's
    error, gated outliers, settings chosen on val) beats the raw CPP (each one's best over
    N); the paper's recipe (cpp-kf) is shown beside. Rule fixed before the regenerated
    numbers were read."""
    title = "A ballistic Kalman filter on the CPP beats the raw CPP (cpp-kf-ballistic > cpp)"
    paper = "not the paper's (its CPP + KF recipe: 23.22 > CPP 22.92)"
    if not main:
        return Claim(title, None, "main not run", paper)
    best = {m: _best(v) for m, v in main.items() if v}
    if FILTER not in best or FILTER_BASE not in best:
        return Claim(title, None, f"needs {FILTER} and {FILTER_BASE} in main", paper)
    detail = f"best over N: {FILTER} {_p(best[FILTER])}, {FILTER_BASE} {_p(best[FILTER_BASE])}"
    if "cpp-kf" in best:
        detail += f" (the paper's recipe, cpp-kf: {_p(best['cpp-kf'])})"
    return Claim(title, best[FILTER] > best[FILTER_BASE], detail, paper)


def claim_sampler_small_n(main: dict | None) -> Claim:
    """The learned sampler's gain over uniform (full - uniform) is largest at the smallest N
    (and positive there)."""
    title = "The learned sampler helps most at small N (gain of full over uniform AS)"
    paper = "gain 14.1 at N=10 vs 3.3 at N=1e5"
    full, uni = (main or {}).get("ours-full") or {}, (main or {}).get("ours-uniform") or {}
    ns = sorted(n for n in full if n in uni and n is not None)
    if len(ns) < 2:
        return Claim(title, None, "needs ours-full and ours-uniform at two N or more", paper)
    gain = {n: full[n] - uni[n] for n in ns}
    holds = gain[ns[0]] > 0 and all(gain[ns[0]] >= g for g in gain.values())
    detail = "gain: " + ", ".join(f"N={n} {gain[n]:+.1f}" for n in ns)
    return Claim(title, holds, detail, paper)


def _monotone(
    title: str, paper: str, data: dict | None, order: list, what: str, fmt=lambda x: f"{x:g}"
) -> Claim:
    """Each method's success is non-increasing along ``order`` and lower at its end."""
    if not data:
        return Claim(title, None, f"{what} not run", paper)
    parts, verdicts, short = [], [], []
    for method, vals in sorted(data.items()):
        xs = [x for x in order if x in vals]
        if len(xs) < 2:
            short.append(method)
            continue
        ys = [vals[x] for x in xs]
        ok = all(a >= b for a, b in zip(ys, ys[1:], strict=False)) and ys[0] > ys[-1]
        verdicts.append(ok)
        seq = " -> ".join(f"{fmt(x)}: {_p(y)}" for x, y in zip(xs, ys, strict=True))
        parts.append(f"{method} {seq}{'' if ok else ' (not monotone)'}")
    if not verdicts:
        return Claim(title, None, f"{what}: fewer than two levels run", paper)
    if short:
        parts.append(f"not judged (fewer than two levels run): {', '.join(short)}")
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def claim_mobility(data: dict | None) -> Claim:
    return _monotone(
        "Success falls with less mobility",
        "full 29.3 -> 25.1 -> 18.4 -> 10.5 -> 3.5 (100% -> 20%)",
        data,
        [1.0, 0.8, 0.6, 0.4, 0.2],
        "mobility",
        fmt=lambda x: f"{x:.0%}",
    )


def claim_noise(data: dict | None) -> Claim:
    return _monotone(
        "Success falls with more movement noise",
        "figure: decreases with more noise",
        data,
        [0.0, 0.01, 0.05, 0.1, 0.15],
        "noise",
    )


def claim_horizon(data: dict | None) -> Claim:
    """Every horizon longer than 3 does worse than H = 3."""
    title = "Horizons longer than H = 3 do worse"
    paper = "figure: performance decreases for H > 3"
    if not data:
        return Claim(title, None, "horizon not run", paper)
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        longer = sorted(h for h in vals if h > 3)
        if 3 not in vals or not longer:
            continue
        ok = all(vals[h] < vals[3] for h in longer)
        verdicts.append(ok)
        parts.append(f"{method} " + ", ".join(f"H={h}: {_p(vals[h])}" for h in sorted(vals)))
    if not verdicts:
        return Claim(title, None, "needs H = 3 and a longer horizon", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def _chain(title, paper, data, keys, labels, what) -> Claim:
    if not data:
        return Claim(title, None, f"{what} not run", paper)
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        if not all(k in vals for k in keys):
            continue
        ys = [vals[k] for k in keys]
        ok = all(a > b for a, b in zip(ys, ys[1:], strict=False))
        verdicts.append(ok)
        parts.append(
            f"{method} " + " / ".join(f"{lab} {_p(y)}" for lab, y in zip(labels, ys, strict=True))
        )
    if not verdicts:
        return Claim(title, None, f"{what}: not every level run", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def claim_camera(data: dict | None) -> Claim:
    return _chain(
        "Camera: GT > estimated > fixed",
        "full 59.3 / 29.3 / 20.2",
        data,
        ("oracle", "agent", "fixed"),
        ("GT", "estimated", "fixed"),
        "camera",
    )


def claim_difficulty(data: dict | None) -> Claim:
    return _chain(
        "Easy > medium > difficult",
        "full 51.9 / 20.7 / 1.6",
        data,
        DIFFICULTIES,
        DIFFICULTIES,
        "difficulty",
    )


def _ranks(xs: list[float]) -> list[float]:
    order = sorted(range(len(xs)), key=lambda i: xs[i])
    ranks = [0.0] * len(xs)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and xs[order[j + 1]] == xs[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2.0
        i = j + 1
    return ranks


def spearman(xs: list[float], ys: list[float]) -> float | None:
    """Spearman's rank correlation (ties averaged); None when a side is constant."""
    rx, ry = _ranks(xs), _ranks(ys)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sx = math.sqrt(sum((r - mx) ** 2 for r in rx))
    sy = math.sqrt(sum((r - my) ** 2 for r in ry))
    if sx == 0 or sy == 0:
        return None
    return sum((a - mx) * (b - my) for a, b in zip(rx, ry, strict=True)) / (sx * sy)


def claim_heavier(data: dict | None, masses: dict[str, float] | None = None) -> Claim:
    """Success rises with object mass: Spearman rank correlation of (mass, success) > 0."""
    title = "Heavier objects are easier (success rises with mass)"
    paper = "stated in the per-category analysis"
    if not data:
        return Claim(title, None, "category not run", paper)
    masses = masses or object_masses()
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        cats = [c for c in vals if c in masses]
        if len(cats) < 3:
            continue
        rho = spearman([masses[c] for c in cats], [vals[c] for c in cats])
        heavy = [vals[c] for c in cats if masses[c] >= 0.8]
        light = [vals[c] for c in cats if masses[c] <= 0.35]
        ok = rho is not None and rho > 0
        verdicts.append(ok)
        txt = f"{method} Spearman rho {rho:+.2f}" if rho is not None else f"{method} rho n/a"
        if heavy and light:
            txt += (
                f" (mean over >= 0.8 kg {_p(sum(heavy) / len(heavy))}, "
                f"<= 0.35 kg {_p(sum(light) / len(light))})"
            )
        parts.append(txt)
    if not verdicts:
        return Claim(title, None, "fewer than three categories with results", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


UNSEEN_MIN_RATIO = 0.8  # "close": unseen success at least 80% of seen success


def claim_unseen(data: dict | None) -> Claim:
    """Unseen categories reach at least UNSEEN_MIN_RATIO of the seen categories' success."""
    title = "Unseen categories are close to seen ones (unseen >= 80% of seen)"
    paper = "unseen 29.12 vs 29.34 on all categories (full)"
    if not data:
        return Claim(title, None, "unseen not run", paper)
    parts, verdicts = [], []
    for method, vals in sorted(data.items()):
        if "seen" not in vals or "unseen" not in vals:
            continue
        seen, unseen = vals["seen"], vals["unseen"]
        if seen <= 0:
            parts.append(f"{method} seen 0.0: nothing to compare")
            continue
        ok = unseen >= UNSEEN_MIN_RATIO * seen
        verdicts.append(ok)
        parts.append(f"{method} seen {_p(seen)} / unseen {_p(unseen)} ({unseen / seen:.0%})")
    if not verdicts:
        return Claim(title, None, "; ".join(parts) or "needs seen and unseen cells", paper)
    return Claim(title, all(verdicts), "; ".join(parts), paper)


def claim_forecast(data: dict | None) -> Claim:
    """Our forecaster's position error is below the CPP's."""
    title = "The forecaster estimates the object position better than CPP (L2)"
    paper = "0.644 vs 0.686 m"
    ours, cpp = (data or {}).get("ours") or {}, (data or {}).get("cpp") or {}
    if "position" not in ours or "position" not in cpp:
        return Claim(title, None, "forecast-error not run", paper)
    pair = (data or {}).get("paired")
    if pair:  # judged on the paired difference: the interval must lie below 0
        lo, hi = pair["ci95"]
        holds = hi < 0
        detail = (
            f"ours {ours['position']:.3f} m vs CPP {cpp['position']:.3f} m; paired over "
            f"{pair['windows']} windows of {pair['episodes']} episodes: "
            f"{pair['difference']:+.3f} m [{lo:+.3f}, {hi:+.3f}] (episodes resampled), "
            f"ours better in {pair['episodes_a_better']} of "
            f"{pair['episodes_a_better'] + pair['episodes_b_better']} episodes "
            f"(sign test p = {pair['p_sign']:.2g})"
        )
        return Claim(title, holds, detail, paper, basis="paired windows")
    holds = ours["position"] < cpp["position"]
    detail = f"ours {ours['position']:.3f} m vs CPP {cpp['position']:.3f} m"
    return Claim(title, holds, detail, paper)


@dataclass(frozen=True)
class ClaimSpec:
    """A claim: its short name, the experiment whose numbers it reads, its judge, and what
    to add to its verdict when that experiment ran on the shipped (not retrained) models."""

    name: str
    experiment: str
    judge: Callable[[dict | None], Claim]
    shipped_caveat: str = ""


CLAIMS = (
    ClaimSpec("ordering", "main", claim_ordering),
    ClaimSpec("sampler", "main", claim_sampler_small_n),
    ClaimSpec("filter", "main", claim_filter),
    ClaimSpec("mobility", "mobility", claim_mobility),
    ClaimSpec("noise", "noise", claim_noise),
    ClaimSpec("horizon", "horizon", claim_horizon),
    ClaimSpec("camera", "camera", claim_camera),
    ClaimSpec("heavier", "category", claim_heavier),
    ClaimSpec("difficulty", "difficulty", claim_difficulty),
    ClaimSpec(
        "unseen",
        "unseen",
        claim_unseen,
        shipped_caveat="shipped models, trained on all 20 categories: the 'unseen' ones were "
        "seen in training, so this does not test generalization; run `unseen --retrain`",
    ),
    ClaimSpec("forecast", "forecast-error", claim_forecast),
)
CLAIM_NAMES = tuple(c.name for c in CLAIMS)


def claims(num: dict) -> list[Claim]:
    """Every claim, in CLAIM_NAMES order."""
    return [spec.judge(num.get(spec.experiment)) for spec in CLAIMS]


def judged(results: dict[str, ExperimentResult], num: dict) -> list[Claim]:
    """Every claim, saying which models (shipped or retrained) the ones of a retrainable
    experiment were judged on."""
    cl = claims(num)
    for spec, claim in zip(CLAIMS, cl, strict=True):
        if not EXPERIMENTS[spec.experiment].retrain or claim.holds is None:
            continue
        name = spec.experiment
        e = pick(results, name)
        if e is not None and (e.retrain or not spec.shipped_caveat):
            claim.detail += f" [{'retrained' if e.retrain else 'shipped'} models]"
        r = results.get(f"{name} (retrained)")
        if r is not None and r is not e:
            claim.detail += (
                f" (the retrained run is unfinished, {r.n_done} of {len(r.cells)} cells: "
                "judged on the shipped models)"
            )
        if e is not None and not e.retrain and spec.shipped_caveat:
            claim.detail += f" [{spec.shipped_caveat}]"
    return cl
