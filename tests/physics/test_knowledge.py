"""The acoustic link and the followers' own navigation, in the loop (lfmujoco/knowledge.py)."""

import json

import numpy as np
import pytest

from lfmujoco.loop import Episode, simulate
from lfmujoco.scenario import load_scenario

SHORT = {"duration": 40.0}


def _metrics(sc):
    return simulate(sc, progress=False, log=None).metrics


def test_every_link_key_at_its_default_is_the_paper_s_run_bit_for_bit():
    """Written out in full, the defaults give the same bits as the scenario without them."""
    plain = load_scenario("current", SHORT)
    spelled = load_scenario("current", {**SHORT, "link.period_s": 0.0, "link.latency_s": 0.0, "link.loss": 0.0,
                                        "link.sound_speed_mps": 1500.0, "estimation.followers": False})
    a, b = _metrics(plain), _metrics(spelled)
    for m in (a, b):
        m.pop("wall_time_s"), m.pop("realtime_factor")
    assert a == b
    assert "link" not in a["followers"][0]


def test_the_acoustic_scenario_counts_every_message():
    res = simulate(load_scenario("acoustic", SHORT), progress=False)
    fol = res.records["follower"][:, 0]
    link = res.metrics["followers"][0]["link"]
    assert link["sent"] == int(fol["sent"].sum()) == 20  # one every 2 s over 40 s
    assert link["delivered"] == int(fol["delivered"].sum())
    assert link["lost"] == int(fol["lost"].sum())
    in_flight = link["sent"] - link["delivered"] - link["lost"]
    assert in_flight in (0, 1)  # the last, sent at 38 s, may still be on its way... it arrives 0.35 s later
    assert link["age_max_s"] >= link["age_mean_s"] > 0.3  # never younger than the latency


def test_a_delivered_message_is_used_latency_plus_range_over_c_after_it_left():
    sc = load_scenario("acoustic", {**SHORT, "link.loss": 0.0, "link.latency_s": 0.42})
    res = simulate(sc, progress=False)
    fol = res.records["follower"][:, 0]
    t = res.records["t"]
    sent, got = t[fol["sent"]], t[fol["delivered"] > 0]
    delay = 0.42 + 256 / 5400.0 + 4.24 / 1500.0  # latency + time on the water + range / c, about 0.47 s
    # each used at the first control period at or after its arrival
    np.testing.assert_allclose(got[: len(sent) - 1], sent[: len(got)][: len(sent) - 1] + np.ceil(delay / 0.1) * 0.1,
                               atol=1e-9)
    assert fol["age_s"][fol["delivered"] > 0].min() == pytest.approx(np.ceil(delay / 0.1) * 0.1)


def test_with_every_message_lost_the_follower_coasts_and_the_verdict_says_so():
    sc = load_scenario("acoustic", {**SHORT, "link.loss": 1.0, "link.burst_length_s": 0.0, "link.usbl_period_s": 0.0})
    res = simulate(sc, progress=False, log=None)
    link = res.metrics["followers"][0]["link"]
    assert res.status == "completed"
    assert link["delivered"] == 0 and link["lost"] == link["sent"] == 20 and link["heard"] is False
    assert link["longest_gap_s"] == pytest.approx(40.0, abs=0.11) and link["age_max_s"] == pytest.approx(39.9)


@pytest.mark.slow
def test_delay_compensation_lowers_the_estimate_error_in_the_loop():
    # the leader without a filter sends its true state, so that the delay is all its messages lack
    base = {"duration": 80.0, "link.period_s": 2.0, "link.latency_s": 1.5}
    on = _metrics(load_scenario("nominal", base))["followers"][0]["target_estimate_rmse"]
    off = _metrics(load_scenario("nominal", {**base, "estimation.compensate_delay": False}))["followers"][0][
        "target_estimate_rmse"]
    assert np.hypot(on["x_m"], on["y_m"]) < 0.7 * np.hypot(off["x_m"], off["y_m"])  # 0.40 m against 0.68 m


@pytest.mark.slow
def test_a_seed_alone_equals_the_same_seed_in_a_batch_and_reruns_the_same():
    runs = [load_scenario("acoustic", SHORT).replace(seed=s) for s in (0, 1, 2)]
    batch = simulate(runs, progress=False, log=None)
    alone = simulate(runs[1], progress=False, log=None)
    again = simulate(runs[1], progress=False, log=None)
    for m in (batch[1].metrics, alone.metrics, again.metrics):
        m.pop("wall_time_s"), m.pop("realtime_factor")
    assert batch[1].metrics == alone.metrics == again.metrics
    assert batch[0].metrics["followers"][0]["link"] != batch[1].metrics["followers"][0]["link"]


