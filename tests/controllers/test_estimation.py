"""Tests for lfmujoco.controllers.estimation: each compares with an independent answer."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from scipy import stats

from filterpy.kalman import KalmanFilter

from lfmujoco.controllers.estimation import (
    POSE_ONLY,
    LeaderKalmanFilter,
    MovingAverage,
    NotControllableError,
    NotObservableError,
    check_controllable,
    check_observable,
    continuous_lqe_gain,
    discretise,
    linear_model,
    steady_state_kalman,
)
from lfmujoco.controllers.noise import NoiseBank

MASS = (753.0, 762.0, 107.31)  # kg, kg, kg m^2: Minerva M_RB + M_A, planar
DAMPING = (29.0, 41.0, 45.0)  # N s/m, N s/m, N m s/rad: Minerva D_L
DT = 0.1  # s, control period


@pytest.fixture()
def model():
    return linear_model(MASS, DAMPING)


# ---------------------------------------------------------------- model and checks


def test_linear_model_matches_eq19_eq20_by_hand(model):
    A, B = model
    A_hand = np.zeros((6, 6))
    A_hand[0, 3] = A_hand[1, 4] = A_hand[2, 5] = 1.0
    A_hand[3, 3], A_hand[4, 4], A_hand[5, 5] = -29 / 753, -41 / 762, -45 / 107.31
    B_hand = np.zeros((6, 3))
    B_hand[3, 0], B_hand[4, 1], B_hand[5, 2] = 1 / 753, 1 / 762, 1 / 107.31
    np.testing.assert_allclose(A, A_hand, rtol=1e-14, atol=0)
    np.testing.assert_allclose(B, B_hand, rtol=1e-14, atol=0)
    np.testing.assert_array_equal(POSE_ONLY, np.eye(6)[:3])


def test_nominal_model_is_controllable_and_observable(model):
    A, B = model
    assert check_controllable(A, B) == 6
    assert check_observable(A, POSE_ONLY) == 6


@pytest.mark.parametrize(
    "rows, rank, lost",
    [
        ((3, 4, 5), 3, ["x", "y", "psi"]),  # velocities only: positions are integrals
        ((0,), 2, ["y", "psi", "v", "r"]),  # x alone sees only the surge channel
    ],
)
def test_observability_check_fires_and_names_the_sensors(model, rows, rank, lost):
    A, _ = model
    C = np.eye(6)[list(rows)]
    with pytest.raises(NotObservableError) as err:
        check_observable(A, C)
    msg = str(err.value)
    assert isinstance(err.value, ValueError)
    assert f"rank {rank} of 6" in msg
    assert f"states {lost}" in msg
    assert "sensor matrix C with rows" in msg
    with pytest.raises(NotObservableError):
        LeaderKalmanFilter(MASS, DAMPING, DT, C=C, measurement_cov=1.0)


def test_controllability_check_fires_for_a_zero_column(model):
    A, B = model
    B = B.copy()
    B[:, 1] = 0.0  # no sway force: y and v cannot be driven
    with pytest.raises(NotControllableError) as err:
        check_controllable(A, B)
    msg = str(err.value)
    assert isinstance(err.value, ValueError)
    assert "rank 4 of 6" in msg and "['y', 'v']" in msg and "sway force Y" in msg


# ---------------------------------------------------------------- discretisation


def test_discretise_against_closed_form_and_quadrature(model):
    A, B = model
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    Ad, Bd, Qd = discretise(A, B, q, DT)
    # surge channel closed form: u' = -a u + F/m, x' = u
    a, m = 29 / 753, 753.0
    e = np.exp(-a * DT)
    assert Ad[3, 3] == pytest.approx(e, rel=1e-12)
    assert Ad[0, 3] == pytest.approx((1 - e) / a, rel=1e-12)
    assert Bd[3, 0] == pytest.approx((1 - e) / (a * m), rel=1e-12)
    assert Bd[0, 0] == pytest.approx((DT - (1 - e) / a) / (a * m), rel=1e-10)
    assert Qd[3, 3] == pytest.approx(0.4 * (1 - e**2) / (2 * a), rel=1e-12)
    # whole Qd against numerical quadrature of the defining integral
    integrand = lambda s: scipy.linalg.expm(A * s) @ np.diag(q) @ scipy.linalg.expm(A.T * s)
    Qd_quad, _ = scipy.integrate.quad_vec(integrand, 0.0, DT, epsabs=1e-14, epsrel=1e-12)
    np.testing.assert_allclose(Qd, Qd_quad, rtol=1e-9, atol=1e-14)



def test_the_matrices_built_without_python_control_are_its_own_bit_for_bit():
    """ZOH sampling and the controllability/observability matrices are built in NumPy so
    that a run does not import python-control (seconds at start-up); they are the very
    numbers ``control.ss(...).sample``, ``control.ctrb`` and ``control.obsv`` give."""
    import control

    from lfmujoco.controllers.estimation import controllability, observability, zoh

    rng = np.random.default_rng(7)
    for n, m in ((6, 3), (3, 1), (12, 5)):
        A, B, C = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(m, n))
        sampled = control.ss(A, B, np.eye(n), np.zeros((n, m))).sample(0.1, "zoh")
        Ad, Bd = zoh(A, B, 0.1)
        assert np.array_equal(Ad, np.asarray(sampled.A)) and np.array_equal(Bd, np.asarray(sampled.B))
        assert np.array_equal(controllability(A, B), np.asarray(control.ctrb(A, B)))
        assert np.array_equal(observability(A, C), np.asarray(control.obsv(A, C)))


@pytest.mark.slow
def test_a_run_with_the_papers_kf_does_not_import_python_control():
    import subprocess
    import sys

    code = ("import sys; from lfmujoco.scenario import load_scenario; from lfmujoco.loop import simulate; "
            "simulate(load_scenario('current', {'duration': 1.0}), progress=False, log=None); "
            "print('control' in sys.modules, 'scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


# ---------------------------------------------------------------- gains


def test_continuous_lqe_gain_matches_care(model):
    A, _ = model
    q, r = np.diag([0.1] * 6), np.diag([1.0, 2.0, 0.5])
    L, P = continuous_lqe_gain(A, POSE_ONLY, 0.1, np.diag(r))
    P_care = scipy.linalg.solve_continuous_are(A.T, POSE_ONLY.T, q, r)
    np.testing.assert_allclose(P, P_care, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(L, P_care @ POSE_ONLY.T @ np.linalg.inv(r), rtol=1e-8, atol=1e-12)
    # residual of the filter Riccati equation itself
    res = A @ P + P @ A.T - P @ POSE_ONLY.T @ np.linalg.inv(r) @ POSE_ONLY @ P + q
    assert np.abs(res).max() < 1e-10
    assert np.all(np.linalg.eigvals(A - L @ POSE_ONLY).real < 0)


def test_steady_gain_is_the_riccati_fixed_point():
    f = LeaderKalmanFilter(MASS, DAMPING, DT)
    K, P_prior, P_post = steady_state_kalman(f.Ad, POSE_ONLY, f.Qd, f.Rd)
    # iterate the Riccati recursion by hand from a different start
    P = np.eye(6)
    for _ in range(3000):
        S = POSE_ONLY @ P @ POSE_ONLY.T + f.Rd  # S = HPH' + R
        Kk = P @ POSE_ONLY.T @ np.linalg.inv(S)  # K = PH'S^-1
        P = f.Ad @ (P - Kk @ POSE_ONLY @ P) @ f.Ad.T + f.Qd  # P = F(I-KH)PF' + Q
    np.testing.assert_allclose(P_prior, P, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(K, Kk, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(P_post, P_prior - K @ POSE_ONLY @ P_prior, rtol=1e-9, atol=1e-12)


def test_filterpy_gain_is_steady_from_step_one_and_converges_from_far():
    rng = np.random.default_rng(1)
    f = LeaderKalmanFilter(MASS, DAMPING, DT)
    K_dare = steady_state_kalman(f.Ad, POSE_ONLY, f.Qd, f.Rd)[0]
    f.step(rng.normal(size=3), np.zeros(3))
    np.testing.assert_allclose(f.K, K_dare, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(f.P_prior, f.P_prior_steady, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(f.P, f.P_posterior_steady, rtol=1e-10, atol=1e-13)
    # a filter started far from steady state (setting P restarts the recursion) reaches the same gain
    g = LeaderKalmanFilter(MASS, DAMPING, DT)
    g.P = 100.0 * np.eye(6)
    K_first = None
    for _ in range(2000):
        g.step(rng.normal(size=3), rng.normal(size=3))
        K_first = g.K if K_first is None else K_first
    assert np.abs(K_first - K_dare).max() > 0.1  # it really started elsewhere
    np.testing.assert_allclose(g.K, K_dare, rtol=1e-8, atol=1e-11)
    np.testing.assert_allclose(g.P, f.P_posterior_steady, rtol=1e-8, atol=1e-11)


def test_error_covariance_matches_P_over_many_runs():
    """Monte Carlo over 200 independent runs of the discrete linear model."""
    # Small heading noise keeps wrapping (a nonlinearity the linear theory does not
    # model) out of the statistics; x, y keep the Table 8 design value 1 m^2.
    f = LeaderKalmanFilter(MASS, DAMPING, DT, measurement_cov=(1.0, 1.0, 0.01))
    P = f.P_posterior_steady
    runs, steps = 200, 30
    rng = np.random.default_rng(2024)
    Lq, Lr, Lp = (np.linalg.cholesky(M) for M in (f.Qd, f.Rd, P))
    errors = np.empty((runs, 6))
    for i in range(runs):
        f.reset()
        x = Lp @ rng.standard_normal(6)  # truth ~ N(x_hat0, P): error stationary from k = 0
        for k in range(steps):
            u = np.array([100.0, -50.0, 5.0]) * np.sin(0.3 * k)
            x = f.Ad @ x + f.Bd @ u + Lq @ rng.standard_normal(6)
            z = POSE_ONLY @ x + Lr @ rng.standard_normal(3)
            x_hat = f.step(z, u)
        e = x - x_hat
        e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
        errors[i] = e
    # Each run contributes one error (the last), so samples are independent. With
    # known zero mean, runs * s_j^2 / P_jj ~ chi2(runs); two-sided 99.9 % bounds,
    # Bonferroni over the 6 states, give ~0.6 % false-alarm rate for a correct filter.
    # (relative std of s^2 is sqrt(2/200) = 10 %; bounds are ~0.67..1.42, so a P off
    # by half fails, and NEES pools 1200 degrees of freedom, bounds about +-13 %.)
    s2 = (errors**2).mean(axis=0)
    lo, hi = stats.chi2.ppf([0.0005 / 6, 1 - 0.0005 / 6], runs) / runs
    ratio = s2 / np.diag(P)
    assert np.all((lo < ratio) & (ratio < hi)), (ratio, lo, hi)
    # NEES: sum_i e_i' P^-1 e_i ~ chi2(6 runs), checks the off-diagonals too
    nees = np.einsum("ij,jk,ik->", errors, np.linalg.inv(P), errors)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], 6 * runs)
    assert lo < nees < hi, (nees, lo, hi)


def test_heading_innovation_is_wrapped():
    f = LeaderKalmanFilter(MASS, DAMPING, DT, x0=[0, 0, 3.1, 0, 0, 0])
    x_hat = f.step(np.array([0.0, 0.0, -3.1]), np.zeros(3))
    innov = 2 * np.pi - 6.2  # -3.1 - 3.1 wrapped into (-pi, pi]
    expected = 3.1 + f.steady_gain[2, 2] * innov
    expected = (expected + np.pi) % (2 * np.pi) - np.pi
    assert x_hat[2] == pytest.approx(expected, abs=1e-12)
    assert x_hat[5] == pytest.approx(f.steady_gain[5, 2] * innov, abs=1e-12)


def test_defaults_are_table_8_and_pose_only_sensing():
    f = LeaderKalmanFilter(MASS, DAMPING, DT)
    np.testing.assert_array_equal(f.H, np.eye(6)[:3])  # eq. (21)
    np.testing.assert_array_equal(f.R, np.eye(3))  # V_n = 1 (Table 8)
    np.testing.assert_array_equal(f.x, np.zeros(6))
    # V_d = 0.1 on every state (Table 8): Qd's surge-speed entry in closed form
    a = 29 / 753
    assert f.Q[3, 3] == pytest.approx(0.1 * (1 - np.exp(-2 * a * DT)) / (2 * a), rel=1e-12)
    np.testing.assert_allclose(f.P, f.P_posterior_steady, rtol=0, atol=0)
    np.testing.assert_allclose(f.K, f.steady_gain, rtol=0, atol=0)


def _filterpy(f, x0, P0):
    kf = KalmanFilter(dim_x=6, dim_z=f.H.shape[0], dim_u=3)
    kf.F, kf.B, kf.H, kf.Q, kf.R = f.Ad, f.Bd, f.H, f.Qd, f.Rd
    kf.x, kf.P = np.array(x0, dtype=float)[:, None], np.array(P0, dtype=float)
    return kf


@pytest.mark.parametrize("restart", [False, True])
def test_each_run_of_a_batched_filter_is_a_filterpy_filter(restart):
    # Small heading values keep every innovation inside (-pi, pi], where our filter's
    # wrap is the identity and filterpy's plain subtraction is the same filter.
    runs, steps = 5, 60
    rng = np.random.default_rng(8)
    x0 = rng.normal(0, 0.5, (runs, 6)) * [1, 1, 0.1, 0.1, 0.1, 0.01]
    f = LeaderKalmanFilter(MASS, DAMPING, DT, process_psd=[0.1, 0.2, 0.01, 0.05, 0.05, 0.01],
                           measurement_cov=[1.0, 0.5, 0.02], x0=x0)
    P0 = 50.0 * np.eye(6) if restart else f.P_posterior_steady
    if restart:
        f.P = P0
    refs = [_filterpy(f, x0[r], P0) for r in range(runs)]
    for k in range(steps):
        z = rng.normal(0, 1.0, (runs, 3)) * [1, 1, 0.1]
        u = rng.normal(0, 50.0, (runs, 3)) * [1, 1, 0.1]
        x = f.step(z, u)
        for r, kf in enumerate(refs):
            kf.predict(u=u[r][:, None])
            kf.update(z[r][:, None])
            np.testing.assert_allclose(x[r], kf.x[:, 0], rtol=1e-9, atol=1e-10, err_msg=f"run {r}, step {k}")
        np.testing.assert_allclose(f.P, refs[0].P, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(f.K, refs[0].K, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(f.P_prior, refs[0].P_prior, rtol=1e-9, atol=1e-12)
        if k == 0:
            first = np.abs(f.K - f.steady_gain).max()
    if restart:  # the recursion really ran, from far away towards the steady gain
        assert first > 0.1
        assert np.abs(f.K - f.steady_gain).max() < 0.02 * first
    assert x.shape == (runs, 6)


def test_a_batched_filter_gives_each_run_the_bits_it_gets_alone():
    rng = np.random.default_rng(9)
    x0 = rng.normal(size=(3, 6)) * 0.1
    batch = LeaderKalmanFilter(MASS, DAMPING, DT, x0=x0)
    alone = [LeaderKalmanFilter(MASS, DAMPING, DT, x0=x0[r]) for r in range(3)]
    for _ in range(20):
        z, u = rng.normal(size=(3, 3)) * [1, 1, 3], rng.normal(0, 50, (3, 3))
        x = batch.step(z, u)
        for r in range(3):
            np.testing.assert_array_equal(x[r], alone[r].step(z[r], u[r]))


def test_fig7_surge_pulse_estimate_beats_raw_measurement():
    """Leader alone for 50 s, 100 N surge between 10 and 20 s, pose noise std 1 m."""
    f = LeaderKalmanFilter(MASS, DAMPING, DT)
    n = int(round(50.0 / DT))
    t = np.arange(1, n + 1) * DT
    tau = np.zeros((n, 3))
    on = (t > 10.0 + 1e-9) & (t <= 20.0 + 1e-9)  # wrench applied over (t-dt, t]
    tau[on, 0] = 100.0  # N, Section 7.2 test pulse
    # noiseless run first: the discrete model reproduces the closed-form pulse response
    x = np.zeros(6)
    for k in range(n):
        x = f.Ad @ x + f.Bd @ tau[k]
        if abs(t[k] - 20.0) < 1e-9:
            a = 29 / 753  # X_u / m, 1/s
            assert x[3] == pytest.approx(100 / 29 * (1 - np.exp(-10 * a)), rel=1e-9)
            assert x[0] == pytest.approx(100 / 29 * (10 - (1 - np.exp(-10 * a)) / a), rel=1e-9)
    # noisy run
    noise = NoiseBank([np.random.default_rng(7)], disturbance_std=np.sqrt(np.diag(f.Qd)), measurement_std=np.ones(3))
    x = np.zeros(6)
    truth, meas, est = np.empty((n, 6)), np.empty((n, 3)), np.empty((n, 6))
    for k in range(n):
        (w,), (v,) = noise.draw()  # a bank of one run
        x = f.Ad @ x + f.Bd @ tau[k] + w
        z = POSE_ONLY @ x + v
        truth[k], meas[k], est[k] = x, z, f.step(z, tau[k])
    rmse_meas = np.sqrt(np.mean((meas[:, 0] - truth[:, 0]) ** 2))
    rmse_kf = np.sqrt(np.mean((est[:, 0] - truth[:, 0]) ** 2))
    rmse_u = np.sqrt(np.mean((est[:, 3] - truth[:, 3]) ** 2))
    assert 0.8 < rmse_meas < 1.2  # the noise really is std 1 m
    assert rmse_kf < 0.6 * rmse_meas  # steady theory: sqrt(P_xx) = 0.39 m
    assert rmse_u < 0.6  # m/s; steady theory sqrt(P_uu) = 0.40 m/s, never measured


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"process_psd": -0.1}, "process_psd"),
        ({"process_psd": [0.1, 0.1, 0.1, 0.1, 0.1, np.nan]}, "process_psd"),
        ({"process_psd": [0.1, 0.1]}, "process_psd"),
        ({"measurement_cov": -1.0}, "measurement_cov"),
        ({"measurement_cov": 0.0}, "measurement_cov"),
        ({"measurement_cov": [1.0, np.inf, 1.0]}, "measurement_cov"),
        ({"dt": 0.0}, "dt"),
        ({"dt": np.nan}, "dt"),
        ({"mass": (753.0, -1.0, 107.31)}, "mass"),
        ({"linear_damping": (29.0, -41.0, 45.0)}, "linear_damping"),
        ({"x0": np.zeros(5)}, "x0"),
        ({"C": np.eye(5)}, "C"),
    ],
)
def test_filter_rejects_bad_arguments_by_name(kwargs, name):
    args = {"mass": MASS, "linear_damping": DAMPING, "dt": DT}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        LeaderKalmanFilter(args.pop("mass"), args.pop("linear_damping"), args.pop("dt"), **args)


def test_step_and_discretise_reject_bad_arguments(model):
    A, B = model
    f = LeaderKalmanFilter(MASS, DAMPING, DT)
    with pytest.raises(ValueError, match="z"):
        f.step(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="u"):
        f.step(np.zeros(3), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="process_psd"):
        discretise(A, B, -1.0, DT)
    with pytest.raises(ValueError, match="dt"):
        discretise(A, B, 0.1, -DT)
    with pytest.raises(ValueError, match="measurement_cov"):
        continuous_lqe_gain(A, POSE_ONLY, 0.1, -1.0)


# ---------------------------------------------------------------- moving average


def test_moving_average_by_hand():
    ma = MovingAverage(3)
    got = [ma.step(v) for v in (1.0, 2.0, 6.0, 4.0, 5.0)]
    assert got == pytest.approx([1.0, 1.5, 3.0, 4.0, 5.0])
    ma.reset()
    assert ma.step(10.0) == 10.0
    vec = MovingAverage(2)
    vec.step([1.0, 10.0])
    np.testing.assert_allclose(vec.step([3.0, 20.0]), [2.0, 15.0])
    np.testing.assert_allclose(vec.step([5.0, 0.0]), [4.0, 10.0])


def test_moving_average_on_the_circle():
    ma = MovingAverage(2, angle_indices=[1])
    ma.step([1.0, np.deg2rad(179.0)])
    out = ma.step([3.0, np.deg2rad(-179.0)])
    assert out[0] == pytest.approx(2.0)
    assert abs(out[1]) == pytest.approx(np.pi, abs=1e-12)  # not the arithmetic 0
    ma.reset()
    ma.step([0.0, np.deg2rad(10.0)])
    assert ma.step([0.0, np.deg2rad(30.0)])[1] == pytest.approx(np.deg2rad(20.0))


def test_moving_average_over_a_batch_is_each_run_s_moving_average():
    rng = np.random.default_rng(6)
    batch = MovingAverage(4, angle_indices=[2])
    alone = [MovingAverage(4, angle_indices=[2]) for _ in range(3)]
    for _ in range(10):
        x = rng.normal(size=(3, 3))
        x[:, 2] = rng.uniform(-np.pi, np.pi, 3)
        out = batch.step(x)
        assert out.shape == (3, 3)
        for r in range(3):
            np.testing.assert_allclose(out[r], alone[r].step(x[r]), rtol=1e-14, atol=1e-15)
    with pytest.raises(ValueError, match="shape"):
        batch.step(np.zeros((2, 3)))


def test_moving_average_rejects_bad_window():
    with pytest.raises(ValueError, match="window"):
        MovingAverage(0)
    with pytest.raises(TypeError, match="window"):
        MovingAverage(2.5)
    ma = MovingAverage(2)
    ma.step([1.0, 2.0])
    with pytest.raises(ValueError, match="x"):
        ma.step([1.0, 2.0, 3.0])
