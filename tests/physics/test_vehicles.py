"""The vehicle library (lfmujoco/vehicles.py, models/vehicles/): the parameters pinned to
their sources, a bad folder refused naming the file and the key, the BlueROV2 Heavy hull
against an independent Fossen 6-DOF integration, the physics step against each vehicle's
fastest rate, and mixed teams' geometry and lift."""

import dataclasses
import math
import shutil
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lfmujoco.params import MINERVA, WATER
from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation
from lfmujoco.thrusters import thrust_allocation_matrix
from lfmujoco.vehicles import (STEP_ACCURACY_LIMIT, StepWarning, VehicleError, builtin_vehicles, check_timestep,
                               hull_rates, load_vehicle)


@pytest.fixture(scope="module")
def rov():
    return load_vehicle("bluerov2_heavy")


def test_bluerov2_parameters_are_von_benzons(rov):
    # von Benzon et al. (2022), J. Mar. Sci. Eng. 10(12) 1898, parameter table (from Wu 2018)
    assert rov.rigid_mass == 13.5
    assert rov.rigid_inertia == (0.26, 0.23, 0.37)
    assert rov.volume == 0.0134
    assert rov.cob == (0.0, 0.0, 0.01)  # z_b = -0.01 m in NED
    assert rov.added_mass == (6.36, 7.12, 18.68, 0.189, 0.135, 0.222)
    assert rov.linear_damping == (13.7, 0.0, 33.0, 0.0, 0.8, 0.0)
    assert rov.quadratic_damping == (141.0, 217.0, 190.0, 1.19, 0.47, 1.5)
    # Blue Robotics T200 at 16 V: 5.25 kgf forward, 4.1 kgf reverse
    assert rov.forward_limit == pytest.approx(5.25 * 9.80665, abs=0.05)
    assert rov.reverse_limit == pytest.approx(4.1 * 9.80665, abs=0.05)


def test_bluerov2_thrusters_give_von_benzons_matrix(rov):
    T = thrust_allocation_matrix(build_scene(1, payload=False, vehicles=[rov]).model, "leader")
    # von Benzon et al. (2022)'s thruster configuration matrix, NED (x fwd, y stbd, z down)
    c = np.sqrt(0.5)
    K = np.array([[c, c, -c, -c, 0, 0, 0, 0], [-c, c, -c, c, 0, 0, 0, 0], [0, 0, 0, 0, -1, -1, -1, -1],
                  [0, 0, 0, 0, 0.218, 0.218, -0.218, -0.218], [0, 0, 0, 0, 0.12, -0.12, 0.12, -0.12],
                  [-0.1888, 0.1888, 0.1888, -0.1888, 0, 0, 0, 0]])
    ned = np.diag([1, -1, -1, 1, -1, -1]) @ T  # our z-up, y-port rows in NED
    ours = ned  # the same numbering: FR, FL, RR, RL horizontal; FL, RL, FR, RR vertical (NED's port = our +y)
    # the horizontal thrusters' roll and pitch (they sit 0.085 m below the CG) are left out of [vB22]'s matrix
    mask = np.ones_like(K, bool)
    mask[3:5, :4] = False
    np.testing.assert_allclose(ours[mask], K[mask], atol=1e-4)
    np.testing.assert_allclose(np.abs(T[3:5, :4]), 0.085 * c, atol=1e-9)


def test_minervas_folder_agrees_with_params():
    m = load_vehicle("minerva")
    assert m.rigid_mass == MINERVA.rigid_mass and m.rigid_inertia == MINERVA.rigid_inertia
    assert m.added_mass == MINERVA.added_mass and m.linear_damping == MINERVA.linear_damping
    assert m.quadratic_damping == MINERVA.quadratic_damping and m.hull_size == MINERVA.hull_size
    assert m.cob == (0.0, 0.0, MINERVA.cob_above_cog) and m.volume is None
    assert m.forward_limit == MINERVA.thrust_limit
    np.testing.assert_allclose(m.thruster_axes, [t.direction for t in MINERVA.thrusters], atol=1e-8)
    np.testing.assert_allclose(m.thruster_positions, [t.position for t in MINERVA.thrusters], atol=1e-12)
    assert sorted(builtin_vehicles()) == ["bluerov2_heavy", "minerva"]


