"""The acoustic link (lfmujoco/link.py): schedule, delay, loss, TDMA, quantisation, seeds."""

import numpy as np
import pytest

from lfmujoco.link import AcousticLink, LinkParams, burst_transitions, link_seed
from lfmujoco.scenario import ScenarioError, load_scenario

DT = 0.1


def _run(params, n_periods, *, targets=(0,), n_hulls=2, seeds=(0,), positions=None, states=None):
    """Step a link for ``n_periods``; return it and per-period (sent, lost, delivered)."""
    link = AcousticLink(params, list(targets), n_hulls, DT, [np.random.default_rng(s) for s in seeds])
    R = len(seeds)
    if positions is None:
        positions = np.zeros((R, n_hulls, 3))
        positions[:, 1:, 0] = -np.arange(1, n_hulls) * 15.0  # followers 15, 30 m behind
    states = np.zeros((R, n_hulls, 6)) if states is None else states
    log = []
    for k in range(n_periods):
        d = link.step(np.full(R, k * DT), states, positions)
        log.append((d.sent.copy(), d.lost.copy(), d.delivered.copy(), d.messages))
    return link, log


def _counts(log):
    sent = sum(s for s, _, _, _ in log)
    lost = sum(lo for _, lo, _, _ in log)
    delivered = sum(np.vectorize(len, otypes=[int])(np.array(m, dtype=object)) if False else
                    np.array([[len(m[r][i]) for i in range(len(m[r]))] for r in range(len(m))]) for *_, m in log)
    return sent, lost, delivered


def test_a_message_is_sent_once_per_period_from_t_zero():
    _, log = _run(LinkParams(period_s=2.0), 101)
    times = [k * DT for k, (s, *_) in enumerate(log) if s[0, 0]]
    np.testing.assert_allclose(times, [0.0, 2.0, 4.0, 6.0, 8.0, 10.0], atol=1e-9)


def test_a_message_arrives_latency_plus_range_over_c_after_it_was_sent():
    p = LinkParams(period_s=1.0, latency_s=0.25, sound_speed_mps=1480.0)
    link, log = _run(p, 15)
    assert link.last_stamp[0, 0] == pytest.approx(1.0)
    assert link.last_arrival[0, 0] - link.last_stamp[0, 0] == pytest.approx(0.25 + 15.0 / 1480.0, abs=1e-12)
    # and it is used at the first control period at or after its arrival: t = 1.3 s, not 1.2 s
    delivered_at = [round(k * DT, 6) for k, (_, _, d, _) in enumerate(log) if d[0, 0]]
    assert delivered_at == [0.3, 1.3]


def test_the_range_is_taken_at_send_time_for_each_receiver():
    p = LinkParams(period_s=1.0, latency_s=0.0, sound_speed_mps=1500.0)
    link, _ = _run(p, 3, targets=(0, 0), n_hulls=3)
    np.testing.assert_allclose(link.last_arrival[0] - link.last_stamp[0], [15.0 / 1500, 30.0 / 1500], atol=1e-12)


def test_every_message_is_delivered_or_lost_or_still_on_its_way():
    p = LinkParams(period_s=0.5, latency_s=0.35, p_good_to_bad=0.3, p_bad_to_good=0.5)
    link, log = _run(p, 400, targets=(0, 1), n_hulls=3, seeds=(0, 1, 2))
    sent, lost, delivered = _counts(log)
    in_flight = np.array([[len(link._pending[r][i]) for i in range(2)] for r in range(3)])
    np.testing.assert_array_equal(sent, delivered + lost + in_flight)
    assert lost.sum() > 0 and delivered.sum() > 0


@pytest.mark.slow
@pytest.mark.parametrize("loss, burst_s", [(0.2, 0.0), (0.2, 0.6), (0.5, 1.0)])
def test_the_long_run_loss_and_burst_length_match_their_settings(loss, burst_s):
    period = DT  # a message every period: 10 000 messages
    p_gb, p_bg = burst_transitions(loss, burst_s, period)
    _, log = _run(LinkParams(period_s=period, p_good_to_bad=p_gb, p_bad_to_good=p_bg), 10_000)
    outcome = np.array([lo[0, 0] for s, lo, _, _ in log if s[0, 0]])  # one per message
    n = len(outcome)
    # the lost fraction within 4 standard errors (bursts inflate the variance by about the burst length)
    burst_msgs = max(1.0, burst_s / period)
    se = np.sqrt(loss * (1 - loss) / n * (2 * burst_msgs))
    assert abs(outcome.mean() - loss) < 4 * se
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], outcome.astype(int), [0]]))))[::2]
    expected = 1.0 / (1.0 - loss) if burst_s == 0 else burst_msgs
    assert runs.mean() == pytest.approx(expected, rel=0.1)


