"""Every bad command-line input (the table in badinput.py, over every subcommand) exits 2
with one line that names the offending value, flag or file, and no traceback."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import badinput  # noqa: E402

from vreact import cli  # noqa: E402


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    return badinput.build_fixtures(tmp_path_factory.mktemp("bad") / "fx")


def test_the_table_covers_every_subcommand_with_at_least_150_cases():
    assert len(badinput.CASES) >= 150
    commands = {c[0][0] if c[0][0] != "train" else " ".join(c[0][:2]) for c in badinput.CASES}
    parser_commands = set(cli.build_parser()._subparsers._group_actions[0].choices)
    parser_commands -= {"train", "objects"}  # objects takes no input
    parser_commands |= {"train forecaster", "train sampler", "train modelfree"}
    assert parser_commands <= commands, parser_commands - commands


@pytest.mark.parametrize("case", badinput.CASES, ids=badinput.case_id)
def test_bad_input_is_a_clear_error(case, fixtures, tmp_path, capsys):
    argv, needles = badinput.expand(case, {**fixtures, "tmp": str(tmp_path)})
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own errors
        code = e.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert "error:" in last
    for alts in needles:
        assert any(a in last for a in alts), (alts, last)


@pytest.mark.parametrize(
    "name", ["exp_cut", "exp_cell", "empty", "exp_mixed", "exp_gone", "res_cut"]
)
def test_report_on_damaged_or_empty_input_writes_no_page(name, fixtures, tmp_path, capsys):
    out = tmp_path / "results.md"
    assert cli.main(["report", fixtures[name], "--out", str(out)]) == 2
    assert not out.exists()
    assert not (tmp_path / "figures").exists()


def test_an_os_error_on_a_named_path_is_exit_2_naming_it(monkeypatch, tmp_path, capsys):
    from vreact.task import scenes

    def boom(cfg):
        raise PermissionError(13, "Permission denied", str(tmp_path / "x.png"))

    monkeypatch.setattr(scenes, "main", boom)
    assert cli.main(["scenes"]) == 2
    err = capsys.readouterr().err
    assert "vreact scenes: error:" in err and str(tmp_path / "x.png") in err
    assert "Traceback" not in err
