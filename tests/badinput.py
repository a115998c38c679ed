"""The table of bad command-line input (used by test_bad_input.py), and a sweep that runs
every case in a subprocess and classifies what happened.

Each case is ``(argv, needles)``: ``argv`` may hold ``{name}`` placeholders for the paths
that :func:`build_fixtures` makes (a file, a path under a file, an unwritable directory,
damaged checkpoints, a damaged dataset...); every needle (a string, or a tuple of
alternatives) must appear in the error message. A clear error exits 2, prints no
traceback and names the offending value, flag or file.

Sweep (counts clear / traceback / accepted / vague)::

    PYTHONPATH=src python tests/badinput.py [--timeout 30]
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CKPT = ROOT / "checkpoints"
UNWRITABLE = "/sys/vreact-unwritable"  # mkdir fails there, even for root
BIG_SEED = str(2**70)  # past every consumer's range: refused alike by every command


def flag(name: str) -> tuple[str, str]:
    """A flag is named by its spelling on the command line or its config key."""
    return (name, name.lstrip("-").replace("-", "_"))


def _truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def _copy_ckpt(src: str, dest: Path) -> Path:
    shutil.copytree(CKPT / src, dest)
    return dest


def _edit_weights(path: Path, how: str) -> None:
    from safetensors.torch import load_file, save_file

    w = load_file(str(path))
    k = sorted(w)[0]
    if how == "nan":
        w[k] = w[k].clone()
        w[k].view(-1)[0] = float("nan")
    else:  # other finite numbers of the same shapes
        w[k] = w[k].clone() * 0.5 + 0.01
    save_file(w, str(path))


def build_fixtures(tmp: Path) -> dict[str, str]:
    """Create the damaged inputs under ``tmp`` and return the placeholder values."""
    tmp.mkdir(parents=True, exist_ok=True)
    afile = tmp / "afile.txt"
    afile.write_text("not a directory\n")
    (tmp / "empty").mkdir()
    p = {"tmp": str(tmp), "file": str(afile), "under": str(afile / "sub"), "ro": UNWRITABLE}
    p["empty"] = str(tmp / "empty")
    p["missing"] = str(tmp / "no-such-thing")
    # forecaster checkpoints: truncated config, NaN weights, other finite weights, truncated
    d = _copy_ckpt("forecaster_cpu", tmp / "fc_json")
    _truncate(d / "forecaster.json")
    p["fc_json"] = str(d)
    d = _copy_ckpt("forecaster_cpu", tmp / "fc_nan")
    _edit_weights(d / "forecaster.safetensors", "nan")
    p["fc_nan"] = str(d)
    d = _copy_ckpt("forecaster_cpu", tmp / "fc_other")
    _edit_weights(d / "forecaster.safetensors", "other")
    p["fc_other"] = str(d)
    d = _copy_ckpt("forecaster_cpu", tmp / "fc_cut")
    _truncate(d / "forecaster.safetensors")
    p["fc_cut"] = str(d)
    d = _copy_ckpt("cpp_cpu", tmp / "cpp_other")
    _edit_weights(d / "forecaster.safetensors", "other")
    p["cpp_other"] = str(d)
    d = _copy_ckpt("sampler_cpu", tmp / "sp_json")
    _truncate(d / "sampler.json")
    p["sp_json"] = str(d)
    d = _copy_ckpt("sampler_cpu", tmp / "sp_nan")
    _edit_weights(d / "sampler.safetensors", "nan")
    p["sp_nan"] = str(d)
    d = _copy_ckpt("sampler_cpu", tmp / "sp_other")
    _edit_weights(d / "sampler.safetensors", "other")
    p["sp_other"] = str(d)
    d = _copy_ckpt("modelfree_cpu", tmp / "mf_json")
    _truncate(d / "config.json")
    p["mf_json"] = str(d)
    d = _copy_ckpt("modelfree_cpu", tmp / "mf_nan")
    _edit_weights(d / "policy.safetensors", "nan")
    p["mf_nan"] = str(d)
    d = _copy_ckpt("modelfree_cpu", tmp / "mf_other")
    _edit_weights(d / "policy.safetensors", "other")
    p["mf_other"] = str(d)
    # a tiny dataset and a copy with a damaged frame
    from vreact.data import generate as gen

    ds = tmp / "ds"
    gen.generate("val", 2, "still", out=ds, image_size=16, n_samples=8, progress=False)
    p["ds"] = str(ds)
    bad = tmp / "ds_bad"
    shutil.copytree(ds, bad)
    import h5py

    shard = sorted(bad.glob("shard_*.h5"))[0]
    with h5py.File(shard, "r+") as f:
        g = next(iter(f["data"].values()))
        fr = g["obs/frames"]
        fr[0, 0, 0, 0] = (int(fr[0, 0, 0, 0]) + 77) % 256
    p["ds_bad"], p["ds_bad_shard"] = str(bad), shard.name
    p["ds_shard"] = str(sorted(ds.glob("shard_*.h5"))[0])
    # a copy with a NaN flipped into the states (its CRC no longer matches)
    nan = tmp / "ds_nan"
    shutil.copytree(ds, nan)
    shard = sorted(nan.glob("shard_*.h5"))[0]
    with h5py.File(shard, "r+") as f:
        g = next(iter(f["data"].values()))
        g["obs/object_pos"][1, 0] = float("nan")
    p["ds_nan"], p["ds_nan_shard"] = str(nan), shard.name
    # a copy whose shards hold no episode
    zero = tmp / "ds_zero"
    shutil.copytree(ds, zero)
    for shard in zero.glob("shard_*.h5"):
        with h5py.File(shard, "r+") as f:
            for name in list(f["data"]):
                del f["data"][name]
    p["ds_zero"] = str(zero)
    # forecaster training runs: a truncated train_config.json, a truncated state.pt
    run = tmp / "run_cfg"
    run.mkdir()
    (run / "train_config.json").write_text('{"data": "x", "out"')
    p["run_cfg"] = str(run)
    from dataclasses import asdict

    from vreact.train.forecaster import TrainConfig

    run = tmp / "run_state"
    run.mkdir()
    cfg = TrainConfig.for_preset("cpu", data=str(ds), out=str(run), iterations=2)
    (run / "train_config.json").write_text(json.dumps(asdict(cfg), indent=2))
    (run / "state.pt").write_bytes(b"PK\x03\x04 cut short")
    p["run_state"] = str(run)
    # experiment / report inputs
    exp = tmp / "exp_cut"
    exp.mkdir()
    (exp / "experiment.json").write_text('{"experiments": {"main": {"cells": [')
    p["exp_cut"] = str(exp)
    exp = tmp / "exp_cell"
    (exp / "still").mkdir(parents=True)
    record = {
        "preset": "cpu",
        "experiments": {"main": {"name": "main", "cells": ["still"], "status": {}}},
        "cells": {"still": {"kind": "evaluate", "axes": {"method": "still"}}},
    }
    (exp / "experiment.json").write_text(json.dumps(record))
    (exp / "still" / "summary.json").write_text('{"success_rate": 0.5, "compl')
    p["exp_cell"] = str(exp)
    p["sum_cut"] = str(tmp / "sum_cut")
    (tmp / "sum_cut").mkdir()
    (tmp / "sum_cut" / "summary.json").write_text('{"config": {"agent": "still"')
    # a run whose cell was made by other code than its experiment (mixed code behaviour)
    version = {"vreact": "0.1.0", "git_commit": "aaa", "git_dirty": False}
    exp = tmp / "exp_mixed"
    (exp / "still").mkdir(parents=True)
    (exp / "experiment.json").write_text(json.dumps({**record, "code_version": version}))
    (exp / "still" / "summary.json").write_text(json.dumps({"success_rate": 0.5}))
    other = {**version, "git_commit": "bbb"}
    (exp / "still" / "config.json").write_text(json.dumps({"code_version": other}))
    p["exp_mixed"] = str(exp)
    # a cell recorded done whose summary.json is gone (a partly copied run)
    exp = tmp / "exp_gone"
    (exp / "still").mkdir(parents=True)
    gone = json.loads(json.dumps(record))
    gone["experiments"]["main"]["status"] = {"still": "done"}
    (exp / "experiment.json").write_text(json.dumps(gone))
    p["exp_gone"] = str(exp)
    # packed results whose index.json was cut short
    res = tmp / "res_cut"
    res.mkdir()
    (res / "index.json").write_text('{"format": 1, "runs": [')
    p["res_cut"] = str(res)
    # packed results with one malformed episode row (a hand edit gone wrong)
    import gzip

    from vreact.report.pack import FORMAT, ROWS_FILE

    res = tmp / "res_row"
    cell = res / "experiments" / "oracle_N10_x3"
    shutil.copytree(ROOT / "results" / "experiments" / "oracle_N10_x3", cell)
    (res / "index.json").write_text(
        json.dumps({"format": FORMAT, "runs": [{"run": "experiments"}]})
    )
    text = gzip.decompress((cell / ROWS_FILE).read_bytes()).decode().splitlines()
    text[3] = "x" + text[3][1:]  # its repeat is no integer
    (cell / ROWS_FILE).write_bytes(gzip.compress(("\n".join(text) + "\n").encode()))
    from vreact.report.integrity import file_hashes

    index = {"format": FORMAT, "runs": [{"run": "experiments"}]}
    index["sha256"] = file_hashes(res, index)
    (res / "index.json").write_text(json.dumps(index))  # sealed: the row is what fails
    p["res_row"], p["res_row_file"] = str(res), str(cell / ROWS_FILE)
    p["bad_table"] = str(afile)
    return p


EV = ["evaluate", "--agent", "still", "--out", "{tmp}/ev", "--no-progress"]
GEN = ["generate", "--split", "val", "--out", "{tmp}/gen", "--no-progress"]
TF = ["train", "forecaster", "--data", "{ds}", "--out", "{tmp}/tf", "--image-size", "16"]
TS = ["train", "sampler", "--forecaster", str(CKPT / "forecaster_cpu"), "--out", "{tmp}/ts"]
TM = ["train", "modelfree", "--out", "{tmp}/tm", "--no-progress"]
EF = ["evaluate-forecaster", "--run", str(CKPT / "forecaster_cpu"), "--data", "{ds}"]
EX = ["experiment", "main", "--out", "{tmp}/ex", "--no-progress"]
EXM = ["experiment", "mobility", "--out", "{tmp}/ex", "--no-progress"]
DEMO = ["demo", "--out", "{tmp}/demo"]
CAL = ["calibrate"]


def _count_cases(base: list[str], flags: dict[str, list[str]]) -> list:
    """``flag value`` cases: the message must name the flag and the value."""
    return [(base + [f, v], [flag(f), v]) for f, values in flags.items() for v in values]


def _out_cases(base: list[str], opt: str = "--out") -> list:
    """An output path that cannot be a writable directory."""
    return [
        (base + [opt, "{file}"], ["{file}"]),
        (base + [opt, "{under}"], ["{under}"]),
        (base + [opt, "{ro}"], ["{ro}"]),
    ]


CASES: list = []
# ------------------------------------------------------------------ view
VIEW = ["view", "--agent", "oracle"]
CASES += _count_cases(
    VIEW, {"--episode": ["-1", "5000"], "--seed": ["-1", BIG_SEED], "--n-samples": ["0"]}
)
CASES += [
    (VIEW + ["--speed", "-2"], [flag("--speed"), "-2"]),
    (VIEW + ["--split", "test", "--episode", "5000"], [flag("--episode"), "5000"]),
    (["view", "--agent", "nobody"], [flag("--agent"), "nobody"]),
]
# ------------------------------------------------------------------ calibrate
CASES += _count_cases(
    CAL,
    {
        "--throws": ["0", "-1", "1000000000"],
        "--seed": ["-1", BIG_SEED],
        "--launch-tau": ["0", "-0.5", "nan", "5"],
    },
)
CASES += _out_cases(CAL + ["--throws", "1"])
CASES += [(CAL + ["--split", "bogus"], ["bogus"]), (CAL + ["--throws", "ten"], ["ten"])]
# ------------------------------------------------------------------ throw-facts
THF = ["throw-facts"]
CASES += _count_cases(THF, {"--throws": ["0", "-1", "5001"], "--workers": ["0", "-2"]})
CASES += _out_cases(THF + ["--throws", "1"])
CASES += [(THF + ["--split", "bogus"], ["bogus"]), (THF + ["--throws", "ten"], ["ten"])]
# ------------------------------------------------------------------ reproduce
RP = ["reproduce", "--out", "{tmp}/rp"]
CASES += _count_cases(RP + ["--plan"], {"--workers": ["0", "-1"]})
CASES += _out_cases(["reproduce", "--plan"])
CASES += [
    (RP + ["--plan", "--only", "exp-bogus"], ["exp-bogus"]),
    (RP + ["--preset", "gpu"], ["gpu"]),
    (["reproduce", "--plan"], [flag("--out")]),
    (RP + ["--verbose"], ["--verbose applies to --plan"]),  # alone it would start hours
]
# ------------------------------------------------------------------ demo
CASES += _count_cases(
    DEMO,
    {
        "--throws": ["0", "-1", "1000000000"],
        "--n-samples": ["0", "-5", "1000000000"],
        "--image-size": ["0", "8", "10000"],
        "--seed": ["-1", BIG_SEED],
        "--agents": ["bogus", ","],
    },
)
CASES += _out_cases(["demo", "--throws", "1", "--agents", "still"])
# ------------------------------------------------------------------ evaluate
CASES += _count_cases(
    EV,
    {
        "--episodes": ["0", "-1", "1000000000", "5001"],
        "--repeats": ["0", "-2", "1000000000"],
        "--workers": ["0", "-1", "100000"],
        "--seed": ["-1", BIG_SEED],
        "--mobility": ["0", "2", "nan", "-1"],
        "--movement-noise": ["-1", "nan", "inf"],
        "--latency-ms": ["-20", "30", "nan", "2000"],
        "--camera-hz": ["0", "30", "100", "inf"],
        "--image-size": ["0", "8", "10000"],
        "--categories": ["bogus", ","],
        "--device": ["bogus", "cuda:99", "cpu:x"],
        "--batch-size": ["0", "-1", "257", "100000"],
    },
)
# the planner's options, for agents that have them (still has none: it refuses them)
CASES += _count_cases(
    EV[:2] + ["oracle"] + EV[3:],
    {"--n-samples": ["0", "-1", "1000000000"], "--horizon": ["0", "-1", "51", "100000"]},
)
CASES += _count_cases(EV[:2] + ["ours-full"] + EV[3:], {"--policy-samples": ["-1"]})
CASES += [(EV + ["--n-samples", "5"], ["n_samples applies to", "not still", "drop --n-samples"])]
CASES += [
    (EV[:2] + ["bogus"] + EV[3:], ["bogus"]),
    # an option the agent would ignore is refused, not recorded as if it had mattered
    (EV[:2] + ["oracle"] + EV[3:] + ["--sampler-run", "{missing}"], ["drop --sampler-run"]),
    (EV[:2] + ["oracle"] + EV[3:] + ["--policy-samples", "5"], ["applies to ours-full only"]),
    (EV[:2] + ["ours-uniform"] + EV[3:] + ["--model", "{missing}"], ["applies to modelfree"]),
    (EV[:2] + ["oracle-long"] + EV[3:] + ["--forecaster", "{missing}"], ["drop --forecaster"]),
    (EV + ["--bogus-flag", "1"], ["unrecognized arguments: --bogus-flag"]),
    (EV[:2] + ["ours-uniform"] + EV[3:] + ["--forecaster", "{missing}"], ["{missing}"]),
    (EV[:2] + ["ours-uniform"] + EV[3:] + ["--forecaster", "{file}"], ["{file}"]),
    (EV[:2] + ["ours-uniform"] + EV[3:] + ["--forecaster", "{fc_json}"], ["forecaster.json"]),
    (
        EV[:2] + ["ours-uniform"] + EV[3:] + ["--forecaster", "{fc_nan}"],
        ["forecaster.safetensors", "NaN"],
    ),
    (
        EV[:2] + ["ours-uniform"] + EV[3:] + ["--forecaster", "{fc_other}"],
        ["forecaster.safetensors", "sha256"],
    ),
    (
        EV[:2] + ["ours-uniform"] + EV[3:] + ["--forecaster", "{fc_cut}"],
        ["forecaster.safetensors"],
    ),
    (
        EV[:2] + ["cpp-kf"] + EV[3:] + ["--forecaster", "{cpp_other}"],
        ["forecaster.safetensors", "sha256"],
    ),
    (EV[:2] + ["ours-full"] + EV[3:] + ["--sampler-run", "{missing}"], ["{missing}"]),
    (EV[:2] + ["ours-full"] + EV[3:] + ["--sampler-run", "{sp_json}"], ["sampler.json"]),
    (
        EV[:2] + ["ours-full"] + EV[3:] + ["--sampler-run", "{sp_nan}"],
        ["sampler.safetensors", "NaN"],
    ),
    (
        EV[:2] + ["ours-full"] + EV[3:] + ["--sampler-run", "{sp_other}"],
        ["sampler.safetensors", "sha256"],
    ),
    (EV[:2] + ["modelfree"] + EV[3:] + ["--model", "{missing}"], ["{missing}"]),
    (EV[:2] + ["modelfree"] + EV[3:] + ["--model", "{mf_json}"], ["config.json"]),
    (EV[:2] + ["modelfree"] + EV[3:] + ["--model", "{mf_nan}"], ["policy.safetensors", "NaN"]),
    (
        EV[:2] + ["modelfree"] + EV[3:] + ["--model", "{mf_other}"],
        ["policy.safetensors", "sha256"],
    ),
    (EV + ["--ray-address", "localhost:1"], [flag("--ray-address")]),
    (EV + ["--split", "train"], ["train"]),
]
CASES += _out_cases(["evaluate", "--agent", "still", "--episodes", "1", "--no-progress"])
CASES += [
    (["evaluate", "--agent", "still", "--episodes", "1", "--out", ""], ["--out is empty"]),
    (["generate", "--split", "val", "--episodes", "1", "--out", " "], ["--out is empty"]),
]
# ------------------------------------------------------------------ generate
CASES += _count_cases(
    GEN,
    {
        "--episodes": ["0", "-1", "1000000000", "5001"],
        "--workers": ["0", "-1", "100000"],
        "--seed": ["-1", BIG_SEED],
        "--image-size": ["0", "8", "9999"],
        "--n-samples": ["0", "1000000000"],
        "--horizon": ["0", "51", "100000"],
        "--movement-noise": ["-1", "nan"],
        "--categories": ["bogus"],
        "--min-free-mb": ["-1", "nan"],
        "--camera-offset-deg": ["-1", "nan"],
        "--batch-size": ["0", "257"],
    },
)
CASES += [
    (GEN + ["--table", "{missing}"], ["{missing}"]),
    (GEN + ["--table", "{bad_table}"], ["{bad_table}"]),
    (GEN + ["--policy", "learner", "--forecaster", "{missing}"], ["{missing}"]),
    (GEN + ["--policy", "learner", "--forecaster", "{fc_other}"], ["sha256"]),
    (GEN + ["--forecaster", str(CKPT / "forecaster_cpu")], [flag("--forecaster")]),
    (GEN + ["--policy", "oracle", "--camera-offset-deg", "5"], [flag("--camera-offset-deg")]),
    (GEN + ["--policy", "bogus"], ["bogus"]),
]
CASES += _out_cases(["generate", "--split", "val", "--episodes", "1", "--no-progress"])
# ------------------------------------------------------------------ stats / table / throws
CASES += [
    (["stats", "{missing}"], ["{missing}"]),
    (["stats", "{empty}"], ["{empty}"]),
    (["stats", "{file}"], ["{file}"]),
    (["stats", "{ds_bad}"], ["{ds_bad_shard}"]),
    (["stats", "{ds}", "--out", "{file}"], ["{file}"]),
    (["stats", "{ds}", "--out", "{under}"], ["{under}"]),
    (["stats", "{ds}", "--out", "{ro}"], ["{ro}"]),
    (["export", "--format", "robomimic", "{missing}", "{tmp}/x.hdf5"], ["{missing}"]),
    (["export", "--format", "robomimic", "{empty}", "{tmp}/x.hdf5"], ["{empty}"]),
    (["export", "--format", "lerobot", "{file}", "{tmp}/le"], ["{file}"]),
    (["export", "--format", "robomimic", "{ds_bad}", "{tmp}/x.hdf5"], ["{ds_bad_shard}"]),
    (["export", "--format", "robomimic", "{ds}", "{file}"], ["{file}"]),
    (["export", "--format", "lerobot", "{ds}", "{under}"], ["{under}"]),
    (["export", "--format", "lerobot", "{ds}", "{ro}/le"], ["{ro}"]),
    (["export", "--format", "robomimic", "{ds}", "{ro}/x.hdf5"], ["{ro}"]),
    (["export", "--format", "bogus", "{ds}", "{tmp}/x"], ["bogus"]),
    # no data lost to a wrong path: an output inside the input, or on top of a record
    (
        ["export", "--format", "robomimic", "--overwrite", "{ds}", "{ds_shard}"],
        ["is inside the input DATA", "{ds}"],
    ),
    (["export", "--format", "lerobot", "{ds}", ""], ["OUT is empty"]),
    (["report", "{ds}", "--out", "{tmp}/experiment.json"], ["must end in .md"]),
    (["stats", "{ds_nan}"], ["{ds_nan_shard}"]),
    # --overwrite replaces only what that export writes, never another kind of path
    (["export", "--format", "robomimic", "{ds}", "{empty}", "--overwrite"], ["not a robomimic"]),
    (["export", "--format", "lerobot", "{ds}", "{empty}", "--overwrite"], ["no LeRobot dataset"]),
    (["export", "--format", "lerobot", "{ds}", "{file}", "--overwrite"], ["is a file"]),
    (["export", "--format", "robomimic", "{ds}", "{file}", "--overwrite"], ["not HDF5"]),
    (
        ["export", "--format", "lerobot", "{ds}", "{tmp}/le", "--valid-fraction", "1.5"],
        [flag("--valid-fraction"), "1.5"],
    ),
    (
        ["export", "--format", "lerobot", "{ds}", "{tmp}/le", "--valid-fraction", "nan"],
        [flag("--valid-fraction"), "nan"],
    ),
    (["table", "{missing}"], ["{missing}"]),
    (["table", "{empty}"], ["{empty}"]),
    (["table", "{file}"], ["{file}"]),
    (["table", "{sum_cut}"], ["summary.json"]),
    (["throws", "--out", "{under}/t.parquet"], ["{under}"]),
    (["throws", "--out", "{ro}/t.parquet"], ["{ro}"]),
    (["throws", "--out", "{empty}"], ["{empty}"]),
    (["throws", "--out", "{tmp}/t.csv"], ["t.csv", "must end in .parquet", "t.parquet"]),
    (["throws", "--out", "{tmp}/table"], ["{tmp}/table", "table.parquet"]),
    (["throws", "--out", "{tmp}/t.parquet", "--seed", "-1"], [flag("--seed"), "-1"]),
    (["throws", "--out", "{tmp}/t.parquet", "--seed", BIG_SEED], [flag("--seed"), BIG_SEED]),
    (["demo", "--throws", "1", "--out", "{tmp}/d", "--seed", BIG_SEED], [flag("--seed")]),
    (["scenes", "--render", "{file}"], ["{file}"]),
    (["scenes", "--render", "{under}"], ["{under}"]),
    (["scenes", "--render", "{ro}"], ["{ro}"]),
]
# ------------------------------------------------------------------ train forecaster
CASES += _count_cases(
    TF,
    {
        "--iterations": ["0", "-1"],
        "--batch-size": ["0", "-1", "1000000000"],
        "--lr": ["0", "-1", "nan", "inf"],
        "--val-every": ["0", "-3"],
        "--workers": ["-1", "100000"],
        "--seed": ["-1", BIG_SEED],
        "--image-size": ["0", "8", "10000"],
        "--heads": ["bogus", ","],
    },
)
CASES += [
    (["train", "forecaster", "--data", "{missing}", "--out", "{tmp}/tf"], ["{missing}"]),
    (
        ["train", "forecaster", "--data", "{ds}", "--out", "{ds}/run", "--image-size", "16"],
        ["is inside the input --data"],
    ),
    (
        ["train", "forecaster", "--data", "{ds_nan}", "--out", "{tmp}/tf_nan"],
        ["{ds_nan_shard}"],
    ),
    (["train", "forecaster", "--data", "{file}", "--out", "{tmp}/tf"], ["{file}"]),
    (["train", "forecaster", "--data", "{empty}", "--out", "{tmp}/tf"], ["{empty}"]),
    (TF + ["--val-data", "{missing}"], ["{missing}"]),
    (TF + ["--init", "{missing}"], ["{missing}"]),
    (TF + ["--init", "{fc_json}"], ["forecaster.json"]),
    (TF + ["--ray-address", "localhost:1"], [flag("--ray-address")]),
    (TF + ["--init", "{fc_nan}"], ["NaN", "forecaster.safetensors"]),
    (
        ["train", "forecaster", "--data", "{ds}", "--out", "{run_cfg}"],
        ["train_config.json"],
    ),
    (
        ["train", "forecaster", "--data", "{ds}", "--out", "{run_state}", "--iterations", "2"],
        ["state.pt"],
    ),
]
CASES += _out_cases(["train", "forecaster", "--data", "{ds}"])
# ------------------------------------------------------------------ train sampler
CASES += _count_cases(
    TS,
    {
        "--updates": ["0", "-1"],
        "--episodes-per-update": ["0", "-1"],
        "--workers": ["0", "100000"],
        "--n-samples": ["0", "1000000000"],
        "--horizon": ["0", "51"],
        "--lr": ["0", "nan"],
        "--entropy-weight": ["nan", "-1"],
        "--imitation-weight": ["-1", "nan"],
        "--teacher-samples": ["0", "1000000000"],
        "--val-every": ["0"],
        "--val-episodes": ["0", "1000000000"],
        "--mobility": ["0", "2"],
        "--movement-noise": ["-1"],
        "--categories": ["bogus"],
        "--seed": ["-1", BIG_SEED],
    },
)
CASES += [
    (["train", "sampler", "--forecaster", "{missing}", "--out", "{tmp}/ts"], ["{missing}"]),
    (["train", "sampler", "--forecaster", "{fc_json}", "--out", "{tmp}/ts"], ["forecaster.json"]),
    (["train", "sampler", "--forecaster", "{fc_nan}", "--out", "{tmp}/ts"], ["NaN"]),
    (["train", "sampler", "--forecaster", "{fc_other}", "--out", "{tmp}/ts"], ["sha256"]),
]
CASES += _out_cases(["train", "sampler", "--forecaster", str(CKPT / "forecaster_cpu")])
# ------------------------------------------------------------------ train modelfree
CASES += _count_cases(
    TM,
    {
        "--total-timesteps": ["0", "-1"],
        "--n-envs": ["0", "-1", "100000"],
        "--n-steps": ["0"],
        "--lr": ["0", "nan"],
        "--ent-coef": ["-1", "nan"],
        "--image-size": ["0", "8"],
        "--checkpoint-every": ["0"],
        "--device": ["bogus", "cuda:99"],
        "--seed": ["-1", BIG_SEED],
    },
)
CASES += _out_cases(["train", "modelfree", "--no-progress"])
CASES += [(TM + ["--ray-address", "localhost:1"], [flag("--ray-address")])]
# ------------------------------------------------------------------ evaluate-forecaster
CASES += _count_cases(EF, {"--max-samples": ["0", "-1"]})
CASES += [
    (["evaluate-forecaster", "--run", "{missing}", "--data", "{ds}"], ["{missing}"]),
    (["evaluate-forecaster", "--run", "{fc_json}", "--data", "{ds}"], ["forecaster.json"]),
    (["evaluate-forecaster", "--run", "{fc_nan}", "--data", "{ds}"], ["NaN"]),
    (["evaluate-forecaster", "--run", "{fc_other}", "--data", "{ds}"], ["sha256"]),
    (EF[:3] + ["--data", "{missing}"], ["{missing}"]),
    (EF[:3] + ["--data", "{empty}", "--out", "{tmp}/fe"], ["{empty}"]),
    (EF[:3] + ["--data", "{ds_bad}", "--out", "{tmp}/fe"], ["{ds_bad_shard}"]),
    (EF[:3] + ["--data", "{ds_zero}", "--out", "{tmp}/fe"], ["{ds_zero}", "no episode"]),
    (EF, ["is a shipped checkpoint", "pass --out DIR"]),  # never written into
    (EF + ["--out", str(CKPT / "forecaster_cpu" / "eval")], ["lies in the shipped"]),
]
CASES += _out_cases(EF)
# ------------------------------------------------------------------ experiment
CASES += _count_cases(
    EX,
    {
        "--workers": ["0", "-1", "100000"],
        "--episodes": ["0", "-1", "1000000000"],
        "--image-size": ["0", "8"],
        "--n-samples": ["0", "1000000000"],
        "--seed": ["-1", BIG_SEED],
        "--batch-size": ["0", "257"],
    },
)
CASES += [
    (EX + ["--forecaster", "{missing}"], ["{missing}"]),
    (EX + ["--retrain", "--train-seed", "-1"], [flag("--train-seed"), "-1"]),
    (EX + ["--retrain", "--train-seed", BIG_SEED], [flag("--train-seed"), BIG_SEED]),
    (EX + ["--train-seed", "3"], [flag("--train-seed"), "--retrain"]),
    (EX + ["--published", "{missing}"], [flag("--published"), "--retrain"]),
    (EXM + ["--retrain", "--published", "{missing}"], [flag("--published"), "{missing}"]),
    (EX + ["--cpp", "{missing}"], ["{missing}"]),
    (EX + ["--sampler-run", "{missing}"], ["{missing}"]),
    (EX + ["--model", "{missing}"], ["{missing}"]),
    (EX + ["--forecaster", "{fc_other}"], ["sha256"]),
    (EX + ["--only", "no-such-cell"], ["no-such-cell"]),
    (EX + ["--ray-address", "localhost:1"], [flag("--ray-address")]),
    (["experiment", "bogus", "--out", "{tmp}/ex"], ["bogus"]),
]
CASES += _out_cases(["experiment", "main", "--no-progress"])
# ------------------------------------------------------------------ report
CASES += [
    (["report", "{missing}"], ["{missing}"]),
    (["report", "{empty}"], ["{empty}"]),
    (["report", "{file}"], ["{file}"]),
    (["report", "{exp_cut}"], ["experiment.json"]),
    (["report", "{exp_cell}"], ["summary.json"]),
    (["report", "{exp_cell}", "--preamble", "{missing}"], ["{missing}"]),
    (["report", "{exp_mixed}"], ["config.json", "mix code"]),
    (["report", "{exp_gone}"], ["summary.json", "missing"]),
    (["report", "{res_cut}"], ["index.json"]),
    (["report", "{res_cut}", "--check"], ["index.json"]),
    (["report", "{res_row}", "--check"], ["{res_row_file} row 4: not an episode row"]),
    (["compare", "{missing}", "{empty}"], ["{missing}", "not a run"]),
    (["compare", "{res_row}/experiments/oracle_N10_x3", "{empty}"], ["{res_row_file} row 4"]),
    (["compare", "{ds}"], ["RUN_B", "required"]),
    (["benchmark"], ["needs --agent"]),
    (
        ["benchmark", "--agent", "nope_mod:make", "--out", "{tmp}/b"],
        ["nope_mod", "does not import"],
    ),
    (["benchmark", "--leaderboard", "{missing}", "--out", "{tmp}/l.md"], ["{missing}"]),
    (["benchmark", "--leaderboard", "{empty}", "--out", "{tmp}/l.txt"], ["must end in .md"]),
    (["report", "{exp_cell}", "--check"], ["not a packed results folder"]),
    (["report", "pack", "{empty}"], ["{empty}"]),
    (["report", "pack", "{exp_cut}"], ["experiment.json"]),
    (["report", "pack"], ["RUN"]),
]


def expand(case, p: dict[str, str]) -> tuple[list[str], list[tuple[str, ...]]]:
    argv, needles = case
    argv = [a.format(**p) for a in argv]
    out = []
    for n in needles:
        alts = n if isinstance(n, tuple) else (n,)
        out.append(tuple(a.format(**p) for a in alts))
    return argv, out


def case_id(case) -> str:
    return " ".join(case[0]).replace(str(CKPT), "CKPT")


def classify(code: int | None, err: str, needles) -> str:
    """clear / traceback / accepted / vague."""
    if "Traceback (most recent call last)" in err:
        return "traceback"
    if code == 0:
        return "accepted"
    if code != 2:
        return "traceback"  # crashed otherwise (killed, other exit code)
    last = err.strip().splitlines()[-1] if err.strip() else ""
    if all(any(a in last for a in alts) for alts in needles):
        return "clear"
    return "vague"


def _run_forked(argv: list[str], timeout: float, log: Path) -> tuple[int | None, str]:
    """Run ``vreact.cli.main(argv)`` in a forked child (the imports are the parent's: no
    start-up cost), stderr to ``log``; returns (exit code or None on a timeout, stderr)."""
    import os
    import resource
    import signal
    import time
    import traceback

    pid = os.fork()
    if pid == 0:  # child
        os.setpgid(0, 0)
        code = 1
        try:
            resource.setrlimit(resource.RLIMIT_AS, (16 << 30, 16 << 30))
            fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd, 2)
            os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
            from vreact import cli

            code = cli.main(argv)
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        except BaseException:  # noqa: BLE001
            traceback.print_exc()
            code = 1
        finally:
            sys.stderr.flush()
            os._exit(code)
    t0 = time.time()
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            code = os.waitstatus_to_exitcode(status)
            break
        if time.time() - t0 > timeout:
            os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            code = None
            break
        time.sleep(0.05)
    return code, log.read_text() if log.exists() else ""


def sweep(timeout: float) -> dict:
    import tempfile

    import vreact.cli  # noqa: F401 - imported once, before the forks
    import vreact.data.generate  # noqa: F401
    import vreact.eval.evaluate  # noqa: F401

    tmp = Path(tempfile.mkdtemp(prefix="vreact-sweep-"))
    p = build_fixtures(tmp / "fx")
    counts: dict[str, int] = {}
    rows = []
    for i, case in enumerate(CASES):
        work = tmp / f"case{i}"
        work.mkdir()
        argv, needles = expand(case, {**p, "tmp": str(work)})
        code, err = _run_forked(argv, timeout, tmp / f"err{i}.txt")
        if code is None:
            kind, tail = "accepted", f"still running after {timeout:.0f} s"
        else:
            kind = classify(code, err, needles)
            tail = (err.strip().splitlines() or [""])[-1][:200]
        counts[kind] = counts.get(kind, 0) + 1
        rows.append({"case": case_id(case), "kind": kind, "msg": tail})
        print(f"{kind:9s} {case_id(case)} :: {tail}", flush=True)
    shutil.rmtree(tmp, ignore_errors=True)
    return {"cases": len(CASES), **counts, "rows": rows}


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--timeout", type=float, default=30)
    ap.add_argument("--json", default=None, help="write the rows here")
    a = ap.parse_args()
    res = sweep(a.timeout)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2))
    print(json.dumps({k: v for k, v in res.items() if k != "rows"}))
