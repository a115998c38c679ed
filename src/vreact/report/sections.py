"""The report's sections. An experiment's section is laid out by the function its
catalogue entry's ``layout`` names in :data:`SECTIONS` (a table, the paper's note, a plot,
a caveat), from the entry's own values, labels and plot; plus the sections that are not
one experiment: frame strips of a caught and a missed throw, and the videos."""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from vreact.experiments.catalogue import EXPERIMENTS, LAYOUTS, Experiment
from vreact.report.paper import PAPER, PAPER_FIGURES
from vreact.report.plots import plot_categories, plot_lines
from vreact.report.records import ExperimentResult
from vreact.report.tables import (
    table_axis,
    table_category,
    table_difficulty,
    table_forecast,
    table_main,
)


def _rel(path: Path, start: Path) -> str:
    return os.path.relpath(path, start).replace(os.sep, "/")


@dataclass
class Page:
    """What a section writes: Markdown blocks, and the figures it drew (into ``figures``,
    linked relative to ``md_dir``, the Markdown file's folder)."""

    figures: Path
    md_dir: Path
    lines: list[str] = field(default_factory=list)
    figs: list[Path] = field(default_factory=list)

    def fig(self, p: Path | None, alt: str) -> None:
        if p is not None:
            self.figs.append(p)
            self.lines.append(f"\n![{alt}]({_rel(p, self.md_dir)})\n")


