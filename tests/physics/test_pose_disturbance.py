"""Eq. (17)'s disturbance on the pose states, as a jump or as a kick
(``estimation.pose_disturbance``, lfmujoco.sim.Simulation.disturb, docs/estimation.md).

A jump displaces the leader's pose by w dt at once; a kick adds w_k - w_(k-1) to its
velocity, so that its pose drifts by about w dt over the period, continuously, as a rope
can carry. The jump is the default (the paper's discrete model), so that every run keeps
its results bit for bit; the kick is chosen with the key.
"""

import json

import numpy as np
import pytest

from lfmujoco import kinematics
from lfmujoco.loop import simulate
from lfmujoco.scenario import ScenarioError, load_scenario, parse_scenario
from lfmujoco.scene import scene_for
from lfmujoco.sim import Simulation

W = np.array([[0.01, -0.02, 0.03, 0.0, 0.0, 0.0]])  # m/s, m/s, rad/s on the pose states; no force
DT = 0.1  # s, the control period


def _same(a: dict, b: dict) -> bool:
    """Equal to the bit (NaN equal to NaN), the wall-clock keys apart."""
    clock = {"wall_time_s", "wall_s", "realtime_factor", "steps_per_s"}

    def strip(o):
        if isinstance(o, dict):
            return {k: strip(v) for k, v in o.items() if k not in clock}
        return [strip(v) for v in o] if isinstance(o, list) else o

    return json.dumps(strip(a), sort_keys=True, default=repr) == json.dumps(strip(b), sort_keys=True, default=repr)


def _lone():
    """A lone Minerva, no payload, no controller: a free hull in still water."""
    return parse_scenario({"name": "lone", "trajectory": {"goal": [0, 0, 0]}, "leader": {"kp": 0.0},
                           "formation": {"followers": []}, "payload": {"enabled": False}})


def _displacements(kick, ws, *, tilt=0.0):
    """The hull's pose change over each period, (periods, 3), w ``ws[k]`` given at period k's start;
    the hull rolled by ``tilt`` rad at the start."""
    sc = _lone()
    out, quats = [], []
    with Simulation(scene_for(sc)) as sim:
        sim.reset(depth=10.0)
        h = sim.hulls[0]
        if tilt:
            q = sim.qpos(h)
            q[:, 3:7] = kinematics.quat_from_euler(np.array([tilt, 0.0, 0.0]))
        for w in ws:
            a = sim.hull_state(h).eta.copy()
            quats.append(sim.qpos(h)[0, 3:7].copy())
            sim.disturb(h, w, np.zeros(3), DT, kick=kick)
            sim.step(sc.substeps)
            out.append((sim.hull_state(h).eta - a)[0])
        quats.append(sim.qpos(h)[0, 3:7].copy())
    return np.array(out), np.array(quats)


def test_a_kick_displaces_a_free_hull_over_a_period_as_the_jump_does():
    ws = [W, 2 * W, 0 * W]
    jump, _ = _displacements(False, ws)
    kick, _ = _displacements(True, ws)
    for k, w in enumerate(ws):
        np.testing.assert_allclose(jump[k], w[0, :3] * DT, atol=1e-12)  # the jump: w dt at once, exactly
    # the kick: w dt over the period, less what the hull's own drag takes of the added velocity
    # (0.2-0.4 % in surge and sway, 2.5-5 % in yaw over one and two periods from rest)
    for k in (0, 1):
        np.testing.assert_allclose(kick[k, :2], ws[k][0, :2] * DT, rtol=0.01)
        np.testing.assert_allclose(kick[k, 2], ws[k][0, 2] * DT, rtol=0.06)
    # and with w back to zero the hull stops: what is left is the drag's share, a few per cent
    assert np.all(np.abs(kick[2]) < 0.15 * np.abs(2 * W[0, :3] * DT))


def test_the_kicks_yaw_part_turns_a_tilted_hull_about_the_worlds_z():
    # rolled 0.3 rad, the hull turns about the world's z (not its own z) by w dt: the kick's rotation
    # is the kicked run's orientation against the unkicked one's
    w = np.array([[0.0, 0.0, 0.05, 0.0, 0.0, 0.0]])
    _, q_free = _displacements(True, [0 * w], tilt=0.3)
    _, q_kick = _displacements(True, [w], tilt=0.3)
    qa, qb = q_free[-1], q_kick[-1]
    # qb qa^-1, the rotation between them in the world frame
    qa_inv = qa * np.array([1.0, -1.0, -1.0, -1.0])
    w0, x0, y0, z0 = qb
    w1, x1, y1, z1 = qa_inv
    rel = np.array([w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1, w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                    w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1, w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1])
    rel *= np.sign(rel[0])
    angle = 2 * np.arctan2(np.linalg.norm(rel[1:]), rel[0])
    axis = rel[1:] / np.linalg.norm(rel[1:])
    assert angle == pytest.approx(0.05 * DT, rel=0.06)
    assert axis[2] > np.cos(np.radians(3.0))  # about the world's z within 3 deg (its own z is 17 deg off)


