"""A run's result: its scenario, status, metrics and log, and the log's views per hull and payload.

:func:`lfmujoco.loop.simulate` returns a :class:`SimResult` per run; the CLI's outputs, the
figures and the video read it. The views (:class:`HullLog`, :class:`PayloadLog`) are
slices of the structured records (:func:`lfmujoco.logs.record_dtype`), in the shape of
earlier versions: ``result.hulls["leader"].eta``, ``result.payload.tension``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lfmujoco.logs import RawLog

__all__ = ["SimResult", "HullLog", "PayloadLog"]


@dataclasses.dataclass
class HullLog:
    """Per control period, for one hull: views of the records."""

    eta: np.ndarray  # (n, 3) x m, y m, psi rad (true)
    nu: np.ndarray  # (n, 3) u, v m/s, r rad/s (true, body)
    position: np.ndarray  # (n, 3) m, world
    euler: np.ndarray  # (n, 3) roll, pitch, yaw rad
    tilt: np.ndarray  # (n,) rad, body z-axis from the vertical
    forces_requested: np.ndarray  # (n, 5) N
    forces: np.ndarray  # (n, 5) N, applied
    saturated: np.ndarray  # (n, 5) bool
    wrench_requested: np.ndarray  # (n, 6) N, N m: surge sway heave roll pitch yaw
    wrench_applied: np.ndarray  # (n, 6) T_a f


@dataclasses.dataclass
class PayloadLog:
    position: np.ndarray  # (n, 3) m, geometric centre
    euler: np.ndarray  # (n, 3) rad
    tilt: np.ndarray  # (n,) rad
    velocity: np.ndarray  # (n, 3) m/s, world
    tension: np.ndarray  # (n, n_cables) N
    cable_vector: np.ndarray  # (n, n_cables, 3) m, padeye -> hull cable site, world
    hull_clearance: np.ndarray  # (n, n_hulls) m, payload-hull surface gap

    @property
    def contacts(self) -> np.ndarray:
        return (self.hull_clearance.min(axis=1) <= 0.0).astype(int)


class SimResult:
    """One run: its scenario, status, metrics, and its log (in memory or on disk).

    Attributes
    ----------
    scenario : Scenario
    status : {"completed", "diverged", "interrupted"}
    reason : str or None
        Why it diverged.
    metrics : dict
        The ``metrics.json`` dict.
    geometry : lfmujoco.geometry.TeamGeometry
    log : structured ndarray, RawLog or None
    """

    def __init__(self, scenario, geometry, status, reason, metrics, log, wall_time_s, thrust_limit):
        self.scenario = scenario
        self.geometry = geometry
        self.status = status
        self.reason = reason
        self.metrics = metrics
        self.log = log
        self.wall_time_s = wall_time_s
        self.thrust_limit = thrust_limit
        self.timestep = scenario.timestep
        self.control_period = scenario.control_period
        self._records = None

    @property
    def records(self) -> np.ndarray:
        """Every record (loads a streamed log from disk)."""
        if self._records is None:
            if self.log is None:
                raise ValueError("this run kept no log (simulate(..., log=None))")
            self._records = self.log.read() if isinstance(self.log, RawLog) else self.log
        return self._records

    # views in the shape of earlier versions: result.hulls["leader"].eta, ...
    @property
    def leader(self) -> str:
        return self.geometry.names[0]

    @property
    def followers(self) -> list[str]:
        return list(self.geometry.names[1:])

    @property
    def t(self) -> np.ndarray:
        return self.records["t"]

    @property
    def hulls(self) -> dict[str, HullLog]:
        h = self.records["hull"]
        return {name: HullLog(*(h[name_][:, i] for name_ in h.dtype.names)) for i, name in enumerate(self.geometry.names)}

    @property
    def reference(self) -> np.ndarray:
        return self.records["reference"]

    @property
    def reference_velocity(self) -> np.ndarray:
        return self.records["reference_velocity"]

    @property
    def desired_pose(self) -> dict[str, np.ndarray]:
        if not self.followers:
            return {}
        f = self.records["follower"]["desired_pose"]
        return {name: f[:, i] for i, name in enumerate(self.followers)}

    @property
    def desired_velocity(self) -> dict[str, np.ndarray]:
        if not self.followers:
            return {}
        f = self.records["follower"]["desired_velocity"]
        return {name: f[:, i] for i, name in enumerate(self.followers)}

    @property
    def leader_sensors(self) -> tuple:
        return tuple(self.scenario.estimation.sensors) if self.scenario.estimation.enabled else ()

    @property
    def leader_measurement(self):
        return self.records["measurement"] if "measurement" in self.records.dtype.names else None

    @property
    def leader_estimate(self):
        return self.records["estimate"] if "estimate" in self.records.dtype.names else None

    @property
    def hull_separation(self) -> np.ndarray:
        return self.records["hull_separation"]

    @property
    def hull_clearance(self) -> np.ndarray:
        return self.records["hull_clearance"]

    @property
    def payload(self) -> PayloadLog | None:
        if "payload" not in self.records.dtype.names:
            return None
        p = self.records["payload"]
        return PayloadLog(p["position"], p["euler"], p["tilt"], p["velocity"], p["tension"], p["cable_vector"],
                          p["clearance"])
