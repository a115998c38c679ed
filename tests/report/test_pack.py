"""Committed compact records: `vreact report pack` of a real tiny experiment, the page
rendered from the pack alone (byte for byte again from a fresh copy), `--check` replaying
its sample (and failing, naming the cell and episode, on a record the code no longer
makes), and the CI test that the committed docs/results.md is `vreact report results`."""

import gzip
import json
import shutil
from pathlib import Path

import pytest

from vreact import experiments as E
from vreact.errors import UsageError
from vreact.report import check as C
from vreact.report.pack import ROWS_FILE, pack, read_rows, write_rows
from vreact.report.results import main as report

REPO = Path(__file__).resolve().parents[2]
CELL = "oracle_N10_x3"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "exp"
    cfg = {"name": "main", "out": str(out), "episodes": 2, "image_size": 16, "n_samples": 10}
    E.main({**cfg, "only": [CELL], "progress": False})
    return out


def packed(run, where: Path) -> Path:
    pack([run], where / "results")
    return where / "results"


def test_pack_holds_compact_rows_and_is_reproducible(run, tmp_path):
    a, b = packed(run, tmp_path / "a"), packed(run, tmp_path / "b")
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert Path("exp", CELL, ROWS_FILE) in files and Path("index.json") in files
    for f in files:  # packing the same records twice gives the same bytes (gzip mtime 0)
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    rows = read_rows(a / "exp" / CELL / ROWS_FILE)
    journal = [json.loads(x) for x in (run / CELL / "episodes.jsonl").read_text().splitlines()]
    journal.sort(key=lambda r: (r["repeat"], r["episode"]))
    assert len(rows) == len(journal) == 6  # 2 throws x 3 repeats
    for r, j in zip(rows, journal, strict=True):
        assert (r["caught"], r["steps"], r["min_distance"]) == (
            j["caught"],
            j["steps"],
            j["min_distance"],
        )
        assert r["termination_reason"] == j["termination_reason"]
        assert r["throw_difficulty"] in ("easy", "medium", "difficult")
    # the same throw in every repeat: one throw id per episode index
    ids = {(r["episode"], r["throw_id"]) for r in rows}
    assert len(ids) == 2 and len({i for _, i in ids}) == 2
    index = json.loads((a / "index.json").read_text())
    assert index["runs"][0]["kernels"][CELL]["torch_cpu_capability"]


def test_the_page_comes_from_the_pack_alone_byte_for_byte(run, tmp_path):
    res = packed(run, tmp_path / "one")
    report({"dir": [str(res)], "out": str(tmp_path / "one" / "docs" / "results.md")})
    fresh = tmp_path / "two"
    shutil.copytree(res, fresh / "results")  # a fresh copy elsewhere, without the run
    report({"dir": [str(fresh / "results")], "out": str(fresh / "docs" / "results.md")})
    page = (tmp_path / "one" / "docs" / "results.md").read_bytes()
    assert page == (fresh / "docs" / "results.md").read_bytes()
    text = page.decode()
    assert "From `results/exp`" in text and str(tmp_path) not in text
    assert "MPC upper bound (oracle)" in text


def test_the_cells_looks_are_collected_and_the_page_counts_them_per_agent(run, tmp_path):
    res = packed(run, tmp_path)
    (look,) = [json.loads(x) for x in (res / "test_looks.jsonl").read_text().splitlines()]
    assert look["kind"] == "cell" and look["agent"] == "oracle" and look["episodes"] == 6
    packed(run, tmp_path)  # packing again adds no second reading
    assert len((res / "test_looks.jsonl").read_text().splitlines()) == 1
    with (res / "test_looks.jsonl").open("a") as f:  # one reconstructed from the history
        f.write(json.dumps({"kind": "history", "agent": "ours-long", "source": "x"}) + "\n")
    out = tmp_path / "docs" / "results.md"
    report({"dir": [str(res)], "out": str(out)})
    page = out.read_text()
    assert "## Test looks" in page
    assert "| oracle | 1 | 1 | 0 | 0 |" in page and "| ours-long | 0 | 0 | 0 | 1 |" in page


