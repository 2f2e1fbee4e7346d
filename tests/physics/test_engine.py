"""The native engine: the C hydrodynamics against an independent 6-DOF Fossen model, against
the NumPy implementation, and a model without lfmujoco's data left alone. (The batch's
guarantees moved: a run alone against the same run in a batch of 20 to test_loop.py, each
run's own current to test_sim.py, each seed's own model to test_scene.py.)"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lfmujoco._mujoco import mujoco
from lfmujoco.hydro import Hydrodynamics, engine, generalized_force
from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation

# Minerva, written out from the source [Mo 2015, tabulated in enricoande/uuv], not read from lfmujoco.params
M_RB = 460.0  # kg
I_RB = np.array([105.26, 104.02, 50.31])  # kg m^2
A = np.array([293.0, 302.0, 326.0, 52.0, 52.0, 57.0])  # added mass, kg and kg m^2
D_L = np.array([29.0, 41.0, 254.0, 34.0, 59.0, 45.0])
D_Q = np.array([292.0, 584.0, 635.0, 84.0, 148.0, 100.0])
COB = np.array([0.0, 0.0, 0.27])  # m above the COG (body origin)
G = 9.807
# Table 1 positions and eq. (15) directions, sigma = 10 deg
S, C = np.sin(np.radians(10)), np.cos(np.radians(10))
POS = np.array([[0.17, 0, 0], [0, 0.2, 0], [0, -0.2, 0], [-0.54, 0.3, 0], [-0.54, -0.3, 0]])
DIRS = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 1], [C, -S, 0], [C, S, 0]])


def _rot(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _cross(a, b):
    """a x b of two 3-vectors: np.cross's very operations (the same bits), without its
    overhead, a third of the reference's time when it was called on each pair."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def fossen_rhs(forces_at, current, coriolis=True):
    """Fossen (2011) 6-DOF for one Minerva, body frame, constant irrotational current:
    M_RB nu' + C_RB(nu) nu + M_A nu_r' + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau."""
    M = np.concatenate([M_RB + A[:3], I_RB + A[3:]])
    c_world = np.asarray(current, float)
    cross = _cross
    thrust = {}  # the thrusters' force and moment per set of forces (piecewise constant): computed once each

    def rhs(t, s):
        p, q, v, w = s[:3], s[3:7], s[7:10], s[10:13]
        q = q / np.linalg.norm(q)
        R = _rot(q)
        f = forces_at(t)
        key = f.tobytes()
        if key not in thrust:
            thrust[key] = (DIRS * f[:, None]).sum(axis=0), np.cross(POS, DIRS * f[:, None]).sum(axis=0)
        tau_f, tau_m = thrust[key]
        c = R.T @ c_world
        vr = v - c
        nur = np.concatenate([vr, w])
        damp = -(D_L + D_Q * np.abs(nur)) * nur
        force = tau_f + damp[:3] - M_RB * cross(w, v)  # C_RB: m omega x v
        moment = tau_m + damp[3:] - cross(w, I_RB * w)  # C_RB: omega x I omega
        moment -= cross(w, A[3:] * w)  # C_A's rotational part, in both models
        if coriolis:
            force -= cross(w, A[:3] * vr)  # C_A: omega x (A v_r)
            moment -= cross(vr, A[:3] * vr)  # Munk moment v_r x (A v_r)
        else:  # eq. (11)'s assumption: only what the isotropic folded mass brings
            force -= cross(w, A[0] * v)
        # M_A nu_r' = M_A nu' - M_A nu_c', nu_c' = -omega x c for a constant world current
        force += A[:3] * (-cross(w, c)) if coriolis else 0.0
        up = R.T @ np.array([0.0, 0.0, 1.0])
        force += (M_RB * G) * up - (M_RB * G) * up  # neutral: buoyancy = weight
        moment += cross(COB, (M_RB * G) * up)  # righting moment, buoyancy at the COB
        vdot = force / M[:3]
        wdot = moment / M[3:]
        qw, qx, qy, qz = q
        ox, oy, oz = w
        qdot = 0.5 * np.array([-qx * ox - qy * oy - qz * oz, qw * ox + qy * oz - qz * oy,
                               qw * oy - qx * oz + qz * ox, qw * oz + qx * oy - qy * ox])
        return np.concatenate([R @ v, qdot, vdot, wdot])

    return rhs


def test_the_reference_s_cross_product_is_numpy_s_bit_for_bit():
    rng = np.random.default_rng(5)
    for a, b in rng.normal(size=(50, 2, 3)) * [[1.0], [1e3]]:
        assert np.array_equal(_cross(a, b), np.cross(a, b))


