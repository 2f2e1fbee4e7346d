"""Leader and follower controllers against hand-worked first steps and closed forms."""

import numpy as np
import pytest

from lfmujoco.controllers.follower import FollowerMethod1, FollowerMethod2, FollowerMethod3, LeaderController
from lfmujoco.controllers.formation import BEHIND_4_24, FormationController, desired_follower_pose
from lfmujoco.controllers.pid import PID

MASS = np.array([753.0, 762.0, 107.31])  # M = M_RB + M_A, kg, kg, kg m^2 (Mo 2015, via the paper's eq. 7-8)
DT = 0.1  # s, control period implied by the -445 N clue
# Table 6 follower gains: surge, sway, yaw.
KP, KI, KD = np.array([5.0, 5.0, 5.0]), np.array([3.0, 5.0, 0.0]), np.array([10.0, 10.0, 1.0])
Z = np.zeros(3)


def _table6_pid(**kwargs):
    return PID(KP, KI, KD, DT, **kwargs)


def test_first_step_surge_request_is_the_445_newton_clue():
    follower = FollowerMethod1(_table6_pid(), FormationController(1.0), output="force")
    wrench = follower.step(Z, Z, Z, Z)
    e = -4.24  # nu_d - nu_F in surge: -k (0 - (-4.24)) ... follower must back away
    kick = KP[0] * e + KD[0] * e / DT  # Kp e + Kd (e - 0)/dt
    assert kick == pytest.approx(-445.2)
    np.testing.assert_allclose(wrench, [kick + KI[0] * e * DT, 0.0, 0.0], atol=1e-12)
    assert wrench[0] == pytest.approx(-446.472)
    np.testing.assert_allclose(follower.desired_velocity, [-4.24, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(follower.desired_pose, BEHIND_4_24, atol=1e-15)

    accel = FollowerMethod1(_table6_pid(), FormationController(1.0), output="acceleration", mass=MASS)
    np.testing.assert_allclose(accel.step(Z, Z, Z, Z), MASS * wrench, rtol=1e-14)

    hold = FollowerMethod1(_table6_pid(first_step="hold"), FormationController(1.0), output="force")
    np.testing.assert_allclose(hold.step(Z, Z, Z, Z)[0], (KP[0] + KI[0] * DT) * e, rtol=1e-14)


def test_default_output_is_acceleration():
    follower = FollowerMethod1(_table6_pid(), FormationController(1.0), mass=MASS)
    assert follower.output == "acceleration"
    np.testing.assert_allclose(follower.step(Z, Z, Z, Z)[0], MASS[0] * -446.472, rtol=1e-12)


def test_method1_uses_velocity_error():
    pid = PID([2.0, 3.0, 4.0], 0.0, 0.0, DT)
    follower = FollowerMethod1(pid, FormationController(1.0), output="force")
    nu_f = np.array([0.1, -0.2, 0.03])
    wrench = follower.step(Z, Z, Z, nu_f)
    np.testing.assert_allclose(wrench, [2.0, 3.0, 4.0] * (np.array([-4.24, 0, 0]) - nu_f), atol=1e-12)


def test_leader_rotates_position_error_into_body_frame():
    leader = LeaderController(PID([10.0, 20.0, 5.0], 0.0, 0.0, DT))
    # Heading +y, reference 1 m along +y: a pure surge error of 1 m.
    np.testing.assert_allclose(leader.step([0, 0, np.pi / 2], [0, 1.0, np.pi / 2]), [10.0, 0, 0], atol=1e-12)
    # Heading +y, reference 1 m along +x: the target is on the right, sway -1 m.
    np.testing.assert_allclose(leader.step([0, 0, np.pi / 2], [1.0, 0, np.pi / 2]), [0, -20.0, 0], atol=1e-12)
    # Yaw error wraps: from 3 rad to -3 rad is +0.283 rad, not -6 rad.
    out = leader.step([0, 0, 3.0], [0, 0, -3.0])
    assert out[2] == pytest.approx(5.0 * (2 * np.pi - 6.0))


def test_leader_derivative_kick_and_reset():
    leader = LeaderController(PID([10.0, 20.0, 5.0], 0.0, [30.0, 30.0, 1.0], DT))  # Table 6 leader
    first = leader.step(Z, [1.0, 0.0, 0.0])
    assert first[0] == pytest.approx(10.0 + 30.0 / DT)
    second = leader.step(Z, [1.0, 0.0, 0.0])
    assert second[0] == pytest.approx(10.0)
    leader.reset()
    np.testing.assert_allclose(leader.step(Z, [1.0, 0.0, 0.0]), first)


def test_method2_integrates_kinematics_by_forward_euler():
    """Leader and follower held still: nu_d is constant and the desired pose
    follows the forward-Euler geometric sum of eq. (4)."""
    eta_l = np.array([0.0, 0.0, 0.0])
    eta_f = np.array([-3.0, 0.5, -0.2])
    pid = PID([1.0, 1.0, 1.0], 0.0, 0.0, DT)
    follower = FollowerMethod2(pid, FormationController([0.5, 1.0, 2.0]), output="force")
    follower.reset(eta_f)
    steps = 25
    for j in range(steps):
        wrench = follower.step(eta_l, Z, eta_f, Z)
        if j == 0:  # desired pose starts at the follower pose: no error
            np.testing.assert_allclose(wrench, 0.0, atol=1e-15)
    u, v, r = follower.desired_velocity
    q = np.exp(1j * DT * r)
    # sum_{j<k} dt R(psi_0 + j dt r) (u, v), as a complex geometric sum
    disp = DT * (u + 1j * v) * np.exp(1j * eta_f[2]) * (1 - q**steps) / (1 - q)
    expected = np.array([eta_f[0] + disp.real, eta_f[1] + disp.imag, eta_f[2] + steps * DT * r])
    np.testing.assert_allclose(follower.integrated_pose, expected, atol=1e-12)
    # The last wrench acted on the pose one step earlier, in the follower frame.
    disp_prev = DT * (u + 1j * v) * np.exp(1j * eta_f[2]) * (1 - q ** (steps - 1)) / (1 - q)
    d_earth = np.array([disp_prev.real, disp_prev.imag])
    c, s = np.cos(eta_f[2]), np.sin(eta_f[2])
    np.testing.assert_allclose(
        wrench, [c * d_earth[0] + s * d_earth[1], -s * d_earth[0] + c * d_earth[1], (steps - 1) * DT * r], atol=1e-12
    )
    np.testing.assert_allclose(follower.desired_pose, desired_follower_pose(eta_l, BEHIND_4_24))


def test_method2_reset_without_pose_starts_from_first_step():
    follower = FollowerMethod2(PID([1.0, 1.0, 1.0], 0.0, 0.0, DT), FormationController(1.0), output="force")
    eta_f = np.array([2.0, 1.0, 0.3])
    np.testing.assert_allclose(follower.step(Z, Z, eta_f, Z), 0.0, atol=1e-15)
    u, v, r = follower.desired_velocity
    c, s = np.cos(eta_f[2]), np.sin(eta_f[2])
    np.testing.assert_allclose(
        follower.integrated_pose, eta_f + DT * np.array([c * u - s * v, s * u + c * v, r]), atol=1e-14
    )
    assert abs(u) > 1.0  # the check above is not trivially satisfied


def test_method3_pose_error_in_follower_frame():
    # Leader heading +y at (10, 0); follower on top of it: eq. (34) wants it 4.24 m
    # behind, i.e. 4.24 m astern of its own heading too: a pure surge error.
    eta = np.array([10.0, 0.0, np.pi / 2])
    pid = PID([5.0, 5.0, 5.0], [3.0, 5.0, 0.0], [10.0, 10.0, 1.0], DT)
    follower = FollowerMethod3(pid, FormationController(1.0), output="force")
    wrench = follower.step(eta, Z, eta, Z)
    e = -4.24
    np.testing.assert_allclose(wrench, [(5.0 + 0.3 + 100.0) * e, 0.0, 0.0], atol=1e-10)
    np.testing.assert_allclose(follower.desired_pose, [10.0, -4.24, np.pi / 2], atol=1e-12)
    np.testing.assert_allclose(follower.desired_velocity, [-4.24, 0.0, 0.0], atol=1e-12)
    follower.reset()
    assert np.all(np.isnan(follower.desired_pose))


@pytest.mark.parametrize("cls", [FollowerMethod1, FollowerMethod2, FollowerMethod3])
def test_desired_pose_is_eq34_for_every_method(cls):
    rng = np.random.default_rng(5)
    follower = cls(_table6_pid(), FormationController(1.0), mass=MASS)
    for _ in range(3):
        eta_l = rng.normal(size=3)
        follower.step(eta_l, rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
        np.testing.assert_allclose(follower.desired_pose, desired_follower_pose(eta_l, BEHIND_4_24))
        assert follower.desired_velocity.shape == (3,)


@pytest.mark.parametrize("cls", [FollowerMethod1, FollowerMethod2, FollowerMethod3])
@pytest.mark.parametrize(
    "kwargs, exc, name",
    [
        (dict(output="thrust", mass=MASS), ValueError, "output"),
        (dict(output="acceleration"), ValueError, "mass"),
        (dict(output="acceleration", mass=[753.0, -762.0, 107.31]), ValueError, "mass"),
        (dict(output="acceleration", mass=[753.0, 762.0]), ValueError, "mass"),
    ],
)
def test_bad_follower_options_are_named(cls, kwargs, exc, name):
    with pytest.raises(exc, match=name):
        cls(_table6_pid(), FormationController(1.0), **kwargs)


def test_bad_controller_parts_are_named():
    with pytest.raises(ValueError, match="pid"):
        FollowerMethod1(PID(1.0, 0.0, 0.0, DT), FormationController(1.0), output="force")
    with pytest.raises(TypeError, match="pid"):
        LeaderController("pid")
    with pytest.raises(TypeError, match="formation"):
        FollowerMethod1(_table6_pid(), 1.0, output="force")
    follower = FollowerMethod1(_table6_pid(), FormationController(1.0), output="force")
    with pytest.raises(ValueError, match="follower_nu"):
        follower.step(Z, Z, Z, [0.0, 0.0])


# ---------------------------------------------------------------- batches, station keeping, anti-windup


def test_station_keeping_holds_the_start_pose_whatever_the_leader_does():
    from lfmujoco.controllers.follower import StationKeeping

    pid = PID([2.0, 3.0, 4.0], 0.0, 0.0, DT)
    keep = StationKeeping(pid, FormationController(1.0), output="force")
    start = np.array([-4.24, 1.0, 0.5])
    np.testing.assert_allclose(keep.step([10.0, 5.0, 1.0], [1.0, 0.0, 0.1], start, Z), 0.0, atol=1e-15)
    # moved 1 m along +x (earth) and turned to 0.6 rad: the error to the start pose, in
    # the follower's body frame at 0.6 rad, is R(0.6)' (-1, 0) and -0.1 rad
    wrench = keep.step([20.0, 5.0, 2.0], Z, start + [1.0, 0.0, 0.1], Z)
    c, s = np.cos(0.6), np.sin(0.6)
    np.testing.assert_allclose(wrench, [2.0 * -c, 3.0 * s, 4.0 * -0.1], atol=1e-12)
    keep.reset()
    assert keep.station is None


@pytest.mark.parametrize("method", ["1", "2", "3", "keep"])
def test_a_batch_of_runs_and_followers_gives_each_the_bits_it_gets_alone(method):
    from lfmujoco.controllers.follower import StationKeeping

    cls = {"1": FollowerMethod1, "2": FollowerMethod2, "3": FollowerMethod3, "keep": StationKeeping}[method]
    rng = np.random.default_rng(21)
    runs, n_f = 2, 3
    kp, ki, kd = (rng.uniform(0.5, 5, (runs, 3)) for _ in range(3))
    k = rng.uniform(0.3, 2.0, (runs, 3))
    chi_d = rng.normal(size=(runs, n_f, 3)) * [4, 4, 0.5]
    axes = () if cls is FollowerMethod1 else (2,)

    def make(kp_, ki_, kd_, k_, chi_):
        pid = PID(kp_, ki_, kd_, DT, angle_axes=axes, derivative_filter_tau=0.5)
        return cls(pid, FormationController(k_, chi_), mass=MASS)  # output="acceleration"

    batch = make(kp[:, None], ki[:, None], kd[:, None], k[:, None], chi_d)  # as lfmujoco.team builds it
    alone = [[make(kp[r], ki[r], kd[r], k[r], chi_d[r, j]) for j in range(n_f)] for r in range(runs)]
    for _ in range(15):
        eta_l, nu_l = rng.normal(size=(runs, n_f, 3)), rng.normal(size=(runs, n_f, 3))
        eta_f, nu_f = rng.normal(size=(runs, n_f, 3)), rng.normal(size=(runs, n_f, 3))
        out = batch.step(eta_l, nu_l, eta_f, nu_f)
        assert out.shape == (runs, n_f, 3)
        delivered = np.clip(out, -400.0, 400.0)
        batch.feedback(delivered)
        for r in range(runs):
            for j in range(n_f):
                one = alone[r][j].step(eta_l[r, j], nu_l[r, j], eta_f[r, j], nu_f[r, j])
                alone[r][j].feedback(delivered[r, j])
                np.testing.assert_allclose(out[r, j], one, rtol=1e-13, atol=1e-12, err_msg=f"run {r}, follower {j}")
                np.testing.assert_allclose(batch.desired_pose[r, j], alone[r][j].desired_pose, rtol=1e-13,
                                           atol=1e-13)


def test_follower_feedback_is_in_the_pid_s_own_units():
    # Acceleration output: the wrench is M times the PID's output, so what the thrusters
    # delivered reaches the PID divided by M. Surge delivered short: its integration
    # (Ki e dt = 3 * -4.24 * 0.1) is undone; sway and yaw, delivered in full, keep theirs.
    follower = FollowerMethod1(_table6_pid(), FormationController(1.0), mass=MASS)
    nu_f = np.array([0.0, 0.2, 0.1])
    wrench = follower.step(Z, Z, Z, nu_f)
    before = follower.pid.integral.copy()
    np.testing.assert_allclose(before, (np.array([-4.24, 0.0, 0.0]) - nu_f) * DT, atol=1e-15)
    delivered = wrench.copy()
    delivered[0] = -300.0  # of about -336 kN asked
    follower.feedback(delivered)  # N, N m: the follower divides by M
    np.testing.assert_allclose(follower.pid.integral, [0.0, before[1], before[2]], atol=1e-15)
    # force output: the PID sees the wrench itself; surge delivered in full keeps its integral
    force = FollowerMethod1(_table6_pid(), FormationController(1.0), output="force")
    w = force.step(Z, Z, Z, nu_f)
    force.feedback(w * [1.0, 0.5, 1.0])  # sway short
    np.testing.assert_allclose(force.pid.integral, [before[0], 0.0, before[2]], atol=1e-15)


def test_leader_batch_with_estimated_rates():
    rng = np.random.default_rng(2)
    gains = ([10.0, 20.0, 5.0], [0.1, 0.1, 0.0], [30.0, 30.0, 1.0])  # Table 6 leader, with some Ki
    batch = LeaderController(PID(*gains, DT, angle_axes=(2,)))
    alone = [LeaderController(PID(*gains, DT, angle_axes=(2,))) for _ in range(4)]
    for _ in range(5):
        eta, ref = rng.normal(size=(4, 3)) * [3, 3, 2], rng.normal(size=(4, 3)) * [3, 3, 2]
        nu, rate = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
        out = batch.step(eta, ref, nu=nu, eta_ref_rate=rate)
        for r in range(4):
            np.testing.assert_allclose(out[r], alone[r].step(eta[r], ref[r], nu=nu[r], eta_ref_rate=rate[r]),
                                       rtol=1e-13, atol=1e-12)
    # the derivative term is Kd times the error rate: R(psi)' p_ref_dot - (u, v), psi_ref_dot - r
    leader = LeaderController(PID(0.0, 0.0, [30.0, 30.0, 1.0], DT))
    out = leader.step([0, 0, np.pi / 2], [0, 0, np.pi / 2], nu=[0.1, 0.2, 0.3], eta_ref_rate=[0.0, 0.5, 0.4])
    np.testing.assert_allclose(out, [30.0 * (0.5 - 0.1), 30.0 * (0.0 - 0.2), 1.0 * (0.4 - 0.3)], atol=1e-12)
    with pytest.raises(ValueError, match="both"):
        leader.step(Z, Z, nu=Z)


def test_depth_roll_hold_by_hand_in_a_batch():
    from lfmujoco.controllers.depth import DepthRollHold

    # heave (kp 400 N/m, ki 20 N/(m s), kd 800 N s/m), roll (300, 10, 400) per rad; no
    # derivative kick at the first step ("hold").
    hold = DepthRollHold(heave=(400.0, 20.0, 800.0), roll=(300.0, 10.0, 400.0), dt=DT)
    z = np.array([[-0.1, 0.2], [0.0, -0.05]])  # (runs, hulls), m, up
    roll = np.array([[0.05, 0.0], [-0.02, 0.1]])
    out = hold.step(z, 0.0, roll)
    assert out.shape == (2, 2, 2)
    np.testing.assert_allclose(out[..., 0], (400.0 + 20.0 * DT) * -z, atol=1e-12)
    np.testing.assert_allclose(out[..., 1], (300.0 + 10.0 * DT) * -roll, atol=1e-12)
    # second step, hull (0, 0) deeper by 1 cm: derivative 800 * 0.01 / 0.1 on the heave error change
    z2 = z.copy()
    z2[0, 0] -= 0.01
    out2 = hold.step(z2, 0.0, roll)
    assert out2[0, 0, 0] == pytest.approx(400.0 * 0.11 + 20.0 * (0.1 + 0.11) * DT + 800.0 * 0.01 / DT)
    # the heave thrusters deliver only 30 N for run 0, hull 0: its heave integration is undone
    delivered = out2.copy()
    delivered[0, 0, 0] = 30.0
    hold.feedback(delivered)
    np.testing.assert_allclose(hold.pid.integral[0, 0], [0.1 * DT, -0.1 * DT], atol=1e-15)
    np.testing.assert_allclose(hold.pid.integral[1, 1], [0.1 * DT, -0.2 * DT], atol=1e-15)
    with pytest.raises(ValueError, match="heave"):
        DepthRollHold(heave=(1.0, 2.0), roll=(1.0, 0.0, 0.0), dt=DT)