def test_loss_one_delivers_nothing_and_loss_zero_everything():
    _, none = _run(LinkParams(period_s=1.0, p_good_to_bad=1.0, p_bad_to_good=0.0), 100)
    assert not any(d.any() for _, _, d, _ in none)
    _, all_ = _run(LinkParams(period_s=1.0), 102)  # the last, sent at 10 s, arrives at 10.01 s
    assert sum(d[0, 0] for _, _, d, _ in all_) == 11


def test_tdma_gives_each_sender_its_slot_and_a_longer_cycle_for_more_senders():
    # a chain: the leader (0) is heard by follower1, follower1 (1) by follower2
    p = LinkParams(period_s=1.0, tdma=True, slot_s=0.8)
    _, log = _run(p, 41, targets=(0, 1), n_hulls=3)
    leader = [round(k * DT, 6) for k, (s, *_) in enumerate(log) if s[0, 0]]
    middle = [round(k * DT, 6) for k, (s, *_) in enumerate(log) if s[0, 1]]
    assert leader == [0.0, 1.6, 3.2]  # cycle max(1.0, 2 x 0.8) = 1.6 s
    assert middle == [0.8, 2.4, 4.0]


def test_fields_are_quantised_to_their_resolution():
    p = LinkParams(period_s=1.0, quantisation=(0.5, 0.5, 0.1, 0.05, 0.05, 0.0))
    states = np.array([[[1.26, -0.74, 0.333, 0.12, -0.02, 0.0123], [0.0] * 6]])
    link, log = _run(p, 1, states=states)
    link2 = AcousticLink(p, [0], 2, DT, [np.random.default_rng(0)])
    np.testing.assert_allclose(link2.quantise(states)[0, 0], [1.5, -0.5, 0.3, 0.1, -0.0, 0.0123], atol=1e-12)


def test_a_run_draws_the_same_alone_and_inside_a_batch():
    p = LinkParams(period_s=0.5, latency_s=0.2, p_good_to_bad=0.4, p_bad_to_good=0.4)
    _, alone = _run(p, 300, seeds=(7,))
    _, batch = _run(p, 300, seeds=(3, 7, 11))
    for (s1, l1, d1, _), (s3, l3, d3, _) in zip(alone, batch):
        np.testing.assert_array_equal(l1[0], l3[1])
        np.testing.assert_array_equal(d1[0], d3[1])


def test_the_link_stream_is_its_own():
    seq = np.random.SeedSequence(5)
    child = link_seed(seq)
    assert child.spawn_key == (0x4C494E4B,) and seq.n_children_spawned == 0
    assert not np.array_equal(np.random.default_rng(child).random(4), np.random.default_rng(seq).random(4))


def test_a_restarted_run_starts_its_schedule_and_queue_over():
    p = LinkParams(period_s=1.0, latency_s=0.5)
    link = AcousticLink(p, [0], 2, DT, [np.random.default_rng(0)])
    pos, st = np.zeros((1, 2, 3)), np.zeros((1, 2, 6))
    for k in range(13):
        link.step(np.full(1, k * DT), st, pos)
    link.reset(np.array([True]))
    assert link._pending[0][0] == [] and link.last_stamp[0, 0] == 0.0
    fresh = AcousticLink(p, [0], 2, DT, [np.random.default_rng(0)])
    for k in range(8):
        a, b = link.step(np.full(1, k * DT), st, pos), fresh.step(np.full(1, k * DT), st, pos)
        np.testing.assert_array_equal(a.sent, b.sent)
        np.testing.assert_array_equal(a.delivered, b.delivered)


