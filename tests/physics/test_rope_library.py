"""The rope library (lfmujoco.ropes), the cable a scenario's [cables] table makes
(lfmujoco.cables.rope_of) and its working load limit.

The library's numbers are checked against hand calculations from NREL MoorPy's
coefficients (MoorProps_default.yaml), written out here digit by digit: MBL = MBL_d2 d^2 +
MBL_d3 d^3, EA = EA_MBL x MBL (wire: EA_d2 d^2), EAd = EAd_MBL x MBL, mass = mass_d2 d^2.
"""

import math

import pytest

from lfmujoco.cables import rope_of
from lfmujoco.params import CABLE, Cable
from lfmujoco.ropes import MATERIALS, dynamic_EA, rope_properties
from lfmujoco.scenario import load_scenario

# (material, d m) -> (MBL N, EA N, EAd N or None, mass kg/m), by hand from the coefficients
HAND = {
    # polyester: MBL 308e6 d^2; EA 14 MBL; EAd 11.6 MBL; 679 d^2
    ("polyester", 0.012): (308e6 * 1.44e-4, 14 * 44352.0, 11.6 * 44352.0, 679 * 1.44e-4),  # 44.352 kN
    ("polyester", 0.1): (3.08e6, 43.12e6, 35.728e6, 6.79),
    # nylon: MBL 230e6 d^3 + 207e6 d^2 = 397.44 + 29808 N at 12 mm; EA 5 MBL; EAd 2.08 MBL; 585 d^2
    ("nylon", 0.012): (30205.44, 151027.2, 62827.3152, 0.08424),
    ("nylon", 0.1): (2.3e6, 11.5e6, 4.784e6, 5.85),
    # HMPE: MBL 651e6 d^3 + 580e6 d^2 = 1124.928 + 83520 N at 12 mm; EA 56 MBL; EAd 59 MBL; 496 d^2
    ("hmpe", 0.012): (84644.928, 4740115.968, 4994050.752, 0.071424),
    ("hmpe", 0.1): (6.451e6, 361.256e6, 380.609e6, 4.96),
    # wire: MBL 1022e6 d^2; EA 97.1e9 d^2; no dynamic EA; 5293 d^2
    ("wire", 0.012): (147168.0, 13.9824e6, None, 0.762192),
    ("wire", 0.1): (10.22e6, 971e6, None, 52.93),
}


@pytest.mark.parametrize("material,d", sorted(HAND))
def test_each_materials_numbers_are_the_hand_calculation_from_moorpys_coefficients(material, d):
    mbl, EA, EAd, mass = HAND[(material, d)]
    p = rope_properties(material, d)
    assert p.mbl_N == pytest.approx(mbl, rel=1e-12)
    assert p.EA_N == pytest.approx(EA, rel=1e-12)
    assert p.mass_per_m == pytest.approx(mass, rel=1e-12)
    if EAd is None:
        assert p.EA_dynamic_N is None and dynamic_EA(material, d, 1e3) is None
    else:
        assert p.EA_dynamic_N == pytest.approx(EAd, rel=1e-12)


def test_the_dynamic_stiffness_grows_with_the_mean_tension_by_moorpys_slope():
    # polyester, 100 mm, 100 kN mean load: 11.6 x 3.08 MN + 40 x 100 kN = 39.728 MN
    assert dynamic_EA("polyester", 0.1, 1e5) == pytest.approx(39.728e6, rel=1e-12)
    assert dynamic_EA("nylon", 0.1, 0.0) == pytest.approx(4.784e6, rel=1e-12)


def test_the_library_holds_the_four_materials_of_the_issue():
    assert sorted(MATERIALS) == ["hmpe", "nylon", "polyester", "wire"]


@pytest.mark.parametrize("material,d,named", [("kevlar", 0.012, "material"), ("nylon", 0.0, "diameter_m"),
                                              ("nylon", -0.01, "diameter_m"), ("nylon", math.nan, "diameter_m")])
def test_the_library_refuses_an_unknown_material_and_a_diameter_not_above_zero(material, d, named):
    with pytest.raises(ValueError, match=named):
        rope_properties(material, d)
    if named == "material":
        with pytest.raises(ValueError, match="hmpe.*nylon.*polyester.*wire"):
            rope_properties(material, d)


def test_the_default_rope_is_the_projects_rope_unchanged():
    # 12 mm polyester: MBL 22.6 kN [The Engineering ToolBox], EA = 20 x MBL = 452 kN, WLL = 22.6 / 5 kN
    for rope in (CABLE, rope_of(load_scenario("current")), rope_of(load_scenario("nominal"))):
        assert rope.material is None and rope.soft_element is False
        assert rope.EA_N == 452000.0 and rope.mbl_N == 22600.0 and rope.safety_factor == 5.0
        assert rope.wll_N == 4520.0
        assert rope.EA_dynamic_N is None
        assert rope.mass_per_m == pytest.approx(679 * 0.012**2, rel=1e-12)
    assert rope_of(load_scenario("current")) == CABLE


