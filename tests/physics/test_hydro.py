"""The hydrodynamics of one hull against references built here, independently of
lfmujoco's code path: closed forms, and Fossen's planar model integrated with
scipy's solve_ivp; the C callback and the NumPy model against a hand-written wrench
applied through mj_applyFT; hydrostatics, current, and the callback's isolation.

Minerva's numbers are written out from their source [Mo15] (models/README.md):
rigid mass 460 kg, I_z 50.31 kg m^2, added mass X_u' 293, Y_v' 302, Z_w' 326 kg,
K_p' 52, M_q' 52, N_r' 57 kg m^2, linear damping 29, 41, 254, 34, 59, 45, quadratic
damping 292, 584, 635, 84, 148, 100, COB 0.27 m above the COG; g = 9.807 m/s^2.
Thrusters: paper Table 1 and eq. (15), sigma = 10 deg.
"""

import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from lfmujoco import hydro
from lfmujoco.hydro import Hydrodynamics, check_model, engine, generalized_force
from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation

G = 9.807  # m/s^2
M_RB, IZ = 460.0, 50.31  # kg, kg m^2
A_U, A_V, A_W, A_P, A_Q, A_R = 293.0, 302.0, 326.0, 52.0, 52.0, 57.0  # added mass
D_L = np.array([29.0, 41.0, 254.0, 34.0, 59.0, 45.0])
D_Q = np.array([292.0, 584.0, 635.0, 84.0, 148.0, 100.0])
PLANAR_DL, PLANAR_DQ = D_L[[0, 1, 5]], D_Q[[0, 1, 5]]
M_PLANAR = np.array([M_RB + A_U, M_RB + A_V, IZ + A_R])  # eq. (7)-(8): 753, 762, 107.31

# Horizontal block of eq. (16) from Table 1: thrusters 1, 4, 5 -> surge, sway, yaw.
_S, _C = math.sin(math.radians(10)), math.cos(math.radians(10))
_T_H = np.array([
    [0.0, _C, _C],  # surge
    [1.0, -_S, _S],  # sway
    [0.17, -0.54 * -_S - 0.3 * _C, -0.54 * _S - (-0.3) * _C],  # yaw: x F_y - y F_x
])


def _thrust(surge, sway, yaw):
    """Five thruster forces (N) for a horizontal wrench, solved here from Table 1."""
    f = np.zeros(5)
    f[[0, 3, 4]] = np.linalg.solve(_T_H, [surge, sway, yaw])
    assert np.all(np.abs(f) <= 300.0), f
    return f


def _run(scene, forces, duration, *, current=(0.0, 0.0, 0.0), every=100):
    """Hull state every ``every`` steps: rows (t, x, y, psi, u, v, r)."""
    rows = []
    with Simulation(scene, current=current) as sim:
        sim.reset()
        sim.set_thrust("leader", forces)
        n = int(round(duration / sim.timestep))
        for k in range(0, n + 1, every):
            s = sim.hull_state("leader")
            rows.append([sim.time[0], *s.eta[0], *s.nu[0]])
            if k < n:
                sim.step(every)
    return np.array(rows)


def _planar_reference(tau, duration, t_eval, *, coriolis, current=(0.0, 0.0)):
    """Fossen's planar model, integrated with solve_ivp; rows (x, y, psi, u, v, r).

    ``"full"``: M nu_r' + C_RB(nu_r) nu_r + C_A(nu_r) nu_r + D(nu_r) nu_r = tau for a
    constant irrotational current (Fossen 2011, Sec. 10.3, property 10.1), with
    C_RB + C_A giving +(m + Y_v') v_r r in surge, -(m + X_u') u_r r in sway and the
    Munk moment (X_u' - Y_v') u_r v_r in yaw.
    ``"paper"``: eq. (11), nu' = M^-1 (tau - D(nu_r) nu_r), plus the rigid-body
    Coriolis force of MuJoCo's free body, whose mass is m + X_u' on every axis.
    """
    tau = np.asarray(tau, dtype=float)
    vc = np.asarray(current, dtype=float)

    def rhs(t, s):
        x, y, psi, u, v, r = s
        c, sn = math.cos(psi), math.sin(psi)
        cu, cv = c * vc[0] + sn * vc[1], -sn * vc[0] + c * vc[1]  # current, body frame
        ur, vr = u - cu, v - cv
        damp = (PLANAR_DL + PLANAR_DQ * np.abs([ur, vr, r])) * [ur, vr, r]
        if coriolis == "full":
            cor = np.array([(M_RB + A_V) * vr * r, -(M_RB + A_U) * ur * r, (A_U - A_V) * ur * vr])
            # the state is nu; nu_r' = nu' - (current's body-frame rate) = nu' + omega x c
            nu_r_dot = (tau + cor - damp) / M_PLANAR
            du, dv = nu_r_dot[0] + r * cv, nu_r_dot[1] - r * cu  # nu' = nu_r' - omega x c
            dr = nu_r_dot[2]
        else:
            cor = np.array([(M_RB + A_U) * v * r, -(M_RB + A_U) * u * r, 0.0])
            du, dv, dr = (tau + cor - damp) / M_PLANAR
        return [c * u - sn * v, sn * u + c * v, r, du, dv, dr]  # eq. (1)-(3)

    sol = solve_ivp(rhs, (0.0, max(duration, t_eval[-1])), np.zeros(6), t_eval=t_eval, rtol=1e-10, atol=1e-12, method="DOP853")
    assert sol.success
    return sol.y.T


