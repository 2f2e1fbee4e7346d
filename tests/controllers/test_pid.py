"""PID against closed forms: a sampled double integrator, the derivative kick,
anti-windup and the derivative filter."""

import numpy as np
import pytest

from lfmujoco.controllers.pid import PID


def _double_integrator_closed_form(kp, ki, kd, dt, ref, steps, e_prev0):
    """Positions x_k of x'' = u under the PID, from the eigen-decomposition.

    Exact ZOH of x'' = u: x+ = x + dt v + dt^2/2 u, v+ = v + dt u. State
    z = (x, v, I_{k-1}, e_{k-1}); z_{k+1} = Phi z_k + gamma, so
    z_k = z* + V diag(l^k) V^{-1} (z_0 - z*) with (I - Phi) z* = gamma.
    """
    # e_k = ref - x_k;  u_k = kp e + ki (I + dt e) + kd (e - e_prev)/dt
    e_row, e_off = np.array([-1.0, 0, 0, 0]), ref
    u_row = kp * e_row + ki * (np.array([0, 0, 1.0, 0]) + dt * e_row) + kd * (e_row - np.array([0, 0, 0, 1.0])) / dt
    u_off = (kp + ki * dt + kd / dt) * e_off
    phi = np.array(
        [
            [1.0, dt, 0, 0] + 0.5 * dt**2 * u_row,
            [0, 1.0, 0, 0] + dt * u_row,
            np.array([0, 0, 1.0, 0]) + dt * e_row,
            e_row,
        ]
    )
    gamma = np.array([0.5 * dt**2 * u_off, dt * u_off, dt * e_off, e_off])
    z_star = np.linalg.solve(np.eye(4) - phi, gamma)
    lam, vec = np.linalg.eig(phi)
    z0 = np.array([0.0, 0.0, 0.0, e_prev0])
    coeff = np.linalg.solve(vec, z0 - z_star)
    k = np.arange(steps)
    z = z_star[None, :] + ((lam[None, :] ** k[:, None]) * coeff[None, :]) @ vec.T
    return np.real(z[:, 0]), z_star, np.max(np.abs(lam))


@pytest.mark.parametrize("first_step", ["zero", "hold"])
def test_double_integrator_matches_eigen_decomposition(first_step):
    kp, ki, kd, dt, ref, steps = 2.0, 0.5, 1.5, 0.1, 1.0, 400
    expected, z_star, radius = _double_integrator_closed_form(
        kp, ki, kd, dt, ref, steps, e_prev0=0.0 if first_step == "zero" else ref
    )
    assert radius < 1.0  # the chosen gains give a stable sampled loop
    np.testing.assert_allclose(z_star, [ref, 0.0, 0.0, 0.0], atol=1e-12)  # integral action

    pid = PID(kp, ki, kd, dt, first_step=first_step)
    x, v, simulated = 0.0, 0.0, []
    for _ in range(steps):
        simulated.append(x)
        u = pid.step(ref - x)[0]
        x, v = x + dt * v + 0.5 * dt**2 * u, v + dt * u
    np.testing.assert_allclose(simulated, expected, rtol=0, atol=1e-10)
    assert abs(simulated[-1] - ref) < 1e-2


def test_first_step_zero_kicks_and_hold_does_not():
    kp, ki, kd, dt = np.array([5.0, 1.0]), np.array([3.0, 0.0]), np.array([10.0, 2.0]), 0.1
    rng = np.random.default_rng(1)
    errors = rng.normal(size=(20, 2))
    zero = PID(kp, ki, kd, dt, first_step="zero")
    hold = PID(kp, ki, kd, dt, first_step="hold")
    out_zero = np.array([zero.step(e) for e in errors])
    out_hold = np.array([hold.step(e) for e in errors])
    np.testing.assert_allclose(out_hold[0], kp * errors[0] + ki * errors[0] * dt, rtol=1e-14)
    np.testing.assert_allclose(out_zero[0] - out_hold[0], kd * errors[0] / dt, rtol=1e-13)
    np.testing.assert_allclose(out_zero[1:], out_hold[1:], rtol=0, atol=1e-12)


