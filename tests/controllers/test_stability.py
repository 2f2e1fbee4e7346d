"""Routh-Hurwitz against np.roots, the characteristic polynomials against
closed-loop state matrices, and the sampled loop against the controller classes."""

import numpy as np
import pytest

from lfmujoco.controllers.follower import FollowerMethod1, FollowerMethod2, FollowerMethod3
from lfmujoco.controllers.formation import FormationController
from lfmujoco.controllers.pid import PID
from lfmujoco.controllers.stability import (
    method1_characteristic_polynomial,
    method2_characteristic_polynomial,
    method3_characteristic_polynomial,
    routh_hurwitz_stable,
    sampled_closed_loop_matrix,
)

M_U, X_U = 753.0, 29.0  # surge mass (M_RB + M_A), kg, and linear damping, N s/m (Mo 2015)


def test_table6_follower_surge_force_is_unstable_and_acceleration_stable():
    p_force = method1_characteristic_polynomial(M_U, X_U, 5.0, 3.0, 10.0, 1.0, output="force")
    np.testing.assert_array_equal(p_force, [763.0, 44.0, 8.0, 3.0])  # (m+Kd) s^3 + (X_u+Kp+Kd k) s^2 + (Ki+Kp k) s + Ki k
    assert not routh_hurwitz_stable(p_force)  # 44 * 8 < 763 * 3
    assert np.max(np.roots(p_force).real) > 0
    p_acc = method1_characteristic_polynomial(M_U, X_U, 5.0, 3.0, 10.0, 1.0, output="acceleration")
    np.testing.assert_allclose(p_acc, [M_U * 11, X_U + M_U * 15, M_U * 8, M_U * 3])
    assert routh_hurwitz_stable(p_acc)
    assert np.max(np.roots(p_acc).real) < 0


def test_ki_zero_drops_the_spurious_root_at_the_origin():
    p = method1_characteristic_polynomial(107.31, 45.0, 5.0, 0.0, 1.0, 1.0)  # Table 6 yaw
    np.testing.assert_allclose(p, [108.31, 51.0, 5.0])
    assert routh_hurwitz_stable(p)


def _closed_loop_matrix(method, m, x, kp, ki, kd, k):
    """Continuous closed loop written out from the block diagram (lambda_d = 0).

    State (nu, x[, x_d], I); lambda_dot = nu, nu_d = -k x, plant m nu_dot + X nu = F,
    F = Kp e + Ki I + Kd e_dot.
    """
    if method == 1:  # e = -k x - nu, e_dot = -k nu - nu_dot: (m + Kd) nu_dot = ...
        a = np.array([[(-x - kp - kd * k) / (m + kd), -kp * k / (m + kd), ki / (m + kd)], [1, 0, 0], [-1, -k, 0]])
    elif method == 2:  # x_d_dot = -k x, e = x_d - x, e_dot = -k x - nu
        a = np.array(
            [[(-x - kd) / m, (-kp - kd * k) / m, kp / m, ki / m], [1, 0, 0, 0], [0, -k, 0, 0], [0, -1, 1, 0]]
        )
    else:  # e = -x, e_dot = -nu
        a = np.array([[(-x - kd) / m, -kp / m, ki / m], [1, 0, 0], [0, -1, 0]])
    return a


@pytest.mark.parametrize("method", [1, 2, 3])
@pytest.mark.parametrize("output", ["force", "acceleration"])
def test_polynomials_match_closed_loop_eigenvalues(method, output):
    rng = np.random.default_rng(method)
    for _ in range(5):
        m, x = rng.uniform(50, 800), rng.uniform(0, 50)
        kp, ki, kd, k = rng.uniform(0.1, 10, 4)
        g = m if output == "acceleration" else 1.0
        a = _closed_loop_matrix(method, m, x, g * kp, g * ki, g * kd, k)
        if method == 3:
            poly = method3_characteristic_polynomial(m, x, kp, ki, kd, output=output)
        else:
            fn = method1_characteristic_polynomial if method == 1 else method2_characteristic_polynomial
            poly = fn(m, x, kp, ki, kd, k, output=output)
        np.testing.assert_allclose(
            np.sort_complex(np.roots(poly)), np.sort_complex(np.linalg.eigvals(a)), rtol=1e-6, atol=1e-9
        )
        assert routh_hurwitz_stable(poly) == bool(np.all(np.linalg.eigvals(a).real < 0))