def test_a_reset_forgets_the_last_kick():
    sc = _lone()
    with Simulation(scene_for(sc), 2) as sim:
        sim.reset(depth=10.0)
        h = sim.hulls[0]
        sim.disturb(h, np.vstack([W, W]), np.zeros(3), DT, kick=True)
        sim.step(sc.substeps)
        sim.reset(depth=10.0, runs=np.array([True, False]))
        sim.disturb(h, np.vstack([W, W]), np.zeros(3), DT, kick=True)
        v = sim.qvel(h)
        # run 0 starts over at rest, kicked by w; run 1 was kicked by w already, and w again changes nothing
        np.testing.assert_allclose(v[0, :2], W[0, :2], rtol=1e-12)
        assert np.all(np.abs(v[1, :2] - W[0, :2]) < 0.01 * np.abs(W[0, :2]))
        assert np.all(np.abs(v[1, :2]) < np.abs(W[0, :2]))  # not 2 w


@pytest.mark.slow
def test_the_default_is_the_jump_with_or_without_a_payload_and_the_kick_moves_the_run():
    for name in ("kf", "current"):  # without and with a payload
        sc = load_scenario(name).replace(duration=20.0)
        assert sc.estimation.pose_disturbance == "jump"
        default, jump, kick = (simulate([s], progress=False, log=None)[0].metrics
                               for s in (sc, sc.replace(**{"estimation.pose_disturbance": "jump"}),
                                         sc.replace(**{"estimation.pose_disturbance": "kick"})))
        assert _same(default, jump)
        assert not _same(kick, jump)


def test_a_batch_mixing_jumps_and_kicks_gives_each_run_as_alone():
    jump = load_scenario("current").replace(duration=10.0)
    kick = jump.replace(**{"estimation.pose_disturbance": "kick"})
    both = simulate([kick, jump], progress=False, log=None)
    for sc, res in zip((kick, jump), both):
        assert _same(res.metrics, simulate([sc], progress=False, log=None)[0].metrics)


@pytest.mark.slow
def test_the_kick_lets_the_leaders_rope_carry_the_disturbance():
    # current, 60 s: the jump slackens the leader's rope half the time; the kick a fraction of that
    cur = load_scenario("current").replace(duration=60.0)
    kick, jump = (simulate([s], progress=False, log=None)[0].metrics["payload"]["cables"][0]
                  for s in (cur.replace(**{"estimation.pose_disturbance": "kick"}), cur))
    assert jump["slack_fraction"] > 0.4
    assert kick["slack_fraction"] < 0.6 * jump["slack_fraction"]
    assert kick["snaps"] < 0.6 * jump["snaps"]


@pytest.mark.slow
def test_peak_tension_converges_with_the_timestep_under_the_noise_where_the_ropes_stay_taut():
    # current (disturbance, noise, sea current) with a 30 % heavy payload, 30 s: kicked, its ropes never
    # go slack, and every cable's peak is within 5 % of its value at a quarter of the timestep (measured:
    # 1 %); the same run with the pose jumps snaps its ropes and fails the slack-sling criterion
    heavy = {"payload.net_buoyancy_fraction": -0.3, "estimation.pose_disturbance": "kick"}
    sc = load_scenario("current", heavy).replace(duration=30.0)
    a, b = (simulate([s], progress=False, log=None)[0].metrics["payload"]
            for s in (sc, sc.replace(timestep=sc.timestep / 4)))
    for ca, cb in zip(a["cables"], b["cables"]):
        assert ca["snaps"] == cb["snaps"] == 0 and ca["slack_fraction"] == 0.0
        assert ca["peak_N"] == pytest.approx(cb["peak_N"], rel=0.05)
    assert a["slack_sling"]["ok"] and b["slack_sling"]["ok"]
    jump = simulate([sc.replace(**{"estimation.pose_disturbance": "jump"})], progress=False, log=None)[0]
    assert sum(c["snaps"] for c in jump.metrics["payload"]["cables"]) > 0
    assert not jump.metrics["payload"]["slack_sling"]["ok"]


@pytest.mark.parametrize("value", ["slide", "", 1])
def test_a_bad_pose_disturbance_is_refused_with_the_key_named(value):
    with pytest.raises(ScenarioError, match=r"estimation\.pose_disturbance"):
        load_scenario("current", {"estimation.pose_disturbance": value})