@pytest.mark.parametrize("key, value, words", [
    ("link.period_s", -1.0, "link.period_s"),
    ("link.period_s", 0.05, "at least one control_period"),
    ("link.latency_s", float("nan"), "link.latency_s"),
    ("link.loss", 1.5, "link.loss"),
    ("link.loss", -0.1, "link.loss"),
    ("link.sound_speed_mps", 0.0, "link.sound_speed_mps"),
    ("link.burst_length_s", -2.0, "link.burst_length_s"),
    ("link.usbl_period_s", 0.01, "link.usbl_period_s"),
    ("link.slot_s", -0.5, "link.slot_s"),
    ("link.quantisation.heading_rad", -0.1, "link.quantisation.heading_rad"),
    ("link.tdma", True, "link.tdma needs"),
    ("link.message_bits", 256, "bit_rate_bps"),
    ("link.gilbert_elliott", {"p_good_to_bad": 1.2, "p_bad_to_good": 0.5}, "p_good_to_bad"),
    ("link.usbl_range_std_m", -0.1, "link.usbl_range_std_m"),
    ("estimation.follower_sensors", [], "follower_sensors"),
    ("estimation.follower_sensors", ["x", "x"], "follower_sensors"),
    ("estimation.follower_sensors", ["z"], "follower_sensors"),
    ("estimation.follower_measurement_std", [0.1, 0.1], "follower_measurement_std"),
    ("estimation.follower_measurement_std", -1.0, "follower_measurement_std"),
    ("estimation.follower_measurement_cov", 0.0, "follower_measurement_cov"),
    ("estimation.follower_process_psd", [0.1, 0.1, 0.1, 0.1, 0.1, -0.1], "follower_process_psd"),
    ("estimation.target_model", "kalman", "target_model"),
    ("estimation.target_process_psd", 0.0, "target_process_psd"),
    ("estimation.message_cov", float("nan"), "message_cov"),
])
def test_bad_link_values_are_refused_with_the_key_named(key, value, words):
    with pytest.raises(ScenarioError, match=words.replace(".", r"\.")):
        load_scenario("current", {key: value})


def test_both_ways_of_giving_the_losses_at_once_are_refused():
    with pytest.raises(ScenarioError, match="link.gilbert_elliott or link.loss"):
        load_scenario("current", {"link.loss": 0.2, "link.gilbert_elliott": {"p_good_to_bad": 0.1,
                                                                              "p_bad_to_good": 0.5}})


def test_bursts_too_short_for_the_loss_are_refused():
    with pytest.raises(ScenarioError, match="burst_length_s"):
        load_scenario("current", {"link.period_s": 2.0, "link.loss": 0.9, "link.burst_length_s": 4.0})


def test_the_defaults_are_the_ideal_link_and_any_key_makes_it_real():
    assert load_scenario("current").link.ideal
    for key, value in [("link.period_s", 1.0), ("link.latency_s", 0.1), ("link.loss", 0.1),
                       ("link.quantisation.position_m", 0.1), ("link.usbl_period_s", 1.0)]:
        assert not load_scenario("current", {key: value}).link.ideal, key


# -- burst lengths in seconds, as the loop builds the link (issue 37) -----------------------

#: The planar model of the tests' hulls (Minerva's, eq. (11)); the link does not use it.
MASS, DAMPING = (753.0, 762.0, 107.31), (29.0, 41.0, 45.0)


def _loop_link(sc, n_runs):
    """The link of ``n_runs`` runs of ``sc``, built as the loop builds it (TeamKnowledge, the
    team's own targets), and its targets."""
    from lfmujoco.knowledge import TeamKnowledge
    from lfmujoco.team import team_geometry

    g = team_geometry(sc)
    seeds = [np.random.SeedSequence(s) for s in range(n_runs)]
    k = TeamKnowledge([sc.replace(seed=s) for s in range(n_runs)], g.targets[1:], g.n_hulls, seeds, MASS, DAMPING)
    return k.link, g


