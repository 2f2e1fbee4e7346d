"""Non-dimensional (Bis) gains: lfmujoco.scaling's units, the two scenarios that carry one
set of gains on two vehicles, and the gains each hull of a team is given."""

import tomllib

import numpy as np
import pytest

from lfmujoco.params import MINERVA
from lfmujoco.scaling import DIMENSIONS, bis_units, convert_scenario, from_bis, to_bis
from lfmujoco.scenario import SCENARIO_DIR, ScenarioError, load_scenario
from lfmujoco.team import bis_gains
from lfmujoco.vehicles import load_vehicle

G = 9.807


@pytest.fixture(scope="module")
def units():
    return bis_units(MINERVA), bis_units(load_vehicle("bluerov2_heavy"))


def test_bis_units_are_fossens(units):
    m, r = units
    assert m.mass == 460.0 and m.length == 1.44 and r.mass == 13.5 and r.length == 0.457
    assert m.time == pytest.approx(np.sqrt(1.44 / G)) and r.speed == pytest.approx(np.sqrt(G * 0.457))
    # a force PID's kp (N/m) over m g / L; a moment PID's over m g L
    assert to_bis(20.0, DIMENSIONS["leader"][0]["kp"], m) == pytest.approx(20.0 * 1.44 / (460 * G))
    assert to_bis(100.0, DIMENSIONS["leader"][2]["kp"], m) == pytest.approx(100.0 / (460 * G * 1.44))
    assert to_bis(30.0, DIMENSIONS["leader"][0]["kd"], m) == pytest.approx(30.0 * np.sqrt(G * 1.44) / (460 * G))
    assert from_bis(to_bis(7.0, (1, 2, -3), r), (1, 2, -3), r) == pytest.approx(7.0)


def _raw(name):
    return tomllib.loads((SCENARIO_DIR / f"{name}.toml").read_text())


def test_the_two_scenarios_fly_one_set_of_bis_gains(units):
    trio, team = _raw("bluerov-trio"), _raw("team3-bis")
    assert trio["gains"] == team["gains"] == "bis"
    for sec in ("leader", "follower", "depth"):
        for key in ("kp", "ki", "kd", "heave", "roll", "pitch"):
            if key in trio[sec]:
                assert trio[sec][key] == team[sec][key], (sec, key)
    assert trio["formation"]["k"] == team["formation"]["k"]
    assert trio["leader"]["vehicle"] == "bluerov2_heavy" and team["leader"]["vehicle"] == "minerva"


