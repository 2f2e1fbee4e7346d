"""The waves' forces on the hydrodynamic bodies (issue 33, "The force"): lfmujoco/_hydro.c against
its NumPy reference (lfmujoco.hydro.generalized_force), both against linear wave kinematics
written out here from the textbook (cosh and sinh as printed, DNV-RP-C205 Sec. 3.2 / Faltinsen
1990 Ch. 2, not the overflow-free form the code uses), the Morison closed form for a pinned
body, nothing changed without waves, and the userdata layout's errors.

The wave table is ``lfmujoco.waves.WaveField.table()``'s: rows (a, omega, k, cos b, sin b,
phase); one test compares the C's kinematics with ``WaveField.velocity`` and ``acceleration``.
"""

import math

import numpy as np
import pytest

from lfmujoco import waves
from lfmujoco._mujoco import mujoco
from lfmujoco.hydro import Hydrodynamics, engine, generalized_force, hydro_bodies, wave_block, wave_kinematics
from lfmujoco.scene import (CURRENT_MAGIC, HYDRO_USER, WAVE_MAGIC, build_scene, wave_components_of,
                            wave_userdata_offset, wave_userdata_size)
from lfmujoco.sim import Simulation

G = 9.807  # m/s^2, the scene's water (lfmujoco.params.WATER)


# -- the reference: linear (Airy) waves, written out as the textbook prints them ----------------------
def _dispersion(omega, h, g=G):
    """k of omega^2 = g k tanh(k h), by bisection (independent of any solver in lfmujoco)."""
    lo, hi = np.full_like(omega, 1e-9), np.full_like(omega, 50.0)
    for _ in range(200):
        mid = (lo + hi) / 2
        big = g * mid * np.tanh(mid * h) > omega ** 2
        hi, lo = np.where(big, mid, hi), np.where(big, lo, mid)
    return (lo + hi) / 2


def _airy(table, h, zs, p, t):
    """Velocity and local acceleration (world) of the waves at one point p (3,) at time t:
    eta = a cos(theta), u_h = omega a cosh(k(zeta + h)) / sinh(k h) cos(theta) along the heading,
    w = omega a sinh(k(zeta + h)) / sinh(k h) sin(theta), and their time derivatives
    (Faltinsen 1990, Table 2.1; DNV-RP-C205 Sec. 3.2.2: section numbers not checked here)."""
    u, acc = np.zeros(3), np.zeros(3)
    for a, om, k, cb, sb, ph in table:
        theta = k * (p[0] * cb + p[1] * sb) - om * t + ph
        zeta = p[2] - zs
        fc = math.cosh(k * (zeta + h)) / math.sinh(k * h)
        fs = math.sinh(k * (zeta + h)) / math.sinh(k * h)
        u += om * a * np.array([fc * math.cos(theta) * cb, fc * math.cos(theta) * sb, fs * math.sin(theta)])
        acc += om ** 2 * a * np.array([fc * math.sin(theta) * cb, fc * math.sin(theta) * sb, -fs * math.cos(theta)])
    return u, acc


def _table(rng, n, h=40.0, spread=math.pi):
    """n random components at finite depth h: (n, 6) rows (a, omega, k, cos b, sin b, phase)."""
    omega = rng.uniform(0.4, 2.4, n)
    b = rng.uniform(-spread, spread, n)
    return np.column_stack([rng.uniform(0.05, 0.8, n), omega, _dispersion(omega, h), np.cos(b), np.sin(b),
                            rng.uniform(0, 2 * math.pi, n)])


def _write(m, d, table, h, zs, n=None):
    off = wave_userdata_offset(m.nbody)
    d.userdata[off: off + 4] = [WAVE_MAGIC, len(table) if n is None else n, h, zs]
    d.userdata[off + 4: off + 4 + table.size] = table.ravel()


def _random_state(m, d, rng, t):
    """A random pose of every free body near its home, random velocities and last accelerations."""
    d.qpos[:] = m.qpos0
    for j in range(m.njnt):
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            adr = m.jnt_qposadr[j]
            d.qpos[adr: adr + 3] += rng.normal(0, 0.5, 3)
            q = rng.normal(size=4)
            d.qpos[adr + 3: adr + 7] = q / np.linalg.norm(q)
    d.qvel[:] = rng.normal(0, 0.4, m.nv)
    d.qacc_warmstart[:] = rng.normal(0, 0.3, m.nv)
    d.time = t


def _c_force(m, d):
    with Hydrodynamics():
        mujoco.mj_forward(m, d)
    return d.qfrc_passive.copy()


