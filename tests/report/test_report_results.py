"""``vreact.report.results``: the results report from (fake) experiment directories, and
the claims logic on constructed numbers (both verdicts)."""

import json
import math
from pathlib import Path

import pytest

from vreact import experiments as E
from vreact.experiments import runner as ER
from vreact.report import results as R
from vreact.world.objects import CATEGORIES

VERSION = {"vreact": "0.1.0", "git_commit": "abc", "git_dirty": False}
BASE_RATE = {
    "oracle": 0.6,
    "ours-full": 0.3,
    "ours-uniform": 0.25,
    "cpp-kf": 0.2,
    "cpp-kf-ballistic": 0.22,
    "cpp": 0.18,
    "me-uniform": 0.06,
    "modelfree": 0.04,
    "oracle-long": 0.95,
    "ours-long": 0.8,
}
LONG = ("oracle-long", "ours-long")


def fake_rate(cfg: dict) -> float:
    """Success rates that satisfy every claim of the paper."""
    agent = cfg["agent"]
    r = BASE_RATE[agent]
    small_n = (5 - math.log10(cfg["n_samples"])) / 4  # 1 at N=10, 0 at N=1e5
    if agent == "ours-uniform":
        r -= 0.1 * small_n
    elif agent == "ours-full":
        r -= 0.02 * small_n
    r *= cfg["mobility"]
    r -= cfg["movement_noise"]
    if agent not in LONG:
        r -= 0.02 * abs(cfg["horizon"] - 3)
    else:  # plans to the catch: better with a longer horizon and more samples
        r -= 0.1 * (cfg["horizon"] < 10) + 0.02 * (cfg["n_samples"] < 16)
    r += {"oracle": 0.2, "agent": 0.0, "fixed": -0.05}[cfg["camera_mode"]]
    if cfg.get("categories") == "unseen":
        r *= 0.95
    return max(0.0, r)


def fake_summary(cfg: dict) -> dict:
    r = fake_rate(cfg)
    return {
        "config": {"agent": cfg["agent"], "episodes": cfg["episodes"], "repeats": cfg["repeats"]},
        "success_rate": r,
        "success_rate_std": 0.01 if cfg["repeats"] > 1 else 0.0,
        "ci95": [max(0.0, r - 0.04), min(1.0, r + 0.04)],
        "per_repeat": [{"repeat": i, "success_rate": r} for i in range(cfg["repeats"])],
        "per_category": {
            name: {"success_rate": min(1.0, r * (0.3 + c.mass)), "count": 25}
            for name, c in CATEGORIES.items()
        },
        "per_difficulty": {
            "easy": {"success_rate": min(1.0, 1.5 * r), "count": 215},
            "medium": {"success_rate": 0.8 * r, "count": 165},
            "difficult": {"success_rate": 0.1 * r, "count": 120},
        },
        "episodes_done": cfg["episodes"] * cfg["repeats"],
        "complete": True,
    }


def fake_models(root: Path) -> dict:
    runs = {}
    for key in ("forecaster", "cpp"):
        d = root / key
        d.mkdir(parents=True)
        (d / "forecaster.json").write_text(json.dumps({"model": {"image_size": 64}}))
        (d / "forecaster.safetensors").write_bytes(b"x")
        runs[key] = str(d)
    d = root / "sampler"
    d.mkdir()
    (d / "sampler.json").write_text(json.dumps({"sampler": {"max_acceleration": 25.0}}))
    (d / "sampler.safetensors").write_bytes(b"x")
    runs["sampler_run"] = str(d)
    d = root / "modelfree"
    d.mkdir()
    (d / "config.json").write_text(json.dumps({"image_size": 64}))
    (d / "policy.safetensors").write_bytes(b"x")
    runs["model"] = str(d)
    return runs


@pytest.fixture
def fake_runs(monkeypatch):
    def evaluate(cfg):
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        s = fake_summary(cfg)
        (out / "summary.json").write_text(json.dumps(s))
        return s

    def forecast(cfg):
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        ours = "forecaster" in Path(cfg["run"]).name
        res = {"samples": 100, "l2_position": 0.37 if ours else 0.38}
        if ours:
            res.update(l2_velocity=1.69, l2_acceleration=10.46)
        res["data"] = cfg["data"]
        (out / "errors.json").write_text(json.dumps(res))
        return res

    def decision_time(cfg):
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        res = {"agent": cfg["agent"], "episodes": cfg["episodes"], "split": cfg["split"]}
        res.update(ms=3.0 if cfg["agent"] == "oracle" else 7.5, p90_ms=9.0)
        (out / "timing.json").write_text(json.dumps(res))
        return res

    monkeypatch.setattr(ER, "run_decision_time", decision_time)
    monkeypatch.setattr(ER, "run_evaluate", evaluate)
    monkeypatch.setattr(ER, "run_forecast_errors", forecast)
    monkeypatch.setattr(ER, "current_code_version", lambda: dict(VERSION))


