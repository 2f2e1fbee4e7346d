"""The leader's state estimate (Sec. 6, the followers' view of the leader): its error
against the true state, beside the raw measurements' error."""

from __future__ import annotations

import numpy as np

from lfmujoco.controllers.estimation import STATE_NAMES
from lfmujoco.kinematics import wrap_angle
from lfmujoco.metrics.group import Group, SummaryRow, degrees, floats
from lfmujoco.metrics.running import RunningRMS

__all__ = ["LeaderEstimate"]


class LeaderEstimate(Group):
    """RMS error of the leader's estimated state (x, y, psi, u, v, r) and of each sensor
    (parameters: :class:`Group`; every run with estimation on and the same sensors)."""

    summary_rows = (  # the raw measurement's row (with x and y sensors only) beside the estimate's
        SummaryRow("leader KF estimate error x (m)", "leader.estimate.position_rmse_m.x", (30, 0)),
        SummaryRow("leader raw measurement error x (m)", "leader.estimate.measurement_rmse_m.x", (30, 1)),
        SummaryRow("leader KF estimate error y (m)", "leader.estimate.position_rmse_m.y", (30, 2)),
        SummaryRow("leader raw measurement error y (m)", "leader.estimate.measurement_rmse_m.y", (30, 3)),
    )

    @classmethod
    def applies(cls, scenarios, geometries) -> bool:
        return scenarios[0].estimation.enabled

    def __init__(self, scenarios, geometries, clock):
        super().__init__(scenarios, geometries, clock)
        R = self.n_runs
        self.sensors = list(scenarios[0].estimation.sensors)  # names, in the measurement's column order
        self.sensor_states = [STATE_NAMES.index(x) for x in self.sensors]  # each sensor's state index
        self.psi_sensor = self.sensors.index("psi") if "psi" in self.sensors else None  # its column, to wrap
        self.estimate_rms = RunningRMS((R, len(STATE_NAMES)))  # m, m, rad, m/s, m/s, rad/s
        self.measurement_rms = RunningRMS((R, len(self.sensors)))  # each sensor's unit

    def update(self, record, mask) -> None:
        lead = record["hull"][:, :, 0]
        truth = np.concatenate([lead["eta"], lead["nu"]], axis=-1)
        err = record["estimate"] - truth
        err[..., 2] = wrap_angle(err[..., 2])
        self.estimate_rms.update(err, mask)
        merr = record["measurement"] - truth[..., self.sensor_states]
        if self.psi_sensor is not None:
            merr[..., self.psi_sensor] = wrap_angle(merr[..., self.psi_sensor])
        self.measurement_rms.update(merr, mask)

    def result(self, r: int, status: str) -> dict:
        e = floats(self.estimate_rms.value()[r])
        estimate = {
            "position_rmse_m": {"x": e[0], "y": e[1]},
            "heading_rmse_deg": degrees(e[2]),
            "velocity_rmse_mps": {"u": e[3], "v": e[4]},
            "sensors": list(self.scenarios[r].estimation.sensors),
        }
        if {"x", "y"} <= set(estimate["sensors"]):
            m = self.measurement_rms.value()[r]
            estimate["measurement_rmse_m"] = {ax: float(m[estimate["sensors"].index(ax)]) for ax in ("x", "y")}
        return {"leader": {"estimate": estimate}}
