"""Payload stability, headless: the stable cases, negative controls that must fail for
the right reason, and each criterion of the verdict on both sides of its threshold
(docs/payload.md defines the verdict)."""

import math

import numpy as np
import pytest

from conftest import run_scenario, run_variant
from lfmujoco.metrics import STABILITY, payload_verdict, replay
from lfmujoco.scenario import load_scenario
from lfmujoco.team import TeamError, team_geometry

G0 = 9.80665  # m/s^2, standard gravity

PAYLOAD_KEYS = {
    "stable", "reasons", "judged_from_s", "max_tilt_deg", "max_tension_N", "mean_tension_N", "cable_angle_deg",
    "cable_angle_deviation_deg", "slack_events", "longest_slack_s", "longest_all_slack_s",
    "offset_from_hull_centroid_m", "min_clearance_m", "contacts", "contact_time_s", "peak_acceleration_mps2",
    "max_depth_m", "startup", "cables", "max_daf", "max_slack_fraction", "snaps", "slack_sling", "cable_breaks",
    "rigging_ok", "rigging_reasons", "safe", "rigging_limits",
}
CABLE_KEYS = {"hull", "static_N", "peak_N", "wll_N", "daf", "min_N", "slack_fraction", "longest_slack_s", "snaps",
              "broken_at_s"}


def test_the_thresholds_are_the_documented_ones():
    # docs/payload.md: 10 deg tilt, a 1 t sling's working load, +-20 deg of cable angle,
    # 0.10 m clearance, 5 s with every cable slack (more than 5 cm short).
    assert STABILITY == {"max_tilt_deg": 10.0, "max_tension_N": 1000 * G0, "cable_angle_deg": 20.0,
                         "min_clearance_m": 0.10, "max_all_slack_s": 5.0, "slack_m": 0.05}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["nominal", "current", "team3", "abreast", "chain3"])
def test_payload_is_stable_in_the_built_in_scenarios(name):
    result, m = run_scenario(name)
    p = m["payload"]
    assert p["stable"], p["reasons"]
    assert set(p) == PAYLOAD_KEYS
    assert all(set(c) == CABLE_KEYS for c in p["cables"])
    assert p["reasons"] == [] and p["judged_from_s"] == 0.0  # the whole run is judged
    assert p["contacts"] == 0 and p["contact_time_s"] == 0.0
    assert p["max_tilt_deg"] < STABILITY["max_tilt_deg"]
    assert 0 < p["max_tension_N"] < STABILITY["max_tension_N"]
    assert p["min_clearance_m"] > STABILITY["min_clearance_m"]
    assert p["cable_angle_deviation_deg"] <= STABILITY["cable_angle_deg"]
    assert p["longest_all_slack_s"] <= STABILITY["max_all_slack_s"]
    n = len(result.geometry.names)
    for key in ("design", "min", "max"):
        assert len(p["cable_angle_deg"][key]) == n
    for i, (design, lo, hi) in enumerate(zip(*(p["cable_angle_deg"][k] for k in ("design", "min", "max")))):
        if design == pytest.approx(90.0):
            # A cable straight down from a hull above the payload (chain3's middle) has
            # no spread to judge.
            assert math.isnan(lo) and math.isnan(hi), result.geometry.names[i]
            continue
        assert lo <= hi and abs(lo - design) <= 20.0 and abs(hi - design) <= 20.0
    # The start-up is a part of the run: it cannot be worse than the whole.
    s = p["startup"]
    assert s["until_s"] == result.scenario.settle_time
    assert s["max_tilt_deg"] <= p["max_tilt_deg"] and s["max_tension_N"] <= p["max_tension_N"]
    assert s["min_clearance_m"] >= p["min_clearance_m"]


