"""The sampling MPC (vreact.plan.mpc) against a brute-force numpy evaluation of its cost."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vreact.plan.dynamics import DroneModel
from vreact.plan.mpc import MPC
from vreact.plan.samplers import PlanContext, make_sampler

OFFSET = 0.17


def _brute_costs(model, pos, vel, forecast, actions, cost, height_offset):
    """Documented cost of each of the N sequences in ``actions`` (H, 3, N), float64: the sum
    over the H steps of the distance between the drone after each step and the forecast
    lowered by ``height_offset``."""
    target = np.array(forecast, dtype=np.float64)
    target[:, 2] -= height_offset
    n = actions.shape[2]
    total = np.zeros(n)
    for i in range(n):
        p, v = np.array(pos, dtype=np.float64), np.array(vel, dtype=np.float64)
        for k in range(actions.shape[0]):
            a = actions[k, :, i].astype(np.float64)
            p = p + v * model.dt + model.c * a * model.dt**2  # no clip/cap: actions in the box
            v = v + a * model.dt
            d = p - target[k]
            total[i] += np.abs(d).sum() if cost == "l1" else np.linalg.norm(d)
    return total


def _mpc(n=500, h=3, cost="l1", seed=0, sampler="uniform", model=None, offset=OFFSET):
    model = model or DroneModel()
    s = make_sampler(sampler, model.max_acceleration, seed=seed)
    return MPC(model, s, n, h, cost, offset)


@pytest.mark.parametrize("cost", ["l1", "l2"])
@pytest.mark.parametrize("position_model", ["exact", "euler"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_best_matches_brute_force(cost, position_model, seed):
    rng = np.random.default_rng(seed)
    h, n = 4, 400
    model = DroneModel(position_model=position_model)
    mpc = _mpc(n, h, cost, model=model)
    pos = rng.normal(0, 0.3, 3).astype(np.float32)
    vel = rng.normal(0, 1.0, 3).astype(np.float32)
    forecast = (rng.normal(0, 0.3, (h, 3)) + [0.3, 0.1, 0.2]).astype(np.float32)
    actions = rng.uniform(-25, 25, (h, 3, n)).astype(np.float32)
    got_cost, got = mpc._best(
        torch.tensor(pos), torch.tensor(vel), torch.tensor(forecast), torch.tensor(actions)
    )
    brute = _brute_costs(model, pos, vel, forecast, actions, cost, OFFSET)
    assert got == int(np.argmin(brute))
    assert got_cost == pytest.approx(brute.min(), rel=1e-5, abs=1e-6)


def test_best_finds_a_planted_perfect_sequence():
    model = DroneModel()
    h, n = 3, 200
    rng = np.random.default_rng(4)
    actions = rng.uniform(-25, 25, (h, 3, n))
    planted = np.array([[20.0, -5.0, 3.0], [10.0, 0.0, -8.0], [-4.0, 7.0, 1.0]])
    actions[:, :, 137] = planted
    # the forecast is exactly where the planted sequence takes the drone (plus the offset)
    p, v, fc = np.zeros(3), np.array([0.5, 0.0, 0.0]), []
    for a in planted:
        p, v = model.step(p, v, a)
        fc.append(p + [0.0, 0.0, OFFSET])
    mpc = _mpc(n, h, "l2")
    cost, best = mpc._best(
        torch.zeros(3, dtype=torch.float64),
        torch.tensor([0.5, 0.0, 0.0], dtype=torch.float64),
        torch.tensor(np.array(fc)),
        torch.tensor(actions),
    )
    assert best == 137
    assert cost == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("cost", ["l1", "l2"])
def test_plan_is_consistent_and_inside_the_box(cost):
    model = DroneModel.for_mobility(0.6)
    mpc = _mpc(1000, 5, cost, seed=3, model=model)
    fc = np.array([[0.4, -0.2, 0.5]] * 5)
    vel = np.array([0.2, 0.1, -0.3])
    plan = mpc.plan(np.zeros(3), vel, fc)
    amax = model.max_acceleration
    assert plan.acceleration.shape == (3,)
    assert plan.sequence.shape == (5, 3) and plan.positions.shape == (5, 3)
    assert np.all(np.abs(plan.sequence) <= amax + 1e-5)
    np.testing.assert_array_equal(plan.acceleration, plan.sequence[0])
    # the positions are the rollout of the chosen sequence, the cost is its documented cost
    p, v = np.zeros(3), vel
    for k in range(5):
        p, v = model.step(p, v, plan.sequence[k])
        np.testing.assert_allclose(plan.positions[k], p, atol=1e-5)
    brute = _brute_costs(model, np.zeros(3), vel, fc, plan.sequence[:, :, None], cost, OFFSET)
    assert plan.cost == pytest.approx(brute[0], rel=1e-4)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_far_forecast_pulls_the_first_action_towards_it(axis, sign):
    target = np.zeros(3)
    target[axis] = 5.0 * sign
    target[2] += OFFSET
    plan = _mpc(1000, 3).plan(np.zeros(3), np.zeros(3), np.tile(target, (3, 1)))
    assert sign * plan.acceleration[axis] > 0.5 * 25.0


def test_forecast_shorter_than_horizon_is_padded_longer_is_cut():
    fc = np.array([[1.0, 0.5, 0.3], [1.2, 0.4, 0.2]])
    padded = np.array([[1.0, 0.5, 0.3], [1.2, 0.4, 0.2], [1.2, 0.4, 0.2], [1.2, 0.4, 0.2]])
    longer = np.concatenate([padded, [[-9.0, -9.0, -9.0]] * 3])
    plans = [_mpc(300, 4, seed=9).plan(np.zeros(3), np.zeros(3), f) for f in (fc, padded, longer)]
    for p in plans[1:]:
        np.testing.assert_array_equal(p.sequence, plans[0].sequence)
        assert p.cost == plans[0].cost


def test_single_sample_returns_the_sampled_sequence():
    h = 4
    mpc = _mpc(1, h, seed=11)
    plan = mpc.plan(np.zeros(3), np.zeros(3), np.ones((h, 3)))
    ref = make_sampler("uniform", 25.0, seed=11)
    ctx = PlanContext(torch.zeros(3), torch.zeros(3), torch.ones(h, 3))
    expected = ref.sample(1, h, ctx)[:, :, 0].numpy().astype(np.float64)
    np.testing.assert_array_equal(plan.sequence, expected)
    np.testing.assert_array_equal(plan.acceleration, expected[0])


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"n_samples": 0}, "0"),
        ({"n_samples": -3}, "-3"),
        ({"horizon": 0}, "horizon"),
        ({"cost": "l3"}, "l3"),
    ],
)
def test_bad_arguments_raise(kw, needle):
    args = {"n_samples": 10, "horizon": 3, "cost": "l1"} | kw
    model = DroneModel()
    with pytest.raises(ValueError, match=needle):
        MPC(model, make_sampler("uniform", 25.0), **args)


def test_plans_reproducible_per_seed():
    fc = np.array([[0.6, 0.3, 0.4], [0.5, 0.3, 0.3], [0.4, 0.3, 0.2]])
    vel = np.array([0.0, 0.2, 0.0])
    a = _mpc(200, 3, seed=3).plan(np.zeros(3), vel, fc)
    b = _mpc(200, 3, seed=3).plan(np.zeros(3), vel, fc)
    c = _mpc(200, 3, seed=4).plan(np.zeros(3), vel, fc)
    np.testing.assert_array_equal(a.sequence, b.sequence)
    assert a.cost == b.cost
    assert not np.array_equal(a.acceleration, c.acceleration)


def test_successive_plans_draw_fresh_samples():
    mpc = _mpc(1, 3, seed=0)
    fc = np.zeros((3, 3))
    a = mpc.plan(np.zeros(3), np.zeros(3), fc).sequence
    b = mpc.plan(np.zeros(3), np.zeros(3), fc).sequence
    assert not np.array_equal(a, b)
    mpc.sampler.seed(0)
    np.testing.assert_array_equal(mpc.plan(np.zeros(3), np.zeros(3), fc).sequence, a)


def test_discrete_sampler_plan_is_one_of_its_sequences():
    h, n = 3, 1000
    mpc = _mpc(n, h, sampler="discrete", seed=0)
    target = np.tile([5.0, 0.0, OFFSET], (h, 1))
    plan = mpc.plan(np.zeros(3), np.zeros(3), target)
    assert plan.sequence.shape == (h, 3)
    assert plan.positions.shape == (h, 3)
    levels = np.linspace(-25.0, 25.0, 21)
    assert np.isin(np.round(plan.sequence, 4), np.round(levels, 4)).all()
    # with 1000 candidates towards +x the best pushes hard along +x
    assert plan.acceleration[0] >= levels[-3] - 1e-4
