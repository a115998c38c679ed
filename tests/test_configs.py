"""The job configs (vreact.configs): the presets as data, configs from plain dicts or
dataclasses, the command line generated from the fields (no default repeated there), and
the frame size read from a model's checkpoint."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from vreact.configs import PRESET_NAMES, from_dict, preset_values
from vreact.errors import UsageError


def test_every_job_has_both_presets_and_paper_is_300px_mobilenet():
    from vreact.configs.presets import JOBS

    for job, table in JOBS.items():
        assert set(table) == set(PRESET_NAMES), job
    assert preset_values("forecaster", "paper")["image_size"] == 300
    assert preset_values("forecaster", "paper")["backbone"] == "mobilenet_v2"
    assert preset_values("modelfree", "paper")["backbone"] == "mobilenet_v2"
    assert preset_values("experiment", "paper")["image_size"] == 300
    with pytest.raises(UsageError, match="gpu-huge"):
        preset_values("forecaster", "gpu-huge")


def test_preset_values_are_a_copy():
    preset_values("experiment", "cpu")["retrain_options"]["forecaster"]["x"] = 1
    assert preset_values("experiment", "cpu")["retrain_options"]["forecaster"] == {}


def test_trainers_read_the_presets_and_explicit_values_win():
    from vreact.modelfree.policy import ModelFreeConfig
    from vreact.train.forecaster import TrainConfig
    from vreact.train.sampler import SamplerTrainConfig

    paper = TrainConfig.for_preset("paper", data="d", out="o", iterations=5)
    assert (paper.image_size, paper.backbone, paper.optimizer) == (300, "mobilenet_v2", "sgd")
    assert paper.iterations == 5
    cpu = TrainConfig.for_preset("cpu", data="d", out="o")
    assert (cpu.frame, cpu.iterations, cpu.image_size) == ("ray", 4000, 64)
    s = SamplerTrainConfig.for_preset("paper", forecaster="f", out="o", workers=1)
    assert (s.lr, s.entropy_weight, s.workers) == (1e-4, 0.5, 1)
    m = ModelFreeConfig.for_preset("paper", out="o", n_envs=1)
    assert (m.image_size, m.backbone, m.learning_rate, m.n_envs) == (300, "mobilenet_v2", 7e-4, 1)


def test_from_dict_refuses_unknown_keys_naming_the_allowed_ones():
    from vreact.eval.configs import EvaluateConfig

    with pytest.raises(UsageError) as e:
        from_dict(EvaluateConfig, {"agent": "still", "out": "o", "episode": 3}, "evaluate")
    assert "episode" in str(e.value) and "'episodes'" in str(e.value)
    with pytest.raises(UsageError, match="--agent"):
        from_dict(EvaluateConfig, {"out": "o"}, "evaluate")
    c = from_dict(EvaluateConfig, {"agent": "still", "out": "o", "seed": None}, "evaluate")
    assert c.seed == 0 and from_dict(EvaluateConfig, c, "evaluate") is c


def _specs():
    from vreact.cli import COMMANDS, TRAIN

    return {**COMMANDS, **{f"train {k}": v for k, v in TRAIN.items()}}


@pytest.mark.parametrize("command", sorted(_specs()))
def test_every_main_refuses_an_unknown_key_naming_the_allowed_ones(command, tmp_path):
    from vreact.cli import _load

    refs, main_ref, _ = _specs()[command]
    allowed = [f.name for f in dataclasses.fields(_load(refs[0]))]
    with pytest.raises(ValueError, match="bogus_key") as e:
        _load(main_ref)({"out": str(tmp_path / "x"), "bogus_key": 1})
    assert all(repr(k) in str(e.value) for k in allowed if k != "preset"), str(e.value)


def test_every_subcommand_has_a_help_page():
    from vreact.cli import build_parser

    for command in _specs():
        with pytest.raises(SystemExit) as e:
            build_parser().parse_args([*command.split(), "--help"])
        assert e.value.code == 0


def test_main_takes_the_dataclass_or_a_dict_alike(tmp_path):
    import json

    from vreact.eval import evaluate
    from vreact.eval.configs import EvaluateConfig

    kw = dict(agent="random", episodes=2, split="val", progress=False)
    a = evaluate.main(EvaluateConfig(out=str(tmp_path / "a"), **kw))
    b = evaluate.main({"out": str(tmp_path / "b"), **kw})
    assert a["successes"] == b["successes"] and a["episodes_done"] == 2

    def rows(d):
        return [json.loads(x) for x in (tmp_path / d / "episodes.jsonl").read_text().splitlines()]

    assert rows("a") == rows("b")


def _actions(parser: argparse.ArgumentParser):
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sp in a.choices.values():
                yield from _actions(sp)
        elif not isinstance(a, argparse._HelpAction):
            yield a


def test_the_command_line_repeats_no_default():
    """Every option's default is its field's: the parser leaves options out (SUPPRESS)."""
    from vreact.cli import build_parser

    acts = list(_actions(build_parser()))
    assert len(acts) > 100
    loose = [a for a in acts if a.option_strings and not a.required]
    assert all(a.default is argparse.SUPPRESS for a in loose), [
        a.dest for a in loose if a.default is not argparse.SUPPRESS
    ]


def test_every_config_field_offered_has_help_and_a_flag_spelled_from_its_name():
    from vreact.cli import build_parser
    from vreact.eval.configs import EvaluateConfig

    flags = {s for a in _actions(build_parser()) for s in a.option_strings}
    for f in dataclasses.fields(EvaluateConfig):
        if f.metadata["cli"]:
            assert (f.metadata["flag"] or "--" + f.name.replace("_", "-")) in flags
    assert {"--lr", "--no-progress", "--sampler-run", "--ray-address"} <= flags
    assert "--image-size" in flags  # evaluate, generate, demo, train forecaster / modelfree


def test_the_frame_size_comes_from_the_checkpoint(tmp_path):
    from vreact.agents.models import image_size_for, model_runs
    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    fc = tmp_path / "fc"
    save_forecaster(Forecaster(ForecasterConfig(image_size=48)), fc)
    runs = model_runs("ours-uniform", forecaster=fc)
    assert runs == {"forecaster": fc}
    assert image_size_for(None, runs) == 48 and image_size_for(48, runs) == 48
    with pytest.raises(UsageError, match="--image-size 64 conflicts .* 48 px"):
        image_size_for(64, runs)
    assert model_runs("oracle") == {} and image_size_for(32, {}) == 32
    assert image_size_for(None, {"forecaster": tmp_path / "missing"}) is None  # loader says
