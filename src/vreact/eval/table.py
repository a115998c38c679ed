"""``vreact table DIR [DIR ...]``: the paper-style results table from evaluation runs.

Rows are methods (the agent name, plus the horizon, camera mode, mobility and movement
noise where they are not the defaults), columns the N (``n_samples``) values found, cells
the success rate ``mean ± std`` over repeats, in percent. A cell from an unfinished run is starred.
"""

from __future__ import annotations

import json
from pathlib import Path

from vreact.config import EnvConfig
from vreact.eval.configs import TableConfig
from vreact.eval.evaluate import EPISODES_FILE, SUMMARY_FILE, config_diff

_DEFAULT_ENV = EnvConfig()
PAPER_HORIZON = 3  # control steps (the paper's MPC horizon): rows at another H say so


def load_summary(run_dir: str | Path) -> dict:
    """``run_dir/summary.json``; a clear error when it is missing or unreadable."""
    d = Path(run_dir)
    path = d / SUMMARY_FILE
    if not d.is_dir():
        raise FileNotFoundError(f"{d}: no such run directory")
    if not path.is_file():
        hint = (
            "the run was interrupted or is still going: rerun the same `vreact evaluate` "
            "command to finish it"
            if (d / EPISODES_FILE).exists()
            else f"run `vreact evaluate --out {d} ...` first"
        )
        raise FileNotFoundError(f"{path} not found; {hint}")
    try:
        s = json.loads(path.read_text())
    except ValueError as e:
        raise ValueError(f"{path} is not valid JSON ({e})") from e
    if not isinstance(s, dict) or "config" not in s or "success_rate" not in s:
        raise ValueError(f"{path} is not a vreact evaluation summary")
    return s


def method_label(config: dict) -> str:
    """The agent name, plus the horizon where it is not the paper's H = 3 (the long
    planners') and the env knobs that differ from the defaults."""
    env = config.get("env_config", {})
    extras = []
    horizon = config.get("agent_config", {}).get("horizon")
    if horizon is not None and horizon != PAPER_HORIZON:
        extras.append(f"H={horizon}")
    if env.get("camera_mode", _DEFAULT_ENV.camera_mode) != _DEFAULT_ENV.camera_mode:
        extras.append(f"camera={env['camera_mode']}")
    if env.get("mobility", _DEFAULT_ENV.mobility) != _DEFAULT_ENV.mobility:
        extras.append(f"mobility={env['mobility']:g}")
    if env.get("movement_noise", _DEFAULT_ENV.movement_noise) != _DEFAULT_ENV.movement_noise:
        extras.append(f"noise={env['movement_noise']:g}")
    return config["agent"] + (f" ({', '.join(extras)})" if extras else "")


def cell(summary: dict) -> str:
    text = f"{100 * summary['success_rate']:.1f} ± {100 * summary['success_rate_std']:.1f}"
    return text + ("" if summary.get("complete", True) else "*")


def make_table(runs: list[tuple[str, dict]]) -> str:
    """The markdown table of ``runs`` ((directory, summary) pairs), with a caption line."""
    if not runs:
        raise ValueError("no runs to tabulate")
    rows: list[str] = []
    columns: set[int | None] = set()
    cells: dict[tuple[str, int | None], tuple[str, dict]] = {}
    for run_dir, s in runs:
        cfg = s["config"]
        n = cfg["agent_config"].get("n_samples")  # None: an agent without a planner
        row, n = method_label(cfg), None if n is None else int(n)
        if (row, n) in cells:
            other_dir, other = cells[row, n]
            diff = ", ".join(config_diff(other["config"], cfg))
            why = f"their configs differ in {diff}" if diff else "they have the same config"
            raise ValueError(
                f"{other_dir} and {run_dir} both fill the cell ({row}, N={n}); {why}: "
                "tabulate them separately" + ("" if diff else " (or drop the duplicate)")
            )
        cells[row, n] = (run_dir, s)
        columns.add(n)
        if row not in rows:
            rows.append(row)
    cols = sorted(columns, key=lambda n: -1 if n is None else n)
    lines = [
        "| method | " + " | ".join("no N" if n is None else f"N={n}" for n in cols) + " |",
        "|---|" + "---:|" * len(cols),
    ]
    for row in rows:
        values = [cell(cells[row, n][1]) if (row, n) in cells else "" for n in cols]
        lines.append(f"| {row} | " + " | ".join(values) + " |")
    summaries = [s for _, s in runs]
    splits = sorted({s["config"]["split"] for s in summaries})
    sizes = sorted({(s["config"]["episodes"], s["config"]["repeats"]) for s in summaries})
    caption = (
        "Success rate (%), mean ± std over repeats; split "
        + ", ".join(splits)
        + "; episodes x repeats "
        + ", ".join(f"{e} x {r}" for e, r in sizes)
        + "."
    )
    if any(not s.get("complete", True) for s in summaries):
        caption += " * unfinished run (rerun its `vreact evaluate` command to complete it)."
    return "\n".join(lines) + "\n\n" + caption + "\n"


def main(cfg: dict | TableConfig) -> str:
    """``vreact table``: ``cfg`` a :class:`~vreact.eval.configs.TableConfig` or a dict with
    ``dirs`` (run directories). Prints and returns the markdown."""
    from vreact.configs import check_keys, field_names, settings

    cfg = settings(cfg)
    check_keys(cfg, field_names(TableConfig), "table")
    dirs = cfg.get("dirs")
    if isinstance(dirs, str | Path):
        dirs = [dirs]
    if not dirs:
        raise ValueError("table needs at least one run directory")
    md = make_table([(str(d), load_summary(d)) for d in dirs])
    print(md, end="")
    return md
