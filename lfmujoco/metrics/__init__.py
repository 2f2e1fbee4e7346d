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

One module per subject, each a :class:`~lfmujoco.metrics.group.Group`:

- :mod:`~lfmujoco.metrics.tracking`: each hull against its reference, desired pose and depth;
- :mod:`~lfmujoco.metrics.thrust`: thruster peaks, saturation, the leader's thrust rate;
- :mod:`~lfmujoco.metrics.station`: station keeping and the hulls' separation;
- :mod:`~lfmujoco.metrics.estimate`: the leader's state estimate;
- :mod:`~lfmujoco.metrics.payload`: the payload and its verdict;
- :mod:`~lfmujoco.metrics.energy`: the thrusters' electrical energy, power and reversals;
- :mod:`~lfmujoco.metrics.sea`: the sea current at the leader (a ``[sea]`` table);
- :mod:`~lfmujoco.metrics.waves`: the waves' sea state and orbital velocity at each body (``[sea.waves]``);

and :mod:`~lfmujoco.metrics.running` (the running statistics they are made of),
:mod:`~lfmujoco.metrics.accumulator` (:class:`MetricsAccumulator`, which only composes
them) and :mod:`~lfmujoco.metrics.strict_json`.

Adding a metric
---------------
1. In the group of its subject, create its running statistic in ``__init__`` (one
   comment with its unit), feed it in ``update`` and write it in ``result``, under the
   key of the dict it belongs to (``"leader"``, a follower's, ``"payload"``...). A new
   subject (a follower's acoustic link, its estimate of its target, per-thruster thrust
   rates, energy) is a new :class:`~lfmujoco.metrics.group.Group` subclass added to
   :data:`GROUPS`, with ``applies`` saying which batches have it.
2. To have the sweep summarise it per cell (mean, std, worst), add its ``runs.parquet``
   column to the group's ``cell_stats`` with the extreme that is the worst.
3. To have ``summary.md``'s Monte Carlo table show it (mean ± std and worst over the
   seeds), add a :class:`~lfmujoco.metrics.group.SummaryRow` to the group's
   ``summary_rows``: its label with the unit, its ``metrics.json`` path (``followers.*``
   for each follower), its ``order`` among every group's rows, and the paper's key where
   the paper gives a value. A group that does not apply to a batch (``applies`` false)
   writes no keys, so its rows are left out.

Nothing else changes: ``metrics.json`` and ``runs.parquet`` take every key a group
writes, and :mod:`lfmujoco.sweep` and :mod:`lfmujoco.summaries` read the declarations.

Example
-------
>>> list(cell_stats(["m.followers.0.rmse_m.x"]))[-1]     # a follower's column, matched
'm.followers.0.rmse_m.x'
"""

from __future__ import annotations

from lfmujoco.metrics.accumulator import GROUPS, MetricsAccumulator, cell_stats, replay, summary_rows, value_at
from lfmujoco.metrics.payload import STABILITY, cable_spread_angles, payload_verdict, spread_directions
from lfmujoco.metrics.running import RunLength, RunningMax, RunningMean, RunningMin, RunningRMS, rmse
from lfmujoco.metrics.station import station_verdict
from lfmujoco.metrics.strict_json import finite, to_json
from lfmujoco.metrics.thrust import THRUST_LIMIT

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
    "finite",
    "cell_stats",
    "summary_rows",
    "value_at",
    "GROUPS",
    "replay",
    "spread_directions",
    "cable_spread_angles",
]


def compute_metrics(result) -> dict:
    """The ``metrics.json`` dict of a :class:`lfmujoco.result.SimResult`."""
    return result.metrics
