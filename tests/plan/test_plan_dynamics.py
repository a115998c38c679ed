"""The planner's drone model (vreact.plan.dynamics) against the MuJoCo simulator."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vreact.plan.dynamics import DeadReckoning, DroneModel
from vreact.world.drone import MAX_ACCELERATION, MAX_SPEED
from vreact.world.scene import CONTROL_TIMESTEP, KIND_BASKET, KIND_DRONE, N_SUBSTEPS

C_EXACT = (N_SUBSTEPS + 1) / (2 * N_SUBSTEPS)


def _drone_in_contact(world) -> bool:
    """Whether any contact of the current step involves a drone or basket geom."""
    d, kinds = world.data, world.scene.geom_kind
    drone = (KIND_DRONE, KIND_BASKET)
    return any(
        kinds[a] in drone or kinds[b] in drone
        for a, b in zip(d.contact.geom1.tolist(), d.contact.geom2.tolist(), strict=True)
    )


def _fly(world, throw, accelerations, model):
    """Drive the simulated drone and a dead reckoning with the same commands; returns
    (true positions, true velocities, estimated positions, estimated velocities), (K, 3)."""
    world.reset(throw)
    dr = DeadReckoning(model)
    out = ([], [], [], [])
    for a in accelerations:
        world.step(np.asarray(a, dtype=np.float64))
        dr.update(a)
        assert not _drone_in_contact(world), "test set-up: the drone must fly free"
        now = (world.drone_position(), world.drone_velocity(), dr.pos, dr.vel)
        for lst, v in zip(out, now, strict=True):
            lst.append(np.array(v))
    return tuple(np.array(v) for v in out)


CONSTANT = np.tile([3.0, -2.0, 1.5], (8, 1))
RANDOM = np.random.default_rng(7).uniform(-5.0, 5.0, (10, 3))


@pytest.mark.parametrize("accs", [CONSTANT, RANDOM], ids=["constant", "random"])
def test_exact_model_reproduces_simulator(world, base_throw, accs):
    p_true, v_true, p_est, v_est = _fly(world, base_throw, accs, DroneModel())
    assert np.linalg.norm(p_true[-1]) > 0.01  # the drone really moved
    np.testing.assert_allclose(p_est, p_true, rtol=0, atol=1e-6)
    np.testing.assert_allclose(v_est, v_true, rtol=0, atol=1e-6)


@pytest.mark.parametrize("accs", [CONSTANT, RANDOM], ids=["constant", "random"])
def test_euler_model_misses_the_c_a_dt2_term(world, base_throw, accs):
    p_true, v_true, p_est, v_est = _fly(world, base_throw, accs, DroneModel(position_model="euler"))
    # velocities agree; positions differ by sum_k c * a_k * dt^2 with c = (n + 1) / (2 n)
    np.testing.assert_allclose(v_est, v_true, rtol=0, atol=1e-9)
    expected = C_EXACT * CONTROL_TIMESTEP**2 * np.cumsum(accs, axis=0)
    np.testing.assert_allclose(p_true - p_est, expected, rtol=0, atol=1e-9)
    assert np.abs(p_true - p_est).max() > 1e-4  # much larger than the exact model's error


def test_c_per_position_model():
    assert DroneModel().position_model == "exact"
    assert DroneModel().c == pytest.approx(0.55)
    assert DroneModel(position_model="euler").c == 0.0
    assert DroneModel().dt == CONTROL_TIMESTEP


def test_step_formula():
    m = DroneModel()
    pos, vel, acc = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -0.5]), np.array([4, -3, 2.0])
    p, v = m.step(pos, vel, acc)
    dt = m.dt
    np.testing.assert_allclose(p, pos + vel * dt + 0.55 * acc * dt**2, atol=1e-15)
    np.testing.assert_allclose(v, vel + acc * dt, atol=1e-15)


@pytest.mark.parametrize("mobility", [1.0, 0.4])
def test_clip_to_max_acceleration_scaled_by_mobility(mobility):
    m = DroneModel.for_mobility(mobility)
    amax = MAX_ACCELERATION * mobility
    assert m.max_acceleration == pytest.approx(amax)
    np.testing.assert_array_equal(m.clip(np.array([100.0, -100.0, 3.0])), [amax, -amax, 3.0])
    pos, vel = np.zeros(3), np.array([0.5, 0.0, -0.5])
    p1, v1 = m.step(pos, vel, np.array([1e3, -1e3, 2.0]))
    p2, v2 = m.step(pos, vel, np.array([amax, -amax, 2.0]))
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_allclose(v1 - vel, np.array([amax, -amax, 2.0]) * m.dt)
    dr = DeadReckoning(m)
    dr.update(np.array([-50.0, 50.0, 0.0]))
    np.testing.assert_array_equal(dr.acc, [-amax, amax, 0.0])


def test_for_mobility_keeps_position_model():
    m = DroneModel.for_mobility(0.5, position_model="euler")
    assert m.position_model == "euler" and m.c == 0.0
    assert m.max_acceleration == pytest.approx(12.5)
    assert m.max_speed == MAX_SPEED


def test_speed_cap():
    m = DroneModel()
    vel = np.array([30.0, 26.0, 0.0])  # 39.7 m/s, then pushed past the cap diagonally
    acc = np.array([25.0, 25.0, 0.0])
    p, v = m.step(np.zeros(3), vel, acc)
    assert np.linalg.norm(v) == pytest.approx(MAX_SPEED)
    uncapped = vel + acc * m.dt
    np.testing.assert_allclose(v / np.linalg.norm(v), uncapped / np.linalg.norm(uncapped))
    # below the cap nothing is rescaled
    _, v_slow = m.step(np.zeros(3), np.array([10.0, 0.0, 0.0]), acc)
    np.testing.assert_allclose(v_slow, [10.5, 0.5, 0.0])


def test_dead_reckoning_reset():
    dr = DeadReckoning(DroneModel())
    dr.update(np.array([5.0, 0.0, 0.0]))
    assert dr.pos[0] > 0 and dr.vel[0] > 0
    dr.reset()
    np.testing.assert_array_equal(np.r_[dr.pos, dr.vel, dr.acc], np.zeros(9))
    start = np.array([1.0, 2.0, 3.0])
    dr.reset(pos=start, vel=[0.5, 0.0, 0.0])
    start[0] = 99.0  # the estimate holds a copy
    np.testing.assert_array_equal(dr.pos, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(dr.vel, [0.5, 0.0, 0.0])


@pytest.mark.parametrize("position_model", ["exact", "euler"])
def test_rollout_equals_sequential_steps(position_model):
    m = DroneModel.for_mobility(0.8, position_model)
    rng = np.random.default_rng(3)
    n, h = 16, 7
    actions = rng.uniform(-m.max_acceleration, m.max_acceleration, (n, h, 3))
    pos, vel = rng.normal(0, 1, 3), rng.uniform(-3, 3, 3)  # speeds stay far below the cap
    got = m.rollout(torch.tensor(pos), torch.tensor(vel), torch.tensor(actions)).numpy()
    assert got.shape == (n, h, 3)
    want = np.empty((n, h, 3))
    for i in range(n):
        p, v = pos, vel
        for k in range(h):
            p, v = m.step(p, v, actions[i, k])
            want[i, k] = p
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)
