"""Thruster faults ([[faults]]): a dead thruster gives nothing from its start on, in the
physics; with the fault known the allocator meets every wrench the other thrusters can
give; unknown, the delivered-force feedback brings the follower back to its station
(and how long that takes); bad faults are refused naming the key."""

import numpy as np
import pytest

from lfmujoco.controllers.allocation import ThrusterFaults, ThrusterResponse, ThrustAllocator
from lfmujoco.loop import Episode, simulate
from lfmujoco.scenario import ScenarioError, load_scenario
from lfmujoco.scene import build_scene
from lfmujoco.thrusters import thrust_allocation_matrix

DEAD = dict(hull="follower", thruster=1, start_s=10.0, kind="dead")


def _short(**over):
    return load_scenario("current", {"duration": 20.0, "payload.enabled": False, **over})


@pytest.mark.parametrize("lag", [{}, {"thrusters": "realistic"}])
def test_a_dead_thruster_gives_zero_force_from_its_start_on(lag):
    sc = _short(faults=[DEAD], **lag)
    with Episode([sc], log="memory") as ep:
        while not ep.done:
            t = ep.steps[0] * ep.period
            ep.apply(ep.decide())
            physics = ep.sim.thruster_forces()[0, 1, 0]
            assert t < 10.0 or physics == 0.0  # the physics' force, from the fault's first period on
            ep.advance()
            assert t < 10.0 or ep.sim.thruster_forces()[0, 1, 0] == 0.0
        rec = ep.finish()[0].records
    f1 = rec["hull"][:, 1]["forces"][:, 0]
    assert np.all(f1[rec["t"] >= 10.0] == 0.0)
    assert np.abs(f1[rec["t"] < 10.0]).max() > 1.0  # it worked before


def test_stuck_and_weak_thrusters_do_what_they_say():
    f = ThrusterFaults(2, 2, [[dict(hull=0, thruster=4, start_s=5.0, kind="stuck", value=-40.0)],
                              [dict(hull=1, thruster=2, start_s=0.0, kind="weak", fraction=0.25)]])
    u = np.full((2, 2, 5), 100.0)
    before, after = f.effective(u, np.array([4.9, 4.9])), f.effective(u, np.array([5.0, 5.0]))
    assert before[0, 0, 3] == 100.0 and after[0, 0, 3] == -40.0
    assert before[1, 1, 1] == 25.0 and after[1, 1, 1] == 25.0
    assert np.count_nonzero(after != 100.0) == 2  # no other thruster touched


def _matrix():
    return thrust_allocation_matrix(build_scene(1, payload=False).model, "leader")


@pytest.mark.parametrize("thruster", [1, 4, 2])
def test_known_fault_the_allocator_meets_every_wrench_the_others_can_give(thruster):
    """Wrenches made of the remaining thrusters within their limits: T_a f with the dead
    thruster's f = 0. The allocator, told, gives each exactly, within the limits."""
    T = _matrix()
    n = 400
    alloc = ThrustAllocator(T, response=ThrusterResponse(300.0))
    faults = ThrusterFaults(n, 1, [[dict(hull=0, thruster=thruster, start_s=0.0, kind="dead", known=True)]] * n)
    rng = np.random.default_rng(3)
    f = rng.uniform(-300.0, 300.0, (n, 1, 5))
    f[..., thruster - 1] = 0.0
    wrench = f @ T.T  # (n, 1, 6)
    lower, upper = faults.known_bounds(np.full((n, 1, 5), -300.0), np.full((n, 1, 5), 300.0), np.zeros(n))
    out = alloc.allocate(wrench[..., [0, 1, 5]], wrench[..., [2, 3]], lower=lower, upper=upper)
    np.testing.assert_allclose(out.wrench_applied, wrench, atol=1e-8)
    assert np.all(out.forces[..., thruster - 1] == 0.0)
    assert np.all(np.abs(out.forces) <= 300.0)


@pytest.mark.slow
def test_unknown_fault_the_delivered_force_feedback_brings_the_follower_back_to_station():
    """faults, unknown: the sway thruster dies at 80 s; the follower is pushed off station
    (4.7 m at most on seed 0) and is back within 1 m by 180 s (measured: 177.1 s, 97 s
    after the fault), and stays there."""
    sc = load_scenario("faults").variants()[0]
    assert sc.label == "unknown" and not sc.faults[0].known
    r = simulate(sc, progress=False)
    rec = r.records
    t = rec["t"]
    err = np.linalg.norm(rec["hull"][:, 1]["eta"][:, :2] - rec["follower"][:, 0]["desired_pose"][:, :2], axis=1)
    assert err[t < 80.0].max() < 0.1  # on station before
    assert err[(t >= 80.0) & (t < 100.0)].max() > 2.0  # knocked off by the fault
    assert np.all(err[t >= 180.0] < 1.0)  # back
    f = r.metrics["followers"][0]
    assert f["degraded"] == [{"thruster": 1, "kind": "dead", "from_s": 80.0, "known": False}]
    assert "degraded" not in r.metrics["leader"] or r.metrics["leader"]["degraded"] == []


def test_no_faults_no_degraded_key():
    m = simulate(_short(duration=1.0), progress=False).metrics
    assert "degraded" not in m["followers"][0] and "degraded" not in m["leader"]


@pytest.mark.parametrize("fault, key", [
    (dict(DEAD, thruster=6), r"faults\.0\.thruster"),
    (dict(DEAD, hull="ghost"), r"faults\.0\.hull"),
    (dict(DEAD, start_s=20.0), r"faults\.0\.start_s"),
    (dict(DEAD, kind="weak", fraction=1.5), r"faults\.0\.fraction"),
    (dict(DEAD, kind="stuck", value_N=400.0), r"faults\.0\.value_N"),
    (dict(DEAD, kind="melted"), r"faults\.0\.kind"),
])
def test_bad_faults_are_refused_naming_the_key(fault, key):
    with pytest.raises(ScenarioError, match=key):
        _short(faults=[fault])
