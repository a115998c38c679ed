"""The training spread's record (docs/records/training_spread.json) is what its committed
episode rows say: every success, paired difference, spread and claim verdict recomputed
from the packed spread runs and the page's retrained cells (tools/training_spread.py)."""

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("spread", REPO / "tools" / "training_spread.py")
spread = importlib.util.module_from_spec(spec)
spec.loader.exec_module(spread)

RECORD = REPO / "docs" / "records" / "training_spread.json"
MODEL_KEYS = (
    "forecaster_best_val_l2_position",
    "sampler_best_val_success",
    "forecaster_sha256",
    "sampler_sha256",
)


def _without_model_facts(rec: dict) -> dict:
    rec = json.loads(json.dumps(rec))
    for t in rec["trainings"]:
        for k in MODEL_KEYS:
            t.pop(k, None)
    return rec


def test_the_spread_record_is_what_its_rows_say():
    committed = json.loads(RECORD.read_text())
    again = spread.build([])  # the models' summaries are not committed: compare the rest
    assert _without_model_facts(committed) == _without_model_facts(again)
    # at least three trainings of the default condition (the "the spread of the three")
    seeds = {t["train_seed"] for t in committed["trainings"]}
    assert {"0", "1", "2"} <= seeds


def test_the_spread_is_computed_from_the_trainings():
    rec = json.loads(RECORD.read_text())
    for method in ("ours-full", "ours-uniform"):
        values = [t["methods"][method]["success"] for t in rec["trainings"]]
        assert rec["spread"][method]["range"] == pytest.approx(max(values) - min(values), abs=0.05)
    widest = rec["claims_against_spread"]["spread_range"]
    for c in rec["claims_against_spread"]["claims"].values():
        assert c["beyond_spread"] == (abs(c["effect"]) > widest)


def test_an_edited_row_changes_the_recomputed_record(tmp_path, monkeypatch):
    """The recomputation reads the rows (it could fail): a flipped outcome moves a success."""
    import gzip
    import shutil

    pack = tmp_path / "pack"
    shutil.copytree(spread.PACK, pack)
    cell = next(pack.glob("*/ours-full_N1000_retrained"))
    rows = gzip.decompress((cell / "episodes.csv.gz").read_bytes()).decode().splitlines()
    header = rows[0].split(",")
    i = header.index("caught")
    first = rows[1].split(",")
    first[i] = "False" if first[i] == "True" else "True"
    rows[1] = ",".join(first)
    (cell / "episodes.csv.gz").write_bytes(gzip.compress(("\n".join(rows) + "\n").encode()))
    monkeypatch.setattr(spread, "PACK", pack)
    assert _without_model_facts(spread.build([])) != _without_model_facts(
        json.loads(RECORD.read_text())
    )
