"""Metrics of a run, accumulated as it runs: RMSEs, thrust peaks, the technical
requirements, station keeping and the payload verdict.

Every statistic is a running one (sums of squares, maxima, run lengths), updated once
per control period for every run of a batch, so that metrics need no memory in
proportion to a run and a stored log gives the same numbers replayed
(:func:`compute_metrics`). RMSEs are over the whole run, as the paper takes them over
its whole 200 s (Sec. 7.1). The technical requirements (paper Sec. 4):

1. each follower's position RMSE against its desired position <= 3 m (per axis);
2. the leader's position RMSE against the reference <= 5 m (per axis);
3. every applied thruster force within the 300 N operating range. The paper meets it
   by saturating at that limit; a scenario that raises ``thrust_limit`` (say to the
   340 N maximum) can break it. How often the controllers *ask* for more is reported
   beside it.

and ours, which catches what a user sees: **station keeping**, each follower within
``requirements.station_error_m`` of its station and ``heading_error_deg`` of its
heading at every period after the settle time.

The payload verdict (:func:`payload_verdict`, ``docs/payload.md``) covers the whole
run; the start-up (before the settle time) is reported beside it.

A run that diverged meets no requirement and has no stable payload.

Example
-------
>>> import numpy as np
>>> acc = RunningRMS((1, 2))                              # one run, two entries
>>> acc.update(np.array([[[3.0, 4.0], [-3.0, 0.0]]]), np.ones((1, 2), bool))  # two periods
>>> acc.value().tolist()
[[3.0, 2.8284271247461903]]
"""

from __future__ import annotations

import json
import math

import numpy as np

from lfmujoco.kinematics import wrap_angle
from lfmujoco.params import OPERATING_THRUST_N

__all__ = [
    "compute_metrics",
    "payload_verdict",
    "station_verdict",
    "MetricsAccumulator",
    "RunningMax",
    "RunningMin",
    "RunningRMS",
    "RunningMean",
    "RunLength",
    "rmse",
    "STABILITY",
    "THRUST_LIMIT",
    "to_json",
]

THRUST_LIMIT = OPERATING_THRUST_N  # N, requirement 3 [Paper Sec. 3-4]

#: Thresholds of "payload stable"; docs/payload.md justifies each.
STABILITY = {
    "max_tilt_deg": 10.0,  # a loose item slides only below friction tan(10 deg) = 0.18
    "max_tension_N": 9806.65,  # working load limit of a 1 t lifting sling
    "cable_angle_deg": 20.0,  # each cable within +-20 deg of its design angle below the horizontal
    "min_clearance_m": 0.10,  # payload-hull surface gap
    "max_all_slack_s": 5.0,  # every cable loose (> 5 cm short of its length) at once
    "slack_m": 0.05,
}


def rmse(error: np.ndarray) -> np.ndarray:
    """Root mean square over time (axis 0), ignoring NaNs: ``sqrt(mean(e^2))``."""
    return np.sqrt(np.nanmean(np.square(error), axis=0))


# -- running statistics over time ------------------------------------------------------------
# Each is fed blocks of samples ``(n_runs, n_times, ...)`` with a mask ``(n_runs, n_times)``
# of the samples that count, and keeps one value per run and entry: the loop feeds it a
# chunk of periods at a time, a replayed log all at once, with the same result.
class _Running:
    def __init__(self, shape):
        self.shape = tuple(shape)

    @staticmethod
    def _mask(mask, value):
        mask = np.asarray(mask, bool)
        return mask.reshape(mask.shape + (1,) * (np.ndim(value) - mask.ndim))


class RunningMax(_Running):
    """Largest value seen per entry (NaN if none); NaN samples are ignored."""

    def __init__(self, shape):
        super().__init__(shape)
        self.best = np.full(self.shape, -np.inf)

    def update(self, value, mask) -> None:
        v = np.where(self._mask(mask, value), value, -np.inf)
        if v.shape[1]:
            self.best = np.fmax(self.best, np.fmax.reduce(v, axis=1))  # fmax skips NaN

    def value(self) -> np.ndarray:
        return np.where(np.isneginf(self.best), np.nan, self.best)


