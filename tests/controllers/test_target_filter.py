"""The followers' filters: controllers/navigation.py (PlanarEKF) and controllers/target_filter.py."""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from lfmujoco.controllers.navigation import PlanarEKF
from lfmujoco.controllers.target_filter import TargetFilter

MASS, DAMPING, DT = (753.0, 762.0, 107.31), (29.0, 41.0, 45.0), 0.1


def _circle(k, u=0.5, r=0.05, psi0=0.0):
    """A hull on a circle at constant surge u and yaw rate r, at period k."""
    psi = psi0 + r * k * DT
    x = (u / r) * (np.sin(psi) - np.sin(psi0))
    y = (u / r) * (np.cos(psi0) - np.cos(psi))
    return np.array([x, y, psi, u, 0.0, r])


def test_constant_velocity_prediction_follows_the_heading():
    for psi in (0.0, np.pi / 2, np.pi, -3 * np.pi / 4):
        f = PlanarEKF(MASS, DAMPING, DT, model="constant_velocity", x0=np.array([0, 0, psi, 1.0, 0.2, 0.0]))
        for _ in range(10):
            f.predict()
        c, s = np.cos(psi), np.sin(psi)
        np.testing.assert_allclose(f.x[:2], [c * 1.0 - s * 0.2, s * 1.0 + c * 0.2], atol=1e-12)


def test_the_linear_model_decays_the_velocity_as_eq_19():
    f = PlanarEKF(MASS, DAMPING, DT, model="linear", x0=np.array([0, 0, 0, 1.0, 1.0, 0.1]))
    f.predict()
    np.testing.assert_allclose(f.x[3:], np.exp(-np.array(DAMPING) / np.array(MASS) * DT) * [1.0, 1.0, 0.1])


def test_a_known_input_moves_the_velocity_by_zoh_of_the_model():
    f = PlanarEKF(MASS, DAMPING, DT, model="linear", x0=np.zeros(6))
    f.predict(np.array([100.0, 0.0, 0.0]))
    a = DAMPING[0] / MASS[0]
    assert f.x[3] == pytest.approx(100.0 / MASS[0] * (1 - np.exp(-a * DT)) / a, rel=1e-12)


def test_the_jacobian_is_the_derivative_of_the_step():
    f = PlanarEKF(MASS, DAMPING, DT, model="linear")
    x = np.array([1.0, -2.0, 0.7, 0.4, -0.3, 0.08])
    _, F = f.transition(x)
    eps = 1e-6
    num = np.column_stack([(f.transition(x + eps * e)[0] - f.transition(x - eps * e)[0]) / (2 * eps)
                           for e in np.eye(6)])
    np.testing.assert_allclose(F, num, atol=1e-8)


