"""The surface check's bound (lfmujoco.sea.SeaWaves.breaches): it answers as the exact box
test, lfmujoco.sea.surface_breaches(body_tops(...)), for every pose, near the surface or not,
tilted or not, with quaternions off unit length and with non-finite states."""

import numpy as np

from lfmujoco.loop import Episode
from lfmujoco.scenario import load_scenario
from lfmujoco.sea import body_tops, surface_breaches


def _unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_the_bound_answers_as_the_exact_test_for_every_pose():
    runs = [load_scenario("waves").variants()[0], load_scenario("waves").variants()[1].replace(seed=4)]
    with Episode(runs, log=None) as ep:
        sw = ep.waves
    n_runs, n_bodies = sw.half_extents.shape[:2]
    rng = np.random.default_rng(0)
    reach = np.linalg.norm(sw.half_extents, axis=-1)
    seen = {"none": 0, "breach": 0}
    for trial in range(3000):
        # the bodies' centres from 3 half-diagonals below the surface to one above it
        z = sw.surface_z[:, None] - reach * rng.uniform(-1.0, 3.0, (n_runs, n_bodies))
        if trial % 2:  # or anywhere deep
            z = sw.surface_z[:, None] - rng.uniform(0.0, 40.0, (n_runs, n_bodies))
        p = np.concatenate([rng.uniform(-50, 50, (n_runs, n_bodies, 2)), z[..., None]], axis=-1)
        q = _unit(rng.normal(size=(n_runs, n_bodies, 4)))
        if trial % 5 == 0:  # level bodies, as most of a run
            q = np.broadcast_to([1.0, 0.0, 0.0, 0.0], q.shape).copy()
        if trial % 7 == 0:  # off unit length, within the bound's reach and beyond it
            q = q * np.sqrt(rng.uniform(0.4, 2.5, (n_runs, n_bodies, 1)))
        if trial % 97 == 0:
            p[rng.integers(n_runs), rng.integers(n_bodies), rng.integers(3)] = [np.nan, np.inf][trial % 2]
        got = sw.breaches(p, q)
        want = surface_breaches(body_tops(p, q, sw.half_extents), sw.surface_z, sw.names)
        assert got == want, (trial, p, q)
        for w in want:
            seen["none" if w is None else "breach"] += 1
    assert seen["none"] > 1000 and seen["breach"] > 500  # both answers were tested


def test_a_tilted_body_whose_corner_but_not_centre_reaches_the_surface_is_caught():
    runs = [load_scenario("waves").variants()[0]]
    with Episode(runs, log=None) as ep:
        sw = ep.waves
    n_bodies = sw.half_extents.shape[1]
    e = sw.half_extents[0, 0]
    p = np.zeros((1, n_bodies, 3))
    p[..., 2] = sw.surface_z[0] - 10.0
    q = np.broadcast_to([1.0, 0.0, 0.0, 0.0], (1, n_bodies, 4)).copy()
    # the leader pitched 45 deg: its top rises above its level height, z + e_z
    q[0, 0] = [np.cos(np.pi / 8), 0.0, np.sin(np.pi / 8), 0.0]
    top = float(body_tops(p, q, sw.half_extents)[0, 0]) - p[0, 0, 2]
    assert top > e[2] + 0.1
    p[0, 0, 2] = sw.surface_z[0] - 0.5 * (top + e[2])  # level, it would stay below
    assert sw.breaches(p, q)[0] is not None and "leader" in sw.breaches(p, q)[0]
    q[0, 0] = [1.0, 0.0, 0.0, 0.0]
    assert sw.breaches(p, q) == [None]


def test_a_quaternion_far_off_unit_length_goes_to_the_exact_test():
    """body_tops reads R_z from q as it is: |q|^2 = 4 upside down gives R_zz = 1 - 2 |q|^2 = -7,
    a top 7 e_z above the centre, beyond the bound's 2 |e|: the exact test must decide."""
    runs = [load_scenario("waves").variants()[0]]
    with Episode(runs, log=None) as ep:
        sw = ep.waves
    n_bodies = sw.half_extents.shape[1]
    e = sw.half_extents[0, 0]
    p = np.zeros((1, n_bodies, 3))
    p[..., 2] = sw.surface_z[0] - 10.0
    q = np.broadcast_to([1.0, 0.0, 0.0, 0.0], (1, n_bodies, 4)).copy()
    q[0, 0] = [0.0, 2.0, 0.0, 0.0]
    p[0, 0, 2] = sw.surface_z[0] - 0.5 * (2.0 * np.linalg.norm(e) + 7.0 * e[2])  # between the two
    assert p[0, 0, 2] + 2.0 * np.linalg.norm(e) < sw.surface_z[0]
    assert sw.breaches(p, q) == surface_breaches(body_tops(p, q, sw.half_extents), sw.surface_z, sw.names)
    assert sw.breaches(p, q)[0] is not None