class RunningMin(_Running):
    """Smallest value seen per entry (NaN if none)."""

    def __init__(self, shape):
        super().__init__(shape)
        self.best = np.full(self.shape, np.inf)

    def update(self, value, mask) -> None:
        v = np.where(self._mask(mask, value), value, np.inf)
        if v.shape[1]:
            self.best = np.fmin(self.best, np.fmin.reduce(v, axis=1))

    def value(self) -> np.ndarray:
        return np.where(np.isposinf(self.best), np.nan, self.best)


class RunningMean(_Running):
    """Mean of the samples per entry (NaN if none), NaNs ignored."""

    def __init__(self, shape):
        super().__init__(shape)
        self.total = np.zeros(self.shape)
        self.count = np.zeros(self.shape)

    def update(self, value, mask) -> None:
        ok = self._mask(mask, value) & np.isfinite(value)
        self.total = self.total + np.where(ok, value, 0.0).sum(axis=1)
        self.count = self.count + ok.sum(axis=1)

    def value(self) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return np.where(self.count > 0, self.total / np.maximum(self.count, 1), np.nan)


class RunningRMS(RunningMean):
    """Root mean square of the samples per entry: ``sqrt(mean(x^2))``."""

    def update(self, value, mask) -> None:
        super().update(np.square(value), mask)

    def value(self) -> np.ndarray:
        return np.sqrt(super().value())


class RunLength(_Running):
    """Runs of True in a boolean series per entry: how many (``events``), the longest and
    the total, in samples. A sample outside the mask neither extends nor breaks a run."""

    def __init__(self, shape):
        super().__init__(shape)
        self.current = np.zeros(self.shape, int)
        self.longest = np.zeros(self.shape, int)
        self.events = np.zeros(self.shape, int)
        self.total = np.zeros(self.shape, int)

    def update(self, flag, mask) -> None:
        m = np.broadcast_to(self._mask(mask, flag), np.shape(flag))
        flag = np.asarray(flag, bool)
        for i in range(flag.shape[1]):  # sequential by nature; a few arrays per period
            f, mi = flag[:, i], m[:, i]
            self.events = self.events + (mi & f & (self.current == 0))
            self.current = np.where(mi, np.where(f, self.current + 1, 0), self.current)
            self.longest = np.maximum(self.longest, self.current)
            self.total = self.total + (mi & f)


# -- verdicts ------------------------------------------------------------------------------
def payload_verdict(m: dict) -> dict:
    """``stable`` and the list of criteria that failed (``reasons``), from payload metrics."""
    checks = {
        "tilt": m["max_tilt_deg"] <= STABILITY["max_tilt_deg"],
        "hull_contact": m["contacts"] == 0,
        "clearance": m["min_clearance_m"] >= STABILITY["min_clearance_m"],
        "tension": m["max_tension_N"] <= STABILITY["max_tension_N"],
        "cable_angle": m["cable_angle_deviation_deg"] <= STABILITY["cable_angle_deg"],
        "all_cables_slack": m["longest_all_slack_s"] <= STABILITY["max_all_slack_s"],
    }
    reasons = [name for name, ok in checks.items() if not ok]  # NaN fails every comparison
    return {"stable": not reasons, "reasons": reasons}


def station_verdict(station: dict, limits) -> bool | None:
    """Whether a follower kept its station after the settle time (None: not judged)."""
    err, head = station["max_error_m"], station["max_heading_error_deg"]
    if err is None or head is None or (isinstance(err, float) and math.isnan(err)):
        return None
    return bool(err <= limits.station_error_m and head <= limits.heading_error_deg)