def test_the_compiled_callback_is_the_engine():
    assert engine() == "c"  # otherwise the C tests below compare NumPy with itself


# -- the kinematics --------------------------------------------------------------------------------
def test_numpy_kinematics_equal_the_textbook_form_and_acceleration_is_the_time_derivative():
    rng = np.random.default_rng(3)
    h, zs = 40.0, 20.0
    table = _table(rng, 12, h)
    points = np.array([[0.0, 0.0, 0.0], [3.0, -2.0, -12.0], [-7.0, 4.0, 19.5], [1.0, 1.0, -19.9]])
    for t in (0.0, 13.7, 1234.5):
        u, a = wave_kinematics(table, h, zs, points, t)
        for i, p in enumerate(points):
            ur, ar = _airy(table, h, zs, p, t)
            np.testing.assert_allclose(u[i], ur, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(a[i], ar, rtol=1e-12, atol=1e-14)
        dt = 1e-5
        du = (wave_kinematics(table, h, zs, points, t + dt)[0] - wave_kinematics(table, h, zs, points, t - dt)[0])
        np.testing.assert_allclose(du / (2 * dt), a, rtol=0, atol=1e-8)
    assert np.abs(u).max() > 0.05


def test_deep_water_depth_factors_stay_finite_up_to_kh_1000():
    # k h = 1e3 (k = 10 rad/m, h = 100 m): cosh and sinh overflow near k h = 710; the written-out
    # factors reduce to e^{k zeta} there
    table = np.array([[0.2, math.sqrt(G * 10.0), 10.0, 1.0, 0.0, 0.3]])
    zs = 5.0
    # at the surface, 0.5 m down, 1 m above the seabed
    points = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 4.5], [0.0, 0.0, -94.0]])
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # underflow to 0 is the right answer
        u, a = wave_kinematics(table, 100.0, zs, points, 2.0)
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(a))
    om, theta = table[0, 1], 0.3 - table[0, 1] * 2.0
    decay = np.exp(10.0 * (points[:, 2] - zs))
    np.testing.assert_allclose(u[:, 0], om * 0.2 * decay * math.cos(theta), rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(u[:, 2], om * 0.2 * decay * math.sin(theta), rtol=1e-12, atol=1e-300)
    # infinite depth (lfmujoco.waves allows it): the same deep-water limit
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        deep = wave_kinematics(table, np.inf, zs, points, 2.0)
    np.testing.assert_allclose(deep[0], u, rtol=1e-15, atol=1e-300)
    np.testing.assert_allclose(deep[1], a, rtol=1e-15, atol=1e-300)
    # and the C, with a hull 0.5 m below that surface, at k h = 1e3 and at infinite depth
    scene = build_scene(1, payload=False, wave_components=1)
    m = scene.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    d.time = 2.0
    forces = []
    for h in (100.0, np.inf):
        _write(m, d, table, h, float(m.qpos0[2]) + 0.5)
        forces.append(_c_force(m, d))
        assert np.all(np.isfinite(forces[-1]))
        np.testing.assert_allclose(forces[-1], generalized_force(m, d), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(forces[0], forces[1], rtol=1e-14, atol=1e-9)


def test_the_c_kinematics_equal_lfmujoco_waves():
    rng = np.random.default_rng(5)
    h, zs = 40.0, 20.0
    t = _table(rng, 8, h)
    field = waves.WaveField(amplitude=t[:, 0], omega=t[:, 1], k=t[:, 2], heading=np.arctan2(t[:, 4], t[:, 3]),
                            phase=t[:, 5], water_depth=h, surface_z=zs, g=G)
    np.testing.assert_allclose(field.table(), t, rtol=1e-15, atol=1e-15)
    points = np.array([[0.0, 0.0, 0.0], [3.0, -2.0, -12.0]])
    u, a = wave_kinematics(field.table(), h, zs, points, 7.5)
    np.testing.assert_allclose(field.velocity(points, 7.5), u, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(field.acceleration(points, 7.5), a, rtol=1e-12, atol=1e-14)


# -- C against NumPy ---------------------------------------------------------------------------------
@pytest.mark.parametrize("hulls, coriolis", [(2, "full"), (3, "paper"), (4, "full")])
@pytest.mark.parametrize("per_body", [False, True])
def test_c_callback_equals_numpy_with_waves(hulls, coriolis, per_body):
    """<= 1e-12 relative, on random states and times, with a payload and several hulls, with and
    without a per-body current; the waves' own share of the force is compared too."""
    n = 16
    scene = build_scene(hulls, payload=True, coriolis=coriolis, wave_components=n)
    m = scene.model
    m.opt.wind[:] = (0.15, -0.1, 0.03)
    rng = np.random.default_rng(hulls + 10 * per_body)
    d = mujoco.MjData(m)
    bodies = hydro_bodies(m)
    assert len(bodies) == hulls + 1
    for t in (0.0, 7.31, 912.6):
        _random_state(m, d, rng, t)
        d.userdata[:] = 0.0
        if per_body:
            d.userdata[0] = CURRENT_MAGIC
            d.userdata[1: 1 + 3 * m.nbody] = rng.normal(0, 0.2, 3 * m.nbody)
        without = _c_force(m, d)
        _write(m, d, _table(rng, n), 40.0, float(rng.uniform(5, 30)))
        assert wave_block(m, d) is not None
        warm = d.qacc_warmstart.copy()
        c = _c_force(m, d)
        np.testing.assert_array_equal(d.qacc_warmstart, warm)
        py = generalized_force(m, d)
        np.testing.assert_allclose(c, py, rtol=0, atol=1e-12 * np.abs(py).max())
        wave_c, wave_py = c - without, py - without
        assert np.abs(wave_py).max() > 1.0  # the waves push: a real share, not zeros
        np.testing.assert_allclose(wave_c, wave_py, rtol=0, atol=1e-12 * np.abs(wave_py).max())


def test_the_waves_are_taken_at_each_body_s_centre_of_mass():
    # the payload's COM is 0.1 m below its frame's origin: the C must match the COM's waves
    scene = build_scene(1, payload=True, wave_components=1)
    m = scene.model
    pay = m.body("payload/container").id
    assert np.linalg.norm(m.body_ipos[pay]) > 0.05
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    d.time = 1.0
    k = 2.0  # a short wave (k h large): the field changes quickly with depth
    wave = np.array([[0.5, math.sqrt(G * k), k, 1.0, 0.0, 0.0]])
    mujoco.mj_kinematics(m, d)
    zs = float(d.xipos[pay, 2]) + 1.0
    _write(m, d, wave, 200.0, zs)
    c = _c_force(m, d)
    dof = m.jnt_dofadr[m.body_jntadr[m.body_rootid[pay]]]
    u = m.body_user[pay]
    rho_v, ax = u[HYDRO_USER["buoyancy"]] / G, u[HYDRO_USER["added_mass"]][0]
    lin, quad = u[HYDRO_USER["linear_damping"]][0], u[HYDRO_USER["quadratic_damping"]][0]
    R = d.xmat[pay].reshape(3, 3)
    assert np.allclose(R, np.eye(3))

    def fx(p):
        uw, aw = _airy(wave, 200.0, zs, p, 1.0)
        return (rho_v + ax) * aw[0] + (lin + quad * abs(uw[0])) * uw[0]

    at_com, at_origin = fx(d.xipos[pay]), fx(d.xpos[pay])
    assert abs(at_com - at_origin) > 0.1 * abs(at_com)  # the two points are told apart
    assert c[dof] == pytest.approx(at_com, rel=1e-9)


# -- the Morison closed form -----------------------------------------------------------------------
@pytest.mark.parametrize("body, heading_deg", [("leader/hull", 0.0), ("leader/hull", 30.0),
                                               ("payload/container", 0.0)])
def test_a_pinned_body_in_a_regular_wave_feels_the_morison_force(body, heading_deg):
    """A body held still (qvel = 0 and last acceleration 0, level): over one period of a regular
    wave (H 2 m, T 8 s, at 20 m depth in 40 m of water), its horizontal force along the wave equals
    (rho V + A_x) a_w + (D_L + D_Q |u_w|) u_w, the inertia and drag terms of the Morison equation
    (Morison et al. 1950) with the body's damping law on the relative velocity -u_w, within 1 %
    of the peak; its vertical force is buoyancy plus the same two terms on w."""
    scene = build_scene(1, payload=True, wave_components=1)
    m = scene.model
    b = m.body(body).id
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    assert np.allclose(d.xmat[b].reshape(3, 3), np.eye(3))
    h, omega = 40.0, 2 * math.pi / 8.0
    zs = float(d.xipos[b, 2]) + 20.0
    k = float(_dispersion(np.array([omega]), h)[0])
    beta = math.radians(heading_deg)
    table = np.array([[1.0, omega, k, math.cos(beta), math.sin(beta), 0.7]])
    u = m.body_user[b]
    rho_v = u[HYDRO_USER["buoyancy"]] / G
    A = u[HYDRO_USER["added_mass"]]
    dl, dq = u[HYDRO_USER["linear_damping"]], u[HYDRO_USER["quadratic_damping"]]
    dof = m.jnt_dofadr[m.body_jntadr[m.body_rootid[b]]]
    got, want, got_z, want_z = [], [], [], []
    for t in np.linspace(0.0, 8.0, 41):
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.time = t
        _write(m, d, table, h, zs)
        f = _c_force(m, d)
        uw, aw = _airy(table, h, zs, d.xipos[b], t)
        along = np.array([math.cos(beta), math.sin(beta)])
        # body axes = world axes (level): x and y take A_u and A_v, and their damping
        fx = (rho_v + A[0]) * aw[0] + (dl[0] + dq[0] * abs(uw[0])) * uw[0]
        fy = (rho_v + A[1]) * aw[1] + (dl[1] + dq[1] * abs(uw[1])) * uw[1]
        got.append(f[dof: dof + 2] @ along)
        want.append(np.array([fx, fy]) @ along)
        got_z.append(f[dof + 2])
        want_z.append(u[HYDRO_USER["buoyancy"]] + (m.body_mass[b] - u[HYDRO_USER["dry_mass"]]) * G
                      + (rho_v + A[2]) * aw[2] + (dl[2] + dq[2] * abs(uw[2])) * uw[2])
    got, want = np.array(got), np.array(want)
    peak = np.abs(want).max()
    assert peak > 20.0  # N: the wave reaches the body at 20 m
    assert np.abs(got - want).max() <= 0.01 * peak
    np.testing.assert_allclose(got_z, want_z, rtol=0, atol=0.01 * np.abs(np.array(want_z) - want_z[0]).max() + 1e-6)
    # the inertia term leads the velocity by a quarter period: the force is not the drag alone
    drag_only = [(dl[0] + dq[0] * abs(_airy(table, h, zs, d.xipos[b], t)[0][0])) *
                 _airy(table, h, zs, d.xipos[b], t)[0][0] for t in np.linspace(0.0, 8.0, 41)]
    if heading_deg == 0.0:
        assert np.abs(got - np.array(drag_only)).max() > 0.2 * peak


# -- nothing changes without waves ---------------------------------------------------------------
def test_room_for_waves_without_the_magic_and_a_zero_amplitude_block_change_nothing():
    """The same forces, bit for bit: a scene without room, one with room but its magic unset, and
    one with a block of zero-amplitude components; with and without a per-body current."""
    plain = build_scene(2, payload=True, current_per_body=True).model
    roomy = build_scene(2, payload=True, wave_components=8).model
    assert roomy.nuserdata == wave_userdata_size(roomy.nbody, 8) and wave_components_of(plain) == 0
    rng = np.random.default_rng(11)
    for per_body in (False, True):
        for m in (plain, roomy):
            m.opt.wind[:] = (0.2, 0.05, -0.01)
        dp, dr = mujoco.MjData(plain), mujoco.MjData(roomy)
        _random_state(plain, dp, rng, 3.3)
        for name in ("qpos", "qvel", "qacc_warmstart"):
            getattr(dr, name)[:] = getattr(dp, name)
        dr.time = dp.time
        if per_body:
            cur = rng.normal(0, 0.2, 3 * plain.nbody)
            for d in (dp, dr):
                d.userdata[0] = CURRENT_MAGIC
                d.userdata[1: 1 + 3 * plain.nbody] = cur
        expected = _c_force(plain, dp)
        np.testing.assert_array_equal(_c_force(roomy, dr), expected)
        np.testing.assert_array_equal(generalized_force(roomy, dr), generalized_force(plain, dp))
        zero = _table(rng, 8)
        zero[:, 0] = 0.0
        _write(roomy, dr, zero, 40.0, 20.0)
        np.testing.assert_array_equal(_c_force(roomy, dr), expected)
        np.testing.assert_array_equal(generalized_force(roomy, dr), generalized_force(plain, dp))
        # a real field whose magic is then cleared (set_waves(None)) is off, though its rows remain
        _write(roomy, dr, _table(rng, 8), 40.0, 20.0)
        assert np.abs(_c_force(roomy, dr) - expected).max() > 1.0
        dr.userdata[wave_userdata_offset(roomy.nbody)] = 0.0
        np.testing.assert_array_equal(_c_force(roomy, dr), expected)
        np.testing.assert_array_equal(generalized_force(roomy, dr), generalized_force(plain, dp))


def test_a_run_with_room_for_waves_but_none_set_is_bit_identical_to_today_s():
    def run(scene, zero_waves):
        with Simulation(scene, 2, current=(0.2, 0.0, 0.0)) as sim:
            sim.reset(depth=1.0)
            if zero_waves:
                t = _table(np.random.default_rng(0), 4)
                t[:, 0] = 0.0
                sim.set_waves(t, 40.0, 21.0)
            sim.set_thrust(None, np.full((2, 2, 5), 30.0))
            sim.step(200)
            return sim.data(0).qpos.copy(), sim.data(1).qvel.copy()

    base = run(build_scene(2, payload=True), False)
    for zero in (False, True):
        got = run(build_scene(2, payload=True, wave_components=4), zero)
        np.testing.assert_array_equal(got[0], base[0])
        np.testing.assert_array_equal(got[1], base[1])


# -- Simulation.set_waves --------------------------------------------------------------------------
def test_set_waves_writes_each_run_s_field_and_the_batch_steps_it_as_numpy_does():
    scene = build_scene(2, payload=True, wave_components=6)
    rng = np.random.default_rng(2)
    tables = np.array([_table(rng, 6), _table(rng, 6)])
    with Simulation(scene, 2, current=(0.1, 0.0, 0.0)) as sim:
        sim.reset(depth=np.array([0.0, 2.0]))
        sim.set_waves(tables, np.array([40.0, 60.0]), np.array([20.0, 25.0]))
        sim.set_thrust(None, np.full((2, 2, 5), 20.0))
        sim.step(150)
        for r in range(2):
            d = sim.data(r)
            rows, h, zs = wave_block(sim.model, d)
            np.testing.assert_array_equal(rows, tables[r])
            assert (h, zs) == ((40.0, 20.0), (60.0, 25.0))[r]
            m = sim.model_of(r)
            c = _c_force(m, d)
            np.testing.assert_allclose(c, generalized_force(m, d), rtol=0, atol=1e-12 * np.abs(c).max())
        coms = sim.hydro_body_coms()
        assert coms.shape == (2, 3, 3)
        np.testing.assert_array_equal(coms[1], sim.data(1).xipos[hydro_bodies(sim.model)])
        # the runs moved differently: each felt its own waves
        assert np.abs(sim.qpos("payload")[0, :2] - sim.qpos("payload")[1, :2]).max() > 1e-4
        sim.set_waves(None, runs=np.array([True, False]))
        assert wave_block(sim.model, sim.data(0)) is None and wave_block(sim.model, sim.data(1)) is not None
        # a reset clears userdata (mj_resetData): the runs it restarts need set_waves again
        sim.set_waves(tables, 40.0, 20.0)
        sim.reset(runs=np.array([False, True]))
        assert wave_block(sim.model, sim.data(0)) is not None and wave_block(sim.model, sim.data(1)) is None


def test_the_python_fallback_steps_the_waves_as_the_c_does():
    scene = build_scene(1, payload=True, wave_components=5)
    table = _table(np.random.default_rng(4), 5)

    def run(python):
        with Hydrodynamics(python=python), Simulation(scene, current=(0.05, 0.0, 0.0)) as sim:
            sim.reset()
            sim.set_waves(table, 40.0, 12.0)
            sim.set_thrust("leader", np.full(5, 10.0))
            sim.step(200)
            return sim.data(0).qpos.copy()

    c, py = run(False), run(True)
    np.testing.assert_allclose(py, c, rtol=0, atol=1e-9)
    still = build_scene(1, payload=True)
    with Simulation(still, current=(0.05, 0.0, 0.0)) as sim:
        sim.reset()
        sim.set_thrust("leader", np.full(5, 10.0))
        sim.step(200)
        assert np.abs(sim.data(0).qpos - c).max() > 1e-3  # the waves moved the bodies


# -- the layout's errors ---------------------------------------------------------------------------
def test_set_waves_rejects_a_scene_without_room_and_tables_of_the_wrong_shape_or_values():
    table = _table(np.random.default_rng(6), 4)
    with Simulation(build_scene(1, payload=False), 2) as sim:
        with pytest.raises(ValueError, match="wave_components"):
            sim.set_waves(table, 40.0, 20.0)
    with Simulation(build_scene(1, payload=False, current_per_body=True), 2) as sim:
        with pytest.raises(ValueError, match="wave_components"):
            sim.set_waves(table, 40.0, 20.0)
    with Simulation(build_scene(1, payload=False, wave_components=4), 2) as sim:
        sim.reset()
        with pytest.raises(ValueError, match=r"4 wave components: \(4, 6\) or \(2, 4, 6\), got \(3, 6\)"):
            sim.set_waves(table[:3], 40.0, 20.0)
        with pytest.raises(ValueError, match=r"got \(3, 4, 6\)"):
            sim.set_waves(np.array([table] * 3), 40.0, 20.0)
        with pytest.raises(ValueError, match="water_depth and surface_z"):
            sim.set_waves(table)
        for col, value, needle in ((0, -0.1, r"column 0 \(amplitude a\) must be >= 0"),
                                   (1, 0.0, r"column 1 \(omega\) must be > 0"),
                                   (2, -1.0, r"column 2 \(k\) must be > 0"),
                                   (3, 0.5, r"\(cos b, sin b\) must be a unit vector"),
                                   (5, np.nan, r"column 5 \(phase\) must be finite")):
            bad = table.copy()
            bad[1, col] = value
            with pytest.raises(ValueError, match=needle):
                sim.set_waves(bad, 40.0, 20.0)
        for depth in (0.0, np.nan, -np.inf):
            with pytest.raises(ValueError, match=r"water_depth must be > 0 \(inf: deep water\)"):
                sim.set_waves(table, depth, 20.0)
        with pytest.raises(ValueError, match="surface_z must be finite"):
            sim.set_waves(table, 40.0, np.array([20.0, np.inf]))
        with pytest.raises(ValueError, match="runs must be a mask"):
            sim.set_waves(table, 40.0, 20.0, runs=[True])
        assert wave_block(sim.model, sim.data(0)) is None  # nothing written by a refused call


def test_the_layout_s_sizes_and_a_block_that_does_not_fit_give_clear_errors():
    with pytest.raises(ValueError, match="n_components must be >= 1"):
        wave_userdata_size(7, 0)
    with pytest.raises(ValueError, match="wave_components"):
        build_scene(1, payload=False, wave_components=-1)
    with pytest.raises(TypeError, match="wave_components"):
        build_scene(1, payload=False, wave_components=2.5)
    odd = mujoco.MjModel.from_xml_string(
        '<mujoco><size nuserdata="12"/><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ValueError, match="nuserdata = 12 is not a wave block's size for 2 bodies"):
        wave_components_of(odd)
    scene = build_scene(2, payload=True, wave_components=3)
    m = scene.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    table = _table(np.random.default_rng(8), 3)
    for n in (4, 2.5, -1):  # a count past the room, not whole, negative
        d = mujoco.MjData(m)
        d.qpos[:] = m.qpos0
        _write(m, d, table, 40.0, 20.0, n=n)
        with pytest.raises(ValueError, match=f"component count is {float(n)!r}; the model has room for 3"):
            generalized_force(m, d)
        # the C never reads past the room nor drops the waves silently: NaN forces, which MuJoCo's
        # bad-acceleration check turns into its warning and a reset (the run's divergence, lfmujoco.sim)
        f = _c_force(m, d)
        assert np.isnan(f[m.jnt_dofadr[m.body_jntadr[m.body_rootid[hydro_bodies(m)]]]]).all()
        assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
        with Hydrodynamics():
            mujoco.mj_step(m, d)
        assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 1


# -- the cost figure (lfmujoco.bench --waves) ------------------------------------------------------
def test_the_bench_times_the_same_physics_with_and_without_waves():
    from lfmujoco.bench import wave_cost
    from lfmujoco.scenario import load_scenario

    out = wave_cost(load_scenario("current"), components=8, steps=20, repeats=1)
    for what in ("physics", "periods"):
        assert out["moved_m"][what] > 1e-7  # the waves were on in the timed runs
        assert out[what]["none_s"] > 0 and out[what]["waves_s"] > 0
        assert out[what]["ratio"] == pytest.approx(out[what]["waves_s"] / out[what]["none_s"])


def test_hydro_body_coms_are_the_same_through_the_python_fallback():
    scene = build_scene(1, payload=True, wave_components=2)
    out = []
    for python in (False, True):
        with Hydrodynamics(python=python), Simulation(scene, 2) as sim:
            sim.reset(depth=np.array([0.0, 1.5]))
            out.append(sim.hydro_body_coms())
    np.testing.assert_array_equal(out[0], out[1])
    assert out[0][1, 0, 2] == pytest.approx(out[0][0, 0, 2] - 1.5)  # each run's own