def make_experiments(tmp_path, names, **extra):
    models = fake_models(tmp_path / "models")
    out = tmp_path / "exp"
    data = tmp_path / "rec"
    data.mkdir(exist_ok=True)
    for name in names:
        cfg = {"name": name, "out": str(out), "progress": False, **models, **extra}
        if name == "forecast-error":
            cfg["data"] = str(data)
        E.main(cfg)
    return out


ALL = [n for n in E.EXPERIMENT_NAMES]


def test_report_of_every_experiment(fake_runs, tmp_path):
    exp = make_experiments(tmp_path, ALL)
    md_path = tmp_path / "docs" / "results.md"
    res = R.main({"dir": str(exp), "out": str(md_path)})
    md = md_path.read_text()
    # the paper's numbers beside ours
    assert "22.92 ± 2.30" in md  # CPP, N = 1e5
    assert "78.67 ± 1.90" in md  # MPC upper bound, N = 1e3
    assert "4.54 ± 2.30" in md  # model-free
    assert "29.12 ± 0.90" in md  # unseen categories
    assert "| Ours, full | 29.3 | 25.1 | 18.4 | 10.5 | 3.5 |" not in md  # ours come first...
    assert "|   paper | 29.3 | 25.1 | 18.4 | 10.5 | 3.5 |" in md  # ...the paper's below
    assert "0.644" in md and "0.686" in md and "51.9" in md and "59.3" in md
    # ours: CPP at N = 1e5 with 3 repeats is 18.0 ± 1.0
    assert "| CPP | 18.0 ± 1.0 |" in md
    assert "0.0-65.9" in md  # the paper's per-category range
    assert res["not_run"] == []
    assert "## Claims" in md and "does not hold" not in md
    assert "[shipped models]" in md  # mobility and noise ran with the shipped models
    assert "the 'unseen' ones were seen in training" in md  # and unseen says what that means
    assert md.count("**holds**") == len(R.claims({}))
    figures = tmp_path / "docs" / "figures"
    for name in (
        "success_vs_n.png",
        "success_vs_mobility.png",
        "success_vs_noise.png",
        "success_vs_horizon.png",
        "per_category.png",
        "success_vs_beyond-horizon.png",
        "success_vs_beyond-n.png",
    ):
        p = figures / name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"](figures/{name})" in md
    assert sorted(Path(p).name for p in res["figures"]) == sorted(
        [
            "success_vs_n.png",
            "success_vs_mobility.png",
            "success_vs_noise.png",
            "success_vs_horizon.png",
            "per_category.png",
            "success_vs_beyond-horizon.png",
            "success_vs_beyond-n.png",
            "success_vs_latency_ms.png",  # beyond-latency
            "success_vs_camera_hz.png",  # beyond-camera-rate
        ]
    )
    # beyond the paper: the long agents beside the paper's, as ratios, paired, timed
    beyond = md[md.index("### beyond:") : md.index("### beyond-horizon:")]
    assert (
        "| Oracle, plans to the catch | 48 | 256 | 95.0 (91-99) | 1.00 | 1.58 | 7.5 (9.0) |"
        in beyond
    )
    assert (
        "| MPC upper bound (oracle) | 3 | 1000 | 60.0 (56-64) | 0.63 | 1.00 | 3.0 (9.0) |" in beyond
    )
    assert "the best planner found, not a bound" in md and "**95.0%** of the test throws" in md
    horizon = md[md.index("### beyond-horizon:") :]
    assert "| Ours, plans to the catch | 70.0 (66-74) | 70.0 (66-74) | 80.0" in horizon


