"""Formation kinematics eq. (22)-(34) against finite differences, an exponential
closed form and round trips."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lfmujoco.controllers.formation import (
    BEHIND_4_24,
    FormationController,
    desired_follower_pose,
    formation_drift,
    formation_input_matrix,
    formation_rate,
    formation_state,
    wrap_angle,
)


def _smooth_motion(rng):
    """Random smooth pose eta(t) and its exact body velocity nu(t) = J^T eta_dot."""
    amp, omega, phase = rng.normal(size=3) * [3.0, 3.0, 1.0], rng.uniform(0.2, 1.5, 3), rng.uniform(0, 6, 3)
    offset, drift = rng.normal(size=3), rng.normal(size=3) * 0.3

    def eta(t):
        return offset + drift * t + amp * np.sin(omega * t + phase)

    def nu(t):
        eta_dot = drift + amp * omega * np.cos(omega * t + phase)
        c, s = np.cos(eta(t)[2]), np.sin(eta(t)[2])
        return np.array([c * eta_dot[0] + s * eta_dot[1], -s * eta_dot[0] + c * eta_dot[1], eta_dot[2]])

    return eta, nu


def test_wrap_angle_range_and_values():
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    a = np.random.default_rng(0).uniform(-20, 20, 1000)
    w = wrap_angle(a)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.exp(1j * w), np.exp(1j * a), atol=1e-12)


def test_lambda_is_follower_position_in_leader_frame():
    # Leader heading +y; a follower 4.24 m behind it, at (1, 2 - 4.24).
    chi = formation_state([1.0, 2.0, np.pi / 2], [1.0, 2.0 - 4.24, np.pi / 2])
    np.testing.assert_allclose(chi, BEHIND_4_24, atol=1e-12)
    # Follower 1 m to the leader's left (+y body): lambda_y = +1.
    np.testing.assert_allclose(formation_state([0, 0, 0], [0, 1.0, -0.3]), [0, 1.0, 0.3], atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_eq25_matches_central_differences_of_eq23_24(seed):
    rng = np.random.default_rng(seed)
    eta_l, nu_l = _smooth_motion(rng)
    eta_f, nu_f = _smooth_motion(rng)
    h = 1e-5
    for t in rng.uniform(0, 20, 10):
        chi_p = formation_state(eta_l(t + h), eta_f(t + h))
        chi_m = formation_state(eta_l(t - h), eta_f(t - h))
        diff = chi_p - chi_m
        diff[2] = wrap_angle(diff[2])
        numeric = diff / (2 * h)
        analytic = formation_rate(formation_state(eta_l(t), eta_f(t)), nu_l(t), nu_f(t))
        np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6)


def test_rate_is_drift_plus_input_matrix():
    chi, nu_l, nu_f = np.array([1.0, -2.0, 0.7]), np.array([0.3, -0.1, 0.05]), np.array([0.2, 0.4, -0.02])
    c, s = np.cos(0.7), np.sin(0.7)
    expected = [
        -0.3 + 0.2 * c + 0.4 * s + (-2.0) * 0.05,  # eq. (25), row 1
        0.1 - 0.2 * s + 0.4 * c - 1.0 * 0.05,
        0.05 + 0.02,
    ]
    np.testing.assert_allclose(formation_rate(chi, nu_l, nu_f), expected, rtol=1e-14)
    np.testing.assert_allclose(
        formation_drift(chi, nu_l) + formation_input_matrix(chi) @ nu_f, expected, rtol=1e-14
    )
    assert np.linalg.det(formation_input_matrix(chi)) == pytest.approx(-1.0)


def test_dynamic_inversion_gives_commanded_rate():
    rng = np.random.default_rng(3)
    fc = FormationController(k=[0.5, 1.0, 2.0], chi_desired=[-4.24, 1.0, 0.2])
    for _ in range(20):
        eta_l, nu_l, eta_f = rng.normal(size=3) * 5, rng.normal(size=3), rng.normal(size=3) * 5
        nu_d = fc.step(eta_l, nu_l, eta_f)
        chi = formation_state(eta_l, eta_f)
        err = chi - fc.chi_desired
        err[2] = wrap_angle(err[2])
        np.testing.assert_allclose(fc.chi_dot_desired, -fc.k * err, rtol=1e-14)  # eq. (33)
        np.testing.assert_allclose(formation_rate(chi, nu_l, nu_d), fc.chi_dot_desired, atol=1e-12)
        np.testing.assert_array_equal(fc.desired_velocity, nu_d)


def test_kinematic_follower_converges_exponentially():
    """Follower moving exactly at nu_d: chi - chi_d = (chi_0 - chi_d) exp(-k t)."""
    rng = np.random.default_rng(7)
    eta_l, nu_l = _smooth_motion(rng)
    k = np.array([0.5, 1.0, 2.0])
    fc = FormationController(k=k)
    eta_f0 = eta_l(0.0) + np.array([3.0, -2.0, 0.4])

    def rhs(t, eta_f):
        nu = fc.step(eta_l(t), nu_l(t), eta_f)
        c, s = np.cos(eta_f[2]), np.sin(eta_f[2])
        return [c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]]  # eq. (1)-(3)

    times = np.linspace(0.0, 6.0, 13)
    sol = solve_ivp(rhs, (0.0, 6.0), eta_f0, t_eval=times, rtol=1e-11, atol=1e-12)
    assert sol.success
    chi0 = formation_state(eta_l(0.0), eta_f0)
    for t, eta_f in zip(sol.t, sol.y.T):
        err = formation_state(eta_l(t), eta_f) - BEHIND_4_24
        err[2] = wrap_angle(err[2])
        expected = (chi0 - BEHIND_4_24) * np.exp(-k * t)
        np.testing.assert_allclose(err, expected, rtol=0, atol=1e-7)


def test_heading_error_is_wrapped():
    # psi_LF = -3 rad against a desired +3 rad: the error is +0.283 rad, not -6 rad.
    fc = FormationController(k=2.0, chi_desired=[0.0, 0.0, 3.0])
    fc.step([0.0, 0.0, -1.5], np.zeros(3), [0.0, 0.0, 1.5])
    assert fc.chi[2] == pytest.approx(-3.0)
    assert fc.chi_dot_desired[2] == pytest.approx(-2.0 * (2 * np.pi - 6.0))


def test_both_at_origin_follower_backs_away():
    nu = FormationController(1.0).step(np.zeros(3), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(nu, [-4.24, 0.0, 0.0], atol=1e-15)


def test_desired_pose_round_trips_with_formation_state():
    rng = np.random.default_rng(11)
    leaders = rng.normal(size=(50, 3)) * [10, 10, 3]
    chi_d = np.array([-4.24, 0.8, 0.3])
    poses = desired_follower_pose(leaders, chi_d)
    assert poses.shape == (50, 3)
    chi = formation_state(leaders, poses)
    np.testing.assert_allclose(chi, np.broadcast_to(chi_d, (50, 3)), atol=1e-12)
    # eq. (34) on one pose: leader heading +y, follower 4.24 m behind.
    np.testing.assert_allclose(
        desired_follower_pose([1.0, 2.0, np.pi / 2], BEHIND_4_24), [1.0, 2.0 - 4.24, np.pi / 2], atol=1e-12
    )


@pytest.mark.parametrize(
    "call, exc, name",
    [
        (lambda: FormationController(k=0.0), ValueError, "k"),
        (lambda: FormationController(k=[1.0, -1.0, 1.0]), ValueError, "k"),
        (lambda: FormationController(k=[1.0, 1.0]), ValueError, "k"),
        (lambda: FormationController(k=1.0, chi_desired=[1.0, 2.0]), ValueError, "chi_desired"),
        (lambda: FormationController(1.0).step([0, 0], [0, 0, 0], [0, 0, 0]), ValueError, "leader_eta"),
        (lambda: FormationController(1.0).step([0, 0, 0], [0, 0, np.nan], [0, 0, 0]), ValueError, "leader_nu"),
        (lambda: formation_state([0, 0, 0], "abc"), TypeError, "follower_eta"),
        (lambda: formation_drift([0, 0], [0, 0, 0]), ValueError, "chi"),
        (lambda: desired_follower_pose([0, 0, 0], [0, 0, 0, 0]), ValueError, "chi_desired"),
    ],
)
def test_bad_arguments_are_named(call, exc, name):
    with pytest.raises(exc, match=name):
        call()


def test_defaults_put_the_follower_4_24_m_behind():
    fc = FormationController(1.0)
    np.testing.assert_array_equal(fc.chi_desired, [-4.24, 0.0, 0.0])  # Table 2, behind
    np.testing.assert_array_equal(fc.k, [1.0, 1.0, 1.0])
    assert np.all(np.isnan(fc.chi)) and np.all(np.isnan(fc.desired_velocity))


def test_formation_functions_take_batches():
    rng = np.random.default_rng(13)
    eta_l, eta_f = rng.normal(size=(4, 2, 3)) * [5, 5, 3], rng.normal(size=(4, 2, 3)) * [5, 5, 3]
    nu_l, nu_f = rng.normal(size=(4, 2, 3)), rng.normal(size=(4, 2, 3))
    chi = formation_state(eta_l, eta_f)
    rate = formation_rate(chi, nu_l, nu_f)
    G = formation_input_matrix(chi)
    assert chi.shape == rate.shape == (4, 2, 3) and G.shape == (4, 2, 3, 3)
    for i in range(4):
        for j in range(2):
            np.testing.assert_allclose(chi[i, j], formation_state(eta_l[i, j], eta_f[i, j]), rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(rate[i, j], formation_rate(chi[i, j], nu_l[i, j], nu_f[i, j]),
                                       rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(G[i, j], formation_input_matrix(chi[i, j]), rtol=1e-14)
    # a leader (4, 1, 3) broadcast against its two followers
    np.testing.assert_allclose(formation_state(eta_l[:, :1], eta_f), formation_state(
        np.broadcast_to(eta_l[:, :1], eta_f.shape), eta_f), rtol=1e-14)


def test_formation_controller_with_one_chi_desired_per_run_and_follower():
    rng = np.random.default_rng(17)
    k = rng.uniform(0.3, 2.0, (3, 1, 3))  # per run
    chi_d = rng.normal(size=(3, 2, 3)) * [4, 4, 0.5]  # per run and follower
    batch = FormationController(k, chi_d)
    eta_l, nu_l, eta_f = rng.normal(size=(3, 2, 3)), rng.normal(size=(3, 2, 3)), rng.normal(size=(3, 2, 3))
    nu_d = batch.step(eta_l, nu_l, eta_f)
    assert nu_d.shape == (3, 2, 3)
    for i in range(3):
        for j in range(2):
            one = FormationController(k[i, 0], chi_d[i, j])
            np.testing.assert_allclose(nu_d[i, j], one.step(eta_l[i, j], nu_l[i, j], eta_f[i, j]), rtol=1e-14,
                                       atol=1e-14)
    # eq. (33) holds element by element: the commanded rate is -k (chi - chi_d)
    err = batch.chi - chi_d
    err[..., 2] = wrap_angle(err[..., 2])
    np.testing.assert_allclose(batch.chi_dot_desired, -k * err, rtol=1e-14)
    np.testing.assert_allclose(formation_rate(batch.chi, nu_l, nu_d), batch.chi_dot_desired, atol=1e-12)
    np.testing.assert_allclose(desired_follower_pose(eta_l, chi_d)[1, 0], desired_follower_pose(eta_l[1, 0],
                                                                                               chi_d[1, 0]))
