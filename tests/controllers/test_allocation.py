"""The saturating allocator (controllers/allocation.py) on its own, no MuJoCo: T_a built
by hand from Table 1, and the priority mode checked against a linear program solved by scipy (not against itself)."""

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from lfmujoco.controllers.allocation import ThrustAllocator

S, C = math.sin(math.radians(10)), math.cos(math.radians(10))  # sigma = 10 deg [Paper Sec. 2.3]
POSITIONS = [(0.17, 0, 0), (0, 0.2, 0), (0, -0.2, 0), (-0.54, 0.3, 0), (-0.54, -0.3, 0)]  # Table 1, m
DIRECTIONS = [(0, 1, 0), (0, 0, 1), (0, 0, 1), (C, -S, 0), (C, S, 0)]  # eq. (15) columns
LIMIT = 300.0  # N, the operating limit [Paper Sec. 3]
H_ROWS, H_COLS = [0, 1, 5], [0, 3, 4]  # surge, sway, yaw from thrusters 1, 4, 5
V_ROWS, V_COLS = [2, 3], [1, 2]  # heave, roll from thrusters 2, 3


@pytest.fixture(scope="module")
def matrix():
    return np.array([np.concatenate([d, np.cross(r, d)]) for r, d in zip(POSITIONS, DIRECTIONS)]).T


def _lp_keep_moment(block, tau, moment):
    """max s in [0, 1] s.t. block f = tau with the forces scaled by s and the moment
    kept, |f| <= LIMIT; None when infeasible (the moment alone does not fit)."""
    k = len(tau)
    scale = np.array(tau, dtype=float)
    scale[moment] = 0.0
    fixed = np.zeros(k)
    fixed[moment] = tau[moment]
    a_eq = np.hstack([block, -scale[:, None]])  # block f - s tau_forces = tau_moment
    res = linprog(np.r_[np.zeros(k), -1.0], A_eq=a_eq, b_eq=fixed,
                  bounds=[(-LIMIT, LIMIT)] * k + [(0.0, 1.0)], method="highs")
    return (res.x[-1], res.x[:k]) if res.status == 0 else None


def _lp_largest_moment(block, tau, moment):
    """max m in [0, 1] s.t. block f = (0, ..., m tau_moment, ...), |f| <= LIMIT."""
    k = len(tau)
    target = np.zeros(k)
    target[moment] = tau[moment]
    res = linprog(np.r_[np.zeros(k), -1.0], A_eq=np.hstack([block, -target[:, None]]), b_eq=np.zeros(k),
                  bounds=[(-LIMIT, LIMIT)] * k + [(0.0, 1.0)], method="highs")
    assert res.status == 0
    return res.x[-1], res.x[:k]


def test_defaults_are_300_newtons_and_priority(matrix):
    alloc = ThrustAllocator(matrix)
    assert alloc.limit == 300.0 and alloc.saturation == "priority"


def test_round_trip_of_random_wrenches(matrix):
    rng = np.random.default_rng(0)
    alloc = ThrustAllocator(matrix, limit=1e9)
    for _ in range(50):
        h, v = rng.normal(0, 100, 3), rng.normal(0, 50, 2)
        out = alloc.allocate(h, v)
        np.testing.assert_allclose(out.wrench_applied[H_ROWS], h, atol=1e-9)
        np.testing.assert_allclose(out.wrench_applied[V_ROWS], v, atol=1e-9)
        np.testing.assert_allclose(matrix @ out.forces, out.wrench_applied, atol=1e-9)
        assert not out.any_saturated