def test_missing_experiments_are_listed_not_run(fake_runs, tmp_path):
    exp = make_experiments(tmp_path, ["camera"], only=["ours-uniform_*"])
    res = R.main({"dir": str(exp)})  # default out: DIR/results.md
    md = (exp / "results.md").read_text()
    assert set(res["not_run"]) == set(ALL) - {"camera"}
    assert "- main: not run" in md and "- forecast-error: not run" in md
    # the ours-full cells of camera were not selected: they say so instead of failing
    row = next(line for line in md.splitlines() if line.startswith("| Ours, full |"))
    assert row.count("not run") == 3
    verdicts = {c["title"]: c["verdict"] for c in res["claims"]}
    assert verdicts[R.claim_ordering(None).title] == "not run"
    assert verdicts[R.claim_camera(None).title] == "holds"  # ours-uniform alone


def test_report_finds_experiment_dirs_below_and_marks_unfinished(fake_runs, tmp_path):
    exp = make_experiments(tmp_path, ["horizon"])
    s = exp / "ours-uniform_N1000_H2" / "summary.json"
    s.write_text(json.dumps({**json.loads(s.read_text()), "complete": False}))
    res = R.main({"dir": str(tmp_path), "out": str(tmp_path / "r.md")})
    md = (tmp_path / "r.md").read_text()
    assert res["experiments"] == ["horizon"]
    assert "*" in next(line for line in md.splitlines() if line.startswith("| Ours, uniform"))
    assert "unfinished" in md


def test_report_of_an_empty_folder_and_a_missing_one(tmp_path):
    # no experiment at all is a mistake (a wrong DIR), not a page of "not run"
    with pytest.raises(ValueError, match="no experiment"):
        R.main({"dir": str(tmp_path), "out": str(tmp_path / "r.md")})
    assert not (tmp_path / "r.md").exists()
    with pytest.raises(FileNotFoundError, match="no such directory"):
        R.main({"dir": str(tmp_path / "nope")})


def test_paper_numbers_match_reference():
    assert R.PAPER["main"]["ours-full"][10] == (24.72, 1.6)
    assert R.PAPER["main"]["cpp-kf"][100] == (19.29, 0.81)
    assert R.PAPER["mobility"]["ours-uniform"][0.2] == 3.3
    assert R.PAPER["camera"]["ours-full"] == {"oracle": 59.3, "agent": 29.3, "fixed": 20.2}
    assert R.PAPER["difficulty"]["proportion"] == {"easy": 43.0, "medium": 33.0, "difficult": 24.0}


# ---------------------------------------------------------------------------- claims logic
MAIN_OK = {
    "ours-full": {10: 25.0, 1000: 29.0, 100000: 29.3},
    "ours-uniform": {10: 10.6, 1000: 23.6, 100000: 26.0},
    "cpp-kf": {10: 12.2, 100000: 23.2},
    "cpp": {10: 10.9, 100000: 22.9},
    "me-uniform": {10: 5.1, 100000: 6.1},
    "modelfree": {None: 4.5},
}


def test_claim_ordering():
    assert R.claim_ordering(MAIN_OK).holds is True
    bad = {**MAIN_OK, "cpp": {10: 30.0}}
    c = R.claim_ordering(bad)
    assert c.holds is False and "cpp-kf <= cpp" in c.detail and c.verdict == "does not hold"
    worse = {**MAIN_OK, "modelfree": {None: 40.0}}
    assert R.claim_ordering(worse).holds is False
    assert R.claim_ordering(None).holds is None


def test_claim_filter_judges_the_ballistic_filter_against_the_raw_cpp():
    assert R.claim_filter(MAIN_OK).holds is None  # not in main: not run
    ok = {**MAIN_OK, "cpp-kf-ballistic": {10: 14.0, 100000: 24.0}}
    c = R.claim_filter(ok)
    assert c.holds is True and "cpp-kf-ballistic 24.0, cpp 22.9" in c.detail
    assert "cpp-kf: 23.2" in c.detail  # the paper's recipe beside
    worse = {**MAIN_OK, "cpp-kf-ballistic": {10: 9.0, 100000: 22.0}}
    assert R.claim_filter(worse).holds is False
    assert R.claim_filter(None).holds is None


def test_claim_sampler_small_n():
    c = R.claim_sampler_small_n(MAIN_OK)
    assert c.holds is True and "N=10 +14.4" in c.detail
    flat = {"ours-full": {10: 11.0, 1000: 30.0}, "ours-uniform": {10: 10.0, 1000: 20.0}}
    assert R.claim_sampler_small_n(flat).holds is False
    assert R.claim_sampler_small_n({"ours-full": {10: 1.0}}).holds is None


