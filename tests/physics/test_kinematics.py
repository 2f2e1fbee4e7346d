"""Frames and orientation against scipy's Rotation (an independent implementation), and
"upright" judged by the body z-axis, not by one Euler angle."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lfmujoco import kinematics as k

RNG = np.random.default_rng(7)
EULER = np.column_stack([RNG.uniform(-math.pi, math.pi, 50), RNG.uniform(-1.4, 1.4, 50),
                         RNG.uniform(-math.pi, math.pi, 50)])  # roll, pitch, yaw


def _scipy_quat(euler):
    """MuJoCo's (w, x, y, z) of z-y-x roll, pitch, yaw, from scipy."""
    xyzw = Rotation.from_euler("ZYX", euler[:, ::-1]).as_quat()
    return np.column_stack([xyzw[:, 3], xyzw[:, :3]])


def test_quaternions_from_euler_match_scipy():
    q, ref = k.quat_from_euler(EULER), _scipy_quat(EULER)
    sign = np.sign((q * ref).sum(axis=1))[:, None]  # q and -q are one rotation
    np.testing.assert_allclose(q, sign * ref, atol=1e-12)


def test_euler_yaw_and_matrix_from_quaternions_match_scipy():
    q = _scipy_quat(EULER)
    np.testing.assert_allclose(k.euler_from_quat(q), EULER, atol=1e-10)
    np.testing.assert_allclose(k.yaw_from_quat(q), EULER[:, 2], atol=1e-10)
    xyzw = np.column_stack([q[:, 1:], q[:, 0]])
    np.testing.assert_allclose(k.quat_to_mat(q), Rotation.from_quat(xyzw).as_matrix(), atol=1e-12)


def test_tilt_is_the_angle_of_the_body_z_axis_from_up():
    q = _scipy_quat(EULER)
    z_axis = Rotation.from_quat(np.column_stack([q[:, 1:], q[:, 0]])).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(k.tilt_from_quat(q), np.arccos(np.clip(z_axis[:, 2], -1, 1)), atol=1e-7)


@pytest.mark.parametrize("euler, tilt_deg", [
    ((0.0, 0.0, 2.0), 0.0),              # a turn is not a tilt
    ((math.pi, 0.0, 0.0), 180.0),        # capsized in roll
    ((0.0, math.pi, 0.0), 180.0),        # capsized in pitch: roll and yaw read 0 or pi, pitch 0
    ((0.0, math.radians(8), 1.0), 8.0),
    ((math.radians(6), math.radians(8), -2.0), math.degrees(math.acos(math.cos(math.radians(6))
                                                                      * math.cos(math.radians(8))))),
])
def test_upright_is_judged_by_the_axis_not_one_euler_angle(euler, tilt_deg):
    q = k.quat_from_euler(np.array(euler))
    assert math.degrees(k.tilt_from_quat(q)) == pytest.approx(tilt_deg, abs=1e-9)


def test_a_hull_capsized_in_pitch_reads_upright_in_roll_but_not_in_tilt():
    q = k.quat_from_euler(np.array([0.0, math.pi, 0.0]))
    roll = k.euler_from_quat(q)[0]
    assert abs(math.sin(roll)) < 1e-9  # roll alone would call it upright (0) or capsized (pi) by luck
    assert k.tilt_from_quat(q) == pytest.approx(math.pi)


def test_planar_frames_are_inverse_rotations_by_psi():
    psi = RNG.uniform(-math.pi, math.pi, 20)
    v = RNG.normal(size=(20, 2))
    b = k.earth_to_body(psi, v)
    np.testing.assert_allclose(k.body_to_earth(psi, b), v, atol=1e-12)
    rot = Rotation.from_euler("z", psi[:, None]).apply(np.column_stack([b, np.zeros(20)]))[:, :2]
    np.testing.assert_allclose(rot, v, atol=1e-12)


@pytest.mark.parametrize("angle, wrapped", [(0.0, 0.0), (math.pi + 0.1, -math.pi + 0.1),
                                            (-math.pi - 0.1, math.pi - 0.1), (4 * math.pi + 0.3, 0.3),
                                            (-7.0, -7.0 + 2 * math.pi)])
def test_wrap_angle_into_minus_pi_pi(angle, wrapped):
    assert k.wrap_angle(angle) == pytest.approx(wrapped, abs=1e-12)
    assert -math.pi <= k.wrap_angle(angle) < math.pi + 1e-12


def test_mat_vec_gives_each_run_the_bits_it_gets_alone():
    m = RNG.normal(size=(64, 3, 3))
    v = RNG.normal(size=(64, 3))
    together = k.mat_vec(m, v)
    alone = np.array([k.mat_vec(m[i], v[i]) for i in range(64)])
    assert np.array_equal(together, alone)
    np.testing.assert_allclose(together, np.einsum("nij,nj->ni", m, v), rtol=1e-13)
