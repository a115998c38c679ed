"""Frame strips: an evaluated episode replays exactly into a PNG of a few frames."""

import json

import imageio.v2 as imageio
import pytest

from vreact.eval.evaluate import main as evaluate
from vreact.report.strips import RENDER_SIZE, STRIP_FRAMES, pick_episode, replay_strip


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    out = tmp_path_factory.mktemp("cell") / "oracle"
    evaluate(
        {
            "agent": "oracle",
            "episodes": 6,
            "image_size": 16,
            "n_samples": 100,
            "out": str(out),
            "progress": False,
        }
    )
    return out


def test_replays_a_catch_and_a_miss_into_strips(cell, tmp_path):
    rows = [json.loads(x) for x in (cell / "episodes.jsonl").read_text().splitlines()]
    outcomes = {bool(r["caught"]) for r in rows}
    for caught in outcomes:
        got = replay_strip(cell, caught, tmp_path / f"{caught}.png")
        want = pick_episode(cell, caught)
        assert got["episode"] == want["episode"] and got["category"] == want["category"]
        img = imageio.imread(got["path"])
        assert img.shape[0] == RENDER_SIZE[1]
        assert img.shape[1] > STRIP_FRAMES * RENDER_SIZE[0]  # 5 x (third-person + ego)
    for caught in {True, False} - outcomes:
        assert replay_strip(cell, caught, tmp_path / "none.png") is None


def test_a_replay_that_does_not_reproduce_is_refused(cell, tmp_path):
    rows = [json.loads(x) for x in (cell / "episodes.jsonl").read_text().splitlines()]
    first = min(rows, key=lambda r: r["episode"])
    forged = tmp_path / "forged"
    forged.mkdir()
    (forged / "config.json").write_text((cell / "config.json").read_text())
    (forged / "episodes.jsonl").write_text(
        json.dumps({**first, "caught": not first["caught"], "episode": -1}) + "\n"
    )
    with pytest.raises(RuntimeError, match="replaying episode -1"):
        replay_strip(forged, not first["caught"], tmp_path / "x.png")


def test_a_cell_from_before_policy_samples_replays_with_the_policy_drawing_all_n():
    from vreact.agents import check_options
    from vreact.report.strips import recorded_agent_config

    old = {"agent": "ours-full", "agent_config": {"n_samples": 1000, "horizon": 3}}
    assert recorded_agent_config(old).policy_samples == 0  # all N: the code of the time
    new = {"agent": "ours-full", "agent_config": {"n_samples": 1000, "policy_samples": None}}
    assert recorded_agent_config(new).policy_samples is None  # as recorded
    # another agent's old record gets no option it would refuse, so it still replays
    oracle = {"agent": "oracle", "agent_config": {"n_samples": 1000, "horizon": 3}}
    check_options("oracle", recorded_agent_config(oracle))


def test_recorded_model_paths_are_found_again_after_the_tree_moved(tmp_path):
    from vreact.agents import CHECKPOINTS
    from vreact.report.strips import recorded_agent_config, relocate

    gone = "/nowhere/old_tree/checkpoints/forecaster_cpu"
    assert relocate(gone) == str(CHECKPOINTS / "forecaster_cpu")
    exp = tmp_path / "exp"
    (exp / "models" / "default" / "forecaster").mkdir(parents=True)
    moved = "/nowhere/exp/models/default/forecaster"
    cell = exp / "ours-full_N1000"  # a cell's config.json is in OUT/<cell>
    assert relocate(moved, cell) == str(exp / "models" / "default" / "forecaster")
    assert relocate("/nowhere/else/run") == "/nowhere/else/run"  # nothing to anchor on
    here = str(tmp_path)
    assert relocate(here) == here  # an existing path stays
    cfg = {"agent": "ours-full", "agent_config": {"forecaster": gone, "sampler_run": moved}}
    ac = recorded_agent_config(cfg, cell)
    assert ac.forecaster == str(CHECKPOINTS / "forecaster_cpu")
    assert ac.sampler_run == str(exp / "models" / "default" / "forecaster")
    # records that travel: checkpoints/NAME and paths relative to the cell's directory
    cfg = {"agent": "ours-uniform", "agent_config": {"forecaster": "checkpoints/forecaster_cpu"}}
    ac = recorded_agent_config(cfg, cell)
    assert ac.forecaster == str(CHECKPOINTS / "forecaster_cpu")
    cfg = {"agent": "modelfree", "agent_config": {"model": "../models/default/forecaster"}}
    ac = recorded_agent_config(cfg, cell)
    assert ac.model == str(cell / "../models/default/forecaster")
