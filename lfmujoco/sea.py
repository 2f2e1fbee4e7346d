"""The sea: a current that varies in time (a first-order Gauss-Markov process) and with depth.

The scenario's ``current`` is one constant vector for the whole run. A ``[sea]`` table
makes it move, as UUV Simulator's and DAVE's underwater current plugins do: its speed,
and optionally its horizontal and vertical angles, are each a first-order Gauss-Markov
process (Fossen 2011, Handbook of Marine Craft Hydrodynamics and Motion Control,
Sec. 8.3, the current speed as V_c' + mu V_c = w, bounded by V_min <= V_c <= V_max;
UUV Simulator's ``uuv_world_plugins`` ``GaussMarkovProcess`` and
``UnderwaterCurrentPlugin``, with their ``mean``, ``min``, ``max``, ``mu`` and
``noiseAmp``), and the vector is composed as UUV Simulator composes it:

    c = V (cos h cos v, sin h cos v, sin v)

The process of each quantity x with mean m, time constant tau = 1/mu and stationary
standard deviation sigma,

    dx/dt = -(x - m) / tau + w,   w white, of intensity 2 sigma^2 / tau,

is stepped once per control period T with its exact discretisation (an AR(1) process):

    x_{k+1} = m + a (x_k - m) + sigma sqrt(1 - a^2) n_k,   a = exp(-T / tau),  n_k ~ N(0, 1),

then held within [min, max] (clipped, as UUV Simulator does). It starts at its mean (as
UUV Simulator's ``Reset``). Two choices differ from UUV Simulator's ``Update``, which is
var <- (1 - dt mu) var + noiseAmp (U - 1/2) with U uniform on [0, 1]: there the process
relaxes towards 0 rather than towards its mean (the mean only sets the start), and its
noise is per update, so that its variance depends on the update rate. Here the process
relaxes to its mean and ``std`` is the stationary standard deviation, whatever the
period (Gaussian noise, as Fossen's w). The mean of each quantity is the scenario's
``current``: its speed, its direction in the horizontal plane and its angle above it,
so that ``--set current=...`` and a sweep's ``current_speed`` move the mean.

An optional depth profile (``[sea.profile]``) scales the current at each body by its
height above the seabed, the power law of tidal and river boundary layers,

    c(z) = c_ref ((z - z_bed) / (z_ref - z_bed)) ** alpha,  zero at and below the seabed,

with the classical alpha = 1/7 (the one-seventh power law; e.g. DHI's tidepredictor,
"Current profiles", default alpha = 1/7; measured 1/alpha = 4.5 to 12.4 at a tidal
site, J. Mar. Sci. Eng. 2024, 12(11), 1998, doi:10.3390/jmse12111998). ``c_ref`` is the
current above (constant or Gauss-Markov) at ``reference_z_m``; every hydrodynamic body
(hulls and payload) sees the current at its own depth, updated every control period.

Every random draw comes from the sea's own generator per run, made from its own stream of
the run's ``SeedSequence`` (:func:`lfmujoco.link.link_seed` with :data:`SEA_STREAM`),
three standard normals per control period whether a quantity varies or not: adding the
sea changes no other random draw, a run draws the same alone and inside any batch, and
making one quantity vary changes none of the others' draws.

Example
-------
>>> import numpy as np
>>> from lfmujoco.scenario import load_scenario
>>> sc = load_scenario("current").replace(**{"sea.speed.std": 0.05, "sea.speed.time_constant_s": 60.0})
>>> sea = Sea([sc], [np.random.SeedSequence(0)])
>>> c = sea.step()            # the current of the first control period, (n_runs, 3) m/s
>>> np.round(c, 3).tolist()   # it starts at its mean, the scenario's current
[[-0.2, 0.0, 0.0]]
>>> bool(np.all(np.linalg.norm(sea.step(), axis=1) >= 0.0))
True
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from lfmujoco.link import link_seed

__all__ = ["Sea", "GaussMarkov", "SEA_STREAM", "profile_factor", "gauss_markov_step", "mean_polar",
           "compose", "angle_within"]

#: Spawn-key suffix of the sea's own random stream (see :func:`lfmujoco.link.link_seed`).
SEA_STREAM = 0x53454121  # "SEA!"


@dataclasses.dataclass(frozen=True)
class GaussMarkov:
    """One first-order Gauss-Markov process, in SI units (m/s or rad).

    Attributes
    ----------
    mean : float
    std : float
        Stationary standard deviation (before clipping); 0: constant at the mean.
    time_constant_s : float
        tau = 1/mu, s, > 0.
    minimum, maximum : float
        Limits, -inf/inf for none.
    """

    mean: float
    std: float = 0.0
    time_constant_s: float = 60.0
    minimum: float = -math.inf
    maximum: float = math.inf

    @classmethod
    def from_spec(cls, spec, mean: float, scale: float = 1.0) -> "GaussMarkov":
        """From a validated :class:`lfmujoco.scenario.GaussMarkovSpec` (its std and limits in
        the scenario's unit, ``scale`` SI units each: pi/180 for degrees) about ``mean`` (SI):
        its time constant as given."""
        lo = -math.inf if spec.min is None else spec.min * scale
        hi = math.inf if spec.max is None else spec.max * scale
        if scale != 1.0:  # an angle: its mean by whole turns into its limits
            mean = angle_within(mean, lo, hi)
        return cls(mean, spec.std * scale, spec.time_constant_s, lo, hi)

    def coefficients(self, period: float) -> tuple[float, float]:
        """(a, b) of x_{k+1} = m + a (x_k - m) + b n_k over ``period`` s."""
        a = math.exp(-period / self.time_constant_s)
        return a, self.std * math.sqrt(max(0.0, 1.0 - a * a))


def gauss_markov_step(x, mean, a, b, n, lo, hi):
    """One exact step of the process, clipped: m + a (x - m) + b n, within [lo, hi]."""
    return np.clip(mean + a * (x - mean) + b * n, lo, hi)


def mean_polar(current) -> tuple[float, float, float]:
    """(speed m/s, horizontal angle rad, vertical angle rad) of a current vector."""
    c = np.asarray(current, dtype=float)
    speed = float(np.linalg.norm(c))
    if speed == 0.0:
        return 0.0, 0.0, 0.0
    return speed, math.atan2(c[1], c[0]), math.asin(max(-1.0, min(1.0, c[2] / speed)))


def angle_within(angle: float, lo: float, hi: float, turn: float = 2 * math.pi) -> float:
    """``angle`` moved by whole turns into [lo, hi] where it fits (so that a mean of -179 deg
    sits within limits of 150 to 210 deg as 181 deg); unchanged where it already fits or no turn does."""
    if lo <= angle <= hi:
        return angle
    if math.isfinite(lo):
        shifted = angle + turn * math.ceil((lo - angle) / turn - 1e-12)
    elif math.isfinite(hi):
        shifted = angle - turn * math.ceil((angle - hi) / turn - 1e-12)
    else:
        return angle
    return shifted if lo - 1e-9 <= shifted <= hi + 1e-9 else angle


def compose(speed, horizontal, vertical) -> np.ndarray:
    """UUV Simulator's vector: V (cos h cos v, sin h cos v, sin v), (..., 3)."""
    speed, h, v = np.broadcast_arrays(np.asarray(speed, float), np.asarray(horizontal, float),
                                      np.asarray(vertical, float))
    return np.stack([speed * np.cos(h) * np.cos(v), speed * np.sin(h) * np.cos(v), speed * np.sin(v)], axis=-1)


def profile_factor(z, seabed_z: float, reference_z: float, exponent: float) -> np.ndarray:
    """The power law ((z - z_bed) / (z_ref - z_bed)) ** alpha, 0 at and below the seabed.

    >>> profile_factor([-20.0, -10.0, 0.0], -20.0, 0.0, 1.0).tolist()
    [0.0, 0.5, 1.0]
    """
    h = (np.asarray(z, dtype=float) - seabed_z) / (reference_z - seabed_z)
    return np.where(h > 0, np.maximum(h, 0.0) ** exponent, 0.0)


def _processes(sc) -> tuple[GaussMarkov, GaussMarkov, GaussMarkov]:
    """The three processes of a scenario's ``[sea]`` table, means from its ``current``."""
    sea = sc.sea
    speed, h, v = mean_polar(sc.current)
    return (GaussMarkov.from_spec(sea.speed, speed), GaussMarkov.from_spec(sea.horizontal_angle_deg, h, math.pi / 180),
            GaussMarkov.from_spec(sea.vertical_angle_deg, v, math.pi / 180))


class Sea:
    """The current of a batch of runs, one control period at a time.

    Parameters
    ----------
    scenarios : sequence of Scenario
        One per run, each with a ``[sea]`` table (``scenario.sea.enabled``).
    seeds : sequence of numpy.random.SeedSequence
        One per run; the sea draws from its own stream of each (:data:`SEA_STREAM`).

    Attributes
    ----------
    state : ndarray, (n_runs, 3)
        Speed m/s, horizontal angle rad, vertical angle rad, at the last :meth:`step`.
    """

    def __init__(self, scenarios: Sequence, seeds: Sequence[np.random.SeedSequence]):
        scenarios = list(scenarios)
        if len(seeds) != len(scenarios):
            raise ValueError(f"seeds must hold one SeedSequence per run ({len(scenarios)}), got {len(seeds)}")
        self.n_runs = len(scenarios)
        procs = [_processes(sc) for sc in scenarios]
        period = [sc.control_period for sc in scenarios]
        self.mean = np.array([[p.mean for p in ps] for ps in procs])  # (n_runs, 3)
        ab = np.array([[p.coefficients(T) for p in ps] for ps, T in zip(procs, period)])  # (n_runs, 3, 2)
        self._a, self._b = ab[..., 0], ab[..., 1]
        self.lo = np.array([[p.minimum for p in ps] for ps in procs])
        self.hi = np.array([[p.maximum for p in ps] for ps in procs])
        prof = [sc.sea.profile for sc in scenarios]
        self.profiled = any(p is not None for p in prof)
        # (n_runs,) each: the profile's seabed, reference height and exponent (exponent 0: uniform)
        self._bed = np.array([p.seabed_z_m if p is not None else -1.0 for p in prof], dtype=float)
        self._ref = np.array([p.reference_z_m if p is not None else 0.0 for p in prof], dtype=float)
        self._alpha = np.array([p.exponent if p is not None else 0.0 for p in prof], dtype=float)
        self._uniform = np.array([p is None for p in prof])
        self.seeds = list(seeds)
        self.state = self.mean.copy()
        self._rng: list = [None] * self.n_runs  # each run's generator, renewed by reset()
        self._started = np.zeros(self.n_runs, bool)  # whether a run has given its mean since its reset
        self.reset()

    def reset(self, rows=None, seeds=None) -> None:
        """Every run (or the runs of the mask ``rows``) back at its mean, its generator
        renewed from its seed (or from ``seeds``, one SeedSequence per run, where given)."""
        rows = np.ones(self.n_runs, bool) if rows is None else np.asarray(rows, bool)
        for r in np.flatnonzero(rows):
            if seeds is not None and seeds[r] is not None:
                self.seeds[r] = seeds[r]
            self._rng[r] = np.random.default_rng(link_seed(self.seeds[r], SEA_STREAM))
            self.state[r] = self.mean[r]
            self._started[r] = False

    def step(self, rows=None) -> np.ndarray:
        """The current of this control period for every run, world frame, (n_runs, 3) m/s
        (at the profile's reference height). The first call after a reset gives the mean;
        each later one steps the runs of the mask ``rows`` (default: all) one period."""
        rows = np.ones(self.n_runs, bool) if rows is None else np.asarray(rows, bool)
        for r in np.flatnonzero(rows):
            if not self._started[r]:
                self._started[r] = True
                continue
            n = self._rng[r].standard_normal(3)
            self.state[r] = gauss_markov_step(self.state[r], self.mean[r], self._a[r], self._b[r], n,
                                              self.lo[r], self.hi[r])
        return self.current()

    def current(self) -> np.ndarray:
        """(n_runs, 3) m/s, the current at the reference height now."""
        return compose(self.state[:, 0], self.state[:, 1], self.state[:, 2])

    def factor(self, z) -> np.ndarray:
        """The depth profile's factor at heights ``z`` (n_runs, ...) m: 1 without a profile."""
        z = np.asarray(z, dtype=float)
        shape = (self.n_runs,) + (1,) * (z.ndim - 1)
        bed, ref, alpha = (x.reshape(shape) for x in (self._bed, self._ref, self._alpha))
        with np.errstate(divide="ignore", invalid="ignore"):  # the rows without a profile are replaced
            f = profile_factor(z, bed, ref, alpha)
        return np.where(self._uniform.reshape(shape), 1.0, f)

    def at(self, z) -> np.ndarray:
        """The current at heights ``z`` (n_runs, n_bodies) m: (n_runs, n_bodies, 3) m/s."""
        return self.current()[:, None, :] * self.factor(z)[..., None]
