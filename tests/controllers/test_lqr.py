"""LQR with integral action: the gain is python-control's on a model built here from the
paper's numbers, every built-in design is stable on the sampled linear model, the integral
cancels a steady push, and the anti-windup holds the integral while the thrusters fall short."""

import math

import numpy as np
import pytest
import scipy.linalg

from lfmujoco.controllers.lqr import (LQIFollower, LQIFollowerParams, LQILeader, LQILeaderParams, bryson,
                                      bryson_weights, lqi_design)
from lfmujoco.controllers.protocol import ControllerContext
from lfmujoco.params import MINERVA

M, DL, DQ = MINERVA.planar_mass, MINERVA.planar_linear_damping, MINERVA.planar_quadratic_damping
DT = 0.1


def _model_here(u0, dt=DT):
    """ZOH of eq. (19)-(20) at D_L + 2 D_Q |u0|, with the pose-error sum, by the matrix exponential."""
    d = DL + 2 * DQ * np.abs(u0)
    Ac = np.zeros((6, 6))
    Ac[:3, 3:] = np.eye(3)
    Ac[3:, 3:] = -np.diag(d / M)
    Bc = np.vstack([np.zeros((3, 3)), np.diag(1 / M)])
    big = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((3, 9))]]) * dt)
    A = np.eye(9)
    A[:6, :6] = big[:6, :6]
    A[6:, :3] = dt * np.eye(3)
    B = np.vstack([big[:6, 6:], np.zeros((3, 3))])
    return A, B


def _context(role="leader", n_runs=1, n_f=0, dt=DT):
    chi = np.tile([-4.24, 0.0, 0.0], (n_runs, n_f, 1)) if role == "follower" else None
    return ControllerContext(role, dt, n_runs, n_f, M, DL, DQ, 300.0, np.zeros((6, 5)), chi)


BUILT_IN = {"leader": LQILeaderParams(), "follower": LQIFollowerParams(),
            "leader, requirements only (try 1)": LQILeaderParams(position_max=5.0, wrench_max=(300.0, 300.0, 60.0)),
            "follower of the MPC example": LQIFollowerParams(position_max=0.3, velocity_max=0.05)}


def test_bryson_is_one_over_the_square_of_each_maximum():
    np.testing.assert_array_equal(bryson([5.0, 3.0, 300.0]), np.diag([1 / 25, 1 / 9, 1 / 90000]))
    with pytest.raises(ValueError, match="maxima"):
        bryson([5.0, 0.0])


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_the_gain_is_python_controls_on_the_same_matrices(name):
    import control  # 2 s of import: only in the process that runs this test, not at every worker's collection

    p = BUILT_IN[name]
    q, r = bryson_weights(p)
    d = lqi_design(M, DL, DQ, p.operating_speed, DT, q=q, r=r)
    A, B = _model_here(np.array(p.operating_speed))
    np.testing.assert_allclose(d.A, A, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(d.B, B, rtol=1e-10, atol=1e-14)
    K, _, _ = control.dlqr(A, B, np.diag(q), np.diag(r))
    np.testing.assert_allclose(d.K, K, rtol=1e-8)


def test_a_scalar_design_solves_its_riccati_equation_in_closed_form():
    # surge alone, position and velocity: the DARE S = A'SA - A'SB (R + B'SB)^-1 B'SA + Q holds
    p = LQILeaderParams()
    q, r = bryson_weights(p)
    d = lqi_design(M, DL, DQ, p.operating_speed, DT, q=q, r=r)
    A, B, S, Q, R = d.A, d.B, d.S, d.Q, d.R
    rhs = A.T @ S @ A - A.T @ S @ B @ np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A) + Q
    np.testing.assert_allclose(S, rhs, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(d.K, np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A), rtol=1e-8)


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_every_built_in_design_is_stable_on_the_sampled_linear_model(name):
    p = BUILT_IN[name]
    q, r = bryson_weights(p)
    d = lqi_design(M, DL, DQ, p.operating_speed, DT, q=q, r=r)
    eig = np.linalg.eigvals(d.A - d.B @ d.K)
    assert np.abs(eig).max() < 1.0
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(d.poles), atol=1e-9)


