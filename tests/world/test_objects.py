"""The 20 throwable categories: the physical table, aliases and the compiled bodies."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from vreact.world import objects
from vreact.world.objects import (
    CATEGORIES,
    CATEGORY_NAMES,
    get_category,
    restitution_to_dampratio,
)
from vreact.world.scene import load_scene

# REFERENCE.md masses (kg), keyed by the names the paper uses
REFERENCE_MASSES = {
    "Cup": 0.4,
    "Toaster": 1.0,
    "Bowl": 0.47,
    "WateringCan": 1.0,
    "Book": 0.5,
    "SaltShaker": 0.4,
    "GlassBottle": 0.2,
    "Vase": 1.0,
    "Statue": 1.0,
    "SoapBottle": 0.4,
    "ToiletPaper": 0.2,
    "AlarmClock": 0.8,
    "Bread": 0.7,
    "Newspaper": 0.2,
    "TissueBox": 0.35,
    "Basketball": 0.6,
    "Apple": 0.2,
    "Mug": 1.0,
    "Lettuce": 0.47,
    "Candle": 0.2,
}


def test_there_are_exactly_the_twenty_reference_categories():
    assert len(CATEGORIES) == 20
    assert len(CATEGORY_NAMES) == 20
    assert set(CATEGORY_NAMES) == set(CATEGORIES)
    assert {get_category(n).name for n in REFERENCE_MASSES} == set(CATEGORY_NAMES)


@pytest.mark.parametrize("paper_name, mass", sorted(REFERENCE_MASSES.items()))
def test_table_mass_matches_reference(paper_name, mass):
    assert get_category(paper_name).mass == pytest.approx(mass, abs=1e-12)


@pytest.mark.parametrize("scene", [0, 27])
def test_compiled_body_mass_equals_table_mass(scene):
    sm = load_scene(scene)
    for paper_name, mass in REFERENCE_MASSES.items():
        name = get_category(paper_name).name
        body = sm.model.body(f"obj_{name}")
        assert body.mass[0] == pytest.approx(mass, abs=1e-9), name
        assert sm.objects[name].body == body.id
        # the inertia stays physical after rescaling to the table mass
        assert np.all(sm.model.body_inertia[body.id] > 0), name


def test_compiled_contacts_use_the_category_restitution_and_priority():
    sm = load_scene(0)
    m = sm.model
    for name, h in sm.objects.items():
        cat = CATEGORIES[name]
        collidable = h.geoms[h.contype > 0]
        assert len(collidable) >= 1, f"{name} has no collidable geom"
        np.testing.assert_allclose(m.geom_solref[collidable, 0], objects.CONTACT_TIMECONST)
        np.testing.assert_allclose(
            m.geom_solref[collidable, 1], restitution_to_dampratio(cat.restitution)
        )
        assert np.all(m.geom_priority[collidable] == 1), name
        np.testing.assert_allclose(m.geom_friction[collidable, 0], cat.friction)


def test_compiled_shapes_roughly_match_the_declared_sizes():
    sm = load_scene(0)
    m = sm.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for name, h in sm.objects.items():
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g in h.geoms:
            rot = d.geom_xmat[g].reshape(3, 3)
            centre = d.geom_xpos[g] + rot @ m.geom_aabb[g, :3]
            half = np.abs(rot) @ m.geom_aabb[g, 3:]
            lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
        np.testing.assert_allclose(hi - lo, CATEGORIES[name].size, rtol=0.25, err_msg=name)


@pytest.mark.parametrize(
    "alias",
    [
        "GlassBottle",
        "glass bottle",
        "glass_bottle",
        "  Glass_Bottle ",
        "glassbottle",
        "GLASS BOTTLE",
    ],
)
def test_get_category_aliases(alias):
    assert get_category(alias) is CATEGORIES["glass_bottle"]


def test_get_category_alias_for_every_paper_name():
    for paper_name in REFERENCE_MASSES:
        spaced = "".join(" " + c.lower() if c.isupper() else c for c in paper_name).strip()
        assert get_category(paper_name) is get_category(spaced)


def test_unknown_category_lists_allowed_names():
    with pytest.raises(ValueError) as exc:
        get_category("frisbee")
    msg = str(exc.value)
    assert "frisbee" in msg
    for name in CATEGORY_NAMES:
        assert name in msg


def test_restitution_to_dampratio_is_monotone_decreasing():
    es = np.linspace(0.01, 0.99, 99)
    zetas = np.array([restitution_to_dampratio(e) for e in es])
    assert np.all(np.diff(zetas) < 0)
    assert np.all((zetas > 0) & (zetas < 1))
    # the more a category bounces, the less its contact is damped
    by_e = sorted(CATEGORIES.values(), key=lambda c: c.restitution)
    z = [restitution_to_dampratio(c.restitution) for c in by_e]
    assert all(a >= b for a, b in zip(z, z[1:], strict=False))


@pytest.mark.parametrize("e", [0.05, 0.3, 0.8])
def test_restitution_to_dampratio_inverts_the_oscillator_formula(e):
    zeta = restitution_to_dampratio(e)
    assert math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)) == pytest.approx(e, rel=1e-9)


def test_restitution_to_dampratio_clamps_the_extremes():
    assert restitution_to_dampratio(0.0) == restitution_to_dampratio(-1.0)
    assert restitution_to_dampratio(1.0) == restitution_to_dampratio(5.0)
    assert (
        0
        < restitution_to_dampratio(1.0)
        < restitution_to_dampratio(0.5)
        < restitution_to_dampratio(0.0)
        < 1
    )


def test_physical_parameters_are_in_range():
    for c in CATEGORIES.values():
        assert 0 <= c.restitution < 1, c.name
        assert c.friction > 0 and c.drag >= 0 and c.angular_drag >= 0, c.name
        assert all(s > 0 for s in c.size), c.name
    # the bounciest and the deadest objects are the ones one expects
    assert max(CATEGORIES.values(), key=lambda c: c.restitution).name == "basketball"
    assert min(CATEGORIES.values(), key=lambda c: c.restitution).name == "newspaper"