def test_feasible_requests_are_met_exactly_in_priority_mode(matrix):
    alloc = ThrustAllocator(matrix)
    rng = np.random.default_rng(1)
    met = 0
    for _ in range(200):
        h, v = rng.uniform(-400, 400, 3) * [1, 1, 0.25], rng.uniform(-400, 400, 2) * [1, 0.2]
        f_h = np.linalg.solve(matrix[np.ix_(H_ROWS, H_COLS)], h)
        f_v = np.linalg.solve(matrix[np.ix_(V_ROWS, V_COLS)], v)
        if np.abs(np.r_[f_h, f_v]).max() > LIMIT:
            continue
        met += 1
        out = alloc.allocate(h, v)
        np.testing.assert_allclose(out.wrench_applied[H_ROWS], h, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(out.wrench_applied[V_ROWS], v, rtol=1e-12, atol=1e-9)
        assert not out.any_saturated
    assert met > 20


@pytest.mark.parametrize("request_h", [[50.0, 600.0, 20.0], [1000.0, 0.0, 30.0], [-400.0, 350.0, -60.0],
                                       [0.0, -900.0, 0.0], [700.0, 200.0, 95.0]])
def test_infeasible_horizontal_request_keeps_yaw_and_scales_the_forces_maximally(matrix, request_h):
    alloc = ThrustAllocator(matrix)
    out = alloc.allocate(request_h)
    block = matrix[np.ix_(H_ROWS, H_COLS)]
    assert np.abs(np.linalg.solve(block, request_h)).max() > LIMIT  # really infeasible
    lp = _lp_keep_moment(block, np.array(request_h), moment=2)
    assert lp is not None, "the moment alone fits: the LP is feasible"
    s, f_lp = lp
    applied = out.wrench_applied[H_ROWS]
    assert applied[2] == pytest.approx(request_h[2], abs=1e-9)  # yaw kept exactly
    assert np.all(np.abs(out.forces) <= LIMIT + 1e-9)  # every thruster within bounds
    np.testing.assert_allclose(applied[:2], s * np.array(request_h[:2]), rtol=1e-7, atol=1e-6)  # the LP's s
    np.testing.assert_allclose(out.forces[H_COLS], f_lp, rtol=1e-7, atol=1e-6)
    # direction of the force part kept: applied = s * requested, 0 <= s < 1
    ratio = np.dot(applied[:2], request_h[:2]) / np.dot(request_h[:2], request_h[:2])
    assert 0.0 <= ratio < 1.0
    np.testing.assert_allclose(applied[:2], ratio * np.array(request_h[:2]), atol=1e-9)
    # s is maximal: some thruster sits at its bound
    assert np.abs(out.forces[H_COLS]).max() == pytest.approx(LIMIT, abs=1e-9)
    np.testing.assert_array_equal(out.wrench_requested[H_ROWS], request_h)


def test_a_yaw_moment_that_alone_does_not_fit_is_scaled_and_the_forces_dropped(matrix):
    # With no surge and sway, yaw = -0.3444 f4 at most: |N| <= 103.3 N m at 300 N.
    block = matrix[np.ix_(H_ROWS, H_COLS)]
    arm = 2 * S * 0.17 - 2 * (0.3 * C - 0.54 * S)  # N m per N of f4, with f5 = -f4 and f1 = 2 sin(sigma) f4
    assert abs(arm * LIMIT) == pytest.approx(103.3, abs=0.05)
    out = ThrustAllocator(matrix).allocate([80.0, 50.0, 150.0])
    applied = out.wrench_applied[H_ROWS]
    np.testing.assert_allclose(applied[:2], 0.0, atol=1e-9)
    assert applied[2] == pytest.approx(abs(arm) * LIMIT, rel=1e-9)
    m, f_lp = _lp_largest_moment(block, np.array([80.0, 50.0, 150.0]), moment=2)
    assert applied[2] == pytest.approx(m * 150.0, rel=1e-7)
    np.testing.assert_allclose(out.forces[H_COLS], f_lp, atol=1e-6)


def test_vertical_block_by_hand(matrix):
    # heave = f2 + f3, roll = 0.2 (f2 - f3). Heave 800 N with roll 20 N m: the roll alone
    # is f2 = -f3 = 50 N; heave scaled by s until f2 = 50 + 400 s = 300: s = 0.625.
    alloc = ThrustAllocator(matrix)
    out = alloc.allocate(np.zeros(3), [800.0, 20.0])
    np.testing.assert_allclose(out.forces[V_COLS], [300.0, 200.0], atol=1e-9)
    np.testing.assert_allclose(out.wrench_applied[V_ROWS], [500.0, 20.0], atol=1e-9)
    np.testing.assert_array_equal(out.saturated, [False, True, True, False, False])  # asked 450 and 350 N
    # Roll 150 N m exceeds 0.2 * 600 = 120 N m alone: scaled to 120, heave dropped.
    out = alloc.allocate(np.zeros(3), [100.0, 150.0])
    np.testing.assert_allclose(out.forces[V_COLS], [300.0, -300.0], atol=1e-9)
    np.testing.assert_allclose(out.wrench_applied[V_ROWS], [0.0, 120.0], atol=1e-9)


def test_clip_adds_an_unasked_yaw_moment_and_scale_keeps_the_direction(matrix):
    request = np.array([0.0, 600.0, 0.0])  # sideways: thruster 1 saturates
    block = matrix[np.ix_(H_ROWS, H_COLS)]
    f_req = np.linalg.solve(block, request)
    assert abs(f_req[0]) > LIMIT
    expected_yaw = (block @ np.clip(f_req, -LIMIT, LIMIT))[2]
    assert -75.0 < expected_yaw < -65.0  # "about -70 N m" (module docstring)
    clip = ThrustAllocator(matrix, saturation="clip").allocate(request)
    assert clip.wrench_applied[5] == pytest.approx(expected_yaw, rel=1e-9)
    np.testing.assert_allclose(clip.forces[H_COLS], np.clip(f_req, -LIMIT, LIMIT), rtol=1e-12)
    scale = ThrustAllocator(matrix, saturation="scale").allocate(request)
    applied = scale.wrench_applied[H_ROWS]
    np.testing.assert_allclose(applied, request * LIMIT / np.abs(f_req).max(), atol=1e-9)
    prio = ThrustAllocator(matrix).allocate(request)
    assert prio.wrench_applied[5] == pytest.approx(0.0, abs=1e-9)  # priority: no yaw nobody asked for
    for out in (clip, scale, prio):
        assert out.saturated[0] and np.max(np.abs(out.forces)) == pytest.approx(LIMIT)


@pytest.mark.parametrize("mode", ["priority", "clip", "scale"])
def test_a_batch_gives_each_row_s_own_allocation(matrix, mode):
    rng = np.random.default_rng(4)
    h, v = rng.normal(0, 400, (4, 2, 3)), rng.normal(0, 300, (4, 2, 2))
    alloc = ThrustAllocator(matrix, saturation=mode)
    out = alloc.allocate(h, v)
    assert out.forces.shape == (4, 2, 5) and out.wrench_applied.shape == (4, 2, 6)
    assert out.any_saturated
    for i in range(4):
        for j in range(2):
            one = alloc.allocate(h[i, j], v[i, j])
            np.testing.assert_array_equal(out.forces[i, j], one.forces)
            np.testing.assert_array_equal(out.saturated[i, j], one.saturated)
    # one vertical request broadcast against a batch of horizontal ones
    wide = alloc.allocate(h, [10.0, 0.0])
    np.testing.assert_allclose(wide.wrench_applied[..., 2], 10.0, atol=1e-9)


def test_bad_input_is_rejected(matrix):
    with pytest.raises(ValueError, match="saturation"):
        ThrustAllocator(matrix, saturation="squash")
    with pytest.raises(ValueError, match="limit"):
        ThrustAllocator(matrix, limit=-1.0)
    with pytest.raises(ValueError, match="finite"):
        ThrustAllocator(matrix).allocate([np.nan, 0.0, 0.0])
    singular = matrix.copy()
    singular[:, 0] = 0.0  # no sway thruster
    with pytest.raises(ValueError, match="horizontal"):
        ThrustAllocator(singular)


# -- written against the mutants cosmic-ray left alive (docs/testing.md) ------------------------
def test_a_single_horizontal_request_broadcasts_over_a_batch_of_vertical_ones(matrix):
    alloc = ThrustAllocator(matrix)
    vertical = np.array([[10.0, 0.0], [0.0, 5.0], [-20.0, 1.0]])
    out = alloc.allocate([50.0, -20.0, 3.0], vertical)
    assert out.forces.shape == (3, 5) and out.wrench_requested.shape == (3, 6)
    one = alloc.allocate([50.0, -20.0, 3.0], vertical[1])
    np.testing.assert_array_equal(out.forces[1], one.forces)
    np.testing.assert_allclose(out.wrench_requested[:, H_ROWS], [[50.0, -20.0, 3.0]] * 3)
    np.testing.assert_allclose(out.wrench_requested[:, V_ROWS], vertical)
    flipped = alloc.allocate(np.array([[50.0, -20.0, 3.0]] * 3), [10.0, 0.0])
    assert flipped.forces.shape == (3, 5) and flipped.wrench_requested.shape == (3, 6)


@pytest.mark.parametrize("shape", [(7, 5), (6, 6), (5, 5)])
def test_only_a_6_by_5_matrix_is_accepted(matrix, shape):
    with pytest.raises(ValueError, match="6x5"):
        ThrustAllocator(np.ones(shape))


@pytest.mark.parametrize("mode", ["priority", "clip", "scale"])
def test_a_request_exactly_at_the_limit_is_given_and_not_flagged(matrix, mode):
    alloc = ThrustAllocator(matrix, saturation=mode)
    f = np.array([LIMIT, 0.0, 0.0, -LIMIT, LIMIT])  # thrusters 1, 4, 5 at the limit
    tau = matrix @ f
    out = alloc.allocate(tau[H_ROWS], tau[V_ROWS])
    np.testing.assert_allclose(out.forces, f, atol=1e-9)
    assert not out.saturated.any()


def test_the_factor_interval_on_known_numbers():
    from lfmujoco.controllers.allocation import factor_interval

    def interval(a, b):
        lo, hi = factor_interval(np.array(a, float), np.array(b, float), 1.0)
        return float(lo), float(hi)

    # |a + s b| <= 1: a = -0.9, b = -0.5 reaches -1 at s = 0.2
    assert interval([-0.9], [-0.5]) == pytest.approx((0.0, 0.2))
    assert interval([0.9], [0.5]) == pytest.approx((0.0, 0.2))
    assert interval([0.3, -0.2], [0.0, 0.0]) == (0.0, 1.0)  # nothing moves
    assert interval([0.0, 0.5], [4.0, -0.25]) == pytest.approx((0.0, 0.25))
    # an entry beyond the limit that the forces bring back: s from 0.25 up
    assert interval([1.5, 0.0], [-2.0, 0.5]) == pytest.approx((0.25, 1.0))
    lo, hi = interval([1.5], [0.0])  # beyond the limit and nothing moves it: empty
    assert lo > hi


def test_a_moment_that_needs_the_forces_to_fit_is_kept_with_them(matrix):
    # thrusters 1, 4, 5 asked for 400, -200, 200 N: thruster 1 is beyond the limit, and
    # the yaw moment alone would need 436 N from thrusters 4 and 5; the forces' share
    # brings them back within it. The moment is kept and the forces scaled, not dropped.
    block = matrix[np.ix_(H_ROWS, H_COLS)]
    tau = block @ np.array([400.0, -200.0, 200.0])
    a = np.linalg.solve(block, [0.0, 0.0, tau[2]])
    assert np.abs(a).max() > LIMIT  # the moment alone does not fit
    out = ThrustAllocator(matrix).allocate(tau)
    applied = out.wrench_applied[H_ROWS]
    assert applied[2] == pytest.approx(tau[2], rel=1e-9)  # the moment, exactly
    s, f_lp = _lp_keep_moment(block, tau, moment=2)
    assert 0.5 < s < 0.9
    np.testing.assert_allclose(applied[:2], s * tau[:2], rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(out.forces[H_COLS], f_lp, atol=1e-6)


def test_the_factor_interval_s_lower_bound_from_a_small_negative_rate():
    from lfmujoco.controllers.allocation import factor_interval

    lo, hi = factor_interval(np.array([1.5, 0.0]), np.array([-0.5, 0.1]), 1.0)  # needs s >= 1
    assert (float(lo), float(hi)) == pytest.approx((1.0, 1.0))


@pytest.mark.parametrize("mode", ["scale", "priority"])
def test_limits_below_one_newton_scale_by_the_peak_itself(matrix, mode):
    # a 0.5 N limit (a model thruster): the scaling must use the request's own peak
    alloc = ThrustAllocator(matrix, limit=0.5, saturation=mode)
    tau = (matrix @ np.array([0.0, 0.0, 0.0, 0.4, 0.4]))[H_ROWS] * 2.0  # peak 0.8 N, pure surge
    out = alloc.allocate(tau)
    np.testing.assert_allclose(out.forces[H_COLS], [0.0, 0.5, 0.5], atol=1e-12)
    yaw_only = alloc.allocate([0.0, 0.0, 1.0])  # a moment that alone needs more than 0.5 N
    assert np.abs(yaw_only.forces).max() == pytest.approx(0.5)
    np.testing.assert_allclose(yaw_only.wrench_applied[[0, 1]], 0.0, atol=1e-12)


def test_a_scalar_vertical_request_is_refused_naming_it(matrix):
    with pytest.raises(ValueError, match="vertical 2"):
        ThrustAllocator(matrix).allocate([0.0, 0.0, 0.0], 5.0)


def test_a_request_just_beyond_the_limit_is_allocated_not_clipped(matrix):
    # 0.2 % over: the priority mode keeps the moment and scales the forces; clip would not
    block = matrix[np.ix_(H_ROWS, H_COLS)]
    tau = block @ (np.array([LIMIT, -LIMIT, LIMIT]) * 1.002)
    out = ThrustAllocator(matrix).allocate(tau)
    assert out.saturated[H_COLS].all()
    applied = out.wrench_applied[H_ROWS]
    assert np.abs(out.forces).max() <= LIMIT + 1e-9
    clipped = ThrustAllocator(matrix, saturation="clip").allocate(tau)
    assert not np.allclose(out.forces, clipped.forces)
    kept = _lp_keep_moment(block, tau, moment=2)
    if kept is not None:  # the moment kept exactly, the forces scaled as the LP finds
        _, f_lp = kept
        assert applied[2] == pytest.approx(tau[2], rel=1e-9)
        np.testing.assert_allclose(out.forces[H_COLS], f_lp, atol=1e-6)


@pytest.mark.parametrize("horizontal, vertical", [(np.zeros(4), np.zeros(2)), (np.zeros(2), np.zeros(2)),
                                                  (np.zeros(3), np.zeros(1)), (np.zeros(3), np.zeros(3))])
def test_requests_of_the_wrong_length_are_refused(matrix, horizontal, vertical):
    with pytest.raises(ValueError, match="horizontal must have 3 entries and vertical 2"):
        ThrustAllocator(matrix).allocate(horizontal, vertical)
