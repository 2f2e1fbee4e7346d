"""What every hull's thrusters are asked for and give: peaks, saturation, the vertical
thrust, and the leader's thrust per trajectory segment and its rate.

Requirement 3 (paper Sec. 3-4): every applied thruster force within the 300 N operating
range. The paper meets it by saturating at that limit; a scenario that raises
``thrust_limit`` (say to the 340 N maximum) can break it. How often the controllers
*ask* for more is reported beside it.
"""

from __future__ import annotations

import numpy as np

from lfmujoco.controllers.allocation import HORIZONTAL
from lfmujoco.geometry import hull_vehicles, n_thrusters
from lfmujoco.kinematics import SURGE_SWAY_YAW
from lfmujoco.metrics.group import Group, SummaryRow, floats
from lfmujoco.metrics.running import Previous, RunningMax, RunningMean, RunningRMS
from lfmujoco.params import OPERATING_THRUST_N

__all__ = ["Thrust", "THRUST_LIMIT"]

THRUST_LIMIT = OPERATING_THRUST_N  # N, requirement 3 [Paper Sec. 3-4]
N_THRUSTERS = 5  # per hull (models/minerva.xml)
_H_COLS = list(HORIZONTAL[1])  # the horizontal thrusters (f1, f4, f5)


def _wrench(a) -> dict:
    return {"surge_N": float(a[0]), "sway_N": float(a[1]), "yaw_Nm": float(a[2])}


