"""The report's PNG plots: success against an experiment's varied setting (the paper's
numbers dashed), and success per category."""

from __future__ import annotations

from pathlib import Path

from vreact.experiments.catalogue import METHOD_LABELS
from vreact.report.records import CellResult, ExperimentResult, object_masses
from vreact.report.tables import methods_of, one


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_lines(
    e: ExperimentResult,
    axis: str,
    values: list,
    path: Path,
    xlabel: str,
    paper: dict | None = None,
    logx: bool = False,
    xvalues: list | None = None,
) -> Path | None:
    """Success vs ``axis`` per method (solid), the paper's where it has numbers (dashed)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.5, 4))
    xs_all = xvalues or values
    drew = False
    for i, m in enumerate(methods_of(e)):
        color = f"C{i}"
        pts = [
            (x, c.rate)
            for v, x in zip(values, xs_all, strict=True)
            if (c := one(e.by(method=m, **{axis: v}))) is not None and c.rate is not None
        ]
        if m == "modelfree":
            c = one(e.by(method=m))
            if c is not None and c.rate is not None:
                ax.axhline(c.rate, color=color, label=METHOD_LABELS.get(m, m))
                drew = True
            continue
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-", color=color, label=METHOD_LABELS.get(m, m))
            drew = True
        pm = (paper or {}).get(m)
        if pm:
            ppts = [
                (x, pm[v][0] if isinstance(pm[v], tuple) else pm[v])
                for v, x in zip(values, xs_all, strict=True)
                if v in pm
            ]
            if ppts:
                ax.plot(
                    *zip(*ppts, strict=True),
                    "--",
                    color=color,
                    alpha=0.6,
                    label=f"{METHOD_LABELS.get(m, m)} (paper)",
                )
    if not drew:
        plt.close(fig)
        return None
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success %")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_categories(e: ExperimentResult, path: Path) -> Path | None:
    plt = _plt()
    masses = object_masses()
    cats = sorted(masses, key=lambda c: (-masses[c], c))
    methods = methods_of(e)
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / max(1, len(methods))
    drew = False
    for i, m in enumerate(methods):
        s = (one(e.by(method=m)) or CellResult("", "", {}, "")).summary or {}
        pc = s.get("per_category") or {}
        ys = [100 * pc[c]["success_rate"] if pc.get(c, {}).get("count") else 0.0 for c in cats]
        if pc:
            ax.bar(
                [j + i * width for j in range(len(cats))], ys, width, label=METHOD_LABELS.get(m, m)
            )
            drew = True
    if not drew:
        plt.close(fig)
        return None
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(cats))])
    ax.set_xticklabels([f"{c} ({masses[c]:g})" for c in cats], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("success %")
    ax.set_title("per category, heaviest first (mass kg)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
