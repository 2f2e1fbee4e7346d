"""One hull against the paper's eq. (11) and against closed forms; hydrostatics,
current, and the callback's isolation between simulations."""

import math

import mujoco
import numpy as np
import pytest

from lfmujoco.controllers.allocation import ThrustAllocator
from lfmujoco.allocation import thrust_allocation_matrix
from lfmujoco.hydro import Hydrodynamics, installed_models
from lfmujoco.params import MINERVA
from lfmujoco.reference import PlanarReference, terminal_velocity
from lfmujoco.scene import HydroBody, build_scene
from lfmujoco.sim import Simulation


@pytest.fixture(scope="module")
def scene():
    return build_scene(1, payload=False)


def _forces(scene, surge, sway, yaw):
    alloc = ThrustAllocator(thrust_allocation_matrix(scene.model, "leader"))
    out = alloc.allocate([surge, sway, yaw])
    assert not out.any_saturated
    return out.forces


def _run(scene, forces, duration, record_every=100):
    """Hull state every ``record_every`` steps: (t, x, y, psi, u, v, r)."""
    rows = []
    with Simulation(scene) as sim:
        sim.reset()
        sim.set_thrust("leader", forces)
        n = int(round(duration / sim.timestep))
        for k in range(0, n + 1, record_every):
            s = sim.hull_state("leader")
            rows.append([sim.time, *s.eta, *s.nu])
            if k < n:
                sim.step(record_every)
    return np.array(rows)


@pytest.mark.parametrize("axis,tau", [(0, 120.0), (1, 150.0), (2, 30.0)])
def test_terminal_speed_is_the_root_of_the_damping_law(scene, axis, tau):
    wrench = np.zeros(3)
    wrench[axis] = tau
    log = _run(scene, _forces(scene, *wrench), duration=60.0)
    expected = terminal_velocity(
        MINERVA.planar_linear_damping[axis], MINERVA.planar_quadratic_damping[axis], tau
    )
    assert log[-1, 4 + axis] == pytest.approx(expected, rel=5e-3)


@pytest.mark.parametrize("axis,tau", [(0, 100.0), (1, 120.0), (2, 20.0)])
def test_step_response_matches_eq_11(scene, axis, tau):
    wrench = np.zeros(3)
    wrench[axis] = tau
    log = _run(scene, _forces(scene, *wrench), duration=60.0)
    ref = PlanarReference.from_minerva(MINERVA)
    t, x = ref.simulate(np.zeros(6), wrench, duration=60.0, dt=0.01)
    x = x[::100]
    # Velocity and the integrated coordinate, relative to their peak magnitudes.
    coord = 2 if axis == 2 else axis  # yaw's integrated coordinate is psi
    for col in (3 + axis, coord):
        got = np.unwrap(log[:, 1 + col]) if col == 2 else log[:, 1 + col]
        err = np.max(np.abs(got - x[:, col])) / np.max(np.abs(x[:, col]))
        assert err < 5e-3, (col, err)


def test_turning_matches_reference_with_rigid_body_coriolis(scene):
    wrench = np.array([80.0, 60.0, 10.0])
    log = _run(scene, _forces(scene, *wrench), duration=60.0)
    ref = PlanarReference.from_minerva(MINERVA, coriolis=True)
    _, x = ref.simulate(np.zeros(6), wrench, duration=60.0, dt=0.01)
    x = x[::100]
    assert np.max(np.abs(log[:, 6])) > 0.1  # it really turns
    for col in range(6):
        got = log[:, 1 + col]
        if col == 2:
            got = np.unwrap(got)
        err = np.max(np.abs(got - x[:, col])) / np.max(np.abs(x[:, col]))
        assert err < 1e-2, (col, err)
    # Without the Coriolis terms the reference is clearly different: the check can fail.
    _, x_plain = PlanarReference.from_minerva(MINERVA).simulate(np.zeros(6), wrench, 60.0, 0.01)
    assert np.max(np.abs(x_plain[::100, 4] - x[:, 4])) / np.max(np.abs(x[:, 4])) > 0.05


def test_neutral_hull_drifts_less_than_1cm_in_60s(scene):
    with Simulation(scene) as sim:
        sim.reset()
        start = sim.hull_state("leader").position
        sim.step(6000)
        assert np.linalg.norm(sim.hull_state("leader").position - start) < 0.01


@pytest.mark.parametrize("axis", [0, 1])
def test_tilted_hull_rights_itself(scene, axis):
    angle = math.radians(10)
    quat = [math.cos(angle / 2), 0, 0, 0]
    quat[1 + axis] = math.sin(angle / 2)
    with Simulation(scene) as sim:
        sim.reset()
        sim.set_pose("leader", [0, 0, 0], quat)
        sim.step(1)
        first = sim.hull_state("leader").euler[axis]
        assert first == pytest.approx(angle, rel=0.02)
        sim.step(3000)
        tilt = sim.hull_state("leader").euler
        assert abs(tilt[axis]) < 0.05 * angle
        # the righting moment is rho g V * BG sin(theta): small-angle period 2 pi sqrt(I/(W BG))
    restoring = MINERVA.rigid_mass * 9.807 * MINERVA.cob_above_cog
    period = 2 * math.pi * math.sqrt(MINERVA.folded_inertia[axis] / restoring)
    with Simulation(scene) as sim:
        sim.reset()
        sim.set_pose("leader", [0, 0, 0], quat)
        angles = []
        for _ in range(400):
            sim.step(1)
            angles.append(sim.hull_state("leader").euler[axis])
        crossings = np.where(np.diff(np.sign(angles)) != 0)[0]
        measured = 2 * (crossings[1] - crossings[0]) * sim.timestep
        assert measured == pytest.approx(period, rel=0.05)


