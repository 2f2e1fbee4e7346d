"""The wave field alone (lfmujoco/waves.py), against closed forms of linear theory and the
target spectra (issue 33, part 4): no MuJoCo. The figures these tests measure are quoted in
docs/sea.md, "Waves at depth"."""

import dataclasses
import math
import pathlib
import re

import numpy as np
import pytest
from scipy import integrate, signal

from lfmujoco import waves
from lfmujoco.knowledge import NAVIGATION_STREAM
from lfmujoco.link import LINK_STREAM, USBL_STREAM, link_seed
from lfmujoco.sea import SEA_STREAM
from lfmujoco.waves import WAVE_STREAM, Spectrum, WaveField, regular, wave_number, wave_rng

G = waves.G
#: The sea state of the issue's examples and of scenario `waves`.
HS, TP = 2.0, 8.0
OMEGA_P = 2 * math.pi / TP


def field(seed=0, n=64, kind="jonswap", h=1000.0, surface_z=0.0, **spec):
    return WaveField.from_spectrum(Spectrum(kind, HS, TP, **spec), n, wave_rng(np.random.SeedSequence(seed)),
                                   h, surface_z)


def elevation_record(f, t, xy=(0.0, 0.0)):
    """eta(x, y, t) over the times t (one call per time, as a user would)."""
    return np.array([f.elevation(np.asarray(xy), ti) for ti in t])


def horizontal_variance_integral(spec, h, zeta):
    """int S(omega) omega^2 (cosh k(zeta + h) / sinh kh)^2 d omega, by quadrature (independent
    of the field's band and strata)."""
    def integrand(w):
        k = wave_number(np.array([w]), h)[0]
        if math.isinf(h) or k * h > 300:
            fc = math.exp(k * zeta)
        else:
            fc = math.cosh(k * (zeta + h)) / math.sinh(k * h)
        return spec.density(np.array([w]))[0] * w ** 2 * fc ** 2
    return integrate.quad(integrand, 0.2 * OMEGA_P, 25 * OMEGA_P, points=[OMEGA_P], limit=500)[0]


# -- dispersion ---------------------------------------------------------------------------

@pytest.mark.parametrize("h", [0.3, 2.0, 20.0, 40.0, 200.0, 5000.0])
def test_wave_number_solves_the_dispersion_relation_to_machine_precision(h):
    omega = np.logspace(-2.5, 1.2, 400)   # 0.003-16 rad/s: kh from 1e-3 to deep water
    k = wave_number(omega, h)
    residual = np.abs(G * k * np.tanh(k * h) - omega ** 2) / omega ** 2
    assert residual.max() <= 1e-12
    assert np.all(np.diff(k) > 0)


def test_wave_number_tends_to_the_deep_and_shallow_limits():
    omega = np.array([0.3, 0.785, 2.0, 6.0])
    assert np.array_equal(wave_number(omega, math.inf), omega ** 2 / G)      # deep water, exactly
    assert np.array_equal(wave_number(omega, 1e4), omega ** 2 / G)           # kh > 20: tanh kh = 1
    # shallow water: k -> omega / sqrt(g h), first correction (kh)^2 / 6
    h = 0.05
    w = np.array([1e-3, 1e-2, 0.1])
    k = wave_number(w, h)
    shallow = w / math.sqrt(G * h)
    kh = k * h
    assert np.all(kh < 0.02)
    np.testing.assert_allclose(k / shallow - 1.0, kh ** 2 / 6.0, rtol=2e-2, atol=1e-15)


def test_depth_factors_equal_the_hyperbolic_form_and_stay_finite():
    f = regular(1.0, 8.0, 0.0, 30.0, 0.0)
    zeta = np.linspace(-30.0, 0.0, 61)[:, None]
    fc, fs = f.depth_factors(zeta)
    k, h = f.k[0], 30.0
    np.testing.assert_allclose(fc[:, 0], np.cosh(k * (zeta[:, 0] + h)) / np.sinh(k * h), rtol=1e-13)
    np.testing.assert_allclose(fs[:, 0], np.sinh(k * (zeta[:, 0] + h)) / np.sinh(k * h), rtol=1e-13, atol=1e-15)
    # kh = 5000 (a 1.6 m wave over 1 km): cosh overflows, the factors are e^{k zeta}
    short = regular(1.0, 1.0, 0.0, 1000.0, 0.0)
    assert short.k[0] * 1000.0 > 4000
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        fc, fs = short.depth_factors(np.array([[-0.5], [-20.0], [-999.0]]))
    np.testing.assert_allclose(fc[:, 0], np.exp(short.k[0] * np.array([-0.5, -20.0, -999.0])), rtol=1e-14)
    np.testing.assert_allclose(fs[:, 0], fc[:, 0], rtol=1e-14)


