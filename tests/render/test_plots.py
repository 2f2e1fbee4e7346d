"""Figures: labels say the frame, every curve equals the run's arrays, every threshold
line is the verdict's, files written, nothing left open in pyplot."""

import copy
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from conftest import run_scenario
from lfmujoco import colours, plots
from lfmujoco.cables import slack_sling
from lfmujoco.loop import simulate
from lfmujoco.metrics import STABILITY
from lfmujoco.plots import (
    FIGURES,
    plot_dashboard,
    plot_heading,
    plot_kf,
    plot_payload,
    plot_plane,
    plot_position,
    plot_seeds,
    plot_thrusters,
    plot_wrench,
    save_figures,
    save_seed_figures,
    tension_envelope,
)
from lfmujoco.scenario import load_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def nominal():
    return run_scenario("nominal", duration=10.0)[0]


@pytest.fixture(scope="module")
def kf():
    return run_scenario("kf")[0]


@pytest.fixture(scope="module")
def seeds():
    base = load_scenario("current").replace(duration=5.0)
    return [r.metrics for r in simulate([base.replace(seed=s) for s in range(4)], progress=False, log=None)]


def lines(ax) -> dict:
    return {line.get_label(): line for line in ax.get_lines() if not line.get_label().startswith("_")}


def hlines(ax) -> list[float]:
    """The y of every horizontal line drawn across the axes (axhline)."""
    out = []
    for line in ax.get_lines():
        y = np.asarray(line.get_ydata(), float)
        if len(y) == 2 and y[0] == y[1] and list(line.get_xdata()) == [0, 1]:
            out.append(float(y[0]))
    return sorted(out)


def assert_line(line, x, y):
    np.testing.assert_array_equal(line.get_xdata(), x)
    np.testing.assert_array_equal(line.get_ydata(), y)


def test_plane(nominal):
    fig = plot_plane(nominal)
    (ax,) = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m), earth frame", "y (m), earth frame")
    assert ax.get_title().startswith("Horizontal plane")
    assert ax.get_aspect() == 1.0
    got = lines(ax)
    assert set(got) == {"reference", "leader", "follower", "payload"}
    assert_line(got["reference"], nominal.reference[:, 0], nominal.reference[:, 1])
    for i, hull in enumerate(("leader", "follower")):
        assert_line(got[hull], nominal.hulls[hull].eta[:, 0], nominal.hulls[hull].eta[:, 1])
        assert got[hull].get_color() == colours.hull_hex(i)  # the video's colours
    assert_line(got["payload"], nominal.payload.position[:, 0], nominal.payload.position[:, 1])
    assert ax.get_legend() is not None


def test_position_in_the_earth_frame(nominal):
    fig = plot_position(nominal)
    ax_x, ax_y = fig.axes
    assert (ax_x.get_ylabel(), ax_y.get_ylabel()) == ("x (m), earth frame", "y (m), earth frame")
    assert ax_y.get_xlabel() == "time (s)"
    for j, ax in enumerate((ax_x, ax_y)):
        got = lines(ax)
        assert set(got) == {"reference", "leader", "follower"}
        assert_line(got["reference"], nominal.t, nominal.reference[:, j])
        for hull in ("leader", "follower"):
            assert_line(got[hull], nominal.t, nominal.hulls[hull].eta[:, j])


def test_heading_in_degrees_with_each_hull_s_reference(nominal):
    fig = plot_heading(nominal)
    (ax,) = fig.axes
    assert ax.get_ylabel() == "heading ψ (deg), earth frame" and ax.get_xlabel() == "time (s)"
    assert ax.get_title().startswith("Heading")
    got = lines(ax)
    assert set(got) == {"leader reference", "leader", "follower", "follower desired"}
    for hull, log in nominal.hulls.items():
        np.testing.assert_array_equal(got[hull].get_xdata(), nominal.t)
        # |psi| < pi here, so unwrapping changes nothing.
        np.testing.assert_allclose(got[hull].get_ydata(), log.eta[:, 2] * 180.0 / np.pi, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got["follower desired"].get_ydata(),
                               np.degrees(nominal.desired_pose["follower"][:, 2]), rtol=1e-12, atol=0)


