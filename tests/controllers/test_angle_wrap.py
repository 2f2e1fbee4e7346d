"""Every heading error of the controllers, the filters and the environments across +-pi.

A hull (or its reference) sits just below +pi and the other heading just above -pi:
the true difference is a few hundredths of a radian, the arithmetic one almost 2 pi. Each
case is checked against the small wrapped value worked out by hand in the comment beside
it, so an error left unwrapped (or wrapped the wrong way round) fails. The metrics'
heading errors are in tests/metrics/test_metric_edges.py, the PID's derivative across +-pi in
tests/controllers/test_pid.py, the leader's KF innovation in tests/controllers/test_estimation.py.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from lfmujoco.controllers.follower import (FollowerMethod1, FollowerMethod2, FollowerMethod3, StationKeeping,
                                           body_pose_error)
from lfmujoco.controllers.estimation import LeaderKalmanFilter
from lfmujoco.controllers.formation import FormationController, desired_follower_pose, formation_state
from lfmujoco.controllers.navigation import PlanarEKF
from lfmujoco.controllers.pid import PID
from lfmujoco.controllers.target_filter import TargetFilter
from lfmujoco.envs._core import observe, reward_terms, station_error

PI = np.pi
HI, LO = PI - 0.05, -PI + 0.05  # rad: LO - HI wraps to +0.1, HI - LO to -0.1
MASS, DAMPING, DT = (753.0, 762.0, 107.31), (29.0, 41.0, 45.0), 0.1
KP = 5.0  # yaw gain of the followers' PIDs below (Ki = Kd = 0: the output is Kp e)


def _follower(cls, **kw):
    return cls(PID([KP] * 3, 0.0, 0.0, DT), FormationController(1.0, chi_desired=[-4.24, 0.0, 0.0]), output="force", **kw)


# ---------------------------------------------------------------- controllers/follower.py


def test_body_pose_error_heading_is_the_short_way_round():
    # psi_ref - psi = LO - HI = -2 pi + 0.1 -> +0.1; the position part in the frame of psi = HI
    ref, eta = np.array([1.0, 2.0, LO]), np.array([0.0, 0.0, HI])
    err = body_pose_error(ref, eta)
    c, s = np.cos(HI), np.sin(HI)
    np.testing.assert_allclose(err, [c * 1.0 + s * 2.0, -s * 1.0 + c * 2.0, 0.1], rtol=0, atol=1e-12)
    assert body_pose_error(eta, ref)[2] == pytest.approx(-0.1, abs=1e-12)


def test_method_1_turns_the_short_way_to_a_leader_across_pi():
    # psi_LF = LO - HI -> +0.1; eq. (33): chi_dot_psi = -k (0.1 - 0) = -0.1; eq. (32): r_d = -chi_dot_psi
    # = +0.1 rad/s; follower at rest: the yaw output is Kp (r_d - r) = 0.5 N m
    f = _follower(FollowerMethod1)
    out = f.step([0.0, 0.0, LO], np.zeros(3), [-4.24, 0.0, HI], np.zeros(3))
    assert f.formation.chi[2] == pytest.approx(0.1, abs=1e-12)
    assert f.desired_velocity[2] == pytest.approx(0.1, abs=1e-12)
    assert out[2] == pytest.approx(KP * 0.1, abs=1e-12)


def test_method_3_heading_error_to_its_eq_34_pose_across_pi():
    # eq. (34): psi_Fd = psi_L - 0 = LO; the follower at HI: error LO - HI -> +0.1
    f = _follower(FollowerMethod3)
    out = f.step([0.0, 0.0, LO], np.zeros(3), [0.0, 0.0, HI], np.zeros(3))
    assert f.desired_pose[2] == pytest.approx(LO, abs=1e-12)
    assert f.error[2] == pytest.approx(0.1, abs=1e-12)
    assert out[2] == pytest.approx(KP * 0.1, abs=1e-12)


def test_method_2_integrates_its_desired_heading_through_pi():
    # The follower at psi_F = pi - 0.02, the leader at -pi + 0.08 turning at r_L = 0.3 rad/s:
    # psi_LF -> 0.1, chi_dot_psi = -0.1, rhs_psi = -0.1 - 0.3, r_d = 0.4 rad/s. The first
    # step starts the integration at the follower (error 0) and moves it by dt r_d = 0.04:
    # pi + 0.02, kept as -pi + 0.02. The second step's heading error is -pi + 0.02 - (pi - 0.02) -> +0.04.
    f = _follower(FollowerMethod2)
    leader, nu_l, me = [0.0, 0.0, -PI + 0.08], [0.0, 0.0, 0.3], [-4.24, 0.0, PI - 0.02]
    first = f.step(leader, nu_l, me, np.zeros(3))
    assert f.desired_velocity[2] == pytest.approx(0.4, abs=1e-12)
    assert first[2] == pytest.approx(0.0, abs=1e-12)
    assert f.integrated_pose[2] == pytest.approx(-PI + 0.02, abs=1e-12)
    second = f.step(leader, nu_l, me, np.zeros(3))
    assert f.error[2] == pytest.approx(0.04, abs=1e-12)
    assert second[2] == pytest.approx(KP * 0.04, abs=1e-12)


def test_station_keeping_heading_error_across_pi():
    # The station is the first pose, heading HI; the follower then turns 0.1 rad left through pi,
    # to LO: the error HI - LO -> -0.1 (turn back right by 0.1 rad), not +2 pi - 0.1.
    f = _follower(StationKeeping)
    f.step(np.zeros(3), np.zeros(3), [0.0, 0.0, HI], np.zeros(3))
    out = f.step(np.zeros(3), np.zeros(3), [0.0, 0.0, LO], np.zeros(3))
    assert f.error[2] == pytest.approx(-0.1, abs=1e-12)
    assert out[2] == pytest.approx(-KP * 0.1, abs=1e-12)


def test_a_batch_of_followers_wraps_each_row():
    # two runs, one on each side: the rows do not share a wrap
    f = _follower(StationKeeping)
    f.step(np.zeros((2, 3)), np.zeros((2, 3)), np.array([[0, 0, HI], [0, 0, LO]]), np.zeros((2, 3)))
    f.step(np.zeros((2, 3)), np.zeros((2, 3)), np.array([[0, 0, LO], [0, 0, HI]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f.error[:, 2], [-0.1, 0.1], rtol=0, atol=1e-12)


# ---------------------------------------------------------------- controllers/formation.py


def test_formation_heading_across_pi():
    # eq. (26): psi_LF = psi_L - psi_F = LO - HI -> +0.1
    assert formation_state([0.0, 0.0, LO], [0.0, 0.0, HI])[2] == pytest.approx(0.1, abs=1e-12)
    # eq. (34) solved for psi_F: HI - (-0.1) = pi + 0.05 -> -pi + 0.05
    assert desired_follower_pose([0.0, 0.0, HI], [-4.24, 0.0, -0.1])[2] == pytest.approx(LO, abs=1e-12)


def test_formation_error_across_pi_with_a_desired_relative_heading_near_pi():
    # chi_d,psi = HI, the measured psi_LF = LO (leader at LO, follower at 0): error LO - HI -> +0.1,
    # so eq. (33) asks chi_dot_psi = -k 0.1 and eq. (32) r_F = +0.1 (k = 1, r_L = 0)
    fc = FormationController(1.0, chi_desired=[-4.24, 0.0, HI])
    nu = fc.step([0.0, 0.0, LO], np.zeros(3), [-4.24, 0.0, 0.0])
    assert fc.chi_dot_desired[2] == pytest.approx(-0.1, abs=1e-12)
    assert nu[2] == pytest.approx(0.1, abs=1e-12)


# ---------------------------------------------------------------- navigation and target filters


def test_the_planar_ekf_predicts_its_heading_through_pi():
    # psi = pi - 0.01 turning at 0.2 rad/s for 0.1 s: pi + 0.01 -> -pi + 0.01
    f = PlanarEKF(MASS, DAMPING, DT, model="constant_velocity", x0=np.array([0.0, 0.0, PI - 0.01, 0.0, 0.0, 0.2]))
    f.predict()
    assert f.x[2] == pytest.approx(-PI + 0.01, abs=1e-12)


def test_the_planar_ekf_corrects_its_heading_through_pi():
    # The prior at pi - 0.01 with variance P, a heading fix at -pi + 0.01 with R = P / 3: the
    # innovation -pi + 0.01 - (pi - 0.01) -> +0.02, the gain P / (P + R) = 0.75 (the prior's
    # covariance is diagonal, so the heading's update is scalar): pi - 0.01 + 0.015 = pi + 0.005,
    # kept as -pi + 0.005.
    f = PlanarEKF(MASS, DAMPING, DT, x0=np.array([0.0, 0.0, PI - 0.01, 0.0, 0.0, 0.0]))
    p = f.P[2, 2]
    f.update(np.array([-PI + 0.01]), np.eye(6)[[2]], np.array([[p / 3.0]]))
    assert f.x[2] == pytest.approx(-PI + 0.005, abs=1e-12)
    np.testing.assert_allclose(f.x[[0, 1, 3, 4, 5]], 0.0, atol=1e-15)


def test_the_leader_s_kf_keeps_its_heading_estimate_wrapped():
    # A precise heading sensor (R = 1e-4 rad^2), the prior at pi - 0.005 at rest, the fix at
    # -pi + 0.005: the innovation is +0.01 and the steady gain K_psi,psi > 0.5, so the update
    # crosses +pi: pi - 0.005 + 0.01 K_psi,psi - 2 pi, inside (-pi, pi].
    f = LeaderKalmanFilter(MASS, DAMPING, DT, measurement_cov=1e-4, x0=[0, 0, PI - 0.005, 0, 0, 0])
    k = f.steady_gain[2, 2]
    assert k > 0.5
    x_hat = f.step(np.array([0.0, 0.0, -PI + 0.005]), np.zeros(3))
    assert x_hat[2] == pytest.approx(PI - 0.005 + 0.01 * k - 2 * PI, abs=1e-12)


def _target_at(x, y):
    x0 = np.zeros((1, 1, 6))
    x0[0, 0, :2] = x, y
    return TargetFilter(MASS, DAMPING, DT, x0=x0)


def test_a_usbl_bearing_across_pi_that_agrees_moves_nothing():
    # The observer at the origin heading HI; the target 10 m away in the earth direction LO:
    # its bearing in the observer's frame is LO - HI -> +0.1. A fix that reads exactly that
    # has zero innovation, so the estimate (at the truth) does not move.
    tf = _target_at(10 * np.cos(LO), 10 * np.sin(LO))
    before = tf.x.copy()
    z = np.array([[[10.0, 0.1]]])
    tf.correct_range_bearing(z, np.array([[[0.0, 0.0, HI]]]), np.diag([0.01, 1e-4]), np.ones((1, 1), bool))
    np.testing.assert_allclose(tf.x, before, rtol=0, atol=1e-9)


def test_a_usbl_bearing_innovation_across_pi_is_the_short_one():
    # The observer at the origin heading 0; the estimate 10 m away at bearing pi - 0.01 (just
    # left of dead astern, y > 0), the fix at -pi + 0.01 (just right of it): the innovation is
    # +0.02 rad, 0.2 m across the line of sight (here almost the -y direction). With the prior's
    # position variance p on each axis and the fix's cross-range variance 10^2 R_bearing, the
    # estimate moves by 0.2 p / (p + 100 R_bearing) towards y < 0, and not along the line of
    # sight (the range agrees). Unwrapped, the innovation would be -2 pi + 0.02.
    tf = _target_at(10 * np.cos(PI - 0.01), 10 * np.sin(PI - 0.01))
    before, p, r_bearing = tf.x.copy(), tf.P[0, 0, 1, 1], 1e-6
    z = np.array([[[10.0, -PI + 0.01]]])
    tf.correct_range_bearing(z, np.zeros((1, 1, 3)), np.diag([0.01, r_bearing]), np.ones((1, 1), bool))
    dy = tf.x[0, 0, 1] - before[0, 0, 1]
    assert dy == pytest.approx(-0.2 * p / (p + 100 * r_bearing), rel=1e-3)
    assert np.hypot(*tf.x[0, 0, :2]) == pytest.approx(10.0, abs=1e-4)


# ---------------------------------------------------------------- lfmujoco/envs (observations and rewards)


def _episode(chi_d_psi=0.0):
    """The parts of an Episode the observations and rewards read: one run, a leader and a follower."""
    geometry = SimpleNamespace(payload=False)
    return SimpleNamespace(n_runs=1, n_followers=1, team=SimpleNamespace(targets=np.array([0])),
                           chi_d=np.array([[[-4.24, 0.0, chi_d_psi]]]), geometry=geometry,
                           sim=SimpleNamespace(thrust_limit=100.0))


def _snapshot(leader, follower, reference, desired):
    eta = np.array([[leader, follower]], float)
    return SimpleNamespace(eta=eta, nu=np.zeros((1, 2, 3)), told_eta=eta, told_nu=np.zeros((1, 2, 3)),
                           reference=np.array([reference], float), reference_velocity=np.zeros((1, 3)),
                           desired=np.array([[desired]], float))


def test_the_leader_s_observed_heading_error_across_pi():
    # error_psi = psi_ref - psi = LO - HI -> +0.1 (observation entry 14, observation_names)
    snap = _snapshot([0.0, 0.0, HI], [-4.24, 0.0, HI], [0.0, 0.0, LO], [-4.24, 0.0, HI])
    obs = observe(_episode(), snap, 0)
    assert obs[0, 14] == pytest.approx(0.1, abs=1e-12)


@pytest.mark.parametrize("chi_d_psi, expected", [(0.0, 0.1), (HI, -PI + 0.15)])
def test_the_follower_s_observed_formation_heading_error_across_pi(chi_d_psi, expected):
    # psi_LF = LO - HI -> +0.1; less chi_d,psi: 0.1 - 0 = 0.1, or 0.1 - (pi - 0.05) = -pi + 0.15
    # (inside (-pi, pi], no second wrap needed) -- and with chi_d,psi = HI, the leader at LO and
    # the follower at 0, psi_LF = LO itself and the error LO - HI -> +0.1 (the second wrap)
    snap = _snapshot([0.0, 0.0, LO], [-4.24, 0.0, HI], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    obs = observe(_episode(chi_d_psi), snap, 1)
    assert obs[0, 14] == pytest.approx(expected, abs=1e-12)
    snap = _snapshot([0.0, 0.0, LO], [-4.24, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    second = observe(_episode(HI), snap, 1)
    assert second[0, 14] == pytest.approx(0.1, abs=1e-12)


@pytest.mark.parametrize("hull", [0, 1])
def test_the_station_reward_s_heading_term_across_pi(hull):
    # The hull at HI, its station (reference, or eq. (34) pose) at LO, both at the same place:
    # the distance is 0 and the heading error |HI - LO| -> 0.1, so station = -0.1 (1 m/rad)
    snap = _snapshot([0.0, 0.0, HI], [-4.24, 0.0, HI], [0.0, 0.0, LO], [-4.24, 0.0, LO])
    dist, head = station_error(_episode(), snap, hull)
    assert dist[0] == pytest.approx(0.0, abs=1e-12) and head[0] == pytest.approx(0.1, abs=1e-12)
    terms = reward_terms(_episode(), snap, hull, np.zeros((1, 2, 5)), {"station": 1.0, "payload": 1.0, "thrust": 0.1})
    assert terms["station"][0] == pytest.approx(-0.1, abs=1e-12)
    assert terms["reward"][0] == pytest.approx(-0.1, abs=1e-12)