# -- kinematics ---------------------------------------------------------------------------

def test_regular_wave_phase_in_deep_water():
    """Linear theory at the surface: u = omega a cos(theta) is in phase with eta = a cos(theta)
    (largest under the crest, along the heading), and w = omega a sin(theta) leads eta by 90 deg."""
    heading = math.radians(30.0)
    f = regular(2.0, TP, heading, math.inf, 0.0, phase=0.7)
    omega, a = f.omega[0], f.amplitude[0]
    t = np.arange(0.0, 10 * TP, TP / 200)           # ten whole periods
    p = np.array([4.0, -3.0, 0.0])
    eta = elevation_record(f, t, p[:2])
    vel = np.array([f.velocity(p, ti) for ti in t])
    u_along = vel[:, 0] * math.cos(heading) + vel[:, 1] * math.sin(heading)
    basis = np.exp(-1j * omega * t)                 # x(t) = A cos(omega t - psi) -> angle -psi

    def phase(x):
        return np.angle(x @ basis)

    def amp(x):
        return 2 * abs(x @ basis) / t.size

    lead_u = math.degrees((phase(u_along) - phase(eta) + math.pi) % (2 * math.pi) - math.pi)
    lead_w = math.degrees((phase(vel[:, 2]) - phase(eta) + math.pi) % (2 * math.pi) - math.pi)
    assert abs(lead_u) < 1e-9
    assert abs(lead_w - 90.0) < 1e-9
    assert amp(u_along) == pytest.approx(omega * a, rel=1e-12)
    assert amp(vel[:, 2]) == pytest.approx(omega * a, rel=1e-12)
    # the horizontal velocity across the heading is zero
    np.testing.assert_allclose(-vel[:, 0] * math.sin(heading) + vel[:, 1] * math.cos(heading), 0.0, atol=1e-14)


def test_orbital_velocity_amplitude_at_depth_is_omega_a_exp_kz():
    """The issue's figures: Hs 2 m, Tp 8 s gives about 0.42 m/s at 10 m and 0.22 m/s at 20 m."""
    f = regular(HS, TP, 0.0, math.inf, 25.0)
    omega, k = f.omega[0], f.k[0]
    for depth, expected in [(10.0, 0.42), (20.0, 0.22)]:
        p = np.array([0.0, 0.0, 25.0 - depth])
        u = f.velocity(p, 0.0)                      # under a crest: all horizontal
        w = f.velocity(p, TP / 4)                   # a quarter period later: all vertical
        assert u[0] == pytest.approx(omega * 1.0 * math.exp(-k * depth), rel=1e-13)
        assert w[2] == pytest.approx(-omega * 1.0 * math.exp(-k * depth), rel=1e-13)
        assert round(u[0], 2) == expected


def test_acceleration_is_the_time_derivative_of_the_velocity():
    f = field(seed=3, h=30.0, surface_z=20.0, spreading_s=5.0)
    points = np.array([[[0.0, 0.0, 19.0], [12.0, -7.0, 10.0]], [[-40.0, 3.0, 0.0], [5.0, 5.0, -9.5]]])
    for t in (0.0, 13.7, 611.2):
        dt = 1e-4
        numeric = (f.velocity(points, t + dt) - f.velocity(points, t - dt)) / (2 * dt)
        np.testing.assert_allclose(f.acceleration(points, t), numeric, rtol=0, atol=2e-8)
        assert f.acceleration(points, t).shape == points.shape


def test_the_kinematics_satisfy_continuity_and_the_surface_condition():
    """div u = 0 everywhere in the water, and w = d eta / dt at the still surface (the linear
    kinematic boundary condition), for an irregular short-crested field in finite water."""
    f = field(seed=1, h=25.0, surface_z=0.0, spreading_s=3.0)
    e = 1e-4
    for p in (np.array([3.0, 1.0, -4.0]), np.array([-20.0, 9.0, -18.0])):
        div = sum((f.velocity(p + e * np.eye(3)[i], 5.0)[i] - f.velocity(p - e * np.eye(3)[i], 5.0)[i]) / (2 * e)
                  for i in range(3))
        assert abs(div) < 1e-8
    xy = np.array([3.0, 1.0])
    for t in (0.0, 40.0):
        deta = (f.elevation(xy, t + e) - f.elevation(xy, t - e)) / (2 * e)
        assert f.velocity(np.array([3.0, 1.0, 0.0]), t)[2] == pytest.approx(deta, abs=1e-8)


