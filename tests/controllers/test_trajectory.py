"""Waypoint trajectories against the septic closed form, continuity read off the
polynomial coefficients, and the minimum-snap optimality they imply."""

import math

import numpy as np
import numpy.polynomial.polynomial as P
import pytest

from lfmujoco.controllers.trajectory import WaypointTrajectory

TABLE5 = np.array([[0.0, 0.0, 0.0], [15.0, 7.0, 0.0], [15.0, 25.0, 0.0], [20.0, 35.0, 0.0]])  # m, m, rad
T50 = np.array([50.0, 50.0, 50.0])  # s per segment (Section 7.1)
UNEVEN_WP = np.array([[0.0, 1.0], [3.0, -2.0], [4.0, 5.0], [-1.0, 2.0], [2.0, 2.5]])
UNEVEN_T = np.array([2.0, 5.0, 1.5, 3.0])


def _deriv_at(traj, seg, tau, m):
    """d^m p / dt^m of segment ``seg`` at normalised time ``tau``, from the coefficients."""
    coef = traj.coefficients[seg]  # (8, d), lowest order first
    return P.polyval(tau, P.polyder(coef, m, axis=0)) / traj.segment_times[seg] ** m


def test_rest_matches_septic_closed_form():
    traj = WaypointTrajectory(TABLE5, T50)
    assert traj.duration == 150.0
    t = np.random.default_rng(0).uniform(0, 150, 200)
    seg = np.minimum((t // 50).astype(int), 2)
    tau = t / 50 - seg
    s = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    ds = (140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6) / 50
    dds = (420 * tau**2 - 1680 * tau**3 + 2100 * tau**4 - 840 * tau**5) / 50**2
    delta = TABLE5[seg + 1] - TABLE5[seg]
    pos, vel, acc = traj.evaluate(t)
    assert pos.shape == (200, 3)
    np.testing.assert_allclose(pos, TABLE5[seg] + s[:, None] * delta, atol=1e-11)
    np.testing.assert_allclose(vel, ds[:, None] * delta, atol=1e-13)
    np.testing.assert_allclose(acc, dds[:, None] * delta, atol=1e-14)
    # Segment mid-point: half way, peak speed 35/16 * delta / T.
    p_mid, v_mid, _ = traj.evaluate(25.0)
    np.testing.assert_allclose(p_mid, [7.5, 3.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(v_mid, 35 / 16 * TABLE5[1] / 50, atol=1e-14)


def test_rest_passes_every_waypoint_at_rest():
    traj = WaypointTrajectory(UNEVEN_WP, UNEVEN_T, continuity="rest")
    for i, t in enumerate(traj.knot_times):
        np.testing.assert_allclose(traj.derivative(t, 0), UNEVEN_WP[i], atol=1e-12)
        for m in (1, 2, 3):
            np.testing.assert_allclose(traj.derivative(t, m), 0.0, atol=1e-12)
    for seg in range(len(UNEVEN_T)):  # both ends of every segment, from the coefficients
        for tau in (0.0, 1.0):
            for m in (1, 2, 3):
                np.testing.assert_allclose(_deriv_at(traj, seg, tau, m), 0.0, atol=1e-11)


@pytest.mark.parametrize("wp, times", [(TABLE5, T50), (UNEVEN_WP, UNEVEN_T)])
def test_minsnap_passes_waypoints_and_is_c6(wp, times):
    traj = WaypointTrajectory(wp, times, continuity="minsnap")
    n_seg = len(times)
    for i in range(n_seg):
        np.testing.assert_allclose(_deriv_at(traj, i, 0.0, 0), wp[i], atol=1e-9)
        np.testing.assert_allclose(_deriv_at(traj, i, 1.0, 0), wp[i + 1], atol=1e-9)
    for m in (1, 2, 3):  # rest at the ends
        np.testing.assert_allclose(_deriv_at(traj, 0, 0.0, m), 0.0, atol=1e-9)
        np.testing.assert_allclose(_deriv_at(traj, n_seg - 1, 1.0, m), 0.0, atol=1e-9)
    jumps7 = []
    for i in range(n_seg - 1):
        for m in range(1, 7):
            left, right = _deriv_at(traj, i, 1.0, m), _deriv_at(traj, i + 1, 0.0, m)
            scale = max(np.max(np.abs(left)), 1e-3 / np.max(times) ** m)
            np.testing.assert_allclose(left, right, rtol=0, atol=1e-8 * scale)
        jumps7.append(np.max(np.abs(_deriv_at(traj, i, 1.0, 7) - _deriv_at(traj, i + 1, 0.0, 7))))
    # The 7th derivative is left free, so it jumps: C6 and no more.
    assert max(jumps7) > 1e-6 * np.max(np.abs(traj.derivative(traj.knot_times, 7)))
    # The interior waypoints are not points of rest (unlike the "rest" form).
    assert np.max(np.abs(traj.derivative(traj.knot_times[1:-1], 1))) > 1e-2


def _snap_cost(traj):
    """Integral of |d^4 p/dt^4|^2 over the trajectory, exactly, per coordinate."""
    total = 0.0
    for seg, big_t in enumerate(traj.segment_times):
        snap = P.polyder(traj.coefficients[seg], 4, axis=0) / big_t**4
        for dim in range(snap.shape[1]):
            sq = P.polyint(P.polymul(snap[:, dim], snap[:, dim]))
            total += big_t * (P.polyval(1.0, sq) - P.polyval(0.0, sq))
    return total


def test_minsnap_has_less_snap_than_rest():
    rest = WaypointTrajectory(UNEVEN_WP, UNEVEN_T, continuity="rest")
    snap = WaypointTrajectory(UNEVEN_WP, UNEVEN_T, continuity="minsnap")
    assert _snap_cost(snap) < 0.9 * _snap_cost(rest)


def _falling(j, m):
    return math.perm(j, m) if j >= m else 0


def test_minsnap_equals_snap_minimising_qp():
    """Independent formulation: minimise the snap integral over piecewise 7th-order
    polynomials that pass the waypoints, rest at the ends and are only C3 at the
    interior waypoints (KKT system). The calculus of variations says the optimum
    is C6, i.e. exactly the "minsnap" trajectory."""
    wp, times = UNEVEN_WP, UNEVEN_T
    n_seg, d = len(times), wp.shape[1]
    size = 8 * n_seg
    q = np.zeros((size, size))
    for i, big_t in enumerate(times):  # integral of snap^2 over the segment, normalised time
        for j in range(4, 8):
            for l in range(4, 8):
                q[8 * i + j, 8 * i + l] = _falling(j, 4) * _falling(l, 4) / (j + l - 7) / big_t**7
    rows, rhs = [], []

    def row(entries, value):
        r = np.zeros(size)
        for idx, val in entries:
            r[idx] += val
        rows.append(r)
        rhs.append(value)

    for i in range(n_seg):
        row([(8 * i, 1.0)], wp[i])
        row([(8 * i + j, 1.0) for j in range(8)], wp[i + 1])
    last = 8 * (n_seg - 1)
    for m in (1, 2, 3):
        row([(m, _falling(m, m) / times[0] ** m)], np.zeros(d))
        row([(last + j, _falling(j, m) / times[-1] ** m) for j in range(m, 8)], np.zeros(d))
    for i in range(n_seg - 1):
        for m in (1, 2, 3):
            left = [(8 * i + j, _falling(j, m) / times[i] ** m) for j in range(m, 8)]
            row(left + [(8 * (i + 1) + m, -_falling(m, m) / times[i + 1] ** m)], np.zeros(d))
    a, b = np.array(rows), np.array(rhs)
    kkt = np.block([[2 * q, a.T], [a, np.zeros((len(a), len(a)))]])
    sol = np.linalg.solve(kkt, np.vstack([np.zeros((size, d)), b]))[:size]
    traj = WaypointTrajectory(wp, times, continuity="minsnap")
    np.testing.assert_allclose(traj.coefficients.reshape(size, d), sol, rtol=0, atol=1e-7)
    rest = WaypointTrajectory(wp, times, continuity="rest")
    assert np.max(np.abs(rest.coefficients.reshape(size, d) - sol)) > 1e-2


def test_two_waypoint_minsnap_equals_rest():
    wp, times = [[1.0, -2.0], [4.0, 3.0]], [7.0]
    rest = WaypointTrajectory(wp, times)
    snap = WaypointTrajectory(wp, times, continuity="minsnap")
    np.testing.assert_allclose(snap.coefficients, rest.coefficients, atol=1e-10)


def test_holds_before_start_and_after_end():
    for continuity in ("rest", "minsnap"):
        traj = WaypointTrajectory(TABLE5, T50, continuity=continuity)
        pos, vel, acc = traj.evaluate([-5.0, 150.0 + 1e-9, 200.0, 1e6])
        np.testing.assert_allclose(pos[0], TABLE5[0])
        np.testing.assert_allclose(pos[1:], np.broadcast_to(TABLE5[-1], (3, 3)))
        np.testing.assert_array_equal(vel, 0.0)
        np.testing.assert_array_equal(acc, 0.0)
        end = traj.evaluate(150.0)
        np.testing.assert_allclose(end[0], TABLE5[-1], atol=1e-9)
        np.testing.assert_allclose(end[1], 0.0, atol=1e-9)


def test_scalar_and_array_shapes():
    traj = WaypointTrajectory(TABLE5, T50)
    pos, vel, acc = traj.evaluate(10.0)
    assert pos.shape == vel.shape == acc.shape == (3,)
    pos, vel, acc = traj.evaluate(np.linspace(0, 150, 7))
    assert pos.shape == vel.shape == acc.shape == (7, 3)
    np.testing.assert_allclose(pos[[0, 2, 4]], TABLE5[:3], atol=1e-12)


@pytest.mark.parametrize(
    "args, kwargs, exc, name",
    [
        (([[0.0, 0.0]], []), {}, ValueError, "waypoints"),
        (([0.0, 1.0, 2.0], [1.0, 1.0]), {}, ValueError, "waypoints"),
        (([[0.0], [1.0], [np.nan]], [1.0, 1.0]), {}, ValueError, "waypoints"),
        ((TABLE5, [50.0, 50.0]), {}, ValueError, "segment_times"),
        ((TABLE5, [50.0, 0.0, 50.0]), {}, ValueError, "segment_times"),
        ((TABLE5, [50.0, -1.0, 50.0]), {}, ValueError, "segment_times"),
        ((TABLE5, ["a", 1.0, 1.0]), {}, TypeError, "segment_times"),
        ((TABLE5, T50), {"continuity": "jerk"}, ValueError, "continuity"),
    ],
)
def test_bad_arguments_are_named(args, kwargs, exc, name):
    with pytest.raises(exc, match=name):
        WaypointTrajectory(*args, **kwargs)


def test_bad_evaluation_arguments_are_named():
    traj = WaypointTrajectory(TABLE5, T50)
    with pytest.raises(ValueError, match="t must be finite"):
        traj.evaluate(np.nan)
    with pytest.raises(ValueError, match="order"):
        traj.derivative(1.0, 8)
    with pytest.raises(TypeError, match="order"):
        traj.derivative(1.0, 1.5)
    assert math.isclose(traj.duration, 150.0)


@pytest.mark.slow
def test_the_loop_logs_the_table_5_reference_in_closed_form():
    # The nominal run's logged reference, against the septic closed form at t = k * 0.1 s.
    from conftest import run_scenario

    result, _ = run_scenario("nominal", **{"payload.enabled": False})
    t = result.t
    np.testing.assert_allclose(t, np.arange(2000) * 0.1, atol=1e-9)
    seg = np.minimum((t // 50).astype(int), 2)
    tau = np.clip(t / 50 - seg, 0.0, 1.0)
    s = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    ds = (140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6) / 50
    delta = TABLE5[seg + 1] - TABLE5[seg]
    after = t >= 150.0  # held at the last waypoint
    expected = np.where(after[:, None], TABLE5[-1], TABLE5[seg] + s[:, None] * delta)
    np.testing.assert_allclose(result.reference, expected, atol=1e-9)
    np.testing.assert_allclose(result.reference_velocity, np.where(after[:, None], 0.0, ds[:, None] * delta),
                               atol=1e-12)
