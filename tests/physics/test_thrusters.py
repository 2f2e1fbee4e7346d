"""The thrusters as the compiled model has them (lfmujoco/thrusters.py): T_a from the
thruster sites (eq. (13)-(16), Table 1), and the allocator and MuJoCo agreeing on it."""

import math

import numpy as np
import pytest

from lfmujoco.controllers.allocation import ThrustAllocator
from lfmujoco.thrusters import thrust_allocation_matrix, thruster_ids
from lfmujoco.params import Minerva
from lfmujoco.scene import build_scene

S, C = math.sin(math.radians(10)), math.cos(math.radians(10))


@pytest.fixture(scope="module")
def matrix():
    return thrust_allocation_matrix(build_scene(2, payload=False).model, "follower")


def test_matrix_is_eq_15_with_the_yaw_sign_of_thruster_4_corrected(matrix):
    lx4, ly4, lx5, ly5 = -0.54, 0.3, -0.54, -0.3
    paper = np.array(
        [
            [0, 0, 0, C, C],
            [1, 0, 0, -S, S],
            [0, 1, 1, 0, 0],
            [0, 0.2, -0.2, 0, 0],
            [0, 0, 0, 0, 0],
            [0.17, 0, 0, lx4 * S + ly4 * C, lx5 * S - ly5 * C],
        ]
    )
    diff = np.argwhere(~np.isclose(matrix, paper, atol=1e-9))
    assert diff.tolist() == [[5, 3]]  # only thruster 4's yaw entry
    assert matrix[5, 3] == pytest.approx(lx4 * -S - ly4 * C)  # r x F: x Fy - y Fx
    assert matrix[5, 3] == pytest.approx(-matrix[5, 4])


def test_each_block_maps_a_unit_wrench_back_exactly(matrix):
    alloc = ThrustAllocator(matrix)
    for i in range(3):
        e = np.eye(3)[i]
        out = alloc.allocate(e)
        np.testing.assert_allclose(out.wrench_applied[[0, 1, 5]], e, atol=1e-12)
        np.testing.assert_allclose(out.wrench_applied[[2, 3]], 0, atol=1e-12)
    for i in range(2):
        e = np.eye(2)[i]
        out = alloc.allocate(np.zeros(3), e)
        np.testing.assert_allclose(out.wrench_applied[[2, 3]], e, atol=1e-12)
        np.testing.assert_allclose(out.wrench_applied[[0, 1, 5]], 0, atol=1e-12)


def test_requests_beyond_300N_saturate_per_thruster_and_say_so(matrix):
    alloc = ThrustAllocator(matrix)  # defaults: 300 N, priority
    assert alloc.limit == 300.0 and alloc.saturation == "priority"
    out = alloc.allocate([1000.0, 0.0, 0.0])
    np.testing.assert_allclose(out.forces[[3, 4]], 300.0)
    np.testing.assert_array_equal(out.saturated, [False, False, False, True, True])
    assert out.wrench_applied[0] == pytest.approx(600 * C)
    assert out.wrench_requested[0] == 1000.0
    assert not alloc.allocate([100.0, 20.0, 5.0]).any_saturated
    # at the boundary: 600 cos(10 deg) N of surge is exactly 300 N on thrusters 4 and 5
    assert not alloc.allocate([600 * C * (1 - 1e-12), 0.0, 0.0]).any_saturated
    assert alloc.allocate([600 * C * (1 + 1e-9), 0.0, 0.0]).saturated.tolist() == [False, False, False, True, True]


def test_the_simulated_hull_feels_the_wrench_the_allocator_reports(matrix):
    # MuJoCo's own actuator force (from the thruster sites) equals T_a f at rest, in
    # the free joint's coordinates: world force, body-frame moment (heading 0 here).
    import mujoco

    scene = build_scene(2, payload=False)
    out = ThrustAllocator(matrix).allocate([120.0, -80.0, 25.0], [60.0, -10.0])
    d = mujoco.MjData(scene.model)
    d.ctrl[5:10] = out.forces  # the follower's thrusters
    mujoco.mj_forward(scene.model, d)
    np.testing.assert_allclose(d.qfrc_actuator[6:12], out.wrench_applied, atol=1e-9)
    np.testing.assert_allclose(d.qfrc_actuator[:6], 0.0, atol=1e-12)


def test_matrix_follows_the_model_not_a_table():
    moved = Minerva(
        thrusters=tuple(
            t if t.name != "t1" else type(t)("t1", (0.5, 0.0, 0.0), (0.0, 1.0, 0.0))
            for t in Minerva().thrusters
        )
    )
    m = thrust_allocation_matrix(build_scene(1, payload=False, minerva=moved).model, "leader")
    assert m[5, 0] == pytest.approx(0.5)


def test_bad_allocator_input_is_rejected(matrix):
    with pytest.raises(ValueError, match="limit"):
        ThrustAllocator(matrix, limit=0)
    with pytest.raises(ValueError, match="6x5"):
        ThrustAllocator(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="horizontal"):
        ThrustAllocator(matrix).allocate([1.0, 2.0])
    with pytest.raises(ValueError, match="hull"):
        thrust_allocation_matrix(build_scene(1, payload=False).model, "follower")


def test_thruster_ids_are_each_hull_s_named_actuators_and_their_sites():
    import mujoco

    model = build_scene(2, payload=False).model
    actuators, sites = thruster_ids(model, ("leader", "follower"))
    assert actuators.shape == sites.shape == (2, 5)
    for h, hull in enumerate(("leader", "follower")):
        for i in range(5):
            assert model.actuator(int(actuators[h, i])).name == f"{hull}/thruster{i + 1}"
            assert model.site(int(sites[h, i])).name == f"{hull}/thruster{i + 1}"
            assert model.actuator_trntype[actuators[h, i]] == mujoco.mjtTrn.mjTRN_SITE
    with pytest.raises(ValueError, match="'follower'"):
        thruster_ids(build_scene(1, payload=False).model, ("leader", "follower"))