def test_wrench_in_the_body_frame(nominal):
    fig = plot_wrench(nominal)
    assert len(fig.axes) == len(nominal.hulls)
    assert fig.axes[-1].get_xlabel() == "time (s)"
    for ax, hull in zip(fig.axes, nominal.hulls):
        assert hull in ax.get_title() and "body frame" in ax.get_ylabel()
        got = lines(ax)
        w = nominal.hulls[hull].wrench_applied
        assert_line(got["surge force X (N)"], nominal.t, w[:, 0])
        assert_line(got["sway force Y (N)"], nominal.t, w[:, 1])
        assert_line(got["yaw moment N (N m)"], nominal.t, w[:, 5])


def test_thrusters_asked_against_delivered_with_the_limit_lines(nominal):
    fig = plot_thrusters(nominal)
    assert len(fig.axes) == 5 * len(nominal.hulls)  # ideal thrusters: no close-up row
    for i, hull in enumerate(nominal.hulls):
        for j, name in enumerate(("1 transverse", "2 vertical", "3 vertical", "4 axial", "5 axial")):
            ax = fig.axes[5 * i + j]
            assert ax.get_title() == f"{hull}: thruster {name}" and ax.get_ylabel() == "force (N)"
            got = lines(ax)
            assert_line(got["delivered"], nominal.t, nominal.hulls[hull].forces[:, j])
            assert_line(got["asked for"], nominal.t, nominal.hulls[hull].forces_requested[:, j])
            assert hlines(ax) == [-300.0, 300.0] and nominal.thrust_limit == 300.0
            assert "forward limit 300 N" in got and "reverse limit -300 N" in got
    assert "ideal thrusters" in fig.get_suptitle()


def test_thrusters_shade_the_periods_of_saturation():
    # From the origin without a payload the follower's dash saturates its thrusters.
    result, _ = run_scenario("nominal", **{"payload.enabled": False}, duration=20.0)
    fig = plot_thrusters(result)
    req = result.hulls["follower"].forces_requested
    for j in range(5):
        ax = fig.axes[5 + j]
        beyond = np.abs(req[:, j]) > 300.0 * (1 + 1e-9)
        assert bool(ax.patches) == bool(beyond.any())
        if beyond.any():  # the first shaded span starts where the first request beyond the limit does
            x0 = min(p.get_x() for p in ax.patches)
            assert x0 == pytest.approx(result.t[np.argmax(beyond)])
    assert any(fig.axes[5 + j].patches for j in range(5))


def test_lagging_thrusters_show_the_reverse_limit_and_a_close_up():
    result, _ = run_scenario("nominal", thrusters="realistic", duration=6.0)
    fig = plot_thrusters(result)
    n = len(result.hulls)
    assert len(fig.axes) == 5 * (n + 1)
    reverse = 300.0 * result.scenario.thrusters.reverse_fraction
    assert hlines(fig.axes[0]) == pytest.approx([-reverse, 300.0])
    close = [ax for ax in fig.axes[5 * n:] if ax.axison]
    assert len(close) == n and all("close up" in ax.get_title() for ax in close)
    for ax in close:  # 4 s about the gap, asked and delivered
        t = lines(ax)["delivered"].get_xdata()
        assert t.max() - t.min() <= 4.0 + 1e-9 and "asked for" in lines(ax)
    assert "lag τ = 0.2 s" in fig.get_suptitle() and "slew 500 N/s" in fig.get_suptitle()


