"""The waves the team met (with ``[sea.waves]``, :mod:`lfmujoco.sea`, docs/sea.md).

Keys of ``metrics.json``: ``sea.waves = {"hs_m", "tp_s", "measured_hs_m",
"orbital_velocity_rms_mps"}``:

- ``hs_m``, ``tp_s``: the scenario's target significant height and peak period;
- ``measured_hs_m``: 4 sqrt(m0) of the record, m0 the variance of the surface elevation at
  the world origin (a fixed point: the field is homogeneous, and a fixed point sees the
  frequencies undistorted by the team's own motion) over the run's periods,
  Hs = 4 sqrt(m0) [DNV-RP-C205, the sea state's definitions, Sec. 3.5; section not checked
  here]. Over a 200 s run (25 peak periods) a realisation's Hs differs from the target by
  several per cent;
- ``orbital_velocity_rms_mps``: per hull (by name) and ``"payload"``, sqrt(mean |u_w|^2) of
  the waves' 3-D orbital velocity at the body's position over the run, m/s.

The sweep's cells carry the measured Hs and each body's orbital velocity.
"""

from __future__ import annotations

import math

import numpy as np

from lfmujoco.metrics.group import Group, SummaryRow, optional
from lfmujoco.metrics.running import RunningMean

__all__ = ["SeaState", "significant_height"]


def significant_height(elevation, mask=None) -> float:
    """Hs = 4 sqrt(m0) of an elevation record (m), m0 its variance about its mean, over the
    samples of ``mask``; NaN without a sample.

    >>> t = np.arange(0.0, 800.0, 0.1)
    >>> round(significant_height(np.cos(2 * np.pi * t / 8.0)), 4)   # a regular wave: Hs = 2 sqrt(2) a
    2.8284
    """
    e = np.asarray(elevation, dtype=float)
    e = e if mask is None else e[np.asarray(mask, bool)]
    if not e.size:
        return float("nan")
    return 4.0 * math.sqrt(max(0.0, float(np.mean(e * e) - np.mean(e) ** 2)))


class SeaState(Group):
    """The target sea state, the measured Hs, and each body's orbital velocity RMS."""

    # patterns ("*"), so that only a sweep whose runs have [sea.waves] gets these columns
    cell_stats = {"m.sea.waves*.measured_hs_m": "max", "m.sea.waves*.orbital_velocity_rms_mps.*": "max"}
    summary_rows = (SummaryRow("waves: measured Hs (m)", "sea.waves.measured_hs_m", (30, 2)),
                    SummaryRow("waves: orbital velocity RMS at the payload (m/s)",
                               "sea.waves.orbital_velocity_rms_mps.payload", (30, 3)))

    @classmethod
    def applies(cls, scenarios, geometries) -> bool:
        sea = scenarios[0].sea
        return sea is not None and sea.waves is not None

    def __init__(self, scenarios, geometries, clock):
        super().__init__(scenarios, geometries, clock)
        R = self.n_runs
        self.bodies = list(geometries[0].names) + (["payload"] if geometries[0].payload else [])  # record order
        self.elevation = RunningMean((R,))  # m, at the origin
        self.elevation_sq = RunningMean((R,))  # m^2
        self.speed_sq = RunningMean((R, len(self.bodies)))  # m^2/s^2, |u_w|^2 at each body

    def update(self, record, mask) -> None:
        e = record["wave_elevation"]  # (R, T) m
        self.elevation.update(e, mask)
        self.elevation_sq.update(e * e, mask)
        u = record["wave_velocity"]  # (R, T, n_bodies, 3) m/s
        sq = np.square(u).sum(axis=-1)
        self.speed_sq.update(sq, np.broadcast_to(mask[..., None], sq.shape))

    def result(self, r: int, status: str) -> dict:
        spec = self.scenarios[r].sea.waves
        mean, sq = float(self.elevation.value()[r]), float(self.elevation_sq.value()[r])
        hs = 4.0 * math.sqrt(max(0.0, sq - mean * mean)) if math.isfinite(sq) else float("nan")
        rms = np.sqrt(self.speed_sq.value()[r])
        return {"sea": {"waves": {"hs_m": spec.hs_m, "tp_s": spec.tp_s, "measured_hs_m": optional(hs),
                                  "orbital_velocity_rms_mps": {b: optional(v) for b, v in zip(self.bodies, rms)}}}}
