"""The simulation (lfmujoco/sim.py): bad input to it, and to the parameter objects and the
scene it is built from, is rejected with a message naming the parameter, at the boundary of
what is allowed, and a rejected call changes nothing (formerly tests/physics/test_sim.py); the
same seed gives the same trajectory, a run in a batch is bit for bit the same run alone at
any thread count (formerly in tests/physics/test_scene.py), and each run has its own current
(formerly in tests/physics/test_engine.py)."""

import numpy as np
import pytest

from lfmujoco.params import Minerva, Payload, Water
from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation


@pytest.mark.parametrize(
    "make,name",
    [
        (lambda: Minerva(rigid_mass=0.0), "Minerva.rigid_mass"),
        (lambda: Minerva(rigid_mass=-460.0), "Minerva.rigid_mass"),
        (lambda: Minerva(rigid_inertia=(1.0, 0.0, 1.0)), "Minerva.rigid_inertia"),
        (lambda: Minerva(hull_size=(1.44, 0.82)), "Minerva.hull_size"),
        (lambda: Minerva(added_mass=(293.0, 302.0, -1.0, 52.0, 52.0, 57.0)), "Minerva.added_mass"),
        (lambda: Minerva(thrust_limit=0.0), "Minerva.thrust_limit"),
        (lambda: Water(density=0.0), "Water.density"),
        (lambda: Payload(net_buoyancy_fraction=-1.0), "Payload.net_buoyancy_fraction"),
        (lambda: Payload(cog_below_cob=0.25), "Payload.cog_below_cob"),  # half the 0.5 m side
        (lambda: build_scene(0), "n_hulls"),
        (lambda: build_scene(2, timestep=0.0101), "timestep"),
        (lambda: build_scene(2, timestep=0.0), "timestep"),
        (lambda: build_scene(2, coriolis="none"), "coriolis"),
    ],
)
def test_rejected_with_the_parameter_named(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_just_inside_the_boundaries_is_accepted():
    Payload(cog_below_cob=0.2499)
    Payload(net_buoyancy_fraction=-0.999)
    assert build_scene(1, payload=False, timestep=0.01).model.opt.timestep == 0.01


@pytest.fixture()
def sim():
    with Simulation(build_scene(2, payload=False), n_runs=2) as s:
        s.reset()
        yield s


def test_thrust_at_the_limit_is_accepted_and_beyond_it_rejected_not_clipped(sim):
    sim.set_thrust("leader", [0, 0, 0, 300.0, -300.0])  # the 300 N operating limit, exactly
    np.testing.assert_array_equal(sim.thrust("leader"), [[0, 0, 0, 300, -300]] * 2)
    with pytest.raises(ValueError, match="300"):
        sim.set_thrust("leader", [0, 0, 0, 300.001, 0])
    with pytest.raises(ValueError, match="300"):
        sim.set_thrust(None, np.full((2, 2, 5), -300.001))
    np.testing.assert_array_equal(sim.thrust("leader"), [[0, 0, 0, 300, -300]] * 2)  # unchanged
    with pytest.raises(ValueError, match="hull"):
        sim.set_thrust("nobody", [0] * 5)
    with pytest.raises(ValueError, match="forces"):
        sim.set_thrust("leader", [0] * 4)
    with pytest.raises(ValueError, match="forces"):
        sim.set_thrust(None, np.zeros((2, 5)))
    with pytest.raises(ValueError, match="forces"):
        sim.set_thrust("leader", [0, 0, np.nan, 0, 0])


def test_per_run_thrust_reaches_each_run(sim):
    f = np.array([[0, 0, 0, 50.0, 50.0], [0, 0, 0, -50.0, -50.0]])
    sim.set_thrust("follower", f)
    np.testing.assert_array_equal(sim.thrust("follower"), f)
    np.testing.assert_array_equal(sim.thrust("leader"), 0.0)
    sim.step(100)
    u = sim.hull_state("follower").nu[:, 0]
    assert u[0] > 0.05 and u[1] < -0.05


def test_apply_thrust_checks_every_hull_before_applying_any(sim):
    with pytest.raises(ValueError, match="follower"):
        sim.apply_thrust({"leader": [0, 0, 0, 100, 100], "follower": [0, 0, 0, 400, 0]}, duration=1.0)
    np.testing.assert_array_equal(sim.thrust("leader"), 0.0)  # the valid one was not applied either
    np.testing.assert_array_equal(sim.time, [0.0, 0.0])  # and no time passed
    with pytest.raises(ValueError, match="duration"):
        sim.apply_thrust({"leader": [0] * 5}, duration=0.004)  # under one 0.01 s step
    with pytest.raises(ValueError, match="duration"):
        sim.apply_thrust({"leader": [0] * 5}, duration=0.0)
    sim.apply_thrust({"leader": [0] * 5}, duration=0.006)  # rounds to one step
    np.testing.assert_allclose(sim.time, [0.01, 0.01])


def test_step_needs_at_least_one_step_and_the_hydrodynamics(sim):
    with pytest.raises(ValueError, match="nstep"):
        sim.step(0)
    with pytest.raises(TypeError, match="nstep"):
        sim.step(1.5)
    sim.step(1)
    np.testing.assert_allclose(sim.time, [0.01, 0.01])
    outside = Simulation(build_scene(1, payload=False))
    outside.reset()
    with pytest.raises(RuntimeError, match="with"):
        outside.step(1)


def test_reset_and_queries_reject_unknown_names_and_bad_shapes(sim):
    with pytest.raises(ValueError, match="poses"):
        sim.reset({"nobody": (0, 0, 0)})
    with pytest.raises(ValueError, match="poses"):
        sim.reset({"leader": (0, 0)})
    with pytest.raises(ValueError, match="poses"):
        sim.reset(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="hull"):
        sim.hull_state("payload")  # no payload in this scene
    with pytest.raises(ValueError, match="body"):
        sim.qpos("nobody")
    with pytest.raises(ValueError, match="run"):
        sim.data(2)
    with pytest.raises(ValueError, match="quaternion"):
        sim.set_pose("leader", [0, 0, 0], [0, 0, 0, 0])


def test_qpos_and_qvel_are_views_of_every_run(sim):
    q, v = sim.qpos("follower"), sim.qvel("follower")
    assert q.shape == (2, 7) and v.shape == (2, 6)
    q[1, 0] = -3.0  # write run 1's follower x through the view
    v[0, 5] = 0.25
    assert sim.data(1).qpos[7] == -3.0 and sim.data(0).qpos[7] == pytest.approx(-4.24)
    assert sim.data(0).qvel[11] == 0.25 and sim.data(1).qvel[11] == 0.0


def test_current_is_set_in_the_constructor_and_read_only():
    scene = build_scene(1, payload=False)
    with pytest.raises(ValueError, match="current"):
        Simulation(scene, current=(float("nan"), 0, 0))
    with pytest.raises(ValueError, match="current"):
        Simulation(scene, n_runs=2, current=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n_runs"):
        Simulation(scene, n_runs=0)
    with pytest.raises(ValueError, match="scenes"):
        Simulation(scene, n_runs=2, scenes=[scene])
    sim = Simulation(scene, n_runs=2, current=[[0.1, 0, 0], [0, -0.2, 0]])
    np.testing.assert_array_equal(sim.current, [[0.1, 0, 0], [0, -0.2, 0]])
    with pytest.raises(AttributeError):
        sim.current = (0.3, 0.0, 0.0)
    sim.current[0, 0] = 5.0  # a copy: writing to it changes nothing
    np.testing.assert_array_equal(sim.current, [[0.1, 0, 0], [0, -0.2, 0]])
    np.testing.assert_array_equal(Simulation(scene).current, [[0.0, 0.0, 0.0]])  # default: still water


def test_the_current_of_each_run_is_its_own():
    scene = build_scene(1, payload=False)
    with Simulation(scene, 3, current=[[0, 0, 0], [0.2, 0, 0], [0, -0.3, 0]]) as sim:
        sim.reset()
        sim.step(6000)
        v = sim.qvel("leader")[:, :3]
    np.testing.assert_allclose(v[0], 0.0, atol=1e-9)
    assert v[1, 0] == pytest.approx(0.2, rel=0.05) and abs(v[1, 1]) < 1e-6
    assert v[2, 1] == pytest.approx(-0.3, rel=0.05)


def _random_run(scene, seed, periods=20):
    rng = np.random.default_rng(seed)
    return rng.uniform(-300, 300, (periods, len(scene.hulls), 5))


def test_same_seed_same_trajectory():
    scene = build_scene(2, payload=True)

    def run(seed):
        thrust = _random_run(scene, seed)
        with Simulation(scene) as sim:
            sim.reset()
            for f in thrust:
                sim.set_thrust(None, f[None])
                sim.step(10)
            return sim.data(0).qpos.copy()

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


@pytest.mark.parametrize("nthread", [1, 2])
def test_a_run_in_a_batch_is_bit_identical_to_the_same_run_alone(nthread):
    scene = build_scene(2, payload=True)
    seeds = [3, 4, 5]
    thrust = np.stack([_random_run(scene, s) for s in seeds], axis=1)  # (periods, runs, hulls, 5)
    currents = np.array([[0.0, 0.0, 0.0], [0.2, -0.1, 0.0], [-0.1, 0.0, 0.05]])
    with Simulation(scene, n_runs=3, current=currents, nthread=nthread) as batch:
        batch.reset()
        for f in thrust:
            batch.set_thrust(None, f)
            batch.step(10)
        together = np.stack([batch.data(r).qpos.copy() for r in range(3)])
    for r in range(3):
        with Simulation(scene, current=currents[r]) as sim:
            sim.reset()
            for f in thrust[:, r]:
                sim.set_thrust(None, f[None])
                sim.step(10)
            np.testing.assert_array_equal(sim.data(0).qpos, together[r], err_msg=f"run {r}")
    assert not np.array_equal(together[0], together[1])
