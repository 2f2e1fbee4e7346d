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

With ``[sea.waves]`` (:class:`SeaWaves`), every run also has its own irregular wave field
(:class:`lfmujoco.waves.WaveField`), drawn at each reset from its own stream of the run's
seed (:data:`lfmujoco.waves.WAVE_STREAM`): the physics reads its table (the hydrodynamics' userdata block,
:meth:`lfmujoco.sim.Simulation.set_waves`), the record its velocity at every hydrodynamic
body and its elevation at the world origin, and the run stops, as a divergence does, when
a hull's or the payload's top reaches the still surface (:func:`surface_breaches`).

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

from lfmujoco import waves
from lfmujoco.geometry import hull_params
from lfmujoco.link import link_seed
from lfmujoco.params import MINERVA

__all__ = ["Sea", "GaussMarkov", "SEA_STREAM", "profile_factor", "gauss_markov_step", "mean_polar",
           "compose", "angle_within", "SeaWaves", "has_waves", "wave_field", "body_half_extents", "body_tops",
           "surface_breaches"]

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
        # (n_runs,) the runs whose sea is held: every std 0 (b = 0), so that a step is the
        # deterministic x -> clip(m + a (x - m), lo, hi) whatever its draw (m + a (x - m) is never
        # -0.0, so adding b n = +-0.0 changes no bit), and the state after the first step, x1,
        # is a fixed point of it (checked bit for bit). Such a run's every later state is x1:
        # it is set, not stepped, and draws nothing (its generator is the sea's own: no other
        # draw moves). tests/physics/test_sea_held.py checks it against the stepped process.
        x1 = gauss_markov_step(self.mean, self.mean, self._a, self._b, 0.0, self.lo, self.hi)
        x2 = gauss_markov_step(x1, self.mean, self._a, self._b, 0.0, self.lo, self.hi)
        same = (x1 == x2) & (np.signbit(x1) == np.signbit(x2)) | (np.isnan(x1) & np.isnan(x2))
        self._held = np.all(self._b == 0.0, axis=1) & np.all(same, axis=1)
        self._x1 = x1
        self._composed = None  # (state's bytes, compose(state)): the last current, reused while the state holds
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
        first = rows & ~self._started  # these give their mean (the state the reset left)
        self._started |= first
        go = rows & ~first
        held = go & self._held
        if held.any():
            self.state[held] = self._x1[held]
        for r in np.flatnonzero(go & ~self._held):
            n = self._rng[r].standard_normal(3)
            self.state[r] = gauss_markov_step(self.state[r], self.mean[r], self._a[r], self._b[r], n,
                                              self.lo[r], self.hi[r])
        return self.current()

    def current(self) -> np.ndarray:
        """(n_runs, 3) m/s, the current at the reference height now."""
        key = self.state.tobytes()
        if self._composed is None or self._composed[0] != key:  # the same state, the same bits
            self._composed = (key, compose(self.state[:, 0], self.state[:, 1], self.state[:, 2]))
        return self._composed[1].copy()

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
        if not self.profiled:  # the factor is 1 everywhere, and c * 1.0 is c, bit for bit
            z = np.asarray(z, dtype=float)
            shape = np.broadcast_shapes(z.shape, (self.n_runs,) + (1,) * (z.ndim - 1)) + (1,)  # factor's, (..., 1)
            c = self.current()[:, None, :]
            return np.broadcast_to(c, np.broadcast_shapes(c.shape, shape)).copy()
        return self.current()[:, None, :] * self.factor(z)[..., None]


# -- waves ([sea.waves]) ----------------------------------------------------------------------
def has_waves(sc) -> bool:
    """Whether a scenario has irregular waves (a ``[sea.waves]`` table)."""
    return sc.sea is not None and sc.sea.waves is not None


def wave_field(spec, seed: np.random.SeedSequence):
    """The :class:`lfmujoco.waves.WaveField` of one run: ``spec`` (a validated
    :class:`lfmujoco.scenario.Waves`) drawn from the run's own wave stream of ``seed``, the
    surface at world z = ``spec.surface_z``, the seabed ``spec.water_depth`` below it. The same
    seed gives the same field, alone, in a batch, or redrawn for the video's overlay."""
    rng = np.random.default_rng(link_seed(seed, waves.WAVE_STREAM))
    return waves.WaveField.from_spectrum(spec, spec.components, rng, water_depth=spec.water_depth,
                                         surface_z=spec.surface_z)


