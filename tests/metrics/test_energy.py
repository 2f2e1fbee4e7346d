"""The energy group (lfmujoco/metrics/energy.py) against closed forms: a constant-thrust
hold costs P t, reversals are counted across zeros and block boundaries, and the power
curve passes through the T200's published full-throttle point. Records are built by
hand, so every expected value is worked out here, independently of the loop."""

import math

import numpy as np
import pytest

from lfmujoco.metrics import MetricsAccumulator
from lfmujoco.metrics.energy import (MINERVA_F_MAX_N, MINERVA_P_MAX_W, T200_POWER_W, T200_THRUST_N,
                                     electrical_power)
from lfmujoco.scenario import load_scenario
from lfmujoco.team import team_geometry
from conftest import still_records

DURATION = 40.0  # s


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario("nominal", {"payload.enabled": False, "duration": DURATION})
    return sc, team_geometry(sc)


_records = still_records  # a still team exactly on its reference and stations (conftest)


def _metrics(sc, g, rec, edges=()):
    acc = MetricsAccumulator([sc], g, [g])
    for a, b in zip((0, *edges), (*edges, len(rec))):
        acc.update(rec[None, a:b], np.ones((1, b - a), bool))
    return acc.result(0)


def test_power_curve_passes_through_the_t200_and_scales_at_equal_disk_loading():
    assert math.isclose(electrical_power(T200_THRUST_N, f_max=T200_THRUST_N, p_max=T200_POWER_W), 390.0)
    # equal disk loading: full-throttle power per newton is the T200's
    assert math.isclose(MINERVA_P_MAX_W / MINERVA_F_MAX_N, T200_POWER_W / T200_THRUST_N)
    # momentum theory: doubling the force costs 2^1.5 the power, either direction
    assert math.isclose(electrical_power(-200.0) / electrical_power(100.0), 2.0 ** 1.5)
    assert electrical_power(0.0) == 0.0


def test_constant_thrust_hold_costs_power_times_time(setup):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["forces"][:, 1] = [150.0, -150.0, 150.0, 150.0, -150.0]  # the follower, every period
    m = _metrics(sc, g, rec)
    p = 5 * MINERVA_P_MAX_W * (150.0 / MINERVA_F_MAX_N) ** 1.5  # W, five thrusters
    f = m["followers"][0]
    assert math.isclose(f["energy_Wh"], p * DURATION / 3600.0, rel_tol=1e-12)
    assert math.isclose(f["power_mean_W"], p, rel_tol=1e-12)
    assert math.isclose(f["power_peak_W"], p, rel_tol=1e-12)
    assert f["reversals_per_min"] == 0.0
    assert m["leader"]["energy_Wh"] == 0.0 and m["leader"]["power_peak_W"] == 0.0


@pytest.mark.parametrize("edges", [(), (1,), (3, 4, 5, 201)])
def test_reversals_count_sign_changes_across_zeros_and_blocks(setup, edges):
    sc, g = setup
    rec = _records(sc, g)
    f = rec["hull"]["forces"]
    f[:6, 0, 0] = [50.0, 0.0, -50.0, -10.0, 0.0, 20.0]  # + 0 - - 0 +: two reversals
    f[6:, 0, 0] = 20.0
    f[:, 0, 3] = np.where(np.arange(len(rec)) % 2, 80.0, -80.0)  # every period: len - 1 reversals
    m = _metrics(sc, g, rec, edges)
    expected = (2 + len(rec) - 1) / (DURATION / 60.0)
    assert math.isclose(m["leader"]["reversals_per_min"], expected, rel_tol=1e-12)


def test_energy_is_the_same_however_the_log_is_chunked(setup):
    sc, g = setup
    rec = _records(sc, g)
    rng = np.random.default_rng(0)
    rec["hull"]["forces"] = rng.uniform(-300.0, 300.0, rec["hull"]["forces"].shape)
    whole, chunked = _metrics(sc, g, rec)["followers"][0], _metrics(sc, g, rec, (7, 150))["followers"][0]
    for key in ("energy_Wh", "power_mean_W", "power_peak_W", "reversals_per_min"):
        assert math.isclose(whole[key], chunked[key], rel_tol=1e-12), key


