"""What every subject's group of metrics shares: the run clock and the group's contract."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Clock", "Group", "SummaryRow", "optional", "degrees", "floats"]


@dataclass(frozen=True)
class SummaryRow:
    """One row of the Monte Carlo table of ``summary.md``: mean ± std and worst over the seeds.

    Rows are listed by ``order`` across every group, not group by group, so that the page
    reads by subject: a follower's rows (``path`` through ``followers.*``) repeat for each
    follower, all of one follower's together, in the ``order`` of their ``place``.

    >>> SummaryRow("{follower} RMSE x (m)", "followers.*.rmse_m.x", (20, 0)).per_follower
    True
    """

    label: str  # with its unit; "{follower}" stands for the follower's name
    path: str  # metrics.json keys joined by dots; "*" for each follower in "followers.*..."
    order: tuple[int, int]  # (section, place): where the row goes among every group's
    paper: str | None = None  # the key in paper.PAPER[scenario] of the paper's value, by dots

    @property
    def per_follower(self) -> bool:
        """Whether the row repeats for each follower."""
        return "*" in self.path.split(".")


class Clock:
    """Periods counted per run, and when each run's settle time has passed.

    Parameters
    ----------
    scenarios : list of Scenario
        One per run.
    """

    def __init__(self, scenarios):
        self.dt = scenarios[0].control_period  # s, one record per control period
        self.settle = np.array([s.settle_time for s in scenarios])  # s, (R,) start of the judged window
        self.steps = np.zeros(len(scenarios), int)  # (R,) periods that counted so far
        self.sample_time = np.zeros(len(scenarios))  # s, (R,) end of the last period that counted

    def settled(self, record: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """The periods of a block that count and fall after the settle time, (R, T)."""
        return mask & (record["t"] >= self.settle[:, None])

    def advance(self, record: np.ndarray, mask: np.ndarray) -> None:
        """Count a block: after every group has seen it (``steps`` is 0 during the first)."""
        self.steps = self.steps + mask.sum(axis=1)
        last_t = np.where(mask, record["t"] + self.dt, -np.inf).max(axis=1)
        self.sample_time = np.where(mask.any(axis=1), last_t, self.sample_time)


class Group:
    """One subject's running statistics, and its part of ``metrics.json``.

    A subclass creates every statistic in ``__init__``, feeds them in :meth:`update` and
    turns them into its fragment of the dict in :meth:`result`; the accumulator merges the
    fragments. ``cell_stats`` declares the sweep's per-cell statistics of the group's
    columns (``runs.parquet`` names, ``*`` for any follower), each with the extreme that
    is the worst. ``summary_rows`` declares the group's rows of the Monte Carlo table of
    ``summary.md`` (:class:`SummaryRow`); a group whose batch lacks its subject
    (:meth:`applies` false) gives none.

    Parameters
    ----------
    scenarios : list of Scenario
        One per run of the batch.
    geometries : list of lfmujoco.geometry.TeamGeometry
        One per run, all of one structure: hull names (the leader first), cable lengths
        and design angles.
    clock : Clock
        The batch's shared clock: control period, settle time, periods counted.
    """

    #: runs.parquet column (fnmatch pattern) -> "max" or "min": which extreme is the worst
    cell_stats: dict[str, str] = {}
    #: rows of summary.md's Monte Carlo table, placed by their order among every group's
    summary_rows: tuple[SummaryRow, ...] = ()

    @classmethod
    def applies(cls, scenarios, geometries) -> bool:
        """Whether the batch has this subject (a payload, an estimator...)."""
        return True

    def __init__(self, scenarios, geometries, clock: Clock):
        self.scenarios = scenarios  # one per run
        self.clock = clock  # shared by every group of the batch
        self.n_runs = len(scenarios)
        self.n_hulls = geometries[0].n_hulls  # the leader and its followers
        self.n_followers = self.n_hulls - 1

    def update(self, record: np.ndarray, mask: np.ndarray) -> None:
        """Feed a block of records ``(n_runs, n_times)``; ``mask`` marks those that count."""

    def result(self, r: int, status: str) -> dict:
        """Run ``r``'s fragment of ``metrics.json``: top-level keys, ``"leader"``, a
        ``"followers"`` list (one dict each), ``"requirements"``, ``"requirement_limits"``."""
        return {}


def optional(v) -> float | None:
    """A float, or None where it is NaN (no sample)."""
    v = float(v)
    return None if math.isnan(v) else v


def degrees(v) -> float:
    """An angle in rad as a Python float in degrees."""
    return math.degrees(float(v))


def floats(a) -> list[float]:
    """Every entry of ``a`` as a flat list of Python floats."""
    return [float(v) for v in np.asarray(a).reshape(-1)]
