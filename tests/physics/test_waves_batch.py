"""The waves of many runs at once (lfmujoco.waves.batch_velocity, batch_elevation, and
lfmujoco.sea.SeaWaves, which the record uses every control period): bit for bit each run's
own WaveField.velocity and elevation, the NumPy reference."""

import math

import numpy as np
import pytest

from lfmujoco import waves
from lfmujoco.scenario import load_scenario
from lfmujoco.sea import SeaWaves, wave_field


def _fields(rng, n_runs):
    """Fields of every kind: the `waves` scenario's, short- and long-crested, finite and deep
    water, surfaces at different heights."""
    spec = load_scenario("waves").variants()[0].sea.waves
    out = [wave_field(spec, np.random.SeedSequence(int(rng.integers(2**31))))]
    while len(out) < n_runs:
        sp = waves.Spectrum(hs_m=float(rng.uniform(0.5, 4)), tp_s=float(rng.uniform(4, 12)),
                            spreading_s=[math.inf, 0.0, 2.0, 10.0][len(out) % 4])
        h = math.inf if len(out) % 3 == 0 else float(rng.uniform(5.0, 100.0))
        out.append(waves.WaveField.from_spectrum(sp, 64, np.random.default_rng(int(rng.integers(2**31))),
                                                 water_depth=h, surface_z=float(rng.uniform(-5.0, 30.0))))
    return out


def _points(rng, fields, n_bodies):
    """(n_runs, n_bodies, 3): anywhere across 600 m, from the surface itself to 40 m below it
    (or the seabed), one body exactly at the surface."""
    pts = []
    for f in fields:
        depth = min(40.0, f.water_depth)
        p = np.column_stack([rng.uniform(-300, 300, n_bodies), rng.uniform(-300, 300, n_bodies),
                             f.surface_z - rng.uniform(0.0, depth, n_bodies)])
        p[0, 2] = f.surface_z
        pts.append(p)
    return np.stack(pts)


@pytest.mark.parametrize("n_runs, n_bodies", [(1, 1), (1, 3), (4, 1), (5, 3), (7, 4)])
def test_batch_velocity_and_elevation_are_bit_for_bit_each_field_s_own(n_runs, n_bodies):
    rng = np.random.default_rng(100 * n_runs + n_bodies)
    for _ in range(20):
        fields = _fields(rng, n_runs)
        tables = np.stack([f.table() for f in fields])
        depth = np.array([f.water_depth for f in fields])
        top = np.array([f.surface_z for f in fields])
        pts, t = _points(rng, fields, n_bodies), rng.uniform(0.0, 2000.0, n_runs)
        got = waves.batch_velocity(tables, depth, top, pts, t)
        want = np.stack([f.velocity(pts[r], float(t[r])) for r, f in enumerate(fields)])
        assert got.shape == want.shape == (n_runs, n_bodies, 3)
        assert np.array_equal(got, want)  # bit for bit, not merely close
        e_got = waves.batch_elevation(tables, (0.0, 0.0), t)
        e_want = np.array([float(f.elevation(np.zeros(2), float(t[r]))) for r, f in enumerate(fields)])
        assert np.array_equal(e_got, e_want)
        xy = rng.uniform(-300, 300, 2)
        assert np.array_equal(waves.batch_elevation(tables, xy, t),
                              [float(f.elevation(xy, float(t[r]))) for r, f in enumerate(fields)])


def test_sea_waves_record_is_each_field_s_own_and_nan_for_the_runs_left_out():
    base = load_scenario("waves").variants()
    scenarios = [base[0], base[1], base[2], base[0].replace(seed=7)]
    from lfmujoco.loop import Episode

    with Episode(scenarios, log=None) as ep:
        sw = ep.waves
        assert isinstance(sw, SeaWaves)
        rng = np.random.default_rng(3)
        pts = np.stack([_points(rng, [f], len(sw.names))[0] for f in sw.fields])
        t = rng.uniform(0.0, 200.0, len(scenarios))
        rows = np.array([True, False, True, True])
        u, e = sw.velocity(pts, t, rows), sw.elevation((0.0, 0.0), t, rows)
        for r, f in enumerate(sw.fields):
            if rows[r]:
                assert np.array_equal(u[r], f.velocity(pts[r], float(t[r])))
                assert e[r] == float(f.elevation(np.zeros(2), float(t[r])))
            else:
                assert np.isnan(u[r]).all() and np.isnan(e[r])
        assert np.array_equal(sw.velocity(pts, t), np.stack([f.velocity(pts[r], float(t[r]))
                                                             for r, f in enumerate(sw.fields)]))
        # a reset of some runs redraws their fields, and the record follows them
        sw.reset(np.array([True, False, False, False]), [np.random.SeedSequence(99), None, None, None])
        assert np.array_equal(sw.velocity(pts, t)[0], sw.fields[0].velocity(pts[0], float(t[0])))
        assert np.array_equal(sw.tables(), np.stack([f.table() for f in sw.fields]))