def test_payload_with_the_verdict_s_thresholds(nominal):
    fig = plot_payload(nominal)
    ax_t, ax_a, ax_c = fig.axes
    assert (ax_t.get_ylabel(), ax_a.get_ylabel(), ax_c.get_ylabel()) == ("tension (N)", "angle (deg)", "clearance (m)")
    assert ax_c.get_xlabel() == "time (s)"
    got = lines(ax_t)
    for i, hull in enumerate(("leader", "follower")):
        assert_line(got[f"cable to {hull}"], nominal.t, nominal.payload.tension[:, i])
    got = lines(ax_a)
    np.testing.assert_allclose(got["tilt (z-axis from vertical)"].get_ydata(), np.degrees(nominal.payload.tilt))
    assert STABILITY["max_tilt_deg"] in hlines(ax_a) and STABILITY["cable_angle_deg"] in hlines(ax_a)
    got = lines(ax_c)
    for i, hull in enumerate(("leader", "follower")):
        assert_line(got[f"to {hull}"], nominal.t, nominal.payload.hull_clearance[:, i])
    assert hlines(ax_c) == [STABILITY["min_clearance_m"]]
    # 9.8 kN is far off a ~40 N scale: said in words instead of a line; the other lines are
    # each cable's static tension and its slack-sling bound
    statics = [c["static_N"] for c in nominal.metrics["payload"]["cables"]]
    fraction = nominal.metrics["payload"]["slack_sling"]["fraction"]
    np.testing.assert_allclose(hlines(ax_t), sorted(statics + [(1 - fraction) * s for s in statics]), rtol=1e-12)
    assert any("off the scale" in t.get_text() for t in ax_t.texts)


@pytest.mark.slow
def test_kf_requires_an_estimate_and_payload_a_payload(nominal, kf):
    assert nominal.leader_estimate is None and kf.payload is None
    with pytest.raises(ValueError, match="estimate"):
        plot_kf(nominal)
    with pytest.raises(ValueError, match="payload"):
        plot_payload(kf)


def test_figures_need_a_log_and_a_result():
    result = simulate(load_scenario("nominal").replace(duration=1.0), progress=False, log=None)
    with pytest.raises(ValueError, match="no log"):
        plot_plane(result)
    with pytest.raises(TypeError, match="SimResult"):
        plot_plane(object())


@pytest.mark.slow
def test_kf(kf):
    fig = plot_kf(kf)
    ax_x, ax_u = fig.axes[:2]
    assert ax_x.get_ylabel() == "x (m), earth frame" and ax_u.get_ylabel() == "u (m/s), body frame"
    assert ax_u.get_xlabel() == "time (s)"
    assert "leader" in ax_x.get_title()
    got = lines(ax_x)
    assert_line(got["true"], kf.t, kf.hulls["leader"].eta[:, 0])
    assert_line(got["measured"], kf.t, kf.leader_measurement[:, 0])
    assert_line(got["KF estimate"], kf.t, kf.leader_estimate[:, 0])
    # The measurement is noisy (Table 8, std 1 m) and the estimate is not the measurement.
    assert not np.array_equal(kf.leader_estimate[:, 0], kf.leader_measurement[:, 0])
    got_u = lines(ax_u)
    assert_line(got_u["true"], kf.t, kf.hulls["leader"].nu[:, 0])
    assert_line(got_u["KF estimate"], kf.t, kf.leader_estimate[:, 3])
    # The 10-20 s thrust pulse is shaded on both.
    for ax in (ax_x, ax_u):
        (span,) = [p for p in ax.patches if p.get_label() == "thrust pulse"]
        assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx((10.0, 20.0))


def test_dashboard_states_the_verdicts(nominal):
    fig = plot_dashboard(nominal)
    text = "\n".join(t.get_text() for ax in fig.axes for t in ax.texts)
    m = nominal.metrics
    assert f"leader RMSE x {m['leader']['rmse_m']['x']:.2f} m" in text
    # issue 34: the dashboard says the verdict as the CLI does, "safe" only for a stable ride on a sound rig
    assert "payload safe; max tilt" in text and m["payload"]["safe"] and "requirements: follower_rmse met" in text
    assert fig.axes[0].get_xlabel() == "x (m)" and "earth frame" in fig.axes[0].get_title()
    thrust = next(ax for ax in fig.axes if ax.get_title() == "Thrust")
    assert hlines(thrust) == [300.0]
    np.testing.assert_array_equal(lines(thrust)["leader"].get_ydata(),
                                  np.abs(nominal.hulls["leader"].forces).max(axis=1))