def _terminal(linear, quadratic, tau):
    """The root of linear v + quadratic v |v| = tau."""
    return math.copysign((-linear + math.sqrt(linear**2 + 4 * quadratic * abs(tau))) / (2 * quadratic), tau)


@pytest.fixture(scope="module")
def scene():
    return build_scene(1, payload=False)


@pytest.fixture(scope="module")
def paper_scene():
    return build_scene(1, payload=False, coriolis="paper")


def test_the_compiled_callback_is_the_engine():
    assert engine() == "c", "lfmujoco._hydro is not built: the hydrodynamics would run in Python"


@pytest.mark.parametrize("axis,tau,expected", [(0, 120.0, 0.5933), (1, 150.0, 0.4729), (2, 30.0, 0.3671)])
def test_terminal_speed_is_the_root_of_the_damping_law(scene, axis, tau, expected):
    wrench = np.zeros(3)
    wrench[axis] = tau
    log = _run(scene, _thrust(*wrench), duration=40.0)
    root = _terminal(PLANAR_DL[axis], PLANAR_DQ[axis], tau)
    assert root == pytest.approx(expected, abs=1e-4)  # worked by hand
    assert log[-1, 4 + axis] == pytest.approx(root, rel=2e-3)
    others = [i for i in range(3) if i != axis]
    np.testing.assert_allclose(log[-1, 4 + np.array(others)], 0.0, atol=1e-6)


@pytest.mark.parametrize("axis,tau", [(0, 100.0), (1, 120.0), (2, 20.0)])
def test_step_response_along_one_axis_matches_eq_11(scene, axis, tau):
    wrench = np.zeros(3)
    wrench[axis] = tau
    log = _run(scene, _thrust(*wrench), duration=30.0, every=50)
    ref = _planar_reference(wrench, 30.0, log[:, 0], coriolis="paper")
    coord = axis if axis < 2 else 2  # yaw's integrated coordinate is psi
    for col in (3 + axis, coord):
        got = np.unwrap(log[:, 1 + col]) if col == 2 else log[:, 1 + col]
        err = np.max(np.abs(got - ref[:, col])) / np.max(np.abs(ref[:, col]))
        assert err < 2e-3, (col, err)


def _compare(log, ref):
    errs = []
    for col in range(6):
        got = np.unwrap(log[:, 1 + col]) if col == 2 else log[:, 1 + col]
        errs.append(np.max(np.abs(got - ref[:, col])) / np.max(np.abs(ref[:, col])))
    return np.array(errs)


def test_turning_matches_fossen_with_the_added_mass_coriolis_and_munk_terms(scene):
    wrench = np.array([80.0, 60.0, 10.0])
    log = _run(scene, _thrust(*wrench), duration=60.0)
    assert np.max(np.abs(log[:, 6])) > 0.1  # it really turns
    full = _planar_reference(wrench, 60.0, log[:, 0], coriolis="full")
    paper = _planar_reference(wrench, 60.0, log[:, 0], coriolis="paper")
    assert np.all(_compare(log, full) < 5e-3), _compare(log, full)
    # The two models really differ (by up to 8 %), so the check above could fail.
    assert _compare(log, paper).max() > 0.05, _compare(log, paper)


