"""``vreact report DIR --out docs/results.md``: every experiment found under DIR, as
Markdown tables beside the paper's numbers, PNG plots, and a "Claims" section that checks
each of the paper's claims on the numbers.

DIR is an experiment directory (``vreact experiment NAME --out DIR``: it holds
``experiment.json``) or a folder of them (searched two levels down). Experiments not found
are listed as "not run"; cells not finished are starred, cells not run say so.

**Committed records.** ``vreact report pack RUN ... --into results`` packs runs into the
compact records committed under ``results/`` (:mod:`~vreact.report.pack`);
``vreact report results --out docs/results.md`` renders the page from that folder alone
(its ``preamble.md`` and the step times of the runs ``vreact reproduce`` made,
:mod:`~vreact.report.steps`, too; the page names paths relative to it, so the bytes do not depend
on where the checkout is), and ``vreact report results --check`` replays a fixed sample
of its episodes at the current code (:mod:`~vreact.report.check`).

A claim is judged with paired statistics where per-episode records exist
(:mod:`~vreact.report.paired_claims`: holds / fails / inconclusive, with the intervals),
else on the point estimates (success rates in %): "holds" or "does not hold", with the
numbers it was judged on; "not run" where its methods lack a level.

The parts: :mod:`~vreact.report.records` (what is read), :mod:`~vreact.report.paper` (the
paper's numbers), :mod:`~vreact.report.claims`, :mod:`~vreact.report.tables`,
:mod:`~vreact.report.plots`, :mod:`~vreact.report.sections` (a section per catalogue
layout); this module puts the page together (:func:`render`) and is the command.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from vreact.configs import arg, check_keys, field_names, settings
from vreact.errors import UsageError
from vreact.experiments.catalogue import EXPERIMENTS
from vreact.experiments.records import EXPERIMENT_FILE
from vreact.log import note
from vreact.report import look_log, steps
from vreact.report.bounds import bounds_section
from vreact.report.claims import (
    CLAIM_NAMES,
    CLAIMS,
    Claim,
    claim_camera,
    claim_difficulty,
    claim_filter,
    claim_forecast,
    claim_heavier,
    claim_horizon,
    claim_mobility,
    claim_noise,
    claim_ordering,
    claim_sampler_small_n,
    claim_unseen,
    claims,
    judged,
    spearman,
)
from vreact.report.pack import PREAMBLE_FILE, pack, read_index
from vreact.report.paired_claims import KINDS, paired_verdicts
from vreact.report.paper import PAPER
from vreact.report.records import (
    CellResult,
    ExperimentResult,
    find_experiment_dirs,
    load_all,
    numbers_from,
    object_masses,
    pick,
    roots_of,
)
from vreact.report.sections import section, strips_section, videos_section

__all__ = [
    "CLAIMS",
    "CLAIM_NAMES",
    "PAPER",
    "CellResult",
    "Claim",
    "ExperimentResult",
    "claim_camera",
    "claim_difficulty",
    "claim_forecast",
    "claim_filter",
    "claim_heavier",
    "claim_horizon",
    "claim_mobility",
    "claim_noise",
    "claim_ordering",
    "claim_sampler_small_n",
    "claim_unseen",
    "claims",
    "find_experiment_dirs",
    "load_all",
    "main",
    "numbers_from",
    "object_masses",
    "pick",
    "render",
    "section",
    "spearman",
]


def render(
    root,
    out: str | Path,
    figures: str | Path | None = None,
    strips: bool = False,
    preamble: str | Path | None = None,
) -> dict:
    """Write the report of every experiment under ``root`` (a directory or a list of them:
    experiments of several runs, each with its own code version) to ``out`` (Markdown) and its
    plots to ``figures`` (default: a ``figures`` folder next to ``out``). ``strips``: also
    replay a caught and a missed throw of the full model into frame strips (needs its
    models); ``preamble``: a Markdown file put after the title (how the models were made)."""
    from vreact import checks

    roots = roots_of(root)
    for r in roots:
        if not r.is_dir():
            raise FileNotFoundError(f"{r}: no such directory (run `vreact experiment` first)")
    out = checks.out_file(out, suffix=".md")  # the page, never on top of a record
    if preamble and not Path(preamble).is_file():
        raise FileNotFoundError(f"--preamble {preamble}: no such file")
    index = read_index(roots[0]) if len(roots) == 1 else None
    packed = roots[0] if index is not None else None
    if packed is not None:
        from vreact.report.integrity import verify

        verify(packed)  # refuse a tampered or inconsistent record before rendering it
    if packed is not None and preamble is None and (packed / PREAMBLE_FILE).is_file():
        preamble = packed / PREAMBLE_FILE
    results, notes = load_all(roots, packed)
    if not results:
        raise UsageError(
            f"no experiment ({EXPERIMENT_FILE}) in {', '.join(map(str, roots))} or two levels "
            "below; run `vreact experiment NAME --out DIR` first"
        )
    figures = checks.out_dir(figures if figures else out.parent / "figures", "--figures")
    md_dir = out.parent
    parts = ["# Results: every experiment of the paper\n"]
    if preamble:
        pre = Path(preamble)
        if not pre.is_file():
            raise FileNotFoundError(f"--preamble {pre}: no such file")
        parts.append(pre.read_text().rstrip() + "\n")
    step_times = steps.table(packed, index) if packed is not None else None
    if step_times:
        parts.append(step_times)
    if packed is not None:
        parts.append(look_log.section(packed, index))
    presets = sorted({str(e.record.get("preset")) for e in results.values()})
    versions = sorted(
        {json.dumps(e.record.get("code_version"), sort_keys=True) for e in results.values()}
    )
    made = (
        f"`vreact report {_shown(packed)} --out FILE` from the records committed in "
        f"`{_shown(packed)}/` (`vreact report pack`)"
        if packed is not None
        else f"`vreact report {' '.join(map(str, roots))}`"
    )
    parts.append(
        f"Generated by {made} from {len(results)} experiment run(s); "
        f"preset(s): {', '.join(presets) or '-'}; code version(s): "
        f"{'; '.join(versions) or '-'}. Each table puts this re-implementation's numbers "
        "(MuJoCo world, see README.md and docs/calibration.md) above the paper's "
        "(AI2-THOR, docs/paper.md). "
        "Cells say `not run` where no result exists yet.\n"
    )
    num = numbers_from(results)
    if (de := pick(results, "difficulty")) is not None:
        from vreact.report.bounds import per_throw_rates
        from vreact.report.paired_claims import Evidence

        if per_throw := per_throw_rates(de, Evidence(results)):  # the page's difficulty
            num["difficulty"] = per_throw
    cl = judged(results, num)
    parts.append("## Claims\n")
    pv = paired_verdicts(results)
    parts.append(
        "Where per-episode records exist, a claim is judged with paired statistics on the "
        "throws both cells ran, **each throw a cluster of its repeats** (a cell of 500 "
        "throws x 3 repeats is 500 samples, not 1,500): a 95% bootstrap interval of the "
        "difference (in percentage points) that resamples throws with all their repeats, "
        "and the sign test on the per-throw differences (McNemar's exact test where a throw "
        "has one repeat). A claim holds where every interval lies on the claimed side of no "
        "effect, fails where one lies wholly on the other side, and is inconclusive "
        "otherwise; a trend over levels is judged on its ends, the small-N gain on the "
        "difference of gains (the gain at the smallest N minus that at each other N, the "
        "four cells on the same throws), unseen categories (other throws than the seen "
        "ones) on the ratio of the two rates with a two-sample bootstrap over throws against "
        "its threshold, difficulty by the **per-throw** difficulty (the throw's drone-free "
        "flight, the same for every agent) on the two adjacent pairs of groups of throws, "
        "and mass where it varies, over the categories (Spearman's rho of the categories' "
        "success against their mass, bootstrapped over categories). The rules are fixed in "
        "`vreact.report.paired_claims`. The forecast-error claim is judged on the paired "
        "difference of the two forecasters' errors on the same windows (episodes "
        "resampled) where both cells recorded their per-window errors, else on the means. "
        "The other claims are judged on the point estimates (success %). Where an experiment "
        "ran with both shipped and retrained models, the retrained run is used once all its "
        "cells are done.\n"
    )
    for spec, c in zip(CLAIMS, cl, strict=True):
        if spec.name in pv:
            verdict, text = pv[spec.name]
            kind = KINDS.get(spec.name, "paired")
            parts.append(
                f"- **{c.title}**: **{verdict}** ({kind}: {text}). Point estimates: "
                f"{c.verdict}; {c.detail}. Paper: {c.paper}."
            )
        else:
            parts.append(
                f"- **{c.title}**: **{c.verdict}** ({c.basis}). {c.detail}. Paper: {c.paper}."
            )
    parts.append("\n## Experiments\n")
    figs: list[Path] = []
    not_run = []
    for name in EXPERIMENTS:  # the catalogue's order
        found = [e for k, e in results.items() if e.name == name]
        if not found:
            not_run.append(name)
            continue
        for e in sorted(found, key=lambda e: e.retrain):
            text, f = section(e, figures, md_dir)
            parts.append(text)
            figs += f
    bounds = bounds_section(results)
    if bounds:
        parts.append(bounds)
    if not_run:
        parts.append("### Not run\n")
        parts.append(
            "\n".join(f"- {n}: not run (`vreact experiment {n} --out DIR`)" for n in not_run) + "\n"
        )
    vids = videos_section(roots, md_dir)
    if vids:
        parts.append(vids)
    if strips:
        text = strips_section(results, figures, md_dir)
        if text:
            parts.append(text)
    if notes:
        parts.append("## Notes\n\n" + "\n".join(f"- {n}" for n in notes) + "\n")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(parts).rstrip() + "\n")
    note(f"wrote {out} ({len(results)} experiment run(s), {len(figs)} figure(s) in {figures})")
    if packed is None:
        note("to commit these records as the page's only source: `vreact report pack DIR ...`")
    return {
        "out": str(out),
        "figures": [str(p) for p in figs],
        "experiments": sorted(results),
        "not_run": not_run,
        "claims": [
            {
                "title": c.title,
                "verdict": pv[spec.name][0] if spec.name in pv else c.verdict,
                "point_estimate_verdict": c.verdict,
                "paired": pv[spec.name][1] if spec.name in pv else None,
                "detail": c.detail,
            }
            for spec, c in zip(CLAIMS, cl, strict=True)
        ],
    }


@dataclass(frozen=True)
class ReportConfig:
    """Markdown results of every experiment under DIR, beside the paper's numbers"""

    dir: list[str] = arg(
        help="experiment directories, or folders of them (or: pack RUN ...; results)",
        positional=True,
        nargs="+",
    )
    out: str | None = arg(None, "Markdown file (default: DIR/results.md)")
    figures: str | None = arg(None, "PNG folder (default: next to --out)")
    strips: bool = arg(
        False, "replay a caught and a missed throw of the full model into frame strips"
    )
    preamble: str | None = arg(None, "Markdown file put after the title (e.g. methods)")
    into: str | None = arg(
        None, "report pack RUN ...: the results folder to write (default: results)"
    )
    add: bool = arg(
        False,
        "report pack RUN ...: keep the runs already packed in --into (the new runs are "
        "added, or replace the packed run of the same name), instead of packing RUN ... alone",
    )
    check: bool = arg(
        False, "replay a fixed sample of the recorded episodes at this code; fail on a change"
    )
    cells: list[str] | None = arg(
        None,
        "--check: replay every episode of these cells (RUN/CELL, or a CELL name unique in "
        "the pack) instead of the sample of every cell",
        nargs="+",
    )
    all: bool = arg(False, "--check: replay every episode of every cell (hours here)")
    workers: int = arg(2, "--check: replay processes")
    native: bool = arg(
        False,
        "--check: replay on this CPU's own float kernels, never emulating a recorded set "
        "(then compared with the measured drift tolerance)",
    )