class Thrust(Group):
    """Thrust statistics of every hull of a batch (parameters: :class:`Group`)."""

    cell_stats = {"m.leader.thrust_rate_rms_N_per_s.horizontal_mean": "max",
                  "m.followers.*.thrust_rate_rms_N_per_s.horizontal_mean": "max"}
    summary_rows = (
        SummaryRow("leader thrust rate RMS, horizontal mean (N/s)", "leader.thrust_rate_rms_N_per_s.horizontal_mean",
                   (10, 5)),
        SummaryRow("{follower} thrust rate RMS, horizontal mean (N/s)",
                   "followers.*.thrust_rate_rms_N_per_s.horizontal_mean", (20, 20)),
    )

    def __init__(self, scenarios, geometries, clock):
        super().__init__(scenarios, geometries, clock)
        R, H, F = self.n_runs, self.n_hulls, self.n_followers
        N_THRUSTERS = n_thrusters(scenarios[0])  # noqa: N806: per hull, 5 for Minerva's (models/vehicles/minerva)
        vehicles = hull_vehicles(scenarios[0])
        self.library = vehicles is not None  # hulls of the vehicle library: limits and blocks their own
        self.limit_N = THRUST_LIMIT if not self.library else max(
            OPERATING_THRUST_N if v is None else v.forward_limit for v in vehicles)
        self.limit = np.array([s.thrust_limit for s in scenarios])  # N, (R,) each run's saturation
        knots = [np.concatenate([[0.0], np.cumsum(s.trajectory.segment_times)]) if s.trajectory.segment_times
                 else np.zeros(1) for s in scenarios]
        self.n_segments = max(len(k) - 1 for k in knots)
        self.knots = np.full((R, self.n_segments + 1), np.inf)  # s, (R, S + 1) segment bounds, inf-padded
        for r, k in enumerate(knots):
            self.knots[r, : len(k)] = k
        self.peak = RunningMax((R, H, N_THRUSTERS))  # N, |applied force|
        self.peak_settled = RunningMax((R, H, N_THRUSTERS))  # N, the same after the settle time
        self.peak_request = RunningMax((R, H, N_THRUSTERS))  # N, |requested force|
        self.peak_request_settled = RunningMax((R, H, N_THRUSTERS))  # N, the same after the settle time
        self.peak_wrench_request = RunningMax((R, H, 3))  # N, N, N m: |requested surge, sway, yaw|
        self.peak_wrench = RunningMax((R, H, 3))  # N, N, N m: |applied surge, sway, yaw|
        self.saturation = RunningMean((R, H, N_THRUSTERS))  # fraction of periods each thruster saturated
        self.vertical_mean = RunningMean((R, H))  # N, the two vertical thrusters' sum
        self.vertical_peak = RunningMax((R, H))  # N, the larger vertical thruster's |force|
        self.segment = RunningMax((R, max(self.n_segments, 1), 3))  # N, N, N m: the leader's |request| per segment
        self.rate_rms = RunningRMS((R, 3))  # N/s, N/s, N m/s: the leader's requested wrench rate
        self.previous_request = Previous(R)  # the leader's request before each block
        self.force_rate_rms = RunningRMS((R, H, N_THRUSTERS))  # N/s, each thruster's applied force rate
        self.previous_force = Previous(R)  # every thruster's applied force before each block
        self.first_surge = np.full((R, F), np.nan)  # N, each follower's surge request at its first period

    def update(self, record, mask) -> None:
        hull = record["hull"]  # (R, T, H)
        settled = self.clock.settled(record, mask)
        f, f_req = np.abs(hull["forces"]), np.abs(hull["forces_requested"])
        self.peak.update(f, mask)
        self.peak_settled.update(f, settled)
        self.peak_request.update(f_req, mask)
        self.peak_request_settled.update(f_req, settled)
        self.peak_wrench_request.update(np.abs(hull["wrench_requested"][..., SURGE_SWAY_YAW]), mask)
        self.peak_wrench.update(np.abs(hull["wrench_applied"][..., SURGE_SWAY_YAW]), mask)
        self.saturation.update(hull["saturated"].astype(float), mask)
        if self.library:  # any layout: the heave the thrusters give, the largest |force|
            self.vertical_mean.update(hull["wrench_applied"][..., 2], mask)
            self.vertical_peak.update(np.abs(hull["forces"]).max(axis=-1), mask)
        else:
            self.vertical_mean.update(hull["forces"][..., 1] + hull["forces"][..., 2], mask)
            self.vertical_peak.update(np.abs(hull["forces"][..., 1:3]).max(axis=-1), mask)
        req = hull[:, :, 0]["wrench_requested"][..., SURGE_SWAY_YAW]  # (R, T, 3) the leader's
        diff, both = self.previous_request.differences(req, mask)
        self.rate_rms.update(diff / self.clock.dt, both)
        diff, both = self.previous_force.differences(hull["forces"], mask)
        self.force_rate_rms.update(diff / self.clock.dt, both)
        if self.n_segments:
            t = record["t"][..., None]
            seg = (t >= self.knots[:, None, :-1]) & (t < self.knots[:, None, 1:])  # (R, T, S)
            per_seg = np.where(seg[..., None], np.abs(req)[:, :, None, :], np.nan)  # (R, T, S, 3)
            self.segment.update(per_seg, mask)
        if self.n_followers:
            first = mask & (np.cumsum(mask, axis=1) == 1) & (self.clock.steps[:, None] == 0)  # (R, T)
            if first.any():
                r, i = np.nonzero(first)
                self.first_surge[r] = hull[:, :, 1:]["wrench_requested"][r, i, :, 0]

    def _hull(self, r: int, h: int) -> dict:
        rate = self.force_rate_rms.value()[r, h]  # N/s, per thruster, of the force it gave
        return {
            "peak_thrust_N": floats(self.peak.value()[r, h]),
            "peak_thrust_after_settle_N": floats(self.peak_settled.value()[r, h]),
            "peak_requested_thrust_N": floats(self.peak_request.value()[r, h]),
            "peak_wrench": _wrench(self.peak_wrench_request.value()[r, h]),
            "peak_wrench_applied": _wrench(self.peak_wrench.value()[r, h]),
            "saturation_fraction": floats(self.saturation.value()[r, h]),
            "vertical_thrust_mean_N": float(self.vertical_mean.value()[r, h]),
            "vertical_thrust_peak_N": float(self.vertical_peak.value()[r, h]),
            "thrust_rate_rms_N_per_s": {"per_thruster": floats(rate), "horizontal_mean": float(
                rate.mean() if self.library else rate[_H_COLS].mean())},
        }

    def _segment_peaks(self, r: int) -> list[dict]:
        """The leader's peak requests in each trajectory segment it reached."""
        peaks = []
        seg = self.segment.value()[r]
        for i in range(len(self.scenarios[r].trajectory.segment_times or ())):
            if np.all(np.isnan(seg[i])):
                continue
            peaks.append({"segment": i + 1, "t0_s": float(self.knots[r, i]), "t1_s": float(self.knots[r, i + 1]),
                          **_wrench(seg[i])})
        return peaks

    def result(self, r: int, status: str) -> dict:
        peak_applied = float(np.nanmax(self.peak.value()[r])) if self.clock.steps[r] else float("nan")
        requested = self.peak_request_settled.value()[r]
        return {
            "leader": {**self._hull(r, 0), "segment_peaks": self._segment_peaks(r),
                       "thrust_rate_rms": dict(zip(("surge_N_per_s", "sway_N_per_s", "yaw_Nm_per_s"),
                                                   floats(self.rate_rms.value()[r])))},
            "followers": [{**self._hull(r, i + 1), "initial_surge_request_N": float(self.first_surge[r, i])}
                          for i in range(self.n_followers)],
            "requirements": {"thrust": bool(peak_applied <= self.limit_N + 1e-9)},
            "requirement_limits": {"thrust_N": self.limit_N},
            "thrust_requests_within_limit_after_settle": None if np.all(np.isnan(requested))
            else bool(np.nanmax(requested) <= self.limit[r] + 1e-9),
        }
