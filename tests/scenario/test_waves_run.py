"""The run's side of [sea.waves] (issue 33, parts 2 and 6), each part alone: the surface test on
given poses, the metrics from a given record, the record's dtype, and the loop's path (every
run's field drawn from its own seed, the wave velocity recorded at each body, the surface stop
at the start and during the run).

The loop's tests run the real field (lfmujoco.waves) and the physics' wave block
(Simulation.set_waves); each recorded value is checked against the field the run itself drew.
"""

import math

import numpy as np
import pytest

from lfmujoco.logs import record_dtype
from lfmujoco.metrics import replay
from lfmujoco.metrics.waves import significant_height
from lfmujoco.scenario import load_scenario
from lfmujoco.sea import body_half_extents, body_tops, surface_breaches, has_waves

WAVES = {"hs_m": 2.0, "tp_s": 8.0, "mission_depth_m": 20.0, "components": 8}


@pytest.fixture
def waves_module(monkeypatch):
    """The calls the runs make to Simulation.set_waves (the physics' wave block), recorded on
    their way through to the real method."""
    from lfmujoco.sim import Simulation

    calls = []
    real = Simulation.set_waves

    def spy(self, tables, water_depth=None, surface_z=None, **kw):
        calls.append((np.asarray(tables), water_depth, surface_z))
        return real(self, tables, water_depth, surface_z, **kw)

    monkeypatch.setattr(Simulation, "set_waves", spy)
    yield calls


def _scenario(**over):
    sc = load_scenario("nominal").replace(duration=2.0, **{"sea.waves": {**WAVES, **over.pop("waves", {})}})
    return sc.replace(**over) if over else sc


# -- the surface test, on given poses ------------------------------------------------------------
def test_a_box_top_follows_its_tilt():
    e = np.array([[0.72, 0.41, 0.40]])  # Minerva's half sizes, m
    up = [[1.0, 0.0, 0.0, 0.0]]
    assert body_tops([[0.0, 0.0, -1.0]], up, e)[0] == pytest.approx(-0.6)
    pitched = [[math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]]  # 90 deg about y: its length upright
    assert body_tops([[0.0, 0.0, -1.0]], pitched, e)[0] == pytest.approx(-1.0 + 0.72)
    r = math.radians(30.0) / 2  # 30 deg of roll: the half width and half height share the top
    assert body_tops([[0.0, 0.0, 0.0]], [[math.cos(r), math.sin(r), 0.0, 0.0]], e)[0] == pytest.approx(
        0.41 * math.sin(math.radians(30)) + 0.40 * math.cos(math.radians(30)))


def test_the_surface_breach_names_the_body_and_the_depth():
    names = ["leader", "follower", "payload"]
    zs = np.array([20.0, 20.0, 5.0])
    tops = np.array([[0.4, 0.4, -2.0], [19.99, 20.0, -2.0], [0.4, 0.4, 5.3]])
    out = surface_breaches(tops, zs, names)
    assert out[0] is None
    assert "hull 'follower' broke the surface" in out[1] and "z = 20.00 m" in out[1]
    assert "the payload broke the surface" in out[2] and "still surface at z = 5 m" in out[2]
    assert "sea.waves.mission_depth_m" in out[2]
    assert surface_breaches(np.array([[np.nan, 0.0, 0.0]]), [20.0], names)[0] is not None  # not finite: stop


def test_the_half_extents_are_the_hulls_and_the_payloads():
    sc = _scenario()
    from lfmujoco.geometry import team_geometry
    from lfmujoco.params import MINERVA

    e = body_half_extents(sc, team_geometry(sc))
    assert e.shape == (3, 3)  # leader, follower, payload
    np.testing.assert_allclose(e[0], np.array(MINERVA.hull_size) / 2)
    np.testing.assert_allclose(e[2], sc.payload.side / 2)


# -- the record and the metrics, from a given record ---------------------------------------------
def test_without_waves_the_record_is_unchanged():
    for payload in (False, True):
        for sea in (False, True):
            plain = record_dtype(2, 1, 3, payload, sea=sea)
            assert plain == record_dtype(2, 1, 3, payload, sea=sea, waves=False)
            waved = record_dtype(2, 1, 3, payload, sea=sea, waves=True)
            assert waved.names[:-2] == plain.names and waved.names[-2:] == ("wave_velocity", "wave_elevation")
            assert waved["wave_velocity"].shape == (2 + payload, 3)
            assert all(waved.fields[n][1] == plain.fields[n][1] for n in plain.names)  # every offset kept


