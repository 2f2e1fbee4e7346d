"""The paper's noise-free results (Sec. 7, 7.1; Tables 4 and 7) in the MuJoCo loop, and
the requirement verdicts (paper Sec. 4, and our station keeping) on both sides of
their limits."""

import json

import numpy as np
import pytest

from conftest import run_scenario, run_variant
from lfmujoco import paper
from lfmujoco.metrics import THRUST_LIMIT, station_verdict
from lfmujoco.run import main
from lfmujoco.scenario import load_scenario
from lfmujoco.team import TeamError, resolved_contacts, resolved_initial

NO_PAYLOAD = {"payload.enabled": False}


@pytest.mark.slow
def test_leader_reproduces_table_7_and_the_section_7_1_thrust_peaks():
    _, m = run_scenario("nominal", **NO_PAYLOAD)
    leader = m["leader"]
    # To the paper's printed digits: 2.18 and 2.83 m, 66.5 N and 154 N.
    assert leader["rmse_m"]["x"] == pytest.approx(paper.TABLE_7["leader_rmse_m"]["x"], abs=0.005)
    assert leader["rmse_m"]["y"] == pytest.approx(paper.TABLE_7["leader_rmse_m"]["y"], abs=0.005)
    seg1, seg2 = leader["segment_peaks"][:2]
    assert (seg1["segment"], seg1["t0_s"], seg1["t1_s"]) == (1, 0.0, 50.0)
    assert (seg2["segment"], seg2["t0_s"], seg2["t1_s"]) == (2, 50.0, 100.0)
    assert seg1["surge_N"] == pytest.approx(paper.THRUST_7_1["leader_peak_surge_segment1_N"], abs=0.05)
    assert seg2["sway_N"] == pytest.approx(paper.THRUST_7_1["leader_peak_sway_segment2_N"], abs=0.5)
    # And the reproduction's own digits (docs/reproduction.md), as a regression check.
    assert leader["rmse_m"]["x"] == pytest.approx(2.1793, abs=0.0005)
    assert leader["rmse_m"]["y"] == pytest.approx(2.8312, abs=0.0005)
    assert seg1["surge_N"] == pytest.approx(66.51, abs=0.01)
    assert seg2["sway_N"] == pytest.approx(154.11, abs=0.01)


@pytest.mark.slow
def test_segment_peaks_are_the_largest_requests_inside_each_segment():
    # Recomputed from the log: the largest |requested surge/sway| with t in [t0, t1).
    result, m = run_scenario("nominal", **NO_PAYLOAD)
    w = np.abs(result.hulls["leader"].wrench_requested)
    for seg in m["leader"]["segment_peaks"]:
        inside = (result.t >= seg["t0_s"]) & (result.t < seg["t1_s"])
        assert seg["surge_N"] == np.max(w[inside, 0])
        assert seg["sway_N"] == np.max(w[inside, 1])
        assert seg["yaw_Nm"] == np.max(w[inside, 5])


@pytest.mark.slow
def test_nominal_without_payload_meets_the_requirements():
    result, m = run_scenario("nominal", **NO_PAYLOAD)
    assert m["status"] == "completed" and m["complete"] is True and m["partial"] is False
    assert m["requirements"] == {"follower_rmse": True, "leader_rmse": True, "thrust": True,
                                 "station_keeping": True}
    # The defaults of [requirements] (paper Sec. 4, and ours) are what the run was judged by.
    assert m["requirement_limits"] == {"follower_rmse_m": 3.0, "leader_rmse_m": 5.0, "thrust_N": 300.0,
                                       "station_error_m": 1.0, "heading_error_deg": 10.0}
    f = m["followers"][0]
    assert f["name"] == "follower" and f["follows"] == "leader"
    # Anti-windup on by default: 0.44 m (0.48 m without it, wave 1).
    assert f["rmse_m"]["x"] == pytest.approx(0.44, abs=0.01)
    assert max(f["rmse_m"].values()) <= 3.0
    for log in result.hulls.values():
        assert np.nanmax(np.abs(log.forces)) <= 300.0
    # Formation: after settling, the follower sits 4.24 m behind the leader.
    late = result.t > 60
    assert np.nanmin(result.hull_separation[late]) > 3.5
    assert m["formation"]["min_hull_separation_m"] == pytest.approx(4.24, abs=0.05)


