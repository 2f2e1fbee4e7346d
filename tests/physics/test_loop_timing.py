"""Timing in the loop: at period k every controller acts on the state of period k (not
the one before), the measurement with the noise off is that state, the logged state is
the physics' own, and the logged reference is the trajectory at the logged time."""

import warnings

import numpy as np
import pytest

from lfmujoco.thrusters import thrust_allocation_matrix
from lfmujoco.controllers.trajectory import WaypointTrajectory
from lfmujoco.kinematics import yaw_from_quat
from lfmujoco.loop import simulate
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import scene_for
from lfmujoco.team import build_team

ROWS = [0, 1, 5]  # surge, sway, yaw of a 6-vector wrench


def _replay_controllers(sc, rec):
    """Fresh controllers fed the logged state of each period: what they ask for."""
    scene = scene_for(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        team = build_team([sc], scene.geometry, thrust_allocation_matrix(scene.model, scene.hulls[0]),
                          [np.random.SeedSequence(sc.seed)])
    targets = team.targets
    lead, fol = [], []
    for k in range(len(rec)):
        eta, nu = rec["hull"]["eta"][k][None], rec["hull"]["nu"][k][None]
        ref, vel = rec["reference"][k][None], rec["reference_velocity"][k][None]
        if sc.leader.derivative == "velocity":
            lead.append(team.leader.step(eta[:, 0], ref, nu=nu[:, 0], eta_ref_rate=vel)[0])
        else:
            lead.append(team.leader.step(eta[:, 0], ref)[0])
        team.leader.feedback(rec["hull"]["wrench_applied"][k][None, 0][:, ROWS])
        fol.append(team.followers.step(eta[:, targets], nu[:, targets], eta[:, 1:], nu[:, 1:])[0])
        team.followers.feedback(rec["hull"]["wrench_applied"][k][None, 1:][..., ROWS])
    return np.array(lead), np.array(fol)


@pytest.mark.parametrize("method", [1, 2, 3])
def test_every_controller_acts_on_the_state_of_its_own_period(method):
    sc = load_scenario("nominal", {"duration": 30.0, "follower.method": method})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = simulate(sc, progress=False).records
    lead, fol = _replay_controllers(sc, rec)
    np.testing.assert_allclose(lead, rec["hull"]["wrench_requested"][:, 0][:, ROWS], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fol, rec["hull"]["wrench_requested"][:, 1:][..., ROWS], rtol=1e-9, atol=1e-9)
    # and a one-period lag would show: the requests change from one period to the next
    assert np.abs(np.diff(fol, axis=0)).max() > 1.0


def test_the_logged_state_is_the_physics_state_at_the_logged_time():
    sc = load_scenario("current", {"duration": 10.0})
    seen = {}

    def on_step(sim, k):  # after period k: the state period k + 1 starts from
        q = sim.qpos("leader")[0]
        seen[k + 1] = (float(sim.time[0]), q[0], q[1], float(yaw_from_quat(q[3:7])))

    rec = simulate(sc, progress=False, on_step=on_step).records
    for k in range(1, len(rec)):
        t, x, y, psi = seen[k]
        assert rec["t"][k] == pytest.approx(t, abs=1e-9)
        np.testing.assert_allclose(rec["hull"]["eta"][k, 0], [x, y, psi], atol=1e-9)


def test_with_the_noise_off_the_measurement_is_the_state_of_the_same_period():
    sc = load_scenario("current", {"duration": 10.0, "estimation.measurement_std": 0.0,
                                   "estimation.disturbance_std": [0.0] * 6})
    rec = simulate(sc, progress=False).records
    eta = rec["hull"]["eta"][:, 0]
    np.testing.assert_allclose(rec["measurement"], eta[:, :3], atol=1e-12)


@pytest.mark.slow
def test_the_logged_reference_is_the_trajectory_at_the_logged_time():
    sc = load_scenario("nominal", {"duration": 220.0})
    rec = simulate(sc, progress=False, log="memory").records
    tr = sc.trajectory
    traj = WaypointTrajectory(np.array(tr.waypoints), np.array(tr.segment_times), continuity=tr.continuity)
    np.testing.assert_allclose(rec["t"], np.arange(len(rec)) * sc.control_period, atol=1e-9)
    np.testing.assert_allclose(rec["reference"], traj.derivative(rec["t"], 0), atol=1e-12)
    np.testing.assert_allclose(rec["reference_velocity"], traj.derivative(rec["t"], 1), atol=1e-12)
    # past the last knot the reference holds the last waypoint
    assert np.allclose(rec["reference"][-1], tr.waypoints[-1])


def test_scenario_defaults_a_caller_gets_without_passing_them():
    from lfmujoco.scenario import parse_scenario

    sc = parse_scenario({"name": "bare", "trajectory": {"goal": [1.0, 0.0, 0.0]}, "leader": {"kp": [1, 1, 1]}})
    assert sc.timestep == 0.01 and sc.control_period == 0.1  # s [Paper Sec. 7.1]
    assert sc.thrust_limit == 300.0  # N [Paper Sec. 3]
    assert sc.saturation == "priority"
    assert sc.hydro.coriolis == "full"
    scene = scene_for(sc)
    assert scene.model.opt.timestep == 0.01
    np.testing.assert_allclose(scene.model.actuator_ctrlrange, [[-300.0, 300.0]] * scene.model.nu)