def test_significant_height_of_a_record():
    t = np.arange(0.0, 400.0, 0.1)
    a = 0.7
    assert significant_height(a * np.cos(2 * np.pi * t / 8.0)) == pytest.approx(4 * a / math.sqrt(2), rel=1e-3)
    assert significant_height(3.0 + a * np.cos(2 * np.pi * t / 8.0)) == pytest.approx(4 * a / math.sqrt(2), rel=1e-3)
    assert math.isnan(significant_height(np.zeros(3), np.zeros(3, bool)))


def test_the_metrics_from_a_given_record():
    sc = _scenario()
    from lfmujoco.geometry import team_geometry

    g = team_geometry(sc)
    dtype = record_dtype(2, 1, 0, True, sea=True, waves=True)
    n = 4000
    rec = np.zeros(n, dtype)
    t = np.arange(n) * 0.1
    rec["t"] = t
    a = 1.0
    rec["wave_elevation"] = a * np.cos(2 * np.pi * t / 8.0)
    rec["wave_velocity"][:, 0, 0] = 0.3 * np.cos(0.7 * t)  # leader: RMS 0.3 / sqrt 2
    rec["wave_velocity"][:, 1, 2] = 0.2  # follower: a steady 0.2 up
    rec["wave_velocity"][:, 2] = 0.1  # payload: |u| = 0.1 sqrt 3
    m = replay(rec, sc, g)["sea"]["waves"]
    assert (m["hs_m"], m["tp_s"]) == (2.0, 8.0)
    assert m["measured_hs_m"] == pytest.approx(4 * a / math.sqrt(2), rel=1e-3)
    v = m["orbital_velocity_rms_mps"]
    assert list(v) == ["leader", "follower", "payload"]
    assert v["leader"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)
    assert v["follower"] == pytest.approx(0.2)
    assert v["payload"] == pytest.approx(0.1 * math.sqrt(3))


def test_no_waves_no_wave_metrics():
    res = replay(np.zeros(5, record_dtype(2, 1, 0, True, sea=True)), load_scenario("nominal").replace(
        **{"sea": {}}), __import__("lfmujoco.geometry").geometry.team_geometry(load_scenario("nominal")))
    assert "waves" not in res["sea"]


def test_the_timeseries_columns():
    from lfmujoco.outputs import timeseries_columns

    rec = np.zeros(3, record_dtype(2, 1, 0, True, sea=True, waves=True))
    rec["wave_velocity"][:, 2, 1] = 0.25
    rec["wave_elevation"] = -0.5
    cols = timeseries_columns(rec, ["leader", "follower"])
    for body in ("leader", "follower", "payload"):
        assert all(f"{body}_wave_{q}_mps" in cols for q in "xyz")
    np.testing.assert_array_equal(cols["payload_wave_y_mps"], 0.25)
    np.testing.assert_array_equal(cols["wave_elevation_m"], -0.5)
    plain = timeseries_columns(np.zeros(3, record_dtype(2, 1, 0, True, sea=True)), ["leader", "follower"])
    assert not any("wave" in c for c in plain)


