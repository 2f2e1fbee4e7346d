"""Metrics of one run: RMSEs, thrust peaks, requirement verdicts, payload stability.

``compute_metrics(result)`` returns the dict written to ``metrics.json``. RMSEs are
taken over the whole run at the control period, as the paper takes them over its
whole 200 s (Sec. 7.1). The technical requirements are the paper's Sec. 4:

1. each follower's position RMSE against its desired position <= 3 m (per axis);
2. the leader's position RMSE against the reference <= 5 m (per axis);
3. every applied thruster force within the 300 N operating range. The paper meets it
   by saturating at that limit (Sec. 3); a scenario that raises ``thrust_limit`` (say
   to the 340 N maximum) can break it. How often the controllers *ask* for more is
   reported beside it: ``saturation_fraction`` per thruster and
   ``thrust_requests_within_limit_after_settle``.

The payload verdict is defined in :func:`payload_verdict` and ``docs/payload.md``.
"""

from __future__ import annotations

import math

import numpy as np

from lfmujoco.loop import SimResult

__all__ = [
    "compute_metrics",
    "payload_metrics",
    "payload_verdict",
    "rmse",
    "FOLLOWER_RMSE_LIMIT",
    "LEADER_RMSE_LIMIT",
    "THRUST_LIMIT",
    "STABILITY",
]

FOLLOWER_RMSE_LIMIT = 3.0  # m, requirement 1 [Paper Sec. 4]
LEADER_RMSE_LIMIT = 5.0  # m, requirement 2 [Paper Sec. 4]
THRUST_LIMIT = 300.0  # N, requirement 3: the operating range [Paper Sec. 3-4]

#: Thresholds of "payload stable"; docs/payload.md justifies each.
STABILITY = {
    "max_tilt_deg": 10.0,  # a loose item slides only below friction tan(10 deg) = 0.18
    "max_tension_N": 9806.65,  # working load limit of a 1 t lifting sling
    "spread_deg": (25.0, 65.0),  # cable spread in the formation plane: design 45 +- 20 deg
    "min_clearance_m": 0.10,  # payload-hull surface gap
    "max_both_slack_s": 5.0,  # both cables loose (> 5 cm short of their length) at once
    "slack_m": 0.05,
}


def rmse(error: np.ndarray) -> np.ndarray:
    """Root mean square over time (axis 0), ignoring NaNs."""
    return np.sqrt(np.nanmean(np.square(error), axis=0))


def _wrench(w: np.ndarray) -> dict:
    return {
        "surge_N": float(np.nanmax(np.abs(w[:, 0]))),
        "sway_N": float(np.nanmax(np.abs(w[:, 1]))),
        "yaw_Nm": float(np.nanmax(np.abs(w[:, 5]))),
    }


def _hull_common(result: SimResult, hull: str) -> dict:
    log = result.hulls[hull]
    depth = -result.scenario.depth.depth
    settled = result.t >= result.scenario.settle_time
    return {
        "peak_thrust_N": np.nanmax(np.abs(log.forces), axis=0).tolist(),
        "peak_thrust_after_settle_N": (
            np.nanmax(np.abs(log.forces[settled]), axis=0).tolist() if np.any(settled) else [float("nan")] * 5
        ),
        "peak_requested_thrust_N": np.nanmax(np.abs(log.forces_requested), axis=0).tolist(),
        "peak_wrench": _wrench(log.wrench_requested),
        "peak_wrench_applied": _wrench(log.wrench_applied),
        "saturation_fraction": log.saturated.mean(axis=0).tolist(),
        "max_depth_error_m": float(np.nanmax(np.abs(log.position[:, 2] - depth))),
        "max_roll_deg": float(np.degrees(np.nanmax(np.abs(log.euler[:, 0])))),
        "vertical_thrust_mean_N": float(np.nanmean(log.forces[:, 1] + log.forces[:, 2])),
        "vertical_thrust_peak_N": float(np.nanmax(np.abs(log.forces[:, [1, 2]]))),
    }


def _segment_peaks(result: SimResult) -> list[dict]:
    tr = result.scenario.trajectory
    if tr.segment_times is None:
        return []
    knots = np.concatenate([[0.0], np.cumsum(tr.segment_times)])
    w = result.hulls[result.leader].wrench_requested
    out = []
    for i in range(len(knots) - 1):
        sel = (result.t >= knots[i]) & (result.t < knots[i + 1])
        if not np.any(sel):
            continue
        seg = w[sel]
        out.append({
            "segment": i + 1, "t0_s": float(knots[i]), "t1_s": float(knots[i + 1]),
            "surge_N": float(np.max(np.abs(seg[:, 0]))), "sway_N": float(np.max(np.abs(seg[:, 1]))),
            "yaw_Nm": float(np.max(np.abs(seg[:, 5]))),
        })
    return out