def test_one_row_of_a_batch_equals_filterpy():
    H = np.hstack([np.eye(3), np.zeros((3, 3))])
    R = np.diag([1.0, 1.0, 0.01])
    rng = np.random.default_rng(1)
    x0 = np.zeros((4, 6))
    f = PlanarEKF(MASS, DAMPING, DT, model="linear", x0=x0)
    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.x, kf.P, kf.H, kf.R, kf.Q = np.zeros(6), f.P[2].copy(), H, R, f.Q
    for _ in range(20):
        _, F = f.transition(f.x[2])
        kf.F = F
        f.predict()
        kf.predict()
        kf.x = f.x[2].copy()  # the nonlinear f(x) of the EKF; filterpy's linear Fx is not it
        z = rng.normal(size=(4, 3))
        f.update(z, H, R)
        kf.update(z[2])
        np.testing.assert_allclose(f.x[2], kf.x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(f.P[2], kf.P, rtol=1e-10, atol=1e-14)


def test_the_heading_innovation_is_wrapped():
    f = PlanarEKF(MASS, DAMPING, DT, x0=np.array([0, 0, np.pi - 0.01, 0, 0, 0]))
    f.update(np.array([0, 0, -np.pi + 0.01]), np.eye(6)[[0, 1, 2]], np.eye(3))
    assert abs(abs(f.x[2]) - np.pi) < 0.011  # moved across the wrap, not through zero


def _track(compensate, *, delay_periods=10, every=20, n=600, r=0.05):
    x0 = _circle(0, r=r)[None, None]
    # the target truly holds its body velocity: the model that fits it, so that the delay is what differs
    tf = TargetFilter(MASS, DAMPING, DT, x0=x0, compensate_delay=compensate, model="constant_velocity",
                      process_psd=0.01)
    pending, err = [], []
    for k in range(1, n):
        tf.predict()
        if k % every == 0:
            pending.append((k, k + delay_periods, _circle(k, r=r)))
        for ks, _, state in [p for p in pending if p[1] <= k]:
            tf.correct_messages(np.array([[ks * DT]]), state[None, None], np.array([[True]]))
        pending = [p for p in pending if p[1] > k]
        err.append(tf.x[0, 0] - _circle(k, r=r))
    return np.array(err)[100:]


def test_delay_compensation_lowers_the_error_on_a_turn():
    with_, without = _track(True), _track(False)
    rms = lambda e: np.sqrt((e[:, :2] ** 2).sum(axis=1).mean())  # noqa: E731
    assert rms(with_) < 0.1 * rms(without)
    assert rms(without) > 0.2  # a 1 s old fix on a 0.5 m/s turn is well off


def test_a_message_older_than_now_is_applied_at_its_send_time():
    """A correction at the send time then carried forward equals a filter that had the
    message on time."""
    x0 = _circle(0)[None, None]
    late = TargetFilter(MASS, DAMPING, DT, x0=x0)
    prompt = TargetFilter(MASS, DAMPING, DT, x0=x0)
    msg = _circle(20) + np.array([0.3, -0.2, 0.05, 0.02, 0.0, 0.0])
    for k in range(1, 31):
        late.predict()
        prompt.predict()
        if k == 20:
            prompt.correct_messages(np.array([[2.0]]), msg[None, None], np.array([[True]]))
        if k == 30:
            late.correct_messages(np.array([[2.0]]), msg[None, None], np.array([[True]]))
    np.testing.assert_allclose(late.x, prompt.x, atol=1e-12)
    np.testing.assert_allclose(late.P, prompt.P, atol=1e-12)


def test_coasting_without_messages_grows_the_covariance():
    tf = TargetFilter(MASS, DAMPING, DT, x0=np.zeros((1, 1, 6)))
    p0 = np.trace(tf.P[0, 0])
    for _ in range(100):
        tf.predict()
    assert np.trace(tf.P[0, 0]) > 10 * p0 and np.all(np.isfinite(tf.x))


def test_a_range_and_bearing_fix_pulls_the_estimate_to_the_target():
    target = np.array([10.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    tf = TargetFilter(MASS, DAMPING, DT, x0=(target + [2.0, -2.0, 0, 0, 0, 0])[None, None], process_psd=0.1)
    for _ in range(50):
        tf.predict()
    observer = np.array([[[0.0, 0.0, 0.3]]])
    d = target[:2]
    z = np.array([[[np.hypot(*d), np.arctan2(d[1], d[0]) - 0.3]]])
    before = np.linalg.norm(tf.x[0, 0, :2] - d)
    for _ in range(5):
        tf.correct_range_bearing(z, observer, np.diag([0.01, 1e-4]), np.array([[True]]))
    assert np.linalg.norm(tf.x[0, 0, :2] - d) < 0.05 * before
    assert tf.x[0, 0, 2] == 0.0 and tf.x[0, 0, 5] == 0.0  # the fix leaves the target's heading and yaw rate


def test_a_consider_update_keeps_its_states_and_a_consistent_covariance():
    f = PlanarEKF(MASS, DAMPING, DT, process_psd=0.1, x0=np.zeros(6))
    for _ in range(20):
        f.predict()
    H = np.eye(6)[:2]
    f.correct(np.array([1.0, -1.0]), H, np.eye(2) * 0.01, keep=(2, 5))
    assert f.x[2] == 0.0 and f.x[5] == 0.0 and f.x[0] > 0.5
    np.testing.assert_allclose(f.P, f.P.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(f.P) > 0)


def test_restarted_rows_start_over_and_the_others_keep_their_history():
    x0 = np.stack([_circle(0)[None], _circle(0)[None]])  # (2 runs, 1 follower, 6)
    tf = TargetFilter(MASS, DAMPING, DT, x0=x0)
    for _ in range(10):
        tf.predict()
    tf.reset_rows(np.array([True, False]), x0)
    np.testing.assert_array_equal(tf.x[0], x0[0])
    assert not np.array_equal(tf.x[1], x0[1])


@pytest.mark.parametrize("kwargs, key", [({"model": "kalman"}, "model"), ({"process_psd": -1.0}, "process_psd"),
                                         ({"message_cov": [0.0] * 6}, "message_cov"), ({"history_s": 0.0}, "history_s")])
def test_bad_settings_are_refused_with_the_argument_named(kwargs, key):
    with pytest.raises(ValueError, match=key):
        TargetFilter(MASS, DAMPING, DT, x0=np.zeros((1, 1, 6)), **kwargs)


@pytest.mark.parametrize("age", [0, 1, 2, 3, 7, 40])
def test_a_message_of_any_age_equals_one_applied_at_its_send_time(age):
    """For each age of a message, in periods: corrected when it arrives (with a USBL fix
    made in between), the estimate equals that of a filter fed it at its send time and
    predicted to now, the fix made at its own time in both. The filter fed on time takes it
    as sent now (compensate_delay = false), which it is: no rewind in the reference."""
    x0 = _circle(0)[None, None]
    late, unheard = (TargetFilter(MASS, DAMPING, DT, x0=x0) for _ in range(2))
    prompt = TargetFilter(MASS, DAMPING, DT, x0=x0, compensate_delay=False)
    sent_at = 20
    msg = _circle(sent_at) + np.array([0.3, -0.2, 0.05, 0.02, -0.01, 0.003])
    observer = np.array([[[-4.0, 1.0, 0.1]]])
    for k in range(1, sent_at + age + 3):
        for f in (late, prompt, unheard):
            f.predict()
        # the loop's order in a period: the messages, then the fix (lfmujoco/knowledge.py)
        if k == sent_at:
            prompt.correct_messages(np.array([[sent_at * DT]]), msg[None, None], np.array([[True]]))
        if k == sent_at + age:
            late.correct_messages(np.array([[sent_at * DT]]), msg[None, None], np.array([[True]]))
        if k == sent_at + 1:
            d = _circle(k)[:2] - observer[0, 0, :2]
            z = np.array([[[np.hypot(*d) + 0.2, np.arctan2(d[1], d[0]) - observer[0, 0, 2] - 0.02]]])
            for f in (late, prompt, unheard):
                f.correct_range_bearing(z, observer, np.diag([0.01, 1e-4]), np.array([[True]]))
    np.testing.assert_allclose(late.x, prompt.x, rtol=0, atol=1e-10)
    np.testing.assert_allclose(late.P, prompt.P, rtol=0, atol=1e-12)
    assert np.linalg.norm(late.x[0, 0, :2] - unheard.x[0, 0, :2]) > 0.01  # the message did move it


def test_the_target_s_velocity_decays_through_its_own_linear_damping():
    """The linear model coasts the target's body velocity as nu_dot = -(D / M) nu (eq. (19)):
    exp(-D t / M) after t, exactly, whatever the control period."""
    nu0 = np.array([0.5, -0.2, 0.05])
    for dt in (0.1, 0.05):
        tf = TargetFilter(MASS, DAMPING, dt, x0=np.concatenate([[0.0, 0.0, 0.0], nu0])[None, None])
        for _ in range(round(2.0 / dt)):
            tf.predict()
        np.testing.assert_allclose(tf.x[0, 0, 3:], nu0 * np.exp(-np.array(DAMPING) / np.array(MASS) * 2.0),
                                   rtol=1e-12)


def test_the_uncertainty_of_a_coasting_target_grows_by_its_process_psd_per_second():
    """With the constant-velocity model the velocity states are a random walk: their variance
    grows by V_d (state unit^2/s) x t, whatever the control period."""
    psd = np.array([1e-4, 1e-4, 1e-4, 1e-3, 2e-3, 1e-4])
    for dt in (0.1, 0.05):
        tf = TargetFilter(MASS, DAMPING, dt, model="constant_velocity", process_psd=psd, x0=np.zeros((1, 1, 6)))
        p0 = np.diag(tf.P[0, 0]).copy()
        for _ in range(round(3.0 / dt)):
            tf.predict()
        np.testing.assert_allclose(np.diag(tf.P[0, 0])[3:] - p0[3:], psd[3:] * 3.0, rtol=1e-9)