def test_velocity_is_vectorised_over_points():
    f = field(seed=2, n=16, spreading_s=10.0)
    points = np.random.default_rng(0).uniform([-50, -50, -30], [50, 50, 0], (4, 5, 3))
    batch = f.velocity(points, 7.0)
    assert batch.shape == (4, 5, 3)
    for i, j in [(0, 0), (3, 4), (2, 1)]:
        np.testing.assert_allclose(batch[i, j], f.velocity(points[i, j], 7.0), rtol=1e-14, atol=1e-16)
    assert f.elevation(points, 7.0).shape == (4, 5)


# -- the spectrum ---------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["jonswap", "pierson-moskowitz"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_long_record_has_the_target_spectrum(kind, seed):
    """A 3-hour record at one point, 64 components: Hs = 4 sqrt(m0) within 2 % of the target,
    the Welch spectrum's peak within one bin of 1/Tp (segments of 128 s: bins of 1/128 Hz,
    fp / 16; a finer bin resolves the individual components of a 64-line spectrum)."""
    f = field(seed=seed, kind=kind)
    dt = 0.25
    t = np.arange(0.0, 3 * 3600.0, dt)
    eta = elevation_record(f, t)
    hs = 4 * eta.std()
    assert hs == pytest.approx(HS, rel=0.02)
    freq, psd = signal.welch(eta, fs=1 / dt, nperseg=512)
    df = freq[1] - freq[0]
    assert abs(freq[np.argmax(psd)] - 1 / TP) <= df


def test_the_field_carries_the_spectrum_s_energy():
    # Pierson-Moskowitz integrates to Hs^2 / 16 exactly
    m0 = integrate.quad(lambda w: waves.pierson_moskowitz(np.array([w]), HS, TP)[0], 0.05, 200,
                        points=[OMEGA_P], limit=500)[0]
    assert m0 == pytest.approx(HS ** 2 / 16, rel=1e-8)
    # JONSWAP's A_gamma is DNV's approximate normalisation: within 1 % over gamma 1-7
    ratios = {}
    for gamma in (1.0, 2.0, 3.3, 5.0, 7.0):
        m0 = integrate.quad(lambda w: waves.jonswap(np.array([w]), HS, TP, gamma)[0], 0.05, 200,
                            points=[OMEGA_P], limit=500)[0]
        ratios[gamma] = 4 * math.sqrt(m0) / HS
    assert all(abs(r - 1) < 0.01 for r in ratios.values()), ratios
    assert ratios[1.0] == pytest.approx(1.0, abs=1e-6)
    # the components share the band's energy: m0 of the field = the band's integral
    for kind in ("jonswap", "pierson-moskowitz"):
        spec = Spectrum(kind, HS, TP)
        band = integrate.quad(lambda w: spec.density(np.array([w]))[0], 0.5 * OMEGA_P, 10 * OMEGA_P,
                              points=[OMEGA_P], limit=500)[0]
        f = field(kind=kind)
        assert f.m0() == pytest.approx(band, rel=1e-7)
        np.testing.assert_allclose(f.amplitude, f.amplitude[0])
        assert np.all((f.omega >= 0.5 * OMEGA_P) & (f.omega <= 10 * OMEGA_P))


# -- at depth ---------------------------------------------------------------------------

@pytest.mark.parametrize("water_depth, depths", [(1000.0, [5.0, 10.0, 20.0]), (30.0, [5.0, 15.0, 28.0])],
                         ids=["deep", "finite"])
def test_horizontal_velocity_variance_at_depth(water_depth, depths):
    """var(u) + var(v) at three depths = int S omega^2 F_c^2 d omega within 3 %, from the
    components exactly (five seeds) and from a 3-hour record (seed 0), 64 components,
    short-crested (s = 10) so that both horizontal axes carry energy."""
    spec = Spectrum("jonswap", HS, TP, spreading_s=10.0)
    target = np.array([horizontal_variance_integral(spec, water_depth, -d) for d in depths])
    for seed in range(5):
        f = field(seed=seed, h=water_depth, spreading_s=10.0)
        exact = np.array([f.velocity_variance(-d)[0] for d in depths])
        np.testing.assert_allclose(exact, target, rtol=0.03)
    f = field(seed=0, h=water_depth, surface_z=0.0, spreading_s=10.0)
    points = np.array([[7.0, -3.0, -d] for d in depths])
    record = np.array([f.velocity(points, t) for t in np.arange(0.0, 3 * 3600.0, 1.0)])
    measured = record[..., 0].var(axis=0) + record[..., 1].var(axis=0)
    np.testing.assert_allclose(measured, target, rtol=0.03)