@pytest.mark.slow
def test_follower_rmse_is_against_the_eq_34_station_of_the_true_leader():
    # Recomputed from the log with eq. (34) written out: the station 4.24 m behind the
    # leader in its body frame.
    result, m = run_scenario("nominal", **NO_PAYLOAD)
    lead, fol = result.hulls["leader"].eta, result.hulls["follower"].eta
    station = lead[:, :2] + np.column_stack([np.cos(lead[:, 2]), np.sin(lead[:, 2])]) * -4.24
    np.testing.assert_allclose(result.desired_pose["follower"][:, :2], station, atol=1e-9)
    rmse = np.sqrt(np.mean((fol[:, :2] - station) ** 2, axis=0))
    assert m["followers"][0]["rmse_m"]["x"] == pytest.approx(rmse[0], rel=1e-9)
    assert m["followers"][0]["rmse_m"]["y"] == pytest.approx(rmse[1], rel=1e-9, abs=1e-12)
    late = result.t >= 30.0
    err = np.linalg.norm(fol[late, :2] - station[late], axis=1)
    assert m["followers"][0]["station_keeping"]["max_error_m"] == pytest.approx(err.max(), rel=1e-9)


@pytest.mark.slow
def test_nominal_with_the_payload_meets_the_requirements():
    result, m = run_scenario("nominal")
    assert all(v is True for v in m["requirements"].values()), m["requirements"]
    assert m["payload"]["stable"], m["payload"]["reasons"]
    for log in result.hulls.values():
        assert np.nanmax(np.abs(log.position[:, 2])) <= 0.2  # depth hold within 0.2 m


@pytest.mark.slow
def test_the_445N_clue_under_the_force_reading():
    # Both hulls at the origin, follower 4.24 m behind wanted, k = 1, dt = 0.1 s,
    # previous error 0: Kp e + Kd e / dt + Ki e dt (the integral includes this step).
    _, m = run_scenario(
        "nominal", **NO_PAYLOAD, duration=1.0,
        **{"follower.output": "force", "follower.derivative_filter_tau": 0.0},
    )
    expected = -(5 * 4.24 + 10 * 4.24 / 0.1 + 3 * 4.24 * 0.1)
    assert m["followers"][0]["initial_surge_request_N"] == pytest.approx(expected, abs=0.01)
    assert expected == pytest.approx(paper.THRUST_7_1["follower_initial_surge_N"], abs=2.0)