def compute_metrics(result: SimResult) -> dict:
    """The metrics.json dict of one run."""
    sc = result.scenario
    leader = result.hulls[result.leader]
    lead_err = rmse(leader.eta[:, :2] - result.reference[:, :2])
    psi_err = (leader.eta[:, 2] - result.reference[:, 2] + math.pi) % (2 * math.pi) - math.pi
    rate = np.diff(leader.wrench_requested[:, [0, 1, 5]], axis=0) / result.control_period
    leader_m = {
        "name": result.leader,
        "rmse_m": {"x": float(lead_err[0]), "y": float(lead_err[1])},
        **_hull_common(result, result.leader),
        "segment_peaks": _segment_peaks(result),
        # Section 8's symptoms: heading oscillation (about the reference heading) and
        # thrust oscillation.
        "heading_error_rms_deg": float(np.degrees(rmse(psi_err))),
        "thrust_rate_rms": {
            "surge_N_per_s": float(rmse(rate[:, 0])), "sway_N_per_s": float(rmse(rate[:, 1])),
            "yaw_Nm_per_s": float(rmse(rate[:, 2])),
        },
    }
    if result.leader_estimate is not None:
        true_state = np.concatenate([leader.eta, leader.nu], axis=1)
        err = result.leader_estimate - true_state
        err[:, 2] = (err[:, 2] + math.pi) % (2 * math.pi) - math.pi
        e_rmse = rmse(err)
        leader_m["estimate"] = {
            "position_rmse_m": {"x": float(e_rmse[0]), "y": float(e_rmse[1])},
            "heading_rmse_deg": float(np.degrees(e_rmse[2])),
            "velocity_rmse_mps": {"u": float(e_rmse[3]), "v": float(e_rmse[4])},
            "sensors": list(result.leader_sensors),
        }
        if {"x", "y"} <= set(result.leader_sensors):
            cols = [result.leader_sensors.index(a) for a in ("x", "y")]
            m_rmse = rmse(result.leader_measurement[:, cols] - leader.eta[:, :2])
            leader_m["estimate"]["measurement_rmse_m"] = {"x": float(m_rmse[0]), "y": float(m_rmse[1])}

    followers = []
    for f in result.followers:
        log = result.hulls[f]
        pos = rmse(log.eta[:, :2] - result.desired_pose[f][:, :2])
        vel = rmse(log.nu[:, :2] - result.desired_velocity[f][:, :2])
        followers.append({
            "name": f,
            "rmse_m": {"x": float(pos[0]), "y": float(pos[1])},
            "velocity_rmse_mps": {"u": float(vel[0]), "v": float(vel[1])},
            **_hull_common(result, f),
            "initial_surge_request_N": float(log.wrench_requested[0, 0]),
        })

    settled = result.t >= sc.settle_time
    limit = result.thrust_limit
    peak_applied = max(np.nanmax(np.abs(h.forces)) for h in result.hulls.values())
    requirements = {
        "follower_rmse_le_3m": all(
            max(f["rmse_m"].values()) <= FOLLOWER_RMSE_LIMIT for f in followers
        ) if followers else None,
        # An open-loop pulse (the kf scenario) tracks no reference: not judged.
        "leader_rmse_le_5m": None if sc.pulse is not None
        else max(leader_m["rmse_m"].values()) <= LEADER_RMSE_LIMIT,
        "thrust_le_300N": bool(peak_applied <= THRUST_LIMIT + 1e-9),
    }
    sim_time = float(result.t[-1] + result.control_period) if len(result.t) else 0.0
    out = {
        "scenario": sc.name,
        "variant": sc.label,
        "seed": sc.seed,
        "duration_s": sc.duration,
        "control_period_s": result.control_period,
        "timestep_s": result.timestep,
        "payload_enabled": sc.payload.enabled,
        "leader": leader_m,
        "followers": followers,
        "formation": {
            "settle_time_s": sc.settle_time,
            "min_hull_separation_m": float(np.nanmin(result.hull_separation[settled]))
            if np.any(settled) and result.followers else None,
            "min_hull_clearance_m": float(np.nanmin(result.hull_clearance[settled]))
            if np.any(settled) and result.followers else None,
        },
        "requirements": requirements,
        "thrust_requests_within_limit_after_settle": bool(
            all(np.nanmax(np.abs(h.forces_requested[settled])) <= limit for h in result.hulls.values())
        ) if np.any(settled) else None,
        "wall_time_s": result.wall_time_s,
        "realtime_factor": sim_time / result.wall_time_s if result.wall_time_s > 0 else None,
    }
    if result.payload is not None:
        out["payload"] = payload_metrics(result)
    return out