def test_the_integral_cancels_a_steady_push_on_the_linear_model():
    # a 50 N surge push (a current's drag) on the sampled model: the pose error returns to zero
    lead = LQILeader(LQILeaderParams(feedforward=False), _context())
    Ad, Bd = lead.design.A[:6, :6], lead.design.B[:6]
    x = np.zeros(6)  # (x, y, psi, u, v, r), the reference at rest at the origin
    push = np.array([50.0, 0.0, 0.0])
    errors = []
    for _ in range(8000):  # 800 s: the leader's slowest pole is 57 s
        tau = lead.step(x[None, :3], np.zeros((1, 3)), nu=x[None, 3:], eta_ref_rate=np.zeros((1, 3)))[0]
        lead.feedback(tau[None])
        x = Ad @ x + Bd @ (tau + push)
        errors.append(x[0])
    assert abs(errors[300]) > 0.05  # it was pushed off
    assert abs(errors[-1]) < 1e-3


def test_the_anti_windup_holds_the_integral_while_the_thrusters_fall_short():
    lead = LQILeader(LQILeaderParams(), _context())
    z = np.zeros((1, 3))
    ref = np.array([[10.0, 0.0, 0.0]])
    for _ in range(5):
        want = lead.step(z, ref, nu=z, eta_ref_rate=z)
        lead.feedback(0.5 * want)  # half delivered: no integration
    np.testing.assert_array_equal(lead.tracker.integral, 0.0)
    for _ in range(3):
        want = lead.step(z, ref, nu=z, eta_ref_rate=z)
        lead.feedback(want)  # delivered: it integrates
    np.testing.assert_allclose(lead.tracker.integral[0, 0], 2 * DT * 10.0)


def test_the_follower_aims_at_eq_34_moving_with_its_target():
    fol = LQIFollower(LQIFollowerParams(feedforward=False), _context("follower", 2, 1))
    target = np.array([[[0.0, 0.0, 0.0]], [[1.0, 2.0, np.pi / 2]]])
    nu_t = np.array([[[0.5, 0.0, 0.0]], [[0.0, 0.0, 0.1]]])
    fol.step(target, nu_t, np.zeros((2, 1, 3)), np.zeros((2, 1, 3)))
    np.testing.assert_allclose(fol.desired_pose[:, 0], [[-4.24, 0.0, 0.0], [1.0, 2.0 - 4.24, np.pi / 2]], atol=1e-12)
    # run 1: the target turns at 0.1 rad/s, so the station 4.24 m behind it moves at 0.424 m/s
    np.testing.assert_allclose(fol.desired_velocity[:, 0], [[0.5, 0.0, 0.0], [0.424, 0.0, 0.1]], atol=1e-12)


def test_bad_parameters_name_the_argument():
    with pytest.raises(ValueError, match="^velocity_max"):
        LQILeaderParams(velocity_max=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="^r "):
        LQIFollowerParams(r=[1.0, 1.0])
    with pytest.raises(ValueError, match="^dt"):
        lqi_design(M, DL, DQ, 0.3, 0.0, q=np.ones(9), r=np.ones(3))
    with pytest.raises(ValueError, match="^q "):
        lqi_design(M, DL, DQ, 0.3, DT, q=-np.ones(9), r=np.ones(3))


# -- weights that control nothing (issue 37) ---------------------------------------------------------
@pytest.mark.parametrize("role", ["leader", "follower"])
def test_an_all_zero_state_weight_is_refused_naming_the_key(role):
    # with Q = 0 the cost is the input's alone: the optimum is K = 0, u = 0, and the hull drifts
    # while the run reports a controller; it was accepted silently
    from lfmujoco.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match=rf"{role}\.q: must weight some state .*gain 0 \(u = 0"):
        load_scenario("lqr", {f"{role}.q": [0.0] * 9})
    for bad, why in (([-1.0] + [1.0] * 8, ">= 0"), ([1.0] * 8 + [math.nan], "finite"), ([math.inf] * 9, "finite")):
        with pytest.raises(ScenarioError, match=rf"{role}\.q: must be {why}"):
            load_scenario("lqr", {f"{role}.q": bad})
    # one positive weight is a design (the integral's alone stabilises the loop: see below)
    assert load_scenario("lqr", {f"{role}.q": [0.0] * 6 + [1.0] * 3})


