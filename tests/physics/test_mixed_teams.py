"""Teams of library vehicles and mixed teams: the scenario keys, the rigging across hulls
of different heights, the payload's lift check, batching, and the allocation per hull."""

import numpy as np
import pytest

from lfmujoco._mujoco import mujoco
from lfmujoco.loop import Episode, simulate
from lfmujoco.scenario import ScenarioError, load_scenario
from lfmujoco.scene import scene_for
from lfmujoco.team import TeamError, group_by_structure, hull_vehicles, team_geometry, team_lift


def _mixed(**over):
    base = {"formation.followers": [
        {"name": "rov1", "offset": [-3.0, 2.0, 0.0], "vehicle": "bluerov2_heavy"},
        {"name": "rov2", "offset": [-3.0, -2.0, 0.0], "vehicle": "bluerov2_heavy"}]}
    base.update(over)
    return load_scenario("mixed-team", base)


def test_an_unknown_vehicle_is_refused_with_the_key_and_the_choices():
    with pytest.raises(ScenarioError, match=r"leader\.vehicle.*unknown vehicle 'bluerov3'.*'bluerov2_heavy', "
                                            r"'minerva'"):
        load_scenario("team3", {"leader.vehicle": "bluerov3"})
    with pytest.raises(ScenarioError, match=r"formation\.followers\.0\.vehicle"):
        load_scenario("nominal", {"formation.followers": [{"offset": [-4.24, 0, 0], "vehicle": "nope"}]})


def test_followers_fly_the_leaders_vehicle_unless_they_name_their_own():
    trio = load_scenario("bluerov-trio")
    assert [v.name for v in hull_vehicles(trio)] == ["bluerov2_heavy"] * 3
    mixed = _mixed()
    v = hull_vehicles(mixed)
    assert v[0] is None and [x.name for x in v[1:]] == ["bluerov2_heavy"] * 2
    assert hull_vehicles(load_scenario("team3")) is None  # the paper's team: built as before


def test_cables_reach_hulls_of_different_heights():
    sc = _mixed()
    scene = scene_for(sc)
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for i, hull in enumerate(scene.hulls):
        a = d.site_xpos[m.site(f"{hull}/cable").id]
        b = d.site_xpos[m.site(f"payload/padeye{i}").id]
        # at the start every cable is exactly as long as its straight run: the payload at rest on all of them
        assert np.linalg.norm(a - b) == pytest.approx(scene.geometry.cable_lengths[i], abs=1e-9)
    # the BlueROV2s' bottoms are 0.273 m above the Minerva's: their cables run that much further down
    g = scene.geometry
    assert g.cable_lengths[1] > g.cable_lengths[0]


def test_a_payload_too_heavy_for_the_team_is_refused_with_the_numbers():
    lift, each = team_lift(load_scenario("bluerov-trio"))
    assert each[0] == pytest.approx(4 * 51.5 + (1025 * 9.807 * 0.0134 - 13.5 * 9.807), rel=1e-9)  # 208.3 N
    heavy = load_scenario("bluerov-trio", {"payload.side": 0.3, "payload.net_buoyancy_fraction": -0.9})
    # (rho a^3 / 0.1 - rho a^3) g = 9 x 27.675 kg x 9.807 m/s^2
    with pytest.raises(TeamError, match=r"payload weighs 2442\.7 N in water .* more than the team's vertical "
                                        r"thrust can hold: 624\.9 N \(leader 208\.3 N, follower1 208\.3 N"):
        team_geometry(heavy)
    team_geometry(load_scenario("bluerov-trio", {"payload.side": 0.3, "payload.net_buoyancy_fraction": -0.5}))


def test_a_minerva_pair_is_held_to_its_lift_too():
    # two Minervas: 2 x 2 vertical thrusters x 300 N; a 0.5 m cube 50 % heavy weighs 1256.5 N in water
    with pytest.raises(TeamError, match=r"1256\.5 N in water .* 1200\.0 N \(leader 600\.0 N, follower 600\.0 N\)"):
        team_geometry(load_scenario("nominal", {"payload.net_buoyancy_fraction": -0.5}))


def test_vehicles_are_part_of_a_batchs_structure():
    a, b = load_scenario("team3-bis"), load_scenario("bluerov-trio")
    c = load_scenario("team3-bis", {"leader.vehicle": "bluerov2_heavy", "payload.enabled": False})
    assert group_by_structure([a, b, a, c]) == [[0, 2], [1], [3]]


def test_a_mixed_batch_gives_each_run_its_own_bits():
    runs = [_mixed(duration=3.0, seed=s) for s in (0, 1)]
    together = simulate(runs, progress=False)
    alone = simulate(runs[1], progress=False)
    assert together[1].metrics["leader"]["rmse_m"] == alone.metrics["leader"]["rmse_m"]
    assert together[1].metrics["followers"][0]["rmse_m"] == alone.metrics["followers"][0]["rmse_m"]


def test_each_hull_is_allocated_by_its_own_layout():
    with Episode([_mixed(duration=1.0)]) as ep:
        assert ep.matrix.shape == (3, 6, 8)
        assert np.all(ep.matrix[0, :, 5:] == 0)  # the Minerva's five thrusters, padded
        req = ep.decide()
        out = ep.apply(req)
    f = out.forces[0]
    assert np.all(np.abs(f[0, :5]) <= 300.0 + 1e-9) and np.all(f[0, 5:] == 0.0)
    assert np.all(f[1:] <= 51.5 + 1e-9) and np.all(f[1:] >= -40.2 - 1e-9)


