"""The command line: subcommands run their job and bad input exits with a clear error."""

import json

import vreact
from vreact.cli import main
from vreact.task.calibrate import calibrate


def test_objects_prints_every_category(capsys):
    assert main(["objects"]) == 0
    out = capsys.readouterr().out
    assert "basketball" in out and "watering_can" in out
    assert (
        len([line for line in out.splitlines() if line and line[0].isalpha()]) == 21
    )  # header + 20


def test_calibrate_shares_sum_to_one_and_are_reproducible(tmp_path):
    a = calibrate("val", throws=12, seed=3, progress=False)
    b = calibrate("val", throws=12, seed=3, progress=False)
    assert a == b
    assert abs(sum(a["difficulty_share"].values()) - 1.0) < 1e-9
    assert abs(sum(a["termination_share"].values()) - 1.0) < 1e-9
    assert main(["calibrate", "--split", "val", "--throws", "4", "--out", str(tmp_path)]) == 0
    saved = json.loads((tmp_path / "calibration.json").read_text())
    assert saved["throws"] == 4 and saved["split"] == "val"


def test_demo_writes_videos_lines_and_a_table(tmp_path, capsys):
    args = ["demo", "--out", str(tmp_path), "--throws", "2", "--image-size", "32"]
    assert main([*args, "--agents", "oracle,still", "--n-samples", "100"]) == 0
    recs = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert [r["agent"] for r in recs] == ["oracle", "oracle", "still", "still"]
    for rec in recs:
        assert rec["termination_reason"] in {"floor", "rest", "timeout", "caught"}
    # a video of one catch and one miss per agent (when there is one), named by outcome
    for name in ("oracle", "still"):
        mine = [r for r in recs if r["agent"] == name]
        with_video = [r for r in mine if "video" in r]
        outcomes = {bool(r["caught"]) for r in mine}
        assert len(with_video) == len(outcomes)
        for rec in with_video:
            video = tmp_path / rec["video"].split("/")[-1]
            assert video.exists() and video.stat().st_size > 1000
            assert ("_catch_" in video.name) == bool(rec["caught"])
    out = capsys.readouterr().out
    assert "| oracle |" in out and "| still | 0/2 | 0% |" in out
    # the table in DIR/table.md too, by each throw's free-flight difficulty (one per throw)
    table = (tmp_path / "table.md").read_text()
    assert table in out and "easy (per throw)" in table
    by_throw = {}
    for r in recs:
        by_throw.setdefault(r["throw"], set()).add(r["throw_difficulty"])
    assert all(len(v) == 1 for v in by_throw.values())
    # real time: one frame per 50 Hz control step
    import imageio.v3 as iio

    from vreact.world.scene import CONTROL_TIMESTEP

    video = tmp_path / next(r for r in recs if "video" in r)["video"].split("/")[-1]
    assert iio.immeta(video)["fps"] == 1 / CONTROL_TIMESTEP == 50


def test_bad_split_is_a_clear_error(capsys):
    import pytest

    with pytest.raises(SystemExit):  # argparse rejects it with the allowed choices
        main(["calibrate", "--split", "nope"])
    assert "invalid choice" in capsys.readouterr().err


def test_experiment_and_report_commands_are_registered():
    from vreact.cli import build_parser

    p = build_parser()
    args = p.parse_args(["experiment", "main", "--out", "D", "--only", "oracle_N10_x3"])
    assert args.name == "main" and args.only == ["oracle_N10_x3"]
    args = p.parse_args(["report", "D", "--out", "docs/results.md"])
    assert args.dir == ["D"] and args.out == "docs/results.md"
    assert p.parse_args(["report", "A", "B"]).dir == ["A", "B"]


def test_the_top_level_starts_without_importing_any_job(tmp_path):
    """`vreact --help` / `--version` build no subcommand: no torch, no mujoco, on a core
    install too."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from vreact.cli import main\n"
        "for argv in (['--help'], ['--version']):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit as e:\n"
        "        assert e.code == 0, e.code\n"
        "heavy = sorted(m for m in ('torch', 'mujoco', 'matplotlib', 'h5py', 'vreact.agents')"
        " if m in sys.modules)\n"
        "print('HEAVY', heavy)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "HEAVY []" in r.stdout
    assert f"vreact {vreact.__version__}" in r.stdout and "evaluate-forecaster" in r.stdout
    assert "``" not in r.stdout  # no RST markup in the help


def test_each_commands_one_line_help_is_its_config_docs():
    from vreact import cli

    assert set(cli.SUMMARY) == set(cli.ORDER)
    for name, (refs, _, opts) in cli.COMMANDS.items():
        first, _ = cli._docs(cli._load(refs[0]))
        assert cli.SUMMARY[name] == opts.get("help", first), name
    assert cli.SUMMARY["train"] == cli.TRAIN_HELP


def test_a_closed_pipe_ends_quietly():
    import subprocess
    import sys

    r = subprocess.run(
        f"{sys.executable} -m vreact.cli objects | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.stdout.startswith("category") and r.stderr == ""


def test_ctrl_c_exits_130_with_one_line_and_how_to_resume(monkeypatch, capsys):
    from vreact import cli

    def interrupted(cfg):
        raise KeyboardInterrupt

    monkeypatch.setitem(
        cli.COMMANDS, "evaluate", (cli.COMMANDS["evaluate"][0], "vreact.cli:_stub", {})
    )
    monkeypatch.setattr(cli, "_stub", interrupted, raising=False)
    assert cli.main(["evaluate", "--agent", "still", "--out", "x"]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "vreact evaluate: interrupted; rerun the same command to resume"
    monkeypatch.setitem(
        cli.COMMANDS, "objects", (cli.COMMANDS["objects"][0], "vreact.cli:_stub", {})
    )
    assert cli.main(["objects"]) == 130
    assert capsys.readouterr().err.strip() == "vreact objects: interrupted"


def test_q_keeps_the_results_and_drops_the_messages_anywhere_on_the_line(tmp_path, capsys):
    from vreact.log import set_verbosity

    args = ["calibrate", "--split", "val", "--throws", "2", "--out", str(tmp_path / "c")]
    try:
        assert main(args) == 0
        out = capsys.readouterr().out
        assert "collisions" in out and "wrote " in out
        for argv in (["-q", *args], [*args, "-q"], [*args, "--quiet"]):
            assert main(argv) == 0
            out = capsys.readouterr().out
            assert "collisions" in out and "wrote " not in out  # the result, no chatter
        assert main([*args, "-v"]) == 0 and "wrote " in capsys.readouterr().out
    finally:
        set_verbosity(0)


def test_a_closed_pipe_under_the_messages_is_not_swallowed_by_logging(monkeypatch):
    import sys

    from vreact.log import note

    class Closed:
        def write(self, s):
            raise BrokenPipeError

        def flush(self):
            pass

    monkeypatch.setattr(sys, "stdout", Closed())
    try:
        note("x")
    except BrokenPipeError:
        pass  # reaches vreact.cli.main, which ends quietly
    else:
        raise AssertionError("the handler swallowed the closed pipe")
