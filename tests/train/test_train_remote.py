"""vreact.train.remote: a training's progress bar as lines Ray can forward; the process
backend runs the training here, a Ray address without the ray backend is refused."""

import io

import pytest
from tqdm import tqdm

from vreact.errors import UsageError
from vreact.train import remote


def test_the_bar_becomes_a_line_per_interval_and_its_last_state():
    out = io.StringIO()
    stream = remote._BarLines(out)
    for _ in tqdm(range(100), file=stream, mininterval=0, desc="train", ascii=True):
        pass
    stream.write("a warning\n")
    lines = out.getvalue().splitlines()
    # the first draw, then (within BAR_EVERY_S) only the closed bar's state; no \r
    assert len(lines) == 3 and "\r" not in out.getvalue()
    assert "0/100" in lines[0] and "100/100" in lines[1] and lines[2] == "a warning"


def test_process_runs_here_and_an_address_needs_the_ray_backend():
    assert remote.run_training(lambda x: x + 1, (1,)) == 2
    with pytest.raises(UsageError, match="--backend ray"):
        remote.run_training(lambda: None, (), "process", "127.0.0.1:1")