def test_seeds_figure_shows_each_seed_s_rmse(seeds):
    fig = plot_seeds(seeds)
    ax_r, ax_m = fig.axes
    assert ax_r.get_ylabel() == "RMSE (m)" and f"{len(seeds)} seeds" in ax_r.get_title()
    labels = [t.get_text() for t in ax_r.get_xticklabels()]
    assert labels == ["leader x", "leader y", "follower x", "follower y"]
    # A box per quantity; its median line sits at the median over the seeds.
    expected = [np.median([m["leader"]["rmse_m"]["x"] for m in seeds]),
                np.median([m["leader"]["rmse_m"]["y"] for m in seeds]),
                np.median([m["followers"][0]["rmse_m"]["x"] for m in seeds]),
                np.median([m["followers"][0]["rmse_m"]["y"] for m in seeds])]
    median_colour = plt.rcParams["boxplot.medianprops.color"]
    box_medians = [float(np.mean(line.get_ydata())) for line in ax_r.get_lines()
                   if line.get_color() == median_colour]
    np.testing.assert_allclose(box_medians, expected, rtol=1e-12)
    assert hlines(ax_m) == [0.0]  # margin zero: the limit


@pytest.mark.slow
def test_every_figure_file_is_written_with_its_labels(nominal, kf, tmp_path):
    before = plt.get_fignums()
    paths = save_figures(nominal, tmp_path / "nominal")
    assert [p.name for p in paths] == ["plane.png", "position.png", "heading.png", "wrench.png", "thrusters.png",
                                       "payload.png", "dashboard.png"]
    paths_kf = save_figures(kf, tmp_path / "kf")
    assert [p.name for p in paths_kf] == ["plane.png", "position.png", "heading.png", "wrench.png",
                                          "thrusters.png", "kf.png", "dashboard.png"]
    for p in paths + paths_kf:
        data = p.read_bytes()
        assert len(data) > 5000 and data.startswith(PNG_MAGIC), p
    assert plt.get_fignums() == before  # nothing left open in pyplot
    # The figure behind every file, and its axis labels.
    expected = {
        "plane": {("x (m), earth frame", "y (m), earth frame")},
        "position": {("", "x (m), earth frame"), ("time (s)", "y (m), earth frame")},
        "heading": {("time (s)", "heading ψ (deg), earth frame")},
        "wrench": {("", "body frame"), ("time (s)", "body frame")},
        "thrusters": {("", "force (N)"), ("time (s)", "force (N)")},
        "payload": {("", "tension (N)"), ("", "angle (deg)"), ("time (s)", "clearance (m)")},
        "kf": {("", "x (m), earth frame"), ("time (s)", "u (m/s), body frame")},
    }
    for name, make in FIGURES:
        if name in ("dashboard", "link", "current", "waves"):  # link.png: with an acoustic link only
            # (tests/physics/test_knowledge.py); current.png with a [sea] table only (tests/render/test_sea_pictures.py);
            # waves.png with [sea.waves] only (tests/scenario/test_waves_run.py)
            continue
        fig = make(kf if name == "kf" else nominal)
        assert {(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes} == expected[name], name


def test_seed_figure_file(seeds, tmp_path):
    path = save_seed_figures(seeds, tmp_path)
    assert path == tmp_path / "seeds.png" and path.read_bytes().startswith(PNG_MAGIC)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["current", "chain3"])
def test_the_payload_figure_s_cable_angle_curve_is_the_verdict_s(name):
    # The curve is drawn against the verdict's +-20 deg line, so it must be the quantity
    # the verdict judges: each taut cable's angle in its design plane, less its design
    # angle (cables with no spread, like chain3's middle one, not judged).
    result, m = run_scenario(name)
    (ax,) = [ax for ax in plot_payload(result).axes if ax.get_ylabel() == "angle (deg)"]
    curve = lines(ax)["largest cable-angle deviation"]
    drawn = float(np.nanmax(curve.get_ydata()))
    judged = m["payload"]["cable_angle_deviation_deg"]
    assert drawn == pytest.approx(judged, rel=1e-9), (
        f"payload.png shows a largest cable-angle deviation of {drawn:.1f} deg, the verdict judged "
        f"{judged:.1f} deg")