@pytest.mark.slow
def test_the_link_draws_from_its_own_stream():
    """Turning the link on changes what the follower hears, not the leader's noise draws."""
    ideal = simulate(load_scenario("current", SHORT), progress=False)
    real = simulate(load_scenario("current", {**SHORT, "link.period_s": 1.0, "link.loss": 0.3}), progress=False)

    def noise(res):  # v of eq. (18): the measurement less the truth it measured
        return res.records["measurement"] - res.records["hull"]["eta"][:, 0]

    np.testing.assert_allclose(noise(ideal), noise(real), atol=1e-9)


def test_a_restarted_run_knows_what_a_fresh_run_knows():
    sc = load_scenario("acoustic", {**SHORT, "duration": 20.0})
    seeds = [np.random.SeedSequence(0), np.random.SeedSequence(1)]
    with Episode([sc, sc.replace(seed=1)], seeds=seeds, log="memory") as ep:
        for _ in range(37):
            ep.apply(ep.decide())
            ep.advance()
        ep.reset_runs(np.array([False, True]), seeds=[None, np.random.SeedSequence(1)])
        first = ep.decide()
        restarted = first.target_eta[1].copy(), first.own_eta[1].copy()
    with Episode([sc.replace(seed=1)], seeds=[np.random.SeedSequence(1)], log="memory") as fresh:
        req = fresh.decide()
    np.testing.assert_array_equal(restarted[0], req.target_eta[0])
    np.testing.assert_array_equal(restarted[1], req.own_eta[0])


@pytest.mark.parametrize("name, over", [
    ("chain3", {"link.period_s": 2.0, "link.latency_s": 0.3, "link.tdma": True, "link.slot_s": 1.0,
                "estimation.followers": True}),
    ("team3", {"link.period_s": 1.0, "link.latency_s": 0.2, "link.loss": 0.2, "link.burst_length_s": 3.0}),
    ("abreast", {"link.period_s": 0.5, "link.quantisation.position_m": 0.2}),
])
def test_other_teams_fly_over_a_link(name, over):
    res = simulate(load_scenario(name, {**SHORT, **over}), progress=False, log=None)
    assert res.status == "completed"
    for f in res.metrics["followers"]:
        assert f["link"]["delivered"] > 0
        assert f["target_estimate_rmse"]["x_m"] < 2.0


def test_in_a_chain_a_follower_hears_its_own_target_in_its_tdma_slot():
    from lfmujoco.link import LinkWarning

    with pytest.warns(LinkWarning, match="the TDMA cycle is 3 s"):  # 2 senders x 1.5 s, longer than the 2 s asked
        sc = load_scenario("chain3", {**SHORT, "link.period_s": 2.0, "link.tdma": True, "link.slot_s": 1.5})
        res = simulate(sc, progress=False)  # which validates its copy again
    t, fol = res.records["t"], res.records["follower"]
    np.testing.assert_allclose(t[fol["sent"][:, 0]][:3], [0.0, 3.0, 6.0], atol=1e-9)  # the leader, slot 0
    np.testing.assert_allclose(t[fol["sent"][:, 1]][:3], [1.5, 4.5, 7.5], atol=1e-9)  # the middle hull, slot 1


@pytest.mark.slow
def test_a_path_with_turns_is_followed_over_the_link():
    turns = {**SHORT, "duration": 120.0, "trajectory.waypoints": [[0, 0, 0], [10, 0, 1.5], [10, 10, 3.0], [0, 10, -1.5]],
             "trajectory.segment_times": [30.0, 30.0, 30.0]}
    m = _metrics(load_scenario("acoustic", turns))
    f = m["followers"][0]
    # 20 % of the messages lost in bursts of 6 s while the leader turns at up to 0.1 rad/s
    assert f["target_estimate_rmse"]["psi_deg"] < 15.0 and f["own_estimate_rmse"]["psi_deg"] < 1.0
    assert m["requirements"]["follower_rmse"]
    lossless = _metrics(load_scenario("acoustic", {**turns, "link.loss": 0.0}))["followers"][0]
    assert lossless["target_estimate_rmse"]["psi_deg"] < 0.5 * f["target_estimate_rmse"]["psi_deg"]