def test_pack_add_keeps_the_packed_runs_and_refuses_a_damaged_pack(run, tmp_path):
    res = packed(run, tmp_path)
    other = tmp_path / "raw" / "exp2"  # a second experiment run, packed later
    shutil.copytree(run, other)
    before = (res / "exp" / CELL / ROWS_FILE).read_bytes()
    index = pack([other], res, add=True)
    assert [r["run"] for r in index["runs"]] == ["exp", "exp2"]
    assert (res / "exp" / CELL / ROWS_FILE).read_bytes() == before  # kept as packed
    again = pack([other], res, add=True)  # the same run again replaces itself
    assert [r["run"] for r in again["runs"]] == ["exp", "exp2"]
    from vreact.report.integrity import verify

    verify(res)  # sealed anew, over both runs
    alone = pack([other], tmp_path / "alone")  # without --add: the given runs only
    assert [r["run"] for r in alone["runs"]] == ["exp2"]
    _edit_summary(res, success_rate=0.999)  # a kept run edited by hand
    with pytest.raises(UsageError, match="summary.json"):
        report({"dir": ["pack", str(other)], "into": str(res), "add": True})
    with pytest.raises(UsageError, match="pack without --add"):
        pack([other], tmp_path / "empty", add=True)


def test_a_reproduce_runs_step_times_are_packed_and_rendered(run, tmp_path):
    made = tmp_path / "repro"  # as `vreact reproduce --out repro` leaves it
    shutil.copytree(run, made / "experiments")
    journal = made / "reproduce.jsonl"
    journal.write_text(
        json.dumps({"step": "exp-main", "seconds": 1860.0, "seconds_last": 600.0, "runs": 3})
        + "\n"
        + json.dumps({"step": "exp-camera", "seconds": 459.0, "extra": "/abs/x"})
        + "\n"
    )
    res = tmp_path / "results"
    index = pack([made / "experiments"], res)
    assert index["runs"][0]["steps"] == "reproduce.jsonl"
    packed_steps = (res / "experiments" / "reproduce.jsonl").read_text()
    assert "/abs/x" not in packed_steps and '"runs": 3' in packed_steps  # only step fields
    out = tmp_path / "docs" / "results.md"
    report({"dir": [str(res)], "out": str(out)})
    page = out.read_text()
    assert "## Step times" in page
    assert "| `experiments` | `exp-main` | 31.0 | 3 |" in page
    assert "| `experiments` | `exp-camera` | 7.7 | - |" in page and "`-`: recorded by" in page
    assert "| `experiments` | **all 2 steps** | **38.6** | |" in page  # 1,860 + 459 s
    # a run that `vreact experiment` made has no step journal, and its page no section
    assert pack([run], tmp_path / "plain")["runs"][0]["steps"] is None
    report({"dir": [str(tmp_path / "plain")], "out": str(tmp_path / "plain.md")})
    assert "## Step times" not in (tmp_path / "plain.md").read_text()
    journal.write_text('{"step": "exp-main", "seconds": "long"}\n')
    with pytest.raises(UsageError, match="line 1: not a step record"):
        pack([made / "experiments"], tmp_path / "bad")


def test_check_replays_the_sample_and_names_a_stale_episode(run, tmp_path):
    res = packed(run, tmp_path)
    got = C.check(res, workers=1)
    assert got["checked"] == 5 and got["failures"] == [] and got["across_kernel_sets"] == 0
    assert got["emulated"] == 0 and got["cells"] == 1
    rows = read_rows(res / "exp" / CELL / ROWS_FILE)
    assert len(C.sample(rows)) == 5 and {r["repeat"] for r in C.sample(rows)} == {0, 1, 2}
    picked = C.sample(rows)[0]
    for r in rows:  # a record this code no longer makes: another min distance
        if (r["repeat"], r["episode"]) == (picked["repeat"], picked["episode"]):
            r["min_distance"] += 0.01
    write_rows(res / "exp" / CELL / ROWS_FILE, rows)
    with pytest.raises(C.StaleRecords, match=f"exp/{CELL} episode {picked['episode']}"):
        C.check(res, workers=1)
    # --cells: every episode of the named cell (6 here), by its short or its full name
    with pytest.raises(C.StaleRecords, match="native kernels"):
        C.check(res, cells=[CELL], workers=1)
    with pytest.raises(UsageError, match="--cells nope: no cell"):
        C.check(res, cells=["nope"])