@pytest.mark.slow
def test_figures_of_a_long_streamed_run_read_only_the_thinned_rows(tmp_path, monkeypatch):
    # A run streamed to disk is drawn from every n-th row: the figures' memory must not
    # grow with the run (issue: a 10000 s run peaks at most 2x a 200 s run).
    from lfmujoco import logs, plots

    sc = load_scenario("current", {"duration": 60.0})
    res = simulate(sc, progress=False, log=tmp_path / "raw.rec")
    assert isinstance(res.log, logs.RawLog) and len(res.log) == 600
    monkeypatch.setattr(plots, "MAX_POINTS", 100)
    returned = []
    real = logs.RawLog.read

    def counting(self, every=1):
        out = real(self, every)
        returned.append(len(out))
        return out

    monkeypatch.setattr(logs.RawLog, "read", counting)
    plots.save_figures(res, tmp_path)
    assert returned and max(returned) <= 100
    assert res._records is None  # nothing loaded the whole log


# payload.png's tension panel: a long run's envelope, its static, slack-sling and WLL lines,
# and its greatest tension close up (issue 37, item 9)


def test_tension_envelope_by_hand():
    # 9 records 0.1 s apart in windows of 4: [0:4], [4:8] and [8:9], a window of one record.
    t = np.arange(9) * 0.1
    tension = np.array([[1, 3], [2, 3], [3, 3], [4, 3], [5, 3], [6, 3], [7, 3], [8, 3], [9, 3]], float)
    peak, low = tension + 0.5, tension - 0.5
    peak[5, 0] = 100.0  # a snap between two records: only the substep peak holds it
    peak[8, 1] = 50.0  # a snap in the window of one record
    low[2, 1] = 0.0  # a slack spell
    e = tension_envelope(t, tension, 4, peak=peak, low=low)
    np.testing.assert_allclose(e.edges, [0.0, 0.4, 0.8, 0.9], atol=1e-12)  # the last one spacing on
    np.testing.assert_array_equal(e.high, [[4.5, 3.5], [100.0, 3.5], [9.5, 50.0]])
    np.testing.assert_array_equal(e.low, [[0.5, 0.0], [4.5, 2.5], [8.5, 2.5]])
    np.testing.assert_allclose(e.mean, [[2.5, 3.0], [6.5, 3.0], [9.0, 3.0]], rtol=1e-12)
    # Without peak and low the records' own tensions bound the windows.
    e = tension_envelope(t, tension, 4)
    np.testing.assert_array_equal(e.high[:, 0], [4.0, 8.0, 9.0])
    np.testing.assert_array_equal(e.low[:, 0], [1.0, 5.0, 9.0])
    # A diverged tail's NaN is left out, not spread over its window.
    tension[7, 0] = np.nan
    e = tension_envelope(t, tension, 4)
    assert (e.high[1, 0], e.low[1, 0], e.mean[1, 0]) == (7.0, 5.0, 6.0)


@pytest.mark.parametrize("rows", [0, -1, 1.5, True, "4"])
def test_tension_envelope_refuses_a_window_that_is_not_a_count(rows):
    with pytest.raises(ValueError, match="rows must be an integer >= 1"):
        tension_envelope([0.0, 0.1], [[1.0], [2.0]], rows)


def test_tension_envelope_refuses_arrays_of_other_lengths():
    with pytest.raises(ValueError, match=r"peak must be \(n, n_cables\) with n = len\(t\) = 2"):
        tension_envelope([0.0, 0.1], [[1.0], [2.0]], 1, peak=[[1.0]])
    with pytest.raises(ValueError, match="t must be a non-empty 1-D array"):
        tension_envelope([], np.zeros((0, 1)), 1)


@pytest.fixture(scope="module")
def current():
    return run_scenario("current")[0]  # 200 s, 2000 records: the issue's solid block of snaps


