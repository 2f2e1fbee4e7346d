"""Metric definitions on arrays whose answers are known by hand: RMS (not the mean
absolute error), peaks, run lengths, the wrapped heading error, and the same result
whether a series arrives in one block or in chunks."""

import math

import numpy as np
import pytest

from lfmujoco.loop import simulate
from lfmujoco.metrics import (
    RunLength,
    RunningMax,
    RunningMean,
    RunningMin,
    RunningRMS,
    replay,
    rmse,
)
from lfmujoco.scenario import load_scenario


def _feed(stat, series, mask=None, chunks=(None,)):
    """Feed a (1, T, ...) series in the given chunk boundaries."""
    series = np.asarray(series)[None]
    mask = np.ones(series.shape[:2], bool) if mask is None else np.asarray(mask, bool)[None]
    edges = [0, *[c for c in chunks if c is not None], series.shape[1]]
    for a, b in zip(edges[:-1], edges[1:]):
        stat.update(series[:, a:b], mask[:, a:b])
    return stat


def test_rms_is_the_root_of_the_mean_square_not_the_mean_absolute_error():
    e = np.array([3.0, -4.0, 3.0, -4.0])
    assert _feed(RunningRMS((1,)), e).value()[0] == pytest.approx(math.sqrt(12.5))  # 3.536, not 3.5
    assert rmse(e[:, None])[0] == pytest.approx(math.sqrt(12.5))
    assert rmse(np.array([[1.0], [np.nan], [1.0]]))[0] == 1.0  # NaN samples left out


@pytest.mark.parametrize("chunks", [(None,), (1,), (2, 5), (3, 4, 6)])
def test_running_statistics_do_not_depend_on_the_chunking(chunks):
    x = np.array([1.0, 5.0, np.nan, -2.0, 7.0, 0.5, 3.0])
    mask = np.array([1, 1, 1, 1, 0, 1, 1], bool)  # the 7.0 does not count
    assert _feed(RunningMax((1,)), x, mask, chunks).value()[0] == 5.0
    assert _feed(RunningMin((1,)), x, mask, chunks).value()[0] == -2.0
    assert _feed(RunningMean((1,)), x, mask, chunks).value()[0] == pytest.approx((1 + 5 - 2 + 0.5 + 3) / 5)
    assert _feed(RunningRMS((1,)), x, mask, chunks).value()[0] == pytest.approx(
        math.sqrt((1 + 25 + 4 + 0.25 + 9) / 5))


def test_statistics_of_nothing_are_nan():
    x = np.array([1.0, 2.0])
    none = np.zeros(2, bool)
    for stat in (RunningMax((1,)), RunningMin((1,)), RunningMean((1,)), RunningRMS((1,))):
        assert np.isnan(_feed(stat, x, none).value()[0])


@pytest.mark.parametrize("chunks", [(None,), (2,), (1, 3, 5), (4,)])
def test_run_lengths_count_events_longest_and_total(chunks):
    flag = np.array([1, 1, 0, 1, 1, 1, 0, 1], bool)
    r = _feed(RunLength((1,)), flag, None, chunks)
    assert (r.events[0], r.longest[0], r.total[0]) == (3, 3, 6)


def test_a_masked_sample_neither_extends_nor_breaks_a_run():
    flag = np.array([1, 1, 0, 1, 1], bool)
    mask = np.array([1, 1, 0, 1, 1], bool)  # the gap is not judged
    r = _feed(RunLength((1,)), flag, mask)
    assert (r.events[0], r.longest[0], r.total[0]) == (1, 4, 4)


# -- through the accumulator, on a log with known errors ----------------------------------------
@pytest.fixture(scope="module")
def run():
    sc = load_scenario("nominal", {"duration": 50.0, "payload.enabled": False})
    res = simulate(sc, progress=False)
    return sc, res