@pytest.mark.slow
def test_the_verdict_is_computed_from_the_log():
    # Recomputed from the records, independently of the running statistics.
    result, m = run_scenario("current")
    p, log = m["payload"], result.payload
    assert p["max_tilt_deg"] == pytest.approx(math.degrees(np.max(log.tilt)), rel=1e-12)
    rope = result.records["payload"]  # every physics substep's greatest and least tension, per period
    assert p["max_tension_N"] == pytest.approx(np.max(rope["tension_peak"]), rel=1e-12)
    # the first record holds the reset state alone: its own tension (the payload hangs at its static stretch)
    np.testing.assert_allclose(rope["tension_peak"][0], log.tension[0], rtol=1e-12)
    np.testing.assert_allclose(rope["tension_low"][0], [c["static_N"] for c in p["cables"]], rtol=1e-3)
    substeps = result.scenario.substeps
    for i, c in enumerate(p["cables"]):
        assert c["peak_N"] == pytest.approx(np.max(rope["tension_peak"][:, i]), rel=1e-12)
        assert c["min_N"] == pytest.approx(np.min(rope["tension_low"][:, i]), rel=1e-12)
        assert c["daf"] == pytest.approx(c["peak_N"] / c["static_N"], rel=1e-12)
        assert c["slack_fraction"] == pytest.approx(rope["slack_steps"][1:, i].sum() / ((len(rope) - 1) * substeps))
        assert c["longest_slack_s"] == pytest.approx(rope["slack_run"][:, i].max() * result.scenario.timestep)
        assert c["snaps"] == rope["snaps"][:, i].sum()
    assert p["min_clearance_m"] == pytest.approx(np.min(log.hull_clearance), rel=1e-12)
    np.testing.assert_allclose(p["mean_tension_N"], log.tension.mean(axis=0), rtol=1e-10)
    early = result.t < result.scenario.settle_time
    assert p["startup"]["max_tilt_deg"] == pytest.approx(math.degrees(np.max(log.tilt[early])), rel=1e-12)
    # Each taut cable's angle below the horizontal, measured in the vertical plane of
    # its design direction (padeye towards its hull's station), which the leader's
    # heading turns (docs/payload.md). Two hulls in a column: that direction is the
    # leader's forward axis for the leader's cable, backwards for the follower's.
    vec = log.cable_vector  # (n, cables, 3), padeye up to the hull
    psi = result.hulls["leader"].eta[:, 2]
    forward = np.stack([np.cos(psi), np.sin(psi)], axis=-1)  # (n, 2)
    along = np.stack([np.sum(vec[:, 0, :2] * forward, axis=-1),
                      -np.sum(vec[:, 1, :2] * forward, axis=-1)], axis=-1)
    taut = np.linalg.norm(vec, axis=-1) >= result.geometry.cable_lengths - STABILITY["slack_m"]
    angle = np.where(taut, np.degrees(np.arctan2(vec[..., 2], along)), np.nan)
    np.testing.assert_allclose(p["cable_angle_deg"]["design"], [45.0, 45.0], atol=1e-9)
    np.testing.assert_allclose(p["cable_angle_deg"]["max"], np.nanmax(angle, axis=0), rtol=1e-10)
    np.testing.assert_allclose(p["cable_angle_deg"]["min"], np.nanmin(angle, axis=0), rtol=1e-10)
    assert p["cable_angle_deviation_deg"] == pytest.approx(np.nanmax(np.abs(angle - 45.0)), rel=1e-10)
    # And a replay of the stored log through the same accumulator gives the same numbers.
    again = replay(result.records, result.scenario, result.geometry)
    assert (again["payload"]["stable"], again["payload"]["reasons"]) == (p["stable"], p["reasons"])
    for key in ("max_tilt_deg", "max_tension_N", "min_clearance_m", "cable_angle_deviation_deg",
                "longest_all_slack_s", "contacts"):
        assert again["payload"][key] == pytest.approx(p[key], rel=1e-12), key


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::lfmujoco.team.SettingWarning")
def test_formation_control_off_is_not_stable():
    # The follower holds station while the leader leaves: the hulls drag the payload
    # between them, tilt it and pull its cables far from their design angle.
    _, m = run_scenario("nominal", **{"follower.formation_control": False})
    p = m["payload"]
    assert not p["stable"]
    assert {"tilt", "cable_angle"} <= set(p["reasons"])
    assert p["cable_angle_deviation_deg"] > STABILITY["cable_angle_deg"]
    assert p["max_tilt_deg"] > STABILITY["max_tilt_deg"]


