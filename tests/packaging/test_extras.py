"""The env installs without the `train` extra; commands that need a missing extra say which.

The run without the extra is simulated in a subprocess whose import system refuses the
extra's modules, as if they were not installed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from vreact.errors import MissingExtraError
from vreact.extras import EXTRA_OF, extras_required, missing_extra

BLOCK = """
import importlib.abc, sys
BLOCKED = {blocked!r}
class _Missing(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, _Missing())
"""


def _run_without(blocked: set[str], body: str) -> subprocess.CompletedProcess:
    code = BLOCK.format(blocked=sorted(blocked)) + textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


TRAIN = {m for m, e in EXTRA_OF.items() if e == "train"}


def test_env_runs_without_the_train_extra_and_never_imports_torch():
    r = _run_without(
        TRAIN | {"ray"},
        """
        import json, sys
        import gymnasium as gym
        import vreact
        env = gym.make("vreact/DroneCatch-v0", image_size=32)
        obs, _ = env.reset(seed=0)
        obs, *_ = env.step(env.action_space.sample())
        heavy = sorted(m for m in sys.modules if m.split(".")[0] in
                       {"torch", "torchvision", "stable_baselines3", "h5py", "matplotlib"})
        print(json.dumps({"shape": list(obs["frames"].shape), "heavy": heavy}))
        """,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.splitlines()[-1])
    assert out == {"shape": [9, 32, 32], "heavy": []}


def test_a_command_that_needs_the_train_extra_names_it(tmp_path):
    r = _run_without(
        TRAIN,
        f"""
        import sys
        from vreact.cli import main
        assert main(["objects"]) == 0  # needs nothing beyond the core
        sys.exit(main(["demo", "--throws", "1", "--agents", "oracle",
                       "--out", {str(tmp_path / "demo")!r}]))
        """,
    )
    assert r.returncode == 2, r.stderr
    assert "pip install 'vreact[train]'" in r.stderr
    assert "Traceback" not in r.stderr


def test_only_modules_of_an_extra_are_translated():
    with pytest.raises(MissingExtraError, match=r"vreact\[ray\]"):
        with extras_required("vreact evaluate --backend ray"):
            raise ModuleNotFoundError("No module named 'ray.util'", name="ray.util")
    # a module no extra provides is a bug (or a broken install): it keeps its traceback
    assert missing_extra(ModuleNotFoundError("x", name="vreact.nope")) is None
    with pytest.raises(ModuleNotFoundError):
        with extras_required():
            raise ModuleNotFoundError("No module named 'yaml'", name="yaml")
