"""Cables: taut at 45 deg under a hanging load, they only ever pull, and their lengths
come from the team's geometry (paper Sec. 5: hulls 4.24 m apart, Table 2, cables at
45 deg to a payload below their midpoint: 2.12 m across and 2.12 m down)."""

import math

import numpy as np
import pytest

from lfmujoco.params import Cable, Payload
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import build_scene, scene_for
from lfmujoco.sim import Simulation
from lfmujoco.team import TeamError, team_geometry

SPACING = 4.24  # m, Table 2
HALF = SPACING / 2  # 2.12 m
DESIGN_LENGTH = HALF * math.sqrt(2)  # 2.998 m at 45 deg
G, RHO = 9.807, 1025.0  # m/s^2, kg/m^3 [Mo15]


def _hold(sim, poses, seconds):
    """Step while holding the hulls still at ``poses`` (hull -> (x, y)); return the
    tension log (steps, n_hulls), read each step with the hulls back in place at rest."""
    log = []
    for _ in range(int(round(seconds / sim.timestep))):
        for hull, (x, y) in poses.items():
            sim.set_pose(hull, [x, y, 0.0])
        log.append(sim.cable_tensions()[0].copy())
        sim.step()
    return np.array(log)


def _cable_angles(sim):
    """(n_hulls,) angle of each cable above the horizontal, deg, from cable_vectors()."""
    delta = sim.cable_vectors()[0]
    return np.degrees(np.arctan2(delta[:, 2], np.linalg.norm(delta[:, :2], axis=1)))


def test_geometry_of_the_default_formation():
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        lead = sim.hull_state("leader").position[0]
        follow = sim.hull_state("follower").position[0]
        box = sim.body_state("payload").position[0]
        assert np.linalg.norm(lead - follow) == pytest.approx(SPACING, abs=1e-9)
        np.testing.assert_allclose((lead - box)[:2], [HALF, 0.0], atol=1e-9)
        np.testing.assert_allclose(_cable_angles(sim), [45.0, 45.0], atol=1e-6)
        # from each padeye (top-face centre) to its hull's bottom centre
        np.testing.assert_allclose(sim.cable_vectors(), [[[HALF, 0, HALF], [-HALF, 0, HALF]]], atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(sim.cable_vectors()[0], axis=1), DESIGN_LENGTH, rtol=1e-9)
        np.testing.assert_allclose(sim.data(0).ten_length, DESIGN_LENGTH, rtol=1e-9)  # just taut
        np.testing.assert_array_equal(sim.cable_tensions(), [[0.0, 0.0]])  # neutral: no load


def test_reset_away_from_the_stations_hangs_the_payload_below_the_leader_s_formation():
    # The leader at (5, 1) heading 90 deg: its formation's midpoint is 2.12 m astern,
    # at (5, 1 - 2.12), and the payload hangs below that.
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset({"leader": (5.0, 1.0, math.pi / 2), "follower": (5.0, 1.0 - SPACING, math.pi / 2)}, depth=3.0)
        box = sim.body_state("payload").position[0]
        np.testing.assert_allclose(box, [5.0, 1.0 - HALF, -3.0 - 0.40 - HALF - 0.25], atol=1e-9)
        np.testing.assert_allclose(_cable_angles(sim), [45.0, 45.0], atol=1e-6)


def test_loaded_payload_hangs_at_45_deg_with_the_static_tension():
    # A 10 % heavy payload loads the cables; a neutral one would leave them at 0 N.
    # Net weight: (rho a^3 / 0.9 - rho a^3) g = 139.6 N; statics: 2 T sin 45 = net weight.
    scene = build_scene(2, payload=True, payload_params=Payload(net_buoyancy_fraction=-0.1))
    poses = {"leader": (0.0, 0.0), "follower": (-SPACING, 0.0)}
    with Simulation(scene) as sim:
        sim.reset()
        tensions = _hold(sim, poses, 20.0)
        np.testing.assert_allclose(_cable_angles(sim), [45.0, 45.0], atol=0.5)
        assert np.all(tensions[-100:] > 0)
        net_weight = (RHO * 0.5**3 / 0.9 - RHO * 0.5**3) * G
        assert net_weight == pytest.approx(139.6, abs=0.05)
        expected = net_weight / (2 * math.sin(math.radians(45)))  # 98.7 N
        np.testing.assert_allclose(tensions[-1], expected, rtol=0.02)


