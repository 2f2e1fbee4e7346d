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
