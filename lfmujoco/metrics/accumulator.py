"""The accumulator: the groups of one batch, composed into ``metrics.json``."""

from __future__ import annotations

import fnmatch

import numpy as np

from lfmujoco.metrics.energy import Energy
from lfmujoco.metrics.estimate import LeaderEstimate
from lfmujoco.metrics.group import Clock
from lfmujoco.metrics.link import FollowerLink
from lfmujoco.metrics.payload import Payload
from lfmujoco.metrics.sea import SeaCurrent
from lfmujoco.metrics.station import StationKeeping
from lfmujoco.metrics.thrust import Thrust
from lfmujoco.metrics.tracking import Tracking
from lfmujoco.metrics.waves import SeaState
from lfmujoco.rigging import lift_plan

__all__ = ["MetricsAccumulator", "GROUPS", "cell_stats", "summary_rows", "value_at", "replay"]

#: Every group, in the order their fragments are merged (and requirements listed).
GROUPS = (Tracking, Thrust, StationKeeping, LeaderEstimate, FollowerLink, Payload, Energy, SeaCurrent, SeaState)

# The key order of metrics.json as readers know it; a key no list names (a new metric's)
# follows these, in the order the groups give it.
_HULL_KEYS = ("peak_thrust_N", "peak_thrust_after_settle_N", "peak_requested_thrust_N", "peak_wrench",
              "peak_wrench_applied", "saturation_fraction", "max_depth_error_m", "max_roll_deg", "max_tilt_deg",
              "vertical_thrust_mean_N", "vertical_thrust_peak_N")
_LEADER_KEYS = ("name", "rmse_m", *_HULL_KEYS, "segment_peaks", "heading_error_rms_deg", "thrust_rate_rms",
                "estimate")
_FOLLOWER_KEYS = ("name", "follows", "rmse_m", "velocity_rmse_mps", "station_keeping", *_HULL_KEYS,
                  "initial_surge_request_N")
_RUN_KEYS = ("scenario", "variant", "seed", "status", "complete", "partial", "diverged", "duration_s", "simulated_s",
             "control_period_s", "timestep_s", "payload_enabled", "team", "leader", "followers", "formation",
             "requirements", "requirement_limits", "thrust_requests_within_limit_after_settle", "wall_time_s",
             "realtime_factor", "payload", "rigging")


def cell_stats(columns) -> dict[str, str]:
    """The sweep's per-cell statistics among ``columns``: column -> the worst extreme.

    Columns a group names exactly come first, in group order; those matched by a pattern
    (``*``: any follower) follow, sorted."""
    exact, matched = {}, {}
    for group in GROUPS:
        for pattern, worst in group.cell_stats.items():
            if "*" not in pattern:
                exact[pattern] = worst
            else:
                matched.update({c: worst for c in columns if fnmatch.fnmatchcase(c, pattern)})
    return {**exact, **{c: matched[c] for c in sorted(matched) if c not in exact}}


def summary_rows(metrics: dict) -> list[tuple[str, str, str | None]]:
    """The Monte Carlo table's rows for runs like ``metrics`` (one run's dict): (label,
    metrics path, paper key or None).

    Every group's :attr:`~lfmujoco.metrics.group.Group.summary_rows`, a follower's
    repeated for each follower, in their declared order (a follower's rows together, by
    follower). A row whose path the run lacks (its group did not apply) is left out."""
    placed = []
    for group in GROUPS:
        for row in group.summary_rows:
            section, place = row.order
            if row.per_follower:
                placed += [((section, i, place), row.label.format(follower=f["name"]), row.path.replace("*", str(i)),
                            row.paper) for i, f in enumerate(metrics["followers"])]
            else:
                placed.append(((section, -1, place), row.label, row.path, row.paper))
    return [(label, path, ref) for _, label, path, ref in sorted(placed, key=lambda p: p[0])
            if value_at(metrics, path, _MISSING) is not _MISSING]


_MISSING = object()


def value_at(d, path: str, default=None):
    """The value at a dotted ``path`` of nested dicts and lists (items by index), or ``default``.

    >>> value_at({"followers": [{"rmse_m": {"x": 1.5}}]}, "followers.0.rmse_m.x")
    1.5
    """
    node = d
    for key in path.split("."):
        if isinstance(node, list) and key.isdigit() and int(key) < len(node):
            node = node[int(key)]
        elif isinstance(node, dict) and key in node:
            node = node[key]
        else:
            return default
    return node