# -- the accumulator ----------------------------------------------------------------------
def spread_directions(geometry) -> tuple[np.ndarray, np.ndarray]:
    """Each cable's design spread direction in the leader's frame, (H, 2), and whether it has one.

    The direction runs from the payload's padeye up to the hull's station, seen from above;
    a cable that hangs straight down has no spread to judge."""
    g = geometry
    d = g.stations[:, :2] - (g.payload_centre + g.padeyes[:, :2])
    reach = np.linalg.norm(d, axis=-1, keepdims=True)
    return np.divide(d, reach, out=np.zeros_like(d), where=reach > 1e-6), reach[..., 0] > 1e-6


def cable_spread_angles(vec, psi, spread_dir, has_spread, cable_length):
    """Each taut cable's angle below the horizontal within its design plane (rad), and slackness.

    The angle is measured in the vertical plane of the cable's design direction, which the
    leader's heading ``psi`` turns; a swing across that plane (a payload trailing behind a
    line abreast) is not a spread. ``vec`` (..., H, 3) runs from padeye up to hull;
    ``spread_dir`` (..., H, 2) and ``has_spread`` (..., H) come from :func:`spread_directions`
    and broadcast against it. Slack cables (shorter than their length by more than
    ``STABILITY["slack_m"]``) and cables without a spread give NaN.

    >>> import numpy as np
    >>> a, slack = cable_spread_angles(np.array([[1.0, 0.0, 1.0]]), 0.0, np.array([[1.0, 0.0]]),
    ...                                np.array([True]), np.array([np.sqrt(2)]))
    >>> round(float(np.degrees(a[0])), 6), bool(slack[0])
    (45.0, False)
    """
    length = np.linalg.norm(vec, axis=-1)
    slack = length < cable_length - STABILITY["slack_m"]
    c, s = np.cos(psi)[..., None], np.sin(psi)[..., None]
    ux, uy = spread_dir[..., 0], spread_dir[..., 1]
    along = vec[..., 0] * (c * ux - s * uy) + vec[..., 1] * (s * ux + c * uy)
    angle = np.arctan2(vec[..., 2], along)
    return np.where(~slack & has_spread, angle, np.nan), slack