@pytest.mark.slow
def test_the_link_reaches_the_figures_the_time_series_and_the_summary(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from lfmujoco.outputs import timeseries_columns
    from lfmujoco.plots import plot_link, save_figures
    from lfmujoco.summaries import summary_markdown

    sc = load_scenario("acoustic", {"duration": 12.0})
    res = simulate(sc, progress=False)
    names = [p.name for p in save_figures(res, tmp_path)]
    assert "link.png" in names
    cols = timeseries_columns(res.records, res.geometry.names)
    np.testing.assert_array_equal(cols["follower_delivered"], res.records["follower"]["delivered"][:, 0])
    np.testing.assert_array_equal(cols["follower_target_est_x_m"], res.records["follower"]["target_estimate"][:, 0, 0])
    text = summary_markdown([res.metrics], sc)
    link = res.metrics["followers"][0]["link"]
    assert f"| {link['sent']}, {link['delivered']}, {link['lost']} |" in text
    ideal = simulate(load_scenario("current", {"duration": 2.0}), progress=False)
    with monkeypatch.context() as m:  # which figures save_figures writes, not their pixels (drawn above)
        m.setattr(Figure, "savefig", lambda self, *args, **kwargs: None)
        assert "link.png" not in [p.name for p in save_figures(ideal, tmp_path / "ideal")]
    assert "messages sent" not in summary_markdown([ideal.metrics], ideal.scenario)
    with pytest.raises(ValueError, match="no acoustic link"):
        plot_link(ideal)


# -- TeamKnowledge alone, against closed forms (issue 37's planted faults) -----------------

#: The planar model of the tests' hulls (Minerva's, eq. (11)).
MASS, DAMPING = (753.0, 762.0, 107.31), (29.0, 41.0, 45.0)


def _knowledge(over):
    """The TeamKnowledge of one run of the nominal pair over a link ``over``, started with
    the leader at the origin and the follower 4.24 m behind."""
    from lfmujoco.knowledge import TeamKnowledge

    sc = load_scenario("nominal", over)
    k = TeamKnowledge([sc], [0], 2, [np.random.SeedSequence(0)], MASS, DAMPING)
    return k, sc.control_period


def _straight(t, u=0.5, v=0.1, psi=0.3):
    """The leader on a straight line at constant body velocity (u, v, 0): (eta, nu, position),
    each (1, 2, 3), the follower still, 4.24 m behind its start."""
    c, s = np.cos(psi), np.sin(psi)
    eta = np.array([[[(u * c - v * s) * t, (u * s + v * c) * t, psi], [-4.24, 0.0, 0.0]]])
    nu = np.array([[[u, v, 0.0], [0.0, 0.0, 0.0]]])
    return eta, nu, eta.copy()


def test_a_target_at_constant_velocity_is_known_exactly_though_its_messages_arrive_late():
    """Each message, 0.35 s + range / c late, is the leader's state at its send time: applied
    there and carried forward by the constant-velocity model, the estimate is the truth at
    every period. So is each exact USBL fix, made at its own period. A message one period
    stale, applied as if sent on arrival, or a fix made before the period's prediction, is
    centimetres off."""
    k, dt = _knowledge({"link.period_s": 1.0, "link.latency_s": 0.35, "estimation.target_model": "constant_velocity",
                        "estimation.message_cov": [1e-8] * 6, "link.usbl_period_s": 0.7,
                        "link.usbl_range_std_m": 0.0, "link.usbl_bearing_std_rad": 0.0})
    eta, nu, _ = _straight(0.0)
    k.reset(np.ones(1, bool), eta, nu)
    heard = 0
    for n in range(60):
        eta, nu, pos = _straight(n * dt)
        known = k.step(np.full(1, n * dt), eta, nu, pos, eta[:, 0], nu[:, 0])
        heard += int(known.link.delivered[0, 0])
        np.testing.assert_allclose(known.target_eta[0, 0], eta[0, 0], rtol=0, atol=1e-9, err_msg=f"t = {n * dt:.1f} s")
        np.testing.assert_allclose(known.target_nu[0, 0], nu[0, 0], rtol=0, atol=1e-9)
    assert heard == 6  # sent at 0, 1, ..., 5 s, each heard at 0.4 s after


def test_usbl_fixes_come_once_per_usbl_period_s():
    k, dt = _knowledge({"link.usbl_period_s": 2.0})
    eta, nu, pos = _straight(0.0)
    k.reset(np.ones(1, bool), eta, nu)
    fixes, real = [], k.target.correct_range_bearing

    def spy(z, observer, R, rows):
        fixes.append(round(n * dt, 6))
        real(z, observer, R, rows)

    k.target.correct_range_bearing = spy
    for n in range(101):
        eta, nu, pos = _straight(n * dt)
        k.step(np.full(1, n * dt), eta, nu, pos, eta[:, 0], nu[:, 0])
    assert fixes == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