def _merge(into: dict, part: dict) -> None:
    """Merge a group's fragment: dicts key by key, lists of dicts (followers) item by item."""
    for k, v in part.items():
        if isinstance(into.get(k), dict) and isinstance(v, dict):
            _merge(into[k], v)
        elif isinstance(into.get(k), list) and isinstance(v, list):
            for a, b in zip(into[k], v):
                _merge(a, b)
        else:
            into[k] = v


def _ordered(d: dict, keys: tuple) -> dict:
    return {**{k: d[k] for k in keys if k in d}, **{k: v for k, v in d.items() if k not in keys}}


class MetricsAccumulator:
    """Every statistic of ``metrics.json`` for a batch of runs, fed one record per period.

    It only composes the groups (:data:`GROUPS`), one per subject; each keeps its own
    statistics and writes its own part of the dict.

    Parameters
    ----------
    scenarios : list of Scenario
        One per run.
    geometry : lfmujoco.geometry.TeamGeometry
        The team's (shared) structure: names and targets; design cable angles per run
        come from ``geometries``.
    geometries : list of TeamGeometry
        One per run.
    """

    def __init__(self, scenarios, geometry, geometries):
        self.scenarios = scenarios  # one per run
        self.geometry = geometry  # the shared structure: names, targets
        self.geometries = geometries  # one per run: the lift plan's (``rigging``)
        self.clock = Clock(scenarios)  # periods counted, settle time
        self.groups = [G(scenarios, geometries, self.clock) for G in GROUPS
                       if G.applies(scenarios, geometries)]  # the subjects this batch has

    def update(self, rec: np.ndarray, valid: np.ndarray) -> None:
        """A block of records ``(n_runs, n_times)``; ``valid`` marks the ones that count."""
        a = np.asarray(valid, bool)
        if not a.any():
            return
        for group in self.groups:
            group.update(rec, a)
        self.clock.advance(rec, a)

    def result(self, r: int, *, status: str = "completed", reason: str | None = None,
               wall_time_s: float = float("nan")) -> dict:
        """The ``metrics.json`` dict of run ``r``."""
        out = self._run(r, status, reason)
        for group in self.groups:
            _merge(out, group.result(r, status))
        if status == "diverged":  # a diverged run meets no requirement
            out["requirements"] = {k: (None if v is None else False) for k, v in out["requirements"].items()}
        t = float(self.clock.sample_time[r])
        out["wall_time_s"] = wall_time_s
        out["realtime_factor"] = float(t / wall_time_s) if wall_time_s and wall_time_s > 0 else None
        out["leader"] = _ordered(out["leader"], _LEADER_KEYS)
        out["followers"] = [_ordered(f, _FOLLOWER_KEYS) for f in out["followers"]]
        if self.geometries[r].payload:  # the lift plan, from the scenario alone (lfmujoco.rigging)
            out["rigging"] = lift_plan(self.scenarios[r], self.geometries[r]).as_dict()
        return _ordered(out, _RUN_KEYS)

    def _run(self, r: int, status: str, reason: str | None) -> dict:
        """What the run is and how it ended: the keys no group owns."""
        sc, g = self.scenarios[r], self.geometry
        t = float(self.clock.sample_time[r])
        complete = status == "completed"
        return {
            "scenario": sc.name, "variant": sc.label, "seed": sc.seed, "status": status,
            "complete": complete, "partial": not complete,
            "diverged": {"at_s": t, "reason": reason} if status == "diverged" else None,
            "duration_s": sc.duration, "simulated_s": t, "control_period_s": self.clock.dt,
            "timestep_s": sc.timestep, "payload_enabled": sc.payload.enabled,
            "team": {"hulls": list(g.names), "follows": {g.names[i]: g.names[g.targets[i]] for i in range(1, g.n_hulls)}},
            "leader": {"name": g.names[0]},
            "followers": [{"name": g.names[i], "follows": g.names[g.targets[i]]} for i in range(1, g.n_hulls)],
            "requirements": {},
            "requirement_limits": {},
        }


def replay(records: np.ndarray, scenario, geometry) -> dict:
    """Metrics of a stored log, through the same accumulator as the loop (a check)."""
    acc = MetricsAccumulator([scenario], geometry, [geometry])
    acc.update(records[None], np.ones((1, len(records)), bool))
    return acc.result(0)
