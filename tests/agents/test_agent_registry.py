"""The agent registry: an agent added to the project is one module of vreact.agents.zoo,
and evaluate, experiment cells and the demo take it with nothing else changed."""

from __future__ import annotations

import json
import sys
import textwrap

import pytest

from vreact.agents import default_config, make_agent, registry
from vreact.agents import zoo as zoo_package
from vreact.config import EnvConfig

HOVER = '''
"""hover: climbs to a height and holds it, the camera straight ahead (a test agent)."""

from dataclasses import dataclass

import numpy as np

from vreact.agents.base import Agent
from vreact.agents.options import AgentOptions
from vreact.agents.registry import AgentSpec, register_agent
from vreact.configs.base import arg


@dataclass(frozen=True)
class HoverConfig(AgentOptions):
    climb: float = arg(0.5, "hover: its upward command, a share of the maximum")


class HoverAgent(Agent):
    name = "hover"

    def __init__(self, cfg):
        self.climb = cfg.climb

    def reset(self, obs, info, seed=None):
        pass

    def act(self, obs):
        return np.array([0.0, 0.0, self.climb, 0.0, 0.0], dtype=np.float32)


def build(cfg, env_cfg, loaded=None):
    return HoverAgent(cfg)


register_agent(AgentSpec("hover", "Hover (test)", HoverConfig, f"{__name__}:build"))
'''


@pytest.fixture
def hover(tmp_path, monkeypatch):
    """The zoo with one more module, hover.py, found by the registry's own discovery."""
    extra = tmp_path / "zoo_extra"
    extra.mkdir()
    (extra / "hover.py").write_text(textwrap.dedent(HOVER))
    registry.names()  # the project's agents, registered
    monkeypatch.setattr(zoo_package, "__path__", [*zoo_package.__path__, str(extra)])
    monkeypatch.setattr(registry, "_SPECS", dict(registry._SPECS))
    monkeypatch.setattr(registry, "_loaded", False)  # as in a fresh process: discover the zoo
    assert "hover" in registry.names()
    yield "hover"
    sys.modules.pop(f"{registry.ZOO}.hover", None)


def test_every_list_of_agents_comes_from_the_registry(hover):
    from vreact.agents import AGENT_NAMES
    from vreact.experiments.catalogue import METHOD_LABELS, METHOD_ROLES, NO_N_METHODS

    assert "hover" in AGENT_NAMES
    assert METHOD_LABELS["hover"] == "Hover (test)" and METHOD_ROLES["hover"] == ()
    assert "hover" in NO_N_METHODS  # no planner: one cell whatever the N axis
    assert registry.option_owners()["climb"] == ("hover",)
    assert default_config("hover", climb=0.25).climb == 0.25
    with pytest.raises(ValueError, match="climb applies to hover only, not oracle"):
        default_config("oracle", climb=0.25)
    with pytest.raises(ValueError, match="n_samples applies to .*not hover"):
        default_config("hover", n_samples=10)


def test_an_agent_added_as_one_module_runs_in_evaluate_an_experiment_and_the_demo(hover, tmp_path):
    from vreact.demo import main as demo_main
    from vreact.eval.evaluate import evaluate
    from vreact.experiments.command import main as experiment_main

    s = evaluate(
        "hover",
        default_config("hover", climb=1.0),
        EnvConfig(split="val", image_size=16),
        episodes=2,
        out=tmp_path / "ev",
        progress=False,
    )
    assert s["episodes_done"] == 2
    cfg = json.loads((tmp_path / "ev" / "config.json").read_text())
    assert cfg["agent_config"] == {"seed": 0, "device": "cpu", "climb": 1.0}
    r = experiment_main(
        {
            "name": "main",
            "out": str(tmp_path / "exp"),
            "agents": ["hover"],
            "only": ["hover*"],
            "episodes": 2,
            "image_size": 16,
            "progress": False,
        }
    )
    (cell,) = r["cells"]
    assert cell.startswith("hover") and r["cells"][cell] == "done"
    summary = json.loads((tmp_path / "exp" / cell / "summary.json").read_text())
    assert summary["config"]["agent"] == "hover" and summary["config"]["episodes"] == 2
    demo_main({"out": str(tmp_path / "demo"), "throws": 1, "agents": "hover", "image_size": 16})
    assert "| hover |" in (tmp_path / "demo" / "table.md").read_text()


def test_a_registration_that_clashes_is_refused(hover):
    spec = registry.get("oracle")
    with pytest.raises(ValueError, match="registered twice"):
        registry.register_agent(registry.AgentSpec("oracle", "x", spec.config, "m:f"))
    with pytest.raises(TypeError, match="subclass AgentOptions"):
        registry.AgentSpec("bad", "x", dict, "m:f")


def test_make_agent_builds_the_new_agent_with_its_own_config(hover):
    agent = make_agent("hover", default_config("hover", climb=0.3))
    assert agent.act({})[2] == pytest.approx(0.3)


def test_listing_the_agents_and_evaluates_help_load_no_torch():
    """The zoo imports torch and the world only inside its build functions."""
    import subprocess

    code = (
        "import sys\n"
        "from vreact.agents import registry\n"
        "from vreact.cli import main\n"
        "assert len(registry.names()) >= 11\n"
        "try:\n    main(['evaluate', '--help'])\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in ('torch', 'mujoco') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"