def test_running_sum_and_backward_difference():
    pid = PID(0.0, 2.0, 3.0, 0.5)
    errors = [1.0, 4.0, -2.0]
    out = [pid.step(e)[0] for e in errors]
    # I_k = sum e_j dt; d_k = (e_k - e_{k-1})/dt with e_{-1} = 0
    expected = [2 * 0.5 + 3 * 2.0, 2 * 2.5 + 3 * 6.0, 2 * 1.5 + 3 * (-12.0)]
    np.testing.assert_allclose(out, expected, rtol=1e-14)
    np.testing.assert_allclose(pid.integral, [1.5])
    np.testing.assert_allclose(pid.previous_error, [-2.0])
    np.testing.assert_allclose(pid.last_output, [expected[-1]])
    pid.reset()
    assert pid.previous_error is None and pid.last_output is None and pid.steps == 0
    np.testing.assert_array_equal(pid.integral, [0.0])


def test_integral_limit_clamps_ki_times_integral_per_axis():
    dt = 0.1
    pid = PID(0.0, [2.0, 4.0], 0.0, dt, integral_limit=[0.5, 1.0])
    free = PID(0.0, [2.0, 4.0], 0.0, dt)
    out = np.array([pid.step([1.0, 1.0]) for _ in range(10)])
    # Ki I grows by Ki dt per step until it meets the limit
    np.testing.assert_allclose(out[:, 0], np.minimum(0.2 * np.arange(1, 11), 0.5), atol=1e-12)
    np.testing.assert_allclose(out[:, 1], np.minimum(0.4 * np.arange(1, 11), 1.0), atol=1e-12)
    for _ in range(10):
        free.step([1.0, 1.0])
    # Error reverses: the clamped integral starts unwinding from the limit.
    np.testing.assert_allclose(pid.step([-1.0, -1.0]), [2.0 * (0.25 - 0.1), 4.0 * (0.25 - 0.1)], atol=1e-12)
    np.testing.assert_allclose(free.step([-1.0, -1.0]), [2.0 * 0.9, 4.0 * 0.9], atol=1e-12)


def test_derivative_filter_first_order_response_to_a_ramp():
    dt, tau, slope = 0.1, 0.4, 3.0
    pid = PID(0.0, 0.0, 1.0, dt, first_step="hold", derivative_filter_tau=tau)
    a = dt / (tau + dt)
    k = np.arange(30)
    out = np.array([pid.step(slope * dt * j)[0] for j in k])
    # raw derivative 0 at k = 0, slope after; backward-Euler filter from zero
    np.testing.assert_allclose(out, slope * (1.0 - (1.0 - a) ** k), rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs, exc, message",
    [
        (dict(kp=1, ki=0, kd=0, dt=0.0), ValueError, "dt must be a finite number > 0"),
        (dict(kp=1, ki=0, kd=0, dt=-0.1), ValueError, "dt must be a finite number > 0"),
        (dict(kp=1, ki=0, kd=0, dt="0.1"), TypeError, "dt must be a real number"),
        (dict(kp=1, ki=0, kd=0, dt=True), TypeError, "dt must be a real number"),
        (dict(kp=[1, 2], ki=[1, 2, 3], kd=0, dt=0.1), ValueError, "kp, ki and kd must have the same number of axes"),
        (dict(kp=-1, ki=0, kd=0, dt=0.1), ValueError, "kp must be >= 0 in every entry"),
        (dict(kp=1, ki=np.nan, kd=0, dt=0.1), ValueError, "ki must be finite"),
        (dict(kp=1, ki=0, kd="a", dt=0.1), TypeError, "kd must be an array of real numbers"),
        # ragged: not one set of gains per run
        (dict(kp=1, ki=0, kd=[[1.0, 2.0], [1.0]], dt=0.1), TypeError, "kd must be an array of real numbers"),
        (dict(kp=1, ki=1, kd=0, dt=0.1, integral_limit=0.0), ValueError, "integral_limit must be > 0"),
        (dict(kp=[1, 1], ki=1, kd=0, dt=0.1, integral_limit=[1, 1, 1]), ValueError, "integral_limit must be a scalar"),
        (dict(kp=1, ki=1, kd=0, dt=0.1, first_step="last"), ValueError, r"first_step must be one of \['zero', 'hold'\]"),
        (dict(kp=1, ki=1, kd=0, dt=0.1, derivative_filter_tau=-1.0), ValueError,
         "derivative_filter_tau must be a finite number > 0"),
        (dict(kp=[1, 1], ki=1, kd=0, dt=0.1, angle_axes=[2]), ValueError, "angle_axes must index the 2 axes"),
    ],
)
def test_bad_arguments_are_named(kwargs, exc, message):
    with pytest.raises(exc, match=message):
        PID(**kwargs)