class MetricsAccumulator:
    """Every statistic of ``metrics.json`` for a batch of runs, fed one record per period.

    Parameters
    ----------
    scenarios : list of Scenario
        One per run.
    geometry : lfmujoco.team.TeamGeometry
        The team's (shared) structure: names and targets; design cable angles per run
        come from ``geometries``.
    geometries : list of TeamGeometry
        One per run.
    """

    def __init__(self, scenarios, geometry, geometries):
        self.scenarios = scenarios
        self.geometry = geometry
        R, H = len(scenarios), geometry.n_hulls
        F = H - 1
        self.R, self.H, self.F = R, H, F
        self.dt = scenarios[0].control_period
        self.settle = np.array([s.settle_time for s in scenarios])
        self.depth = np.array([-s.depth.depth for s in scenarios])
        self.limit = np.array([s.thrust_limit for s in scenarios])
        knots = [np.concatenate([[0.0], np.cumsum(s.trajectory.segment_times)]) if s.trajectory.segment_times
                 else np.zeros(1) for s in scenarios]
        self.n_seg = max(len(k) - 1 for k in knots)
        self.knots = np.full((R, self.n_seg + 1), np.inf)
        for r, k in enumerate(knots):
            self.knots[r, : len(k)] = k
        self.payload = geometry.payload
        self.design_angle = np.array([g.design_angles for g in geometries]) if self.payload else None
        if self.payload:
            dirs = [spread_directions(g) for g in geometries]
            self.spread_dir = np.array([d for d, _ in dirs])  # leader frame
            self.has_spread = np.array([h for _, h in dirs])
        self.cable_length = np.array([g.cable_lengths for g in geometries]) if self.payload else None
        self.steps = np.zeros(R, int)
        self.sample_time = np.zeros(R)
        self.has_estimate = scenarios[0].estimation.enabled
        s = self
        # hulls
        s.peak_thrust, s.peak_thrust_settled = RunningMax((R, H, 5)), RunningMax((R, H, 5))
        s.peak_request, s.peak_request_settled = RunningMax((R, H, 5)), RunningMax((R, H, 5))
        s.peak_wrench_req, s.peak_wrench = RunningMax((R, H, 3)), RunningMax((R, H, 3))
        s.saturation = RunningMean((R, H, 5))
        s.depth_error, s.roll, s.tilt = RunningMax((R, H)), RunningMax((R, H)), RunningMax((R, H))
        s.vertical_mean, s.vertical_peak = RunningMean((R, H)), RunningMax((R, H))
        # leader
        s.lead_rms, s.heading_rms = RunningRMS((R, 2)), RunningRMS((R,))
        s.rate_rms = RunningRMS((R, 3))
        s.segment = RunningMax((R, max(self.n_seg, 1), 3))
        s.prev_request = None
        if self.has_estimate:
            from lfmujoco.controllers.estimation import STATE_NAMES

            sensors = list(scenarios[0].estimation.sensors)
            s.sensor_idx = [STATE_NAMES.index(x) for x in sensors]
            s.psi_sensor = sensors.index("psi") if "psi" in sensors else None
            s.est_rms, s.meas_rms = RunningRMS((R, 6)), RunningRMS((R, len(sensors)))
        # followers
        if F:
            s.fol_rms, s.fol_vel_rms = RunningRMS((R, F, 2)), RunningRMS((R, F, 2))
            s.station, s.station_head = RunningMax((R, F)), RunningMax((R, F))
            s.first_surge = np.full((R, F), np.nan)
        s.separation, s.clearance = RunningMin((R,)), RunningMin((R,))
        # payload
        if self.payload:
            for prefix in ("", "start_"):
                setattr(s, prefix + "p_tilt", RunningMax((R,)))
                setattr(s, prefix + "p_tension", RunningMax((R,)))
                setattr(s, prefix + "p_clear", RunningMin((R,)))
            s.p_tension_mean = RunningMean((R, H))
            s.p_angle_min, s.p_angle_max = RunningMin((R, H)), RunningMax((R, H))
            s.p_angle_dev = RunningMax((R,))
            s.p_slack, s.p_all_slack = RunLength((R, H)), RunLength((R,))
            s.p_offset, s.p_drop = RunningMax((R,)), RunningMean((R,))
            s.p_contact = RunLength((R,))
            s.p_acc, s.p_depth = RunningMax((R,)), RunningMax((R,))
            s.prev_velocity = None
            s.prev_pvalid = np.zeros(R, bool)
        s.prev_valid = np.zeros(R, bool)

    def update(self, rec: np.ndarray, valid: np.ndarray) -> None:
        """A block of records ``(n_runs, n_times)``; ``valid`` marks the ones that count."""
        a = np.asarray(valid, bool)
        if not a.any():
            return
        hull = rec["hull"]  # (R, T, H)
        t = rec["t"]
        settled = a & (t >= self.settle[:, None])
        f, f_req = np.abs(hull["forces"]), np.abs(hull["forces_requested"])
        self.peak_thrust.update(f, a)
        self.peak_thrust_settled.update(f, settled)
        self.peak_request.update(f_req, a)
        self.peak_request_settled.update(f_req, settled)
        rows = [0, 1, 5]
        self.peak_wrench_req.update(np.abs(hull["wrench_requested"][..., rows]), a)
        self.peak_wrench.update(np.abs(hull["wrench_applied"][..., rows]), a)
        self.saturation.update(hull["saturated"].astype(float), a)
        self.depth_error.update(np.abs(hull["position"][..., 2] - self.depth[:, None, None]), a)
        self.roll.update(np.abs(hull["euler"][..., 0]), a)
        self.tilt.update(hull["tilt"], a)
        self.vertical_mean.update(hull["forces"][..., 1] + hull["forces"][..., 2], a)
        self.vertical_peak.update(np.abs(hull["forces"][..., 1:3]).max(axis=-1), a)

        lead = hull[:, :, 0]
        self.lead_rms.update(lead["eta"][..., :2] - rec["reference"][..., :2], a)
        self.heading_rms.update(wrap_angle(lead["eta"][..., 2] - rec["reference"][..., 2]), a)
        req = lead["wrench_requested"][..., rows]  # (R, T, 3)
        prev = req[:, :1] if self.prev_request is None else self.prev_request[:, None]
        prev_ok = np.zeros((self.R, 1), bool) if self.prev_request is None else self.prev_valid[:, None]
        both = np.concatenate([prev_ok, a], axis=1)
        self.rate_rms.update(np.diff(np.concatenate([prev, req], axis=1), axis=1) / self.dt, both[:, 1:] & both[:, :-1])
        self.prev_request, self.prev_valid = _last(req, a, self.prev_request), _last_valid(a, self.prev_valid)
        if self.n_seg:
            seg = (t[..., None] >= self.knots[:, None, :-1]) & (t[..., None] < self.knots[:, None, 1:])  # (R, T, S)
            per_seg = np.where(seg[..., None], np.abs(req)[:, :, None, :], np.nan)  # (R, T, S, 3)
            self.segment.update(per_seg, a)
        if self.has_estimate:
            truth = np.concatenate([lead["eta"], lead["nu"]], axis=-1)
            err = rec["estimate"] - truth
            err[..., 2] = wrap_angle(err[..., 2])
            self.est_rms.update(err, a)
            merr = rec["measurement"] - truth[..., self.sensor_idx]
            if self.psi_sensor is not None:
                merr[..., self.psi_sensor] = wrap_angle(merr[..., self.psi_sensor])
            self.meas_rms.update(merr, a)

        if self.F:
            fol = hull[:, :, 1:]
            desired = rec["follower"]
            self.fol_rms.update(fol["eta"][..., :2] - desired["desired_pose"][..., :2], a)
            self.fol_vel_rms.update(fol["nu"][..., :2] - desired["desired_velocity"][..., :2], a)
            off = np.linalg.norm(fol["eta"][..., :2] - desired["desired_pose"][..., :2], axis=-1)
            head = np.abs(wrap_angle(fol["eta"][..., 2] - desired["desired_pose"][..., 2]))
            self.station.update(off, settled)
            self.station_head.update(head, settled)
            first = a & (np.cumsum(a, axis=1) == 1) & (self.steps[:, None] == 0)  # (R, T)
            if first.any():
                r, i = np.nonzero(first)
                self.first_surge[r] = fol["wrench_requested"][r, i, :, 0]
        self.separation.update(rec["hull_separation"], settled)
        self.clearance.update(rec["hull_clearance"], settled)

        if self.payload:
            p = rec["payload"]
            start = a & ~settled
            tension = p["tension"]
            for prefix, mask in (("", a), ("start_", start)):
                getattr(self, prefix + "p_tilt").update(p["tilt"], mask)
                getattr(self, prefix + "p_tension").update(tension.max(axis=-1), mask)
                getattr(self, prefix + "p_clear").update(p["clearance"].min(axis=-1), mask)
            self.p_tension_mean.update(tension, a)
            angle, slack = cable_spread_angles(p["cable_vector"], lead["eta"][..., 2], self.spread_dir[:, None],
                                               self.has_spread[:, None], self.cable_length[:, None])
            judged = ~np.isnan(angle)
            self.p_angle_min.update(angle, a)
            self.p_angle_max.update(angle, a)
            dev = np.where(judged, np.abs(angle - self.design_angle[:, None]), -np.inf).max(axis=-1)
            self.p_angle_dev.update(np.where(np.isneginf(dev), np.nan, dev), a)
            self.p_slack.update(slack, a)
            self.p_all_slack.update(slack.all(axis=-1), a)
            centroid = hull["position"].mean(axis=2)
            offset = p["position"] - centroid
            self.p_offset.update(np.linalg.norm(offset[..., :2], axis=-1), a)
            self.p_drop.update(-offset[..., 2], a)
            self.p_contact.update(p["clearance"].min(axis=-1) <= 0.0, a)
            vel = p["velocity"]
            pv = vel[:, :1] if self.prev_velocity is None else self.prev_velocity[:, None]
            pv_ok = np.zeros((self.R, 1), bool) if self.prev_velocity is None else self.prev_pvalid[:, None]
            both = np.concatenate([pv_ok, a], axis=1)
            acc = np.linalg.norm(np.diff(np.concatenate([pv, vel], axis=1), axis=1), axis=-1) / self.dt
            self.p_acc.update(acc, both[:, 1:] & both[:, :-1])
            self.prev_velocity, self.prev_pvalid = _last(vel, a, self.prev_velocity), _last_valid(a, self.prev_pvalid)
            self.p_depth.update(-p["position"][..., 2], a)
        self.steps = self.steps + a.sum(axis=1)
        last_t = np.where(a, t + self.dt, -np.inf).max(axis=1)
        self.sample_time = np.where(a.any(axis=1), last_t, self.sample_time)

    # -- the dicts ---------------------------------------------------------------------
    def result(self, r: int, *, status: str = "completed", reason: str | None = None,
               wall_time_s: float = float("nan")) -> dict:
        """The ``metrics.json`` dict of run ``r``."""
        sc = self.scenarios[r]
        g = self.geometry
        deg = math.degrees

        def lst(a):
            return [float(v) for v in np.asarray(a).reshape(-1)]

        def wrench(a):
            return {"surge_N": float(a[0]), "sway_N": float(a[1]), "yaw_Nm": float(a[2])}

        def common(h):
            return {
                "peak_thrust_N": lst(self.peak_thrust.value()[r, h]),
                "peak_thrust_after_settle_N": lst(self.peak_thrust_settled.value()[r, h]),
                "peak_requested_thrust_N": lst(self.peak_request.value()[r, h]),
                "peak_wrench": wrench(self.peak_wrench_req.value()[r, h]),
                "peak_wrench_applied": wrench(self.peak_wrench.value()[r, h]),
                "saturation_fraction": lst(self.saturation.value()[r, h]),
                "max_depth_error_m": float(self.depth_error.value()[r, h]),
                "max_roll_deg": deg(float(self.roll.value()[r, h])),
                "max_tilt_deg": deg(float(self.tilt.value()[r, h])),
                "vertical_thrust_mean_N": float(self.vertical_mean.value()[r, h]),
                "vertical_thrust_peak_N": float(self.vertical_peak.value()[r, h]),
            }

        lead_rmse = self.lead_rms.value()[r]
        leader = {
            "name": g.names[0],
            "rmse_m": {"x": float(lead_rmse[0]), "y": float(lead_rmse[1])},
            **common(0),
            "segment_peaks": [],
            "heading_error_rms_deg": deg(float(self.heading_rms.value()[r])),
            "thrust_rate_rms": dict(zip(("surge_N_per_s", "sway_N_per_s", "yaw_Nm_per_s"),
                                        lst(self.rate_rms.value()[r]))),
        }
        if sc.trajectory.segment_times:
            seg = self.segment.value()[r]
            for i in range(len(sc.trajectory.segment_times)):
                if np.all(np.isnan(seg[i])):
                    continue
                leader["segment_peaks"].append({
                    "segment": i + 1, "t0_s": float(self.knots[r, i]), "t1_s": float(self.knots[r, i + 1]),
                    "surge_N": float(seg[i, 0]), "sway_N": float(seg[i, 1]), "yaw_Nm": float(seg[i, 2]),
                })
        if self.has_estimate:
            e = self.est_rms.value()[r]
            sensors = list(sc.estimation.sensors)
            leader["estimate"] = {
                "position_rmse_m": {"x": float(e[0]), "y": float(e[1])},
                "heading_rmse_deg": deg(float(e[2])),
                "velocity_rmse_mps": {"u": float(e[3]), "v": float(e[4])},
                "sensors": sensors,
            }
            if {"x", "y"} <= set(sensors):
                mr = self.meas_rms.value()[r]
                leader["estimate"]["measurement_rmse_m"] = {"x": float(mr[sensors.index("x")]),
                                                            "y": float(mr[sensors.index("y")])}
        followers = []
        for i in range(self.F):
            pos, vel = self.fol_rms.value()[r, i], self.fol_vel_rms.value()[r, i]
            station = {"max_error_m": float(self.station.value()[r, i]),
                       "max_heading_error_deg": deg(float(self.station_head.value()[r, i]))}
            station["kept"] = station_verdict(station, sc.requirements)
            followers.append({
                "name": g.names[i + 1],
                "follows": g.names[g.targets[i + 1]],
                "rmse_m": {"x": float(pos[0]), "y": float(pos[1])},
                "velocity_rmse_mps": {"u": float(vel[0]), "v": float(vel[1])},
                "station_keeping": station,
                **common(i + 1),
                "initial_surge_request_N": float(self.first_surge[r, i]),
            })
        limits = sc.requirements
        complete = status == "completed"
        peak_applied = float(np.nanmax(self.peak_thrust.value()[r])) if self.steps[r] else float("nan")
        kept = [f["station_keeping"]["kept"] for f in followers]
        requirements = {
            "follower_rmse": all(max(f["rmse_m"].values()) <= limits.follower_rmse_m for f in followers)
            if followers else None,
            # an open-loop pulse (the kf scenario) tracks no reference: not judged
            "leader_rmse": None if sc.pulse is not None else bool(max(leader["rmse_m"].values()) <= limits.leader_rmse_m),
            "thrust": bool(peak_applied <= THRUST_LIMIT + 1e-9),
            "station_keeping": None if not followers or any(k is None for k in kept) else all(kept),
        }
        if status == "diverged":
            requirements = {k: (None if v is None else False) for k, v in requirements.items()}
        requested = self.peak_request_settled.value()[r]
        out = {
            "scenario": sc.name,
            "variant": sc.label,
            "seed": sc.seed,
            "status": status,
            "complete": complete,
            "partial": not complete,
            "diverged": {"at_s": float(self.sample_time[r]), "reason": reason} if status == "diverged" else None,
            "duration_s": sc.duration,
            "simulated_s": float(self.sample_time[r]),
            "control_period_s": self.dt,
            "timestep_s": sc.timestep,
            "payload_enabled": sc.payload.enabled,
            "team": {"hulls": list(g.names), "follows": {g.names[i]: g.names[g.targets[i]] for i in range(1, self.H)}},
            "leader": leader,
            "followers": followers,
            "formation": {
                "settle_time_s": sc.settle_time,
                "min_hull_separation_m": _opt(self.separation.value()[r]) if self.F else None,
                "min_hull_clearance_m": _opt(self.clearance.value()[r]) if self.F else None,
            },
            "requirements": requirements,
            "requirement_limits": {
                "follower_rmse_m": limits.follower_rmse_m, "leader_rmse_m": limits.leader_rmse_m,
                "thrust_N": THRUST_LIMIT, "station_error_m": limits.station_error_m,
                "heading_error_deg": limits.heading_error_deg,
            },
            "thrust_requests_within_limit_after_settle": None if np.all(np.isnan(requested))
            else bool(np.nanmax(requested) <= self.limit[r] + 1e-9),
            "wall_time_s": wall_time_s,
            "realtime_factor": float(self.sample_time[r] / wall_time_s) if wall_time_s and wall_time_s > 0 else None,
        }
        if self.payload:
            out["payload"] = self._payload(r, status)
        return out

    def _payload(self, r: int, status: str) -> dict:
        dt = self.dt
        deg = math.degrees
        m = {
            "judged_from_s": 0.0,
            "max_tilt_deg": deg(float(self.p_tilt.value()[r])),
            "max_tension_N": float(self.p_tension.value()[r]),
            "mean_tension_N": [float(v) for v in self.p_tension_mean.value()[r]],
            "cable_angle_deg": {
                "design": [deg(float(v)) for v in self.design_angle[r]],
                "min": [deg(float(v)) for v in self.p_angle_min.value()[r]],
                "max": [deg(float(v)) for v in self.p_angle_max.value()[r]],
            },
            "cable_angle_deviation_deg": deg(float(self.p_angle_dev.value()[r])),
            "slack_events": [int(v) for v in self.p_slack.events[r]],
            "longest_slack_s": [float(v * dt) for v in self.p_slack.longest[r]],
            "longest_all_slack_s": float(self.p_all_slack.longest[r] * dt),
            "offset_from_hull_centroid_m": {
                "max_horizontal": float(self.p_offset.value()[r]), "mean_drop": float(self.p_drop.value()[r]),
            },
            "min_clearance_m": float(self.p_clear.value()[r]),
            "contacts": int(self.p_contact.events[r]),
            "contact_time_s": float(self.p_contact.total[r] * dt),
            "peak_acceleration_mps2": float(self.p_acc.value()[r]),
            "max_depth_m": float(self.p_depth.value()[r]),
            "startup": {
                "until_s": float(self.settle[r]),
                "max_tilt_deg": deg(float(self.start_p_tilt.value()[r])),
                "max_tension_N": float(self.start_p_tension.value()[r]),
                "min_clearance_m": float(self.start_p_clear.value()[r]),
            },
        }
        if status == "diverged":
            m.update({"stable": False, "reasons": ["diverged"]})
        elif self.steps[r] == 0:
            m.update({"stable": False, "reasons": ["no_samples"]})
        else:
            m.update(payload_verdict(m))
        return m