@pytest.mark.slow
def test_force_reading_of_the_printed_gains_is_unstable_in_the_loop():
    # Routh-Hurwitz fails for 763 s^3 + 44 s^2 + 8 s + 3; the loop shows it, and
    # requirement 1 says so.
    _, m = run_scenario("nominal", **NO_PAYLOAD, **{"follower.output": "force"})
    assert max(m["followers"][0]["rmse_m"].values()) > 3.0
    assert m["requirements"]["follower_rmse"] is False


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::lfmujoco.team.SettingWarning")  # methods sets k: no effect on Method 3
@pytest.mark.parametrize("method", [1, 2, 3])
def test_each_follower_method_holds_the_formation(method):
    result, m = run_variant("methods", f"method{method}", **NO_PAYLOAD)
    assert result.scenario.follower.method == method
    assert max(m["followers"][0]["rmse_m"].values()) <= 3.0
    assert m["requirements"]["follower_rmse"] is True and m["requirements"]["thrust"] is True
    assert m["requirements"]["station_keeping"] is True
    # A 36 m step to the goal is not a trajectory to track: the leader's RMSE over the
    # run is far above requirement 2's 5 m whatever the follower does.
    assert m["requirements"]["leader_rmse"] is False and max(m["leader"]["rmse_m"].values()) > 5.0


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::lfmujoco.team.SettingWarning")
def test_methods_cli_tabulates_all_three_against_table_4(tmp_path):
    out = tmp_path / "methods"
    assert main(["--scenario", "methods", "--no-payload", "--no-video", "--quiet", "--out", str(out), "--jobs", "2"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["variant"] for s in summary] == ["method1", "method2", "method3"]
    for s in summary:
        assert (out / s["variant"] / "metrics.json").is_file()
        # Through the CLI a variant gives the run it gives alone.
        _, alone = run_variant("methods", s["variant"], **NO_PAYLOAD)
        assert s["followers"][0]["rmse_m"] == alone["followers"][0]["rmse_m"]
    text = (out / "summary.md").read_text()
    for label, ref in paper.TABLE_4.items():
        assert label in text and f"{ref['x']:.2f}, {ref['y']:.2f}" in text


def test_defaults_start_in_formation_with_a_payload_and_at_the_origin_without():
    assert load_scenario("nominal").initial == "auto"
    # With the payload: on station at t = 0, the payload hanging at rest below the centroid.
    result, m = run_scenario("nominal", duration=20.0)
    assert resolved_initial(result.scenario) == "formation" and resolved_contacts(result.scenario) is True
    np.testing.assert_allclose(result.hulls["leader"].eta[0], [0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(result.hulls["follower"].eta[0], [-4.24, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(result.payload.position[0, :2], [-2.12, 0.0], atol=1e-6)
    np.testing.assert_allclose(result.payload.velocity[0], 0.0, atol=1e-9)
    # 3 m cables at 45 deg (Sec. 5): each cable rises 2.12 m over 2.12 m.
    np.testing.assert_allclose(np.abs(result.payload.cable_vector[0]), [[2.12, 0, 2.12]] * 2, atol=1e-3)
    assert m["followers"][0]["rmse_m"]["x"] < 0.1  # no dash from the origin
    # Without it: the paper's common start at the origin (Sec. 5), hull contacts off.
    origin, _ = run_scenario("nominal", **NO_PAYLOAD, duration=20.0)
    assert resolved_initial(origin.scenario) == "origin" and resolved_contacts(origin.scenario) is False
    np.testing.assert_allclose(origin.hulls["follower"].eta[0], 0.0, atol=1e-9)


def test_formation_start_without_the_payload_puts_the_follower_on_station():
    result, m = run_scenario("nominal", **NO_PAYLOAD, initial="formation", duration=20.0)
    np.testing.assert_allclose(result.hulls["follower"].eta[0], [-4.24, 0.0, 0.0], atol=1e-6)
    assert m["followers"][0]["rmse_m"]["x"] < 0.1
    origin, mo = run_scenario("nominal", **NO_PAYLOAD, duration=20.0)
    assert mo["followers"][0]["rmse_m"]["x"] > 1.0  # the dash from the origin


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"initial": "origin"}, "cannot hang a payload"),
        ({**NO_PAYLOAD, "initial": "origin", "hull_contacts": True}, "start apart"),
    ],
)
def test_starts_that_cannot_be_flown_are_refused(changes, needle):
    sc = load_scenario("nominal", changes)
    with pytest.raises(TeamError, match=needle):
        resolved_contacts(sc)


def test_requirement_3_fails_when_the_thrusters_may_exceed_300N():
    # Saturating at the 340 N maximum instead of the 300 N operating range lets the
    # follower's start dash apply 340 N: requirement 3 is broken, and says so.
    _, m = run_scenario("nominal", **NO_PAYLOAD, thrust_limit=340.0, duration=20.0)
    assert max(m["followers"][0]["peak_thrust_N"]) > 300.0
    assert m["requirements"]["thrust"] is False
    _, ok = run_scenario("nominal", **NO_PAYLOAD, duration=20.0)
    assert ok["requirements"]["thrust"] is True


@pytest.mark.parametrize("limit, met", [(300.0, True), (300.5, False)])
def test_requirement_3_on_both_sides_of_300N(limit, met):
    # The dash saturates the follower's axial thrusters: they apply exactly the limit.
    _, m = run_scenario("nominal", **NO_PAYLOAD, thrust_limit=limit, duration=20.0)
    assert max(m["followers"][0]["peak_thrust_N"]) == limit
    assert THRUST_LIMIT == 300.0
    assert m["requirements"]["thrust"] is met


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::lfmujoco.team.SettingWarning")
def test_station_keeping_fails_without_formation_control():
    _, m = run_scenario("nominal", **NO_PAYLOAD, **{"follower.formation_control": False})
    st = m["followers"][0]["station_keeping"]
    assert st["kept"] is False and st["max_error_m"] > 1.0
    assert m["requirements"]["station_keeping"] is False
    assert m["requirements"]["follower_rmse"] is False


def test_a_setting_without_effect_is_warned_about():
    from lfmujoco.loop import simulate
    from lfmujoco.team import SettingWarning

    sc = load_scenario("nominal", {**NO_PAYLOAD, "follower.formation_control": False, "duration": 1.0})
    assert "k" in sc.formation.model_fields_set  # the file sets k = 1.0
    with pytest.warns(SettingWarning, match="formation.k has no effect with formation_control = false"):
        simulate(sc, progress=False)


def test_a_run_shorter_than_the_settle_time_is_not_judged_for_station_keeping():
    _, m = run_scenario("nominal", **NO_PAYLOAD, duration=20.0)  # settle time 30 s
    st = m["followers"][0]["station_keeping"]
    assert st["kept"] is None and m["requirements"]["station_keeping"] is None
    assert m["thrust_requests_within_limit_after_settle"] is None


# -- each limit of [requirements], just inside and just outside the run's own value ----------
def _measured(m, key):
    f = m["followers"][0]
    return {
        "follower_rmse_m": max(f["rmse_m"].values()),
        "leader_rmse_m": max(m["leader"]["rmse_m"].values()),
        "station_error_m": f["station_keeping"]["max_error_m"],
        "heading_error_deg": f["station_keeping"]["max_heading_error_deg"],
    }[key]


@pytest.mark.slow
@pytest.mark.parametrize(
    "key, verdict",
    [
        ("follower_rmse_m", "follower_rmse"),
        ("leader_rmse_m", "leader_rmse"),
        ("station_error_m", "station_keeping"),
        ("heading_error_deg", "station_keeping"),
    ],
)
def test_each_requirement_limit_is_judged_on_both_sides(key, verdict):
    # The current scenario's seed 0 has noise, so every measured value is well above 0. A verdict
    # compares the run's value with its limit, whatever the run's length: 20 s, judged from 10 s on.
    short = {"duration": 20.0, "settle_time": 10.0}
    _, base = run_scenario("current", **short)
    value = _measured(base, key)
    assert value > 0
    _, inside = run_scenario("current", **short, **{f"requirements.{key}": value * 1.01})
    _, outside = run_scenario("current", **short, **{f"requirements.{key}": value * 0.99})
    assert _measured(inside, key) == _measured(outside, key) == value  # limits do not change the run
    assert inside["requirements"][verdict] is True
    assert outside["requirements"][verdict] is False
    assert outside["requirement_limits"][key] == value * 0.99


@pytest.mark.parametrize(
    "error, heading, kept",
    [
        (1.0, 10.0, True),  # on the limits: kept
        (1.0 + 1e-9, 5.0, False),
        (0.5, 10.0 + 1e-9, False),
        (float("nan"), 5.0, None),  # nothing after the settle time: not judged
        (None, None, None),
    ],
)
def test_station_verdict_at_its_limits(error, heading, kept):
    limits = load_scenario("nominal").requirements  # defaults: 1 m, 10 deg
    assert (limits.station_error_m, limits.heading_error_deg) == (1.0, 10.0)
    assert station_verdict({"max_error_m": error, "max_heading_error_deg": heading}, limits) is kept