def test_gains_with_a_leading_axis_are_one_set_per_run():
    # By design the gains may carry batch axes now: [[1.0]] is one run with one axis.
    pid = PID(1.0, 0.0, [[1.0]], 0.1)
    assert pid.n == 1
    np.testing.assert_allclose(pid.step([[2.0]]), [[2.0 + 2.0 / 0.1]])


def test_defaults():
    pid = PID([1.0, 2.0, 3.0], 0.5, 0.0, 0.1)
    assert pid.n == 3 and pid.first_step == "zero" and pid.anti_windup is True
    assert pid.integral_limit is None and pid.derivative_filter_tau is None and pid.angle_axes == ()
    assert pid.previous_error is None and pid.last_output is None and pid.steps == 0
    np.testing.assert_array_equal(pid.integral, np.zeros(3))
    assert PID(2.0, 0.0, 0.0, 0.1).step(3.0).tolist() == [6.0]  # one axis: a scalar error works


def test_bad_error_shape_is_named():
    pid = PID([1, 1, 1], 0, 0, 0.1)
    with pytest.raises(ValueError, match="error"):
        pid.step([1.0, 2.0])
    with pytest.raises(ValueError, match="error"):
        pid.step([1.0, np.inf, 0.0])


def test_wrapped_heading_error_crossing_pi_gives_no_derivative_spike():
    import math

    from lfmujoco.controllers.pid import PID

    plain = PID(kp=0.0, ki=0.0, kd=1.0, dt=0.1, first_step="hold")
    wrapped = PID(kp=0.0, ki=0.0, kd=1.0, dt=0.1, first_step="hold", angle_axes=[0])
    for pid in (plain, wrapped):
        pid.step([math.pi - 0.01])
    # The error moves by 0.02 rad across +-pi: its wrapped value jumps by almost 2 pi.
    assert abs(wrapped.step([-math.pi + 0.01])[0] - 0.2) < 1e-9
    assert abs(plain.step([-math.pi + 0.01])[0]) > 60.0


# ---------------------------------------------------------------- anti-windup (conditional integration)


def _saturated_integrator(anti_windup, errors, limit=0.25):
    pid = PID(0.0, 1.0, 0.0, 0.1, anti_windup=anti_windup)
    out, undone = [], []
    for e in errors:
        u = pid.step(e)[0]
        undone.append(bool(pid.feedback(np.clip([u], -limit, limit))[0]))
        out.append(u)
    return pid, np.array(out), undone


def test_feedback_freezes_the_integral_while_the_actuator_is_short():
    # Ki = 1, dt = 0.1, e = 1: Ki I = 0.1, 0.2, then 0.3 > 0.25, which the actuator
    # cannot deliver: that step's integration is undone, so I holds at 0.2 and each
    # saturated step asks 0.3 again. When the error reverses, it unwinds from 0.2.
    pid, out, undone = _saturated_integrator(True, [1.0] * 10 + [-1.0])
    np.testing.assert_allclose(out[:10], [0.1, 0.2] + [0.3] * 8, atol=1e-12)
    assert undone[:10] == [False, False] + [True] * 8
    assert out[10] == pytest.approx(0.2 - 0.1) and undone[10] is False
    np.testing.assert_allclose(pid.integral, [0.1], atol=1e-12)
    # without anti-windup the integral grows to 1.0 and still pushes after the reversal
    free, out_free, undone_free = _saturated_integrator(False, [1.0] * 10 + [-1.0])
    np.testing.assert_allclose(out_free, list(0.1 * np.arange(1, 11)) + [0.9], atol=1e-12)
    assert not any(undone_free)


def test_feedback_lets_an_unwinding_integral_unwind():
    # Short of the request, but this step's integration pulls the output back from the
    # limit (error and output of opposite signs): it is kept.
    pid = PID(0.0, 1.0, 0.0, 0.1)
    for _ in range(5):
        pid.step(1.0)
    u = pid.step(-0.1)[0]  # Ki I = 0.5 - 0.01
    assert u == pytest.approx(0.49)
    assert not pid.feedback([0.25])[0]
    np.testing.assert_allclose(pid.integral, [0.49], atol=1e-12)