def test_library_teams_refuse_thruster_responses_they_cannot_plan_yet():
    with pytest.raises(TeamError, match="not yet supported"):
        simulate(load_scenario("bluerov-trio", {"duration": 0.2, "thrusters": "realistic"}), progress=False)


def test_the_video_painter_draws_every_thruster_of_a_mixed_team_at_its_own_limit():
    from lfmujoco.render import FramePainter

    scene = scene_for(_mixed())
    m = scene.model
    painter = FramePainter(m, scene.hulls, scene.geometry.payload, thrust_limit=300.0, tension_scale=100.0)
    assert painter._act.shape == (3, 8) and np.all(painter._act[0, 5:] == -1)  # Minerva's 5, padded
    d = mujoco.MjData(m)
    d.ctrl[:] = m.actuator_ctrlrange[:, 1]  # every thruster at its forward limit
    mujoco.mj_forward(m, d)
    forces, at_limit = painter.thrusters(d)
    assert np.all(forces[0, 5:] == 0.0) and not at_limit[0, 5:].any()  # padding draws nothing
    assert at_limit[0, :5].all() and at_limit[1:].all()  # 300 N for the Minerva, 51.5 N for a T200
    assert forces[1] == pytest.approx(np.full(8, 51.5))
    scn = mujoco.MjvScene(m, maxgeom=2000)
    painter.add(scn, d, np.zeros(3))
    assert scn.ngeom >= 5 + 8 + 8  # an arrow per thruster (and the decor)


def test_a_rope_too_stiff_for_the_timestep_is_refused_with_the_largest_that_fits():
    # the 9 kg BlueROV2 payload on the default 452 kN rope bounces at 391 rad/s: 3.9 x the 10 ms step
    with pytest.raises(TeamError, match=r"cables\.EA_N \(452000 N\) is too stiff for timestep 0\.01 s.*"
                                        r"omega x timestep = 3\.91 > 1\. Use cables\.EA_N <= 2\.955e\+04 N"):
        team_geometry(load_scenario("bluerov-trio", {"cables.EA_N": 452e3, "timestep": 0.01}))
    team_geometry(load_scenario("bluerov-trio", {"cables.EA_N": 2.95e4, "timestep": 0.01}))  # just inside
    with pytest.raises(TeamError, match="too stiff"):
        team_geometry(load_scenario("bluerov-trio", {"cables.EA_N": 2.96e4, "timestep": 0.01}))  # just outside
    team_geometry(load_scenario("bluerov-trio", {"cables.EA_N": 452e3, "timestep": 0.0025}))  # or a smaller step


def _hand_statics(stations, spread, heights, side=0.5, fraction=-0.03, swing_deg=45.0):
    """Each cable's static tension from the payload's force balance alone, by hand: hulls at
    ``stations`` (x, y) m, hull heights ``heights`` m, padeyes ``spread`` m from the top face's
    centre towards their hulls, the payload below the stations' centroid with its top at the
    swing angle below the lowest hull bottom; rho = 1025 kg/m^3, g = 9.807 m/s^2 [Mo15]."""
    net = 1025.0 * 9.807 * side**3 * (1.0 / (1.0 + fraction) - 1.0)  # N, W - B of the 3 % heavy cube
    stations = np.asarray(stations, float)
    centre = stations.mean(axis=0)
    towards = (stations - centre) / np.linalg.norm(stations - centre, axis=1)[:, None]
    run = stations - (centre + spread * towards)  # padeye to hull, horizontally
    drop = np.linalg.norm(run, axis=1).max() * np.tan(np.radians(swing_deg))
    half = np.asarray(heights, float) / 2
    vertical = drop + (half.max() - half)  # a shorter hull's bottom is higher: its cable runs further up
    unit = np.column_stack([run, vertical])
    unit /= np.linalg.norm(unit, axis=1)[:, None]
    return np.linalg.solve(unit.T, [0.0, 0.0, net])  # sum of the pulls = the net weight, upwards


def test_a_mixed_team_starts_at_rest_on_its_own_static_hang():
    # issue 37: both BlueROV2 cables read 28,925 N at t = 0, the hang having been solved with a Minerva's
    # 0.80 m height at every station. The BlueROV2 Heavy is 0.254 m tall [BR], the Minerva 0.80 m.
    from lfmujoco.cables import scene_static_hang
    from lfmujoco.sim import Simulation

    sc = load_scenario("mixed-team")
    scene = scene_for(sc)
    hang = scene_static_hang(scene)
    hand = _hand_statics([[0.0, 0.0], [-3.0, 2.0], [-3.0, -2.0]], 0.15, [0.80, 0.254, 0.254])
    # the hang's sub-millimetre stretch and 2e-5 rad of tilt turn the pulls by parts in 1e5
    np.testing.assert_allclose(hang.tensions, hand, rtol=1e-3)  # 16.02, 17.94, 17.94 N
    with Simulation(scene) as sim:
        sim.reset(depth=sc.depth.depth)
        np.testing.assert_allclose(sim.cable_tensions()[0], hang.tensions, rtol=0.01)
        # held at their stations, the hulls leave the payload at rest on its ropes: each physics step's
        # tensions (sim.rope, at the step's start, the hulls where they are held) stay its statics
        held = {h: sim.qpos(h).copy() for h in sim.hulls}
        for _ in range(50):
            for h, q in held.items():
                sim.qpos(h)[:], sim.qvel(h)[:] = q, 0.0
            sim.step(1)
            np.testing.assert_allclose(sim.rope.peak[0], hang.tensions, rtol=0.01)
        assert np.abs(sim.qvel("payload")).max() < 1e-3