def test_paper_coriolis_drops_the_added_mass_terms(paper_scene):
    wrench = np.array([80.0, 60.0, 10.0])
    log = _run(paper_scene, _thrust(*wrench), duration=60.0)
    paper = _planar_reference(wrench, 60.0, log[:, 0], coriolis="paper")
    assert np.all(_compare(log, paper) < 5e-3), _compare(log, paper)


def test_turning_in_a_current_matches_fossen_in_relative_velocity(scene):
    # The current enters the full model through nu_r; -dA (omega x c) is the term a
    # rotating hull in a current sees that it would not in still water.
    wrench, current = np.array([60.0, -40.0, 8.0]), (0.2, -0.15, 0.0)
    log = _run(scene, _thrust(*wrench), duration=40.0, current=current)
    full = _planar_reference(wrench, 40.0, log[:, 0], coriolis="full", current=current[:2])
    still = _planar_reference(wrench, 40.0, log[:, 0], coriolis="full")
    paper = _planar_reference(wrench, 40.0, log[:, 0], coriolis="paper", current=current[:2])
    assert np.all(_compare(log, full) < 5e-3), _compare(log, full)
    assert _compare(log, still).max() > 0.1
    assert _compare(log, paper).max() > 0.05


def test_neutral_hull_drifts_less_than_1cm_in_60s(scene):
    with Simulation(scene) as sim:
        sim.reset()
        start = sim.hull_state("leader").position
        sim.step(6000)
        assert np.linalg.norm(sim.hull_state("leader").position - start) < 0.01


def _zero_crossings(t, a):
    i = np.flatnonzero(np.sign(a[:-1]) != np.sign(a[1:]))
    return t[i] - a[i] * (t[i + 1] - t[i]) / (a[i + 1] - a[i])  # linear interpolation


def test_tilted_hull_rights_itself_at_the_hydrostatic_period(scene):
    # Run 0 rolled by 10 deg, run 1 pitched by 10 deg, in one batch. Righting moment
    # W BG sin(theta), W = 460 kg g (neutral), BG = 0.27 m; inertia rigid + added:
    # roll 105.26 + 52, pitch 104.02 + 52 kg m^2; damped by the linear 34, 59 N m s.
    angle = math.radians(10)
    quats = np.array([[math.cos(angle / 2), math.sin(angle / 2), 0, 0],
                      [math.cos(angle / 2), 0, math.sin(angle / 2), 0]])
    k = M_RB * G * 0.27  # N m/rad
    periods = []
    for inertia, damping in ((105.26 + A_P, 34.0), (104.02 + A_Q, 59.0)):
        wn = math.sqrt(k / inertia)
        zeta = damping / (2 * math.sqrt(k * inertia))
        periods.append(2 * math.pi / (wn * math.sqrt(1 - zeta**2)))
    assert periods[0] == pytest.approx(2.258, abs=2e-3)  # 2 pi sqrt(157.26 / 1218.0)
    with Simulation(scene, n_runs=2) as sim:
        sim.reset()
        sim.set_pose("leader", np.zeros((2, 3)), quats)
        np.testing.assert_allclose(sim.hull_state("leader").euler[[0, 1], [0, 1]], angle, rtol=1e-9)
        np.testing.assert_allclose(sim.hull_state("leader").tilt, [angle, angle], rtol=1e-9)  # either axis
        t, angles = [], []
        for _ in range(600):
            sim.step(1)
            t.append(sim.time[0])
            e = sim.hull_state("leader").euler
            angles.append([e[0, 0], e[1, 1]])
        angles = np.array(angles)
        for run in range(2):
            cross = _zero_crossings(np.array(t), angles[:, run])
            measured = 2 * np.mean(np.diff(cross[:3]))
            assert measured == pytest.approx(periods[run], rel=0.01), (run, measured, periods[run])
            assert abs(angles[-1, run]) < 0.25 * angle  # decaying
        sim.step(3000)
        e = sim.hull_state("leader").euler
        assert abs(e[0, 0]) < 0.02 * angle and abs(e[1, 1]) < 0.02 * angle