@pytest.mark.slow
def test_segments_too_short_for_300N_are_not_stable():
    # Sec. 7.1's 20 s segments ask for more than the thrusters give: the saturated
    # formation loses its spacing and the payload tilts; 50 s segments carry it.
    _, m = run_variant("segment-sweep", "segment 20 s")
    assert m["leader"]["saturation_fraction"] and max(m["leader"]["saturation_fraction"]) > 0
    p = m["payload"]
    assert not p["stable"] and {"tilt", "cable_angle"} <= set(p["reasons"])
    assert m["requirements"]["station_keeping"] is False
    _, ok = run_variant("segment-sweep", "segment 50 s")
    assert ok["payload"]["stable"], ok["payload"]["reasons"]


@pytest.mark.slow
def test_a_buoyant_payload_floats_up_and_its_cables_go_slack():
    # 3 % light: nothing holds the cables taut, and the payload rises out of the V.
    _, m = run_scenario("nominal", **{"payload.net_buoyancy_fraction": 0.03})
    p = m["payload"]
    assert not p["stable"] and "all_cables_slack" in p["reasons"]
    assert p["longest_all_slack_s"] > STABILITY["max_all_slack_s"]


@pytest.mark.slow
def test_a_buoyant_payload_under_a_close_formation_hits_the_hulls():
    # Hulls 1.6 m apart (0.16 m between their boxes) over a 1 m cube that is 5 % light.
    _, m = run_scenario("nominal", duration=30.0, **{"formation.offset": [-1.6, 0.0, 0.0], "payload.side": 1.0,
                                                    "payload.net_buoyancy_fraction": 0.05})
    p = m["payload"]
    assert not p["stable"] and {"hull_contact", "clearance"} <= set(p["reasons"])
    assert p["contacts"] >= 1 and p["contact_time_s"] > 0 and p["min_clearance_m"] <= 0.0


@pytest.mark.parametrize(
    "cable, message",
    [
        (2.0, r"cannot reach: 'leader' is 2\.12 m from its padeye"),  # shorter than the 2.12 m run
        (2.13, r"only 0\.21 m below the hulls"),  # reaches, but hangs the payload on the hulls
    ],
)
def test_cable_too_short_for_the_formation_is_refused(cable, message):
    # 2 m cables cannot span hulls held 4.24 m apart (wave 1 dragged them horizontal;
    # the geometry is now checked before the run).
    sc = load_scenario("nominal", {"payload.cable_length": cable})
    with pytest.raises(TeamError, match=message):
        team_geometry(sc)


def test_the_shortest_cable_that_keeps_the_drop_is_accepted():
    # Just over sqrt(2.12^2 + 0.3^2) = 2.141 m: the payload hangs 0.3 m below the hulls.
    g = team_geometry(load_scenario("nominal", {"payload.cable_length": 2.145}))
    assert g.drop == pytest.approx(math.sqrt(2.145**2 - 2.12**2), abs=1e-6) and g.drop > 0.3
    np.testing.assert_allclose(g.cable_lengths, [2.145, 2.145], atol=1e-9)
    # Without the payload the same file is fine: nothing hangs.
    assert not team_geometry(load_scenario("nominal", {"payload.cable_length": 2.0,
                                                       "payload.enabled": False})).payload


def test_swing_angle_sets_the_cable_length():
    # The paper's 45 deg over 2.12 m: 3 m cables (Sec. 5); 60 deg: 2.12 / cos 60 deg.
    g45 = team_geometry(load_scenario("nominal"))
    np.testing.assert_allclose(g45.cable_lengths, 2.12 * math.sqrt(2), atol=1e-9)
    np.testing.assert_allclose(np.degrees(g45.design_angles), 45.0, atol=1e-9)
    g60 = team_geometry(load_scenario("nominal", {"payload.swing_angle_deg": 60.0}))
    np.testing.assert_allclose(g60.cable_lengths, 2.12 / math.cos(math.radians(60.0)), atol=1e-9)
    assert g60.drop == pytest.approx(2.12 * math.tan(math.radians(60.0)), abs=1e-9)