def _plot(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    """Success vs the experiment's setting, where its catalogue entry has a plot."""
    if exp.plot is None:
        return
    # the first experiment that varies a setting names its plot after it, later ones after
    # themselves (horizon: success_vs_horizon.png; beyond-horizon: success_vs_beyond-horizon)
    owner = next(x.name for x in EXPERIMENTS.values() if x.column == exp.column)
    tag = (exp.column if owner == exp.name else exp.name) + ("-retrained" if e.retrain else "")
    path = page.figures / f"success_vs_{tag}.png"
    p = plot_lines(
        e, exp.column, list(exp.values), path, exp.plot.xlabel, PAPER.get(exp.name), exp.plot.logx
    )
    page.fig(p, exp.plot.alt)


def by_n_section(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    """Every method at every N, with its best, and the plot."""
    page.lines.append(table_main(e))
    _plot(e, exp, page)


def axis_section(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    """A method per row, a value of the varied setting per column; the paper's numbers
    (or what its figure says); the plot; the caveat of shipped models."""
    paper = PAPER.get(exp.name)
    page.lines.append(table_axis(e, exp.column, list(exp.values), list(exp.labels), paper))
    if exp.name in PAPER_FIGURES:
        page.lines.append(f"\nPaper: a figure ({PAPER_FIGURES[exp.name]}), no numbers.\n")
    _plot(e, exp, page)
    if exp.shipped_caveat and not e.retrain:
        page.lines.append(f"\n{exp.shipped_caveat}\n")


def per_category_section(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    page.lines.append(table_category(e))
    page.fig(plot_categories(e, page.figures / "per_category.png"), "per-category success")


def per_difficulty_section(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    from vreact.report.bounds import difficulty_per_throw
    from vreact.report.paired_claims import Evidence

    per_throw = difficulty_per_throw(e, Evidence({}))
    if per_throw:  # the page's difficulty first; the paper's per-episode count beside it
        page.lines.append(per_throw)
        page.lines.append(
            "\nBy the paper's per-episode difficulty (collisions in each agent's own episode, "
            "which a catch ends early, so the same throw is easier for an agent that catches "
            "it):\n"
        )
    page.lines.append(table_difficulty(e))


def forecast_section(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    """The errors table, and the forecast-vs-truth plot `evaluate-forecaster` drew, per
    model."""
    page.lines.append(table_forecast(e))
    for c in e.cells:
        src = e.directory / c.name / "forecast.png"
        if c.status == "done" and src.is_file():
            page.figures.mkdir(parents=True, exist_ok=True)
            dst = page.figures / f"forecast_vs_truth_{c.axes.get('method', c.name)}.png"
            shutil.copyfile(src, dst)
            page.fig(dst, f"forecast vs truth, {c.label}")


def beyond_section(e: ExperimentResult, exp: Experiment, page: Page) -> None:
    """The long agents beside the paper's at their defaults (vreact.report.beyond)."""
    from vreact.report.beyond import beyond_section_text

    page.lines += beyond_section_text(e)


SECTIONS: dict[str, Callable[[ExperimentResult, Experiment, Page], None]] = {
    "by_n": by_n_section,
    "axis": axis_section,
    "per_category": per_category_section,
    "per_difficulty": per_difficulty_section,
    "forecast": forecast_section,
    "beyond": beyond_section,
}
assert set(SECTIONS) == set(LAYOUTS), "a section per catalogue layout"


def section(e: ExperimentResult, figures: Path, md_dir: Path) -> tuple[str, list[Path]]:
    """Markdown of one experiment and the figures it wrote."""
    exp = EXPERIMENTS.get(e.name)
    title = exp.title if exp else e.name
    suffix = " (models retrained per condition)" if e.retrain else ""
    page = Page(figures, md_dir)
    page.lines += [
        f"### {e.name}: {title}{suffix}\n",
        f"From `{e.shown or e.directory}`; paper: {exp.paper if exp else '-'}.\n",
    ]
    if exp is not None:
        SECTIONS[exp.layout](e, exp, page)
    return "\n".join(page.lines), page.figs


STRIP_AGENT = "ours-full"


def strip_cell(results: dict[str, ExperimentResult]) -> Path | None:
    """The evaluation cell whose episodes the strips replay: the full model at the default
    setting (N = 1000 preferred, agent camera, mobility 1, no noise), from ``main`` first."""
    best = None
    for e in sorted(results.values(), key=lambda e: (e.name != "main", e.retrain, e.key)):
        for c in e.cells:
            a = c.axes
            if (
                a.get("method") == STRIP_AGENT
                and c.status == "done"
                and a.get("camera", "agent") == "agent"
                and a.get("mobility", 1.0) == 1.0
                and not a.get("noise")
                and a.get("categories") is None
                and a.get("horizon", 3) == 3
            ):
                score = (a.get("n") != 1000, e.name != "main")
                if best is None or score < best[0]:
                    best = (score, e.directory / c.name)
    return None if best is None else best[1]


def strips_section(results: dict[str, ExperimentResult], figures: Path, md_dir: Path) -> str:
    """Replay a caught and a missed throw of the full model and embed their frame strips."""
    from vreact.report.strips import replay_strip

    cell = strip_cell(results)
    if cell is None:
        return ""
    lines = [
        "## A caught and a missed throw\n",
        f"Replayed from `{cell}` (the same throw, env seed and agent seed as recorded); "
        "five frames evenly spaced over the episode, each the third-person view (object "
        "path yellow, drone path blue, the agent's forecast red) beside the 64 px ego frame "
        "the agent saw.\n",
    ]
    for caught, tag in ((True, "catch"), (False, "miss")):
        got = replay_strip(cell, caught, figures / f"strip_{tag}.png")
        if got is None:
            lines.append(f"- no {tag} in that cell\n")
            continue
        lines.append(
            f"\n{tag.capitalize()}: episode {got['episode']}, {got['category']}, "
            f"{got['difficulty']}, {got['steps']} steps, ends: {got['termination_reason']}\n"
        )
        lines.append(f"\n![{tag}]({_rel(Path(got['path']), md_dir)})\n")
    return "\n".join(lines)


def videos_section(roots: list[Path], md_dir: Path) -> str:
    vids = []
    for d in [d for r in roots for d in (r / "videos", *sorted(r.glob("*/videos")))]:
        if d.is_dir():
            vids += sorted(p for p in d.iterdir() if p.suffix.lower() in (".mp4", ".gif"))
    if not vids:
        return ""
    lines = ["## Videos\n"]
    for v in vids:
        rel = _rel(v, md_dir)
        lines.append(
            f"- ![{v.stem}]({rel})" if v.suffix.lower() == ".gif" else f"- [{v.name}]({rel})"
        )
    return "\n".join(lines) + "\n"