def _bursts_s(link, n_hulls, n_periods, dt):
    """Every complete burst of losses of every receiver, in seconds from the send time of its
    first lost message to that of the next message that got through; and the lost fraction."""
    R, F = link.n_runs, link.n_followers
    positions = np.zeros((R, n_hulls, 3))
    positions[:, :, 0] = -4.24 * np.arange(n_hulls)
    states = np.zeros((R, n_hulls, 6))
    times = [[[] for _ in range(F)] for _ in range(R)]
    lost = [[[] for _ in range(F)] for _ in range(R)]
    for k in range(n_periods):
        d = link.step(np.full(R, k * dt), states, positions)
        for r, i in zip(*np.nonzero(d.sent)):
            times[r][i].append(k * dt)
            lost[r][i].append(bool(d.lost[r, i]))
    bursts, n_lost, n_sent = [], 0, 0
    for r in range(R):
        for i in range(F):
            t, lo = np.array(times[r][i]), np.array(lost[r][i])
            n_lost, n_sent = n_lost + lo.sum(), n_sent + len(lo)
            edges = np.diff(np.concatenate([[0], lo.astype(int), [0]]))
            starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # ends: the next one through
            bursts += [t[e] - t[s] for s, e in zip(starts, ends) if e < len(t)]
    return np.array(bursts), n_lost / n_sent


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::lfmujoco.link.LinkWarning")  # the TDMA cases' cycle is longer than period_s
@pytest.mark.parametrize("over, burst_s", [
    # the case: 2 senders x 0.15 s slots, a 0.3 s cycle: bursts of two messages
    ({"link.period_s": 0.2, "link.tdma": True, "link.slot_s": 0.15, "link.loss": 0.2, "link.burst_length_s": 0.6},
     0.6),
    # every control period with TDMA: still a 0.3 s cycle, three messages
    ({"link.tdma": True, "link.slot_s": 0.15, "link.loss": 0.2, "link.burst_length_s": 0.9}, 0.9),
    # no TDMA, every control period: three messages of 0.1 s
    ({"link.latency_s": 0.2, "link.loss": 0.2, "link.burst_length_s": 0.3}, 0.3),
    # no TDMA: one message per period_s (not per control period), three messages
    ({"link.period_s": 0.5, "link.loss": 0.2, "link.burst_length_s": 1.5}, 1.5),
    # independent losses: runs of 1 / (1 - loss) messages of 0.5 s on average
    ({"link.period_s": 0.5, "link.loss": 0.2}, 0.5 / (1 - 0.2)),
], ids=["tdma", "tdma-every-period", "every-period", "no-tdma", "independent"])
def test_a_burst_lasts_burst_length_s_in_seconds_with_or_without_tdma(over, burst_s):
    sc = load_scenario("chain3", over)  # a chain: the leader and the middle hull send
    link, g = _loop_link(sc, 16)
    bursts, lost = _bursts_s(link, g.n_hulls, 6000, sc.control_period)
    se = bursts.std() / np.sqrt(len(bursts))
    print(f"mean burst {bursts.mean():.4f} s (expected {burst_s:.4f} s), se {se:.4f} s, {len(bursts)} bursts, "
          f"lost {lost:.4f}")
    assert abs(bursts.mean() - burst_s) < 4 * se, (bursts.mean(), burst_s, se)
    assert 4 * se < 0.1 * burst_s  # enough bursts to tell 0.6 s from the 0.9 s of the wrong spacing
    # the long-run loss is still link.loss (bursts inflate its variance by about their length)
    n = 16 * 2 * 6000 * sc.control_period / link._cycle[0]
    assert abs(lost - 0.2) < 4 * np.sqrt(0.2 * 0.8 / n * 2 * max(1.0, burst_s / link._cycle[0]))


def test_the_time_on_the_water_is_message_bits_over_bit_rate():
    sc = load_scenario("current", {"link.period_s": 2.0, "link.latency_s": 0.3, "link.bit_rate_bps": 80.0,
                                   "link.message_bits": 64})
    p = LinkParams.from_settings(sc.link, sc.control_period, 1)
    link, _ = _run(p, 15)  # sent at 0 s, here at 1.11 s
    # 0.3 s latency + 64 bits / 80 bit/s + 15 m / 1500 m/s [Freitag et al. 2005: FH-FSK at 80 bps]
    assert link.last_arrival[0, 0] - link.last_stamp[0, 0] == pytest.approx(0.3 + 0.8 + 0.01, abs=1e-12)