@pytest.mark.slow
def test_thrust_too_low_to_track_still_carries_the_payload():
    # Wave 1 started the team at the origin, and with 20 N per thruster the follower
    # never reached its station, so the payload failed. The team now starts in
    # formation with the payload at rest: the 20 N leader cannot keep to its trajectory
    # (requirement 2), but the follower keeps station and the payload stays level.
    _, m = run_scenario("nominal", thrust_limit=20.0)
    assert m["requirements"]["leader_rmse"] is False
    assert max(m["leader"]["peak_thrust_N"]) == 20.0
    assert m["requirements"]["station_keeping"] is True
    assert m["payload"]["stable"], m["payload"]["reasons"]


@pytest.mark.slow
def test_heavy_payload_is_carried_stably_on_the_vertical_thrusters():
    _, m = run_scenario("nominal", **{"payload.net_buoyancy_fraction": -0.1})
    p = m["payload"]
    assert p["stable"], p["reasons"]
    net_weight = (1025 * 0.5**3 / 0.9 - 1025 * 0.5**3) * 9.807  # N; dry mass = rho a^3 / (1 + f)
    hulls = [m["leader"], *m["followers"]]
    carried = sum(h["vertical_thrust_mean_N"] for h in hulls)
    assert carried == pytest.approx(net_weight, rel=0.1)
    for h in hulls:
        assert h["max_depth_error_m"] <= 0.2
    # Statics at 45 deg: each cable carries half the net weight / sin 45 deg.
    assert np.mean(p["mean_tension_N"]) == pytest.approx(net_weight / 2 / math.sin(math.pi / 4), rel=0.1)
    # ...and pulls its hull inwards by half the net weight: the leader, with no integral
    # action (Table 6, Ki = 0), lags about 69.8 N / Kp = 7 m and fails requirement 2.
    assert m["leader"]["rmse_m"]["x"] > 5.0 and m["requirements"]["leader_rmse"] is False


@pytest.mark.slow
def test_the_paper_s_exactly_neutral_payload_is_not_held_at_45_deg():
    # A finding, kept as a regression check: with zero net weight nothing pulls the
    # payload back down into the V, and it floats up beside the hulls: its cables end
    # up rising from it (an angle below the horizontal under 0).
    _, m = run_scenario("nominal", **{"payload.net_buoyancy_fraction": 0.0})
    p = m["payload"]
    assert not p["stable"] and "cable_angle" in p["reasons"]
    assert min(p["cable_angle_deg"]["min"]) < 0.0
    assert p["cable_angle_deviation_deg"] > 45.0


# -- the verdict itself, criterion by criterion -----------------------------------------
GOOD = {"max_tilt_deg": 1.0, "contacts": 0, "min_clearance_m": 1.0, "max_tension_N": 50.0,
        "cable_angle_deviation_deg": 2.0, "longest_all_slack_s": 0.0}
EPS = 1e-9


def test_a_good_payload_passes():
    assert payload_verdict(GOOD) == {"stable": True, "reasons": []}


@pytest.mark.parametrize(
    "key, inside, outside, reason",
    [
        ("max_tilt_deg", 10.0, 10.0 + EPS, "tilt"),
        ("contacts", 0, 1, "hull_contact"),
        ("min_clearance_m", 0.10, 0.10 - EPS, "clearance"),
        ("max_tension_N", 1000 * G0, 1000 * G0 + 1e-6, "tension"),
        ("cable_angle_deviation_deg", 20.0, 20.0 + EPS, "cable_angle"),
        ("longest_all_slack_s", 5.0, 5.0 + EPS, "all_cables_slack"),
    ],
)
def test_each_criterion_on_both_sides_of_its_threshold(key, inside, outside, reason):
    assert payload_verdict(dict(GOOD, **{key: inside})) == {"stable": True, "reasons": []}
    assert payload_verdict(dict(GOOD, **{key: outside})) == {"stable": False, "reasons": [reason]}
    assert payload_verdict(dict(GOOD, **{key: float("nan")}))["reasons"] == [reason]  # NaN fails


