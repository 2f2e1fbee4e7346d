"""Eq. (17)'s pose disturbance as moving water (``estimation.pose_disturbance = "water"``,
lfmujoco.sim.Simulation.disturb, docs/estimation.md "The pose disturbance as moving water").

The x, y part of w becomes the water's velocity at the leader's hull over the period,
u_w = (w_x, w_y, 0) m/s, written as that hull's per-body current on top of the current it
already sees; the hull feels it through its relative-velocity drag, and its pose does not
jump. The heading part still jumps by w_psi dt; the velocity part is still the body force.
Nothing changes for "jump" (the default) or "kick".
"""

import json

import numpy as np
import pytest

from lfmujoco import kinematics
from lfmujoco.batching import structure_key
from lfmujoco.hydro import Hydrodynamics, generalized_force
from lfmujoco.loop import Episode, simulate
from lfmujoco.params import MINERVA
from lfmujoco.rigging import lift_plan
from lfmujoco.scenario import ScenarioError, load_scenario, parse_scenario
from lfmujoco.scene import CURRENT_MAGIC, current_userdata_size, scene_for
from lfmujoco.sim import Simulation
from lfmujoco._mujoco import mujoco

WATER = {"estimation.pose_disturbance": "water"}
DT = 0.1  # s, the control period


def _same(a: dict, b: dict) -> bool:
    """Equal to the bit (NaN equal to NaN), the wall-clock keys apart."""
    clock = {"wall_time_s", "wall_s", "realtime_factor", "steps_per_s"}

    def strip(o):
        if isinstance(o, dict):
            return {k: strip(v) for k, v in o.items() if k not in clock}
        return [strip(v) for v in o] if isinstance(o, list) else o

    return json.dumps(strip(a), sort_keys=True, default=repr) == json.dumps(strip(b), sort_keys=True, default=repr)


def _userdata_current(sim, run: int, body: str) -> np.ndarray:
    """The world current (3,) m/s that ``body`` (a MuJoCo body name) sees in ``run``, read
    from that run's mjData.userdata as the hydrodynamics read it (lfmujoco/_hydro.c): its
    entry, which the magic must be set for."""
    d, m = sim.data(run), sim.model_of(run)
    assert m.nuserdata >= current_userdata_size(m.nbody) and d.userdata[0] == CURRENT_MAGIC
    b = m.body(body).id
    return d.userdata[1 + 3 * b: 4 + 3 * b].copy()


def _yaw(q):
    return kinematics.yaw_from_quat(q[:, 3:7])


# -- nothing changes without it -----------------------------------------------------------
def test_the_default_is_still_the_jump_and_its_scene_has_no_room_for_water():
    sc = load_scenario("current")
    assert sc.estimation.pose_disturbance == "jump"
    plain, water = scene_for(sc), scene_for(sc.replace(**WATER))
    assert plain.model.nuserdata == 0  # the model every recorded result was made with
    assert water.model.nuserdata == current_userdata_size(water.model.nbody)
    # without estimation there is no disturbance, and no room is made for one
    assert scene_for(load_scenario("nominal", WATER)).model.nuserdata == 0


def test_a_run_with_the_jump_named_is_the_default_run_and_water_moves_it():
    sc = load_scenario("current").replace(duration=10.0)
    default, jump, water = (simulate([s], progress=False, log=None)[0].metrics
                            for s in (sc, sc.replace(**{"estimation.pose_disturbance": "jump"}), sc.replace(**WATER)))
    assert _same(default, jump)
    assert not _same(water, jump)


def test_water_needs_a_batch_of_its_own_and_jumps_and_kicks_still_share_one():
    sc = load_scenario("current")
    kick = sc.replace(**{"estimation.pose_disturbance": "kick"})
    assert structure_key(sc) == structure_key(kick)
    assert structure_key(sc) != structure_key(sc.replace(**WATER))
    # without estimation the key does not matter, as the other estimation keys
    nominal = load_scenario("nominal")
    assert structure_key(nominal) == structure_key(nominal.replace(**WATER))


@pytest.mark.parametrize("value", ["current", "drift", ""])
def test_an_unknown_value_is_refused_naming_the_key_and_the_allowed_values(value):
    with pytest.raises(ScenarioError) as e:
        load_scenario("current", {"estimation.pose_disturbance": value})
    msg = str(e.value)
    assert "estimation.pose_disturbance" in msg
    assert all(f"'{v}'" in msg for v in ("jump", "kick", "water")), msg


