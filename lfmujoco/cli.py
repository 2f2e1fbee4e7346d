"""What the command lines share: their argument types, exit codes, the one-line error
(:class:`CliError`) and the budget guard (:class:`Budget`).

Exit codes: 0 done; 1 a run diverged; 2 bad input; 130 interrupted (Ctrl-C).

>>> assignment("formation.spacing=5.0")
('formation.spacing', 5.0)
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from lfmujoco.geometry import follower_specs, team_geometry
from lfmujoco.logs import record_dtype

__all__ = ["CliError", "Budget", "team_size_problem", "team_hulls", "estimated_seconds", "EXIT_DIVERGED", "EXIT_USAGE", "EXIT_INTERRUPTED", "resolution", "positive",
           "non_negative_int", "parse_value", "assignment", "human_time"]

EXIT_DIVERGED, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 130  # 130 = 128 + SIGINT, as shells report Ctrl-C


class CliError(Exception):
    """A one-line error for the user; ``code`` is the exit status."""

    def __init__(self, message: str, code: int = EXIT_USAGE):
        super().__init__(message)
        self.code = code


# -- argument types -----------------------------------------------------------------------
def resolution(text: str) -> tuple[int, int]:
    """``--resolution WxH``: even, positive width and height (pixels; H.264 needs even sizes)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--resolution must look like 640x480, got {text!r}") from None
    if w <= 0 or h <= 0 or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"--resolution needs even, positive width and height, got {text!r}")
    return w, h


def positive(kind):
    """An argument type: a finite ``kind`` (``int`` or ``float``) > 0."""
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {kind.__name__}, got {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
        return v

    return parse


def non_negative_int(text):
    """An argument type: an integer >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def parse_value(text: str):
    """A ``--set`` or ``--grid`` value: TOML syntax (``5``, ``0.2``, ``true``, ``"vee"``,
    ``[1, 2, 3]``), or a bare word taken as a string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def assignment(text: str) -> tuple[str, object]:
    """``--set KEY=VALUE`` -> (key, value), the value as :func:`parse_value` reads it."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"--set needs KEY=VALUE, e.g. formation.spacing=5.0, got {text!r}")
    return key.strip(), parse_value(value.strip())


# -- the budget guard -------------------------------------------------------------------------
@dataclasses.dataclass
class Budget:
    """What a set of runs will cost, estimated before it starts."""

    physics_steps: float  # per run
    hull_steps: float  # physics steps times hulls, all runs
    log_bytes: float  # time series on disk, all runs
    seconds: float  # wall time, estimated

    #: Beyond these a run needs --allow-long.
    MAX_SECONDS = 3600.0
    MAX_LOG_BYTES = 4e9
    #: Hulls in one team. A period costs more than in proportion beyond a few dozen (every
    #: pair's separation, the overlap checks of the geometry): 96 hulls run 10 s in ~9 s
    #: here, 48 in ~3 s, so 500 would take the better part of an hour for the default 200 s.
    MAX_HULLS = 64
    HULL_STEPS_PER_S = 6.0e4  # conservative: two hulls and a payload step at ~80k steps/s here

    @classmethod
    def of(cls, runs: list, keep_logs: bool) -> "Budget":
        steps = hull_steps = log = 0.0
        for sc in runs:
            g = team_geometry(sc)
            n = sc.duration / sc.timestep
            steps = max(steps, n)
            hull_steps += n * (g.n_hulls + (1 if g.payload else 0))
            if keep_logs:
                rec = record_dtype(g.n_hulls, g.n_hulls - 1, len(sc.estimation.sensors) if sc.estimation.enabled
                                   else 0, g.payload).itemsize
                log += sc.n_steps * rec * 2.2  # the raw log, then npz and csv
        return cls(steps, hull_steps, log, hull_steps / 2 / cls.HULL_STEPS_PER_S)

    def problem(self) -> str | None:
        if self.seconds > self.MAX_SECONDS:
            return (f"the run is estimated at {human_time(self.seconds)} ({self.physics_steps:.3g} physics steps per "
                    f"run, from --duration / timestep), beyond the {human_time(self.MAX_SECONDS)} budget")
        if self.log_bytes > self.MAX_LOG_BYTES:
            return (f"its time series would take about {self.log_bytes / 1e9:.1f} GB on disk, beyond the "
                    f"{self.MAX_LOG_BYTES / 1e9:.0f} GB budget (from --duration / control_period)")
        return None


def team_size_problem(runs: list) -> str | None:
    """Why the largest team of ``runs`` is beyond the budget guard (:attr:`Budget.MAX_HULLS`), or None.

    Counted from the scenario alone, before the team's geometry (itself slow for a large
    team) is built."""
    worst = max(runs, key=team_hulls)
    hulls = team_hulls(worst)
    if hulls <= Budget.MAX_HULLS:
        return None
    key = "formation.followers" if worst.formation.followers is not None else "formation.count"
    return (f"{key} makes a team of {hulls} hulls, beyond the budget guard's {Budget.MAX_HULLS}: a period's cost "
            f"grows faster than the team, so a run this size is estimated at "
            f"{human_time(estimated_seconds(worst, hulls))} or more")


def team_hulls(sc) -> int:
    """The hulls of ``sc``'s team (the leader and its followers), from the scenario alone."""
    return len(follower_specs(sc)) + 1  # the one reading of formation; cheap, unlike team_geometry


def estimated_seconds(sc, hulls: int | None = None) -> float:
    """Wall time of one run of ``sc``, s, as measured here (2 shared cores): ~70 us per hull and
    physics step up to a few dozen hulls, growing as hulls ** 1.4 beyond 48 (96 hulls: ~88 us)."""
    hulls = team_hulls(sc) if hulls is None else hulls
    per_hull_step = 70e-6 * max(1.0, hulls / 48) ** 0.4  # s
    return sc.duration / sc.timestep * hulls * per_hull_step


def human_time(s: float) -> str:
    """A duration in s as a person reads it: ``90 s``, ``25 min``, ``3.0 h``, ``2.5 days``."""
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"