def test_hull_drifts_up_to_the_current_speed_on_the_closed_form(scene):
    # No thrust: the relative velocity v_r = v - c decays by m v_r' = -(a + b |v_r|) v_r,
    # whose solution is v_r(t) = a v0 e / (a + b |v0| (1 - e)), e = exp(-a t / m).
    # Run 0: current -0.2 m/s along x (surge: m = 753, a = 29, b = 292);
    # run 1: current +0.1 m/s along y (sway: m = 762, a = 41, b = 584).
    currents = np.array([[-0.2, 0.0, 0.0], [0.0, 0.1, 0.0]])
    with Simulation(scene, n_runs=2, current=currents) as sim:
        sim.reset()
        for t_end in (5.0, 10.0, 20.0):
            sim.step(int(round((t_end - sim.time[0]) / sim.timestep)))
            nu = sim.hull_state("leader").nu
            for run, (axis, m, a, b) in enumerate(((0, 753.0, 29.0, 292.0), (1, 762.0, 41.0, 584.0))):
                c = currents[run, axis]
                v0 = -c
                e = math.exp(-a * t_end / m)
                expected = c + a * v0 * e / (a + b * abs(v0) * (1 - e))
                assert nu[run, axis] == pytest.approx(expected, rel=2e-3), (run, t_end)
        np.testing.assert_allclose(nu[0, 1:], 0.0, atol=1e-6)
        np.testing.assert_allclose(nu[1, [0, 2]], 0.0, atol=1e-6)
        sim.step(18000)  # 200 s in all: the current's speed
        np.testing.assert_allclose(sim.hull_state("leader").nu[:, :2], currents[:, :2], atol=2e-4)


def _hand_wrench(m, d, body, coriolis):
    """qfrc (nv,) of the hydrodynamics on ``body``, written out from Fossen's terms and
    applied with mj_applyFT: damping on nu_r, the added-mass remainder, the Coriolis
    and Munk terms of the added mass, buoyancy at the COB, and the folded added mass's
    weight pushed back up at the COM."""
    bid = m.body(body).id
    dof = m.jnt_dofadr[m.body_jntadr[m.body_rootid[bid]]]  # the free joint sits on the attachment frame
    user = m.body_user[bid]
    R = Rotation.from_quat(d.xquat[bid], scalar_first=True).as_matrix()
    v = R.T @ d.qvel[dof: dof + 3]
    w = d.qvel[dof + 3: dof + 6]
    c = R.T @ m.opt.wind
    vr = v - c
    A = user[18:21]  # translational added mass
    dA = A - user[21]  # less the folded part
    nu_dot = R.T @ d.qacc_warmstart[dof: dof + 3] - np.cross(w, v)
    f = -(user[6:9] + user[12:15] * np.abs(vr)) * vr - dA * nu_dot
    t = -(user[9:12] + user[15:18] * np.abs(w)) * w
    if coriolis:
        f -= np.cross(w, dA * vr) + dA * np.cross(w, c)
        t -= np.cross(vr, A * vr)
    out = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, R @ f, R @ t, d.xpos[bid], bid, out)
    up = np.array([0.0, 0.0, 1.0])
    mujoco.mj_applyFT(m, d, user[2] * up, np.zeros(3), d.xpos[bid] + R @ user[3:6], bid, out)  # buoyancy at the COB
    folded = (m.body_mass[bid] - user[1]) * G
    mujoco.mj_applyFT(m, d, folded * up, np.zeros(3), d.xipos[bid], bid, out)
    return out