def test_verdict_names_each_failed_criterion_in_order():
    bad = dict(GOOD, max_tilt_deg=20.0, contacts=2, min_clearance_m=0.0, max_tension_N=1e5,
               cable_angle_deviation_deg=30.0, longest_all_slack_s=10.0)
    assert payload_verdict(bad) == {"stable": False, "reasons": [
        "tilt", "hull_contact", "clearance", "tension", "cable_angle", "all_cables_slack"]}


@pytest.mark.parametrize("u_a, ok", [(1.05, False), (0.99, True)])
def test_the_slack_sling_criterion_judges_each_cable_by_its_own_least_and_static_loads(u_a, ok):
    # DNV-RP-H103 Sec. 4.4.3 (DNV-RP-N103's slack-sling criterion): the hydrodynamic load within 0.9 x the
    # least static sling load. Here each cable's unloading (its static tension less its least) within 0.9 x
    # its own static tension. Three cables of three static loads (17.74, 16.57, 18.23 N); the stored log
    # of a run is given least tensions unloading each by u x 0.9 x its static load, u = 0.95 but for 'a'
    # (the cable of the least static load): only 'a' may fail, and only by its own numbers.
    from lfmujoco.loop import simulate

    sc = load_scenario("team3", {"duration": 1.0, "formation.followers": [
        {"name": "a", "offset": [-4.24, 2.0, 0.0]}, {"name": "b", "offset": [-5.0, -3.0, 0.0]}]})
    r = simulate(sc, progress=False)
    static = np.array([c["static_N"] for c in r.metrics["payload"]["cables"]])
    np.testing.assert_allclose(static, [17.74, 16.57, 18.23], atol=0.01)
    u = np.array([0.95, u_a, 0.95])
    least = static * (1.0 - 0.9 * u)
    rec = r.records.copy()
    rec["payload"]["tension_low"] = static  # every cable at its static load through the run ...
    for i, t in enumerate((3, 6, 8)):  # ... but once, each at its least, in periods of its own
        rec["payload"]["tension_low"][t, i] = least[i]
    m = replay(rec, sc, r.geometry)["payload"]
    assert [c["hull"] for c in m["cables"]] == ["leader", "a", "b"]
    np.testing.assert_allclose([c["min_N"] for c in m["cables"]], least, rtol=1e-12)
    sling = m["slack_sling"]
    np.testing.assert_allclose(sling["utilisation"], u, rtol=1e-9)  # each cable's own pair of loads
    assert sling["worst"] == pytest.approx(u_a, rel=1e-9) and sling["ok"] is ok and sling["fraction"] == 0.9


# -- the rigging verdict and "safe" (docs/payload.md, "The verdict: stable, rigging_ok, safe") -----
WLL = 22.6e3 / 5.0  # N: the default 12 mm polyester rope's MBL [ETB] over ASME B30.9's design factor 5
RIG_KEYS = {"rigging_ok", "rigging_reasons", "safe", "rigging_limits"}


def _rig(**over):
    """Payload metrics with only what the rigging verdict reads: two cables well inside every limit."""
    cable = {"peak_N": 50.0, "wll_N": WLL, "daf": 1.1}
    m = {"slack_sling": {"ok": True}, "cables": [dict(cable), dict(cable)], "snaps": 0}
    for key, value in over.items():
        if key in cable:
            m["cables"][1][key] = value  # the second cable alone: a verdict must look at every cable
        elif key == "slack_sling":
            m["slack_sling"] = {"ok": value}
        else:
            m[key] = value
    return m


def test_a_sound_rig_passes_and_its_limits_are_the_documented_defaults():
    from lfmujoco.metrics.payload import RIGGING_CRITERIA, rigging_verdict

    assert RIGGING_CRITERIA == ("slack_sling", "wll", "daf", "snaps")
    req = load_scenario("current").requirements
    assert (req.max_daf, req.max_snaps) == (2.0, 0)  # docs/payload.md: 0027/ND Table 5-1's range; no snap
    assert rigging_verdict(_rig(), req.max_daf, req.max_snaps) == {"rigging_ok": True, "rigging_reasons": []}