# -- what the water is, period by period ---------------------------------------------------
def _periods(sc, n, check):
    """Step ``sc`` ``n`` control periods through an Episode, calling ``check(ep, req, q_before)``
    after each period's apply (the disturbance written, the physics not yet stepped)."""
    with Episode([sc], log=None) as ep:
        for _ in range(n):
            req = ep.decide()
            q = {h: ep.sim.qpos(h).copy() for h in ep.sim.hulls}
            ep.apply(req)
            check(ep, req, q)
            ep.advance()


def test_the_leaders_current_is_the_drawn_ws_position_part_each_period_and_its_pose_does_not_jump():
    sc = load_scenario("current", WATER).replace(duration=2.0)
    base = np.array(sc.current)  # -0.2 m/s in surge on every body
    seen = []

    def check(ep, req, q):
        sim, w = ep.sim, req.disturbance[0]
        assert np.any(w[:2] != 0)
        np.testing.assert_array_equal(_userdata_current(sim, 0, "leader/hull"), base + [w[0], w[1], 0.0])
        # the follower and the payload are not disturbed: they see the sea's current only
        np.testing.assert_array_equal(_userdata_current(sim, 0, "follower/hull"), base)
        np.testing.assert_array_equal(_userdata_current(sim, 0, "payload/container"), base)
        after = sim.qpos("leader")
        np.testing.assert_array_equal(after[:, :3], q["leader"][:, :3])  # x, y, z: no jump
        # the heading jumps as it did (irrotational water does not turn a body)
        np.testing.assert_allclose(_yaw(after) - _yaw(q["leader"]), w[2] * DT, atol=1e-12)
        np.testing.assert_array_equal(sim.qpos("follower"), q["follower"])
        seen.append(w[:2].copy())

    _periods(sc, 12, check)
    assert len({tuple(s) for s in seen}) == 12  # a new draw every period


def test_with_the_jump_the_same_draw_moves_the_pose_and_no_current_is_written():
    sc = load_scenario("current").replace(duration=2.0)

    def check(ep, req, q):
        w = req.disturbance[0]
        np.testing.assert_allclose(ep.sim.qpos("leader")[0, :2] - q["leader"][0, :2], w[:2] * DT, atol=1e-15)
        assert ep.sim.model.nuserdata == 0  # every body sees opt.wind, the scenario's current

    _periods(sc, 3, check)


@pytest.mark.parametrize("sea", [{"profile": {}}, {"speed": {"std": 0.05}}], ids=["profile", "gauss-markov"])
def test_the_water_adds_to_the_seas_current_of_that_hull_only(sea):
    sc = load_scenario("current", {**WATER, "sea": sea}).replace(duration=2.0)

    def check(ep, req, q):
        sim, w = ep.sim, req.disturbance[0]
        # what the sea gives each body this period (lfmujoco.loop.Episode._sea_step): the pose did not jump,
        # so the heights are those the sea step read
        sea_now = ep.sea.at(sim.hydro_body_heights())[0]  # (n_hydro, 3): leader, follower, payload (id order)
        assert np.ptp(sea_now[:, 0]) > 0 if "profile" in sea else True  # a profile: a current per height
        np.testing.assert_array_equal(_userdata_current(sim, 0, "leader/hull"), sea_now[0] + [w[0], w[1], 0.0])
        np.testing.assert_array_equal(_userdata_current(sim, 0, "follower/hull"), sea_now[1])
        np.testing.assert_array_equal(_userdata_current(sim, 0, "payload/container"), sea_now[2])

    _periods(sc, 6, check)


# -- how it acts: through the hull's drag ---------------------------------------------------
def _lone(coriolis="full"):
    """A lone Minerva with the water disturbance, no payload, no controller, in still water."""
    return parse_scenario({"name": "lone", "trajectory": {"goal": [0, 0, 0]}, "leader": {"kp": 0.0},
                           "formation": {"followers": []}, "payload": {"enabled": False},
                           "hydro": {"coriolis": coriolis},
                           "estimation": {"enabled": True, "pose_disturbance": "water"}})