def test_energy_columns_reach_the_sweep_and_summary_for_every_hull():
    from lfmujoco.metrics import cell_stats, summary_rows

    cols = {"m.leader.energy_Wh", "m.followers.1.reversals_per_min", "m.followers.0.power_peak_W", "m.seed"}
    stats = cell_stats(cols)
    assert all(stats[c] == "max" for c in cols - {"m.seed"}) and "m.seed" not in stats
    m = {"followers": [{"name": "follower", "energy_Wh": 1.0, "power_peak_W": 2.0, "reversals_per_min": 3.0}],
         "leader": {"energy_Wh": 1.0, "power_peak_W": 2.0, "reversals_per_min": 3.0}}
    paths = [p for _, p, _ in summary_rows(m)]
    for hull in ("leader", "followers.0"):
        for key in ("energy_Wh", "power_peak_W", "reversals_per_min"):
            assert f"{hull}.{key}" in paths


def _power_by_hand(f):
    """W, written out here rather than read from energy.py: momentum theory's
    P_max (|F| / F_max)^1.5 with Minerva's F_max = 340 N (paper Sec. 3) and the T200's
    390 W at 5.25 kgf (16 V, its data sheet) scaled at equal disk loading,
    P_max = 390 W x 340 N / 51.49 N."""
    f_t200 = 5.25 * 9.80665  # N
    p_max = 390.0 * 340.0 / f_t200  # W
    return p_max * (np.abs(f) / 340.0) ** 1.5


def test_a_saturated_request_costs_the_delivered_force_not_the_requested_one(setup):
    sc, g = setup
    rec = _records(sc, g)
    rec["hull"]["forces_requested"][:, 1, 3] = 450.0  # asked, beyond the 300 N limit
    rec["hull"]["forces"][:, 1, 3] = 300.0  # delivered
    f = _metrics(sc, g, rec)["followers"][0]
    assert math.isclose(f["energy_Wh"], _power_by_hand(300.0) * DURATION / 3600.0, rel_tol=1e-12)
    assert math.isclose(f["power_peak_W"], _power_by_hand(300.0), rel_tol=1e-12)


def test_energy_in_a_closed_loop_is_the_delivered_forces_power_summed_by_hand():
    """`current` with the realistic thrusters (lag, slew, dead band, a weaker reverse), 20 s,
    its log kept: each hull's energy is sum over periods and thrusters of P(F) T, F the
    logged delivered force held over the 0.1 s period, computed here from the log. The
    requested forces differ from the delivered ones (lag and slew), by more than 5 % in
    energy, so an energy of the requests would fail."""
    from lfmujoco.loop import simulate

    sc = load_scenario("current", {"thrusters": "realistic", "duration": 20.0})
    res = simulate(sc, progress=False)
    hull = res.records["hull"]  # (T, H, 5)
    delivered = _power_by_hand(hull["forces"]).sum(axis=(0, 2)) * sc.control_period / 3600.0  # Wh per hull
    requested = _power_by_hand(hull["forces_requested"]).sum(axis=(0, 2)) * sc.control_period / 3600.0
    m = res.metrics
    got = np.array([m["leader"]["energy_Wh"]] + [f["energy_Wh"] for f in m["followers"]])
    np.testing.assert_allclose(got, delivered, rtol=1e-12)
    assert np.all(np.abs(requested / delivered - 1.0) > 0.05)  # the two differ: the test can fail
    per = np.array(m["followers"][0]["energy_per_thruster_Wh"])
    np.testing.assert_allclose(per, _power_by_hand(hull["forces"][:, 1]).sum(axis=0) * sc.control_period / 3600.0,
                               rtol=1e-12)
