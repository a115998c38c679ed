"""Agents from outside (vreact.agents.interface): a factory path or an installed entry point
works with evaluate and demo, sees only the public facts, and a bad factory or a bad action
is a clear error naming the agent, with nothing recorded."""

import json
import textwrap

import pytest

from vreact.agents.interface import PUBLIC_INFO, entry_points
from vreact.agents.options import AgentOptions
from vreact.cli import main as cli
from vreact.config import EnvConfig
from vreact.errors import UsageError
from vreact.eval import evaluate as ev

SPY = """
import json, numpy as np
SEEN = []
class Spy:
    def reset(self, obs, info, seed=None):
        SEEN.append(sorted(info))
    def observe(self, info):
        SEEN.append(sorted(info))
    def act(self, obs):
        return {action}
def make(env_config, seed):
    assert env_config["image_size"] == 16 and isinstance(seed, int)
    return Spy()
def none(env_config, seed):
    return None
def noact(env_config, seed):
    return object()
"""


def module(tmp_path, monkeypatch, name, action="np.zeros(5)"):
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(SPY.format(action=action)))
    monkeypatch.syspath_prepend(str(tmp_path))
    return __import__(name)


def run(agent, out, episodes=2):
    return ev.evaluate(
        agent,
        AgentOptions(seed=0),
        EnvConfig(split="val", image_size=16),
        episodes=episodes,
        out=out,
        progress=False,
        batch_size=1,
    )


def test_a_factory_path_is_evaluated_seeing_only_the_public_facts(tmp_path, monkeypatch):
    spy = module(tmp_path, monkeypatch, "spy_ok")
    s = run("spy_ok:make", tmp_path / "run")
    assert s["episodes_done"] == 2 and s["config"]["agent"] == "spy_ok:make"
    seen = {k for keys in spy.SEEN for k in keys}
    assert seen and seen <= set(PUBLIC_INFO)
    assert not seen & {"throw", "object_position", "category", "caught", "collisions"}


def test_the_example_package_runs_by_its_entry_point_and_its_factory_path(tmp_path, capsys):
    if "servo" not in entry_points():
        pytest.skip("examples/vreact_servo is not installed (make install installs it)")
    a = run("servo", tmp_path / "a")
    b = run("vreact_servo.agent:make_agent", tmp_path / "b")
    strip = ("config", "code_version", "kernels", "versions")
    assert {k: v for k, v in a.items() if k not in strip} == {
        k: v for k, v in b.items() if k not in strip
    }
    args = ["demo", "--out", str(tmp_path / "d"), "--throws", "2", "--image-size", "16"]
    assert cli([*args, "--agents", "servo,still"]) == 0
    assert "| servo |" in (tmp_path / "d" / "table.md").read_text()
    # an experiment's cells: the outside agent beside the experiment's methods
    exp = ["experiment", "main", "--out", str(tmp_path / "e"), "--episodes", "2"]
    exp += ["--image-size", "16", "--no-progress", "--agents", "vreact_servo.agent:make_agent"]
    assert cli([*exp, "--only", "vreact_servo*"]) == 0
    (cell,) = [d for d in (tmp_path / "e").iterdir() if d.name.startswith("vreact_servo")]
    assert cell.name.startswith("vreact_servo-agent-make_agent")  # no N: it has no planner
    summary = json.loads((cell / "summary.json").read_text())
    assert summary["config"]["agent"] == "vreact_servo.agent:make_agent"
    assert summary["config"]["agent_config"] == {"seed": summary["config"]["seed"], "device": "cpu"}
    assert cli([*exp, "--agents", "nope"]) == 2
    assert "--agents: unknown agent 'nope'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "agent, action, match",
    [
        ("nope_mod:make", None, "module 'nope_mod' does not import"),
        ("spy_bad1:missing", None, "has no callable 'missing'"),
        ("spy_bad2:none", None, "returned None, not an agent"),
        ("spy_bad3:noact", None, "which has no reset / act"),
        ("spy_bad4:make", "np.zeros(3)", r"returned an action of shape \(3,\)"),
        ("spy_bad5:make", "np.full(5, np.nan)", "returned a non-finite action"),
    ],
)
def test_a_bad_factory_or_action_is_a_clear_error_and_nothing_is_recorded(
    agent, action, match, tmp_path, monkeypatch
):
    mod = agent.split(":")[0]
    if mod != "nope_mod":
        module(tmp_path, monkeypatch, mod, action or "np.zeros(5)")
    out = tmp_path / "run"
    with pytest.raises(UsageError, match=match):
        run(agent, out)
    assert agent in str(pytest.raises(UsageError, run, agent, out).value)
    journal = out / ev.EPISODES_FILE
    assert not journal.exists() or journal.read_text() == ""
    assert not (out / "summary.json").exists()


def test_the_cli_names_the_agent_in_one_line(tmp_path, monkeypatch, capsys):
    module(tmp_path, monkeypatch, "spy_cli", "np.zeros(2)")
    argv = ["evaluate", "--agent", "spy_cli:make", "--split", "val", "--episodes", "1"]
    assert cli([*argv, "--image-size", "16", "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("vreact evaluate: error: agent 'spy_cli:make' returned an action")