@pytest.mark.parametrize("coriolis", ["full", "paper"])
@pytest.mark.parametrize("psi", [0.0, 0.7])
def test_a_hull_held_still_feels_the_drag_of_the_water(psi, coriolis):
    # at rest, nu_r = -R' u_w: the damping gives (D_L + D_Q |nu_r|) R' u_w in the body frame
    # (eq. (9)-(10) with Fossen's relative velocity); the only moment is the Munk moment
    # -nu_r x (A nu_r) of the full C_A (lfmujoco.hydro), which "paper" drops
    u = np.array([0.3, -0.2])  # m/s: larger than w, to read the quadratic part too
    sc = _lone(coriolis)
    forces = []
    with Simulation(scene_for(sc)) as sim:
        h = sim.hulls[0]
        sim.reset({h: (0.0, 0.0, psi)}, depth=10.0)
        for water in (np.zeros(2), u):
            sim.disturb(h, np.array([[water[0], water[1], 0.0, 0.0, 0.0, 0.0]]), np.zeros(3), DT, water=True)
            m, d = sim.model, sim.data(0)
            d.qvel[:] = 0.0
            d.qacc_warmstart[:] = 0.0
            mujoco.mj_forward(m, d)  # the C callback, under Simulation's Hydrodynamics
            numpy = generalized_force(m, d)
            np.testing.assert_allclose(d.qfrc_passive, numpy, rtol=1e-12, atol=1e-9)
            forces.append(d.qfrc_passive[:6].copy())
        ipos = m.body_ipos[m.body(f"{h}/hull").id]  # the COM in the hull's frame, m
    dq = forces[1] - forces[0]
    R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    c = R.T @ u  # the water in the body frame
    dl, dq_ = np.array(MINERVA.linear_damping[:2]), np.array(MINERVA.quadratic_damping[:2])
    body = (dl + dq_ * np.abs(c)) * c  # N: pulls the hull along with the water
    np.testing.assert_allclose(dq[:2], R @ body, rtol=1e-9)  # the free joint's force is in the world frame
    assert dq[2] == pytest.approx(0.0, abs=1e-9)  # no heave
    assert not np.any(ipos)  # the drag acts at the COM: no moment of its own
    A = np.array(MINERVA.added_mass[:2])
    munk = -c[0] * c[1] * (A[1] - A[0]) if coriolis == "full" else 0.0  # N m, -(nu_r x A nu_r)_z, nu_r = -c
    np.testing.assert_allclose(dq[3:], [0.0, 0.0, munk], rtol=1e-9, atol=1e-9)


def test_a_free_hull_is_carried_by_steady_water_and_its_pose_never_jumps():
    # the same u_w every period: the hull starts from rest and accelerates toward the water's speed
    # through its drag (no jump: its displacement over the first period is second order in dt)
    u = np.array([0.05, 0.0])
    sc = _lone()
    with Simulation(scene_for(sc)) as sim:
        h = sim.hulls[0]
        sim.reset(depth=10.0)
        x0 = sim.qpos(h)[0, 0]
        w = np.array([[u[0], u[1], 0.0, 0.0, 0.0, 0.0]])
        sim.disturb(h, w, np.zeros(3), DT, water=True)
        sim.step(sc.substeps)
        first = sim.qpos(h)[0, 0] - x0
        for _ in range(99):  # 10 s
            sim.disturb(h, w, np.zeros(3), DT, water=True)
            sim.step(sc.substeps)
        v = sim.qvel(h)[0, 0]
    M = MINERVA.rigid_mass + MINERVA.added_mass[0]  # kg, surge mass with its added mass
    drag = (MINERVA.linear_damping[0] + MINERVA.quadratic_damping[0] * u[0]) * u[0]  # N, at rest in it
    assert 0 < first < 0.02 * u[0] * DT  # a jump would be u dt at once
    assert first == pytest.approx(drag / M * DT**2 / 2, rel=0.1)
    assert 0.3 * u[0] < v < u[0]  # carried, not yet at the water's speed


def test_a_kick_and_water_in_one_run_are_refused_and_water_needs_the_room():
    sc = _lone()
    w = np.array([[0.01, 0.0, 0.0, 0.0, 0.0, 0.0]])
    with Simulation(scene_for(sc)) as sim:
        sim.reset(depth=10.0)
        with pytest.raises(ValueError, match="kick or water"):
            sim.disturb(sim.hulls[0], w, np.zeros(3), DT, kick=True, water=True)
    plain = parse_scenario({"name": "lone", "trajectory": {"goal": [0, 0, 0]}, "leader": {"kp": 0.0},
                            "formation": {"followers": []}, "payload": {"enabled": False}})
    with Simulation(scene_for(plain)) as sim:
        sim.reset(depth=10.0)
        with pytest.raises(ValueError, match="current_per_body=True"):
            sim.disturb(sim.hulls[0], w, np.zeros(3), DT, water=True)


def test_a_batch_of_water_runs_gives_each_run_as_alone():
    sc = load_scenario("current", WATER).replace(duration=3.0)
    runs = [sc, sc.replace(seed=5, current=[-0.1, 0.05, 0.0])]
    both = simulate(runs, progress=False, log=None)
    for s, res in zip(runs, both):
        assert _same(res.metrics, simulate([s], progress=False, log=None)[0].metrics)


def test_the_lift_plan_says_the_water_and_that_its_jitter_is_an_upper_bound():
    p = lift_plan(load_scenario("current", WATER))
    assert p.disturbance == "water"
    assert [n for n in p.notes if "moving water" in n and "upper bound" in n]
