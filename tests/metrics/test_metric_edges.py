"""Every verdict and flag of the metrics just inside and just outside its limit, the first
and last samples of each window, and the follower's heading error across +-pi (issue 25:
thresholds, windows and angle wrapping). Records are built by hand, so each expected
value is worked out here, independently of the loop."""

import math

import numpy as np
import pytest

from lfmujoco.metrics import STABILITY, MetricsAccumulator, payload_verdict
from lfmujoco.scenario import load_scenario
from lfmujoco.team import team_geometry
from conftest import still_records

DURATION = 40.0  # s; the settle time is 30 s
SETTLE = 30.0


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario("nominal", {"payload.enabled": False, "duration": DURATION, "settle_time": SETTLE})
    g = team_geometry(sc)
    return sc, g


_records = still_records  # a still team exactly on its reference and stations (conftest)


def _metrics(sc, g, rec):
    acc = MetricsAccumulator([sc], g, [g])
    acc.update(rec[None], np.ones((1, len(rec)), bool))
    return acc.result(0)


def _at(rec, t):
    """The index of the record at time t (s)."""
    i = int(np.argmin(np.abs(rec["t"] - t)))
    assert math.isclose(rec["t"][i], t, abs_tol=1e-9)
    return i


# -- thrust requests within the limit after settling ------------------------------------------
@pytest.mark.parametrize("request_n, within", [(300.0, True), (300.3, False)])  # 0.1 % beyond: outside
def test_requests_within_limit_just_inside_and_just_outside(setup, request_n, within):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["forces_requested"][_at(rec, 35.0), 1, 0] = request_n  # a follower's thruster, settled
    assert sc.thrust_limit == 300.0
    assert _metrics(sc, g, rec)["thrust_requests_within_limit_after_settle"] is within


@pytest.mark.parametrize("t, within", [(SETTLE, False), (DURATION - 0.1, False)])
def test_requests_window_includes_its_first_and_last_samples(setup, t, within):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["forces_requested"][_at(rec, t), 0, 2] = 400.0
    assert _metrics(sc, g, rec)["thrust_requests_within_limit_after_settle"] is within


def test_requests_window_excludes_the_period_before_the_settle_time(setup):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["forces_requested"][_at(rec, SETTLE - sc.control_period), 0, 2] = 400.0
    m = _metrics(sc, g, rec)
    assert m["thrust_requests_within_limit_after_settle"] is True
    assert m["leader"]["peak_requested_thrust_N"][2] == 400.0  # seen by the whole-run peak


@pytest.mark.parametrize("force, met", [(300.0, True), (300.3, False)])
def test_requirement_3_applied_thrust_at_the_edge(setup, force, met):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["forces"][_at(rec, 5.0), 0, 3] = -force  # before settling too: the whole run
    assert _metrics(sc, g, rec)["requirements"]["thrust"] is met


# -- requirements 1 and 2: RMSE against 3 m and 5 m --------------------------------------------
@pytest.mark.parametrize("error, met", [(4.99, True), (5.01, False)])
def test_requirement_2_leader_rmse_at_the_edge(setup, error, met):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["eta"][:, 0, 1] = error  # a constant offset: its RMSE is itself
    m = _metrics(sc, g, rec)
    assert m["leader"]["rmse_m"]["y"] == pytest.approx(error, rel=1e-12)
    assert m["requirements"]["leader_rmse"] is met


@pytest.mark.parametrize("error, met", [(2.99, True), (3.01, False)])
def test_requirement_1_follower_rmse_at_the_edge(setup, error, met):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["eta"][:, 1, 0] = error
    assert _metrics(sc, g, rec)["requirements"]["follower_rmse"] is met


# -- station keeping: 1 m and 10 deg after the settle time --------------------------------------
@pytest.mark.parametrize("error, kept", [(0.999, True), (1.001, False)])
def test_station_error_at_the_edge(setup, error, kept):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["eta"][_at(rec, 35.0), 1, 1] = error
    assert _metrics(sc, g, rec)["followers"][0]["station_keeping"]["kept"] is kept