@pytest.mark.slow
def test_a_long_run_s_tensions_are_an_envelope_of_every_record(current, monkeypatch):
    # The figures thin a long run's rows; the envelope must not: each window's greatest is
    # the greatest of every record's substep peak, so over the run it is the metrics' peak
    # (computed as the run went, from every record).
    monkeypatch.setattr(plots, "MAX_POINTS", 100)  # thinned 20 to 1: a snap lives in one period
    fig = plot_payload(current)
    ax_t = fig.axes[0]
    assert len(fig.axes) == 4 and ax_t.get_ylabel() == "tension (N)"
    rec = current.records
    n = len(rec)
    rows = math.ceil(n / plots.ENVELOPE_WINDOWS)
    got = lines(ax_t)
    edges = np.concatenate([rec["t"][::rows], [rec["t"][-1] + current.control_period]])
    for i, c in enumerate(current.metrics["payload"]["cables"]):
        name = f"cable to {c['hull']}"
        window = f"per {rows * current.control_period:.3g} s"
        high, low, mean = (got[f"{name}: {what} {window}"] for what in ("greatest", "least", "mean"))
        for line in (high, low, mean):
            np.testing.assert_allclose(line.get_xdata(), edges, rtol=0, atol=1e-9)
        assert float(np.max(high.get_ydata())) == c["peak_N"]
        assert float(np.min(low.get_ydata())) == c["min_N"]
        # each window's mean, window by window, with a loop of its own
        want = [rec["payload"]["tension"][a:a + rows, i].mean() for a in range(0, n, rows)]
        np.testing.assert_allclose(mean.get_ydata()[:-1], want, rtol=1e-12)
        np.testing.assert_allclose(high.get_ydata()[:-1],
                                   [rec["payload"]["tension_peak"][a:a + rows, i].max() for a in range(0, n, rows)],
                                   rtol=0)
    # the band under each pair of lines
    assert len(ax_t.collections) == len(current.geometry.names)


@pytest.mark.slow
def test_a_long_run_s_greatest_tension_is_marked_and_shown_close_up(current):
    fig = plot_payload(current)
    ax_t, ax_z = fig.axes[:2]
    peaks = current.records["payload"]["tension_peak"]
    k, i = np.unravel_index(np.argmax(peaks), peaks.shape)
    t0, peak = float(current.records["t"][k]), float(peaks[k, i])
    assert peak == current.metrics["payload"]["max_tension_N"]
    what = f"{peak:.0f} N at t = {t0:.2f} s, cable to {current.geometry.names[i]}"
    marker = lines(ax_t)[f"greatest: {what}"]
    assert (list(marker.get_xdata()), list(marker.get_ydata())) == ([t0], [peak])
    # the close-up: 5 s about the peak, labelled with its time and value
    lo, hi = ax_z.get_xlim()
    assert lo < t0 < hi and hi - lo <= 5.0 + 1e-9
    assert f"{peak:.0f} N at t = {t0:.2f} s" in ax_z.get_title()
    assert any(t.get_text() == what for t in ax_z.texts)
    assert (ax_z.get_xlabel(), ax_z.get_ylabel()) == ("time (s)", "tension (N)")
    near = (current.t >= lo) & (current.t <= hi)
    for j, hull in enumerate(current.geometry.names):
        each = lines(ax_z)[f"cable to {hull}, each period"]
        assert_line(each, current.t[near], current.payload.tension[near, j])
    (span,) = [p for p in ax_t.patches if p.get_label() == "close up below"]
    assert span.get_x() == pytest.approx(lo) and span.get_x() + span.get_width() == pytest.approx(hi)


@pytest.mark.slow
def test_the_tension_panel_s_lines_are_the_static_hang_and_the_slack_sling_criterion(current):
    fig = plot_payload(current)
    cables = current.metrics["payload"]["cables"]
    fraction = current.scenario.requirements.slack_sling_fraction
    for ax in fig.axes[:2]:  # the envelope and its close-up
        statics = [c["static_N"] for c in cables]
        bounds = [(1 - fraction) * s for s in statics]
        np.testing.assert_allclose(hlines(ax), sorted(statics + bounds), rtol=1e-12)
    # the bound is where the metrics' criterion (cables.slack_sling) reaches utilisation 1
    util = slack_sling(np.array(bounds), np.array(statics), fraction)["utilisation"]
    np.testing.assert_allclose(util, 1.0, rtol=1e-12)
    labels = set(lines(fig.axes[0]))
    for c in cables:
        assert f"slack-sling bound {(1 - fraction) * c['static_N']:.3g} N (0.1 × static, DNV-RP-H103 4.4.3)" in labels
    assert not any("WLL" in label and "limit" not in label for label in labels)  # no rope gives one yet