def _piecewise(seed, duration, every):
    rng = np.random.default_rng(seed)
    n = int(np.ceil(duration / every)) + 1
    sets = rng.uniform(-120, 120, (n, 5))
    sets[:, 2] = sets[:, 1]  # equal vertical thrusters: no roll torque from them
    return sets, (lambda t: sets[min(int(t // every), n - 1)])


@pytest.mark.skipif(engine() != "c", reason="the C extension is not built here")
def test_c_callback_equals_the_numpy_model_at_random_states():
    rng = np.random.default_rng(3)
    for coriolis in ("full", "paper"):
        scene = build_scene(3, payload=True, coriolis=coriolis)
        m = scene.model
        m.opt.wind[:] = (0.15, -0.1, 0.02)
        d = mujoco.MjData(m)
        for _ in range(5):
            d.qvel[:] = rng.normal(0, 0.4, m.nv)
            for j in range(m.njnt):
                a = m.jnt_qposadr[j]
                q = rng.normal(size=4)
                d.qpos[a + 3: a + 7] = q / np.linalg.norm(q)
            d.qacc_warmstart[:] = rng.normal(0, 0.5, m.nv)
            mujoco.mj_forward(m, d)  # passive forces through the installed callback: none yet
            numpy_force = generalized_force(m, d)
            with Hydrodynamics():
                mujoco.mj_forward(m, d)
                c_force = d.qfrc_passive.copy()
            # qfrc_passive also holds MuJoCo's own passive forces: zero here (no springs, dampers)
            np.testing.assert_allclose(c_force, numpy_force, rtol=1e-10, atol=1e-9)
            assert np.abs(numpy_force).max() > 100.0  # real forces, not zeros


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_hydrodynamics_match_an_independent_fossen_model_in_turning_manoeuvres(seed):
    duration, every = 40.0, 8.0
    _, forces_at = _piecewise(seed, duration, every)
    current = (0.1, -0.05, 0.0)
    scene = build_scene(1, payload=False, coriolis="full")
    rows = []
    with Simulation(scene, current=current) as sim:
        sim.reset()
        for k in range(int(duration / 0.1)):
            sim.set_thrust("leader", forces_at(k * 0.1 + 1e-9))
            sim.step(10)
            st = sim.hull_state("leader")
            rows.append(np.concatenate([st.position[0], st.euler[0], st.linear_velocity[0], st.angular_velocity[0]]))
    got = np.array(rows)
    s0 = np.zeros(13)
    s0[3] = 1.0
    t_eval = np.arange(1, len(rows) + 1) * 0.1
    sol = solve_ivp(fossen_rhs(forces_at, current), (0, duration), s0, method="DOP853", rtol=1e-9, atol=1e-11,
                    t_eval=t_eval, max_step=0.05)
    assert sol.success
    ref = sol.y.T
    assert np.abs(ref[:, 12]).max() > 0.05  # it really turns

    def errors(states):
        yaw = np.unwrap([np.arctan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
                         for q in states[:, 3:7]])
        cols = [(got[:, 0], states[:, 0]), (got[:, 1], states[:, 1]), (got[:, 6], states[:, 7]),
                (got[:, 7], states[:, 8]), (got[:, 11], states[:, 12]), (np.unwrap(got[:, 5]), yaw)]
        return np.array([np.max(np.abs(a - b)) / np.max(np.abs(b)) for a, b in cols])

    scene_err = errors(ref)
    assert np.all(scene_err < 0.01), scene_err  # x, y, u, v, r, psi within 1 % of their peaks
    # without C_A the model is visibly elsewhere from the scene: the check can fail
    plain = solve_ivp(fossen_rhs(forces_at, current, coriolis=False), (0, duration), s0, method="DOP853",
                      rtol=1e-9, atol=1e-11, t_eval=t_eval, max_step=0.05).y.T
    assert errors(plain).max() > 3 * scene_err.max(), (errors(plain), scene_err)


def test_paper_hydrodynamics_follow_eq_11_where_the_yaw_rate_is_near_zero():
    # eq. (11): M nu' = tau - D_L nu - D_Q nu |nu|, planar, M = diag(753, 762, 107.31)
    M = np.array([753.0, 762.0, 107.31])
    dl, dq = np.array([29.0, 41.0, 45.0]), np.array([292.0, 584.0, 100.0])
    tau = np.array([90.0, 60.0, 0.0])  # an oblique leg, no yaw moment
    scene = build_scene(1, payload=False, coriolis="paper")
    # thruster forces for that wrench: eq. (16)'s block built from Table 1 (r x d for the yaw row)
    full = np.vstack([DIRS.T, np.cross(POS, DIRS).T])
    T = full[np.ix_([0, 1, 5], [0, 3, 4])]
    f135 = np.linalg.solve(T, tau)
    forces = np.array([f135[0], 0, 0, f135[1], f135[2]])
    with Simulation(scene) as sim:
        sim.reset()
        sim.set_thrust("leader", forces)
        vel = []
        for _ in range(300):
            sim.step(10)
            vel.append(sim.hull_state("leader").nu[0])
    vel = np.array(vel)
    sol = solve_ivp(lambda t, nu: (tau - dl * nu - dq * nu * np.abs(nu)) / M, (0, 30), np.zeros(3),
                    t_eval=np.arange(1, 301) * 0.1, rtol=1e-10, atol=1e-12)
    assert np.abs(vel[:, 2]).max() < 1e-3  # the yaw rate stays near zero
    for i in (0, 1):
        err = np.max(np.abs(vel[:, i] - sol.y[i])) / np.max(np.abs(sol.y[i]))
        assert err < 0.005, (i, err)


def test_hydrodynamics_leave_a_model_without_lfmujoco_data_alone():
    xml = "<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>"
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qvel[:] = 0.3
    with Hydrodynamics():
        mujoco.mj_step(m, d, 100)
    free = mujoco.MjData(m)
    free.qvel[:] = 0.3
    mujoco.mj_step(m, free, 100)
    np.testing.assert_array_equal(d.qpos, free.qpos)