# -- directions and the record's freshness --------------------------------------------------

@pytest.mark.parametrize("s", [0.0, 1.0, 10.0, 75.0])
def test_spreading_is_normalised_and_the_directions_follow_it(s):
    total = integrate.quad(lambda th: waves.spreading(np.array([th]), s)[0], -math.pi, math.pi)[0]
    assert total == pytest.approx(1.0, rel=1e-9)
    f = field(n=256, spreading_s=s, heading_deg=40.0)
    rel = f.heading - math.radians(40.0)
    assert np.all(np.abs(rel) <= math.pi)
    # the first circular moment of cos-2s: E[cos theta] = s / (s + 1), E[sin theta] = 0
    assert np.mean(np.cos(rel)) == pytest.approx(s / (s + 1), abs=0.01)
    assert abs(np.mean(np.sin(rel))) < 0.01


def test_long_crested_puts_every_component_on_the_heading():
    f = field(heading_deg=-90.0)   # spreading_s = inf, the default
    np.testing.assert_array_equal(f.heading, math.radians(-90.0))
    u = f.velocity(np.array([0.0, 0.0, -10.0]), 3.0)
    assert abs(u[0]) < 1e-16 and abs(u[1]) > 0


def test_the_record_does_not_repeat():
    """The autocorrelation of eta, sum a^2 cos(omega tau) / sum a^2 (the record's time average),
    stays below 0.5 for lags from 1 min to 1 h; equally spaced frequencies (bin centres,
    d omega apart) return to 1 at 2 pi / d omega, the record repeating."""
    tau = np.arange(60.0, 3600.0, 0.25)

    def rho(f):
        return np.cos(np.outer(tau, f.omega)) @ f.amplitude ** 2 / np.sum(f.amplitude ** 2)

    for seed in range(5):
        assert np.max(np.abs(rho(field(seed=seed)))) < 0.5
    n, lo, hi = 64, 0.5 * OMEGA_P, 3.0 * OMEGA_P
    d = (hi - lo) / n
    centres = lo + d * (np.arange(n) + 0.5)
    grid = WaveField(np.full(n, 0.1), centres, wave_number(centres, 1000.0), np.zeros(n), np.zeros(n), 1000.0, 0.0)
    assert np.max(rho(grid)) > 0.999
    assert 2 * math.pi / d == pytest.approx(204.8, abs=0.1)


# -- seeds and streams ------------------------------------------------------------------------

def test_the_same_seed_gives_the_same_field_and_another_another():
    a = field(seed=11, spreading_s=4.0)
    b = field(seed=11, spreading_s=4.0)
    np.testing.assert_array_equal(a.table(), b.table())
    c = field(seed=12, spreading_s=4.0)
    assert not np.any(a.phase == c.phase)
    # a child of a spawned SeedSequence (a run of a batch) has its own waves too
    parent = np.random.SeedSequence(11)
    child = parent.spawn(1)[0]
    d = WaveField.from_spectrum(Spectrum(spreading_s=4.0), 64, wave_rng(child), 1000.0, 0.0)
    assert not np.any(a.phase == d.phase)


def test_the_draws_do_not_depend_on_the_spectrum_or_the_spreading():
    base = field(seed=5)
    np.testing.assert_array_equal(field(seed=5, spreading_s=10.0).phase, base.phase)
    np.testing.assert_array_equal(field(seed=5, kind="pierson-moskowitz").phase, base.phase)


def test_the_wave_stream_changes_no_other_draw():
    def others(ss):
        draws = [np.random.default_rng(ss).random(8)]
        draws += [np.random.default_rng(link_seed(ss, s)).random(8)
                  for s in (LINK_STREAM, USBL_STREAM, SEA_STREAM, NAVIGATION_STREAM)]
        draws += [np.random.default_rng(c).random(8) for c in ss.spawn(2)]
        return np.array(draws)

    before = others(np.random.SeedSequence(2024))
    ss = np.random.SeedSequence(2024)
    WaveField.from_spectrum(Spectrum(spreading_s=2.0), 64, wave_rng(ss), 1000.0, 0.0)
    assert ss.n_children_spawned == 0
    np.testing.assert_array_equal(others(ss), before)
    # and its draws are none of theirs
    wave = wave_rng(np.random.SeedSequence(2024)).random(8)
    assert not np.any(np.isin(wave, before))