def main(cfg: dict | ReportConfig) -> dict:
    """``vreact report``: ``cfg`` a :class:`ReportConfig` or a dict of its fields: dir
    (required: a directory or a list of them), out (default: the first DIR/results.md),
    figures, strips, preamble; ``check`` (replay a sample of the recorded episodes,
    :mod:`vreact.report.check`, instead of writing the page). ``vreact report pack RUN ...
    --into DIR``: dir ``["pack", RUN, ...]``, into."""
    cfg = settings(cfg)
    check_keys(cfg, field_names(ReportConfig), "report")
    root = cfg.get("dir")
    if not root:
        raise ValueError("report needs DIR (an experiment directory or a folder of them)")
    roots = [str(r) for r in roots_of(root)]
    if roots[0] == "pack" and not Path("pack").is_dir():
        if len(roots) < 2:
            raise UsageError("report pack needs RUN ... (experiment directories to pack)")
        into = cfg.get("into") or "results"
        if cfg.get("add") and Path(into, "index.json").is_file():
            from vreact.report.integrity import verify

            verify(into)  # keep only what was packed: never seal an edited pack anew
        return pack(roots[1:], into, cfg.get("preamble"), add=bool(cfg.get("add")))
    if roots[0] == "seal" and not Path("seal").is_dir():
        if len(roots) != 2:
            raise UsageError("report seal needs one DIR (a packed results folder)")
        from vreact.report.integrity import main_seal

        return main_seal(roots[1])
    if cfg.get("check"):
        from vreact.report.check import check
        from vreact.report.integrity import verify

        verify(roots[0])  # the records are what was packed, before any replay
        return check(
            root,
            cells=cfg.get("cells"),
            every=bool(cfg.get("all")),
            workers=int(cfg.get("workers") or 2),
            emulate=not cfg.get("native"),
        )
    out = cfg.get("out") or roots_of(root)[0] / "results.md"
    return render(root, out, cfg.get("figures"), bool(cfg.get("strips")), cfg.get("preamble"))


def parser_options() -> dict:
    """The ``report`` subcommand's description and epilog (its options are
    :class:`ReportConfig`'s)."""
    return {
        "description": __doc__.split("\n\n")[0],
        "epilog": "`vreact report pack RUN ... --into results` packs runs into the committed "
        "records; `vreact report results --out docs/results.md` renders the page from them "
        "alone; `vreact report results --check` replays a sample of their episodes",
    }


def _shown(packed: Path) -> str:
    """How the page names its records' folder: relative to the source checkout when it is
    in one (``results``, ``results/partial``), else by its name (never a machine path)."""
    root = Path(__file__).resolve().parents[3]
    try:
        return packed.resolve().relative_to(root).as_posix()
    except ValueError:
        return packed.name
