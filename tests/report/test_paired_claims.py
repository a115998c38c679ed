"""Claims judged with paired statistics on per-episode rows: holds / fails / inconclusive
from the intervals, pairing episodes by throw id and repeat."""

import numpy as np

from vreact.report.pack import ROWS_FILE, write_rows
from vreact.report.paired_claims import paired_verdicts
from vreact.report.records import CellResult, ExperimentResult


def rows(caught: np.ndarray, order: list[int] | None = None) -> list[dict]:
    """Episode rows, throw i caught where ``caught[i]``; ``order`` shuffles the rows (the
    pairing is by throw id, not by position)."""
    out = [
        {
            "repeat": 0,
            "episode": i,
            "throw_id": f"t{i:05d}",
            "category": "apple",
            "difficulty": "easy",
            "caught": bool(c),
            "steps": 10,
            "min_distance": 0.1,
        }
        for i, c in enumerate(caught)
    ]
    return [out[i] for i in order] if order else out


def experiment(tmp_path, name: str, key: str, cells: dict) -> ExperimentResult:
    res = []
    for value, caught in cells.items():
        cname = f"ours-full_{key}{value}"
        (tmp_path / cname).mkdir(parents=True)
        order = list(np.random.default_rng(1).permutation(len(caught)))
        write_rows(tmp_path / cname / ROWS_FILE, rows(caught, order))
        axes = {"method": "ours-full", key: value}
        res.append(CellResult(cname, cname, axes, "done", summary={"success_rate": 0.0}))
    return ExperimentResult(name, name, False, tmp_path, {}, res)


def test_a_clear_paired_effect_holds_a_reversed_one_fails_a_small_one_is_inconclusive(
    tmp_path,
):
    rng = np.random.default_rng(0)
    base = rng.random(400)
    cam = {"oracle": base < 0.7, "agent": base < 0.4, "fixed": base < 0.2}
    mob = {1.0: base < 0.2, 0.6: base < 0.3, 0.2: base < 0.5}  # rises: the claim fails
    noisy = rng.random(400)
    noise = {0.0: noisy < 0.31, 0.15: noisy < 0.30}  # 4 throws apart: inconclusive
    results = {
        "camera": experiment(tmp_path / "c", "camera", "camera", cam),
        "mobility": experiment(tmp_path / "m", "mobility", "mobility", mob),
        "noise": experiment(tmp_path / "n", "noise", "noise", noise),
    }
    got = paired_verdicts(results)
    assert got["camera"][0] == "holds"
    want = 100 * (cam["oracle"].mean() - cam["agent"].mean())
    assert f"GT - estimated {want:+.1f}" in got["camera"][1]  # paired by throw id, not row
    assert got["mobility"][0] == "fails"
    assert got["noise"][0] == "inconclusive"
    assert "McNemar" in got["noise"][1]
    assert "ordering" not in got  # no main experiment: left to the point estimates


def test_bounds_name_no_ceiling_and_where_ours_beats_the_h3_oracle(tmp_path):
    from vreact.report.bounds import bounds_section, difficulty_per_throw
    from vreact.report.paired_claims import Evidence

    rates = {("ours-full", 10): 0.2, ("ours-full", 100): 0.5, ("oracle", 10): 0.4}
    rates[("oracle", 100)] = 0.45
    cells = []
    for (m, n), rate in rates.items():
        d = tmp_path / f"{m}_N{n}"
        d.mkdir()
        rs = rows(np.arange(100) < 100 * rate)
        for i, r in enumerate(rs):
            r["throw_reachable"] = i < 80  # 80 of 100 throws reachable
            r["throw_difficulty"] = "easy" if i < 50 else "medium"
        write_rows(d / ROWS_FILE, rs)
        axes = {"method": m, "n": n}
        cells.append(CellResult(d.name, d.name, axes, "done", summary={"success_rate": rate}))
    e = ExperimentResult("main", "main", False, tmp_path, {}, cells)
    text = bounds_section({"main": e})
    # the reach check is no bound (it passes every throw of the page): no ceiling column,
    # the share that passes named instead
    assert "**No physical ceiling is given**: 80.0% of the 100 test throws pass" in text
    assert "| N = 100 | 50.0 | 45.0 | 1.11 | - |" in text and "ceiling |" not in text
    assert "beats the H = 3 oracle at N = 100. Why:" in text
    assert "(`oracle-long`): not run" in text
    # with the strongest perfect-forecast planner (experiment beyond): the page's upper bound
    long = CellResult("o", "o", {"method": "oracle-long"}, "done", summary={"success_rate": 0.8})
    beyond = ExperimentResult("beyond", "beyond", False, tmp_path, {}, [long])
    text = bounds_section({"main": e, "beyond": beyond})
    assert "| N = 100 | 50.0 | 45.0 | 1.11 | 0.62 |" in text
    assert "`oracle-long`, which plans to the catch: **80.0%**" in text
    per_throw = difficulty_per_throw(e, Evidence({}))
    assert "| share of throws % (per throw) | 50 | 50 | 0 |" in per_throw
    assert "| Ours, full % |" in per_throw