def test_the_missions_and_requirements_scale_the_same_way(units):
    m, r = units
    trio, team = _raw("bluerov-trio"), _raw("team3-bis")
    back = convert_scenario(trio, r, m)
    lam = r.length / m.length
    np.testing.assert_allclose(back["trajectory"]["waypoints"], team["trajectory"]["waypoints"], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(back["trajectory"]["segment_times"], team["trajectory"]["segment_times"], rtol=1e-5)
    np.testing.assert_allclose(back["current"], team["current"], rtol=1e-5)
    for key in ("follower_rmse_m", "leader_rmse_m", "station_error_m"):
        assert trio["requirements"][key] == pytest.approx(team["requirements"][key] * lam, rel=1e-5)
    assert trio["payload"]["side"] == pytest.approx(0.5 * lam, rel=1e-5)
    assert trio["formation"]["spacing"] == pytest.approx(4.24 * lam, rel=1e-5)
    # 0.1 s x sqrt(L_B / L_A) = 0.056 s, floored to the 0.01 s step it was converted at; the trio's own
    # step is 2 ms since (docs/vehicles.md, "The timestep"), and 0.05 s is 25 of them
    assert trio["control_period"] == 0.05 and trio["timestep"] == 0.002


def test_each_hull_gets_its_own_vehicles_si_gains(units):
    m, r = units
    sc = load_scenario("bluerov-trio")
    g = bis_gains([sc])
    kp = sc.leader.kp[0]
    assert g["leader.kp"][0, 0] == pytest.approx(kp * 13.5 * G / 0.457)
    assert g["depth.heave"].shape == (1, 3, 3)
    np.testing.assert_allclose(g["depth.heave"][0, 1], [from_bis(v, d, r) for v, d in
                                                        zip(sc.depth.heave, ((1, 0, -2), (1, 0, -3), (1, 0, -1)))])
    # a Minerva leader with a BlueROV2 follower: the two get different SI gains from one Bis table
    mixed = load_scenario("team3-bis", {"formation.followers": [
        {"name": "rov", "offset": [-3.0, 0.0, 0.0], "vehicle": "bluerov2_heavy"}], "payload.enabled": False})
    g = bis_gains([mixed])
    assert g["depth.heave"][0, 0, 0] == pytest.approx(from_bis(mixed.depth.heave[0], (1, 0, -2), m))
    assert g["depth.heave"][0, 1, 0] == pytest.approx(from_bis(mixed.depth.heave[0], (1, 0, -2), r))
    assert g["follower.ki"][0, 0, 0] == pytest.approx(mixed.follower.ki[0] * G / 0.457)


def test_bis_gains_refuse_what_they_cannot_scale():
    # a check across sections (gains, leader, follower): the scenario's root refuses it at load, naming the keys
    with pytest.raises(ScenarioError, match=r"gains = 'bis' needs .*Method 1.*follower\.method 3"):
        load_scenario("team3-bis", {"follower.method": 3})
    with pytest.raises(ScenarioError, match=r"gains = 'bis' needs .*follower\.output 'force'"):
        load_scenario("team3-bis", {"follower.output": "force"})


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bluerov-trio", "team3-bis"])
def test_one_set_of_bis_gains_holds_both_vehicles_on_station(name):
    """30 s of each: the followers' station error after settling stays under the scaled
    requirement on both vehicles (the full runs: docs/vehicles.md)."""
    from lfmujoco.loop import simulate

    sc = load_scenario(name, {"duration": 30.0 if name == "team3-bis" else 30.0 * 0.5634, "settle_time": 10.0})
    res = simulate(sc, progress=False)
    assert res.status == "completed"
    for f in res.metrics["followers"]:
        assert f["station_keeping"]["max_error_m"] < sc.requirements.station_error_m


# -- hand-computed numbers (issue 37: planted faults, a scale with its square root missing) -------
def test_bis_units_are_the_hand_computed_ones(units):
    # Fossen (2011) Sec. 7.2.2, Table 7.2, with g = 9.807 m/s^2, worked by hand:
    # Minerva, L = 1.44 m: time sqrt(L/g) = 1.2 / 3.131613 = 0.383189 s, speed sqrt(g L) = 1.2 x 3.131613
    # = 3.757936 m/s; BlueROV2, L = 0.457 m: sqrt(0.046599) = 0.215869 s, sqrt(4.481799) = 2.117026 m/s
    m, r = units
    assert m.time == pytest.approx(0.383189, abs=2e-6) and m.speed == pytest.approx(3.757936, abs=2e-6)
    assert r.time == pytest.approx(0.215869, abs=2e-6) and r.speed == pytest.approx(2.117026, abs=2e-6)
    # the gains' units for Minerva (m = 460 kg): m g / L = 4511.22 / 1.44 = 3132.79 N/m; m g / sqrt(g L)
    # = 4511.22 / 3.757936 = 1200.45 N s/m; m g / (L sqrt(L/g)) = 3132.79 / 0.383189 = 8175.58 N/(m s);
    # m g L = 6496.16 N m; sqrt(g / L) = 2.609678 1/s; g / L = 6.810417 1/s^2
    lead, fol = DIMENSIONS["leader"], DIMENSIONS["follower"][0]
    for dims, unit in ((lead[0]["kp"], 3132.79), (lead[0]["kd"], 1200.45), (lead[0]["ki"], 8175.58),
                       (lead[2]["kp"], 6496.16), (fol["kp"], 2.609678), (fol["ki"], 6.810417),
                       (DIMENSIONS["formation.k"], 2.609678), (fol["kd"], 1.0)):
        assert from_bis(1.0, dims, m) == pytest.approx(unit, rel=2e-6), dims


def _mission(gains):
    return {"gains": gains, "timestep": 0.01, "control_period": 0.1, "duration": 100.0, "settle_time": 10.0,
            "current": [0.1, -0.05, 0.0],
            "trajectory": {"waypoints": [[1.0, 2.0, 0.3]], "segment_times": [10.0]},
            "leader": {"kp": [1.0, 1.0, 1.0], "ki": [1.0, 1.0, 1.0], "kd": [1.0, 1.0, 1.0]},
            "follower": {"kp": [1.0, 1.0, 1.0], "ki": [1.0, 1.0, 1.0], "kd": [1.0, 1.0, 1.0],
                         "derivative_filter_tau": 1.0},
            "formation": {"k": 1.0, "spacing": 2.0},
            "depth": {"heave": [1.0, 1.0, 1.0], "roll": [1.0, 1.0, 1.0], "pitch": [1.0, 1.0, 1.0]},
            "payload": {"side": 0.5, "cog_below_cob": 0.1, "padeye_spread": 0.2},
            "estimation": {"enabled": True, "measurement_std": [1.0, 1.0, 0.1], "measurement_cov": [1.0, 1.0, 0.5],
                           "disturbance_std": [1.0] * 6},
            "requirements": {"follower_rmse_m": 3.0, "leader_rmse_m": 5.0, "station_error_m": 1.0}}


def test_a_mission_carried_to_a_vehicle_4_times_as_long_and_8_times_as_heavy_by_hand():
    # L_b / L_a = 4, so times x sqrt(4) = 2 (not 4: a missing square root shows), speeds x 4 / 2 = 2,
    # masses x 8; each gain by m^a L^b T^c of its dimensions
    from lfmujoco.scaling import BisUnits

    a, b = BisUnits(1.0, 1.0, 9.807), BisUnits(8.0, 4.0, 9.807)
    out = convert_scenario(_mission("si"), a, b)
    assert out["trajectory"] == {"waypoints": [[4.0, 8.0, 0.3]], "segment_times": [20.0]}
    assert (out["duration"], out["settle_time"], out["control_period"]) == (200.0, 20.0, 0.2)
    np.testing.assert_allclose(out["current"], [0.2, -0.1, 0.0])  # m/s: L / T, x 2
    # leader: force on position kp kg s^-2 x 8 / 4, ki kg s^-3 x 8 / 8, kd kg s^-1 x 8 / 2; yaw moments x 16 more
    np.testing.assert_allclose(out["leader"]["kp"], [2.0, 2.0, 32.0])
    np.testing.assert_allclose(out["leader"]["ki"], [1.0, 1.0, 16.0])
    np.testing.assert_allclose(out["leader"]["kd"], [4.0, 4.0, 64.0])
    # the follower's accelerations on velocities: kp 1/s x 1/2, ki 1/s^2 x 1/4, kd unchanged; its filter x 2
    np.testing.assert_allclose(out["follower"]["kp"], [0.5] * 3)
    np.testing.assert_allclose(out["follower"]["ki"], [0.25] * 3)
    np.testing.assert_allclose(out["follower"]["kd"], [1.0] * 3)
    assert out["follower"]["derivative_filter_tau"] == pytest.approx(2.0)
    np.testing.assert_allclose(out["formation"]["k"], [0.5] * 3)
    assert out["formation"]["spacing"] == pytest.approx(8.0)
    np.testing.assert_allclose(out["depth"]["heave"], [2.0, 1.0, 4.0])
    np.testing.assert_allclose(out["depth"]["roll"], [32.0, 16.0, 64.0])
    np.testing.assert_allclose(out["depth"]["pitch"], [32.0, 16.0, 64.0])
    assert out["payload"] == pytest.approx({"side": 2.0, "cog_below_cob": 0.4, "padeye_spread": 0.8})
    est = out["estimation"]  # positions x 4, variances x 16, angles as they are, velocities x 2, rates x 1/2
    np.testing.assert_allclose(est["measurement_std"], [4.0, 4.0, 0.1])
    np.testing.assert_allclose(est["measurement_cov"], [16.0, 16.0, 0.5])
    np.testing.assert_allclose(est["disturbance_std"], [4.0, 4.0, 1.0, 2.0, 2.0, 0.5])
    assert out["requirements"] == pytest.approx({"follower_rmse_m": 12.0, "leader_rmse_m": 20.0,
                                                 "station_error_m": 4.0})
    # Bis gains stay as they are (each hull scales them itself); the mission scales all the same
    bis = convert_scenario(_mission("bis"), a, b)
    for role in ("leader", "follower"):
        for g in ("kp", "ki", "kd"):
            assert bis[role][g] == [1.0, 1.0, 1.0], (role, g)
    assert bis["depth"]["heave"] == [1.0, 1.0, 1.0] and bis["formation"]["k"] == 1.0
    assert bis["follower"]["derivative_filter_tau"] == 1.0 and bis["trajectory"] == out["trajectory"]
    # a duration left to its default (200 s) is scaled too, once
    raw = _mission("si")
    del raw["duration"], raw["settle_time"]
    assert convert_scenario(raw, a, b)["duration"] == pytest.approx(400.0)
    assert convert_scenario(raw, a, b)["settle_time"] == pytest.approx(60.0)