def test_wave_stream_is_no_other_module_s_stream():
    root = pathlib.Path(waves.__file__).parent
    streams = {}
    for path in root.rglob("*.py"):
        for name, value in re.findall(r"^(\w+_STREAM) = (0x[0-9A-Fa-f]+)", path.read_text(), re.M):
            streams.setdefault(int(value, 16), []).append(name)
    assert streams[WAVE_STREAM] == ["WAVE_STREAM"]
    assert len(streams) >= 5


# -- the table and construction ---------------------------------------------------------------

def test_the_table_is_what_the_c_reads_and_rebuilds_the_field():
    f = field(seed=4, h=30.0, surface_z=20.0, spreading_s=6.0)
    table = f.table()
    assert table.dtype == np.float64 and table.shape == (64, 6) and table.flags.c_contiguous
    np.testing.assert_array_equal(table[:, 0], f.amplitude)
    np.testing.assert_array_equal(table[:, 3], np.cos(f.heading))
    g = WaveField.from_table(table, 30.0, 20.0)
    p = np.array([[1.0, 2.0, 5.0], [-3.0, 0.0, 19.0]])
    np.testing.assert_allclose(g.velocity(p, 9.0), f.velocity(p, 9.0), rtol=1e-13, atol=1e-16)


def test_the_field_is_frozen():
    f = field(n=4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.water_depth = 3.0
    with pytest.raises(ValueError):
        f.amplitude[0] = 1.0


# -- bad input ---------------------------------------------------------------------------

@pytest.mark.parametrize("call, name", [
    (lambda: waves.jonswap(np.array([1.0]), 0.0, 8.0), "hs"),
    (lambda: waves.jonswap(np.array([1.0]), math.nan, 8.0), "hs"),
    (lambda: waves.jonswap(np.array([1.0]), 2.0, -1.0), "tp"),
    (lambda: waves.jonswap(np.array([1.0]), 2.0, 8.0, 0.9), "gamma"),
    (lambda: waves.jonswap(np.array([1.0]), 2.0, 8.0, 7.5), "gamma"),
    (lambda: waves.pierson_moskowitz(np.array([0.0]), 2.0, 8.0), "omega"),
    (lambda: waves.spreading(np.array([0.0]), -1.0), "s"),
    (lambda: waves.spreading(np.array([4.0]), 2.0), "theta"),
    (lambda: wave_number(np.array([-1.0]), 10.0), "omega"),
    (lambda: wave_number(np.array([1.0]), 0.0), "water_depth"),
    (lambda: wave_number(np.array([1.0]), math.nan), "water_depth"),
    (lambda: Spectrum("bretschneider"), "spectrum"),
    (lambda: Spectrum(hs_m=-2.0), "hs_m"),
    (lambda: Spectrum(tp_s=0.0), "tp_s"),
    (lambda: Spectrum(gamma=8.0), "gamma"),
    (lambda: Spectrum(spreading_s=-0.5), "spreading_s"),
    (lambda: Spectrum(spreading_s=math.nan), "spreading_s"),
    (lambda: WaveField.from_spectrum(Spectrum(), 0, np.random.default_rng(0), 30.0, 0.0), "n_components"),
    (lambda: WaveField.from_spectrum(Spectrum(), 8, np.random.default_rng(0), -5.0, 0.0), "water_depth"),
    (lambda: regular(0.0, 8.0, 0.0, 30.0, 0.0), "height"),
    (lambda: regular(1.0, 8.0, 0.0, 30.0, math.nan), "surface_z"),
    (lambda: WaveField(np.ones(1), np.ones(1), np.ones(1), np.zeros(1), np.zeros(1), 30.0, 0.0), "k"),
    (lambda: WaveField(np.ones(2), np.ones(1), wave_number(np.ones(1), 30.0), np.zeros(1), np.zeros(1), 30.0, 0.0),
     "omega"),
    (lambda: regular(1.0, 8.0, 0.0, 30.0, 0.0).velocity(np.array([0.0, 0.0, 0.1]), 0.0), "points"),
    (lambda: regular(1.0, 8.0, 0.0, 30.0, 0.0).velocity(np.array([0.0, 0.0, -30.5]), 0.0), "points"),
    (lambda: regular(1.0, 8.0, 0.0, 30.0, 0.0).acceleration(np.zeros(2), 0.0), "points"),
])
def test_bad_input_is_refused_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        call()


def test_wrong_kinds_are_type_errors():
    with pytest.raises(TypeError, match="rng"):
        WaveField.from_spectrum(Spectrum(), 8, 42, 30.0, 0.0)
    with pytest.raises(TypeError, match="seed_sequence"):
        wave_rng(42)
    with pytest.raises(TypeError, match="spec"):
        WaveField.from_spectrum(object(), 8, np.random.default_rng(0), 30.0, 0.0)