def _last(block: np.ndarray, valid: np.ndarray, previous):
    """Per run, the last valid sample of ``block`` (R, T, ...), else ``previous``."""
    idx = np.where(valid.any(axis=1), valid.shape[1] - 1 - np.argmax(valid[:, ::-1], axis=1), 0)
    last = block[np.arange(block.shape[0]), idx]
    if previous is None:
        return last
    keep = valid.any(axis=1).reshape((-1,) + (1,) * (last.ndim - 1))
    return np.where(keep, last, previous)


def _last_valid(valid: np.ndarray, previous) -> np.ndarray:
    return valid.any(axis=1) | previous


def _opt(v) -> float | None:
    v = float(v)
    return None if math.isnan(v) else v


def compute_metrics(result) -> dict:
    """The ``metrics.json`` dict of a :class:`lfmujoco.loop.SimResult`."""
    return result.metrics


def replay(records: np.ndarray, scenario, geometry) -> dict:
    """Metrics of a stored log, through the same accumulator as the loop (a check)."""
    acc = MetricsAccumulator([scenario], geometry, [geometry])
    acc.update(records[None], np.ones((1, len(records)), bool))
    return acc.result(0)


def to_json(obj, **kwargs) -> str:
    """Strict JSON: NaN and infinities become ``null`` (``JSON.parse`` rejects bare ``NaN``)."""
    return json.dumps(_clean(obj), allow_nan=False, **kwargs)


def _clean(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating,)):
        return _clean(float(obj))
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
