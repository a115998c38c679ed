"""docs/paper.md is the one source of the paper's numbers: its tables, parsed here, equal
:data:`vreact.report.paper.PAPER`, and the report's code cites it, not a file outside
the repository."""

import re
from pathlib import Path

from vreact.report.paper import PAPER

REPO = Path(__file__).resolve().parents[2]
PAPER_MD = REPO / "docs" / "paper.md"
MAIN_ROWS = {
    "CPP": "cpp",
    "CPP + Kalman filter": "cpp-kf",
    "Ours, ME, uniform AS": "me-uniform",
    "Ours, uniform AS": "ours-uniform",
    "Ours, full": "ours-full",
    "MPC upper bound (perfect forecast, uniform AS, H = 3)": "oracle",
}
N_COLUMNS = (100000, 10000, 1000, 100, 10)


def tables() -> dict[str, list[list[str]]]:
    """The Markdown tables of docs/paper.md under their ## heading (header rows dropped)."""
    out: dict[str, list[list[str]]] = {}
    head = None
    for line in PAPER_MD.read_text().splitlines():
        if line.startswith("## "):
            head = line[3:].strip()
        elif line.startswith("|") and head and not line.startswith("|---"):
            out.setdefault(head, []).append([c.strip() for c in line.strip("|").split("|")])
    return {k: v[1:] for k, v in out.items()}  # the first row is the header


def mean_std(cell: str) -> tuple[float, float]:
    m = re.fullmatch(r"(?:best over N: )?([\d.]+) \+- ([\d.]+)", cell)
    assert m, cell
    return float(m[1]), float(m[2])


def numbers(cell: str) -> list[float]:
    return [float(x) for x in re.findall(r"\d+(?:\.\d+)?", cell)]


def test_the_main_table_equals_paper():
    rows = {r[0]: r[1:] for r in tables()["Main table (success %, test)"]}
    for label, method in MAIN_ROWS.items():
        got = {n: mean_std(c) for n, c in zip(N_COLUMNS, rows[label], strict=True)}
        assert got == PAPER["main"][method], method
    assert {None: mean_std(rows["Model-free (A3C)"][0])} == PAPER["main"]["modelfree"]
    assert set(PAPER["main"]) == set(MAIN_ROWS.values()) | {"modelfree"}


def test_the_other_tables_equal_paper():
    rows = {r[0]: r[2:] for r in tables()["Other tables (Ours, uniform AS / Ours, full)"]}
    for i, method in enumerate(("ours-uniform", "ours-full")):
        easy, medium, difficult = numbers(rows["difficulty"][i])
        assert PAPER["difficulty"][method] == {
            "easy": easy,
            "medium": medium,
            "difficult": difficult,
        }
        levels = (1.0, 0.8, 0.6, 0.4, 0.2)
        mob = numbers(rows["mobility (share of the maximum acceleration)"][i])
        got = dict(zip(levels, mob, strict=True))
        assert PAPER["mobility"][method] == got
        cams = dict(zip(("oracle", "agent", "fixed"), numbers(rows["camera"][i]), strict=True))
        assert PAPER["camera"][method] == cams
        lo, hi = numbers(rows["per category"][i])[:2]
        assert PAPER["category"][method]["range"] == (lo, hi)
    share = numbers(rows["share of test throws per difficulty"][0])
    assert PAPER["difficulty"]["proportion"] == dict(
        zip(("easy", "medium", "difficult"), share, strict=True)
    )
    assert PAPER["unseen"]["ours-full"]["unseen"] == mean_std(rows["unseen categories"][1])


def test_the_forecast_errors_equal_paper():
    rows = {r[0]: r[1:] for r in tables()["Forecast error (L2, N = 1e5)"]}
    for label, method in (("Ours", "ours"), ("CPP", "cpp")):
        got = {
            k: mean_std(c)[0]
            for k, c in zip(("position", "velocity", "acceleration"), rows[label], strict=True)
        }
        assert got == PAPER["forecast-error"][method]


def test_the_report_cites_docs_paper_md_only():
    src = REPO / "src" / "vreact"
    for p in [*(src / "report").glob("*.py"), src / "experiments" / "catalogue.py"]:
        text = p.read_text()
        assert "REFERENCE.md" not in text and "/work/shared" not in text, p
    assert "docs/paper.md" in (src / "report" / "paper.py").read_text()