def test_a_cable_s_wll_is_drawn_where_the_metrics_give_one(nominal):
    # Issue 34 puts each rope's working load limit in metrics' cables as wll_N; the panel draws it.
    result = copy.copy(nominal)
    result.metrics = copy.deepcopy(nominal.metrics)
    result.metrics["payload"]["cables"][0]["wll_N"] = 35.0
    ax_t = plot_payload(result).axes[0]
    wll = lines(ax_t)["WLL 35 N (cable to leader)"]
    assert list(wll.get_ydata()) == [35.0, 35.0] and wll.get_color() == colours.hull_hex(0)
    assert 35.0 in hlines(ax_t) and 35.0 not in hlines(plot_payload(nominal).axes[0])


def _with_wll(result, wlls):
    """A copy of ``result`` whose metrics give each cable the WLL of ``wlls`` (N), as issue 34's
    do; ``None``: no ``wll_N`` at all (metrics from before)."""
    out = copy.copy(result)
    out.metrics = copy.deepcopy(result.metrics)
    for c, w in zip(out.metrics["payload"]["cables"], wlls):
        c.pop("wll_N", None)
        if w is not None:
            c["wll_N"] = w
    return out


def _notes(ax) -> list[str]:
    return [t.get_text() for t in ax.texts if "off the scale" in t.get_text()]


@pytest.mark.slow
def test_a_wll_far_above_the_tensions_is_said_in_words_and_leaves_them_readable(current):
    # The default rope's WLL (22.6 kN MBL / 5 = 4520 N) is ~9 times the current run's greatest
    # tension: a line there would flatten the tensions onto the floor of the panel. The panel
    # says it in words, as it does for the verdict's 9.8 kN limit, and keeps its scale.
    peak = current.metrics["payload"]["max_tension_N"]
    wll = 22.6e3 / 5.0
    assert wll > 1.5 * peak
    fig = plot_payload(_with_wll(current, [wll, wll]))
    ax_t, ax_z = fig.axes[:2]
    for ax in (ax_t, ax_z):
        assert wll not in hlines(ax) and not any(label.startswith("WLL") for label in lines(ax))
        assert ax.get_ylim()[1] < 1.5 * peak  # the scale is the tensions'
    assert _notes(ax_t) == [f"limit {STABILITY['max_tension_N']:.0f} N (1 t sling WLL), off the scale",
                            "WLL 4520 N (each cable), off the scale"]
    # the same figure as without a WLL, but for the words
    plain = plot_payload(_with_wll(current, [None, None]))
    for a, b in zip(plain.axes[:2], fig.axes[:2]):
        assert a.get_ylim() == b.get_ylim() and hlines(a) == hlines(b)
    assert _notes(plain.axes[0]) == _notes(ax_t)[:1]


def test_a_wll_within_the_tensions_scale_is_a_labelled_line_each_cable_its_own(nominal):
    peak = nominal.metrics["payload"]["max_tension_N"]
    near, far = 1.5 * peak, 1.5 * peak * (1 + 1e-9)  # drawn up to 1.5 times the peak, as the limit is
    ax_t = plot_payload(_with_wll(nominal, [near, far])).axes[0]
    line = lines(ax_t)[f"WLL {near:.0f} N (cable to leader)"]
    assert list(line.get_ydata()) == [near, near] and line.get_linestyle() == "--"
    assert line.get_color() == colours.hull_hex(0)
    assert far not in hlines(ax_t) and not any("cable to follower" in label and "WLL" in label for label in lines(ax_t))
    (note,) = [t for t in ax_t.texts if t.get_text() == f"WLL {far:.0f} N (cable to follower), off the scale"]
    assert note.get_color() == colours.hull_hex(1)
    assert ax_t.get_ylim()[1] >= near  # the line is inside the panel


def test_a_short_run_s_tensions_are_drawn_raw_with_its_greatest_marked(nominal):
    fig = plot_payload(nominal)
    assert len(nominal.t) < 2 * plots.ENVELOPE_WINDOWS and len(fig.axes) == 3  # no close-up panel
    peaks = nominal.records["payload"]["tension_peak"]
    k, i = np.unravel_index(np.argmax(peaks), peaks.shape)
    (marker,) = [line for label, line in lines(fig.axes[0]).items() if label.startswith("greatest: ")]
    assert (list(marker.get_xdata()), list(marker.get_ydata())) == ([nominal.t[k]], [peaks[k, i]])