def test_routh_hurwitz_agrees_with_roots_on_random_polynomials():
    rng = np.random.default_rng(0)
    seen = {True: 0, False: 0}
    for _ in range(400):
        degree = int(rng.integers(1, 8))
        if rng.random() < 0.5:  # random coefficients: mostly unstable
            coeffs = rng.normal(size=degree + 1)
        else:  # from random roots (complex pairs and real roots), mostly stable
            n_pairs = int(rng.integers(0, degree // 2 + 1))
            re = -rng.uniform(0.01, 3, degree) * np.where(rng.random(degree) < 0.85, 1, -1)
            im = rng.uniform(0.1, 3, n_pairs)
            roots = np.concatenate(
                [re[:n_pairs] + 1j * im, re[:n_pairs] - 1j * im, re[n_pairs : degree - n_pairs]]
            )
            coeffs = np.real(np.poly(roots)) * rng.uniform(0.1, 10) * rng.choice([-1, 1])
        real_parts = np.roots(coeffs).real
        if np.min(np.abs(real_parts)) < 1e-6:
            continue  # too close to the axis for either method to call
        expected = bool(np.all(real_parts < 0))
        assert routh_hurwitz_stable(coeffs) == expected, coeffs
        seen[expected] += 1
    assert seen[True] > 50 and seen[False] > 50


@pytest.mark.parametrize(
    "coeffs, expected",
    [
        ([1.0, 0.0, 1.0], False),  # s^2 + 1: roots on the axis (zero in the first column)
        ([1.0, 1.0, 1.0, 1.0], False),  # (s + 1)(s^2 + 1): a zero row
        ([1.0, 2.0, 1.0], True),  # (s + 1)^2
        ([-1.0, -3.0, -2.0], True),  # -(s + 1)(s + 2): overall sign does not matter
        ([0.0, 0.0, 1.0, 2.0], True),  # leading zeros ignored: s + 2
        ([1.0, 0.0], False),  # s: root at the origin
        ([5.0], True),  # a non-zero constant has no roots
        ([1.0, -1.0, 2.0], False),
        ([1.0, 1.0, 2.0, 2.0, 3.0], False),  # zero first entry in a non-zero row; 2 roots in the RHP
    ],
)
def test_routh_hurwitz_edge_cases(coeffs, expected):
    assert routh_hurwitz_stable(coeffs) is expected


@pytest.mark.parametrize(
    "call, exc, name",
    [
        (lambda: routh_hurwitz_stable([]), ValueError, "coeffs"),
        (lambda: routh_hurwitz_stable([0.0, 0.0]), ValueError, "coeffs"),
        (lambda: routh_hurwitz_stable([1.0, np.nan]), ValueError, "coeffs"),
        (lambda: routh_hurwitz_stable("abc"), TypeError, "coeffs"),
        (lambda: method1_characteristic_polynomial(0.0, X_U, 5, 3, 10, 1), ValueError, "mass"),
        (lambda: method1_characteristic_polynomial(M_U, X_U, 5, 3, 10, 0.0), ValueError, "k"),
        (lambda: method1_characteristic_polynomial(M_U, X_U, -5, 3, 10, 1), ValueError, "kp"),
        (lambda: method1_characteristic_polynomial(M_U, X_U, 5, 3, 10, 1, output="N"), ValueError, "output"),
        (lambda: sampled_closed_loop_matrix(4, M_U, X_U, 5, 3, 10, 1, 0.1), ValueError, "method"),
        (lambda: sampled_closed_loop_matrix(1, M_U, X_U, 5, 3, 10, 1, 0.0), ValueError, "dt"),
    ],
)
def test_bad_arguments_are_named(call, exc, name):
    with pytest.raises(exc, match=name):
        call()


def _simulate_surge(cls, output, kp, ki, kd, k, dt, steps, tau=None):
    """Follower controller on a surge-only plant m u_dot + X u = F, exact ZOH.

    Leader at rest at the origin; the follower starts at the origin, so only
    surge moves. Returns the deviation states (u, x - lambda_d) per step.
    """
    pid = PID([kp, kp, kp], [ki, ki, ki], [kd, kd, kd], dt, derivative_filter_tau=tau)
    follower = cls(pid, FormationController(k), output=output, mass=[M_U, 762.0, 107.31])
    if cls is FollowerMethod2:
        follower.reset(np.zeros(3))
    decay = np.exp(-X_U / M_U * dt)
    u = x = 0.0
    out = []
    for _ in range(steps):
        out.append((u, x + 4.24))
        force = follower.step(np.zeros(3), np.zeros(3), [x, 0.0, 0.0], [u, 0.0, 0.0])
        assert force[1] == 0.0 and force[2] == 0.0
        u_next = decay * u + (1 - decay) * force[0] / X_U
        x += (1 - decay) * M_U / X_U * u + (dt - (1 - decay) * M_U / X_U) * force[0] / X_U
        u = u_next
    return np.array(out)


@pytest.mark.parametrize(
    "method, cls, gains, output, tau",
    [
        (1, FollowerMethod1, (5.0, 3.0, 10.0), "force", None),  # Table 6 surge
        (1, FollowerMethod1, (5.0, 3.0, 10.0), "acceleration", 1.0),
        (1, FollowerMethod1, (1.0, 1.0, 0.0), "acceleration", None),  # Table 3 Method 1
        (2, FollowerMethod2, (5.0, 0.0, 5.0), "force", None),  # Table 3 Method 2
        (2, FollowerMethod2, (5.0, 1.0, 5.0), "acceleration", 0.5),
        (3, FollowerMethod3, (5.0, 0.0, 5.0), "acceleration", None),  # Table 3 Method 3
        (3, FollowerMethod3, (5.0, 3.0, 10.0), "force", None),
    ],
)
def test_sampled_matrix_reproduces_the_controller_classes(method, cls, gains, output, tau):
    kp, ki, kd = gains
    dt, k, steps = 0.1, 0.7, 60
    sim = _simulate_surge(cls, output, kp, ki, kd, k, dt, steps, tau)
    phi = sampled_closed_loop_matrix(method, M_U, X_U, kp, ki, kd, k, dt, output=output, derivative_filter_tau=tau)
    z = np.zeros(phi.shape[0])
    z[1] = 4.24  # x - lambda_d; everything else starts at rest (e_prev = 0: "zero" first step)
    if method == 2:
        z[2] = 4.24  # x_d - lambda_d: the desired pose starts at the follower
    states = []
    for _ in range(steps):
        states.append(z[:2].copy())
        z = phi @ z
    scale = np.max(np.abs(states))
    np.testing.assert_allclose(sim, np.array(states), rtol=0, atol=1e-9 * scale)


def test_sampled_force_loop_tracks_continuous_roots_at_small_dt():
    dt = 1e-3
    phi = sampled_closed_loop_matrix(1, M_U, X_U, 5.0, 3.0, 10.0, 1.0, dt)
    growth = np.log(np.max(np.abs(np.linalg.eigvals(phi)))) / dt
    roots = np.roots(method1_characteristic_polynomial(M_U, X_U, 5.0, 3.0, 10.0, 1.0))
    assert growth == pytest.approx(np.max(roots.real), rel=1e-2)
    assert growth > 0.04  # about 0.048 1/s: the printed force reading diverges


def test_sampled_acceleration_loop_needs_a_derivative_filter():
    """Kd = 10 on the velocity error, read as acceleration: the raw backward
    difference gives an eigenvalue near -Kd (the loop flips and grows every
    period); a 1 s derivative low-pass makes it stable."""
    raw = sampled_closed_loop_matrix(1, M_U, X_U, 5.0, 3.0, 10.0, 1.0, 0.1, output="acceleration")
    assert np.max(np.abs(np.linalg.eigvals(raw))) > 9.0
    filt = sampled_closed_loop_matrix(
        1, M_U, X_U, 5.0, 3.0, 10.0, 1.0, 0.1, output="acceleration", derivative_filter_tau=1.0
    )
    assert np.max(np.abs(np.linalg.eigvals(filt))) < 1.0


def _simulate_surge_batch(cls, output, gains, k, dt, steps, tau=None):
    """As :func:`_simulate_surge`, for runs with different gains on one leading batch
    axis (the way the loop steps a batch): one PID and one follower for all of them."""
    gains = np.asarray(gains, float)  # (R, 3): kp, ki, kd
    n = len(gains)
    kp, ki, kd = (np.repeat(gains[:, i: i + 1], 3, axis=1) for i in range(3))
    pid = PID(kp, ki, kd, dt, derivative_filter_tau=tau)
    follower = cls(pid, FormationController(k), output=output, mass=[M_U, 762.0, 107.31])
    if cls is FollowerMethod2:
        follower.reset(np.zeros((n, 3)))
    decay = np.exp(-X_U / M_U * dt)
    u, x = np.zeros(n), np.zeros(n)
    out = []
    zeros = np.zeros((n, 3))
    for _ in range(steps):
        out.append(np.stack([u, x + 4.24], axis=-1))
        eta = np.stack([x, np.zeros(n), np.zeros(n)], axis=-1)
        nu = np.stack([u, np.zeros(n), np.zeros(n)], axis=-1)
        force = follower.step(zeros, zeros, eta, nu)[:, 0]
        u_next = decay * u + (1 - decay) * force / X_U
        x = x + (1 - decay) * M_U / X_U * u + (dt - (1 - decay) * M_U / X_U) * force / X_U
        u = u_next
    return np.array(out).transpose(1, 0, 2)  # (R, steps, 2)


@pytest.mark.parametrize(
    "method, cls, output, tau",
    [(1, FollowerMethod1, "acceleration", 1.0), (2, FollowerMethod2, "force", None),
     (3, FollowerMethod3, "acceleration", None)],
)
def test_a_batch_of_gains_matches_each_run_s_sampled_matrix(method, cls, output, tau):
    # Table 6 surge, Table 3's Methods 2/3 gains, and one of our own, stepped together.
    gains = [(5.0, 3.0, 10.0), (5.0, 0.0, 5.0), (1.0, 1.0, 0.5)]
    dt, k, steps = 0.1, 0.7, 60
    batch = _simulate_surge_batch(cls, output, gains, k, dt, steps, tau)
    for r, (kp, ki, kd) in enumerate(gains):
        phi = sampled_closed_loop_matrix(method, M_U, X_U, kp, ki, kd, k, dt, output=output,
                                         derivative_filter_tau=tau)
        z = np.zeros(phi.shape[0])
        z[1] = 4.24
        if method == 2:
            z[2] = 4.24
        states = []
        for _ in range(steps):
            states.append(z[:2].copy())
            z = phi @ z
        scale = np.max(np.abs(states))
        np.testing.assert_allclose(batch[r], np.array(states), rtol=0, atol=1e-9 * scale)
    # The runs really differ: a batch is not one run repeated.
    assert np.max(np.abs(batch[0] - batch[2])) > 1e-3