def test_a_zero_or_a_blind_state_weight_is_refused_by_the_design_itself():
    with pytest.raises(ValueError, match=r"^q must weight some state"):
        lqi_design(M, DL, DQ, 0.3, DT, q=np.zeros(9), r=np.ones(3))
    with pytest.raises(ValueError, match=r"^q must weight some state"):
        lqi_design(M, DL, DQ, 0.3, DT, q=np.zeros((9, 9)), r=np.ones(3))
    with pytest.raises(ValueError, match=r"^q must weight some state"):
        LQILeaderParams(q=[0.0] * 9)
    # the pose weighted and its integral not: the integrators keep their poles at 1
    with pytest.raises(ValueError, match=r"^q leaves a mode of the plant unstabilised .*need < 1"):
        lqi_design(M, DL, DQ, 0.3, DT, q=[1.0] * 3 + [0.0] * 6, r=np.ones(3))
    # the velocities alone: no finite Riccati solution
    with pytest.raises(ValueError, match=r"^q leaves the Riccati equation without a finite solution"):
        lqi_design(M, DL, DQ, 0.3, DT, q=[0.0] * 3 + [1.0] * 3 + [0.0] * 3, r=np.ones(3))
    d = lqi_design(M, DL, DQ, 0.3, DT, q=[0.0] * 6 + [1.0] * 3, r=[1e-5] * 3)  # the integral sees the pose
    assert np.abs(np.linalg.eigvals(d.A - d.B @ d.K)).max() < 1.0


# -- planted faults (issue 37): a transposed matrix, a value one period late, the wrong period ----
@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_the_gain_is_optimal_on_an_independent_model_its_cost_is_x0_s_x0(name):
    # the cost of u = -K x on the model built here, from the Lyapunov equation (not the Riccati):
    # P = (A - BK)' P (A - BK) + Q + K'RK. For the optimal K, P is the Riccati S, and every other
    # gain costs more. A transposed A, B, Q or R inside the design, or K applied to the wrong
    # model, makes P differ from S or a perturbed gain cheaper
    p = BUILT_IN[name]
    q, r = bryson_weights(p)
    d = lqi_design(M, DL, DQ, p.operating_speed, DT, q=q, r=r)
    A, B = _model_here(np.array(p.operating_speed))
    Q, R = np.diag(q), np.diag(r)

    def cost(K):
        closed = A - B @ K
        return scipy.linalg.solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)

    P = cost(d.K)
    np.testing.assert_allclose(P, d.S, rtol=1e-6, atol=1e-9 * np.abs(d.S).max())
    rng = np.random.default_rng(2)
    for _ in range(5):
        worse = cost(d.K * (1 + 0.05 * rng.standard_normal(d.K.shape)))
        assert np.linalg.eigvalsh(0.5 * (worse - P + (worse - P).T)).min() > -1e-9 * np.abs(P).max()
        assert np.trace(worse) > np.trace(P)


def test_each_output_is_the_gain_on_this_periods_error_and_the_sum_of_the_earlier_ones():
    # u_k = K (e_k, nu_d,k - nu_k, z_k) with z_k = dt (e_0 + ... + e_{k-1}), e in the body frame:
    # an error, a velocity or a sum taken one period late (or early) changes every output
    rng = np.random.default_rng(7)
    lead = LQILeader(LQILeaderParams(), _context())
    K = lead.design.K
    z = np.zeros(3)
    for k in range(8):
        eta, nu = rng.normal(0, 2, 3), rng.normal(0, 0.3, 3)
        ref, rate = rng.normal(0, 2, 3), rng.normal(0, 0.3, 3)
        out = lead.step(eta[None], ref[None], nu=nu[None], eta_ref_rate=rate[None])[0]
        lead.feedback(out[None])  # all delivered: the integral runs
        c, s = math.cos(eta[2]), math.sin(eta[2])
        dx, dy = ref[0] - eta[0], ref[1] - eta[1]
        e = np.array([c * dx + s * dy, -s * dx + c * dy, math.remainder(ref[2] - eta[2], 2 * math.pi)])
        nu_d = np.array([c * rate[0] + s * rate[1], -s * rate[0] + c * rate[1], rate[2]])
        np.testing.assert_allclose(out, K @ np.concatenate([e, nu_d - nu, z]), rtol=1e-10, atol=1e-9)
        z = z + DT * e