def test_the_travel_time_is_the_range_at_send_time_though_the_receiver_moves():
    """A message sent at t = 0 with the receiver 15 m away travels 10 ms, however far the
    receiver goes before it arrives; and one sent from 600 m, 0.4 s, however close it comes."""
    p = LinkParams(period_s=10.0, latency_s=0.25, sound_speed_mps=1500.0)
    for at_send, after in ((15.0, 600.0), (600.0, 15.0)):
        link = AcousticLink(p, [0], 2, DT, [np.random.default_rng(0)])
        states = np.zeros((1, 2, 6))
        delivered_at = []
        for k in range(12):
            positions = np.zeros((1, 2, 3))
            positions[0, 1, 0] = -(at_send if k == 0 else after)  # moved right after the send
            if link.step(np.full(1, k * DT), states, positions).delivered[0, 0]:
                delivered_at.append(k)
        travel = 0.25 + at_send / 1500.0
        assert link.last_arrival[0, 0] - link.last_stamp[0, 0] == pytest.approx(travel, abs=1e-12)
        # at the first control period at or after its arrival: 0.3 s or 0.7 s; the range
        # at receipt would give 0.7 s or 0.3 s
        assert delivered_at == [int(np.ceil(travel / DT - 1e-9))], (at_send, delivered_at)


# -- refused and warned timings (issue 37) --------------------------------------------------

@pytest.mark.parametrize("over, words", [
    # a slot longer than the period: the cycle would silently grow to 5 s
    ({"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 5.0},
     r"link\.slot_s \(5 s\) is longer than link\.period_s \(2 s\)"),
    # the slot is the time on the water: 256 bits at 80 bit/s, 3.2 s
    ({"link.period_s": 2.0, "link.tdma": True, "link.bit_rate_bps": 80.0, "link.message_bits": 256},
     r"link\.message_bits / link\.bit_rate_bps \(3\.2 s.*longer than link\.period_s \(2 s\)"),
    # a message that does not fit its slot: 256 bits at 5400 bit/s is 47 ms, in 10 ms
    ({"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 0.01, "link.bit_rate_bps": 5400.0,
      "link.message_bits": 256},
     r"link\.message_bits \(256\) at link\.bit_rate_bps \(5400\) is 47\.41 ms .* link\.slot_s \(10 ms\)"),
], ids=["slot-longer-than-period", "time-on-the-water-longer-than-period", "message-longer-than-slot"])
def test_a_tdma_slot_that_does_not_fit_is_refused_naming_the_keys(over, words):
    with pytest.raises(ScenarioError, match=words):
        load_scenario("chain3", over)


def test_a_slot_that_just_fits_is_accepted_without_a_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a LinkWarning would fail here
        # one sender, a slot as long as the period; a message as long as its slot
        load_scenario("current", {"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 2.0})
        load_scenario("chain3", {"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 256 / 5400.0,
                                 "link.bit_rate_bps": 5400.0, "link.message_bits": 256})
        load_scenario("chain3", {"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 1.0})  # cycle 2 s


def test_a_tdma_cycle_longer_than_the_period_is_accepted_with_a_warning_saying_so():
    from lfmujoco.link import LinkWarning

    with pytest.warns(LinkWarning, match=r"the TDMA cycle is 3 s \(2 senders x a 1\.5 s slot\), longer than "
                                         r"link\.period_s \(2 s\)"):
        load_scenario("chain3", {"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 1.5})


@pytest.mark.filterwarnings("ignore::lfmujoco.link.LinkWarning")
def test_bursts_are_checked_in_the_messages_of_the_cycle():
    # 4 s bursts: 2 messages of link.period_s = 2 s, but 1.33 of the 3 s TDMA cycle: too
    # short for 60 % loss (at least 1.5 messages)
    with pytest.raises(ScenarioError, match=r"link\.burst_length_s = 4\.0 s \(1\.33333 messages, one every 3 s\)"):
        load_scenario("chain3", {"link.period_s": 2.0, "link.tdma": True, "link.slot_s": 1.5, "link.loss": 0.6,
                                 "link.burst_length_s": 4.0})
    # every control period: 0.5 s bursts are 5 messages of 0.1 s, enough for 60 % loss
    sc = load_scenario("current", {"link.loss": 0.6, "link.burst_length_s": 0.5})
    assert LinkParams.from_settings(sc.link, sc.control_period, 1).p_bad_to_good == pytest.approx(0.2)
