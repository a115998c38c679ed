"""The drag filter of ours-long-kf (vreact.agents.drag_filter): it infers the drag rate
from the deceleration it sees and forecasts a draggy object better than a ballistic filter;
outliers are gated; and the agent is registered with its options checked."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.agents.drag_filter import DragKF
from vreact.agents.learned import BallisticKF

DT = 0.02  # s per control step


def _flight(k: float, steps: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """True positions of a throw with linear drag ``k`` (1/s), and noisy measurements."""
    f = DragKF(DT, 0.0, 0.1, 0.0, k, 0.1)
    f.start(np.array([0.0, 0.0, 1.0]), np.array([6.0, 0.5, 4.0]))
    f.x[6] = k
    truth = [f.x[:3].copy()]
    for _ in range(steps):
        f.x = f._step(f.x)
        truth.append(f.x[:3].copy())
    truth = np.array(truth)
    return truth, truth + rng.normal(0.0, 0.05, truth.shape)


def _filter(kf, meas, n: int):
    kf.start(meas[0], np.array([5.0, 0.0, 3.0]))  # a rough first velocity, as the forecaster's
    for z in meas[1:n]:
        kf.predict()
        kf.update(z)
    return kf


@pytest.mark.parametrize("k", [0.0, 0.3, 0.8])
def test_drag_inferred_and_the_rollout_better_than_ballistic(k):
    """Over 20 noisy flights, 0.6 s of measurements, 0.5 s ahead: the drag rate found
    (biased toward the prior where the data say little: a slow drag is hard to see in
    0.6 s), and the forecast far better than ballistic for a draggy object, a little worse
    for a drag-free one."""
    drags, err_drag, err_ball = [], [], []
    n, ahead = 30, 25
    for seed in range(20):
        truth, meas = _flight(k, 60, np.random.default_rng(seed))
        drag = _filter(DragKF(DT, 3.0, 0.05, 11.34, 0.2, 0.4), meas, n)
        ball = _filter(BallisticKF(DT, 3.0, 0.05, 11.34), meas, n)
        want = truth[n + ahead - 1]
        drags.append(drag.drag)
        err_drag.append(np.linalg.norm(drag.rollout(ahead)[-1] - want))
        err_ball.append(np.linalg.norm(ball.rollout(ahead)[-1] - want))
    mean_drag, med_drag, med_ball = np.mean(drags), np.median(err_drag), np.median(err_ball)
    if k > 0:
        assert mean_drag == pytest.approx(k, abs=0.1)
        assert med_drag < med_ball / 2, (med_drag, med_ball)
    else:
        assert mean_drag < 0.2  # from the prior 0.2 toward 0
        assert med_drag < 0.25 and med_ball < 0.15


def test_outliers_gated_and_drag_kept_non_negative():
    rng = np.random.default_rng(1)
    truth, meas = _flight(0.0, 30, rng)
    kf = _filter(DragKF(DT, 3.0, 0.05, 11.34, 0.2, 0.4), meas, 20)
    before = kf.x.copy()
    kf.predict()
    assert not kf.update(meas[20] + np.array([3.0, 0.0, 0.0]))  # a missed detection
    assert kf.gated == 1
    assert np.linalg.norm(kf.position - truth[20]) < 0.2
    assert kf.drag >= 0.0 and not np.array_equal(kf.x, before)


def test_registered_with_its_options_checked():
    from vreact.agents import default_config, registry

    assert "ours-long-kf" in registry.names()
    cfg = default_config("ours-long-kf")
    assert cfg.state_filter == "drag" and cfg.long_head == "none"
    with pytest.raises(ValueError, match="state_filter"):
        cfg.replace(state_filter="magic")
    with pytest.raises(ValueError, match="drag_std"):
        cfg.replace(drag_std=0.0)