def test_claim_mobility_and_noise():
    ok = {"ours-full": {1.0: 29.3, 0.8: 25.1, 0.6: 18.4, 0.4: 10.5, 0.2: 3.5}}
    assert R.claim_mobility(ok).holds is True
    bump = {"ours-full": {1.0: 29.3, 0.8: 31.0, 0.6: 18.4, 0.4: 10.5, 0.2: 3.5}}
    c = R.claim_mobility(bump)
    assert c.holds is False and "not monotone" in c.detail
    flat = {"ours-full": {1.0: 5.0, 0.2: 5.0}}
    assert R.claim_mobility(flat).holds is False  # no fall at all
    assert R.claim_noise({"m": {0.0: 20.0, 0.05: 15.0, 0.15: 9.0}}).holds is True
    assert R.claim_noise({"m": {0.0: 20.0, 0.05: 25.0}}).holds is False
    assert R.claim_noise(None).holds is None


def test_claim_horizon():
    assert R.claim_horizon({"u": {1: 5.0, 3: 20.0, 4: 18.0, 6: 10.0}}).holds is True
    assert R.claim_horizon({"u": {3: 20.0, 4: 21.0}}).holds is False
    assert R.claim_horizon({"u": {1: 20.0, 2: 21.0}}).holds is None


def test_claim_camera_and_difficulty():
    assert R.claim_camera({"f": {"oracle": 59.3, "agent": 29.3, "fixed": 20.2}}).holds is True
    assert R.claim_camera({"f": {"oracle": 59.3, "agent": 10.0, "fixed": 20.2}}).holds is False
    ok = {"f": {"easy": 51.9, "medium": 20.7, "difficult": 1.6}}
    assert R.claim_difficulty(ok).holds is True
    tie = {"f": {"easy": 51.9, "medium": 1.6, "difficult": 1.6}}
    assert R.claim_difficulty(tie).holds is False


def test_claim_heavier_objects_easier():
    masses = {"a": 0.2, "b": 0.5, "c": 1.0, "d": 0.8}
    up = {"m": {"a": 5.0, "b": 10.0, "c": 30.0, "d": 20.0}}
    c = R.claim_heavier(up, masses)
    assert c.holds is True and "rho +1.00" in c.detail
    down = {"m": {"a": 30.0, "b": 10.0, "c": 5.0, "d": 6.0}}
    assert R.claim_heavier(down, masses).holds is False
    # the default masses are the release's (REFERENCE.md)
    assert R.object_masses()["newspaper"] == 0.2 and R.object_masses()["mug"] == 1.0


def test_claim_unseen():
    assert R.claim_unseen({"f": {"seen": 29.3, "unseen": 29.1}}).holds is True
    c = R.claim_unseen({"f": {"seen": 30.0, "unseen": 12.0}})
    assert c.holds is False and "40%" in c.detail
    assert R.claim_unseen({"f": {"seen": 0.0, "unseen": 0.0}}).holds is None


def test_claim_forecast():
    ok = {"ours": {"position": 0.64}, "cpp": {"position": 0.69}}
    assert R.claim_forecast(ok).holds is True
    assert R.claim_forecast({"ours": {"position": 0.7}, "cpp": {"position": 0.6}}).holds is False
    assert R.claim_forecast({}).holds is None