def body_half_extents(sc, geometry) -> np.ndarray:
    """(n_bodies, 3) m, the half sizes of each hydrodynamic body's box in its own frame: every
    hull's (its vehicle's ``hull_size``, leader first), then the payload's cube (``payload.side``)."""
    boxes = [np.asarray(h.hull_size, dtype=float) / 2.0 for h in hull_params(sc, MINERVA)]
    if geometry.payload:
        boxes.append(np.full(3, sc.payload.side / 2.0))
    return np.array(boxes)


def body_tops(position, quaternion, half_extents) -> np.ndarray:
    """World z of the highest corner of each body's box, (..., n_bodies) m.

    ``position`` (..., n_bodies, 3) world, ``quaternion`` (..., n_bodies, 4) (w, x, y, z, body
    to world), ``half_extents`` (n_bodies, 3). A box's corner reaches ``z + sum_j |R_zj| e_j``,
    with R_z the third row of its rotation (the world's z-axis in the body frame).

    >>> body_tops([[0.0, 0.0, -1.0]], [[1.0, 0.0, 0.0, 0.0]], [[0.72, 0.41, 0.40]]).tolist()
    [-0.6]
    """
    q = np.asarray(quaternion, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r_z = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)
    return np.asarray(position, dtype=float)[..., 2] + (np.abs(r_z) * np.asarray(half_extents, float)).sum(axis=-1)


def surface_breaches(tops, surface_z, names) -> list[str | None]:
    """Per run, why it must stop (a body's top at or above the still surface), or None.

    ``tops`` (n_runs, n_bodies) m (:func:`body_tops`), ``surface_z`` (n_runs,) world z of the
    still surface, ``names`` the bodies' names (hulls, then ``"payload"``). The still surface,
    not the local crest, is the limit: the linear kinematics hold below it only (docs/sea.md).

    >>> surface_breaches([[19.0, 19.2]], [20.0], ["leader", "payload"])
    [None]
    >>> surface_breaches([[19.0, 20.2]], [20.0], ["leader", "payload"])[0][:58]
    'the payload broke the surface: its top at z = 20.20 m reac'
    """
    tops = np.asarray(tops, dtype=float)
    zs = np.asarray(surface_z, dtype=float)
    out: list[str | None] = [None] * len(tops)
    for r in np.flatnonzero((tops >= zs[:, None]).any(axis=1) | ~np.isfinite(tops).all(axis=1)):
        b = int(np.argmax(np.where(np.isfinite(tops[r]), tops[r], np.inf)))
        who = "the payload" if names[b] == "payload" else f"hull {names[b]!r}"
        out[r] = (f"{who} broke the surface: its top at z = {tops[r, b]:.2f} m reaches the still surface at "
                  f"z = {zs[r]:g} m ({zs[r]:g} m above z = 0, sea.waves.mission_depth_m); stopped")
    return out


