"""The [sea.waves] section (issue 33, parts 2 and 8): its defaults, the depths it states, and
each bad value refused with the key named (the CLI's side, nothing written, is in
tests/cli/test_waves_cli.py)."""

import math

import pytest

from lfmujoco import geometry
from lfmujoco.batching import group_by_structure, structure_key
from lfmujoco.scenario import MAX_WAVE_COMPONENTS, ScenarioError, load_scenario
from lfmujoco.scenario.environment import GAMMA_RANGE, SCENE_SEABED_Z

WAVES = {"hs_m": 2.0, "tp_s": 8.0, "mission_depth_m": 20.0}


def _waves(**over):
    """The nominal scenario with [sea.waves] of ``WAVES`` and ``over``."""
    return load_scenario("nominal").replace(**{"sea.waves": {**WAVES, **over}})


def test_the_defaults_and_the_depths():
    w = _waves().sea.waves
    assert (w.spectrum, w.gamma, w.heading_deg, w.spreading_s, w.components) == ("jonswap", 3.3, 0.0, None, 64)
    assert w.surface_z == 20.0  # the still surface 20 m above world z = 0
    assert w.water_depth == 40.0  # default: down to the scene's seabed at z = -20 m
    assert w.peak_frequency == pytest.approx(2 * math.pi / 8.0)
    assert _waves(water_depth_m=55.0).sea.waves.water_depth == 55.0


def test_the_seabed_constant_is_the_scenes():
    assert SCENE_SEABED_Z == geometry.SEABED_Z


def test_the_waves_scenario_and_its_variants():
    sc = load_scenario("waves")
    runs = sc.variants()
    assert [v.label for v in runs] == ["head", "astern", "beam"]
    assert [v.sea.waves.heading_deg for v in runs] == [180.0, 0.0, 90.0]
    for v in runs:
        w = v.sea.waves
        assert (w.hs_m, w.tp_s, w.mission_depth_m, w.water_depth, w.components) == (2.0, 8.0, 20.0, 40.0, 64)
        assert v.current == (-0.2, 0.0, 0.0)  # current's mission
    assert len(group_by_structure(runs)) == 1  # the headings are per run: one batch


def test_presence_and_the_component_count_are_shared_the_rest_per_run():
    base = _waves()
    assert structure_key(base) != structure_key(load_scenario("nominal").replace(**{"sea": {}}))
    assert structure_key(base) != structure_key(_waves(components=32))
    for key, value in (("hs_m", 3.0), ("tp_s", 10.0), ("heading_deg", 90.0), ("spreading_s", 4.0),
                       ("mission_depth_m", 10.0), ("gamma", 1.0), ("spectrum", "pierson-moskowitz")):
        over = {key: value}
        if key == "gamma":
            over["spectrum"] = "jonswap"
        if key == "spectrum":
            over["gamma"] = 1.0
        assert structure_key(_waves(**over)) == structure_key(base), key


BAD = [
    ({"hs_m": 0.0}, "sea.waves.hs_m", "greater than 0"),
    ({"hs_m": -1.0}, "sea.waves.hs_m", "greater than 0"),
    ({"hs_m": float("nan")}, "sea.waves.hs_m", "finite"),
    ({"hs_m": float("inf")}, "sea.waves.hs_m", "finite"),
    ({"tp_s": 0.0}, "sea.waves.tp_s", "greater than 0"),
    ({"tp_s": -8.0}, "sea.waves.tp_s", "greater than 0"),
    ({"gamma": 0.5}, "sea.waves.gamma", "greater than or equal to 1"),
    ({"gamma": 7.5}, "sea.waves.gamma", "less than or equal to 7"),
    ({"spreading_s": -1.0}, "sea.waves.spreading_s", "greater than or equal to 0"),
    ({"components": 0}, "sea.waves.components", "greater than or equal to 1"),
    ({"components": MAX_WAVE_COMPONENTS + 1}, "sea.waves.components", f"less than or equal to {MAX_WAVE_COMPONENTS}"),
    ({"water_depth_m": 20.0}, "water_depth_m (20 m) must be greater than mission_depth_m (20 m)", None),
    ({"water_depth_m": 5.0}, "water_depth_m (5 m) must be greater than mission_depth_m (20 m)", None),
    ({"water_depth_m": 30.0}, "water_depth_m (30 m) must be at least mission_depth_m + 20 = 40 m", None),
    ({"mission_depth_m": 0.0}, "sea.waves.mission_depth_m", "greater than 0"),
    ({"mission_depth_m": -5.0}, "sea.waves.mission_depth_m", "greater than 0"),
    ({"spectrum": "bretschneider"}, "sea.waves.spectrum", "jonswap"),
    ({"spectrum": "pierson-moskowitz", "gamma": 3.3}, "gamma (3.3) applies to spectrum = 'jonswap' only", None),
    ({"hs_m": None}, "sea.waves.hs_m", None),
    ({"wave_height": 2.0}, "sea.waves.wave_height", None),
]


@pytest.mark.parametrize("over, key, why", BAD, ids=[str(b[0]) for b in BAD])
def test_bad_values_are_refused_naming_the_key(over, key, why):
    raw = {**WAVES, **over}
    raw = {k: v for k, v in raw.items() if v is not None}
    with pytest.raises(ScenarioError) as err:
        load_scenario("nominal").replace(**{"sea.waves": raw})
    msg = str(err.value)
    assert key in msg
    if why is not None:
        assert why in msg


def test_the_required_keys():
    for key in ("hs_m", "tp_s", "mission_depth_m"):
        raw = {k: v for k, v in WAVES.items() if k != key}
        with pytest.raises(ScenarioError, match=f"sea.waves.{key}"):
            load_scenario("nominal").replace(**{"sea.waves": raw})


def test_gammas_range_is_dnvs():
    assert GAMMA_RANGE == (1.0, 7.0)
    assert _waves(gamma=1.0).sea.waves.gamma == 1.0 and _waves(gamma=7.0).sea.waves.gamma == 7.0
    assert _waves(spectrum="pierson-moskowitz").sea.waves.spectrum == "pierson-moskowitz"
    assert _waves(components=MAX_WAVE_COMPONENTS).sea.waves.components == MAX_WAVE_COMPONENTS