@pytest.mark.parametrize("dt", [0.05, 0.2])
def test_the_design_is_sampled_at_the_control_period_it_is_given(dt):
    lead = LQILeader(LQILeaderParams(), _context(dt=dt))
    A, B = _model_here(np.array(LQILeaderParams().operating_speed), dt)
    np.testing.assert_allclose(lead.design.A, A, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(lead.design.B, B, rtol=1e-10, atol=1e-14)
    assert lead.design.dt == dt
    # and the integral adds dt e per period
    z = np.zeros((1, 3))
    for _ in range(3):
        lead.feedback(lead.step(z, np.array([[1.0, 0.0, 0.0]]), nu=z, eta_ref_rate=z))
    np.testing.assert_allclose(lead.tracker.integral[0], [2 * dt, 0.0, 0.0], rtol=1e-12)


def test_a_scenarios_lqr_is_designed_at_its_control_period():
    # the scenario's control period, not the physics step, samples the design
    from lfmujoco.scenario import load_scenario
    from lfmujoco.scene import scene_for
    from lfmujoco.team import build_team
    from lfmujoco.thrusters import thrust_allocation_matrix

    sc = load_scenario("lqr", {"control_period": 0.2, "duration": 1.0})
    scene = scene_for(sc)
    team = build_team([sc], scene.geometry, thrust_allocation_matrix(scene.model, scene.hulls[0]),
                      [np.random.SeedSequence(0)])
    p = LQILeaderParams()
    A, _ = _model_here(np.array(p.operating_speed), 0.2)
    assert team.leader.design.dt == 0.2 and team.followers.design.dt == 0.2
    np.testing.assert_allclose(team.leader.design.A, A, rtol=1e-10, atol=1e-12)


# -- on the current mission (Table 10's conditions): the built-in designs, through the loop --------
LQR_BOTH = {"leader.controller": "lqr", "follower.controller": "lqr"}


def _fly(overrides, duration):
    from lfmujoco.loop import simulate
    from lfmujoco.scenario import load_scenario

    return simulate(load_scenario("current", {**overrides, "duration": duration}), progress=False, log=None).metrics


@pytest.mark.slow
def test_the_lqr_meets_every_requirement_with_the_payload_stable_on_the_current_mission():
    # 150 s of the 200 s mission (seed 0): the legs and the current, not the final hold
    m = _fly(LQR_BOTH, 150.0)
    assert m["status"] == "completed"
    assert all(v for v in m["requirements"].values() if v is not None), m["requirements"]
    assert max(m["leader"]["rmse_m"].values()) < m["requirement_limits"]["leader_rmse_m"]
    assert m["followers"][0]["station_keeping"]["kept"]
    assert m["payload"]["stable"], m["payload"]["reasons"]


@pytest.mark.slow
def test_the_lqr_followers_thrust_rate_is_at_most_half_the_pids():
    lqr, pid = _fly(LQR_BOTH, 60.0), _fly({}, 60.0)
    rate = [m["followers"][0]["thrust_rate_rms_N_per_s"]["horizontal_mean"] for m in (lqr, pid)]
    assert rate[0] <= 0.5 * rate[1], rate


def test_the_requirement_only_leader_tilts_the_payload():
    # Bryson on requirement 2's 5 m and one thruster's 300 N, with the drag feedforward (try 1 of
    # docs/controllers.md): its velocity gain on the KF's estimate shakes the payload past 10 deg
    m = _fly({**LQR_BOTH, "leader.position_max": 5.0, "leader.wrench_max": [300.0, 300.0, 60.0],
              "leader.feedforward": True}, 60.0)
    assert all(v for v in m["requirements"].values() if v is not None)
    assert not m["payload"]["stable"] and "tilt" in m["payload"]["reasons"]