def _edit_summary(res: Path, **fields) -> None:
    s = res / "exp" / CELL / "summary.json"
    s.write_text(json.dumps({**json.loads(s.read_text()), **fields}))


def test_check_refuses_another_library_version_before_replaying(run, tmp_path, monkeypatch):
    res = packed(run, tmp_path)
    rec = json.loads((res / "exp" / CELL / "summary.json").read_text())
    assert set(rec["versions"]) == {"mujoco", "numpy", "torch"}  # evaluate records them
    _edit_summary(res, versions={**rec["versions"], "mujoco": "0.0.1"})

    def no_replay(*a, **k):
        raise AssertionError("replayed despite the version mismatch")

    monkeypatch.setattr(C, "run_children", no_replay)
    with pytest.raises(C.StaleRecords, match="recorded with mujoco 0.0.1, this environment has"):
        C.check(res)
    with pytest.raises(C.StaleRecords, match=f"exp/{CELL}/summary.json.*run `make install`"):
        C.check(res)
    # a record from before versions were kept names MuJoCo in its kernel set
    rec2 = {k: v for k, v in rec.items() if k != "versions"}
    rec2["kernels"] = {**rec["kernels"], "mujoco": "0.0.2"}
    (res / "exp" / CELL / "summary.json").write_text(json.dumps(rec2))
    with pytest.raises(C.StaleRecords, match="recorded with mujoco 0.0.2"):
        C.check(res)


def test_check_tolerates_the_measured_drift_only_where_it_cannot_emulate(run, tmp_path):
    res = packed(run, tmp_path)
    rec = json.loads((res / "exp" / CELL / "summary.json").read_text())
    rows = read_rows(res / "exp" / CELL / ROWS_FILE)
    first = C.sample(rows)[0]
    for r in rows:
        if (r["repeat"], r["episode"]) == (first["repeat"], first["episode"]):
            r["min_distance"] += 0.01
    write_rows(res / "exp" / CELL / ROWS_FILE, rows)
    # made on another machine type: no emulation, the measured tolerance; the oracle may
    # drift in min_distance there, never in caught or steps
    _edit_summary(res, kernels={**rec["kernels"], "machine": "other"})
    got = C.check(res, workers=1)
    assert got["across_kernel_sets"] == 5 and len(got["drift"]) == 1 and got["emulated"] == 0
    for r in rows:
        if (r["repeat"], r["episode"]) == (first["repeat"], first["episode"]):
            r["steps"] += 1
    write_rows(res / "exp" / CELL / ROWS_FILE, rows)
    with pytest.raises(C.StaleRecords, match="across kernels"):
        C.check(res, workers=1)


def test_check_emulates_a_lower_recorded_kernel_set_and_then_compares_exactly(run, tmp_path):
    from vreact.jobs.kernels import X86_LEVELS, kernel_set, simd_level

    here = kernel_set()
    if simd_level(here["numpy_simd"]) != "X86_V4":
        pytest.skip("needs an AVX-512 CPU to emulate an AVX2 one")
    if here.get("numpy_blas") == f"openblas:{X86_LEVELS['X86_V3']['OPENBLAS_CORETYPE']}":
        # (an AMD EPYC with AVX-512 whose OpenBLAS already runs its Haswell kernels: the
        # emulation changes nothing the oracle's episodes see)
        pytest.skip("needs an OpenBLAS that runs other kernels than the emulated Haswell ones")
    res = packed(run, tmp_path)
    lower = [f for f in here["numpy_simd"] if not f.startswith(("AVX512", "X86_V4"))]
    assert "X86_V3" in lower and X86_LEVELS["X86_V3"]["OPENBLAS_CORETYPE"] == "Haswell"
    kernels = {**here, "numpy_simd": lower, "torch_cpu_capability": "AVX2"}
    kernels.pop("numpy_blas")  # as the records from before the BLAS was kept
    _edit_summary(res, kernels=kernels)
    # recorded here on AVX-512 but labelled AVX2: replayed under AVX2 emulation, the oracle's
    # min_distance moves in its last bits (OpenBLAS's Haswell kernels), and an emulated
    # replay is compared exactly, so the check names the episodes
    with pytest.raises(C.StaleRecords, match=r"min_distance recorded .* \(emulated kernels\)"):
        C.check(res, workers=1)
    got = C.check(res, workers=1, emulate=False)  # on this CPU's own kernels: tolerated
    assert got["emulated"] == 0 and got["across_kernel_sets"] == 5 and got["drift"] == []