class SeaWaves:
    """The waves of a batch of runs: each run's wave field, its velocity at the bodies, and
    the surface check (a ``[sea.waves]`` table in every run: its presence and component count
    are the batch's, :mod:`lfmujoco.batching`).

    Parameters
    ----------
    scenarios : sequence of Scenario
        One per run, each with ``sea.waves``.
    seeds : sequence of numpy.random.SeedSequence
        One per run; the waves draw from their own stream of each.
    geometries : sequence of lfmujoco.geometry.TeamGeometry
        One per run: the hull names and whether there is a payload.

    Attributes
    ----------
    fields : list of lfmujoco.waves.WaveField
        Each run's, drawn at the last :meth:`reset`.
    """

    def __init__(self, scenarios: Sequence, seeds: Sequence[np.random.SeedSequence], geometries: Sequence):
        scenarios = list(scenarios)
        if len(seeds) != len(scenarios):
            raise ValueError(f"seeds must hold one SeedSequence per run ({len(scenarios)}), got {len(seeds)}")
        self.specs = [sc.sea.waves for sc in scenarios]  # each run's validated [sea.waves]
        self.n_runs = len(scenarios)
        self.names = list(geometries[0].names) + (["payload"] if geometries[0].payload else [])  # the bodies
        self.surface_z = np.array([w.surface_z for w in self.specs])  # (n_runs,) m, world z of the still surface
        self.water_depth = np.array([w.water_depth for w in self.specs])  # (n_runs,) m, surface to seabed
        # (n_runs, n_bodies, 3) m, each body's box half sizes
        self.half_extents = np.stack([body_half_extents(sc, g) for sc, g in zip(scenarios, geometries)])
        self._reach = np.linalg.norm(self.half_extents, axis=-1)  # (n_runs, n_bodies) m, each box's half-diagonal
        self.seeds = list(seeds)
        self.fields: list = [None] * self.n_runs
        self._tables = None  # (n_runs, n, 6) every field's table, what the record evaluates
        self.reset()

    def reset(self, rows=None, seeds=None) -> None:
        """Draw each run's field (or the fields of the runs of the mask ``rows``) anew from its
        seed (or from ``seeds``, one SeedSequence per run, where given)."""
        rows = np.ones(self.n_runs, bool) if rows is None else np.asarray(rows, bool)
        for r in np.flatnonzero(rows):
            if seeds is not None and seeds[r] is not None:
                self.seeds[r] = seeds[r]
            self.fields[r] = wave_field(self.specs[r], self.seeds[r])
        self._tables = np.stack([f.table() for f in self.fields])
        self._batch = waves.WaveBatch(self._tables, self.water_depth, self.surface_z)  # what the record evaluates

    def tables(self) -> np.ndarray:
        """(n_runs, n_components, 6) every run's component table (a, omega, k, cos b, sin b, phase)."""
        return self._tables.copy()

    def install(self, sim) -> None:
        """Write every run's field into the physics (the hydrodynamics' userdata block)."""
        sim.set_waves(self.tables(), self.water_depth, self.surface_z)

    def velocity(self, points, t, rows=None) -> np.ndarray:
        """(n_runs, n_bodies, 3) m/s, the water's orbital velocity at ``points`` (n_runs, n_bodies, 3)
        world, each run at its own time ``t`` (n_runs,) s; NaN outside the mask ``rows`` (default: all),
        whose bodies need not be under the surface. Bit for bit each field's
        :meth:`lfmujoco.waves.WaveField.velocity`, evaluated for every run at once
        (:class:`lfmujoco.waves.WaveBatch`), without the field's checks of the points."""
        points = np.asarray(points, dtype=float)
        t = np.broadcast_to(np.asarray(t, dtype=float), (self.n_runs,))
        if rows is None or np.all(rows):
            return self._batch.velocity(points, t)
        out = np.full(points.shape, np.nan)
        rows = np.flatnonzero(rows)
        out[rows] = self._batch.velocity(points[rows], t[rows], rows)
        return out

    def elevation(self, xy, t, rows=None) -> np.ndarray:
        """(n_runs,) m, each run's surface elevation at the horizontal point ``xy`` (2,) at its time
        ``t``; NaN outside the mask ``rows`` (default: all). Bit for bit each field's
        :meth:`lfmujoco.waves.WaveField.elevation` (:class:`lfmujoco.waves.WaveBatch`)."""
        t = np.broadcast_to(np.asarray(t, dtype=float), (self.n_runs,))
        xy = np.asarray(xy, dtype=float)
        if rows is None or np.all(rows):
            return self._batch.elevation(xy, t)
        out = np.full(self.n_runs, np.nan)
        rows = np.flatnonzero(rows)
        out[rows] = self._batch.elevation(xy, t[rows], rows)
        return out

    def breaches(self, position, quaternion) -> list[str | None]:
        """Per run, why it must stop (a body's top at or above the still surface), or None:
        ``position`` (n_runs, n_bodies, 3), ``quaternion`` (n_runs, n_bodies, 4) of every body.

        A bound first, which decides most periods alone: a box's top, z + sum_j |R_zj| e_j, is
        at most z + |R_z| |e| (Cauchy-Schwarz), and the third row R_z that :func:`body_tops`
        computes from a quaternion q is |q|^2 times a unit vector plus (1 - |q|^2) e_z, so
        |R_z| <= 2 while | |q|^2 - 1 | <= 1/2 (the physics keeps |q| = 1 to rounding). Where
        every body's z + 2 |e| lies below the still surface, no top can reach it; otherwise
        (or where anything is not finite) the exact test decides, as before."""
        p, q = np.asarray(position, dtype=float), np.asarray(quaternion, dtype=float)
        q2 = (q * q).sum(axis=-1)
        if np.all(p[..., 2] + 2.0 * self._reach < self.surface_z[:, None]) and np.all(np.abs(q2 - 1.0) <= 0.5):
            return [None] * self.n_runs
        return surface_breaches(body_tops(p, q, self.half_extents), self.surface_z, self.names)