def _runs(mask: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a boolean series."""
    runs, count = [], 0
    for m in mask:
        if m:
            count += 1
        elif count:
            runs.append(count)
            count = 0
    if count:
        runs.append(count)
    return runs


def payload_metrics(result: SimResult) -> dict:
    """Payload tilt, cables, slack, offset, clearance, contacts and acceleration,
    plus the stability verdict (judged for t >= the scenario's settle_time)."""
    p = result.payload
    sc = result.scenario
    dt = result.control_period
    win = result.t >= sc.settle_time
    tilt = np.degrees(np.hypot(p.euler[:, 0], p.euler[:, 1]))
    vec = p.cable_vector  # padeye -> hull site
    length = np.linalg.norm(vec, axis=-1)
    horizontal = np.linalg.norm(vec[..., :2], axis=-1)
    from_vertical = np.degrees(np.arctan2(horizontal, vec[..., 2]))
    # Angle within the formation plane: the vertical plane through leader and follower.
    lead = result.hulls[result.leader].position
    axis = np.zeros_like(lead)
    if result.followers:
        axis = lead - result.hulls[result.followers[0]].position
    axis[:, 2] = 0.0
    norm = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.divide(axis, norm, out=np.zeros_like(axis), where=norm > 1e-6)
    along = np.einsum("nci,ni->nc", vec, axis)
    # Spread: how far the hulls hold the cable ends apart, asin(along / length); 45 deg
    # at the design spacing whatever the payload's swing out of the plane.
    spread = np.degrees(np.arcsin(np.clip(np.abs(along) / np.maximum(length, 1e-9), 0, 1)))
    out_of_plane = np.degrees(np.arcsin(np.clip(
        np.einsum("nci,ni->nc", vec, np.cross([0.0, 0.0, 1.0], axis)) / np.maximum(length, 1e-9), -1, 1)))
    slack = length < sc.payload.cable_length - STABILITY["slack_m"]
    both_slack = np.all(slack, axis=1)
    centroid = np.mean([h.position for h in result.hulls.values()], axis=0)
    offset = p.position - centroid
    acc = np.diff(p.velocity, axis=0) / dt
    contact_steps = (p.contacts > 0) & win
    contact_events = int(np.sum(np.diff(np.concatenate([[0], contact_steps.astype(int)])) == 1))

    def wmax(a):
        return float(np.nanmax(a[win])) if np.any(win) else float("nan")

    def wmin(a):
        return float(np.nanmin(a[win])) if np.any(win) else float("nan")

    metrics = {
        "judged_from_s": sc.settle_time,
        "max_tilt_deg": wmax(tilt),
        "max_tension_N": wmax(p.tension),
        "mean_tension_N": [float(v) for v in np.nanmean(p.tension[win], axis=0)] if np.any(win) else [],
        "cable_angle_from_vertical_deg": {
            "min": wmin(from_vertical), "max": wmax(from_vertical),
            "mean": [float(v) for v in np.nanmean(from_vertical[win], axis=0)] if np.any(win) else [],
        },
        "cable_spread_deg": {"min": wmin(spread), "max": wmax(spread)},
        "cable_angle_out_of_plane_deg": {"max_abs": wmax(np.abs(out_of_plane))},
        "slack_events": [int(len(_runs(slack[win, c]))) for c in range(slack.shape[1])],
        "longest_slack_s": [float(max(_runs(slack[win, c]), default=0) * dt) for c in range(slack.shape[1])],
        "longest_both_slack_s": float(max(_runs(both_slack[win]), default=0) * dt),
        "offset_from_hull_centroid_m": {
            "max_horizontal": wmax(np.linalg.norm(offset[:, :2], axis=1)),
            "mean_drop": float(np.nanmean(-offset[win, 2])) if np.any(win) else float("nan"),
        },
        "min_clearance_m": wmin(np.min(p.hull_clearance, axis=1)),
        "min_hull_clearance_m": wmin(result.hull_clearance) if result.followers else None,
        "contacts": contact_events,
        "contact_time_s": float(np.sum(contact_steps) * dt),
        "contacts_before_judging": int(np.sum(p.contacts[~win] > 0)),
        "peak_acceleration_mps2": float(np.nanmax(np.linalg.norm(acc[win[1:]], axis=1))) if np.any(win[1:]) else float("nan"),
        "max_depth_m": wmax(-p.position[:, 2]),
    }
    if np.any(win):
        metrics.update(payload_verdict(metrics))
    else:
        metrics.update({"stable": False, "reasons": ["run_shorter_than_settle_time"]})
    return metrics


def payload_verdict(m: dict) -> dict:
    """``stable`` and the list of criteria that failed (``reasons``)."""
    lo, hi = STABILITY["spread_deg"]
    spread = m["cable_spread_deg"]
    checks = {
        "tilt": m["max_tilt_deg"] <= STABILITY["max_tilt_deg"],
        "hull_contact": m["contacts"] == 0 and m["contact_time_s"] == 0,
        "clearance": m["min_clearance_m"] >= STABILITY["min_clearance_m"],
        "tension": m["max_tension_N"] <= STABILITY["max_tension_N"],
        "cable_spread": lo <= spread["min"] and spread["max"] <= hi,
        "both_cables_slack": m["longest_both_slack_s"] <= STABILITY["max_both_slack_s"],
    }
    reasons = [name for name, ok in checks.items() if not ok]
    return {"stable": not reasons, "reasons": reasons}