@pytest.mark.parametrize(
    "key, inside, outside, reason, max_daf, max_snaps",
    [
        ("slack_sling", True, False, "slack_sling", 2.0, 0),
        ("peak_N", WLL, WLL * (1 + EPS), "wll", 1e9, 0),  # a DAF limit out of the way: the WLL alone
        ("daf", 2.0, 2.0 + EPS, "daf", 2.0, 0),
        ("daf", 1.25, 1.25 + EPS, "daf", 1.25, 0),  # the scenario's limit, not a constant
        ("snaps", 0, 1, "snaps", 2.0, 0),
        ("snaps", 3, 4, "snaps", 2.0, 3),
        ("peak_N", WLL, None, "wll", 1e9, 0),  # a peak not measured is no pass
        ("daf", 2.0, None, "daf", 2.0, 0),  # no static load (a payload not heavy): no DAF, no pass
    ],
)
def test_each_rigging_criterion_on_both_sides_of_its_threshold(key, inside, outside, reason, max_daf, max_snaps):
    from lfmujoco.metrics.payload import rigging_verdict

    assert rigging_verdict(_rig(**{key: inside}), max_daf, max_snaps) == {"rigging_ok": True, "rigging_reasons": []}
    assert rigging_verdict(_rig(**{key: outside}), max_daf, max_snaps) == {"rigging_ok": False,
                                                                            "rigging_reasons": [reason]}
    if key != "slack_sling":
        assert rigging_verdict(_rig(**{key: float("nan")}), max_daf, max_snaps)["rigging_reasons"] == [reason]


def test_the_rigging_verdict_names_each_failed_criterion_in_order():
    from lfmujoco.metrics.payload import rigging_verdict

    bad = _rig(slack_sling=False, peak_N=2 * WLL, daf=19.2, snaps=1071)
    assert rigging_verdict(bad, 2.0, 0) == {"rigging_ok": False,
                                            "rigging_reasons": ["slack_sling", "wll", "daf", "snaps"]}


@pytest.mark.parametrize("max_daf, max_snaps", [(2.0, 0), (1e3, 10**6)])
def test_the_default_rig_snaps_and_is_not_safe_though_its_ride_is_stable(max_daf, max_snaps):
    # current's 3 %-heavy payload on 150.8 kN/m ropes (issue 34): its slings go slack and snap
    # in every period of jitter. Each cable's WLL is its rope's (22.6 kN / 5), beside its peak.
    result, m = run_scenario("current", duration=20.0, **{"requirements.max_daf": max_daf,
                                                          "requirements.max_snaps": max_snaps})
    p = m["payload"]
    assert RIG_KEYS <= set(p) and p["rigging_limits"] == {"max_daf": max_daf, "max_snaps": max_snaps}
    assert [c["wll_N"] for c in p["cables"]] == [WLL, WLL]
    assert p["stable"] and p["reasons"] == []  # the ride: unchanged
    assert not p["slack_sling"]["ok"] and p["snaps"] > 0 and p["max_daf"] > 2.0
    assert all(c["peak_N"] < c["wll_N"] for c in p["cables"])  # 0.4 kN against 4.5 kN: the WLL holds
    if max_daf == 2.0:
        assert p["rigging_reasons"] == ["slack_sling", "daf", "snaps"]
    else:  # the limits are the scenario's: set wide, only the slack-sling criterion is left
        assert p["rigging_reasons"] == ["slack_sling"]
    assert p["rigging_ok"] is False and p["safe"] is False
    # the verdict is the log's: a replay of the stored records says the same
    again = replay(result.records, result.scenario, result.geometry)["payload"]
    assert {k: again[k] for k in RIG_KEYS} == {k: p[k] for k in RIG_KEYS}


