"""``vreact.experiments``: experiment definitions, resume, refusals, the retrain plan.

The evaluation and training entry points are replaced by fast fakes (monkeypatch), so
nothing here runs an episode or trains a model."""

import json
from pathlib import Path

import pytest

from vreact import experiments as E
from vreact.errors import UsageError
from vreact.experiments import runner as ER

VERSION = {"vreact": "0.1.0", "git_commit": "abc", "git_dirty": False}


def fake_models(root: Path, sampler_acc: float = 25.0, size: int = 64) -> dict:
    """Loadable-looking model runs (the files the checks look for), as cfg overrides."""
    runs = {}
    for key, role in (("forecaster", "forecaster"), ("cpp", "cpp")):
        d = root / role
        d.mkdir(parents=True)
        (d / "forecaster.json").write_text(json.dumps({"model": {"image_size": size}}))
        (d / "forecaster.safetensors").write_bytes(b"x")
        runs[key] = str(d)
    d = root / "sampler"
    d.mkdir()
    (d / "sampler.json").write_text(
        json.dumps({"sampler": {"max_acceleration": sampler_acc, "horizon": 3}})
    )
    (d / "sampler.safetensors").write_bytes(b"x")
    runs["sampler_run"] = str(d)
    d = root / "modelfree"
    d.mkdir()
    (d / "config.json").write_text(json.dumps({"image_size": size}))
    (d / "policy.safetensors").write_bytes(b"x")
    runs["model"] = str(d)
    return runs


def fake_summary(cfg: dict, rate: float = 0.25, complete: bool = True) -> dict:
    return {
        "config": {"agent": cfg["agent"], "episodes": cfg["episodes"], "repeats": cfg["repeats"]},
        "success_rate": rate,
        "success_rate_std": 0.0,
        "ci95": [max(0.0, rate - 0.05), min(1.0, rate + 0.05)],
        "per_repeat": [{"repeat": r, "success_rate": rate} for r in range(cfg["repeats"])],
        "per_category": {"apple": {"success_rate": rate, "count": 1}},
        "per_difficulty": {"easy": {"success_rate": rate, "count": 1}},
        "episodes_done": cfg["episodes"] * cfg["repeats"],
        "complete": complete,
    }


PATH_KEYS = ("out", "data", "val_data", "forecaster")


def absolute(cfg: dict) -> dict:
    """A step's cfg with its paths (relative to the experiment dir, the cwd of the step)
    made absolute, as the job would read them."""
    return {k: str(Path(v).resolve()) if k in PATH_KEYS and v else v for k, v in cfg.items()}


@pytest.fixture
def fakes(monkeypatch):
    """Record every evaluate/train call; the fakes write what the real ones would."""
    calls = {"evaluate": [], "generate": [], "forecaster": [], "sampler": [], "forecast": []}

    def evaluate(cfg):
        calls["evaluate"].append(dict(cfg))
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        s = fake_summary(cfg)
        (out / "summary.json").write_text(json.dumps(s))
        return s

    def generate(cfg):
        calls["generate"].append(absolute(cfg))
        Path(cfg["out"]).mkdir(parents=True, exist_ok=True)
        return {"episodes": cfg["episodes"]}

    def train_forecaster(cfg):
        calls["forecaster"].append(absolute(cfg))
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        (out / "forecaster.json").write_text(json.dumps({"model": {"image_size": 64}}))
        (out / "forecaster.safetensors").write_bytes(b"x")
        return {"best": 0.3}

    def train_sampler(cfg):
        calls["sampler"].append(absolute(cfg))
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        acc = 25.0 * cfg["mobility"]
        (out / "sampler.json").write_text(
            json.dumps({"sampler": {"max_acceleration": acc, "horizon": 3}})
        )
        (out / "sampler.safetensors").write_bytes(b"x")
        return {"best_val_success": 0.2}

    def forecast(cfg):
        calls["forecast"].append(dict(cfg))
        out = Path(cfg["out"])
        out.mkdir(parents=True, exist_ok=True)
        res = {"samples": 10, "l2_position": 0.4}
        (out / "errors.json").write_text(json.dumps(res))
        return res

    monkeypatch.setattr(ER, "run_evaluate", evaluate)
    monkeypatch.setattr(ER, "run_generate", generate)
    monkeypatch.setattr(ER, "run_train_forecaster", train_forecaster)
    monkeypatch.setattr(ER, "run_train_sampler", train_sampler)
    monkeypatch.setattr(ER, "run_forecast_errors", forecast)
    monkeypatch.setattr(ER, "current_code_version", lambda: dict(VERSION))
    return calls