def _main(tmp_path, rates: dict) -> ExperimentResult:
    """A main experiment: ours-full and ours-uniform at some N, all on the same throws."""
    skill = np.random.default_rng(2).random(400)
    cells = []
    for (method, n), rate in rates.items():
        name = f"{method}_N{n}"
        (tmp_path / name).mkdir(parents=True)
        write_rows(tmp_path / name / ROWS_FILE, rows(skill < rate))
        axes = {"method": method, "n": n}
        cells.append(CellResult(name, name, axes, "done", summary={"success_rate": rate}))
    return ExperimentResult("main", "main", False, tmp_path, {}, cells)


def test_the_small_n_gain_is_judged_on_the_difference_of_gains(tmp_path):
    shrinking = {
        ("ours-full", 10): 0.55,
        ("ours-uniform", 10): 0.15,
        ("ours-full", 1000): 0.58,
        ("ours-uniform", 1000): 0.56,
    }
    got = paired_verdicts({"main": _main(tmp_path / "a", shrinking)})
    assert got["sampler"][0] == "holds", got["sampler"]
    s = np.random.default_rng(2).random(400)  # the throws' skill of _main
    want = 100 * ((s < 0.55).mean() - (s < 0.15).mean() - (s < 0.58).mean() + (s < 0.56).mean())
    assert f"gain N=10 - gain N=1000 {want:+.1f} [" in got["sampler"][1]
    growing = {**shrinking, ("ours-uniform", 10): 0.50, ("ours-uniform", 1000): 0.30}
    assert paired_verdicts({"main": _main(tmp_path / "b", growing)})["sampler"][0] == "fails"
    flat = {**shrinking, ("ours-uniform", 10): 0.54, ("ours-uniform", 1000): 0.57}
    assert paired_verdicts({"main": _main(tmp_path / "c", flat)})["sampler"][0] == "inconclusive"


def test_unseen_categories_are_judged_on_the_ratio_of_rates_with_its_interval(tmp_path):
    rng = np.random.default_rng(4)
    close = {"seen": rng.random(2000) < 0.5, "unseen": rng.random(2000) < 0.49}
    got = paired_verdicts({"unseen": experiment(tmp_path / "a", "unseen", "categories", close)})
    assert got["unseen"][0] == "holds", got["unseen"]
    want = close["unseen"].mean() / close["seen"].mean()
    assert f"ours-full unseen / seen {want:.2f} [" in got["unseen"][1]
    far = {"seen": rng.random(500) < 0.5, "unseen": rng.random(500) < 0.2}
    got = paired_verdicts({"unseen": experiment(tmp_path / "b", "unseen", "categories", far)})
    assert got["unseen"][0] == "fails"
    near = {"seen": rng.random(300) < 0.5, "unseen": rng.random(300) < 0.4}  # ~0.8 +- 0.15
    got = paired_verdicts({"unseen": experiment(tmp_path / "c", "unseen", "categories", near)})
    assert got["unseen"][0] == "inconclusive"
