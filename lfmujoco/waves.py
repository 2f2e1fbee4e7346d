"""Irregular linear waves at depth: the spectra, finite-depth dispersion and the orbital
motion of the water (the NumPy reference that the C hydrodynamics reads and is tested equal to).

The sea surface is a sum of ``n`` linear (Airy) components, each a plane wave travelling
in its own direction b_j (from +x, world) with its own frequency, amplitude and phase:

    eta(x, y, t) = sum_j a_j cos(theta_j),
    theta_j      = k_j (x cos b_j + y sin b_j) - omega_j t + phi_j,
    omega_j^2    = g k_j tanh(k_j h)                       (finite-depth dispersion),

and the particle velocity and (local) acceleration at a point zeta = z - z_s below the
still surface z_s, over water of depth h, are

    u_h = sum omega a F_c cos(theta) (cos b, sin b),   w = sum omega a F_s sin(theta),
    du_h/dt = sum omega^2 a F_c sin(theta) (cos b, sin b),   dw/dt = -sum omega^2 a F_s cos(theta),
    F_c = cosh k(zeta + h) / sinh kh,   F_s = sinh k(zeta + h) / sinh kh,

written as F_c = (e^{k zeta} + e^{-k (zeta + 2h)}) / (1 - e^{-2kh}) (and F_s with a minus),
which cannot overflow for -h <= zeta <= 0 and is exactly e^{k zeta} in deep water
(h = inf is accepted). At the surface u_h is in phase with eta and w leads it by 90 deg.

The components of a sea state (:meth:`WaveField.from_spectrum`) share the energy of the
spectrum equally: the frequency axis is cut into ``n`` strata of equal energy, and each
component's frequency is drawn from the spectrum's own density inside its stratum, so that
no two runs' records, and no record within a run, repeat (equally spaced frequencies
would repeat every 2 pi / d omega). One direction per component is drawn the same way from
the cos-2s spreading, its strata shuffled against the frequencies'. Each component then
carries a^2 / 2 = m0 / n.

Sources:

- DNV-RP-C205, *Environmental Conditions and Environmental Loads*: linear (Airy) wave
  kinematics and the dispersion relation (Sec. 3.2), the Pierson-Moskowitz and JONSWAP
  spectra with A_gamma = 1 - 0.287 ln gamma and sigma = 0.07 / 0.09 (Sec. 3.5.5), the
  recommended 1 <= gamma <= 7 range; the section numbers are those of the 2010 edition as
  we recall them, not checked against the text here.
- Fossen (2011), *Handbook of Marine Craft Hydrodynamics and Motion Control*, Sec. 8.2
  (wave spectra: Pierson-Moskowitz, JONSWAP; the sum of harmonic components; directional
  spreading), and MSS's ``waveSpectrum.m``; section numbers not checked here.
- Longuet-Higgins, Cartwright & Smith (1963), "Observations of the directional spectrum of
  sea waves using the motions of a floating buoy": the cos^{2s}(theta / 2) spreading.
- Fenton & McKee (1990), "On calculating the lengths of water waves", *Coastal Eng.* 14:
  the explicit first guess of the dispersion relation that Newton's method refines.

Example
-------
>>> field = regular(height=2.0, period=8.0, heading=0.0, water_depth=math.inf, surface_z=20.0)
>>> round(float(field.k[0]), 5)                         # deep water: omega^2 / g
0.0629
>>> u = field.velocity(np.array([0.0, 0.0, 10.0]), 0.0)  # 10 m below the surface, under a crest
>>> round(float(u[0]), 3), round(float(u[2]), 3)         # omega a e^{-k 10}, 0
(0.419, 0.0)
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from lfmujoco import validation
from lfmujoco.link import link_seed
from lfmujoco.params import WATER

__all__ = ["WaveField", "Spectrum", "jonswap", "pierson_moskowitz", "spreading", "wave_number", "regular",
           "wave_rng", "WAVE_STREAM", "SPECTRA", "BAND", "G", "GAMMA_RANGE",
           "TABLE_COLUMNS", "WaveBatch", "batch_velocity", "batch_elevation"]

#: Spawn-key suffix of the waves' own random stream (see :func:`lfmujoco.link.link_seed`).
WAVE_STREAM = 0x57415645  # "WAVE"
#: Gravity, m/s^2: the scene's (lfmujoco.params.WATER, which models/scene.xml is built with), so
#: the dispersion relation and the physics share one g.
G = WATER.gravity
#: The spectra :class:`Spectrum` knows, by the scenario's names.
SPECTRA = ("jonswap", "pierson-moskowitz")
#: DNV-RP-C205's range of the JONSWAP peak-enhancement factor.
GAMMA_RANGE = (1.0, 7.0)
#: The frequency band the components span, in units of the peak frequency: the energy of
#: either spectrum outside it is below 1e-4 of m0 (Pierson-Moskowitz: the fraction above
#: c omega_p is 1 - exp(-1.25 / c^4), 1.0e-4 at c = 10; below 0.5 omega_p, 2e-9).
BAND = (0.5, 10.0)
#: Points of the grid on which a spectrum's cumulative energy is tabulated over BAND.
_GRID = 40001
#: Columns of :meth:`WaveField.table`, what the C hydrodynamics reads per component.
TABLE_COLUMNS = ("amplitude", "omega", "k", "cos_heading", "sin_heading", "phase")
#: kh above which tanh(kh) is 1 to double precision (1 - tanh 20 = 8e-18): deep water.
_DEEP_KH = 20.0


def _frequencies(omega, name: str = "omega") -> np.ndarray:
    return validation.array(omega, name, minimum=0.0, strictly=True)


def _peak(tp: float) -> float:
    return 2.0 * math.pi / tp


def pierson_moskowitz(omega, hs: float, tp: float) -> np.ndarray:
    """The Pierson-Moskowitz spectrum S(omega), m^2 s/rad (DNV-RP-C205 Sec. 3.5.5.1).

    S(omega) = 5/16 Hs^2 omega_p^4 omega^-5 exp(-5/4 (omega / omega_p)^-4), omega_p = 2 pi / Tp;
    its integral over (0, inf) is Hs^2 / 16 exactly.

    Parameters
    ----------
    omega : array_like
        Angular frequencies, rad/s, > 0.
    hs : float
        Significant wave height, m, > 0.
    tp : float
        Peak period, s, > 0.
    """
    w = _frequencies(omega)
    hs = validation.positive(hs, "hs")
    wp = _peak(validation.positive(tp, "tp"))
    return 5.0 / 16.0 * hs ** 2 * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4)


def jonswap(omega, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """The JONSWAP spectrum S(omega), m^2 s/rad (DNV-RP-C205 Sec. 3.5.5.1).

    S_J = A_gamma S_PM(omega) gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)), with
    A_gamma = 1 - 0.287 ln gamma and sigma = 0.07 (omega <= omega_p) or 0.09. A_gamma is
    DNV's approximate normalisation: 4 sqrt(m0) / Hs is 0.9989 at gamma = 2, 1.0012 at 3.3,
    0.9912 at 7 (tests/physics/test_waves_field.py). gamma = 1 is Pierson-Moskowitz.

    Parameters
    ----------
    omega : array_like
        Angular frequencies, rad/s, > 0.
    hs, tp : float
        Significant wave height (m) and peak period (s), > 0.
    gamma : float
        Peak-enhancement factor, in DNV's range [1, 7].
    """
    gamma = validation.real(gamma, "gamma")
    if not GAMMA_RANGE[0] <= gamma <= GAMMA_RANGE[1]:
        raise ValueError(f"gamma must lie in [{GAMMA_RANGE[0]:g}, {GAMMA_RANGE[1]:g}] (DNV-RP-C205), got {gamma!r}")
    w = _frequencies(omega)
    wp = _peak(validation.positive(tp, "tp"))
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)
    return (1.0 - 0.287 * math.log(gamma)) * pierson_moskowitz(w, hs, tp) * peak


def spreading(theta, s: float) -> np.ndarray:
    """The cos-2s directional spreading D(theta), 1/rad, normalised over [-pi, pi].

    D(theta) = Gamma(s + 1) / (2 sqrt(pi) Gamma(s + 1/2)) cos^{2s}(theta / 2) (Longuet-Higgins
    et al. 1963), theta from the mean direction. s = 0 spreads the energy evenly over every
    direction; the sea narrows as s grows (about sqrt(2 / s) rad of standard deviation), and
    s = inf is long-crested, for which D is a Dirac delta and this function raises.

    Parameters
    ----------
    theta : array_like
        Direction from the mean, rad, in [-pi, pi].
    s : float
        Spreading exponent, >= 0 and finite.
    """
    s = validation.non_negative(s, "s")
    th = validation.array(theta, "theta")
    if np.any(np.abs(th) > math.pi):
        raise ValueError(f"theta must lie in [-pi, pi], got values up to {float(np.max(np.abs(th))):g} rad")
    # Gamma(s + 1) / Gamma(s + 1/2) through lgamma: finite for any s.
    norm = math.exp(math.lgamma(s + 1.0) - math.lgamma(s + 0.5)) / (2.0 * math.sqrt(math.pi))
    return norm * np.cos(0.5 * th) ** (2.0 * s)


def wave_number(omega, h: float, g: float = G) -> np.ndarray:
    """The wave number k, rad/m, of the finite-depth dispersion relation omega^2 = g k tanh(kh).

    Newton's method from Fenton & McKee's (1990) explicit estimate, to machine precision
    (omega^2 = g k tanh(kh) to about 1e-15 relative); k = omega^2 / g exactly where kh > 20
    (deep water, where tanh(kh) rounds to 1) and for h = inf.

    Parameters
    ----------
    omega : array_like
        Angular frequencies, rad/s, > 0.
    h : float
        Water depth, m, > 0 (inf: deep water).
    g : float
        Gravity, m/s^2, > 0.
    """
    w = _frequencies(omega)
    h = _depth(h)
    g = validation.positive(g, "g")
    k_deep = w ** 2 / g
    if math.isinf(h):
        return k_deep
    # Fenton & McKee (1990): kh ~ k0h coth((k0h)^{3/4})^{2/3}, within 1.5 % everywhere.
    x0 = k_deep * h
    x = x0 / np.tanh(x0 ** 0.75) ** (2.0 / 3.0)
    deep = x > _DEEP_KH
    for _ in range(50):
        # f(x) = x tanh x - k0h, f'(x) = tanh x + x sech^2 x, sech^2 without overflow.
        t = np.tanh(x)
        e = np.exp(-2.0 * x)
        sech2 = 4.0 * e / (1.0 + e) ** 2
        step = (x * t - x0) / (t + x * sech2)
        x = x - step
        if np.all(np.abs(step) <= 4.0 * np.finfo(float).eps * x):
            break
    return np.where(deep, k_deep, x / h)


def _depth(h) -> float:
    """A water depth, m: > 0, inf for deep water."""
    if isinstance(h, bool) or not isinstance(h, (int, float, np.floating, np.integer)):
        raise TypeError(f"water_depth must be a real number (m; inf for deep water), got {type(h).__name__} {h!r}")
    if not h > 0:  # NaN fails too
        raise ValueError(f"water_depth must be > 0 (m, still surface to seabed; inf for deep water), got {h!r}")
    return float(h)


@dataclasses.dataclass(frozen=True)
class Spectrum:
    """A directional sea state: the spectrum and its spreading, in the scenario's terms.

    Its fields have the names of the scenario's ``[sea.waves]`` keys, so that the validated
    section can be handed to :meth:`WaveField.from_spectrum` as it is.

    Attributes
    ----------
    spectrum : str
        ``"jonswap"`` or ``"pierson-moskowitz"``.
    hs_m : float
        Significant wave height, m, > 0.
    tp_s : float
        Peak period, s, > 0.
    gamma : float
        JONSWAP peak-enhancement factor in [1, 7] (unused by Pierson-Moskowitz).
    heading_deg : float
        Mean direction the waves travel towards, deg from +x (world).
    spreading_s : float or None
        cos-2s spreading exponent, >= 0; inf (the default) or None is long-crested, 0 spreads the
        energy over every direction.
    """

    spectrum: str = "jonswap"
    hs_m: float = 2.0
    tp_s: float = 8.0
    gamma: float = 3.3
    heading_deg: float = 0.0
    spreading_s: float = math.inf

    def __post_init__(self):
        _check_spectrum(self)

    @property
    def omega_p(self) -> float:
        """Peak angular frequency 2 pi / Tp, rad/s."""
        return _peak(self.tp_s)

    def density(self, omega) -> np.ndarray:
        """S(omega), m^2 s/rad."""
        return _density(self)(omega)


def _check_spectrum(spec) -> None:
    for key in ("spectrum", "hs_m", "tp_s", "gamma", "heading_deg", "spreading_s"):
        if not hasattr(spec, key):
            raise TypeError(f"spec must have the [sea.waves] fields (spectrum, hs_m, tp_s, gamma, heading_deg, "
                            f"spreading_s); {type(spec).__name__} has no {key}")
    validation.choice(spec.spectrum, "spectrum", SPECTRA)
    validation.positive(spec.hs_m, "hs_m")
    validation.positive(spec.tp_s, "tp_s")
    validation.real(spec.heading_deg, "heading_deg")
    gamma = validation.real(spec.gamma, "gamma")
    if spec.spectrum == "jonswap" and not GAMMA_RANGE[0] <= gamma <= GAMMA_RANGE[1]:
        raise ValueError(f"gamma must lie in [{GAMMA_RANGE[0]:g}, {GAMMA_RANGE[1]:g}] (DNV-RP-C205), got {gamma!r}")
    s = _spreading(spec)
    if isinstance(s, bool) or not isinstance(s, (int, float, np.floating, np.integer)) or math.isnan(s) or s < 0:
        raise ValueError(f"spreading_s must be a number >= 0 (inf or None: long-crested), got {s!r}")


def _spreading(spec):
    """The spreading exponent of ``spec``; None (the scenario's absent ``spreading_s``) is
    long-crested, as inf is."""
    return math.inf if spec.spreading_s is None else spec.spreading_s


def _density(spec) -> Callable[[np.ndarray], np.ndarray]:
    if spec.spectrum == "jonswap":
        return lambda w: jonswap(w, spec.hs_m, spec.tp_s, spec.gamma)
    return lambda w: pierson_moskowitz(w, spec.hs_m, spec.tp_s)


def _spread_quantile(q: np.ndarray, s: float) -> np.ndarray:
    """The direction, rad from the mean, below which a fraction q of cos-2s's energy lies.

    With phi = theta / 2, the density goes as cos^{2s} phi on [-pi/2, pi/2], and sin^2 phi is
    Beta(1/2, s + 1/2)-distributed: the inverse of the regularised incomplete beta function
    gives the quantile for any s (s = 0: phi uniform).
    """
    from scipy.special import betaincinv

    upper = q >= 0.5
    p = np.where(upper, 2.0 * q - 1.0, 1.0 - 2.0 * q)
    phi = np.arcsin(np.sqrt(betaincinv(0.5, s + 0.5, p)))
    return 2.0 * np.where(upper, phi, -phi)


@dataclasses.dataclass(frozen=True, eq=False)
class WaveField:
    """A linear wave field: ``n`` components and the water they travel over.

    Attributes
    ----------
    amplitude : ndarray (n,)
        a_j, m, >= 0.
    omega : ndarray (n,)
        omega_j, rad/s, > 0.
    k : ndarray (n,)
        k_j, rad/m, satisfying omega^2 = g k tanh(k h) (checked to 1e-9).
    heading : ndarray (n,)
        b_j, rad from +x (world): the direction component j travels towards.
    phase : ndarray (n,)
        phi_j, rad.
    water_depth : float
        h, m, still surface to seabed (inf: deep water).
    surface_z : float
        z_s, m: world z of the still surface.
    g : float
        Gravity, m/s^2.

    The arrays are read-only. Points are world (..., 3); a point above the still surface
    (zeta = z - z_s > 0) or below the seabed is refused: linear theory holds up to z_s only,
    and the caller (the run) stops a body that would break the surface first.
    """

    amplitude: np.ndarray
    omega: np.ndarray
    k: np.ndarray
    heading: np.ndarray
    phase: np.ndarray
    water_depth: float
    surface_z: float
    g: float = G

    def __post_init__(self):
        arrays = {}
        for name in ("amplitude", "omega", "k", "heading", "phase"):
            a = validation.array(getattr(self, name), name, (None,))
            arrays[name] = a
        n = arrays["amplitude"].size
        for name, a in arrays.items():
            if a.size != n:
                raise ValueError(f"{name} must have one entry per component ({n}, as amplitude), got {a.size}")
        if n == 0:
            raise ValueError("a WaveField needs at least one component, got 0")
        if np.any(arrays["amplitude"] < 0):
            raise ValueError(f"amplitude must be >= 0 in every entry, got {arrays['amplitude'].tolist()}")
        _frequencies(arrays["omega"])
        h = _depth(self.water_depth)
        g = validation.positive(self.g, "g")
        k_true = wave_number(arrays["omega"], h, g)
        if not np.allclose(arrays["k"], k_true, rtol=1e-9, atol=0.0):
            raise ValueError(f"k must satisfy omega^2 = g k tanh(k h) with water_depth = {h:g} m (wave_number), "
                             f"got {arrays['k'].tolist()}, expected {k_true.tolist()}")
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "water_depth", h)
        object.__setattr__(self, "surface_z", validation.real(self.surface_z, "surface_z"))
        object.__setattr__(self, "g", g)

    @property
    def n_components(self) -> int:
        return int(self.amplitude.size)

    # -- construction -------------------------------------------------------------------

    @classmethod
    def from_spectrum(cls, spec, n_components: int, rng: np.random.Generator, water_depth: float,
                      surface_z: float, g: float = G) -> "WaveField":
        """``n_components`` components of a directional sea state, drawn from ``rng``.

        Frequencies: the band BAND x omega_p is cut into ``n_components`` strata of equal
        energy, and each component's frequency is drawn from S(omega) itself within its own
        stratum (stratified sampling). The record then has no common period (equally spaced
        frequencies d omega apart would repeat every 2 pi / d omega: 205 s for 64 over
        [0.5, 3] omega_p at Tp 8 s), and any moment of the spectrum, the velocity variance at
        any depth included, is estimated without bias. Directions: one per component, from
        the cos-2s spreading by the same rule over strata of equal probability, shuffled
        against the frequencies' (a Latin hypercube); long-crested (s = inf) puts every
        component on the mean heading. Amplitudes: a^2 / 2 = m0 / n with m0 the spectrum's
        energy over the band. Phases: uniform on [0, 2 pi).

        The draws are the same for every spectrum and spreading (4 n numbers in one order:
        phases, frequency offsets, the directions' shuffle, direction offsets), so changing
        the spreading, or the spectrum, changes none of the other draws.

        Parameters
        ----------
        spec : Spectrum or the scenario's validated ``[sea.waves]`` section
            Anything with the fields of :class:`Spectrum`.
        n_components : int
            Number of components, >= 1.
        rng : numpy.random.Generator
            The run's wave stream (:func:`wave_rng`).
        water_depth, surface_z, g
            As the attributes.
        """
        _check_spectrum(spec)
        n = validation.integer(n_components, "n_components", minimum=1)
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator (wave_rng), got {type(rng).__name__}")
        h = _depth(water_depth)
        phase = rng.uniform(0.0, 2.0 * math.pi, n)
        u_freq = rng.uniform(0.0, 1.0, n)
        shuffle = rng.permutation(n)
        u_dir = rng.uniform(0.0, 1.0, n)

        wp = _peak(float(spec.tp_s))
        density = _density(spec)
        from scipy.integrate import cumulative_simpson

        grid = np.linspace(BAND[0] * wp, BAND[1] * wp, _GRID)
        cum = np.concatenate([[0.0], cumulative_simpson(density(grid), x=grid)])
        cum = np.maximum.accumulate(cum)  # Simpson's partial sums may dip by rounding
        m0 = cum[-1]
        omega = np.interp((np.arange(n) + u_freq) / n * m0, cum, grid)

        s = float(_spreading(spec))
        mean = math.radians(float(spec.heading_deg))
        if math.isinf(s):
            heading = np.full(n, mean)
        else:
            heading = mean + _spread_quantile((shuffle + u_dir) / n, s)
        amplitude = np.full(n, math.sqrt(2.0 * m0 / n))
        return cls(amplitude, omega, wave_number(omega, h, g), heading, phase, h, surface_z, g)

    @classmethod
    def from_table(cls, table, water_depth: float, surface_z: float, g: float = G) -> "WaveField":
        """The field whose :meth:`table` is ``table`` (n, 6)."""
        t = validation.array(table, "table", (None, len(TABLE_COLUMNS)))
        return cls(t[:, 0], t[:, 1], t[:, 2], np.arctan2(t[:, 4], t[:, 3]), t[:, 5], water_depth, surface_z, g)

    def table(self) -> np.ndarray:
        """float64 (n, 6): rows (a, omega, k, cos b, sin b, phase), what the C reads."""
        return np.column_stack([self.amplitude, self.omega, self.k, np.cos(self.heading), np.sin(self.heading),
                                self.phase]).astype(np.float64)

    # -- kinematics ---------------------------------------------------------------------

    def _theta(self, xy: np.ndarray, t: float) -> np.ndarray:
        t = validation.real(t, "t")
        kx = np.cos(self.heading) * self.k
        ky = np.sin(self.heading) * self.k
        return xy[..., 0:1] * kx + xy[..., 1:2] * ky - self.omega * t + self.phase

    def _points(self, points) -> tuple[np.ndarray, np.ndarray]:
        p = validation.array(points, "points")
        if p.ndim == 0 or p.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), world x, y, z in m, got {p.shape}")
        zeta = p[..., 2:3] - self.surface_z
        if np.any(zeta > 0.0):
            raise ValueError(f"points must lie at or below the still surface z = {self.surface_z:g} m "
                             f"(linear theory ends there), got z up to {float(np.max(p[..., 2])):g} m")
        if np.any(zeta < -self.water_depth):
            raise ValueError(f"points must lie at or above the seabed z = {self.surface_z - self.water_depth:g} m, "
                             f"got z down to {float(np.min(p[..., 2])):g} m")
        return p, zeta

    def depth_factors(self, zeta) -> tuple[np.ndarray, np.ndarray]:
        """(F_c, F_s) at heights ``zeta`` (m, <= 0) relative to the still surface, broadcast
        against the components on the last axis: cosh k(zeta + h) / sinh kh and
        sinh k(zeta + h) / sinh kh, without overflow."""
        zeta = np.asarray(zeta, dtype=float)
        k, h = self.k, self.water_depth
        down = np.exp(k * zeta)
        up = np.exp(-k * (zeta + 2.0 * h))  # the seabed's image; 0 in deep water
        denom = -np.expm1(-2.0 * k * h)      # 1 - e^{-2kh}, accurate in shallow water too
        return (down + up) / denom, (down - up) / denom

    def elevation(self, xy, t: float) -> np.ndarray:
        """eta, m above the still surface, at horizontal positions ``xy`` (..., 2) or (..., 3)
        (z ignored), time ``t`` s: shape (...)."""
        p = validation.array(xy, "xy")
        if p.ndim == 0 or p.shape[-1] not in (2, 3):
            raise ValueError(f"xy must have shape (..., 2) or (..., 3), world m, got {p.shape}")
        return np.cos(self._theta(p, t)) @ self.amplitude

    def velocity(self, points, t: float) -> np.ndarray:
        """The water's particle velocity (u, v, w), m/s world, at ``points`` (..., 3), time ``t``."""
        p, zeta = self._points(points)
        theta = self._theta(p, t)
        fc, fs = self.depth_factors(zeta)
        wa = self.omega * self.amplitude
        horizontal = (wa * fc * np.cos(theta))
        return np.stack([horizontal @ np.cos(self.heading), horizontal @ np.sin(self.heading),
                         (wa * fs * np.sin(theta)).sum(axis=-1)], axis=-1)

    def acceleration(self, points, t: float) -> np.ndarray:
        """The water's local acceleration d(u, v, w)/dt, m/s^2 world, at ``points`` (..., 3),
        time ``t`` (linear theory: no convective term)."""
        p, zeta = self._points(points)
        theta = self._theta(p, t)
        fc, fs = self.depth_factors(zeta)
        w2a = self.omega ** 2 * self.amplitude
        horizontal = (w2a * fc * np.sin(theta))
        return np.stack([horizontal @ np.cos(self.heading), horizontal @ np.sin(self.heading),
                         -(w2a * fs * np.cos(theta)).sum(axis=-1)], axis=-1)

    # -- statistics ---------------------------------------------------------------------

    def m0(self) -> float:
        """The field's elevation variance sum a^2 / 2, m^2 (its Hs is 4 sqrt(m0))."""
        return float(0.5 * np.sum(self.amplitude ** 2))

    def velocity_variance(self, zeta: float) -> tuple[float, float]:
        """(horizontal, vertical) velocity variance at ``zeta`` m below the still surface,
        m^2/s^2: sum a^2/2 omega^2 F_c^2 and sum a^2/2 omega^2 F_s^2, the time average of the
        record at any one point."""
        fc, fs = self.depth_factors(np.asarray(float(zeta)))
        e = 0.5 * (self.amplitude * self.omega) ** 2
        return float(np.sum(e * fc ** 2)), float(np.sum(e * fs ** 2))


def regular(height: float, period: float, heading: float, water_depth: float, surface_z: float,
            phase: float = 0.0, g: float = G) -> WaveField:
    """One regular (Airy) wave: ``height`` m crest to trough (a = H / 2), ``period`` s,
    travelling towards ``heading`` rad from +x, ``phase`` rad; eta = a cos(k x' - omega t + phase)."""
    height = validation.positive(height, "height")
    omega = 2.0 * math.pi / validation.positive(period, "period")
    h = _depth(water_depth)
    return WaveField(np.array([0.5 * height]), np.array([omega]), wave_number(np.array([omega]), h, g),
                     np.array([validation.real(heading, "heading")]), np.array([validation.real(phase, "phase")]),
                     h, surface_z, g)


def wave_rng(seed_sequence: np.random.SeedSequence) -> np.random.Generator:
    """The run's own generator of wave draws: ``seed_sequence``'s WAVE_STREAM child, made
    without spawning from it, so that no other stream's draws change."""
    if not isinstance(seed_sequence, np.random.SeedSequence):
        raise TypeError(f"seed_sequence must be a numpy.random.SeedSequence, got {type(seed_sequence).__name__}")
    return np.random.default_rng(link_seed(seed_sequence, WAVE_STREAM))


# -- many fields at once ---------------------------------------------------------------------------
class WaveBatch:
    """R fields evaluated at once, bit for bit each one's :class:`WaveField`: run r's field is
    ``tables[r]`` (n, 6) (:meth:`WaveField.table`, every run the same n) over ``water_depth[r]``
    m, its still surface at z = ``surface_z[r]``.

    :meth:`velocity` and :meth:`elevation` are :meth:`WaveField.velocity` and
    :meth:`WaveField.elevation` of each run's field: the same operations in the same order on
    stacked arrays (what depends on the table alone computed once, by the same operations), the
    dot products on contiguous columns as the field's own (BLAS's kernels, and so the last bits
    of a dot product, depend on the stride). tests/physics/test_waves_batch.py checks the
    equality against the fields. Neither checks its arguments, nor that the points lie between
    the seabed and the still surface: the caller (lfmujoco.sea.SeaWaves, once per control
    period) holds validated fields and passes only the runs whose bodies are under the surface.
    """

    def __init__(self, tables, water_depth, surface_z):
        tab = np.array(tables, dtype=float)  # (R, n, 6)
        a, omega, k, c, s, phase = (np.ascontiguousarray(tab[..., j]) for j in range(len(TABLE_COLUMNS)))
        h = np.asarray(water_depth, dtype=float)[:, None]  # (R, 1)
        self.surface_z = np.asarray(surface_z, dtype=float)  # (R,)
        self.kx, self.ky = c * k, s * k  # WaveField._theta's cos b k, sin b k
        self.omega, self.phase = omega, phase
        self.k, self.minus_k, self.two_h = k, -k, 2.0 * h  # depth_factors': k zeta, -k (zeta + 2 h)
        self.denom = -np.expm1(-2.0 * k * h)  # 1 - e^{-2kh}
        self.wa = omega * a
        self.cos_b, self.sin_b, self.amplitude = c[..., None], s[..., None], a[..., None]  # (R, n, 1), contiguous
        self._all = self._rows(slice(None))  # every run's, ready (the common case: no run stopped)

    def _rows(self, rows) -> dict:
        """The per-component arrays of the runs ``rows``, (R', 1, n) against the points' (R', m, n)."""
        out = {name: getattr(self, name)[rows][:, None, :]
               for name in ("kx", "ky", "omega", "phase", "k", "minus_k", "denom", "wa")}
        out.update(surface_z=self.surface_z[rows][:, None, None], two_h=self.two_h[rows][:, :, None],
                   cos_b=self.cos_b[rows], sin_b=self.sin_b[rows], amplitude=self.amplitude[rows])
        return out

    @staticmethod
    def _theta(v: dict, xy: np.ndarray, t: np.ndarray) -> np.ndarray:
        """theta at ``xy`` (R', m, >= 2) of the runs of ``v`` (:meth:`_rows`), times ``t`` (R',): (R', m, n)."""
        return xy[..., 0:1] * v["kx"] + xy[..., 1:2] * v["ky"] - v["omega"] * t[:, None, None] + v["phase"]

    def velocity(self, points, t, rows=slice(None)) -> np.ndarray:
        """(R', m, 3) m/s world, the water's particle velocity of the runs ``rows`` (a slice or
        indices; R' of them) at their own ``points`` (R', m, 3) world and times ``t`` (R',) s."""
        v = self._all if isinstance(rows, slice) and rows == slice(None) else self._rows(rows)
        p = np.asarray(points, dtype=float)
        theta = self._theta(v, p, np.asarray(t, dtype=float))
        zeta = p[..., 2:3] - v["surface_z"]
        down = np.exp(v["k"] * zeta)
        up = np.exp(v["minus_k"] * (zeta + v["two_h"]))
        denom, wa = v["denom"], v["wa"]
        horizontal = (wa * ((down + up) / denom) * np.cos(theta))
        out = np.empty(p.shape[:-1] + (3,))
        out[..., 0:1] = horizontal @ v["cos_b"]
        out[..., 1:2] = horizontal @ v["sin_b"]
        out[..., 2] = (wa * ((down - up) / denom) * np.sin(theta)).sum(axis=-1)
        return out

    def elevation(self, xy, t, rows=slice(None)) -> np.ndarray:
        """(R',) m, the surface elevation of the runs ``rows`` at the horizontal point ``xy`` (2,),
        the same for every run, at their own times ``t`` (R',) s."""
        v = self._all if isinstance(rows, slice) and rows == slice(None) else self._rows(rows)
        tt = np.asarray(t, dtype=float)
        p = np.asarray(xy, dtype=float).reshape(1, 1, -1)  # broadcast against every run
        return (np.cos(self._theta(v, p, tt)) @ v["amplitude"])[:, 0, 0]


def batch_velocity(tables, water_depth, surface_z, points, t) -> np.ndarray:
    """The water's particle velocity of R fields at once, (R, m, 3) m/s world: run r's field
    (``tables[r]``, ``water_depth[r]``, ``surface_z[r]``, as :class:`WaveBatch`) at its own
    ``points[r]`` (m, 3) world and time ``t[r]`` s; bit for bit each field's
    :meth:`WaveField.velocity`."""
    return WaveBatch(tables, water_depth, surface_z).velocity(points, t)


def batch_elevation(tables, xy, t) -> np.ndarray:
    """eta of R fields at once, (R,) m: run r's (``tables[r]``) at the horizontal point ``xy``
    (2,), the same for every run, at its own time ``t[r]``; bit for bit each field's
    :meth:`WaveField.elevation`."""
    tab = np.asarray(tables, dtype=float)
    return WaveBatch(tab, np.full(tab.shape[0], np.inf), np.zeros(tab.shape[0])).elevation(xy, t)