def test_check_refuses_a_folder_that_is_not_packed(tmp_path):
    with pytest.raises(UsageError, match="not a packed results folder"):
        C.check(tmp_path)


def test_rows_are_gzip_with_a_fixed_mtime(tmp_path):
    write_rows(tmp_path / "e.csv.gz", [])
    assert gzip.decompress((tmp_path / "e.csv.gz").read_bytes()).startswith(b"repeat,episode")
    assert (tmp_path / "e.csv.gz").read_bytes()[4:8] == b"\0\0\0\0"


def test_committed_results_page_is_regenerated_byte_for_byte(tmp_path):
    results = REPO / "results"
    if not (results / "index.json").is_file():
        pytest.skip(
            "results/ is not committed yet: the full re-run (issue 15) packs its runs with "
            "`vreact report pack RUN ... --into results` and renders docs/results.md from them"
        )
    out = tmp_path / "docs" / "results.md"
    report({"dir": [str(results)], "out": str(out)})
    assert out.read_text() == (REPO / "docs" / "results.md").read_text()
    # unseen throws are not the seen ones: that claim's intervals are named two-sample
    assert "(two-sample: ours-full unseen / seen" in out.read_text()
    assert "(paired: ours-full unseen" not in out.read_text()


def test_committed_records_replay_at_this_code():
    """`vreact report results --check` in CI: the committed records' fixed sample (5
    episodes of every cell) replays at this code, so a change of behaviour cannot leave the
    committed tables stale. Cells recorded on another kernel set that this CPU can emulate
    are compared exactly (docs/reproducibility.md)."""
    results = REPO / "results"
    if not (results / "index.json").is_file():
        pytest.skip("results/ is not committed yet (the full re-run of issue 15 fills it)")
    got = C.check(results)
    assert got["failures"] == [] and got["checked"] >= 5 * (got["cells"] - len(got["skipped"]))
    assert got["checked"] >= 300, got


def test_a_retrained_cells_published_models_are_packed_as_the_checkouts(tmp_path):
    """A cell's model from its experiment's own models/ that is byte for byte a published
    one is recorded as models/retrained/... (so the check replays it from the checkout);
    one that differs keeps its run-relative path."""
    from vreact.jobs.paths import load_path, published_dir
    from vreact.report.pack import published_models

    run = tmp_path / "exp"
    src = REPO / "models" / "retrained" / "default"
    shutil.copytree(src / "forecaster", run / "models" / "default" / "forecaster")
    shutil.copytree(src / "sampler-mob1", run / "models" / "default" / "sampler-mob1")
    changed = run / "models" / "default" / "sampler-mob1" / "sampler.safetensors"
    changed.write_bytes(changed.read_bytes()[:-1] + b"\0")  # another model now
    cell = run / "ours-full_N1000_retrained"
    cell.mkdir()
    cfg = {
        "agent": "ours-full",
        "agent_config": {
            "forecaster": "../models/default/forecaster",
            "sampler_run": "../models/default/sampler-mob1",
        },
    }
    got = published_models(cfg, cell)
    assert got["agent_config"]["forecaster"] == "models/retrained/default/forecaster"
    assert got["agent_config"]["sampler_run"] == "../models/default/sampler-mob1"
    assert load_path(got["agent_config"]["forecaster"], tmp_path / "elsewhere") == (
        published_dir() / "default" / "forecaster"
    )
    assert cfg["agent_config"]["forecaster"] == "../models/default/forecaster"  # not mutated


def test_a_cell_run_on_the_published_models_themselves_keeps_them(tmp_path):
    from vreact.jobs.paths import published_dir
    from vreact.report.pack import published_models

    cell = tmp_path / "exp" / "cell"
    cell.mkdir(parents=True)
    model = published_dir() / "default" / "forecaster"
    cfg = {"agent": "ours-full", "agent_config": {"forecaster": str(model)}}
    got = published_models(cfg, cell)
    assert got["agent_config"]["forecaster"] == "models/retrained/default/forecaster"