@pytest.mark.parametrize("deg, kept", [(9.99, True), (10.01, False)])
def test_station_heading_at_the_edge(setup, deg, kept):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["eta"][_at(rec, 35.0), 1, 2] = math.radians(deg)
    assert _metrics(sc, g, rec)["followers"][0]["station_keeping"]["kept"] is kept


@pytest.mark.parametrize("t, kept", [(SETTLE, False), (DURATION - 0.1, False), (SETTLE - 0.1, True)])
def test_station_window_first_and_last_samples(setup, t, kept):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["eta"][_at(rec, t), 1, 0] = 5.0  # 5 m off station for one period
    st = _metrics(sc, g, rec)["followers"][0]["station_keeping"]
    assert st["kept"] is kept and st["max_error_m"] == (0.0 if kept else 5.0)


@pytest.mark.parametrize("desired", [math.pi - 0.01, -math.pi + 0.01])
def test_station_heading_error_is_wrapped_across_pi(setup, desired):
    sc, g = setup
    rec = _records(sc, g)
    rec["follower"]["desired_pose"][..., 2] = desired
    rec["hull"]["eta"][:, 1, 2] = -desired  # 0.02 rad the short way round, 2 pi - 0.02 the long
    st = _metrics(sc, g, rec)["followers"][0]["station_keeping"]
    assert st["max_heading_error_deg"] == pytest.approx(math.degrees(0.02), rel=1e-9)
    assert st["kept"] is True


def test_leader_heading_rms_is_wrapped_across_pi(setup):
    sc, g = setup
    rec = _records(sc, g)
    rec["reference"][..., 2] = math.pi - 0.01
    rec["hull"]["eta"][:, 0, 2] = -math.pi + 0.01
    assert _metrics(sc, g, rec)["leader"]["heading_error_rms_deg"] == pytest.approx(math.degrees(0.02), rel=1e-9)


# -- the payload verdict: each threshold of STABILITY ------------------------------------------
_GOOD = {"max_tilt_deg": 1.0, "contacts": 0, "min_clearance_m": 1.0, "max_tension_N": 100.0,
         "cable_angle_deviation_deg": 1.0, "longest_all_slack_s": 0.0}
_EDGES = [("tilt", "max_tilt_deg", STABILITY["max_tilt_deg"], +1),
          ("clearance", "min_clearance_m", STABILITY["min_clearance_m"], -1),
          ("tension", "max_tension_N", STABILITY["max_tension_N"], +1),
          ("cable_angle", "cable_angle_deviation_deg", STABILITY["cable_angle_deg"], +1),
          ("all_cables_slack", "longest_all_slack_s", STABILITY["max_all_slack_s"], +1)]


@pytest.mark.parametrize("reason, key, limit, worse", _EDGES)
def test_payload_verdict_at_each_limit_and_just_beyond(reason, key, limit, worse):
    at = payload_verdict({**_GOOD, key: limit})
    beyond = payload_verdict({**_GOOD, key: limit + worse * 1e-3 * max(limit, 1.0)})
    assert at == {"stable": True, "reasons": []}  # the limit itself is within
    assert beyond == {"stable": False, "reasons": [reason]}


def test_payload_verdict_one_contact_is_too_many():
    assert payload_verdict({**_GOOD, "contacts": 1}) == {"stable": False, "reasons": ["hull_contact"]}


def test_a_running_value_is_computed_once_per_update_and_is_read_only():
    from lfmujoco.metrics.running import RunningMax, RunningRMS

    acc = RunningRMS((2, 1))
    acc.update(np.array([[[3.0], [4.0]], [[1.0], [np.nan]]]), np.ones((2, 2), bool))
    first = acc.value()
    assert acc.value() is first and not first.flags.writeable
    with pytest.raises(ValueError):
        first[0, 0] = 0.0
    np.testing.assert_allclose(first[:, 0], [np.sqrt(12.5), 1.0])
    acc.update(np.array([[[0.0]], [[3.0]]]), np.ones((2, 1), bool))  # a new block: a new value
    np.testing.assert_allclose(acc.value()[:, 0], [np.sqrt(25 / 3), np.sqrt(5.0)])
    peak = RunningMax((1,))
    assert np.isnan(peak.value()[0])
    peak.update(np.array([[2.0, 5.0]]), np.array([[True, False]]))
    assert peak.value()[0] == 2.0
