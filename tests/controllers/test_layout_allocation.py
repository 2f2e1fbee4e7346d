"""The priority allocator for any thruster layout (controllers/allocation.py, LayoutAllocator),
checked against scipy's linprog: the largest force factor that keeps the moments, and an
exact wrench whenever the request is feasible."""

import numpy as np
import pytest
from scipy.optimize import linprog

from lfmujoco.controllers.allocation import LayoutAllocator, ThrustAllocator
from lfmujoco.scene import build_scene
from lfmujoco.thrusters import thrust_allocation_matrix
from lfmujoco.vehicles import load_vehicle


@pytest.fixture(scope="module")
def bluerov_matrix():
    v = load_vehicle("bluerov2_heavy")
    return thrust_allocation_matrix(build_scene(1, payload=False, vehicles=[v]).model, "leader")


def _lp_factor(B, moment, force, lo, hi):
    """max s in [0, 1] with B f = moment + s force, lo <= f <= hi (None: infeasible)."""
    n = B.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A = np.hstack([B, -force[:, None]])
    res = linprog(c, A_eq=A, b_eq=moment, bounds=[(l, h) for l, h in zip(lo, hi)] + [(0.0, 1.0)], method="highs")
    return res.x[-1] if res.status == 0 else None


def _check_block(alloc, block, tau, lo, hi, out_forces):
    B = block.B
    moment = np.zeros_like(tau)
    moment[block.moments] = tau[block.moments]
    s_lp = _lp_factor(B, moment, tau - moment, lo[block.cols], hi[block.cols])
    f = out_forces[block.cols]
    assert np.all(f >= lo[block.cols] - 1e-9) and np.all(f <= hi[block.cols] + 1e-9)
    given = B @ f
    if s_lp is None:
        return "moment scaled"
    # the moments exactly, the forces scaled by the LP's largest factor
    np.testing.assert_allclose(given, moment + s_lp * (tau - moment), atol=1e-7 * max(1.0, np.abs(tau).max()))
    return "exact" if s_lp > 1 - 1e-9 else "scaled"


@pytest.mark.slow
def test_eight_thrusters_match_linprog_and_are_exact_when_feasible(bluerov_matrix):
    rng = np.random.default_rng(0)
    alloc = LayoutAllocator(bluerov_matrix, lower=-40.2, upper=51.5)
    kinds = {"exact": 0, "scaled": 0, "moment scaled": 0}
    for _ in range(300):
        tau_h = rng.normal(0, [60.0, 60.0, 8.0])
        out = alloc.allocate(tau_h, np.zeros(3))
        kinds[_check_block(alloc, alloc.h, tau_h, alloc.lower_limit, alloc.upper_limit, out.forces)] += 1
        tau_v = rng.normal(0, [80.0, 8.0, 6.0])
        out = alloc.allocate(np.zeros(3), tau_v)
        kinds[_check_block(alloc, alloc.v, tau_v, alloc.lower_limit, alloc.upper_limit, out.forces)] += 1
    # every kind of case was met
    assert kinds["exact"] > 100 and kinds["scaled"] > 50, kinds


def test_a_feasible_request_is_met_exactly_where_the_least_norm_forces_do_not_fit(bluerov_matrix):
    # 100 N of surge: the least-norm split asks 35.4 N of each horizontal thruster, within
    # range; 125 N asks 44.2 N, beyond the 40.2 N reverse of the rear pair, yet is feasible
    # (the null direction shifts load to the forward-pushing pair)
    alloc = LayoutAllocator(bluerov_matrix, lower=-40.2, upper=51.5)
    out = alloc.allocate(np.array([125.0, 0.0, 0.0]), np.zeros(3))
    assert np.abs(alloc.h.pinv @ [125.0, 0, 0]).max() > 40.2
    np.testing.assert_allclose(out.wrench_applied[[0, 1, 5]], [125.0, 0.0, 0.0], atol=1e-9)
    assert not out.saturated.any()


def test_the_horizontal_thrusters_roll_and_pitch_are_cancelled(bluerov_matrix):
    alloc = LayoutAllocator(bluerov_matrix, lower=-40.2, upper=51.5)
    out = alloc.allocate(np.array([60.0, 30.0, 3.0]), np.array([0.0, 0.0, 0.0]))
    np.testing.assert_allclose(out.wrench_applied, [60.0, 30.0, 0.0, 0.0, 0.0, 3.0], atol=1e-9)


def test_batched_requests_give_each_run_its_own_answer(bluerov_matrix):
    rng = np.random.default_rng(1)
    alloc = LayoutAllocator(bluerov_matrix, lower=-40.2, upper=51.5)
    h, v = rng.normal(0, 80, (4, 3, 3)), rng.normal(0, 20, (4, 3, 3))
    out = alloc.allocate(h, v)
    one = alloc.allocate(h[2, 1], v[2, 1])
    np.testing.assert_allclose(out.forces[2, 1], one.forces, atol=1e-12)


def test_more_redundancy_than_one_direction_matches_linprog():
    # five horizontal thrusters at random angles (two redundant directions), two vertical
    rng = np.random.default_rng(2)
    T = np.zeros((6, 7))
    for j in range(5):
        ang, pos = rng.uniform(0, 2 * np.pi), rng.uniform(-0.5, 0.5, 2)
        d = np.array([np.cos(ang), np.sin(ang), 0.0])
        T[:3, j] = d
        T[3:, j] = np.cross([pos[0], pos[1], 0.0], d)
    T[2, 5:] = 1.0
    T[3, 5:] = [0.3, -0.3]
    alloc = LayoutAllocator(T, lower=-30.0, upper=50.0)
    assert alloc.h.null.shape[1] == 2 and not alloc.pitch
    for _ in range(100):
        tau = rng.normal(0, [80.0, 80.0, 15.0])
        out = alloc.allocate(tau, np.zeros(2))
        _check_block(alloc, alloc.h, tau, alloc.lower_limit, alloc.upper_limit, out.forces)


def test_on_minervas_layout_it_agrees_with_the_paper_allocator():
    T = thrust_allocation_matrix(build_scene(1, payload=False).model, "leader")
    rng = np.random.default_rng(3)
    h, v = rng.normal(0, [300, 300, 60], (200, 3)), rng.normal(0, [300, 60], (200, 2))
    a = ThrustAllocator(T).allocate(h, v)
    b = LayoutAllocator(T, lower=-300.0, upper=300.0).allocate(h, v)
    np.testing.assert_allclose(b.forces, a.forces, atol=1e-6)


def test_a_layout_it_cannot_serve_is_refused():
    T = np.zeros((6, 4))
    T[0, :] = 1.0  # four thrusters all pushing forward: no sway, no yaw
    T[2, 3] = 0.0
    with pytest.raises(ValueError, match="rank"):
        LayoutAllocator(np.hstack([T, np.eye(6)[:, [2]], np.eye(6)[:, [2]]]), lower=-1.0, upper=1.0)