def test_hull_reaches_the_current_speed_with_no_thrust(scene):
    with Simulation(scene, current=(-0.2, 0.0, 0.0)) as sim:
        sim.reset()
        sim.step(20000)  # 200 s: the linear-damping time constant is 753/29 = 26 s
        state = sim.hull_state("leader")
        assert state.nu[0] == pytest.approx(-0.2, rel=0.01)
        assert abs(state.nu[1]) < 1e-6


def test_vectorised_forces_equal_mj_applyFT():
    scene = build_scene(2, payload=True)
    rng = np.random.default_rng(1)
    sim = Simulation(scene, current=(0.1, -0.05, 0.02))
    sim.reset()
    sim.data.qvel[:] = rng.normal(0, 0.3, scene.model.nv)
    sim.data.qacc[:] = rng.normal(0, 0.3, scene.model.nv)
    for body in ("leader", "payload"):
        q = sim.qpos(body)
        q[3:] = rng.normal(size=4)
        q[3:] /= np.linalg.norm(q[3:])
    mujoco.mj_kinematics(scene.model, sim.data)
    mujoco.mj_comPos(scene.model, sim.data)
    mujoco.mj_comVel(scene.model, sim.data)
    force, torque, origin = sim.hydro.body_wrench(sim.data)
    expected = np.zeros(scene.model.nv)
    for i, bid in enumerate(sim.hydro.body_ids):
        mujoco.mj_applyFT(scene.model, sim.data, force[i], torque[i], origin[i], bid, expected)
    np.testing.assert_allclose(sim.hydro.generalized_force(sim.data), expected, atol=1e-9)


def test_two_simulations_in_one_process_do_not_cross_talk():
    still = Simulation(build_scene(1, payload=False))
    drifting = Simulation(build_scene(1, payload=False), current=(0.3, 0.0, 0.0))
    alone = Simulation(build_scene(1, payload=False), current=(0.3, 0.0, 0.0))
    for sim in (still, drifting, alone):
        sim.reset()
    with still, drifting:
        assert installed_models() == 2
        for _ in range(50):
            still.step(10)
            drifting.step(10)
    assert installed_models() == 0 and mujoco.get_mjcb_passive() is None
    with alone:
        alone.step(500)
    np.testing.assert_allclose(still.hull_state("leader").position, 0.0, atol=1e-9)
    np.testing.assert_array_equal(drifting.data.qpos, alone.data.qpos)
    with pytest.raises(RuntimeError, match="with"):
        alone.step()


def test_unknown_body_name_is_rejected_naming_it(scene):
    bad = HydroBody("nobody/hull", 1.0, 9.8, (0, 0, 0), (0,) * 6, (0,) * 6, (0, 0, 0))
    with pytest.raises(ValueError, match="nobody/hull"):
        Hydrodynamics(scene.model, [bad])


@pytest.mark.parametrize("current", [(0.0, 0.0, 0.0), (-0.2, 0.1, 0.0)])
def test_damping_acts_on_the_velocity_relative_to_the_current(current):
    # Independent of body_wrench's own arithmetic: the hull's world-frame translational
    # damping force from qvel, the rotation and the current, by hand; buoyancy and
    # the folded-mass weight are taken out by differencing against a state at rest.
    scene = build_scene(1, payload=False)
    sim = Simulation(scene, current=current)
    sim.reset()
    rng = np.random.default_rng(2)
    yaw = 0.7
    sim.qpos("leader")[3:] = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    mujoco.mj_forward(scene.model, sim.data)
    sim.data.qacc[:] = 0.0
    at_rest, _, _ = sim.hydro.body_wrench(sim.data)
    v_world = rng.normal(0, 0.4, 3)
    sim.qvel("leader")[:3] = v_world
    mujoco.mj_forward(scene.model, sim.data)
    sim.data.qacc[:] = 0.0
    force, _, _ = sim.hydro.body_wrench(sim.data)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    rel = rot.T @ (v_world - np.array(current))
    d_lin, d_quad = np.array(MINERVA.linear_damping[:3]), np.array(MINERVA.quadratic_damping[:3])
    rest_rel = rot.T @ (-np.array(current))
    expected = rot @ (-(d_lin + d_quad * np.abs(rel)) * rel) - rot @ (-(d_lin + d_quad * np.abs(rest_rel)) * rest_rel)
    np.testing.assert_allclose((force - at_rest)[0], expected, rtol=1e-9, atol=1e-9)
