"""The paper's noise-free results (Sec. 7, 7.1; Tables 4 and 7) in the MuJoCo loop."""

import json

import numpy as np
import pytest

from conftest import run_scenario, run_variant
from lfmujoco import paper
from lfmujoco.run import main

NO_PAYLOAD = {"payload.enabled": False}


def test_leader_reproduces_table_7_and_the_section_7_1_thrust_peaks():
    _, m = run_scenario("nominal", **NO_PAYLOAD)
    leader = m["leader"]
    assert leader["rmse_m"]["x"] == pytest.approx(paper.TABLE_7["leader_rmse_m"]["x"], abs=0.05)
    assert leader["rmse_m"]["y"] == pytest.approx(paper.TABLE_7["leader_rmse_m"]["y"], abs=0.05)
    seg1, seg2 = leader["segment_peaks"][:2]
    assert seg1["surge_N"] == pytest.approx(paper.THRUST_7_1["leader_peak_surge_segment1_N"], abs=2.0)
    assert seg2["sway_N"] == pytest.approx(paper.THRUST_7_1["leader_peak_sway_segment2_N"], abs=2.0)


def test_nominal_without_payload_meets_the_requirements():
    result, m = run_scenario("nominal", **NO_PAYLOAD)
    assert max(m["followers"][0]["rmse_m"].values()) <= 3.0
    for log in result.hulls.values():
        assert np.nanmax(np.abs(log.forces)) <= 300.0
    assert all(m["requirements"].values()), m["requirements"]
    # Formation: after settling, the follower sits 4.24 m behind the leader.
    late = result.t > 60
    assert np.nanmin(result.hull_separation[late]) > 3.5


def test_nominal_with_the_payload_meets_the_requirements():
    result, m = run_scenario("nominal")
    assert all(m["requirements"].values()), m["requirements"]
    assert m["payload"]["stable"], m["payload"]["reasons"]
    for log in result.hulls.values():
        assert np.nanmax(np.abs(log.position[:, 2])) <= 0.2  # depth hold within 0.2 m


def test_the_445N_clue_under_the_force_reading():
    # Both hulls at the origin, follower 4.24 m behind wanted, k = 1, dt = 0.1 s,
    # previous error 0: Kp e + Kd e / dt (+ Ki e dt from the running sum).
    _, m = run_scenario(
        "nominal", **NO_PAYLOAD, duration=1.0,
        **{"follower.output": "force", "follower.derivative_filter_tau": 0.0},
    )
    expected = -(5 * 4.24 + 10 * 4.24 / 0.1 + 3 * 4.24 * 0.1)
    assert m["followers"][0]["initial_surge_request_N"] == pytest.approx(expected, abs=0.01)


def test_force_reading_of_the_printed_gains_is_unstable_in_the_loop():
    # Routh-Hurwitz fails for 763 s^3 + 44 s^2 + 8 s + 3; the loop shows it.
    _, m = run_scenario("nominal", **NO_PAYLOAD, **{"follower.output": "force"})
    assert max(m["followers"][0]["rmse_m"].values()) > 3.0


@pytest.mark.parametrize("method", [1, 2, 3])
def test_each_follower_method_holds_the_formation(method):
    result, m = run_variant("methods", f"method{method}", **NO_PAYLOAD)
    assert result.scenario.follower.method == method
    assert max(m["followers"][0]["rmse_m"].values()) <= 3.0
    assert all(m["requirements"][k] for k in ("follower_rmse_le_3m", "thrust_le_300N"))


def test_methods_cli_tabulates_all_three_against_table_4(tmp_path):
    out = tmp_path / "methods"
    assert main(["--scenario", "methods", "--no-payload", "--no-video", "--quiet", "--out", str(out), "--jobs", "2"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["variant"] for s in summary] == ["method1", "method2", "method3"]
    for s in summary:
        assert (out / s["variant"] / "metrics.json").is_file()
    text = (out / "summary.md").read_text()
    for label, ref in paper.TABLE_4.items():
        assert label in text and f"{ref['x']:.2f}, {ref['y']:.2f}" in text


def test_formation_start_puts_the_follower_on_station_at_t0():
    result, m = run_scenario("nominal", initial="formation", hull_contacts=True, duration=20.0)
    follower = result.hulls["follower"].eta[0]
    np.testing.assert_allclose(follower, [-4.24, 0.0, 0.0], atol=1e-6)
    assert m["followers"][0]["rmse_m"]["x"] < 0.1  # no dash from the origin
    origin, _ = run_scenario("nominal", duration=20.0)
    np.testing.assert_allclose(origin.hulls["follower"].eta[0], 0.0, atol=1e-9)


def test_requirement_3_fails_when_the_thrusters_may_exceed_300N():
    # Saturating at the 340 N maximum instead of the 300 N operating range lets the
    # follower's start dash apply 340 N: requirement 3 is broken, and says so.
    _, m = run_scenario("nominal", **NO_PAYLOAD, thrust_limit=340.0, duration=20.0)
    assert max(m["followers"][0]["peak_thrust_N"]) > 300.0
    assert m["requirements"]["thrust_le_300N"] is False
    _, ok = run_scenario("nominal", **NO_PAYLOAD, duration=20.0)
    assert ok["requirements"]["thrust_le_300N"] is True