def test_the_rigging_limits_move_the_verdict_and_nothing_else():
    _, m = run_scenario("current", duration=20.0)
    _, wide = run_scenario("current", duration=20.0, **{"requirements.max_daf": 1e3,
                                                        "requirements.max_snaps": 10**6})
    import json

    def text(metrics, leave_out):  # as JSON text, where NaN (a peak after a settle time not reached) equals NaN
        return json.dumps({k: v for k, v in metrics.items() if k not in leave_out}, sort_keys=True)

    verdict = RIG_KEYS | {"stable", "reasons"}
    assert text(m["payload"], verdict) == text(wide["payload"], verdict)  # RIG_KEYS holds the limits too
    assert text(m, {"payload", "wall_time_s", "realtime_factor"}) == text(wide, {"payload", "wall_time_s",
                                                                                 "realtime_factor"})
    assert m["payload"]["rigging_reasons"] != wide["payload"]["rigging_reasons"]


@pytest.mark.slow
def test_a_heavy_payload_on_the_same_ropes_stays_taut_and_is_safe():
    # 30 % heavy (361 N a cable, 2.4 mm of static stretch) over 30 s of nominal (measured: DAF 1.6,
    # slack-sling utilisation 0.69, no snap); at 10 % heavy the same 15 s snap 68 times (tests/cli/test_sweep.py).
    _, m = run_scenario("nominal", duration=30.0, **{"payload.net_buoyancy_fraction": -0.3})
    p = m["payload"]
    assert p["slack_sling"]["ok"] and p["snaps"] == 0 and p["max_daf"] <= 2.0
    assert (p["stable"], p["rigging_ok"], p["safe"]) == (True, True, True), (p["reasons"], p["rigging_reasons"])
    assert p["rigging_reasons"] == []


@pytest.mark.slow
def test_safe_is_stable_and_rigging_ok_on_a_replayed_log():
    # One real log, its rope loads rewritten: a ride that fails (tilt) with a sound rig is
    # not safe either; the rig's own failure (a snap) is named beside a stable ride.
    result, _ = run_scenario("nominal", duration=30.0, **{"payload.net_buoyancy_fraction": -0.3})
    rec = result.records.copy()
    rec["payload"]["snaps"][5, 0] = 1
    p = replay(rec, result.scenario, result.geometry)["payload"]
    assert (p["stable"], p["rigging_ok"], p["safe"], p["rigging_reasons"]) == (True, False, False, ["snaps"])
    rec = result.records.copy()
    rec["payload"]["tilt"] = math.radians(11.0)  # beyond the ride's 10 deg
    m = replay(rec, result.scenario, result.geometry)["payload"]
    assert (m["stable"], m["reasons"], m["rigging_ok"], m["safe"]) == (False, ["tilt"], True, False)


def test_a_diverged_run_has_no_verdict_that_holds():
    from lfmujoco.loop import simulate

    r = simulate(load_scenario("current", {"duration": 5.0, "current": [200.0, 0.0, 0.0]}), progress=False,
                 log=None)
    assert r.status == "diverged"
    p = r.metrics["payload"]
    assert (p["stable"], p["rigging_ok"], p["safe"]) == (False, False, False)
    assert p["reasons"] == p["rigging_reasons"] == ["diverged"]


@pytest.mark.parametrize("key, value, allowed", [
    ("requirements.max_daf", 0.99, "greater than or equal to 1"),  # a DAF below 1 is no amplification
    ("requirements.max_daf", float("inf"), "finite"),
    ("requirements.max_daf", "2", "valid number"),
    ("requirements.max_snaps", -1, "greater than or equal to 0"),
    ("requirements.max_snaps", 1.5, "valid integer"),
])
def test_bad_rigging_limits_are_refused_with_the_key_and_what_is_allowed_named(key, value, allowed):
    from lfmujoco.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=key.replace(".", r"\.") + ": input should be (a )?" + allowed):
        load_scenario("current", {key: value})
    ok = load_scenario("current", {key: 1.0 if key.endswith("daf") else 0}).requirements  # the edge itself is allowed
    assert (ok.max_daf, ok.max_snaps) == ((1.0, 0) if key.endswith("daf") else (2.0, 0))