def cells(name, preset="cpu", **kw):
    settings = E.resolve_settings(preset, {})
    return E.build_cells(name, preset, settings, E.default_models(preset), **kw)


# ---------------------------------------------------------------------------- definitions
def test_every_paper_experiment_is_defined():
    assert set(E.EXPERIMENT_NAMES) == {
        "main",
        "category",
        "difficulty",
        "mobility",
        "noise",
        "unseen",
        "camera",
        "horizon",
        "forecast-error",
        "beyond",
        "beyond-horizon",
        "beyond-n",
        "beyond-fresh",
        "beyond-latency",
        "beyond-camera-rate",
    }


@pytest.mark.parametrize("preset", ["cpu", "paper"])
def test_main_cells(preset):
    cs = cells("main", preset)
    assert len(cs) == 7 * 5 + 1  # seven methods x five N, plus one model-free cell
    assert len({c.name for c in cs}) == len(cs)
    mf = [c for c in cs if c.axes["method"] == "modelfree"]
    assert len(mf) == 1 and mf[0].axes["n"] is None and "N" not in mf[0].name
    for m in ("cpp", "cpp-kf", "me-uniform", "ours-uniform", "ours-full", "oracle"):
        assert sorted(c.cfg["n_samples"] for c in cs if c.axes["method"] == m) == list(E.N_VALUES)
    episodes, size = (500, 64) if preset == "cpu" else (5000, 300)
    for c in cs:
        assert c.kind == "evaluate"
        assert c.cfg["repeats"] == 3 and c.cfg["horizon"] == 3
        assert c.cfg["episodes"] == episodes and c.cfg["image_size"] == size
        assert c.cfg["split"] == "test"
    cpp = next(c for c in cs if c.axes["method"] == "cpp-kf")
    assert cpp.cfg["forecaster"] == E.default_models(preset)["cpp"]
    full = next(c for c in cs if c.axes["method"] == "ours-full")
    assert full.cfg["sampler_run"] == E.default_models(preset)["sampler"]
    assert mf[0].cfg["model"] == E.default_models(preset)["modelfree"]


@pytest.mark.parametrize(
    "name, axis, values",
    [
        ("mobility", "mobility", [1.0, 0.8, 0.6, 0.4, 0.2]),
        ("noise", "movement_noise", [0.0, 0.01, 0.05, 0.1, 0.15]),
        ("unseen", "categories", ["seen", "unseen"]),
        ("camera", "camera_mode", ["oracle", "agent", "fixed"]),
        ("horizon", "horizon", [1, 2, 3, 4, 5, 6]),
    ],
)
def test_axis_experiments(name, axis, values):
    cs = cells(name)
    methods = ["ours-uniform"] if name == "horizon" else ["ours-uniform", "ours-full"]
    assert len(cs) == len(methods) * len(values)
    for m in methods:
        assert [c.cfg[axis] for c in cs if c.axes["method"] == m] == values
    for c in cs:
        assert c.cfg["n_samples"] == 1000 and c.cfg["repeats"] == 1 and c.cfg["episodes"] == 500
    paper = cells(name, "paper")
    assert {c.cfg["n_samples"] for c in paper} == {100000}
    assert {c.cfg["repeats"] for c in paper} == ({3} if name == "unseen" else {1})


def test_readout_experiments_share_cells():
    cat, diff = cells("category"), cells("difficulty")
    assert (
        [c.name for c in cat]
        == [c.name for c in diff]
        == [
            "ours-uniform_N1000",
            "ours-full_N1000",
        ]
    )
    assert [c.cfg for c in cat] == [c.cfg for c in diff]
    # the default-condition cells of other experiments are the same cells
    assert "ours-full_N1000" in {c.name for c in cells("mobility")}
    assert "ours-uniform_N1000" in {c.name for c in cells("horizon")}
    assert E.EXPERIMENTS["category"].readout == "per_category"
    assert E.EXPERIMENTS["difficulty"].readout == "per_difficulty"