@pytest.mark.parametrize("sf", [1.0, 5.0, 7.5])
def test_the_working_load_limit_is_the_breaking_load_over_the_safety_factor(sf):
    rope = rope_of(load_scenario("current", {"cables.material": "nylon", "cables.safety_factor": sf}))
    assert rope.wll_N == pytest.approx(30205.44 / sf, rel=1e-12)
    assert rope_of(load_scenario("current", {"cables.safety_factor": sf})).wll_N == pytest.approx(22600.0 / sf)


def test_a_material_gives_the_cable_its_numbers_and_a_set_EA_overrides_its_stiffness_only():
    rope = rope_of(load_scenario("current", {"cables.material": "hmpe", "cables.diameter_m": 0.01}))
    mbl = 651e6 * 1e-6 + 580e6 * 1e-4  # N, 58.651 kN
    assert rope.material == "hmpe" and rope.diameter_m == 0.01
    assert rope.mbl_N == pytest.approx(mbl, rel=1e-12) and rope.EA_N == pytest.approx(56 * mbl, rel=1e-12)
    assert rope.EA_dynamic_N == pytest.approx(59 * mbl, rel=1e-12)
    assert rope.mass_per_m == pytest.approx(496 * 1e-4, rel=1e-12)
    over = rope_of(load_scenario("current", {"cables.material": "hmpe", "cables.diameter_m": 0.01,
                                             "cables.EA_N": 2.0e5}))
    assert over.EA_N == 2.0e5 and over.mbl_N == rope.mbl_N and over.mass_per_m == rope.mass_per_m
    # the user's EA_N even where it equals the default's number: set is set
    same = rope_of(load_scenario("current", {"cables.material": "nylon", "cables.EA_N": CABLE.EA_N}))
    assert same.EA_N == CABLE.EA_N


def test_the_soft_element_keys_reach_the_cable():
    rope = rope_of(load_scenario("current", {"cables.soft_element": {"stiffness_N_per_m": 2000.0,
                                                                     "stroke_m": 0.05}}))
    assert rope.soft_element and rope.soft_stiffness_N_per_m == 2000.0 and rope.soft_stroke_m == 0.05
    assert rope.bottoming_tension_N == pytest.approx(100.0)
    assert rope.EA_N == CABLE.EA_N  # the rope itself unchanged


def test_the_force_stretch_law_of_rope_and_soft_element_in_series():
    # k_r = 452 kN / 3 m = 150.667 kN/m, k_s = 2 kN/m, s = 50 mm: k = k_r k_s / (k_r + k_s) = 1973.80 N/m
    # up to T_b = k_s s = 100 N, reached at x_b = s (k_r + k_s) / k_r = 50.664 mm; then k_r
    c = Cable(soft_stiffness_N_per_m=2000.0, soft_stroke_m=0.05)
    k_r = 452e3 / 3.0
    k = 1.0 / (1.0 / k_r + 1.0 / 2000.0)
    x_b = 0.05 + 100.0 / k_r  # the element's stroke plus the rope's own stretch at 100 N
    assert c.axial_stiffness(3.0) == pytest.approx(k, rel=1e-12)
    assert c.axial_stiffness(3.0, 99.9) == pytest.approx(k, rel=1e-12)
    assert c.axial_stiffness(3.0, 100.1) == pytest.approx(k_r, rel=1e-12)
    assert c.bottoming_stretch(3.0) == pytest.approx(x_b, rel=1e-12)
    assert c.stretch(50.0, 3.0) == pytest.approx(50.0 / k, rel=1e-12)
    assert c.stretch(300.0, 3.0) == pytest.approx(x_b + 200.0 / k_r, rel=1e-12)
    assert c.stretch(-5.0, 3.0) == 0.0
    for t in (10.0, 100.0, 250.0):
        assert c.tension(c.stretch(t, 3.0), 3.0) == pytest.approx(t, rel=1e-12)
    assert c.tension(-0.01, 3.0) == 0.0
    # without the element: EA / L alone
    assert CABLE.axial_stiffness(3.0, 1e4) == pytest.approx(k_r) and CABLE.stretch(452.0, 3.0) == pytest.approx(3e-3)


@pytest.mark.parametrize("kwargs,named", [
    ({"soft_stiffness_N_per_m": 100.0}, "soft_stroke_m"),
    ({"soft_stiffness_N_per_m": 0.0, "soft_stroke_m": 0.1}, "Cable.soft_stiffness_N_per_m"),
    ({"soft_stiffness_N_per_m": 10.0, "soft_stroke_m": -0.1}, "Cable.soft_stroke_m"),
    ({"safety_factor": 0.9}, "Cable.safety_factor"),
    ({"mbl_N": 0.0}, "Cable.mbl_N"),
    ({"material": "kevlar"}, "Cable.material"),
    ({"EA_dynamic_N": -1.0}, "Cable.EA_dynamic_N"),
])
def test_a_cable_with_bad_rope_numbers_is_refused_by_name(kwargs, named):
    with pytest.raises(ValueError, match=named):
        Cable(**kwargs)
