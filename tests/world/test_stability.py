"""Contacts never inject energy: every object stays below a physical speed bound."""

import numpy as np
import pytest

from vreact.task.throws import FORCE_RANGE, sample_throw
from vreact.world.launcher import LAUNCH_IMPULSE_DURATION
from vreact.world.mujoco_world import MujocoWorld
from vreact.world.objects import CATEGORY_NAMES, get_category


@pytest.fixture(scope="module")
def world():
    w = MujocoWorld()
    yield w
    w.close()


@pytest.mark.parametrize("category", CATEGORY_NAMES)
def test_no_energy_gain_on_contact(world, category):
    rng = np.random.default_rng(123)
    mass = get_category(category).mass
    v_launch = FORCE_RANGE[1] * LAUNCH_IMPULSE_DURATION / mass
    # launch speed plus free fall from the ceiling (3 m) bounds any physical speed
    bound = np.hypot(v_launch, np.sqrt(2 * 9.81 * 3.0)) + 0.5
    for _ in range(3):
        world.reset(sample_throw(rng, "test", categories=[category]))
        for _ in range(48):
            world.step(np.zeros(3))
            assert np.linalg.norm(world.object_velocity()) < bound