def test_forecast_error_cells():
    cs = cells("forecast-error", forecast_data="/rec")
    assert [c.kind for c in cs] == ["forecast", "forecast"]
    runs = {c.axes["method"]: c.cfg["run"] for c in cs}
    models = E.default_models("cpu")
    assert runs == {"ours": models["forecaster"], "cpp": models["cpp"]}
    assert {c.cfg["data"] for c in cs} == {"/rec"}


def test_unknown_experiment_lists_the_allowed_ones(fakes, tmp_path):
    with pytest.raises(ValueError, match="unknown experiment 'nope'.*main, category"):
        E.main({"name": "nope", "out": str(tmp_path / "x")})
    with pytest.raises(ValueError, match="allowed: main"):
        cells("nope")
    assert not (tmp_path / "x").exists()


def test_retrain_only_where_the_paper_retrained():
    with pytest.raises(ValueError, match="--retrain applies to mobility, noise, unseen"):
        cells("camera", retrain=True)


def test_only_selects_cells_and_refuses_unknown(fakes, tmp_path):
    cs = cells("main")
    picked = E.select_cells(cs, ["oracle_*", "modelfree_x3"])
    assert [c.name for c in picked] == [
        "modelfree_x3",
        *[f"oracle_N{n}_x3" for n in E.N_VALUES],
    ]
    with pytest.raises(ValueError, match="matches no cell"):
        E.select_cells(cs, ["oracle_N7"])


# ---------------------------------------------------------------------------- running
def run(tmp_path, models, **cfg):
    base = {"out": str(tmp_path / "exp"), "progress": False, **models}
    return E.main({**base, **cfg})


