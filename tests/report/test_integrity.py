"""The page checks its own records: in a copy of the committed results/, an edited file, an
edited summary, flipped rows and rows that are not the cell's throws are each refused by
`vreact report`, naming the file (vreact.report.integrity)."""

import gzip
import json
import shutil
from pathlib import Path

import pytest

from vreact.report.integrity import TamperedRecords, seal, verify
from vreact.report.pack import ROWS_FILE
from vreact.report.results import main as report

REPO = Path(__file__).resolve().parents[2]
CELL = "experiments/ours-full_N1000_x3"


@pytest.fixture
def results(tmp_path):
    if not (REPO / "results" / "index.json").is_file():
        pytest.skip("results/ is not committed")
    dest = tmp_path / "results"
    shutil.copytree(REPO / "results", dest)
    return dest


def refused(res: Path, tmp: Path, match: str) -> None:
    with pytest.raises(TamperedRecords, match=match):
        report({"dir": [str(res)], "out": str(tmp / "page.md")})
    assert not (tmp / "page.md").exists()


def test_the_committed_records_are_sealed_and_agree(results):
    got = verify(results)
    assert got["cells"] >= 80 and got["rows"] >= 70000 and got["files"] > 300


def test_an_edited_summary_is_refused_naming_it(results, tmp_path):
    s = results / CELL / "summary.json"
    rec = json.loads(s.read_text())
    rec["success_rate"] = 0.999
    s.write_text(json.dumps(rec))
    refused(results, tmp_path, f"{CELL}/summary.json differs from the packed file")
    seal(results)  # even sealed (an edit made to look deliberate), the rows disagree
    refused(results, tmp_path, f"{CELL}/summary.json disagrees with its rows.*success_rate")


def _rewrite_rows(path: Path, edit) -> None:
    lines = gzip.decompress(path.read_bytes()).decode().splitlines()
    head = lines[0].split(",")
    rows = [dict(zip(head, x.split(","), strict=True)) for x in lines[1:]]
    edit(rows)
    out = [",".join(head)] + [",".join(r[h] for h in head) for r in rows]
    path.write_bytes(gzip.compress(("\n".join(out) + "\n").encode(), mtime=0))


def test_flipped_rows_are_refused_naming_the_cell(results, tmp_path):
    def flip(rows):
        for r in rows[:50]:
            r["caught"] = "False" if r["caught"] == "True" else "True"

    _rewrite_rows(results / CELL / ROWS_FILE, flip)
    refused(results, tmp_path, f"{CELL}/{ROWS_FILE} differs from the packed file")
    seal(results)
    refused(results, tmp_path, f"{CELL}/summary.json disagrees with its rows")


def test_rows_that_are_not_the_cells_throws_are_refused(results, tmp_path):
    # another cell's rows on other throws (the unseen categories), its summary with them
    other = "experiments/ours-full_N1000_cat-unseen_retrained"
    for f in (ROWS_FILE, "summary.json"):
        shutil.copyfile(results / other / f, results / CELL / f)
    seal(results)
    refused(results, tmp_path, f"{CELL}/{ROWS_FILE} episode 0 .*is not the one its config draws")


def test_a_page_rendered_into_the_pack_or_a_nested_pack_is_not_part_of_it(results, tmp_path):
    (results / "results.md").write_text("a page rendered into the folder by default\n")
    (results / "figures").mkdir()
    (results / "figures" / "x.png").write_bytes(b"png")
    (results / "partial" / "experiments").mkdir(parents=True)
    (results / "partial" / "index.json").write_text("{}")
    (results / "val_redo" / "new.json").write_text("{}")
    assert verify(results)["cells"] >= 80