def test_leader_rmse_and_wrapped_heading_error_of_a_known_log(run):
    sc, res = run
    rec = res.records.copy()
    n = len(rec)
    err = np.where(np.arange(n) % 2 == 0, 3.0, -4.0)  # alternating: RMS 3.536 m, mean |e| 3.5 m
    rec["hull"]["eta"][:, 0, 0] = rec["reference"][:, 0] + err
    rec["hull"]["eta"][:, 0, 1] = rec["reference"][:, 1] - 2.0 * err
    # headings either side of +-pi: 0.02 rad apart the short way, 6.26 rad the long way
    rec["reference"][:, 2] = math.pi - 0.01
    rec["hull"]["eta"][:, 0, 2] = -math.pi + 0.01
    m = replay(rec, sc, res.geometry)
    expected = math.sqrt((3.0**2 * math.ceil(n / 2) + 4.0**2 * (n // 2)) / n)
    assert m["leader"]["rmse_m"]["x"] == pytest.approx(expected, rel=1e-12)
    assert m["leader"]["rmse_m"]["y"] == pytest.approx(2 * expected, rel=1e-12)
    assert m["leader"]["heading_error_rms_deg"] == pytest.approx(math.degrees(0.02), rel=1e-9)


def test_peaks_are_the_largest_magnitudes_with_the_settle_window_apart(run):
    sc, res = run
    rec = res.records.copy()
    forces = rec["hull"]["forces"]
    forces[:] = 10.0
    early, late = 5, int(sc.settle_time / sc.control_period) + 3
    forces[early, 1, 3] = -250.0  # in the start-up window
    forces[late, 1, 4] = 120.0  # after it
    m = replay(rec, sc, res.geometry)
    f = m["followers"][0]
    assert f["peak_thrust_N"][3] == 250.0 and f["peak_thrust_N"][4] == 120.0
    assert f["peak_thrust_after_settle_N"][3] == 10.0 and f["peak_thrust_after_settle_N"][4] == 120.0
    assert m["leader"]["peak_thrust_N"] == [10.0] * 5


# -- written against the mutants cosmic-ray left alive (docs/testing.md) ------------------------
def _flat(obj, prefix=""):
    if isinstance(obj, dict):
        return {k2: v2 for k, v in obj.items() for k2, v2 in _flat(v, f"{prefix}.{k}").items()}
    if isinstance(obj, list):
        return {k2: v2 for i, v in enumerate(obj) for k2, v2 in _flat(v, f"{prefix}.{i}").items()}
    return {prefix: obj}


def _replay_in_chunks(rec, sc, geometry, edges):
    from lfmujoco.metrics import MetricsAccumulator

    acc = MetricsAccumulator([sc], geometry, [geometry])
    bounds = [0, *edges, len(rec)]
    for a, b in zip(bounds[:-1], bounds[1:]):
        acc.update(rec[None, a:b], np.ones((1, b - a), bool))
    return acc.result(0)


def test_metrics_do_not_depend_on_how_the_log_is_chunked():
    sc = load_scenario("current", {"duration": 60.0})
    res = simulate(sc, progress=False)
    rec = res.records
    whole = replay(rec, sc, res.geometry)
    for edges in ([1], [7, 8, 300], list(range(37, len(rec), 37))):
        chunked = _replay_in_chunks(rec, sc, res.geometry, edges)
        for key in ("leader", "followers", "payload", "formation", "requirements"):
            a, b = _flat(chunked[key]), _flat(whole[key])
            assert a.keys() == b.keys()
            for k in a:
                if isinstance(b[k], float):
                    assert a[k] == pytest.approx(b[k], rel=1e-12, abs=1e-12, nan_ok=True), (edges, key, k)
                else:
                    assert a[k] == b[k], (edges, key, k)


def test_thrust_rate_rms_is_the_rms_of_the_requested_wrench_s_rate(run):
    sc, res = run
    rec = res.records.copy()
    n = len(rec)
    req = rec["hull"]["wrench_requested"]
    req[:, 0, 0] = 10.0 * np.arange(n)  # surge ramp: 10 N a period, 100 N/s
    req[:, 0, 1] = np.where(np.arange(n) % 2, 5.0, -5.0)  # sway alternating: 100 N/s each way
    req[:, 0, 5] = 3.0  # yaw constant: no rate
    m = replay(rec, sc, res.geometry)["leader"]["thrust_rate_rms"]
    assert m["surge_N_per_s"] == pytest.approx(100.0, rel=1e-9)
    assert m["sway_N_per_s"] == pytest.approx(100.0, rel=1e-9)
    assert m["yaw_Nm_per_s"] == pytest.approx(0.0, abs=1e-9)
    # and across a chunk boundary the rate is the same (the last request carried over)
    chunked = _replay_in_chunks(rec, sc, res.geometry, [1, 2, 50])["leader"]["thrust_rate_rms"]
    assert chunked["surge_N_per_s"] == pytest.approx(100.0, rel=1e-9)


def test_the_payload_hangs_below_the_hulls_by_the_design_drop():
    sc = load_scenario("nominal", {"duration": 20.0})
    res = simulate(sc, progress=False, log=None)
    g = res.geometry
    drop = res.metrics["payload"]["offset_from_hull_centroid_m"]["mean_drop"]
    # hull half-height 0.40 m + cable drop + half the 0.5 m cube, below the hulls' centres
    assert drop == pytest.approx(0.40 + g.drop + 0.25, abs=0.05)


def test_the_raw_measurement_error_is_reported_per_measured_axis():
    # sensors in another order, with other noise on each: each axis gets its own error
    sc = load_scenario("current", {"duration": 20.0, "estimation.sensors": ["y", "x", "psi"],
                                   "estimation.measurement_std": [1.0, 0.2, 0.0]})
    est = simulate(sc, progress=False, log=None).metrics["leader"]["estimate"]
    assert est["measurement_rmse_m"]["x"] == pytest.approx(0.2, rel=0.2)
    assert est["measurement_rmse_m"]["y"] == pytest.approx(1.0, rel=0.2)


def test_every_reported_error_is_its_own_component_on_a_known_log():
    # each quantity gets a different known error, so a swapped index or sign shows
    sc = load_scenario("current", {"duration": 40.0})
    res = simulate(sc, progress=False)
    rec = res.records.copy()
    n = len(rec)
    lead, fol = rec["hull"][:, 0], rec["hull"][:, 1]
    truth = np.concatenate([lead["eta"], lead["nu"]], axis=-1)
    rec["estimate"] = truth + np.array([0.1, 0.2, 0.03, 0.4, 0.5, 0.06])  # a constant error per state
    rec["follower"]["desired_velocity"][:, 0, :2] = fol["nu"][:, :2] - np.array([0.7, 0.8])
    wr = rec["hull"]["wrench_requested"]
    wr[:] = 0.0
    wr[n // 2, 0, [0, 1, 5]] = [11.0, -22.0, 33.0]  # the leader's peak request per component
    rec["payload"]["position"][:, 2] = -4.0
    rec["payload"]["position"][n // 3, 2] = -6.5
    m = replay(rec, sc, res.geometry)
    est = m["leader"]["estimate"]
    assert (est["position_rmse_m"]["x"], est["position_rmse_m"]["y"]) == pytest.approx((0.1, 0.2))
    assert est["heading_rmse_deg"] == pytest.approx(math.degrees(0.03))
    assert (est["velocity_rmse_mps"]["u"], est["velocity_rmse_mps"]["v"]) == pytest.approx((0.4, 0.5))
    vel = m["followers"][0]["velocity_rmse_mps"]
    assert (vel["u"], vel["v"]) == pytest.approx((0.7, 0.8))
    assert m["leader"]["peak_wrench"] == pytest.approx({"surge_N": 11.0, "sway_N": 22.0, "yaw_Nm": 33.0})
    assert m["payload"]["max_depth_m"] == pytest.approx(6.5)


@pytest.mark.slow
@pytest.mark.parametrize("variant, within", [("segment 50 s", True), ("segment 20 s", False)])
def test_requests_within_the_limit_after_settling_on_both_sides(variant, within):
    sc = [v for v in load_scenario("segment-sweep", {"payload.enabled": False}).variants() if v.label == variant][0]
    m = simulate(sc, progress=False, log=None).metrics
    assert m["thrust_requests_within_limit_after_settle"] is within


def test_slack_spells_and_payload_acceleration_on_a_known_log():
    sc = load_scenario("current", {"duration": 30.0})
    res = simulate(sc, progress=False)
    rec = res.records.copy()
    n = len(rec)
    vec = rec["payload"]["cable_vector"]
    vec[:] = vec[0]  # both cables taut at their start, throughout
    vec[100:107, 1] *= 0.5  # the follower's cable slack for 7 periods
    rec["payload"]["velocity"][:] = 0.0
    rec["payload"]["velocity"][:, 0] = 0.05 * np.arange(n)  # 0.5 m/s^2
    m = replay(rec, sc, res.geometry)["payload"]
    assert m["longest_slack_s"] == pytest.approx([0.0, 0.7])
    assert m["slack_events"] == [0, 1]
    assert m["peak_acceleration_mps2"] == pytest.approx(0.5)


def test_cell_statistics_are_the_groups_declarations_with_followers_matched():
    from lfmujoco.metrics import cell_stats

    stats = cell_stats({"m.followers.1.rmse_m.x", "m.followers.0.station_keeping.max_error_m",
                        "m.followers.0.velocity_rmse_mps.u", "m.seed"})
    assert list(stats) == ["m.leader.rmse_m.x", "m.leader.rmse_m.y",
                           "m.leader.thrust_rate_rms_N_per_s.horizontal_mean", "m.payload.max_tilt_deg",
                           "m.payload.max_tension_N", "m.payload.min_clearance_m", "m.payload.slack_sling.worst",
                           "m.followers.0.station_keeping.max_error_m", "m.followers.1.rmse_m.x"]
    assert stats["m.payload.min_clearance_m"] == "min" and stats["m.followers.1.rmse_m.x"] == "max"


def test_every_group_declares_its_statistics_in_init():
    """No statistic is created later or with setattr: each group's attributes exist once built."""
    sc = load_scenario("current", {"duration": 2.0})
    res = simulate(sc, progress=False)
    from lfmujoco.metrics import MetricsAccumulator

    acc = MetricsAccumulator([sc], res.geometry, [res.geometry])
    before = {id(g): set(vars(g)) for g in acc.groups}
    acc.update(res.records[None], np.ones((1, len(res.records)), bool))
    acc.result(0)
    assert {id(g): set(vars(g)) for g in acc.groups} == before
    assert {type(g).__name__ for g in acc.groups} == {"Tracking", "Thrust", "StationKeeping", "LeaderEstimate",
                                                      "Payload", "Energy"}


@pytest.mark.parametrize("edges", [(), (1,), (2, 7, 50)])
def test_each_thrusters_rate_rms_is_its_delivered_force_s_change_per_control_period(edges):
    """thrust_rate_rms_N_per_s (lfmujoco/metrics/thrust.py) on a log made by hand: the
    follower's sway thruster ramps 4 N a period (40 N/s at the 0.1 s control period, not
    400 N/s at the 0.01 s physics step), thruster 4 alternates +-3 N (60 N/s), vertical
    thruster 2 alternates +-10 N (200 N/s; not in the horizontal mean, thrusters 1, 4, 5),
    the rest hold. The requested forces do something else, so a rate of the requests
    shows; a chunked log gives the same (the last force carried over)."""
    from conftest import still_records
    from lfmujoco.team import team_geometry

    sc = load_scenario("nominal", {"payload.enabled": False, "duration": 20.0})
    assert (sc.control_period, sc.timestep) == (0.1, 0.01)
    g = team_geometry(sc)
    rec = still_records(sc, g)
    k = np.arange(len(rec))
    f = rec["hull"]["forces"]
    f[:, 1, 0] = 4.0 * k
    f[:, 1, 3] = np.where(k % 2, 3.0, -3.0)
    f[:, 1, 1] = np.where(k % 2, 10.0, -10.0)
    f[:, 1, 4] = 25.0
    rec["hull"]["forces_requested"][:, 1] = np.where(k % 3 == 0, 50.0, 0.0)[:, None]  # not what was delivered
    m = _replay_in_chunks(rec, sc, g, list(edges))
    rate = m["followers"][0]["thrust_rate_rms_N_per_s"]
    np.testing.assert_allclose(rate["per_thruster"], [40.0, 200.0, 0.0, 60.0, 0.0], rtol=1e-9, atol=1e-9)
    assert rate["horizontal_mean"] == pytest.approx((40.0 + 60.0 + 0.0) / 3, rel=1e-9)
    assert m["leader"]["thrust_rate_rms_N_per_s"]["horizontal_mean"] == 0.0