def test_cells_run_then_resume_skips_finished(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    res = run(tmp_path, models, name="main", only=["oracle_*"], workers=2)
    assert len(fakes["evaluate"]) == 5
    assert set(res["cells"].values()) == {"done"}
    first = fakes["evaluate"][0]
    assert first["workers"] == 2 and first["out"].endswith("oracle_N10_x3")
    rec = json.loads((tmp_path / "exp" / "experiment.json").read_text())
    assert rec["preset"] == "cpu" and rec["code_version"] == VERSION
    assert rec["models"]["forecaster"] == "../m/forecaster"  # relative to the experiment dir
    assert len(rec["model_weights"]["forecaster"]) == 64  # and by content (sha256)
    assert rec["experiments"]["main"]["status"]["oracle_N10_x3"] == "done"
    assert rec["experiments"]["main"]["status"]["cpp_N10_x3"] == "pending"
    summary = json.loads((tmp_path / "exp" / "oracle_N10_x3" / "summary.json").read_text())
    assert summary["experiment_cell"]["models_source"] == "shipped"

    run(tmp_path, models, name="main", only=["oracle_*"])
    assert len(fakes["evaluate"]) == 5  # all finished: nothing ran again

    s = tmp_path / "exp" / "oracle_N100_x3" / "summary.json"
    s.write_text(json.dumps({**json.loads(s.read_text()), "complete": False}))
    run(tmp_path, models, name="main", only=["oracle_*"])
    assert [c["out"].rsplit("/", 1)[-1] for c in fakes["evaluate"][5:]] == ["oracle_N100_x3"]


def test_experiments_share_a_directory_and_its_cells(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    run(tmp_path, models, name="category")
    assert len(fakes["evaluate"]) == 2
    run(tmp_path, models, name="difficulty")
    assert len(fakes["evaluate"]) == 2  # the same two cells: nothing new to run
    rec = json.loads((tmp_path / "exp" / "experiment.json").read_text())
    assert set(rec["experiments"]) == {"category", "difficulty"}


def test_directory_of_another_preset_or_code_version_is_refused(fakes, tmp_path, monkeypatch):
    models = fake_models(tmp_path / "m")
    run(tmp_path, models, name="horizon", only=["ours-uniform_N1000_H1"])
    with pytest.raises(ValueError, match="preset: 'cpu' there, 'paper' now.*delete"):
        run(tmp_path, models, name="horizon", preset="paper")
    monkeypatch.setattr(ER, "current_code_version", lambda: {**VERSION, "git_commit": "def"})
    with pytest.raises(ValueError, match="code version.*new --out"):
        run(tmp_path, models, name="horizon")
    assert len(fakes["evaluate"]) == 1


def test_other_settings_or_models_are_refused(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    run(tmp_path, models, name="horizon", only=["ours-uniform_N1000_H1"])
    with pytest.raises(ValueError, match="different config.*settings.episodes"):
        run(tmp_path, models, name="horizon", episodes=7)
    other = fake_models(tmp_path / "m2")
    with pytest.raises(ValueError, match=r"different config.*models\."):
        run(tmp_path, other, name="horizon")


def test_non_experiment_directory_is_refused(fakes, tmp_path):
    (tmp_path / "exp").mkdir()
    (tmp_path / "exp" / "something").write_text("x")
    with pytest.raises(ValueError, match="not empty but holds no experiment.json"):
        run(tmp_path, fake_models(tmp_path / "m"), name="category")


def test_missing_model_run_names_it_and_the_command(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    models["sampler_run"] = str(tmp_path / "nowhere" / "sampler_cpu")
    with pytest.raises(FileNotFoundError, match=r"sampler run .*sampler_cpu is missing") as e:
        run(tmp_path, models, name="category")
    assert "vreact train sampler --forecaster" in str(e.value)
    assert fakes["evaluate"] == [] and not (tmp_path / "exp").exists()
    models = fake_models(tmp_path / "m3")
    models["cpp"] = str(tmp_path / "nowhere" / "cpp_cpu")
    with pytest.raises(FileNotFoundError, match="vreact train forecaster .*--heads position"):
        run(tmp_path, models, name="main", only=["cpp_N10_x3"])
    # cells that do not need the missing run still go
    run(tmp_path, models, name="main", only=["oracle_N10_x3"])
    assert len(fakes["evaluate"]) == 1


def test_model_of_another_image_size_is_refused(fakes, tmp_path):
    models = fake_models(tmp_path / "m", size=64)
    with pytest.raises(ValueError, match="trained on 64 px.*renders 300 px"):
        run(tmp_path, models, name="horizon", preset="paper", image_size=300)


def test_the_models_given_set_the_frame_size(fakes, tmp_path):
    models = fake_models(tmp_path / "m", size=64)  # the paper preset renders 300 px
    run(tmp_path, models, name="horizon", preset="paper", only=["ours-uniform_N100000_H1"])
    rec = json.loads((tmp_path / "exp" / "experiment.json").read_text())
    assert rec["settings"]["image_size"] == 64
    assert {c["image_size"] for c in fakes["evaluate"]} == {64}


def test_shipped_sampler_cannot_fly_another_mobility(fakes, tmp_path):
    models = fake_models(tmp_path / "m", sampler_acc=25.0)
    res = run(tmp_path, models, name="mobility")
    skipped = sorted(k for k, v in res["cells"].items() if v.startswith("skipped"))
    assert skipped == [f"ours-full_N1000_mob{m}" for m in ("0.2", "0.4", "0.6", "0.8")]
    assert "--retrain" in res["cells"]["ours-full_N1000_mob0.6"]
    ran = sorted(Path(c["out"]).name for c in fakes["evaluate"])
    assert len(ran) == 6 and "ours-full_N1000" in ran
    assert {c["mobility"] for c in fakes["evaluate"]} == {1.0, 0.8, 0.6, 0.4, 0.2}


# ---------------------------------------------------------------------------- retrain
def test_retrain_plan_trains_per_condition_and_uses_the_models(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    res = run(tmp_path, models, name="mobility", retrain=True, workers=2)
    root = (tmp_path / "exp" / "models" / "default").resolve()
    # the recorder has no mobility setting: one dataset and forecaster, one sampler per level
    assert sorted(g["split"] for g in fakes["generate"]) == ["train", "val"]
    assert {g["movement_noise"] for g in fakes["generate"]} == {0.0}
    assert {g["episodes"] for g in fakes["generate"]} == {2000, 300}
    assert [f["out"] for f in fakes["forecaster"]] == [str(root / "forecaster")]
    assert fakes["forecaster"][0]["data"] == str(root / "data-train")
    assert sorted(s["mobility"] for s in fakes["sampler"]) == [0.2, 0.4, 0.6, 0.8, 1.0]
    assert {s["forecaster"] for s in fakes["sampler"]} == {str(root / "forecaster")}
    assert all(v == "done" for v in res["cells"].values()) and len(res["cells"]) == 10
    by_name = {Path(c["out"]).name: c for c in fakes["evaluate"]}
    full = by_name["ours-full_N1000_mob0.6_retrained"]
    assert full["mobility"] == 0.6
    assert full["forecaster"] == str(root / "forecaster")
    assert full["sampler_run"] == str(root / "sampler-mob0.6")
    assert by_name["ours-uniform_N1000_mob0.4_retrained"]["forecaster"] == str(root / "forecaster")
    s = json.loads(
        (tmp_path / "exp" / "ours-full_N1000_mob0.6_retrained" / "summary.json").read_text()
    )
    assert s["experiment_cell"]["models_source"] == "retrained"
    assert s["experiment_cell"]["condition"] == "default/sampler-mob0.6"
    # the note names the models relative to the experiment dir (a copied dir stays true)
    assert s["experiment_cell"]["notes"] == [
        "retrained under condition default into models/default"
    ]
    rec = json.loads((tmp_path / "exp" / "experiment.json").read_text())
    assert "mobility (retrained)" in rec["experiments"]
    assert {v["status"] for v in rec["retrain_steps"].values()} == {"done"}

    n = {k: len(v) for k, v in fakes.items()}
    run(tmp_path, models, name="mobility", retrain=True)
    assert {k: len(v) for k, v in fakes.items()} == n  # every step and cell finished before


def test_retrain_noise_and_unseen_record_under_their_condition(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    run(
        tmp_path,
        models,
        name="noise",
        retrain=True,
        only=["ours-full_N1000_noise0.05_retrained"],
        train_episodes=3,
        val_episodes=2,
        retrain_options={"forecaster": {"iterations": 5}, "sampler": {"updates": 1}},
    )
    root = (tmp_path / "exp" / "models" / "noise-0.05").resolve()
    assert {(g["split"], g["movement_noise"], g["episodes"]) for g in fakes["generate"]} == {
        ("train", 0.05, 3),
        ("val", 0.05, 2),
    }
    assert fakes["forecaster"][0]["iterations"] == 5
    assert fakes["forecaster"][0]["out"] == str(root / "forecaster")
    assert fakes["sampler"][0]["updates"] == 1 and fakes["sampler"][0]["mobility"] == 1.0
    assert fakes["sampler"][0]["movement_noise"] == 0.05  # its rollouts under the noise too
    assert "categories" not in fakes["sampler"][0]

    out2 = tmp_path / "exp2"
    E.main({"name": "unseen", "out": str(out2), "retrain": True, "progress": False, **models})
    gens = fakes["generate"][2:]
    assert {g["categories"] for g in gens} == {"seen"}  # trained on the 15 seen categories
    assert fakes["sampler"][-1]["categories"] == "seen"  # the sampler's rollouts too
    assert "movement_noise" not in fakes["sampler"][-1]
    evals = {Path(c["out"]).name: c for c in fakes["evaluate"][1:]}
    assert evals["ours-full_N1000_cat-unseen_retrained"]["categories"] == "unseen"
    root = (out2 / "models" / "seen-categories").resolve()
    assert evals["ours-full_N1000_cat-unseen_retrained"]["forecaster"] == str(root / "forecaster")


def test_a_trainer_that_leaves_no_model_is_an_error(fakes, tmp_path, monkeypatch):
    monkeypatch.setattr(ER, "run_train_forecaster", lambda cfg: {})
    with pytest.raises(FileNotFoundError, match="ended without .*forecaster.json"):
        run(tmp_path, fake_models(tmp_path / "m"), name="mobility", retrain=True)
    assert fakes["evaluate"] == []


# ---------------------------------------------------------------------------- forecast error
def test_forecast_error_uses_given_recordings(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    data = tmp_path / "rec"
    data.mkdir()
    run(tmp_path, models, name="forecast-error", data=str(data))
    assert [Path(c["run"]) for c in fakes["forecast"]] == [
        Path(models["forecaster"]).resolve(),
        Path(models["cpp"]).resolve(),
    ]
    assert {c["data"] for c in fakes["forecast"]} == {str(data.resolve())}
    assert {c["max_samples"] for c in fakes["forecast"]} == {4000}
    assert fakes["generate"] == []
    run(tmp_path, models, name="forecast-error", data=str(data))
    assert len(fakes["forecast"]) == 2


def test_forecast_error_records_test_episodes_when_none_exist(fakes, tmp_path, monkeypatch):
    monkeypatch.setitem(E.DEFAULT_FORECAST_DATA, "cpu", str(tmp_path / "missing"))
    models = fake_models(tmp_path / "m")
    run(tmp_path, models, name="forecast-error", episodes=4)
    target = str((tmp_path / "exp" / "data" / "forecast-test").resolve())
    assert [(g["split"], g["episodes"], g["out"]) for g in fakes["generate"]] == [
        ("test", 4, target)
    ]
    assert {c["data"] for c in fakes["forecast"]} == {target}
    with pytest.raises(FileNotFoundError, match="no recordings"):
        run(tmp_path, models, name="forecast-error", episodes=4, data=str(tmp_path / "none"))


# ---------------------------------------------------------------------------- CLI
def test_cli_parser_builds_the_cfg(tmp_path):
    from vreact.cli import build_parser

    p = build_parser()  # the experiment subcommand, generated from E.ExperimentConfig
    args = p.parse_args(
        ["experiment", "mobility", "--preset", "paper", "--out", "D", "--retrain"]
        + ["--only", "a", "b", "--workers", "3", "--backend", "ray", "--episodes", "9"]
    )
    cfg = vars(args)
    assert cfg["name"] == "mobility" and cfg["preset"] == "paper" and cfg["retrain"] is True
    assert cfg["only"] == ["a", "b"] and cfg["workers"] == 3 and cfg["backend"] == "ray"
    assert cfg["episodes"] == 9 and "seed" not in cfg  # the preset's (no default repeated)
    with pytest.raises(SystemExit):
        p.parse_args(["experiment", "nope", "--out", "D"])


def test_the_retrain_plan_orders_steps_and_asks_ray_for_cpus_and_a_gpu(tmp_path):
    settings = E.resolve_settings("cpu", {})
    out = tmp_path / "exp"
    cs = E.build_cells("mobility", "cpu", settings, E.default_models("cpu"), retrain=True, out=out)
    cs = E.select_cells(cs, ["ours-full_N1000_mob0.6_retrained"])
    plan = E.experiment_plan(out, cs, None, {}, {"backend": "ray"}, device="cuda")
    root = str((out / "models" / "default").resolve())
    keys = [s.key for s in plan]
    assert keys == [
        f"{root}/data-train",
        f"{root}/data-val",
        f"{root}/forecaster",
        f"{root}/sampler-mob0.6",
        "ours-full_N1000_mob0.6_retrained",
    ]
    deps = {s.key: set(s.deps) for s in plan}
    assert deps[f"{root}/forecaster"] == {f"{root}/data-train", f"{root}/data-val"}
    assert deps[f"{root}/sampler-mob0.6"] == {f"{root}/forecaster"}
    assert deps["ours-full_N1000_mob0.6_retrained"] == set(keys[:4])
    gpus = {s.key: s.num_gpus for s in plan}
    assert gpus[f"{root}/data-train"] == 0 and gpus[f"{root}/forecaster"] == 1
    assert gpus[f"{root}/sampler-mob0.6"] == 1
    assert gpus["ours-full_N1000_mob0.6_retrained"] == 0  # its episode tasks ask instead
    assert {s.num_cpus for s in plan} == {1, E.STEP_CPUS["forecaster"]}
    cpu_plan = E.experiment_plan(out, cs, None, {}, {"backend": "ray"}, device=None)
    assert {s.num_gpus for s in cpu_plan} == {0}


def test_published_models_are_taken_and_the_rest_trained(fakes, tmp_path):
    """--published: the published forecaster and samplers of a condition are copied in (no
    recording, no training); the samplers that are not published are trained against it;
    the cells read the copies."""
    models = fake_models(tmp_path / "m")
    pub = tmp_path / "published"
    fc = pub / "default" / "forecaster"
    fc.mkdir(parents=True)
    (fc / "forecaster.json").write_text(json.dumps({"model": {"image_size": 64}}))
    (fc / "forecaster.safetensors").write_bytes(b"published forecaster")
    for mob in ("1", "0.6"):
        s = pub / "default" / f"sampler-mob{mob}"
        s.mkdir()
        acc = 25.0 * float(mob)
        (s / "sampler.json").write_text(
            json.dumps({"sampler": {"max_acceleration": acc, "horizon": 3}})
        )
        (s / "sampler.safetensors").write_bytes(b"published sampler")
    res = run(tmp_path, models, name="mobility", retrain=True, published=str(pub))
    assert fakes["generate"] == [] and fakes["forecaster"] == []
    assert sorted(s["mobility"] for s in fakes["sampler"]) == [0.2, 0.4, 0.8]
    root = (tmp_path / "exp" / "models" / "default").resolve()
    assert {s["forecaster"] for s in fakes["sampler"]} == {str(root / "forecaster")}
    assert (root / "forecaster" / "forecaster.safetensors").read_bytes() == b"published forecaster"
    assert (root / "sampler-mob0.6" / "sampler.safetensors").read_bytes() == b"published sampler"
    rec = json.loads((tmp_path / "exp" / "experiment.json").read_text())
    published = {Path(k).name for k, v in rec["retrain_steps"].items() if v.get("published")}
    assert published == {"data-train", "data-val", "forecaster", "sampler-mob1", "sampler-mob0.6"}
    assert all(v == "done" for v in res["cells"].values()) and len(res["cells"]) == 10
    by_name = {Path(c["out"]).name: c for c in fakes["evaluate"]}
    assert by_name["ours-full_N1000_mob0.6_retrained"]["sampler_run"] == str(
        root / "sampler-mob0.6"
    )
    from vreact.experiments.records import STEP_SUFFIX

    marker = json.loads((root / f"forecaster{STEP_SUFFIX}").read_text())
    assert marker["result"] == {"published": "default/forecaster"}
    n = {k: len(v) for k, v in fakes.items()}
    run(tmp_path, models, name="mobility", retrain=True, published=str(pub))
    assert {k: len(v) for k, v in fakes.items()} == n  # all finished before: nothing reruns
    # a sampler published without its condition's forecaster is trained, not taken
    from vreact.experiments.retrain import Step
    from vreact.experiments.runner import published_source

    (pub / "noise-0.05" / "sampler-mob1").mkdir(parents=True)
    lone = Step("sampler", str(tmp_path / "e" / "models" / "noise-0.05" / "sampler-mob1"), {})
    assert published_source(lone, pub) is None
    data = Step("generate", str(tmp_path / "e" / "models" / "noise-0.05" / "data-train"), {})
    assert published_source(data, pub) is None  # its forecaster is trained: it needs data
    mine = Step("sampler", str(tmp_path / "e" / "models" / "default" / "sampler-mob1"), {})
    assert published_source(mine, pub) == pub / "default" / "sampler-mob1"
    with pytest.raises(UsageError, match="add --retrain"):
        run(tmp_path / "x", models, name="mobility", published=str(pub))
    with pytest.raises(UsageError, match="--published"):
        run(tmp_path / "y", models, name="mobility", retrain=True, published=str(tmp_path / "no"))


def test_train_seed_seeds_data_forecaster_and_sampler_only(fakes, tmp_path):
    """--train-seed (the training spread): the recordings, the forecaster and the samplers
    get it; the cells keep --seed's throws; without it the recipes are as before."""
    models = fake_models(tmp_path / "m")
    run(tmp_path / "a", models, name="mobility", retrain=True, models_only=True)
    assert {g["seed"] for g in fakes["generate"]} == {0}
    assert "seed" not in fakes["forecaster"][0]  # the preset's: the old recipe, unchanged
    assert {s["seed"] for s in fakes["sampler"]} == {0}
    for k in fakes:
        fakes[k].clear()
    run(tmp_path / "b", models, name="mobility", retrain=True, train_seed=7, only=["*mob0.6*"])
    assert {g["seed"] for g in fakes["generate"]} == {7}
    assert fakes["forecaster"][0]["seed"] == 7
    assert {s["seed"] for s in fakes["sampler"]} == {7}
    assert fakes["evaluate"] and {c["seed"] for c in fakes["evaluate"]} == {0}  # same throws
    rec = json.loads((tmp_path / "b" / "exp" / "experiment.json").read_text())
    assert rec["settings"]["train_seed"] == 7
    with pytest.raises(UsageError, match="--train-seed seeds the retrained models"):
        run(tmp_path / "c", models, name="mobility", train_seed=7)


def test_models_only_trains_the_retrained_models_and_runs_no_cell(fakes, tmp_path):
    models = fake_models(tmp_path / "m")
    res = run(tmp_path, models, name="mobility", retrain=True, models_only=True)
    assert sorted(s["mobility"] for s in fakes["sampler"]) == [0.2, 0.4, 0.6, 0.8, 1.0]
    assert len(fakes["forecaster"]) == 1 and fakes["evaluate"] == []
    assert not any(v == "done" for v in res["cells"].values())
    n = {k: len(v) for k, v in fakes.items()}
    run(tmp_path, models, name="mobility", retrain=True)  # later: the cells, no training
    assert len(fakes["sampler"]) == n["sampler"] and len(fakes["forecaster"]) == 1
    assert len(fakes["evaluate"]) == 10
    with pytest.raises(UsageError, match="--models-only trains the retrained models"):
        run(tmp_path / "x", models, name="mobility", models_only=True)


def test_the_sensing_experiments_share_their_default_cell_and_name_the_rest():
    """beyond-latency / beyond-camera-rate: the 0 ms, 50 Hz cell is the beyond experiment's
    own (same name, same config: no sensing keys), the others name their timing."""
    base = {c.name: c.cfg for c in cells("beyond") if c.kind == "evaluate"}
    for name, key, unit in (
        ("beyond-latency", "latency_ms", "ms"),
        ("beyond-camera-rate", "camera_hz", "Hz"),
    ):
        got = cells(name)
        assert {c.cfg["agent"] for c in got} == {"oracle-long", "ours-long"}
        for c in got:
            if key in c.cfg:
                assert c.name.endswith(f"{c.cfg[key]:g}{unit}") and c.axes[key] == c.cfg[key]
                assert c.cfg[key] != E.SENSING_DEFAULTS[key]
            else:
                assert base[c.name] == c.cfg and key not in c.axes
        assert len({c.name for c in got}) == len(got)


def test_the_fresh_draw_is_balanced_and_on_a_seed_never_used_on_test():
    from vreact.eval.looks import read_looks

    got = [c for c in cells("beyond-fresh") if c.kind == "evaluate"]
    assert {c.cfg["agent"] for c in got} == {"oracle-long", "ours-long"}
    for c in got:
        assert (c.cfg["draw"], c.cfg["episodes"]) == ("balanced", 1000)
        assert c.cfg["seed"] == E.FRESH_SEED and "balanced1000" in c.name
    log = Path(__file__).resolve().parents[1] / "results" / "test_looks.jsonl"
    if log.is_file():  # no look but this experiment's own used the seed
        used = [r for r in read_looks(log) if r.get("seed") == E.FRESH_SEED]
        assert all(r.get("draw") == "balanced" for r in used)
        assert {r.get("agent") for r in used} <= {"oracle-long", "ours-long"}