@pytest.fixture()
def folder(tmp_path):
    src = builtin_vehicles()["bluerov2_heavy"]
    dst = tmp_path / "myrov"
    shutil.copytree(str(src), dst)
    return dst


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


def test_a_missing_parameter_is_named(folder):
    _edit(folder / "vehicle.toml", "quadratic_damping = [141.0", "# quadratic_damping = [141.0")
    with pytest.raises(VehicleError, match=r"vehicle\.toml: missing key hydro\.quadratic_damping"):
        load_vehicle(folder)


def test_a_negative_mass_is_refused(folder):
    _edit(folder / "vehicle.toml", "rigid_mass_kg = 13.5", "rigid_mass_kg = -13.5")
    with pytest.raises(VehicleError, match=r"vehicle\.toml: hydro\.rigid_mass_kg must be a positive mass in kg, "
                                           r"got -13\.5"):
        load_vehicle(folder)


def test_a_thruster_site_that_does_not_exist_is_named(folder):
    _edit(folder / "vehicle.toml", '"thruster8"]', '"thruster9"]')
    with pytest.raises(VehicleError, match=r"vehicle\.toml: thrusters\.sites\[7\] = 'thruster9' is not a site of "
                                           r"vehicle\.xml"):
        load_vehicle(folder)


def test_a_negative_damping_and_an_unknown_key_are_named(folder):
    _edit(folder / "vehicle.toml", "linear_damping = [13.7", "linear_damping = [-13.7")
    with pytest.raises(VehicleError, match=r"linear_damping must be >= 0"):
        load_vehicle(folder)
    _edit(folder / "vehicle.toml", "linear_damping = [-13.7", "linear_damping = [13.7")
    _edit(folder / "vehicle.toml", "[hull]", "[hull]\nsize = 1")
    with pytest.raises(VehicleError, match=r"unknown key hull\.size"):
        load_vehicle(folder)


def test_a_user_folder_flies_without_code(folder, rov):
    _edit(folder / "vehicle.toml", "rigid_mass_kg = 13.5", "rigid_mass_kg = 14.0")
    mine = load_vehicle(folder)
    assert mine.rigid_mass == 14.0 and mine.thruster_axes == rov.thruster_axes
    scene = build_scene(1, payload=False, vehicles=[mine])
    assert scene.model.body("leader/hull").mass[0] == pytest.approx(14.0 + 6.36)


def _skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def _fossen_rhs(v, tau_of_t, water=WATER):
    """Fossen (2011) eq. (6.2)-(6.3), body frame z up, CG at the origin, diagonal M_A, D_L, D_Q:
    M nu_dot + C_RB(nu) nu + C_A(nu) nu + D(nu) nu + g(eta) = tau, with quaternion kinematics."""
    m, I = v.rigid_mass, np.diag(v.rigid_inertia)
    A = np.array(v.added_mass)
    M = np.diag([m, m, m, *v.rigid_inertia]) + np.diag(A)
    Minv = np.linalg.inv(M)
    W, B = m * water.gravity, v.buoyancy(water)
    rb = np.array(v.cob)

    def rhs(t, x):
        p, q, nu = x[:3], x[3:7] / np.linalg.norm(x[3:7]), x[7:]
        w0, w1, w2, w3 = q
        R = np.array([[1 - 2 * (w2**2 + w3**2), 2 * (w1 * w2 - w0 * w3), 2 * (w1 * w3 + w0 * w2)],
                      [2 * (w1 * w2 + w0 * w3), 1 - 2 * (w1**2 + w3**2), 2 * (w2 * w3 - w0 * w1)],
                      [2 * (w1 * w3 - w0 * w2), 2 * (w2 * w3 + w0 * w1), 1 - 2 * (w1**2 + w2**2)]])
        u, om = nu[:3], nu[3:]
        C = np.zeros((6, 6))  # C_RB (CG at the origin) + C_A, Fossen (2011) eq. (6.43), (6.46)
        C[:3, 3:] = -m * _skew(u) - _skew(A[:3] * u)
        C[3:, :3] = -m * _skew(u) - _skew(A[:3] * u)
        C[3:, 3:] = -_skew(I @ om) - _skew(A[3:] * om)
        D = np.diag(v.linear_damping) + np.diag(v.quadratic_damping) * np.abs(nu)
        up = R.T @ np.array([0.0, 0.0, 1.0])
        g = np.concatenate([(B - W) * up, np.cross(rb, B * up)])  # restoring forces, z up
        nu_dot = Minv @ (tau_of_t(t) - C @ nu - D @ nu + g)
        q_dot = 0.5 * np.array([-w1 * om[0] - w2 * om[1] - w3 * om[2], w0 * om[0] + w2 * om[2] - w3 * om[1],
                                w0 * om[1] - w1 * om[2] + w3 * om[0], w0 * om[2] + w1 * om[1] - w2 * om[0]])
        return np.concatenate([R @ u, q_dot, nu_dot])

    return rhs