# -- the loop's path -------------------------------------------------------------------------------
def test_each_run_draws_its_own_field_and_records_its_velocity(waves_module):
    from lfmujoco.loop import Episode, simulate

    runs = [_scenario(seed=0), _scenario(seed=1), _scenario(seed=0, waves={"heading_deg": 90.0})]
    assert all(has_waves(sc) for sc in runs)
    with Episode(runs) as ep:
        fields = list(ep.waves.fields)
        while not ep.done:
            ep.apply(ep.decide())
            ep.advance()
        results = ep.finish()
    assert not np.array_equal(fields[0].table(), fields[1].table())  # another seed, another sea
    tables, h, zs = waves_module[0]  # every run's own field went to the physics
    assert tables.shape == (3, 8, 6)
    np.testing.assert_array_equal(tables, np.stack([f.table() for f in fields]))
    np.testing.assert_array_equal(h, 40.0)
    np.testing.assert_array_equal(zs, 20.0)
    for r, res in enumerate(results):
        assert res.status == "completed"
        rec = res.records
        bodies = np.concatenate([rec["hull"]["position"], rec["payload"]["position"][:, None]], axis=1)
        for k in (0, len(rec) // 2, len(rec) - 1):  # what the run's own field gives at each body then
            np.testing.assert_allclose(rec["wave_velocity"][k], fields[r].velocity(bodies[k], rec["t"][k]),
                                       rtol=1e-12, atol=1e-15)
            assert rec["wave_elevation"][k] == pytest.approx(float(fields[r].elevation(np.zeros(2), rec["t"][k])))
        m = res.metrics["sea"]["waves"]
        assert m["hs_m"] == 2.0 and set(m["orbital_velocity_rms_mps"]) == {"leader", "follower", "payload"}
        assert m["orbital_velocity_rms_mps"]["payload"] > 0
    alone = simulate(runs[1], progress=False)  # the same run alone draws the same sea
    np.testing.assert_array_equal(alone.records["wave_velocity"], results[1].records["wave_velocity"])


def test_a_hull_at_the_surface_stops_the_run_at_the_start(waves_module):
    from lfmujoco.loop import simulate

    sc = _scenario(waves={"mission_depth_m": 0.3})  # Minerva's top is 0.4 m above z = 0
    res = simulate(sc, progress=False)
    assert res.status == "diverged"
    assert "hull 'leader' broke the surface" in res.reason and "z = 0.3 m" in res.reason
    assert res.metrics["partial"] is True and res.metrics["diverged"]["at_s"] == 0.0
    assert len(res.records) == 0  # stopped before its first period: no physics above the surface


def test_a_body_that_rises_to_the_surface_stops_the_run_during_it(waves_module):
    from lfmujoco.loop import Episode

    runs = [_scenario(seed=s, duration=6.0, **{"payload.enabled": False}) for s in (0, 1)]  # no cables to tear
    with Episode(runs) as ep:
        for k in range(40):
            if k in (10, 20):  # run 1's follower lifted under the surface: top 0.1 m below it, then 0.2 m above
                pos = ep.sim.body_state("follower").position.copy()
                pos[1, 2] = 20.0 - 0.4 + (-0.1 if k == 10 else 0.2)  # its half height is 0.4 m
                ep.sim.set_pose("follower", pos)
            if ep.done:
                break
            ep.apply(ep.decide())
            ep.advance()
        assert ep.status[0] == "completed" and ep.active[0]
        assert ep.status[1] == "diverged" and not ep.active[1]
        assert ep.reasons[1].startswith("hull 'follower' broke the surface"), ep.reasons[1]
        results = ep.finish()
    assert results[1].metrics["partial"] and results[1].metrics["diverged"]["at_s"] == pytest.approx(2.1)
    assert results[0].metrics["status"] == "completed"


# -- waves.png --------------------------------------------------------------------------------------
def test_the_measured_spectrum_integrates_to_the_variance_and_peaks_at_the_wave():
    from lfmujoco.plots import measured_spectrum

    dt, t = 0.1, np.arange(0.0, 200.0, 0.1)
    rng = np.random.default_rng(3)
    e = 0.8 * np.cos(2 * np.pi / 8.0 * t + 0.3) + 0.2 * rng.standard_normal(len(t))
    omega, s = measured_spectrum(e, dt)
    assert np.trapezoid(s, omega) == pytest.approx(np.var(e), rel=0.05)
    assert abs(omega[np.argmax(s)] - 2 * np.pi / 8.0) <= omega[1] - omega[0]  # within one bin
    assert omega[-1] == pytest.approx(np.pi / dt)  # up to Nyquist, in rad/s


def test_waves_png_is_drawn_for_a_run_with_waves_only(waves_module, tmp_path):
    from lfmujoco.loop import simulate
    from lfmujoco.plots import plot_waves, save_figures

    res = simulate(_scenario(duration=20.0), progress=False)
    fig = plot_waves(res)
    top, bottom = fig.axes[:2]
    assert "target" in top.get_legend_handles_labels()[1][0] and "measured" in top.get_legend_handles_labels()[1][1]
    assert len(bottom.lines) == 3  # leader, follower, payload
    written = {p.name for p in save_figures(res, tmp_path)}
    assert "waves.png" in written
    plain = simulate(load_scenario("nominal").replace(duration=1.0), progress=False)
    with pytest.raises(ValueError, match="sea.waves"):
        plot_waves(plain)


def test_the_sweeps_cells_take_the_waves_columns_only_when_present():
    from lfmujoco.metrics import cell_stats

    cols = ["m.leader.rmse_m.x", "m.sea.waves.measured_hs_m", "m.sea.waves.orbital_velocity_rms_mps.leader",
            "m.sea.waves.orbital_velocity_rms_mps.payload", "m.sea.waves.hs_m"]
    stats = cell_stats(cols)
    for c in cols[1:4]:
        assert stats[c] == "max"
    assert "m.sea.waves.hs_m" not in stats  # the target is the cell's own setting
    assert not any("waves" in c for c in cell_stats(["m.leader.rmse_m.x"]))
