"""Figures: labels and titles, every curve equal to the run's arrays, files written, KF figure."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from lfmujoco.loop import simulate
from lfmujoco.plots import plot_heading, plot_kf, plot_plane, plot_surge_sway, plot_thrust, save_figures
from lfmujoco.scenario import load_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def nominal():
    return simulate(load_scenario("nominal").replace(duration=10.0), progress=False)


@pytest.fixture(scope="module")
def kf():
    return simulate(load_scenario("kf").replace(duration=5.0), progress=False)


def lines(ax) -> dict:
    return {line.get_label(): line for line in ax.get_lines() if not line.get_label().startswith("_")}


def assert_line(line, x, y):
    np.testing.assert_array_equal(line.get_xdata(), x)
    np.testing.assert_array_equal(line.get_ydata(), y)


def test_plane(nominal):
    fig = plot_plane(nominal)
    (ax,) = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    assert ax.get_title().startswith("Horizontal plane")
    assert ax.get_aspect() == 1.0
    got = lines(ax)
    assert set(got) == {"reference", "leader", "follower", "payload"}
    assert_line(got["reference"], nominal.reference[:, 0], nominal.reference[:, 1])
    for hull in ("leader", "follower"):
        assert_line(got[hull], nominal.hulls[hull].eta[:, 0], nominal.hulls[hull].eta[:, 1])
    assert_line(got["payload"], nominal.payload.position[:, 0], nominal.payload.position[:, 1])
    assert ax.get_legend() is not None


def test_surge_sway(nominal):
    fig = plot_surge_sway(nominal)
    ax_x, ax_y = fig.axes
    assert (ax_x.get_ylabel(), ax_y.get_ylabel(), ax_y.get_xlabel()) == ("x (m)", "y (m)", "time (s)")
    assert ax_x.get_title().startswith("Surge") and ax_y.get_title().startswith("Sway")
    for j, ax in enumerate((ax_x, ax_y)):
        got = lines(ax)
        assert set(got) == {"reference", "leader", "follower"}
        assert_line(got["reference"], nominal.t, nominal.reference[:, j])
        for hull in ("leader", "follower"):
            assert_line(got[hull], nominal.t, nominal.hulls[hull].eta[:, j])


def test_thrust(nominal):
    fig = plot_thrust(nominal)
    assert len(fig.axes) == len(nominal.hulls)
    assert fig.axes[-1].get_xlabel() == "time (s)"
    for ax, hull in zip(fig.axes, nominal.hulls):
        assert hull in ax.get_title()
        assert "N" in ax.get_ylabel()
        got = lines(ax)
        w = nominal.hulls[hull].wrench_applied
        assert_line(got["surge force (N)"], nominal.t, w[:, 0])
        assert_line(got["sway force (N)"], nominal.t, w[:, 1])
        assert_line(got["yaw moment (N m)"], nominal.t, w[:, 5])
        (limit,) = [line for label, line in got.items() if "limit" in label]
        assert np.all(np.asarray(limit.get_ydata()) == nominal.thrust_limit)


def test_heading_in_degrees(nominal):
    fig = plot_heading(nominal)
    (ax,) = fig.axes
    assert "deg" in ax.get_ylabel() and ax.get_xlabel() == "time (s)"
    assert ax.get_title().startswith("Heading")
    got = lines(ax)
    for hull, log in nominal.hulls.items():
        np.testing.assert_array_equal(got[hull].get_xdata(), nominal.t)
        # |psi| < pi here, so unwrapping changes nothing.
        np.testing.assert_allclose(got[hull].get_ydata(), log.eta[:, 2] * 180.0 / np.pi, rtol=1e-12, atol=0)


def test_kf_requires_an_estimate(nominal):
    assert nominal.leader_estimate is None
    with pytest.raises(ValueError, match="estimate"):
        plot_kf(nominal)


def test_kf(kf):
    fig = plot_kf(kf)
    ax_x, ax_u = fig.axes[:2]
    assert ax_x.get_ylabel() == "x (m)" and ax_u.get_xlabel() == "time (s)"
    assert "leader" in ax_x.get_title()
    got = lines(ax_x)
    assert_line(got["true"], kf.t, kf.hulls["leader"].eta[:, 0])
    assert_line(got["measured"], kf.t, kf.leader_measurement[:, 0])
    assert_line(got["KF estimate"], kf.t, kf.leader_estimate[:, 0])
    # The measurement is noisy (Table 8, std 1 m) and the estimate is not the measurement.
    assert not np.array_equal(kf.leader_estimate[:, 0], kf.leader_measurement[:, 0])
    got_u = lines(ax_u)
    assert_line(got_u["KF estimate"], kf.t, kf.leader_estimate[:, 3])


def test_save_figures(nominal, kf, tmp_path):
    before = plt.get_fignums()
    paths = save_figures(nominal, tmp_path / "nominal")
    assert [p.name for p in paths] == ["plane.png", "surge_sway.png", "thrust.png", "heading.png"]
    paths_kf = save_figures(kf, tmp_path / "kf")
    assert [p.name for p in paths_kf][-1] == "kf.png"
    for p in paths + paths_kf:
        data = p.read_bytes()
        assert len(data) > 5000 and data.startswith(PNG_MAGIC)
    assert plt.get_fignums() == before  # nothing left open in pyplot