@pytest.mark.slow
def test_bluerov2_hull_under_random_thrust_is_fossens_within_one_percent(rov):
    scene = build_scene(1, payload=False, vehicles=[rov])
    T = thrust_allocation_matrix(scene.model, "leader")
    rng = np.random.default_rng(4)
    hold, n_seg = 2.0, 10  # s per piecewise-constant thrust, segments
    forces = rng.uniform(-0.5, 0.5, (n_seg, 8)) * np.array([rov.reverse_limit] * 8)
    forces[:, 4:] += (rov.rigid_mass * WATER.gravity - rov.buoyancy()) / 4  # the vertical ones hold it level
    times, states = [0.0], []
    with Simulation(scene) as sim:
        sim.reset({"leader": (0.0, 0.0, 0.0)})
        s = sim.hull_state("leader")
        states.append(np.concatenate([s.position[0], s.quaternion[0], s.linear_velocity[0], s.angular_velocity[0]]))
        for k in range(n_seg):
            sim.apply_thrust({"leader": forces[k]}, hold)
            s = sim.hull_state("leader")
            times.append((k + 1) * hold)
            states.append(np.concatenate([s.position[0], s.quaternion[0], s.linear_velocity[0],
                                          s.angular_velocity[0]]))
    states = np.array(states)
    tau = lambda t: T @ forces[min(int(t // hold), n_seg - 1)]  # noqa: E731
    sol = solve_ivp(_fossen_rhs(rov, tau), (0.0, n_seg * hold), states[0], t_eval=times, max_step=0.01,
                    rtol=1e-9, atol=1e-11)
    ref = sol.y.T
    travelled = np.sum(np.linalg.norm(np.diff(ref[:, :3], axis=0), axis=1))
    pos_err = np.linalg.norm(states[:, :3] - ref[:, :3], axis=1).max()
    vel_scale = np.abs(ref[:, 7:10]).max()
    vel_err = np.abs(states[:, 7:10] - ref[:, 7:10]).max()
    assert travelled > 2.0  # it went somewhere
    assert pos_err < 0.01 * travelled, (pos_err, travelled)
    assert vel_err < 0.01 * vel_scale, (vel_err, vel_scale)



# -- a bad number in a vector, the checks' boundaries (issue 37: planted faults) -------------------
VECTORS = [("hydro", "rigid_inertia_kgm2 = [0.26, 0.23, 0.37]", "rigid_inertia_kgm2 = [0.26, {bad}, 0.37]"),
           ("hydro", "cog_m = [0.0, 0.0, 0.0]", "cog_m = [0.0, {bad}, 0.0]"),
           ("hydro", "cob_m = [0.0, 0.0, 0.01]", "cob_m = [0.0, {bad}, 0.01]"),
           ("hydro", "added_mass = [6.36, 7.12,", "added_mass = [6.36, {bad},"),
           ("hydro", "linear_damping = [13.7, 0.0,", "linear_damping = [13.7, {bad},"),
           ("hydro", "quadratic_damping = [141.0, 217.0,", "quadratic_damping = [141.0, {bad},"),
           ("hull", "size_m = [0.457, 0.575, 0.254]", "size_m = [0.457, {bad}, 0.254]")]


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("section, old, new", VECTORS, ids=[v[1].split(" =")[0] for v in VECTORS])
def test_one_non_finite_entry_among_finite_ones_is_refused_naming_the_key(folder, section, old, new, bad):
    # a check of any entry instead of every entry lets one NaN through among finite numbers
    _edit(folder / "vehicle.toml", old, new.format(bad=bad))
    key = old.split(" =")[0]
    with pytest.raises(VehicleError, match=rf"vehicle\.toml: {section}\.{key} must be finite in every entry, got "):
        load_vehicle(folder)


@pytest.mark.parametrize("old, new, key", [
    ("volume_m3 = 0.0134", "volume_m3 = nan", "hydro.volume_m3"),
    ("forward_limit_N = 51.5", "forward_limit_N = inf", "thrusters.forward_limit_N"),
    ("reverse_limit_N = 40.2", "reverse_limit_N = nan", "thrusters.reverse_limit_N")])
def test_a_non_finite_scalar_is_refused_naming_the_key(folder, old, new, key):
    _edit(folder / "vehicle.toml", old, new)
    with pytest.raises(VehicleError, match=rf"vehicle\.toml: {key} must be a finite number"):
        load_vehicle(folder)


@pytest.mark.parametrize("old, new, refused", [
    ("rigid_inertia_kgm2 = [0.26,", "rigid_inertia_kgm2 = [0.0,", r"hydro\.rigid_inertia_kgm2 must be > 0"),
    ("size_m = [0.457,", "size_m = [0.0,", r"hull\.size_m must be > 0"),
    ("added_mass = [6.36,", "added_mass = [-0.01,", r"hydro\.added_mass must be >= 0"),
    ("added_mass = [6.36,", "added_mass = [0.0,", None),  # a zero entry is allowed where >= 0 is asked
    ("forward_limit_N = 51.5", "forward_limit_N = 0.0", r"thrusters\.forward_limit_N must be > 0"),
    ("volume_m3 = 0.0134", "volume_m3 = 0.0134\nneutral = true", r"give hydro\.volume_m3 .* or hydro\.neutral"),
    ("volume_m3 = 0.0134", "", r"give hydro\.volume_m3 .* or hydro\.neutral")])
def test_each_check_refuses_on_its_own_side_of_its_boundary(folder, old, new, refused):
    # an inverted check (or a strict one made lax) moves a boundary; the built-in vehicles load
    # with BlueROV2's zero linear damping in sway, roll and yaw, so >= 0 must let 0 through
    _edit(folder / "vehicle.toml", old, new)
    if refused is None:
        assert load_vehicle(folder).added_mass[0] == 0.0
        return
    with pytest.raises(VehicleError, match=refused):
        load_vehicle(folder)


# -- the physics step against the vehicle's fastest rate (issue 37) -------------------------------
def test_the_fastest_rates_are_the_damping_at_the_top_speed_over_the_mass(rov):
    # by hand from von Benzon et al. (2022)'s table, each axis with every thruster helping:
    # surge: 2 forward (51.5 N) and 2 reverse (40.2 N) at 45 deg, 129.67 N; 13.7 u + 141 u^2 = 129.67 at
    # u = 0.9116 m/s; (13.7 + 2 x 141 x 0.9116) / (13.5 + 6.36) = 13.63 1/s
    # roll: the vertical four at +-0.218 m and the horizontal four 0.085 m below the CG at 45 deg,
    # (0.218 + 0.0601) x (2 x 51.5 + 2 x 40.2) = 51.0 N m; 1.19 p^2 = 51.0 at p = 6.547 rad/s;
    # 2 x 1.19 x 6.547 / (0.26 + 0.189) = 34.70 1/s, the fastest
    r = hull_rates(rov)
    assert r.wrench[0] == pytest.approx(2 * math.sqrt(0.5) * (51.5 + 40.2), rel=1e-4)
    assert r.top_speed[0] == pytest.approx(0.9116, abs=1e-4) and r.damping[0] == pytest.approx(13.63, abs=0.01)
    assert r.top_speed[1] == pytest.approx(0.77, abs=0.005)  # docs/vehicles.md's top sway speed
    assert r.wrench[3] == pytest.approx(51.0, abs=0.05) and r.top_speed[3] == pytest.approx(6.547, abs=0.002)
    assert r.fastest[1] == "roll" and r.fastest[0] == pytest.approx(34.70, abs=0.01)
    # Minerva: its hydrostatic pitch, sqrt(B z_BG / (I_y + M_q)) = sqrt(460 x 9.807 x 0.27 / 156.02) = 2.794 rad/s
    rate, axis = hull_rates(MINERVA).fastest
    assert axis == "pitch" and rate == pytest.approx(2.794, abs=0.001)
    assert rate * 0.01 < STEP_ACCURACY_LIMIT < 34.70 * 0.01


def test_a_bluerov2_at_10_ms_is_warned_and_minerva_and_the_scenarios_steps_pass(rov):
    with pytest.warns(StepWarning, match=r"timestep = 0\.01 s is too coarse for hull 'leader' \(bluerov2_heavy\): "
                                         r"its fastest rate is 34\.7 1/s \(roll.*rate x timestep = 0\.347 > 0\.08, .*"
                                         r"drift more than 1 %.*use timestep <= 0\.00231 s, e\.g\. 0\.002 s"):
        build_scene(1, payload=False, vehicles=[rov], timestep=0.01, control_period=0.05)
    from lfmujoco.scenario import SCENARIO_DIR, load_scenario
    from lfmujoco.scene import scene_for
    from lfmujoco.team import hull_vehicles

    with warnings.catch_warnings():
        warnings.simplefilter("error", StepWarning)
        build_scene(1, payload=False, vehicles=[rov], timestep=0.002, control_period=0.05)
        build_scene(2)  # Minerva at the default 10 ms: 2.794 x 0.01 = 0.028
        scene_for(load_scenario("bluerov-trio"))  # the scenario's step reaches the guard
        names = sorted(p.name[:-5] for p in SCENARIO_DIR.iterdir() if p.name.endswith(".toml"))
        assert len(names) > 10 and "bluerov-trio" in names
        for name in names:  # every built-in scenario, every variant
            for sc in load_scenario(name).variants():
                v = hull_vehicles(sc) or (None,)
                hulls = [(str(i), dataclasses.replace(MINERVA, thrust_limit=sc.thrust_limit) if h is None else h)
                         for i, h in enumerate(v)]
                check_timestep(hulls, sc.timestep, sc.control_period, reverse_fraction=sc.thrusters.reverse_fraction)


def test_a_step_past_the_stability_limit_is_refused_naming_timestep(folder):
    # a hull 100 x lighter in roll, pitch and yaw: its roll damping rate is 3470 1/s, and explicit
    # damping (MuJoCo's passive forces are outside its implicit step) flips the sign of the
    # velocity in every step where rate x timestep > 1
    _edit(folder / "vehicle.toml", 'name = "bluerov2_heavy"', 'name = "tinyrov"')
    _edit(folder / "vehicle.toml", "[0.26, 0.23, 0.37]", "[0.0026, 0.0023, 0.0037]")
    _edit(folder / "vehicle.toml", "0.189, 0.135, 0.222]", "0.00189, 0.00135, 0.00222]")
    tiny = load_vehicle(folder)
    with pytest.raises(ValueError, match=r"timestep = 0\.001 s is too coarse for hull 'leader' \(tinyrov\): its "
                                         r"fastest rate is 3470\.\d 1/s \(roll.*> 1: the hydrodynamic damping "
                                         r"overshoots within one step; use timestep <= 2\.31e-05 s"):
        build_scene(1, payload=False, vehicles=[tiny], timestep=0.001)
    with pytest.warns(StepWarning, match=r"timestep = 0\.0001 s .*\(tinyrov\)"):  # past 1 % only: warned
        build_scene(1, payload=False, vehicles=[tiny], timestep=1e-4)


def _thrust_profile(rov, seed, n_seg, amplitude=0.95):
    """(n_seg, 8) piecewise-constant thrusts, N: each uniform in +-amplitude x the reverse
    limit, the vertical four also holding the hull's net weight."""
    rng = np.random.default_rng(seed)
    forces = rng.uniform(-amplitude, amplitude, (n_seg, 8)) * rov.reverse_limit
    forces[:, 4:] += (rov.rigid_mass * WATER.gravity - rov.buoyancy()) / 4
    return forces


def _scene_velocities(rov, forces, hold, every, timestep):
    """(n, 6) body velocities of the MuJoCo hull every ``every`` s, each thrust held ``hold`` s."""
    scene = build_scene(1, payload=False, vehicles=[rov], timestep=timestep, control_period=every)
    out = []
    with Simulation(scene) as sim:
        sim.reset({"leader": (0.0, 0.0, 0.0)})
        for f in forces:
            sim.set_thrust("leader", f)
            for _ in range(round(hold / every)):
                sim.step(round(every / timestep))
                s = sim.hull_state("leader")
                out.append(np.concatenate([s.linear_velocity[0], s.angular_velocity[0]]))
    return np.array(out)


def _fossen_velocities(rov, T, forces, hold, every):
    """The same of the DOP853 integration of :func:`_fossen_rhs`, segment by segment (the
    thrust jumps between them)."""
    x = np.zeros(13)
    x[3] = 1.0
    out = []
    for k, f in enumerate(forces):
        tau = T @ f
        ts = k * hold + every * np.arange(1, round(hold / every) + 1)
        sol = solve_ivp(_fossen_rhs(rov, lambda t: tau), (k * hold, (k + 1) * hold), x, method="DOP853",
                        t_eval=ts, rtol=1e-10, atol=1e-12)
        out.append(sol.y[7:].T)
        x = sol.y[:, -1]
    return np.concatenate(out)


def _drift(got, ref):
    """The largest velocity error as a fraction of the reference's peak: linear and angular
    each (m/s, rad/s), the worse of the two."""
    return max(np.abs(got[:, s] - ref[:, s]).max() / np.abs(ref[:, s]).max() for s in (slice(0, 3), slice(3, 6)))


@pytest.mark.slow
def test_at_the_scenarios_step_a_bluerov2_is_within_one_percent_of_fossens_and_at_10_ms_it_is_not(rov):
    # issue 37: at 10 ms the velocities drifted 2-4 % from an exact integration (docs/vehicles.md,
    # "The timestep"); every term is right, the fault is the step. Profile 1 of 20 s is the worst of
    # the 12 measured: 0.80 % at 2 ms, 4.26 % at 10 ms (3 s here)
    from lfmujoco.scenario import load_scenario

    step = load_scenario("bluerov-trio").timestep
    assert load_scenario("mixed-team").timestep == step and load_scenario("bluerov-trio").substeps * step == 0.05
    forces = _thrust_profile(rov, 1, 10)
    T = thrust_allocation_matrix(build_scene(1, payload=False, vehicles=[rov], timestep=step).model, "leader")
    ref = _fossen_velocities(rov, T, forces, 2.0, 0.1)
    assert np.abs(ref[:, :3]).max() > 0.4 and np.abs(ref[:, 3:]).max() > 3.0  # it moves: 0.4 m/s, 3 rad/s
    fine = _drift(_scene_velocities(rov, forces, 2.0, 0.1, step), ref)
    with pytest.warns(StepWarning):
        coarse = _drift(_scene_velocities(rov, forces, 2.0, 0.1, 0.01), ref)
    assert fine <= 0.01, fine
    assert coarse > 0.03, coarse  # the check can fail: at 10 ms it is 5 x the drift