def test_cables_go_slack_and_never_push_when_the_hulls_close_in():
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        log = []
        for k in range(300):  # bring the follower 2.5 m closer over 2.5 s (hulls 1.74 m apart), then hold
            x = -SPACING + min(k, 100) * 0.025
            log.append(_hold(sim, {"leader": (0.0, 0.0), "follower": (x, 0.0)}, 0.01))
        log = np.concatenate(log)
        assert np.all(log >= 0.0)
        np.testing.assert_array_equal(log[-50:], 0.0)
        lengths = sim.data(0).ten_length
        # the follower now 0.38 m from above the payload: its cable spans sqrt(0.38^2 + 2.12^2)
        assert lengths[1] == pytest.approx(math.hypot(0.38, HALF), abs=0.02)
        assert lengths[0] <= DESIGN_LENGTH + 1e-3


def test_pulled_apart_the_cables_pull_and_lift_the_payload():
    # Hulls held 4.5 m apart: the cables, 2.998 m long, cannot stay at 2.12 m across
    # and must pull; tension only ever positive.
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        log = _hold(sim, {"leader": (0.13, 0.0), "follower": (-SPACING - 0.13, 0.0)}, 2.0)
        assert np.all(log >= 0.0)
        assert log.max() > 10.0
        # stretch is small: the tendon stays within 1 cm of its length
        assert np.all(sim.data(0).ten_length < DESIGN_LENGTH + 0.01)


def test_cable_lengths_come_from_the_geometry_not_from_Cable_length():
    # By design (the geometry sets the drop), Cable.length no longer shapes the scene.
    a = build_scene(2, payload=True)
    b = build_scene(2, payload=True, cable=Cable(length=10.0))
    np.testing.assert_allclose(a.cable_lengths, DESIGN_LENGTH, rtol=1e-12)
    np.testing.assert_array_equal(a.model.tendon_range, b.model.tendon_range)
    # A scenario's payload.cable_length gives the drop: sqrt(3.5^2 - 2.12^2).
    sc = load_scenario("nominal").replace(**{"payload.cable_length": 3.5})
    scene = scene_for(sc)
    np.testing.assert_allclose(scene.cable_lengths, [3.5, 3.5], rtol=1e-12)
    np.testing.assert_allclose(scene.model.tendon_range[:, 1], [3.5, 3.5], rtol=1e-12)
    assert scene.geometry.drop == pytest.approx(math.sqrt(3.5**2 - HALF**2), rel=1e-12)


@pytest.mark.parametrize("length", [2.0, HALF])
def test_a_cable_that_cannot_reach_is_rejected_naming_it(length):
    sc = load_scenario("nominal").replace(**{"payload.cable_length": length})
    with pytest.raises(TeamError, match="payload.cable_length"):
        team_geometry(sc)


def test_a_cable_that_hangs_the_payload_too_close_is_rejected_at_the_0_3_m_boundary():
    # drop = sqrt(L^2 - 2.12^2): 0.2991 m for L = 2.141 m (rejected), 0.3062 m for 2.142 m
    sc = load_scenario("nominal")
    with pytest.raises(TeamError, match="0.3 m"):
        team_geometry(sc.replace(**{"payload.cable_length": 2.141}))
    g = team_geometry(sc.replace(**{"payload.cable_length": 2.142}))
    assert g.drop == pytest.approx(math.sqrt(2.142**2 - HALF**2), rel=1e-12)
    assert g.drop > 0.3