def test_spearman():
    assert R.spearman([1, 2, 3], [10, 20, 30]) == pytest.approx(1.0)
    assert R.spearman([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)
    assert R.spearman([1, 2, 3], [5, 5, 5]) is None


def test_report_cli_parser(fake_runs, tmp_path):
    from vreact.cli import build_parser

    exp = make_experiments(tmp_path, ["difficulty"])
    p = build_parser()  # the report subcommand, generated from R.ReportConfig
    args = p.parse_args(["report", str(exp), "--out", str(tmp_path / "out" / "r.md")])
    res = args.fn(args)
    assert res["experiments"] == ["difficulty"]
    md = (tmp_path / "out" / "r.md").read_text()
    assert "| share of episodes % (Ours, uniform AS's per-episode count) | 43 | 33 | 24 |" in md
    assert "46.4" in md


def test_videos_are_linked(fake_runs, tmp_path):
    exp = make_experiments(tmp_path, ["difficulty"])
    (exp / "videos").mkdir()
    (exp / "videos" / "ours-full_catch.mp4").write_bytes(b"x")
    (exp / "videos" / "strip.gif").write_bytes(b"x")
    R.main({"dir": str(exp), "out": str(tmp_path / "docs" / "results.md")})
    md = (tmp_path / "docs" / "results.md").read_text()
    assert "[ours-full_catch.mp4](../exp/videos/ours-full_catch.mp4)" in md
    assert "![strip](../exp/videos/strip.gif)" in md


def test_preamble_goes_after_the_title_and_a_missing_one_is_named(fake_runs, tmp_path):
    exp = make_experiments(tmp_path, ["difficulty"])
    pre = tmp_path / "methods.md"
    pre.write_text("## How the models were made\n\nsome text\n")
    md_path = tmp_path / "r.md"
    R.main({"dir": str(exp), "out": str(md_path), "preamble": str(pre)})
    md = md_path.read_text()
    assert md.index("## How the models were made") < md.index("## Claims")
    with pytest.raises(FileNotFoundError, match="nope.md"):
        R.main({"dir": str(exp), "out": str(md_path), "preamble": str(tmp_path / "nope.md")})


def test_an_unfinished_retrained_run_does_not_replace_the_shipped_one(tmp_path):
    def exp(key, statuses):
        cells = [R.CellResult(f"c{i}", f"c{i}", {}, st) for i, st in enumerate(statuses)]
        return R.ExperimentResult(key, "noise", key.endswith("(retrained)"), tmp_path, {}, cells)

    shipped = exp("noise", ["done", "done"])
    partial = exp("noise (retrained)", ["done", "not run", "skipped: no sampler"])
    assert (partial.n_done, partial.complete) == (2, False)
    assert R.pick({"noise": shipped, "noise (retrained)": partial}, "noise") is shipped
    assert R.pick({"noise (retrained)": partial}, "noise") is partial  # all there is
    done = exp("noise (retrained)", ["done", "skipped: no sampler"])
    assert R.pick({"noise": shipped, "noise (retrained)": done}, "noise") is done


def test_report_of_several_experiment_dirs(fake_runs, tmp_path):
    a = make_experiments(tmp_path / "a", ["difficulty"])
    b = make_experiments(tmp_path / "b", ["horizon", "difficulty"])
    res = R.main({"dir": [str(a), str(b)], "out": str(tmp_path / "r.md")})
    md = (tmp_path / "r.md").read_text()
    assert res["experiments"] == ["difficulty", "horizon"]
    assert f"vreact report {a} {b}" in md
    assert f"difficulty in {b} ignored: already read from {a}" in md  # the first DIR wins
    with pytest.raises(FileNotFoundError, match="nowhere"):
        R.main({"dir": [str(a), str(tmp_path / "nowhere")], "out": str(tmp_path / "r.md")})


def test_every_catalogue_entry_has_what_its_report_section_reads():
    from vreact.experiments.catalogue import AXIS_COLUMNS, LAYOUTS
    from vreact.report.sections import SECTIONS

    assert set(SECTIONS) == set(LAYOUTS)
    for exp in E.EXPERIMENTS.values():
        assert exp.layout in LAYOUTS, exp.name
        if exp.layout == "axis":
            assert exp.axis in AXIS_COLUMNS and len(exp.labels) == len(exp.values), exp.name
        if exp.plot is not None:
            assert exp.column is not None, exp.name


def test_a_new_experiment_is_one_catalogue_entry(fake_runs, tmp_path, monkeypatch):
    """An entry added to the catalogue alone is run, tabulated, plotted and listed."""
    from vreact.experiments.catalogue import Experiment, Plot

    exp = Experiment(
        "small-noise",
        "Success vs small movement noise",
        ("ours-uniform",),
        axis="movement_noise",
        values=(0.0, 0.02),
        labels=("none", "0.02 m"),
        plot=Plot("movement noise std (m)", "success vs small noise"),
    )
    monkeypatch.setitem(E.EXPERIMENTS, exp.name, exp)
    out = make_experiments(tmp_path, [exp.name])
    assert (out / "ours-uniform_N1000_noise0.02" / "summary.json").is_file()
    res = R.main({"dir": str(out), "out": str(tmp_path / "r.md")})
    md = (tmp_path / "r.md").read_text()
    assert "### small-noise: Success vs small movement noise" in md
    assert "| method | none | 0.02 m |" in md
    # noise names its plot after the setting; a later experiment of the same setting after itself
    assert "![success vs small noise](figures/success_vs_small-noise.png)" in md
    assert "small-noise" not in res["not_run"] and "main" in res["not_run"]
