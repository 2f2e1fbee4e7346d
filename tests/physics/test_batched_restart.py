"""A run restarted inside a batch (``Episode.reset_runs``, the RL autoreset path) runs on
its own clock and equals a fresh run of the same seed, period by period.

The comparison is with an independent Episode of that one run, started fresh. A restart
that kept the batch's clock for any part (the reference one period late, the noise or
the link drawing on from where the old run left them, the link's schedule or the USBL
fixes due at the batch's time) makes the records differ within a few periods.
"""

import numpy as np
import pytest

from lfmujoco.loop import Episode
from lfmujoco.scenario import load_scenario

# The acoustic link with a message every 0.5 s, 30 % lost, and a USBL fix every 0.5 s: within
# the 3 s compared below the link sends, loses and delivers, and the fixes come in.
OVER = {"duration": 6.0, "link.period_s": 0.5, "link.loss": 0.3, "link.burst_length_s": 0.0,
        "link.usbl_period_s": 0.5}
BEFORE = 13  # periods run 1 flies before its restart (not a multiple of the link's 5)
AFTER = 30  # periods compared after it
# what decide() returns; the follower's estimate of its target, and all that it steers, differ
FIELDS = ("reference", "reference_velocity", "disturbance",
          *("target_eta", "target_nu", "own_eta", "own_nu", "leader_eta",
                                                    "leader_nu", "horizontal", "vertical"))
NAMES = ("reference", "reference_velocity", "disturbance", "target_eta", "target_nu", "own_eta", "own_nu",
         "leader_eta", "leader_nu", "horizontal", "vertical")


def _periods(ep, run, n):
    """What ``decide()`` returns for ``run`` over ``n`` periods."""
    got = []
    for _ in range(n):
        req = ep.decide()
        got.append({f: np.array(getattr(req, f)[run]) for f in NAMES})
        ep.apply(req)
        ep.advance()
    return got


def _restart(sc):
    """Run 1 of a batch of 2 restarted after BEFORE periods, and the same run fresh: what each
    decides for AFTER periods, and their logs over those periods."""
    one = sc.replace(seed=1)
    with Episode([sc, one], seeds=[np.random.SeedSequence(0), np.random.SeedSequence(1)], log="memory") as ep:
        _periods(ep, 1, BEFORE)
        ep.reset_runs(np.array([False, True]), seeds=[None, np.random.SeedSequence(1)])
        assert ep.steps.tolist() == [BEFORE, 0]
        restarted = _periods(ep, 1, AFTER)
        batch_log = ep.finish()[1].records
    with Episode([one], seeds=[np.random.SeedSequence(1)], log="memory") as fresh:
        alone = _periods(fresh, 0, AFTER)
        fresh_log = fresh.finish()[0].records
    return restarted, alone, batch_log[len(batch_log) - AFTER:], fresh_log[:AFTER]


@pytest.fixture(scope="module")
def restarted_and_fresh():
    return _restart(load_scenario("acoustic", OVER))


def test_without_a_link_a_restarted_run_is_a_fresh_run():
    # the current mission, the leader on its KF with eq. (17)-(18)'s noise: every decision and
    # the whole log (the KF's measurement and estimate included) of the restarted run are the
    # fresh run's, bit for bit
    restarted, alone, after, fresh = _restart(load_scenario("current", {"duration": 6.0}))
    for k in range(AFTER):
        for f in NAMES:
            if alone[k][f] is not None and alone[k][f].dtype != object:
                np.testing.assert_array_equal(restarted[k][f], alone[k][f], err_msg=f"{f}, period {k}")
    for name in ("t", "reference", "measurement", "estimate"):
        np.testing.assert_array_equal(after[name], fresh[name], err_msg=name)
    np.testing.assert_array_equal(after["hull"], fresh["hull"])
    assert np.ptp(fresh["reference"][:, 0]) > 1e-3 and np.ptp(fresh["measurement"][:, 0]) > 0.1


@pytest.mark.parametrize("field", FIELDS)
def test_what_a_restarted_run_decides_equals_a_fresh_run(restarted_and_fresh, field):
    restarted, alone, _, _ = restarted_and_fresh
    for k in range(AFTER):
        np.testing.assert_array_equal(restarted[k][field], alone[k][field], err_msg=f"{field}, period {k}")


def test_the_restarted_run_s_reference_moves_and_starts_at_its_own_start(restarted_and_fresh):
    # a reference that stood still over the window would hide one a period late
    restarted, alone, _, _ = restarted_and_fresh
    ref = np.array([p["reference"] for p in restarted])
    assert np.ptp(ref[:, 0]) > 1e-3
    np.testing.assert_array_equal(ref[0], alone[0]["reference"])


def test_the_restarted_run_s_link_and_noise_run_on_its_own_clock(restarted_and_fresh):
    # the log from the restart on: the run's time, the link's flags and the age of what each
    # follower heard, and eq. (18)'s v (the measurement less the truth it measured: the
    # noise alone, whatever the physics); and the link did send, lose and deliver
    _, _, after, fresh = restarted_and_fresh
    np.testing.assert_array_equal(after["t"], fresh["t"])
    for name in ("sent", "lost", "delivered", "age_s"):
        np.testing.assert_array_equal(after["follower"][name], fresh["follower"][name], err_msg=name)

    def noise(log):
        return log["measurement"] - log["hull"]["eta"][:, 0]

    np.testing.assert_allclose(noise(after), noise(fresh), rtol=0, atol=1e-12)
    fol = fresh["follower"]
    assert fol["sent"].any() and fol["lost"].any() and (fol["delivered"] > 0).any()


def test_the_restarted_run_s_estimates_equal_a_fresh_run_s(restarted_and_fresh):
    _, _, after, fresh = restarted_and_fresh
    for name in ("target_estimate", "own_estimate"):
        np.testing.assert_array_equal(after["follower"][name], fresh["follower"][name], err_msg=name)
    np.testing.assert_array_equal(after["estimate"], fresh["estimate"])