@pytest.mark.parametrize("coriolis", ["full", "paper"])
def test_c_callback_and_numpy_model_equal_the_wrench_written_out(coriolis):
    scene = build_scene(2, payload=True, coriolis=coriolis)
    m = scene.model
    m.opt.wind[:] = (0.15, -0.1, 0.03)
    rng = np.random.default_rng(1)
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    d.qvel[:] = rng.normal(0, 0.4, m.nv)
    d.qacc_warmstart[:] = rng.normal(0, 0.3, m.nv)
    for body in ("leader/hull", "follower/hull", "payload/container"):
        adr = m.jnt_qposadr[m.body_jntadr[m.body_rootid[m.body(body).id]]]
        q = rng.normal(size=4)
        d.qpos[adr + 3: adr + 7] = q / np.linalg.norm(q)
    warm = d.qacc_warmstart.copy()
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qfrc_passive, 0.0)  # nothing passive without the callback
    with Hydrodynamics():
        mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qacc_warmstart, warm)
    expected = sum(_hand_wrench(m, d, b, coriolis == "full")
                   for b in ("leader/hull", "follower/hull", "payload/container"))
    np.testing.assert_allclose(d.qfrc_passive, expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(generalized_force(m, d), expected, rtol=1e-9, atol=1e-9)
    assert np.abs(expected).max() > 10.0  # a real load, not zeros


def test_python_fallback_gives_the_c_callback_s_forces_and_trajectory(scene):
    m = scene.model
    d = mujoco.MjData(m)
    d.qvel[:] = [0.3, -0.2, 0.1, 0.1, 0.05, 0.2]
    mujoco.mj_kinematics(m, d)
    expected = generalized_force(m, d)
    with Hydrodynamics(python=True):
        mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.qfrc_passive, expected, rtol=1e-12, atol=1e-12,
                               err_msg="Hydrodynamics(python=True) applied no hydrodynamic force in mj_forward")

    def run(python):
        with Hydrodynamics(python=python), Simulation(scene, current=(0.1, 0.05, 0.0)) as sim:
            sim.reset()
            sim.set_pose("leader", [0, 0, 0], [0.99, 0.05, 0.08, 0.1], velocity=[0.3, -0.2, 0.1, 0.1, 0.05, 0.2])
            sim.set_thrust("leader", _thrust(80.0, 60.0, 10.0))
            sim.step(300)
            return sim.data(0).qpos.copy(), sim.data(0).qvel.copy()

    (qc, vc), (qp, vp) = run(False), run(True)
    np.testing.assert_allclose(qp, qc, rtol=0, atol=1e-9)
    np.testing.assert_allclose(vp, vc, rtol=0, atol=1e-9)
    assert np.abs(vc).max() > 0.05


def test_two_simulations_in_one_process_do_not_cross_talk():
    # A model carries its own hydrodynamics (body_user): a hull with doubled damping
    # in one simulation cannot change the other's.
    import dataclasses

    from lfmujoco.params import MINERVA

    heavy = dataclasses.replace(MINERVA, linear_damping=tuple(2 * x for x in D_L),
                                quadratic_damping=tuple(2 * x for x in D_Q))
    plain = Simulation(build_scene(1, payload=False), current=(0.3, 0.0, 0.0))
    damped = Simulation(build_scene(1, payload=False, minerva=heavy), current=(0.3, 0.0, 0.0))
    alone = Simulation(build_scene(1, payload=False), current=(0.3, 0.0, 0.0))
    for sim in (plain, damped, alone):
        sim.reset()
    assert not hydro.installed() and mujoco.get_mjcb_passive() is None
    with plain, damped:
        assert hydro.installed() and plain.installed and damped.installed
        for _ in range(50):
            plain.step(10)
            damped.step(10)
    assert not hydro.installed() and mujoco.get_mjcb_passive() is None
    with alone:
        alone.step(500)
    np.testing.assert_array_equal(plain.data(0).qpos, alone.data(0).qpos)
    # Both drift with the current from rest; doubled damping gets there faster.
    assert damped.qvel("leader")[0, 0] > plain.qvel("leader")[0, 0] + 0.01
    with pytest.raises(RuntimeError, match="with"):
        alone.step()


def test_a_model_without_hydrodynamic_data_is_left_alone():
    ball = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body name="ball"><freejoint/><geom size="0.1" mass="2"/></body></worldbody></mujoco>')
    d = mujoco.MjData(ball)
    d.qvel[:] = [0.5, 0, 0, 0, 0, 1.0]
    with Hydrodynamics():
        mujoco.mj_forward(ball, d)
    np.testing.assert_array_equal(d.qfrc_passive, 0.0)
    np.testing.assert_allclose(d.qacc[:3], [0, 0, -9.81])


def test_another_passive_callback_is_never_replaced():
    def other(m, d):
        pass

    mujoco.set_mjcb_passive(other)
    try:
        with pytest.raises(RuntimeError, match="another passive-force callback"):
            with Hydrodynamics():
                pass
        assert mujoco.get_mjcb_passive() is other
    finally:
        mujoco.set_mjcb_passive(None)
    assert not hydro.installed()


def test_a_hydrodynamic_body_off_a_free_joint_is_rejected_naming_it():
    user = " ".join(["7151"] + ["0"] * 22)  # the marker lfmujoco.scene writes
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><size nuser_body="23"/><worldbody><body name="arm" user="{user}"><joint type="hinge"/>'
        '<geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ValueError, match="'arm'"):
        check_model(model)
    check_model(build_scene(2, payload=True).model)  # the scene's own bodies pass
