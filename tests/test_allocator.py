"""Saturating allocation on its own, no MuJoCo: T_a built by hand from Table 1."""

import math

import numpy as np
import pytest

from lfmujoco.controllers.allocation import ThrustAllocator

S, C = math.sin(math.radians(10)), math.cos(math.radians(10))
POSITIONS = [(0.17, 0, 0), (0, 0.2, 0), (0, -0.2, 0), (-0.54, 0.3, 0), (-0.54, -0.3, 0)]  # Table 1
DIRECTIONS = [(0, 1, 0), (0, 0, 1), (0, 0, 1), (C, -S, 0), (C, S, 0)]  # eq. (15) columns


@pytest.fixture(scope="module")
def matrix():
    return np.array([np.concatenate([d, np.cross(r, d)]) for r, d in zip(POSITIONS, DIRECTIONS)]).T


def test_round_trip_of_random_wrenches(matrix):
    rng = np.random.default_rng(0)
    alloc = ThrustAllocator(matrix, limit=1e9)
    for _ in range(50):
        h, v = rng.normal(0, 100, 3), rng.normal(0, 50, 2)
        out = alloc.allocate(h, v)
        np.testing.assert_allclose(out.wrench_applied[[0, 1, 5]], h, atol=1e-9)
        np.testing.assert_allclose(out.wrench_applied[[2, 3]], v, atol=1e-9)
        np.testing.assert_allclose(matrix @ out.forces, out.wrench_applied, atol=1e-9)


def test_clip_changes_the_wrench_direction_and_scale_keeps_it(matrix):
    request = np.array([50.0, 600.0, 0.0])  # mostly sway: thruster 1 saturates
    clip = ThrustAllocator(matrix, limit=300.0, saturation="clip").allocate(request)
    scale = ThrustAllocator(matrix, limit=300.0, saturation="scale").allocate(request)
    for out in (clip, scale):
        assert out.saturated[0] and np.max(np.abs(out.forces)) == pytest.approx(300.0)
    assert abs(clip.wrench_applied[5]) > 10.0  # an unasked yaw moment
    applied = scale.wrench_applied[[0, 1, 5]]
    np.testing.assert_allclose(applied / np.linalg.norm(applied), request / np.linalg.norm(request), atol=1e-12)


def test_unknown_saturation_mode_is_rejected(matrix):
    with pytest.raises(ValueError, match="saturation"):
        ThrustAllocator(matrix, saturation="squash")
