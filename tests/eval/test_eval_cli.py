"""``vreact evaluate`` and ``vreact table`` end to end through the command line."""

import json

from vreact.cli import main


def test_evaluate_then_table(tmp_path, capsys):
    out = tmp_path / "oracle"
    argv = ["evaluate", "--agent", "oracle", "--split", "val", "--episodes", "2"]
    argv += ["--image-size", "16", "--n-samples", "5", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "oracle on val" in printed and "summary.json" in printed
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["agent"] == "oracle" and cfg["agent_config"]["n_samples"] == 5
    assert cfg["env_config"]["image_size"] == 16 and cfg["episodes"] == 2
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2
    s = json.loads((out / "summary.json").read_text())
    assert s["episodes_done"] == 2 and s["complete"]
    assert main(["table", str(out)]) == 0
    md = capsys.readouterr().out
    assert md.splitlines()[0] == "| method | N=5 |"
    rate = f"{100 * s['success_rate']:.1f} ± 0.0"
    assert md.splitlines()[2] == f"| oracle | {rate} |"
    # the same command again resumes: nothing to run, the same summary
    assert main(argv) == 0
    assert json.loads((out / "summary.json").read_text()) == s


def test_an_option_the_agent_does_not_have_is_refused_and_a_table_takes_it(tmp_path, capsys):
    still = tmp_path / "still"
    argv = ["evaluate", "--agent", "still", "--split", "val", "--episodes", "2"]
    argv += ["--image-size", "16", "--out", str(still), "--no-progress"]
    assert main([*argv, "--n-samples", "5"]) == 2  # still has no planner: N would be a lie
    assert "n_samples applies to" in capsys.readouterr().err and not still.exists()
    assert main(argv) == 0
    assert "n_samples" not in json.loads((still / "config.json").read_text())["agent_config"]
    capsys.readouterr()
    assert main(["table", str(still)]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "| method | no N |"


def test_env_knobs_reach_the_config(tmp_path, capsys):
    out = tmp_path / "knobs"
    argv = ["evaluate", "--agent", "oracle", "--episodes", "1", "--image-size", "16"]
    argv += [
        "--n-samples",
        "10",
        "--camera-mode",
        "fixed",
        "--mobility",
        "0.5",
        "--movement-noise",
        "0.01",
    ]
    argv += ["--categories", "unseen", "--cost", "l2", "--sampler", "discrete"]
    argv += ["--out", str(out), "--no-progress"]
    assert main(argv) == 0
    cfg = json.loads((out / "config.json").read_text())
    env, agent = cfg["env_config"], cfg["agent_config"]
    assert (env["camera_mode"], env["mobility"], env["movement_noise"]) == ("fixed", 0.5, 0.01)
    assert env["categories"] == ["basketball", "bowl", "bread", "candle", "watering_can"]
    assert (agent["cost"], agent["sampler"], cfg["split"]) == ("l2", "discrete", "test")
    rec = json.loads((out / "episodes.jsonl").read_text())
    assert rec["category"] in env["categories"]


def test_cli_errors_exit_2(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["evaluate", "--agent", "nope", "--out", str(out)]) == 2
    assert "vreact evaluate: error: unknown agent 'nope'" in capsys.readouterr().err
    assert main(["evaluate", "--agent", "oracle", "--n-samples", "0", "--out", str(out)]) == 2
    assert "vreact evaluate: error: --n-samples" in capsys.readouterr().err
    assert main(["evaluate", "--agent", "still", "--workers", "0", "--out", str(out)]) == 2
    assert "vreact evaluate: error: --workers" in capsys.readouterr().err
    assert not out.exists()
    assert main(["table", str(out)]) == 2
    assert "vreact table: error:" in capsys.readouterr().err