@pytest.mark.parametrize(
    "make,name",
    [
        (lambda: Cable(length=0.0), "Cable.length"),
        (lambda: Cable(length=-3.0), "Cable.length"),
        (lambda: Cable(EA_N=-1.0), "Cable.EA_N"),
        (lambda: Cable(EA_N=0.0), "Cable.EA_N"),
        (lambda: Cable(damping_ratio=-0.1), "Cable.damping_ratio"),
        (lambda: Payload(side=0.0), "Payload.side"),
    ],
)
def test_non_positive_lengths_are_rejected_naming_them(make, name):
    with pytest.raises(ValueError, match=name):
        make()


@pytest.mark.parametrize("name", ["mixed-team", "bluerov-trio", "chain3"])
def test_the_metrics_static_loads_are_the_tensions_the_run_starts_at(name):
    # issue 37: the metrics solved the hang with a Minerva at every station and the default water, the
    # simulation with the scene's; a mixed team's metrics said 15.9 N where its cables pulled 28,925 N.
    # Both now solve it from the scene's geometry (each hull's own cable site): the metrics' static
    # sling loads are what MuJoCo reads in the cables at the reset, the first record.
    from lfmujoco.cables import scene_static_hang
    from lfmujoco.loop import simulate

    sc = load_scenario(name)
    sc = sc.replace(duration=sc.control_period)
    r = simulate(sc, progress=False)
    static = np.array([c["static_N"] for c in r.metrics["payload"]["cables"]])
    np.testing.assert_allclose(static, r.records["payload"]["tension"][0], rtol=0.01)
    np.testing.assert_array_equal(static, scene_static_hang(scene_for(sc)).tensions)  # one solve, one source


def test_the_metrics_and_the_simulation_hang_the_payload_in_the_same_water(monkeypatch):
    # No scenario key sets the water. Built in fresh water (1000 kg/m^3) and told so, as a water key
    # would do it, the scene hangs its payload at the fresh water's static loads and the metrics report
    # them: the 3 % heavy cube's net weight is rho g a^3 (1/0.97 - 1), so its loads are 1000/1025 of
    # the sea water's, the geometry being the same.
    import lfmujoco.cables as cables
    import lfmujoco.scene as scene_module
    from lfmujoco.loop import simulate
    from lfmujoco.params import Water

    sc = load_scenario("mixed-team")
    sc = sc.replace(duration=sc.control_period)
    sea = cables.static_hang_of(sc, team_geometry(sc)).tensions
    fresh = Water(density=1000.0)
    build = scene_module.build_scene
    monkeypatch.setattr(scene_module, "build_scene", lambda **kw: build(**{**kw, "water": fresh}))
    monkeypatch.setattr(scene_module, "_SCENES", type(scene_module._SCENES)())
    monkeypatch.setattr(cables, "water_of", lambda scenario: fresh)
    r = simulate(sc, progress=False)
    static = np.array([c["static_N"] for c in r.metrics["payload"]["cables"]])
    np.testing.assert_allclose(static, r.records["payload"]["tension"][0], rtol=1e-3)
    np.testing.assert_allclose(static, sea * 1000.0 / 1025.0, rtol=1e-4)


@pytest.mark.parametrize("fraction", [-0.01, -0.03, -0.1, -0.3])
def test_a_payload_on_one_vertical_rope_hangs_on_it_with_its_whole_net_weight(fraction):
    # found against MoorDyn (issue 34): on a one-hull team the solve left the rope slack (0 N) at
    # every weight but the default's 3 %: a payload not at rest. Its rope carries W - B, by hand:
    # B = rho g a^3 = 1025 x 9.807 x 0.5^3 N [Mo15], W = B / (1 + fraction).
    from lfmujoco.cables import payload_parameters, rope_of, static_hang_of

    sc = load_scenario("nominal", {"formation.followers": [], "payload.net_buoyancy_fraction": fraction})
    hang = static_hang_of(sc, team_geometry(sc))
    buoyancy = 1025.0 * 9.807 * 0.5**3
    np.testing.assert_allclose(hang.tensions, [buoyancy / (1.0 + fraction) - buoyancy], rtol=1e-6)
    assert payload_parameters(sc).side == 0.5 and rope_of(sc).EA_N == 452e3