def test_feedback_at_the_boundary_and_on_axes_without_integral():
    pid = PID([1.0, 1.0], [1.0, 0.0], 0.0, 0.1)
    u = pid.step([2.0, 2.0])  # (2 + 0.2, 2)
    np.testing.assert_allclose(u, [2.2, 2.0])
    # delivered in full (to rounding): nothing undone; short on the Ki = 0 axis: nothing to undo
    np.testing.assert_array_equal(pid.feedback([2.2 * (1 - 1e-12), 1.0]), [False, False])
    np.testing.assert_allclose(pid.integral, [0.2, 0.2])
    u = pid.step([2.0, 2.0])
    np.testing.assert_array_equal(pid.feedback([2.2, 1.0]), [True, False])  # 2.2 of 2.4 delivered
    np.testing.assert_allclose(pid.integral, [0.2, 0.4], atol=1e-12)


def test_feedback_needs_a_step_and_the_output_s_shape():
    pid = PID([1.0, 1.0], 1.0, 0.0, 0.1)
    with pytest.raises(RuntimeError, match="step first"):
        pid.feedback([0.0, 0.0])
    pid.step([1.0, 1.0])
    with pytest.raises(ValueError, match="delivered"):
        pid.feedback([0.0, 0.0, 0.0])


def test_a_batch_gives_each_run_the_bits_of_its_own_pid():
    rng = np.random.default_rng(3)
    runs = 4
    kp, ki, kd = rng.uniform(0, 5, (runs, 3)), rng.uniform(0, 2, (runs, 3)), rng.uniform(0, 3, (runs, 3))
    opts = dict(derivative_filter_tau=0.3, angle_axes=[2], integral_limit=4.0)
    batch = PID(kp, ki, kd, 0.1, **opts)
    alone = [PID(kp[r], ki[r], kd[r], 0.1, **opts) for r in range(runs)]
    for _ in range(30):
        e = rng.normal(0, 2, (runs, 3))
        e[:, 2] = np.pi - np.mod(np.pi - 3 * e[:, 2], 2 * np.pi)  # a wrapped heading
        out = batch.step(e)
        limit = rng.uniform(0.5, 5.0, (runs, 3))
        batch.feedback(np.clip(out, -limit, limit))
        for r in range(runs):
            one = alone[r].step(e[r])
            alone[r].feedback(np.clip(one, -limit[r], limit[r]))
            np.testing.assert_array_equal(out[r], one)
    for r in range(runs):
        np.testing.assert_array_equal(batch.integral[r], alone[r].integral)


# -- written against the mutants cosmic-ray left alive (docs/testing.md) ------------------------
@pytest.mark.parametrize("first_step", ["zero", "hold"])
def test_reset_rows_restarts_those_runs_exactly_as_a_fresh_pid(first_step):
    kp, ki, kd = np.array([5.0, 1.0]), np.array([3.0, 0.5]), np.array([10.0, 2.0])
    rng = np.random.default_rng(4)
    errors = rng.normal(size=(12, 3, 2))  # periods, runs, axes
    batch = PID(kp, ki, kd, 0.1, first_step=first_step)
    for e in errors[:5]:
        batch.step(e)
    batch.reset_rows(np.array([False, True, False]))
    fresh = PID(kp, ki, kd, 0.1, first_step=first_step)
    alone = PID(kp, ki, kd, 0.1, first_step=first_step)
    for e in errors[:5]:
        alone.step(e[[0]])
    for e in errors[5:]:
        out = batch.step(e)
        np.testing.assert_array_equal(out[1], fresh.step(e[[1]])[0])  # the reset run: a new PID
        np.testing.assert_array_equal(out[0], alone.step(e[[0]])[0])  # the others: untouched
    # a second reset of another run, before the first reset's step, keeps both fresh
    batch.reset_rows(np.array([True, False, False]))
    batch.reset_rows(np.array([False, False, True]))
    first, third = PID(kp, ki, kd, 0.1, first_step=first_step), PID(kp, ki, kd, 0.1, first_step=first_step)
    out = batch.step(errors[0])
    np.testing.assert_array_equal(out[0], first.step(errors[0][[0]])[0])
    np.testing.assert_array_equal(out[2], third.step(errors[0][[2]])[0])


