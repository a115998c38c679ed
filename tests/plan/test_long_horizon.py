"""The long-horizon planner: intercepts, warm start, costs against the catch rule, seeds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vreact.plan.dynamics import DroneModel
from vreact.plan.long_horizon import (
    BASKET_CENTRE,
    FLOOR_Z,
    LongHorizonPlanner,
    LongPlanConfig,
    catchable_steps,
)
from vreact.plan.long_horizon import FUTURE_OFFSETS as FO
from vreact.world.drone import in_basket

MODEL = DroneModel()
DT = MODEL.dt
G = np.array([0.0, 0.0, -9.81])


def ballistic(p0, v0, steps: int, start: int = 1) -> np.ndarray:
    """Object positions at steps start..start+steps-1 of a drag-free throw."""
    k = np.arange(start, start + steps)[:, None] * DT
    return np.asarray(p0) + k * np.asarray(v0) + 0.5 * k**2 * G


def fly(planner: LongHorizonPlanner, traj: np.ndarray, replan: bool = True) -> float:
    """Fly the drone model against object path ``traj`` (positions at steps 1..), replanning
    every step (or executing the first plan open-loop); the smallest catch-box distance."""
    pos, vel = np.zeros(3), np.zeros(3)
    plan = planner.plan(pos, vel, traj)
    best = np.inf
    for k in range(len(traj)):
        if replan and k > 0:
            plan = planner.plan(pos, vel, traj[k:])
        acc = plan.acceleration if replan else plan.sequence[k]
        pos, vel = MODEL.step(pos, vel, acc)
        rel = traj[k] - pos
        best = min(best, float(np.max(np.abs(rel - [0, 0, BASKET_CENTRE]) / [0.14, 0.14, 0.1])))
        if in_basket(rel):
            return best
    return best


@pytest.mark.parametrize("replan", [False, True])
def test_catches_a_ballistic_throw(replan):
    traj = ballistic([2.5, 0.4, 0.5], [-3.0, 0.0, 2.0], 40)
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=40, n_samples=64), seed=0)
    assert fly(planner, traj, replan) < 1.0  # the object's centre entered the basket


def test_catches_a_straight_line_target_far_beyond_the_paper_horizon():
    # constant velocity, passing 1.2 m to the side: no 3-step plan can reach it in time
    k = np.arange(1, 41)[:, None] * DT
    traj = np.array([3.0, 1.2, BASKET_CENTRE]) + k * np.array([-4.0, 0.0, 0.0])
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=40, n_samples=64), seed=1)
    plan = planner.plan(np.zeros(3), np.zeros(3), traj)
    assert plan.cost < 1.0  # the plan itself puts the object inside the catch volume
    assert fly(planner, traj, replan=True) < 1.0


def test_intercept_proposal_k_meets_the_target_at_step_k():
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=30))
    pos, vel = torch.tensor([0.1, -0.2, 0.0]), torch.tensor([0.5, 0.0, -0.3])
    target = torch.as_tensor(ballistic([1.5, 0.3, 0.2], [-1.0, 0.0, 1.0], 30), dtype=torch.float32)
    props = planner.intercepts(pos, vel, target)  # (H, H, 3)
    paths = MODEL.rollout(pos, vel, props)  # the reference closed form
    k = torch.arange(30)
    err = (paths[k, k] - target).norm(dim=1)
    need = (props[k, 0].abs() < MODEL.max_acceleration - 1e-3).all(dim=1)  # not clipped
    assert need[-10:].all() and (err[need] < 1e-4).all()
    assert (err[~need] > 1e-3).all()  # out of reach in those few steps: clipped, a miss
    assert (props[k[:, None] < k[None, :]] == 0).all()  # zero acceleration after step k


def test_rollout_matches_the_drone_model():
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=25))
    gen = torch.Generator().manual_seed(0)
    acts = (torch.rand((7, 25, 3), generator=gen) * 2 - 1) * MODEL.max_acceleration
    pos, vel = torch.tensor([0.3, 0.0, -0.1]), torch.tensor([1.0, -2.0, 0.5])
    assert torch.allclose(planner.rollout(pos, vel, acts), MODEL.rollout(pos, vel, acts), atol=1e-5)


def test_catch_cost_is_below_one_exactly_inside_the_basket():
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=1, cost="catch"))
    rng = np.random.default_rng(0)
    rel = rng.uniform([-0.3, -0.3, -0.1], [0.3, 0.3, 0.45], size=(2000, 3))  # object - drone
    target = torch.zeros(1, 3)  # one step; the "positions" carry the relative offset
    positions = torch.as_tensor(-(rel - [0, 0, BASKET_CENTRE]), dtype=torch.float32)[:, None]
    cost = planner.costs(positions, target, torch.ones(1)).numpy()
    inside = np.array([in_basket(r) for r in rel])
    assert inside.any() and (~inside).any()
    assert ((cost < 1.0) == inside).mean() > 0.995  # float32 at the faces aside


def test_steps_after_the_landing_do_not_count():
    # the object passes through the basket's place only at step 30; catchable: 10 steps
    k = np.arange(1, 41)[:, None]
    traj = np.array([0.0, 0.0, BASKET_CENTRE]) + (k - 30) * np.array([0.0, 0.05, 0.0])
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=40, n_samples=32), seed=0)
    reachable = planner.plan(np.zeros(3), np.zeros(3), traj)
    planner.reset(0)
    cut = planner.plan(np.zeros(3), np.zeros(3), traj, {"catchable": 10})
    assert reachable.cost < 0.5 and cut.cost > 1.0


def test_catchable_steps_stop_at_the_floor():
    traj = ballistic([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 50)
    n = catchable_steps(traj)
    assert traj[n - 1, 2] >= FLOOR_Z + 0.05 > traj[n, 2]
    assert catchable_steps(traj[:5]) == 5


def test_warm_start_is_the_previous_plan_shifted_by_one():
    planner = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=20, n_samples=32), seed=0)
    assert planner.warm_start() is None
    traj = ballistic([2.0, 0.2, 0.4], [-2.0, 0.0, 1.5], 20)
    plan = planner.plan(np.zeros(3), np.zeros(3), traj)
    warm = planner.warm_start().numpy()
    np.testing.assert_allclose(warm[:-1], plan.sequence[1:], atol=1e-6)
    np.testing.assert_allclose(warm[-1], plan.sequence[-1], atol=1e-6)
    # executing the plan's first action, the shifted plan stays as good: the next plan
    # (which scores it among its candidates) is no worse than the first one's tail
    pos, vel = MODEL.step(np.zeros(3), np.zeros(3), plan.acceleration)
    nxt = planner.plan(pos, vel, traj[1:])
    assert nxt.cost <= plan.cost + 1e-4
    planner.reset()
    assert planner.warm_start() is None


def test_same_seed_same_plan():
    traj = ballistic([2.0, -0.5, 0.6], [-2.5, 0.5, 1.0], 45)
    cfg = LongPlanConfig(horizon=45, n_samples=48, iterations=2, cost="sum")  # no exact optimum
    a, b = LongHorizonPlanner(MODEL, cfg, seed=3), LongHorizonPlanner(MODEL, cfg, seed=3)
    pa, pb = a.plan(np.zeros(3), np.zeros(3), traj), b.plan(np.zeros(3), np.zeros(3), traj)
    np.testing.assert_array_equal(pa.sequence, pb.sequence)
    pa2 = a.plan(np.zeros(3), np.ones(3), traj[1:])  # warm-started second decisions too
    pb2 = b.plan(np.zeros(3), np.ones(3), traj[1:])
    np.testing.assert_array_equal(pa2.sequence, pb2.sequence)
    c = LongHorizonPlanner(MODEL, cfg, seed=4)
    c.plan(np.zeros(3), np.zeros(3), traj)
    pc2 = c.plan(np.zeros(3), np.ones(3), traj[1:])
    assert not np.array_equal(pc2.sequence, pa2.sequence)  # the samples do depend on it


@pytest.mark.parametrize(
    "kw", [{"horizon": 0}, {"n_samples": 0}, {"iterations": -1}, {"cost": "l1"}, {"init_std": -1}]
)
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError):
        LongPlanConfig(**kw)


def test_uncertainty_weight_prefers_the_confident_step():
    h = 10
    target = torch.zeros(h, 3)
    pos = torch.full((2, h, 3), 5.0)
    pos[0, 2] = 0.0  # sequence 0 meets the object at step 2, sequence 1 at step 8
    pos[1, 8] = 0.0
    valid = torch.ones(h)
    sigma = torch.linspace(0.05, 0.5, h)
    plain = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=h, cost="catch"))
    c = plain.costs(pos, target, valid, sigma)
    assert float(c[0]) == float(c[1]) == 0.0  # without the weight: a tie
    weighted = LongHorizonPlanner(
        MODEL, LongPlanConfig(horizon=h, cost="catch", uncertainty_weight=2.0)
    )
    c = weighted.costs(pos, target, valid, sigma)
    torch.testing.assert_close(c, 2.0 * sigma[[2, 8]])
    plan = weighted.plan(np.zeros(3), np.zeros(3), np.zeros((h, 3)), {"sigma": sigma.numpy()})
    assert np.isfinite(plan.cost)


def test_futures_prefer_the_sequence_that_covers_the_spread():
    h, s = 10, 0.2  # the forecast's std: 0.2 m at every step, beyond the basket's 0.14 m
    target, valid, sigma = torch.zeros(h, 3), torch.ones(h), torch.full((h,), s)
    pos = torch.full((2, h, 3), 5.0)
    pos[0, 5] = 0.0  # A: at the forecast at step 5, nowhere else
    pos[1, 3:8] = 0.0  # B: sweeps x from -0.2 to +0.2 m through steps 3..7
    pos[1, 3:8, 0] = torch.tensor([-0.2, -0.1, 0.0, 0.1, 0.2])
    plain = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=h, cost="catch"))
    assert plain.costs(pos, target, valid, sigma).tolist() == [0.0, 0.0]  # a tie
    four = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=h, cost="catch", futures=4))
    c = four.costs(pos, target, valid, sigma)
    off = s / 0.14  # the box distance of a future 0.2 m off along x or y
    # A catches the forecast only; B the forecast and the two futures along x
    torch.testing.assert_close(c, torch.tensor([4 * off / 5, 2 * off / 5]))
    # the mean over the forecast and its moved copies, each scored alone
    shifted = [target + torch.tensor(d, dtype=torch.float32) * s for d in ((0, 0, 0),) + FO[:4]]
    alone = torch.stack([plain.costs(pos, t, valid, sigma) for t in shifted]).mean(dim=0)
    torch.testing.assert_close(c, alone)
    # no std (or none given): the forecast alone, as without futures
    torch.testing.assert_close(four.costs(pos, target, valid, torch.zeros(h)), torch.zeros(2))
    assert four.costs(pos, target, valid, None).tolist() == [0.0, 0.0]
    six = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=h, cost="min", futures=6))
    assert six.costs(pos, target, valid, sigma).shape == (2,)
    with pytest.raises(ValueError, match="futures must be one of 0, 4, 6"):
        LongPlanConfig(futures=2)
    with pytest.raises(ValueError, match="future_spread must be a finite number"):
        LongPlanConfig(future_spread=-1.0)


def test_a_future_below_the_lowest_aim_is_kept_there():
    from vreact.plan.long_horizon import MIN_DRONE_Z

    h, s = 4, 0.5
    target = torch.zeros(h, 3)
    target[:, 2] = MIN_DRONE_Z  # the forecast at the lowest drone centre the planner aims at
    pos = target[None].clone()  # a sequence at the forecast at every step
    six = LongHorizonPlanner(MODEL, LongPlanConfig(horizon=h, cost="catch", futures=6))
    c = six.costs(pos, target, torch.ones(h), torch.full((h,), s))
    # +-x, +-y and +z are 0.5 m off; -z is clamped back onto the forecast: caught
    want = (4 * s / 0.14 + s / 0.10 + 0.0) / 7
    torch.testing.assert_close(c, torch.tensor([want]))
