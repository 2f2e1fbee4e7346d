"""Payload stability, headless: the stable cases, and negative controls that must
fail for the right reason (docs/payload.md defines the verdict)."""

import pytest

from conftest import run_scenario
from lfmujoco.metrics import STABILITY, payload_verdict


@pytest.mark.parametrize("name", ["nominal", "current"])
def test_payload_is_stable_in_the_paper_scenarios(name):
    _, m = run_scenario(name)
    p = m["payload"]
    assert p["stable"], p["reasons"]
    for key in ("stable", "max_tilt_deg", "max_tension_N", "min_clearance_m", "contacts", "reasons"):
        assert key in p
    assert p["contacts"] == 0 and p["max_tilt_deg"] < STABILITY["max_tilt_deg"]
    assert 0 < p["max_tension_N"] < STABILITY["max_tension_N"]
    lo, hi = STABILITY["spread_deg"]
    assert lo < p["cable_spread_deg"]["min"] <= p["cable_spread_deg"]["max"] < hi


def test_formation_control_off_is_not_stable():
    # The follower holds station while the leader leaves: the hulls drag the payload
    # between them and pull its cables apart.
    _, m = run_scenario("nominal", **{"follower.formation_control": False})
    p = m["payload"]
    assert not p["stable"]
    assert "cable_spread" in p["reasons"]
    assert p["cable_spread_deg"]["max"] > STABILITY["spread_deg"][1]


def test_cable_too_short_for_the_formation_is_not_stable():
    # 2 m cables cannot span hulls held 4.24 m apart: they are dragged horizontal.
    _, m = run_scenario("nominal", **{"payload.cable_length": 2.0})
    p = m["payload"]
    assert not p["stable"] and "cable_spread" in p["reasons"]
    assert p["cable_spread_deg"]["min"] > 80.0


def test_thrust_too_low_to_hold_the_formation_is_not_stable():
    # 20 N per thruster: the follower never gets to its station 4.24 m behind.
    _, m = run_scenario("nominal", thrust_limit=20.0)
    p = m["payload"]
    assert not p["stable"] and "cable_spread" in p["reasons"]
    assert m["requirements"]["leader_rmse_le_5m"] is False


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


def test_the_paper_s_exactly_neutral_payload_is_not_held_at_45_deg():
    # A finding, kept as a regression check: with zero net weight nothing pulls the
    # payload back down into the V, and it floats up beside the hulls.
    _, m = run_scenario("nominal", **{"payload.net_buoyancy_fraction": 0.0})
    p = m["payload"]
    assert not p["stable"]
    assert p["cable_angle_from_vertical_deg"]["max"] > 80.0


def test_verdict_names_each_failed_criterion():
    good = {
        "max_tilt_deg": 1.0, "contacts": 0, "contact_time_s": 0.0, "min_clearance_m": 1.0,
        "max_tension_N": 50.0, "cable_spread_deg": {"min": 44.0, "max": 46.0},
        "longest_both_slack_s": 0.0,
    }
    assert payload_verdict(good) == {"stable": True, "reasons": []}
    bad = dict(good, max_tilt_deg=20.0, contacts=2, max_tension_N=1e5, longest_both_slack_s=10.0)
    assert payload_verdict(bad)["reasons"] == ["tilt", "hull_contact", "tension", "both_cables_slack"]