def test_reset_rows_before_any_step_is_harmless():
    pid = PID(1.0, 1.0, 1.0, 0.1)
    pid.reset_rows(np.array([True, False]))
    np.testing.assert_array_equal(pid.step(np.ones((2, 1))), PID(1.0, 1.0, 1.0, 0.1).step(np.ones((2, 1))))


def test_a_measured_error_rate_replaces_the_difference_and_is_checked():
    pid = PID([2.0, 1.0], 0.0, [3.0, 4.0], 0.1)
    np.testing.assert_allclose(pid.step([1.0, -1.0], error_rate=[0.5, 0.25]), [2 + 1.5, -1 + 1.0])
    for bad in ([0.5], [[0.5, 0.1]], [np.nan, 0.0]):
        with pytest.raises(ValueError, match="error_rate"):
            PID([2.0, 1.0], 0.0, [3.0, 4.0], 0.1).step([1.0, -1.0], error_rate=bad)


def test_steps_count_the_periods_since_the_reset():
    pid = PID(1.0, 0.0, 0.0, 0.1)
    for _ in range(3):
        pid.step(1.0)
    assert pid.steps == 3
    pid.reset()
    assert pid.steps == 0 and pid.previous_error is None


def test_integral_limit_applies_for_gains_below_one_and_not_where_ki_is_zero():
    pid = PID([1.0, 1.0], [0.5, 0.0], 0.0, 1.0, integral_limit=[1.0, 1.0])
    for _ in range(10):
        out = pid.step([1.0, 1.0])
    assert pid.integral[0] == pytest.approx(2.0)  # |Ki I| <= 1 with Ki = 0.5
    assert pid.integral[1] == pytest.approx(10.0)  # no integral action: nothing to bound
    np.testing.assert_allclose(out, [1.0 + 1.0, 1.0])


def test_feedback_undoes_only_on_integrating_axes_where_the_error_pushes_the_same_way():
    pid = PID([1.0, 1.0, 1.0], [1.0, 0.0, 1.0], 0.0, 0.1)
    want = pid.step([2.0, 2.0, -2.0])  # +, + (no Ki), -
    before = pid.integral.copy()
    undone = pid.feedback(np.zeros(3))  # nothing delivered
    np.testing.assert_array_equal(undone, [True, False, True])
    np.testing.assert_allclose(pid.integral, before - np.array([2.0, 0.0, -2.0]) * 0.1)
    # delivered to within rounding of the request: not short, nothing undone
    pid2 = PID(1.0, 1.0, 0.0, 0.1)
    out = pid2.step(1.0)
    assert not pid2.feedback(out * (1 - 1e-12)).any()
    # a request of exactly zero delivered as zero is not short either
    pid3 = PID(1.0, 1.0, 0.0, 0.1)
    pid3.step(0.0)
    assert not pid3.feedback(np.zeros(1)).any()
    assert want.shape == (3,)


def test_angle_axes_and_gain_shapes_are_checked_at_their_bounds():
    PID([1.0, 1.0, 1.0], 0.0, 0.0, 0.1, angle_axes=(0, 2))
    for axes in ((-1,), (3,), (7,)):
        with pytest.raises(ValueError, match="angle_axes"):
            PID([1.0, 1.0, 1.0], 0.0, 0.0, 0.1, angle_axes=axes)
    with pytest.raises(ValueError, match="same number of axes"):
        PID([1.0, 1.0], [1.0, 1.0, 1.0], 0.0, 0.1)
    PID([1.0, 1.0], 1.0, [0.0], 0.1)  # one value broadcasts
    with pytest.raises(ValueError, match="error must have 1 entries"):
        PID(1.0, 0.0, 0.0, 0.1).step(np.zeros(0))
    with pytest.raises(ValueError, match="error must have 2 entries"):
        PID([1.0, 1.0], 0.0, 0.0, 0.1).step(1.0)


def test_feedback_forgives_rounding_short_of_the_request_absolute_and_relative():
    # a request of 1e-12 delivered as 0, and one of 300 delivered 1e-8 short: rounding, not saturation
    for e, short_by in ((1e-12, 1e-12), (300.0, 1e-8)):
        pid = PID(1.0, 1e-3, 0.0, 0.1)
        want = pid.step(e)
        assert not pid.feedback(want - short_by).any(), e
    # clearly short: undone
    pid = PID(1.0, 1e-3, 0.0, 0.1)
    want = pid.step(300.0)
    assert pid.feedback(want - 1e-3).all()
