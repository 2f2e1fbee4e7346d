"""Figures of a run, drawn from its logs and nothing else.

Every curve is a field of the run's records (:mod:`lfmujoco.logs`); every threshold
line is the one its verdict uses. Figures are :class:`matplotlib.figure.Figure` objects
made without pyplot (no GUI backend, nothing kept in a global list), saved with Agg.
Hull colours are those of the video (:mod:`lfmujoco.colours`). Long runs are thinned
to at most ``MAX_POINTS`` rows for drawing.

- ``plane.png``: the horizontal plane (Fig. 6(a)/8(a)), reference, hulls and payload;
- ``position.png``: x and y against time, earth frame (Fig. 6(b, c));
- ``heading.png``: every hull's heading with its reference (Fig. 8(f));
- ``wrench.png``: the applied body wrench per hull, body frame (Fig. 6(d, e));
- ``thrusters.png``: each thruster's force asked for against the force delivered, with the
  forward and reverse limits, requests beyond them shaded; with thrusters that lag, each
  hull's largest gap close up;
- ``payload.png``: tension per cable (a long run's as an envelope per window, its greatest
  tension close up) with each cable's static tension and slack-sling bound, tilt and
  clearance, with the verdict's thresholds;
- ``kf.png``: the leader's surge, true, measured and estimated (Fig. 7), with estimation;
- ``link.png``: with a real acoustic link, each follower's age of information, its
  estimate's error against the truth, and the message events (delivered, lost);
- ``current.png``: with a ``[sea]`` table, the current's speed and direction at each hull;
- ``waves.png``: with ``[sea.waves]``, the target spectrum against the one measured from the
  elevation at the world origin, and the orbital velocity at each hull and the payload;
- ``dashboard.png``: one page of the run, with each hull's thruster energy;

Every time axis carries a red line and a label at each ``[[faults]]`` entry's start.
- for multi-seed runs, ``seeds.png``: distributions across seeds.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.loop import simulate
>>> from lfmujoco.plots import plot_plane
>>> result = simulate(load_scenario("nominal").replace(duration=10.0), progress=False)
>>> plot_plane(result).axes[0].get_xlabel()
'x (m), earth frame'
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from lfmujoco import colours, interrupt, knowledge, metrics, waves
from lfmujoco.kinematics import wrap_angle
from lfmujoco.metrics import STABILITY
from lfmujoco.sea import has_waves, mean_polar
from lfmujoco.summaries import payload_verdict_text  # the one wording of the payload's verdict

__all__ = ["plot_plane", "plot_position", "plot_heading", "plot_wrench", "plot_thrusters", "plot_payload",
           "tension_envelope", "TensionEnvelope", "ENVELOPE_WINDOWS",
           "plot_kf", "plot_current", "plot_waves", "measured_spectrum", "plot_dashboard", "plot_seeds", "save_figures", "save_seed_figures", "MAX_POINTS",
           "FIGURES"]

MAX_POINTS = 4000  # about five per pixel across a 7 in figure at 120 dpi
_REFERENCE_STYLE = dict(color="k", linestyle="--", linewidth=1.2)
_PAYLOAD = colours.to_hex(colours.PAYLOAD)
_WRENCH_ROWS = ((0, "surge force X (N)", "tab:blue"), (1, "sway force Y (N)", "tab:green"),
                (5, "yaw moment N (N m)", "tab:red"))


class _View:
    """The records of a run, thinned for drawing, with the names the figures need."""

    def __init__(self, result):
        # on the type: reading ``records`` on the result would load a streamed log whole
        if not hasattr(type(result), "records") or not hasattr(result, "geometry"):
            raise TypeError(f"result must be a lfmujoco.loop.SimResult, got {type(result).__name__}")
        log = result.log
        n = len(log) if log is not None else 0
        every = max(1, math.ceil(n / MAX_POINTS))
        if log is None:
            raise ValueError("this run kept no log: figures need simulate(..., log='memory') or a file")
        self.rec = log.read(every) if hasattr(log, "read") else log[::every]
        self.names = result.geometry.names
        self.scenario = result.scenario
        self.metrics = result.metrics
        self.limit = result.thrust_limit
        self.dt = result.control_period * every
        self.t = self.rec["t"]
        self.geometry = result.geometry

    def title(self, what: str) -> str:
        sc = self.scenario
        return f"{what}: {sc.name}" + (f" [{sc.label}]" if sc.label else "")


def _colour(i: int) -> str:
    return colours.hull_hex(i)


def plot_plane(result) -> Figure:
    """Fig. 6(a)/8(a): the horizontal plane, reference, hulls and payload, equal aspect."""
    v = _View(result)
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(v.rec["reference"][:, 0], v.rec["reference"][:, 1], label="reference", **_REFERENCE_STYLE)
    for i, name in enumerate(v.names):
        eta = v.rec["hull"]["eta"][:, i]
        ax.plot(eta[:, 0], eta[:, 1], color=_colour(i), label=name)
    if "payload" in v.rec.dtype.names:
        p = v.rec["payload"]["position"]
        ax.plot(p[:, 0], p[:, 1], color=_PAYLOAD, linewidth=1.0, label="payload")
    lead = v.rec["hull"]["eta"][:1, 0]
    ax.scatter(lead[:, 0], lead[:, 1], marker="o", color="k", zorder=3, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m), earth frame")
    ax.set_ylabel("y (m), earth frame")
    ax.set_title(v.title("Horizontal plane"))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig


def plot_position(result) -> Figure:
    """Fig. 6(b, c)/8(b, c): x and y (earth frame) against time, reference and every hull."""
    v = _View(result)
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for j, (ax, axis) in enumerate(zip(axes, ("x", "y"))):
        ax.plot(v.t, v.rec["reference"][:, j], label="reference", **_REFERENCE_STYLE)
        for i, name in enumerate(v.names):
            ax.plot(v.t, v.rec["hull"]["eta"][:, i, j], color=_colour(i), label=name)
        ax.set_ylabel(f"{axis} (m), earth frame")
        ax.set_title(v.title(f"Position {axis} in the earth frame"))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    axes[-1].set_xlabel("time (s)")
    _mark_faults(axes, v)
    return fig


def plot_heading(result) -> Figure:
    """Fig. 8(f): every hull's heading psi (deg, unwrapped) with its reference: the
    leader's trajectory heading, each follower's desired heading (eq. 34)."""
    v = _View(result)
    fig = Figure(figsize=(7.0, 3.8), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(v.t, np.degrees(np.unwrap(v.rec["reference"][:, 2])), label="leader reference", **_REFERENCE_STYLE)
    for i, name in enumerate(v.names):
        ax.plot(v.t, np.degrees(np.unwrap(v.rec["hull"]["eta"][:, i, 2])), color=_colour(i), label=name)
        if i and "follower" in v.rec.dtype.names:
            ax.plot(v.t, np.degrees(np.unwrap(v.rec["follower"]["desired_pose"][:, i - 1, 2])), color=_colour(i),
                    linestyle=":", linewidth=1.0, label=f"{name} desired")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("heading ψ (deg), earth frame")
    ax.set_title(v.title("Heading"))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    _mark_faults([ax], v)
    return fig


def _saturation_spans(t: np.ndarray, saturated: np.ndarray, dt: float):
    """(start, stop) times of the periods in which any of ``saturated`` (n, k) is set."""
    on = np.asarray(saturated).reshape(len(t), -1).any(axis=1)
    edges = np.diff(np.concatenate([[False], on, [False]]).astype(int))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(t[a], t[b - 1] + dt) for a, b in zip(starts, stops)]


def _fault_label(f) -> str:
    """A fault in a few words: 'follower thruster 1 dead'."""
    what = f"thruster {f.thruster} " if getattr(f, "thruster", None) is not None else ""
    kind = getattr(f, "kind", "fault")
    extra = (f" {f.value_N:g} N" if kind == "stuck" else f" x{f.fraction:g}" if kind == "weak" else "")
    return f"{getattr(f, 'hull', '')} {what}{kind}{extra}".strip()


def _mark_faults(axes, v) -> None:
    """A vertical line and a label at each fault's start, on every time axis of ``axes``
    (the scenario's ``[[faults]]``; nothing without them)."""
    faults = getattr(v.scenario, "faults", ())
    if not faults:
        return
    for ax in axes:
        lo, hi = ax.get_xlim()
        for f in faults:
            t0 = float(getattr(f, "start_s", np.nan))
            if not lo <= t0 <= hi:  # a close-up that does not hold it
                continue
            ax.axvline(t0, color="tab:red", linewidth=1.2, alpha=0.8, gid="fault")
            ax.text(t0, 0.98, " " + _fault_label(f), transform=ax.get_xaxis_transform(), rotation=90,
                    va="top", ha="left", fontsize="xx-small", color="tab:red", gid="fault")
        ax.set_xlim(lo, hi)


def plot_wrench(result) -> Figure:
    """Fig. 6(d, e)/8(d, e): the applied body wrench (T_a f, body frame) of every hull."""
    v = _View(result)
    n = len(v.names)
    fig = Figure(figsize=(7.0, 2.6 * n + 0.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    for i, (ax, name) in enumerate(zip(axes, v.names)):
        w = v.rec["hull"]["wrench_applied"][:, i]
        for row, label, colour in _WRENCH_ROWS:
            ax.plot(v.t, w[:, row], color=colour, label=label)
        ax.set_ylabel("body frame")
        ax.set_title(v.title(f"Applied wrench of the {name}"))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    _mark_faults(axes, v)
    return fig


_THRUSTER_LABELS = ("1 transverse", "2 vertical", "3 vertical", "4 axial", "5 axial")
_THRUSTER_COLOURS = ("tab:green", "tab:gray", "tab:brown", "tab:blue", "tab:purple")


def _response_text(sc) -> str:
    """The thrusters' response in words: 'ideal', or its lag, slew, dead band and reverse limit."""
    th = sc.thrusters
    if th.ideal:
        return "ideal thrusters (no lag, no slew limit)"
    parts = []
    if th.time_constant_s > 0:
        parts.append(f"lag τ = {th.time_constant_s:g} s")
    if th.slew_rate_N_per_s is not None:
        parts.append(f"slew {th.slew_rate_N_per_s:g} N/s")
    if th.dead_band_N > 0:
        parts.append(f"dead band {th.dead_band_N:.3g} N")
    if th.reverse_fraction < 1:
        parts.append(f"reverse {th.reverse_fraction:.3g} of forward")
    return ", ".join(parts)


def plot_thrusters(result) -> Figure:
    """Every thruster of every hull: the force asked for (``forces_requested``) against the
    force delivered (``forces``), with the forward and reverse limits; shaded where the
    request went beyond them. With thrusters that lag, a last row shows each hull's largest
    gap between asked and delivered close up (4 s about it): the lag and the slew limit."""
    v = _View(result)
    n = len(v.names)
    lagging = not v.scenario.thrusters.ideal
    rows = n + (1 if lagging else 0)
    fig = Figure(figsize=(15.0, 2.3 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 5, sharex="row", squeeze=False)
    reverse = v.scenario.thrusters.reverse_fraction * v.limit
    asked_all, got_all = v.rec["hull"]["forces_requested"], v.rec["hull"]["forces"]
    for i, name in enumerate(v.names):
        for j in range(5):
            ax = axes[i, j]
            asked, got = asked_all[:, i, j], got_all[:, i, j]
            ax.plot(v.t, asked, color="k", linestyle="--", linewidth=0.7, alpha=0.8, label="asked for")
            ax.plot(v.t, got, color=_THRUSTER_COLOURS[j], linewidth=1.0, label="delivered")
            beyond = (asked > v.limit * (1 + 1e-9)) | (asked < -reverse * (1 + 1e-9))
            for k, (a, b) in enumerate(_saturation_spans(v.t, beyond, v.dt)):
                ax.axvspan(a, b, color="0.85", zorder=0, label="asked beyond the limit" if k == 0 else None)
            ax.axhline(v.limit, color="r", linestyle="--", linewidth=1.0, label=f"forward limit {v.limit:g} N")
            ax.axhline(-reverse, color="r", linestyle=":", linewidth=1.0, label=f"reverse limit -{reverse:.4g} N")
            # the limits' band, so that a request far beyond them (shaded) does not hide the delivered force
            ax.set_ylim(-1.25 * reverse, 1.25 * v.limit)
            ax.set_ylabel("force (N)")
            ax.set_title(f"{name}: thruster {_THRUSTER_LABELS[j]}", fontsize="small")
            ax.grid(True, alpha=0.3)
            if i == 0 and j == 0:
                ax.legend(loc="best", fontsize="xx-small")
            if i == n - 1:
                ax.set_xlabel("time (s)")
    if lagging:
        _thrusters_close_up(axes[n], v, asked_all, got_all, reverse)
    _mark_faults([ax for ax in axes.flat if ax.axison], v)
    fig.suptitle(v.title(f"Thruster forces, asked for and delivered ({_response_text(v.scenario)})"))
    return fig


def _thrusters_close_up(axes, v, asked_all, got_all, reverse) -> None:
    """Each hull's thruster with the largest gap between asked and delivered, 4 s about it."""
    n = len(v.names)
    for ax in axes[n:]:
        ax.axis("off")
    for i, (ax, name) in enumerate(zip(axes, v.names)):
        gap = np.abs(np.clip(asked_all[:, i], -reverse, v.limit) - got_all[:, i])  # what the lag withheld
        if not gap.size:
            ax.axis("off")
            continue
        k, j = np.unravel_index(int(np.argmax(gap)), gap.shape)
        window = (v.t >= v.t[k] - 2.0) & (v.t <= v.t[k] + 2.0)
        ax.step(v.t[window], asked_all[window, i, j], where="post", color="k", linestyle="--", linewidth=0.8,
                label="asked for")
        ax.plot(v.t[window], got_all[window, i, j], color=_THRUSTER_COLOURS[j], marker=".", markersize=3,
                label="delivered")
        ax.set_title(f"{name}: thruster {j + 1}, its largest gap, close up", fontsize="small")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("force (N)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="xx-small")


#: A long run's tension panel is drawn as an envelope of about this many windows (each its
#: least, greatest and mean tension): at 120 dpi a 7 in panel is some 700 pixels wide, and
#: one period's snap drawn raw fills its pixel column. A run with fewer than two records a
#: window (``2 * ENVELOPE_WINDOWS``, 40 s at 10 Hz) is drawn raw.
ENVELOPE_WINDOWS = 200
_CLOSE_UP_S = 5.0  # s, the worst event's close-up: this span about the peak


class TensionEnvelope:
    """Each cable's tension over consecutive windows of records (:func:`tension_envelope`).

    Window ``j`` spans ``[edges[j], edges[j + 1])`` s; ``low``, ``high`` and ``mean`` are
    (W, H), N."""

    def __init__(self, edges, low, high, mean, rows):
        self.edges = edges  # s, (W + 1,), window starts and the last one's end
        self.low = low  # N, (W, H), the least tension in each window (over the physics substeps)
        self.high = high  # N, (W, H), the greatest tension in each window (over the physics substeps)
        self.mean = mean  # N, (W, H), the mean of the records' tensions in each window
        self.rows = rows  # records a window (the last one may hold fewer)

    def steps(self, values: np.ndarray) -> np.ndarray:
        """``values`` (W, ...) with the last repeated, to draw against :attr:`edges` as steps."""
        return np.concatenate([values, values[-1:]])


def tension_envelope(t, tension, rows: int, *, peak=None, low=None) -> TensionEnvelope:
    """The least, greatest and mean tension of each cable over windows of ``rows`` records.

    Every record counts: the greatest of a window is the greatest of its records' ``peak``
    (the rope's peak over each period's physics substeps), so no snap is thinned away.

    Parameters
    ----------
    t : array_like, (n,)
        Record times, s, increasing.
    tension : array_like, (n, H)
        Each record's tension per cable, N; the mean is taken of these (as the metrics'
        ``mean_tension_N``). NaN (a run that diverged) is left out of every statistic.
    rows : int
        Records a window, >= 1; the last window holds the ``n % rows`` left over, if any.
    peak, low : array_like, (n, H), optional
        The greatest and least tension since the record before (the log's ``tension_peak``
        and ``tension_low``), N. Default: ``tension``.

    Returns
    -------
    TensionEnvelope
        The last window ends one record spacing after the last record, so that a window
        of one record is drawn with a width.

    >>> e = tension_envelope([0.0, 0.1, 0.2], [[1.0], [3.0], [2.0]], 2)
    >>> e.edges.round(3).tolist(), e.low.tolist(), e.high.tolist(), e.mean.tolist()
    ([0.0, 0.2, 0.3], [[1.0], [2.0]], [[3.0], [2.0]], [[2.0], [2.0]])
    """
    if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1:
        raise ValueError(f"rows must be an integer >= 1 (records a window), got {rows!r}")
    t = np.asarray(t, float)
    tension = np.asarray(tension, float)
    peak = tension if peak is None else np.asarray(peak, float)
    low = tension if low is None else np.asarray(low, float)
    if t.ndim != 1 or not len(t):
        raise ValueError(f"t must be a non-empty 1-D array of record times, got shape {t.shape}")
    for name, a in (("tension", tension), ("peak", peak), ("low", low)):
        if a.ndim != 2 or a.shape[0] != len(t):
            raise ValueError(f"{name} must be (n, n_cables) with n = len(t) = {len(t)}, got shape {a.shape}")
    starts = np.arange(0, len(t), rows)
    finite = np.isfinite(tension)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.add.reduceat(np.where(finite, tension, 0.0), starts, axis=0) / np.add.reduceat(finite, starts,
                                                                                                  axis=0)
    spacing = t[-1] - t[-2] if len(t) > 1 else 0.0
    edges = np.concatenate([t[starts], [t[-1] + spacing]])
    # fmax/fmin: a NaN record (divergence) does not hide the finite ones beside it
    return TensionEnvelope(edges, np.fmin.reduceat(low, starts, axis=0), np.fmax.reduceat(peak, starts, axis=0),
                           mean, rows)


class _Tensions:
    """Every record's time and tensions, at full resolution (the figures' rows are thinned).

    A streamed log is read a chunk at a time and only these fields are kept, 3 floats a
    cable a record: a snap lives in one period, and thinning would lose it."""

    def __init__(self, result):
        log = result.log
        blocks = log.chunks() if hasattr(log, "chunks") else (log,)
        t, tension, peak, low = [], [], [], []
        for b in blocks:
            p = b["payload"]
            names = p.dtype.names
            t.append(np.array(b["t"], float))
            tension.append(np.array(p["tension"], float))
            # the peak and low over each period's physics substeps, where the log has them
            peak.append(np.array(p["tension_peak" if "tension_peak" in names else "tension"], float))
            low.append(np.array(p["tension_low" if "tension_low" in names else "tension"], float))
        H = len(result.geometry.names)
        self.t = np.concatenate(t) if t else np.zeros(0)  # s, (n,)
        self.tension = np.concatenate(tension) if t else np.zeros((0, H))  # N, (n, H), each record's
        self.peak = np.concatenate(peak) if t else np.zeros((0, H))  # N, (n, H), the greatest since the record before
        self.low = np.concatenate(low) if t else np.zeros((0, H))  # N, (n, H), the least since the record before

    def worst(self):
        """(record, cable) of the greatest tension of the run, or None without a finite one."""
        if not np.isfinite(self.peak).any():
            return None
        k, i = np.unravel_index(int(np.nanargmax(self.peak)), self.peak.shape)
        return int(k), int(i)


def _cable_wll(cable: dict):
    """The cable's working load limit, N, where the run's metrics give one, else None.

    Issue 34 gives each cable of ``metrics["payload"]["cables"]`` a ``wll_N`` (its rope's
    minimum breaking load over ``cables.safety_factor``); metrics written before have none,
    and no WLL is drawn. The verdict's tension limit is drawn apart."""
    wll = cable.get("wll_N")
    return None if wll is None else float(wll)


_SCALE_ROOM = 1.5  # a threshold above this many times the greatest tension is said in words, not drawn


def _off_scale(value: float, peak: float) -> bool:
    """Whether a threshold of ``value`` N lies so far above the greatest tension ``peak`` N
    that a line at it would squash the tensions into the panel's floor (the WLL of a rope
    chosen with a safety factor of 5 lies far above a light payload's tensions)."""
    return value > _SCALE_ROOM * max(peak, 1.0)


def _slack_sling_bound(static: float, fraction: float) -> float:
    """The least tension the slack-sling criterion allows a cable, N.

    :func:`lfmujoco.cables.slack_sling` holds while the unloading (static less least
    tension) stays within ``fraction`` of the static tension: the least tension must stay
    at or above ``(1 - fraction) * static``."""
    return (1.0 - fraction) * static


def _tension_lines(ax, v, cables, *, labels: bool, top: float) -> list[tuple[int, float]]:
    """Each cable's static tension (dotted), slack-sling bound (dash-dot) and WLL (dashed).

    A WLL off the scale of the greatest tension ``top`` N (:func:`_off_scale`) is not
    drawn; the (cable index, WLL N) of those are returned, for the panel to say in words."""
    off = []
    fraction = v.scenario.requirements.slack_sling_fraction
    for i, c in enumerate(cables[:len(v.names)]):
        if not c["static_N"]:  # a payload that is not heavy: no static tension, no margin
            continue
        colour, static = _colour(i), c["static_N"]
        daf = f"{c['daf']:.1f}" if c.get("daf") is not None else "n/a"
        peak = f"{c['peak_N']:.0f} N" if c.get("peak_N") is not None else "n/a"
        ax.axhline(static, color=colour, linestyle=":", linewidth=1.0,
                   label=f"static {static:.1f} N; peak {peak}, DAF {daf}, {c['snaps']} snaps" if labels else None)
        bound = _slack_sling_bound(static, fraction)
        ax.axhline(bound, color=colour, linestyle="-.", linewidth=0.8,
                   label=(f"slack-sling bound {bound:.3g} N ({1 - fraction:.2g} × static, DNV-RP-H103 4.4.3)"
                          if labels else None))
        wll = _cable_wll(c)
        if wll is not None and _off_scale(wll, top):
            off.append((i, wll))
        elif wll is not None:
            ax.axhline(wll, color=colour, linestyle="--", linewidth=1.0,
                       label=f"WLL {wll:.0f} N (cable to {v.names[i]})" if labels else None)
    return off


def _off_scale_notes(off, names) -> list[tuple[str, str]]:
    """(text, colour) per WLL off the scale: one line for a WLL every cable shares."""
    if not off:
        return []
    if len(off) == len(names) and len({w for _, w in off}) == 1:
        return [(f"WLL {off[0][1]:.0f} N (each cable), off the scale", "0.2")]
    return [(f"WLL {w:.0f} N (cable to {names[i]}), off the scale", _colour(i)) for i, w in off]


def _tension_raw(ax, v) -> None:
    """Each record's tension per cable and, thin, its peak over the physics substeps."""
    p = v.rec["payload"]
    for i, name in enumerate(v.names):
        if "tension_peak" in p.dtype.names:  # the peak over each period's physics substeps: the rope's
            ax.plot(v.t, p["tension_peak"][:, i], color=_colour(i), linewidth=0.6, alpha=0.6)
        ax.plot(v.t, p["tension"][:, i], color=_colour(i), label=f"cable to {name}")


def _tension_envelope(ax, v, env: TensionEnvelope) -> None:
    """Each cable's least-to-greatest band and its mean, window by window."""
    window = env.edges[1] - env.edges[0]
    for i, name in enumerate(v.names):
        # the band lightly, its edges as lines: two cables' bands overlap without hiding each other
        ax.fill_between(env.edges, env.steps(env.low[:, i]), env.steps(env.high[:, i]), step="post",
                        color=_colour(i), alpha=0.12, linewidth=0)
        ax.step(env.edges, env.steps(env.high[:, i]), where="post", color=_colour(i), linewidth=0.6,
                label=f"cable to {name}: greatest per {window:.3g} s")
        ax.step(env.edges, env.steps(env.low[:, i]), where="post", color=_colour(i), linewidth=0.6,
                linestyle=(0, (1, 1)), label=f"cable to {name}: least per {window:.3g} s")
        ax.step(env.edges, env.steps(env.mean[:, i]), where="post", color=_colour(i), linewidth=1.2,
                label=f"cable to {name}: mean per {window:.3g} s")


def _worst_event(ax_t, ax_z, v, cols: _Tensions, worst, cables) -> None:
    """The greatest tension marked on the tension panel and shown close up on ``ax_z``."""
    k, i = worst
    t0, peak = float(cols.t[k]), float(cols.peak[k, i])
    what = f"{peak:.0f} N at t = {t0:.2f} s, cable to {v.names[i]}"
    ax_t.plot([t0], [peak], marker="v", color="k", linestyle="none", label=f"greatest: {what}")
    if ax_z is None:
        return
    lo, hi = max(float(cols.t[0]), t0 - _CLOSE_UP_S / 2), min(float(cols.t[-1]), t0 + _CLOSE_UP_S / 2)
    ax_t.axvspan(lo, hi, color="gold", alpha=0.35, zorder=0.5, label="close up below")  # above the settle span
    near = (cols.t >= lo) & (cols.t <= hi)
    for j, name in enumerate(v.names):
        ax_z.plot(cols.t[near], cols.peak[near, j], color=_colour(j), linewidth=0.7, alpha=0.6,
                  label=f"cable to {name}, peak over the physics steps")
        ax_z.plot(cols.t[near], cols.tension[near, j], color=_colour(j), marker=".", markersize=3,
                  label=f"cable to {name}, each period")
    _tension_lines(ax_z, v, cables, labels=False, top=peak)
    ax_z.plot([t0], [peak], marker="v", color="k", linestyle="none", label="_greatest")
    ax_z.annotate(what, xy=(t0, peak), xytext=(8, -4), textcoords="offset points", ha="left", va="top",
                  fontsize="small")
    ax_z.set_xlim(lo, hi)
    if peak > 0:  # room above the peak for its label (a payload that never loads its cables has none)
        ax_z.set_ylim(top=1.15 * peak)
    ax_z.set_xlabel("time (s)")
    ax_z.set_ylabel("tension (N)")
    ax_z.set_title(v.title(f"Payload: the greatest tension, close up ({peak:.0f} N at t = {t0:.2f} s)"))
    ax_z.grid(True, alpha=0.3)
    ax_z.legend(loc="upper left", fontsize="xx-small")


def _angle_panel(ax, v, p) -> None:
    """The payload's tilt and its largest cable-angle deviation, each with its limit."""
    ax.plot(v.t, np.degrees(p["tilt"]), color=_PAYLOAD, label="tilt (z-axis from vertical)")
    ax.axhline(STABILITY["max_tilt_deg"], color="r", linestyle="--", label=f"limit {STABILITY['max_tilt_deg']:g} deg")
    spread_dir, has_spread = metrics.spread_directions(v.geometry)
    angle, _ = metrics.cable_spread_angles(p["cable_vector"], v.rec["hull"]["eta"][:, 0, 2], spread_dir,
                                           has_spread, np.asarray(v.geometry.cable_lengths))
    dev = np.abs(np.degrees(angle - v.geometry.design_angles))  # NaN where slack: the verdict skips those
    judged = ~np.isnan(dev)
    dev = np.where(judged.any(axis=1), np.where(judged, dev, -np.inf).max(axis=1), np.nan)
    ax.plot(v.t, dev, color="0.4", linewidth=1.0, label="largest cable-angle deviation")
    ax.axhline(STABILITY["cable_angle_deg"], color="0.4", linestyle=":",
               label=f"cable-angle limit ±{STABILITY['cable_angle_deg']:g} deg")
    ax.set_ylabel("angle (deg)")
    ax.set_title(v.title("Payload: tilt and cable angles"))


def _clearance_panel(ax, v, p) -> None:
    """The payload's surface gap to each hull, with the verdict's least clearance."""
    for i, name in enumerate(v.names):
        ax.plot(v.t, p["clearance"][:, i], color=_colour(i), label=f"to {name}")
    ax.axhline(STABILITY["min_clearance_m"], color="r", linestyle="--",
               label=f"least clearance {STABILITY['min_clearance_m']:g} m")
    ax.set_ylabel("clearance (m)")
    ax.set_xlabel("time (s)")
    ax.set_title(v.title("Payload: surface gap to each hull"))


def plot_payload(result) -> Figure:
    """Tension per cable, tilt and least clearance, each with the verdict's threshold.

    The tension panel draws each cable's static tension and its slack-sling bound, and,
    where the metrics give one, its WLL; a WLL or the verdict's tension limit more than
    1.5 times the greatest tension is said in words at the top right instead ("off the
    scale"), so that the tensions stay readable. A run of ``2 * ENVELOPE_WINDOWS`` records
    or more is drawn as an envelope (:func:`tension_envelope`, every record counted) with the
    greatest tension marked and, in a panel of its own, shown close up; a shorter run is
    drawn raw, its greatest tension marked.

    Raises
    ------
    ValueError
        If the run had no payload.
    """
    v = _View(result)
    if "payload" not in v.rec.dtype.names:
        raise ValueError("result has no payload: plot_payload needs payload.enabled = true")
    p = v.rec["payload"]
    cols = _Tensions(result)
    long_run = len(cols.t) >= 2 * ENVELOPE_WINDOWS
    fig = Figure(figsize=(7.0, 12.0 if long_run else 7.5), layout="constrained")
    grid = fig.add_gridspec(4 if long_run else 3, 1, height_ratios=(1.5, 1, 1, 1) if long_run else None)
    ax_t = fig.add_subplot(grid[0])
    ax_z = fig.add_subplot(grid[1]) if long_run else None
    ax_a = fig.add_subplot(grid[-2], sharex=ax_t)
    ax_c = fig.add_subplot(grid[-1], sharex=ax_t)
    cables = (result.metrics.get("payload") or {}).get("cables") or []
    if long_run:
        _tension_envelope(ax_t, v, tension_envelope(cols.t, cols.tension, math.ceil(len(cols.t) / ENVELOPE_WINDOWS),
                                                    peak=cols.peak, low=cols.low))
    else:
        _tension_raw(ax_t, v)
    worst = cols.worst()
    peak = float(cols.peak[worst]) if worst is not None else 0.0
    notes = _off_scale_notes(_tension_lines(ax_t, v, cables, labels=True, top=peak), v.names)
    if worst is not None:
        _worst_event(ax_t, ax_z, v, cols, worst, cables)
    if not _off_scale(STABILITY["max_tension_N"], peak):
        ax_t.axhline(STABILITY["max_tension_N"], color="r", linestyle="--", label="limit (1 t sling WLL)")
    else:
        notes.insert(0, (f"limit {STABILITY['max_tension_N']:.0f} N (1 t sling WLL), off the scale", "r"))
    for k, (text, colour) in enumerate(notes):  # stacked down from the top right corner
        ax_t.annotate(text, xy=(0.99, 0.95), xycoords="axes fraction", xytext=(0, -11 * k),
                      textcoords="offset points", ha="right", va="top", fontsize="small", color=colour)
    ax_t.set_ylabel("tension (N)")
    ax_t.set_title(v.title("Payload: cable tensions"))
    _angle_panel(ax_a, v, p)
    _clearance_panel(ax_c, v, p)
    settle = v.scenario.settle_time
    for ax in (ax_t, ax_a, ax_c):
        ax.axvspan(0, min(settle, v.t[-1] if len(v.t) else settle), color="0.93", zorder=0)
        ax.grid(True, alpha=0.3)
        if ax is not ax_t:
            ax.legend(loc="best", fontsize="x-small")
    # below the panel, not on it: a long run's band fills the panel from side to side
    ax_t.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncols=2, fontsize="xx-small")
    ax_t.text(0.005, 0.02, "start-up (settle time)", transform=ax_t.transAxes, fontsize="x-small", color="0.4")
    _mark_faults([ax for ax in (ax_t, ax_z, ax_a, ax_c) if ax is not None], v)
    return fig


def plot_kf(result) -> Figure:
    """Fig. 7: the leader's surge position, true, measured and Kalman-filter estimate, and
    its surge velocity (not measured), truth against the estimate.

    Raises
    ------
    ValueError
        If the run had no estimation.
    """
    v = _View(result)
    if "estimate" not in v.rec.dtype.names:
        raise ValueError("result has no leader estimate: plot_kf needs a run with estimation enabled "
                         "([estimation] enabled = true, e.g. the 'kf' or 'current' scenario)")
    lead = v.rec["hull"][:, 0]
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_x, ax_u = fig.subplots(2, 1, sharex=True)
    sensors = tuple(v.scenario.estimation.sensors)
    if "x" in sensors:
        ax_x.plot(v.t, v.rec["measurement"][:, sensors.index("x")], color="0.6", marker=".", markersize=2.5,
                  linestyle="none", label="measured")
    ax_x.plot(v.t, lead["eta"][:, 0], color="k", label="true")
    ax_x.plot(v.t, v.rec["estimate"][:, 0], color="tab:red", linestyle="--", label="KF estimate")
    ax_x.set_ylabel("x (m), earth frame")
    ax_x.set_title(v.title("Surge response of the leader"))
    ax_u.plot(v.t, lead["nu"][:, 0], color="k", label="true")
    ax_u.plot(v.t, v.rec["estimate"][:, 3], color="tab:red", linestyle="--", label="KF estimate")
    ax_u.set_ylabel("u (m/s), body frame")
    ax_u.set_xlabel("time (s)")
    ax_u.set_title(v.title("Surge velocity of the leader (not measured)"))
    pulse = v.scenario.pulse
    for ax in (ax_x, ax_u):
        if pulse is not None:
            ax.axvspan(pulse.start, pulse.stop, color="0.9", zorder=0, label="thrust pulse")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    _mark_faults((ax_x, ax_u), v)
    return fig


def plot_link(result) -> Figure:
    """The acoustic link: each follower's age of information about the hull it follows,
    with each delivered message (tick) and each lost one (red cross), and the error of its
    estimate of that hull's position and heading against the truth.

    Raises
    ------
    ValueError
        If the run's followers had no link (the ideal link, ``[link]`` at its defaults).
    """
    v = _View(result)
    if "follower" not in v.rec.dtype.names or "target_estimate" not in v.rec["follower"].dtype.names:
        raise ValueError("result has no acoustic link: plot_link needs a run with a [link] table "
                         "(e.g. the 'acoustic' scenario)")
    fol, hull = v.rec["follower"], v.rec["hull"]
    targets = result.geometry.targets[1:]
    fig = Figure(figsize=(8.0, 7.5), layout="constrained")
    ax_age, ax_pos, ax_psi = fig.subplots(3, 1, sharex=True)
    for f, name in enumerate(result.followers):
        c = _colour(f + 1)
        ax_age.plot(v.t, fol["age_s"][:, f], color=c, label=f"{name} (hears {result.geometry.names[targets[f]]})")
        got, lost = fol["delivered"][:, f] > 0, fol["lost"][:, f]
        ax_age.plot(v.t[got], np.zeros(got.sum()), "|", color=c, markersize=8)
        ax_age.plot(v.t[lost], np.zeros(lost.sum()), "x", color="tab:red", markersize=5)
        err = fol["target_estimate"][:, f, :2] - hull["eta"][:, targets[f], :2]
        ax_pos.plot(v.t, np.hypot(err[:, 0], err[:, 1]), color=c, label=name)
        dpsi = wrap_angle(fol["target_estimate"][:, f, 2] - hull["eta"][:, targets[f], 2])
        ax_psi.plot(v.t, np.degrees(dpsi), color=c, label=name)
    ax_age.plot([], [], "x", color="tab:red", label="message lost")
    ax_age.set_ylabel("age of information (s)")
    ax_age.set_title(v.title("What each follower knows of the hull it follows; ticks: messages delivered"))
    ax_pos.set_ylabel("position error (m)")
    ax_pos.set_title(v.title("Its estimate of that hull's position, against the truth"))
    ax_psi.set_ylabel("heading error (deg)")
    ax_psi.set_xlabel("time (s)")
    for ax in (ax_age, ax_pos, ax_psi):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    _mark_faults((ax_age, ax_pos, ax_psi), v)
    return fig


def plot_current(result) -> Figure:
    """The sea current each hull met (a ``[sea]`` table, :mod:`lfmujoco.sea`): its speed and
    its direction in the horizontal plane, with the process's mean and limits.

    Raises
    ------
    ValueError
        If the run had no ``[sea]`` table (its current is the constant ``current``).
    """
    v = _View(result)
    if "current" not in v.rec.dtype.names:
        raise ValueError("result has no varying current: plot_current needs a [sea] table (e.g. the 'sea' scenario)")
    c = v.rec["current"]  # (n, n_hulls, 3) m/s, world
    sea = v.scenario.sea
    speed0, h0, _ = mean_polar(v.scenario.current)
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_s, ax_d = fig.subplots(2, 1, sharex=True)
    for i, name in enumerate(v.names):
        ax_s.plot(v.t, np.linalg.norm(c[:, i], axis=1), color=_colour(i), label=f"at the {name}")
        ax_d.plot(v.t, np.degrees(np.unwrap(np.arctan2(c[:, i, 1], c[:, i, 0]))), color=_colour(i),
                  label=f"at the {name}")
    ax_s.axhline(speed0, color="k", linestyle="--", linewidth=1.0, label=f"mean {speed0:.3g} m/s (current)")
    for side in ("min", "max"):
        lim = getattr(sea.speed, side)
        if lim is not None:
            ax_s.axhline(lim, color="r", linestyle=":", linewidth=1.0, label=f"{side} {lim:g} m/s")
    h = sea.horizontal_angle_deg
    mean_deg = math.degrees(h0)
    ax_d.axhline(mean_deg, color="k", linestyle="--", linewidth=1.0, label=f"mean {mean_deg:.0f} deg")
    for side in ("min", "max"):
        lim = getattr(h, side)
        if lim is not None:
            ax_d.axhline(lim, color="r", linestyle=":", linewidth=1.0, label=f"{side} {lim:g} deg")
    profile = "" if sea.profile is None else f"; depth profile, exponent {sea.profile.exponent:.3g}"
    ax_s.set_ylabel("speed (m/s)")
    ax_s.set_title(v.title(f"Sea current: speed (std {sea.speed.std:g} m/s, τ {sea.speed.time_constant_s:g} s"
                           f"{profile})"))
    ax_d.set_ylabel("direction (deg from +x)")
    ax_d.set_xlabel("time (s)")
    ax_d.set_title(v.title(f"Sea current: direction (std {h.std:g} deg, τ {h.time_constant_s:g} s)"))
    for ax in (ax_s, ax_d):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    _mark_faults((ax_s, ax_d), v)
    return fig


def plot_dashboard(result) -> Figure:
    """One page: plane, position error, thrusters at a glance, payload, and the verdicts."""
    v = _View(result)
    m = v.metrics
    fig = Figure(figsize=(11.7, 8.3), layout="constrained")
    grid = fig.add_gridspec(3, 3)
    _dashboard_plane(fig.add_subplot(grid[0:2, 0]), v)
    _dashboard_errors(fig.add_subplot(grid[0, 1]), v)
    ax = fig.add_subplot(grid[0, 2])
    for i, name in enumerate(v.names):
        ax.plot(v.t, np.abs(v.rec["hull"]["forces"][:, i]).max(axis=1), color=_colour(i), label=name)
    ax.axhline(v.limit, color="r", linestyle="--", linewidth=1.0, label=f"limit {v.limit:g} N")
    ax.set_ylabel("largest thruster force (N)")
    ax.set_title("Thrust")
    ax.legend(fontsize="x-small")
    ax = fig.add_subplot(grid[1, 1])
    for i, name in enumerate(v.names):
        ax.plot(v.t, np.degrees(v.rec["hull"]["tilt"][:, i]), color=_colour(i), label=name)
    if "payload" in v.rec.dtype.names:
        ax.plot(v.t, np.degrees(v.rec["payload"]["tilt"]), color=_PAYLOAD, label="payload")
        ax.axhline(STABILITY["max_tilt_deg"], color="r", linestyle="--", linewidth=1.0, label="payload tilt limit")
    ax.set_ylabel("tilt (deg)")
    ax.set_title("Tilt from upright")
    ax.legend(fontsize="x-small")
    ax = fig.add_subplot(grid[1, 2])
    if "payload" in v.rec.dtype.names:
        for i, name in enumerate(v.names):
            ax.plot(v.t, v.rec["payload"]["tension"][:, i], color=_colour(i), label=f"cable to {name}")
        ax.set_ylabel("tension (N)")
        ax.set_title("Cable tensions")
        ax.legend(fontsize="x-small")
    else:
        ax.axis("off")
    for ax in fig.axes:
        if ax.get_xlabel() == "" and ax.get_title() != "Horizontal plane (earth frame)":
            ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    _mark_faults([ax for ax in fig.axes if ax.get_xlabel() == "time (s)" and ax.axison], v)
    text = fig.add_subplot(grid[2, :])
    text.axis("off")
    text.text(0.0, 1.0, "\n".join(_dashboard_verdicts(v, m)), va="top", family="monospace", fontsize=9)
    fig.suptitle(v.title("Dashboard"))
    return fig


def _dashboard_plane(ax, v) -> None:
    """The dashboard's horizontal plane: the reference and every hull's path."""
    ax.plot(v.rec["reference"][:, 0], v.rec["reference"][:, 1], **_REFERENCE_STYLE, label="reference")
    for i, name in enumerate(v.names):
        eta = v.rec["hull"]["eta"][:, i]
        ax.plot(eta[:, 0], eta[:, 1], color=_colour(i), label=name)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Horizontal plane (earth frame)")
    ax.legend(fontsize="x-small")


def _dashboard_errors(ax, v) -> None:
    """The leader's distance from its reference and each follower's from its station."""
    err = v.rec["hull"]["eta"][:, 0, :2] - v.rec["reference"][:, :2]
    ax.plot(v.t, np.linalg.norm(err, axis=1), color=_colour(0), label="leader from reference")
    if "follower" in v.rec.dtype.names:
        for i, name in enumerate(v.names[1:], start=1):
            off = v.rec["hull"]["eta"][:, i, :2] - v.rec["follower"]["desired_pose"][:, i - 1, :2]
            ax.plot(v.t, np.linalg.norm(off, axis=1), color=_colour(i), label=f"{name} from station")
    ax.axhline(v.scenario.requirements.station_error_m, color="r", linestyle=":", linewidth=1.0,
               label="station limit")
    ax.set_ylabel("distance (m)")
    ax.set_title("Tracking and station errors")
    ax.legend(fontsize="x-small")


def _dashboard_verdicts(v, m: dict) -> list[str]:
    """The dashboard's text: status, RMSEs, station errors, requirements, the payload verdict."""
    lines = [f"{v.title('Run')}   status: {m['status']}   simulated {m['simulated_s']:.1f} s",
             f"leader RMSE x {m['leader']['rmse_m']['x']:.2f} m, y {m['leader']['rmse_m']['y']:.2f} m"]
    for f in m["followers"]:
        st = f["station_keeping"]
        err = "n/a" if st["max_error_m"] is None or st["max_error_m"] != st["max_error_m"] else f"{st['max_error_m']:.2f} m"
        lines.append(f"{f['name']}: RMSE x {f['rmse_m']['x']:.2f} m, y {f['rmse_m']['y']:.2f} m; station error after "
                     f"settling {err}")
    lines.append("requirements: " + ", ".join(f"{k} {'n/a' if x is None else 'met' if x else 'NOT met'}"
                                              for k, x in m["requirements"].items()))
    if "payload" in m:
        p = m["payload"]
        lines.append(f"{payload_verdict_text(p)}; "
                     f"max tilt {p['max_tilt_deg']:.1f} deg, max tension {p['max_tension_N']:.0f} N, least "
                     f"clearance {p['min_clearance_m']:.2f} m")
    lines += _dashboard_energy(m)
    if m.get("sea"):
        sp = m["sea"]["speed_mps"]
        lines.append(f"sea current at the leader: {_num(sp['mean'], 3)} m/s mean (std {_num(sp['std'], 3)}, "
                     f"{_num(sp['min'], 3)} to {_num(sp['max'], 3)}), towards "
                     f"{_num(m['sea']['direction_deg']['mean'], 0)} deg")
    return lines


def _num(x, digits: int) -> str:
    return "n/a" if x is None or x != x else f"{x:,.{digits}f}"


def _dashboard_energy(m: dict) -> list[str]:
    """The dashboard's energy line: each hull's thruster energy, mean and peak power, reversals."""
    hulls = [m["leader"], *m["followers"]]
    if not all("energy_Wh" in h for h in hulls):
        return []
    parts = [f"{h['name']} {_num(h['energy_Wh'], 1)} Wh (mean {_num(h['power_mean_W'], 0)} W, peak "
             f"{_num(h['power_peak_W'], 0)} W, {_num(h['reversals_per_min'], 0)} reversals/min)" for h in hulls]
    return ["thruster energy: " + "; ".join(parts)]


def plot_seeds(metrics: list[dict]) -> Figure:
    """Distributions across seeds: RMSEs and station errors, and the verdicts' margins."""
    fig = Figure(figsize=(10.0, 4.5), layout="constrained")
    ax_r, ax_m = fig.subplots(1, 2)
    data, labels = [], []
    data.append([m["leader"]["rmse_m"]["x"] for m in metrics])
    labels.append("leader x")
    data.append([m["leader"]["rmse_m"]["y"] for m in metrics])
    labels.append("leader y")
    for i, f in enumerate(metrics[0]["followers"]):
        for ax_name in ("x", "y"):
            data.append([m["followers"][i]["rmse_m"][ax_name] for m in metrics])
            labels.append(f"{f['name']} {ax_name}")
    ax_r.boxplot(data, tick_labels=labels)
    ax_r.set_ylabel("RMSE (m)")
    ax_r.set_title(f"Position RMSE over {len(metrics)} seeds")
    ax_r.tick_params(axis="x", labelrotation=45)
    lim = metrics[0]["requirement_limits"]
    margins, names = [], []
    margins.append([lim["leader_rmse_m"] - max(m["leader"]["rmse_m"].values()) for m in metrics])
    names.append("req. 2 leader RMSE")
    if metrics[0]["followers"]:
        margins.append([lim["follower_rmse_m"] - max(max(f["rmse_m"].values()) for f in m["followers"])
                        for m in metrics])
        names.append("req. 1 follower RMSE")
        margins.append([lim["station_error_m"] - max((f["station_keeping"]["max_error_m"] or np.nan)
                                                     for f in m["followers"]) for m in metrics])
        names.append("station error")
    if "payload" in metrics[0]:
        margins.append([STABILITY["max_tilt_deg"] - m["payload"]["max_tilt_deg"] for m in metrics])
        names.append("payload tilt (deg)")
    ax_m.boxplot(margins, tick_labels=names)
    ax_m.axhline(0.0, color="r", linestyle="--", linewidth=1.0)
    ax_m.set_ylabel("margin to the limit (positive: met)")
    ax_m.set_title("Verdict margins")
    ax_m.tick_params(axis="x", labelrotation=30)
    for ax in (ax_r, ax_m):
        ax.grid(True, alpha=0.3)
    return fig


def measured_spectrum(elevation, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(omega rad/s, S(omega) m^2 s/rad): the one-sided spectrum of an elevation record sampled
    every ``dt`` s, by Welch's method (Hann windows of about a third of the record, half
    overlapping), S(omega) = S(f) / (2 pi); its integral is the record's variance m0."""
    from scipy.signal import welch  # only for the figure

    e = np.asarray(elevation, dtype=float)
    e = e[np.isfinite(e)]
    nperseg = int(min(len(e), max(16, 2 ** int(math.log2(max(len(e) / 3, 1))))))
    f, s_f = welch(e, fs=1.0 / dt, nperseg=nperseg)
    return 2 * math.pi * f, s_f / (2 * math.pi)


def plot_waves(result) -> Figure:
    """The waves the team met (``[sea.waves]``, :mod:`lfmujoco.sea`): the target spectrum
    against the spectrum of the elevation recorded at the world origin (with both Hs), and
    the orbital velocity's magnitude at each hull and the payload against time.

    Raises
    ------
    ValueError
        If the run had no ``[sea.waves]``.
    """
    v = _View(result)
    if "wave_elevation" not in v.rec.dtype.names:
        raise ValueError("result has no waves: plot_waves needs a [sea.waves] table (e.g. the 'waves' scenario)")
    spec = v.scenario.sea.waves
    fig = Figure(figsize=(7.0, 7.0), layout="constrained")
    ax_s, ax_u = fig.subplots(2, 1)
    omega, measured = measured_spectrum(v.rec["wave_elevation"], v.dt)
    wp = spec.peak_frequency
    grid = np.linspace(0.2 * wp, 4.0 * wp, 400)
    target = (waves.jonswap(grid, spec.hs_m, spec.tp_s, spec.gamma) if spec.spectrum == "jonswap"
              else waves.pierson_moskowitz(grid, spec.hs_m, spec.tp_s))
    hs = (v.metrics.get("sea") or {}).get("waves", {}).get("measured_hs_m")
    name = "JONSWAP, γ " + f"{spec.gamma:g}" if spec.spectrum == "jonswap" else "Pierson-Moskowitz"
    ax_s.plot(grid, target, color="k", linestyle="--", label=f"target: {name}, Hs {spec.hs_m:g} m, Tp {spec.tp_s:g} s")
    keep = omega <= grid[-1]
    ax_s.plot(omega[keep], measured[keep], color="tab:blue",
              label="measured at the origin" + (f", Hs {hs:.3g} m" if hs is not None else ""))
    ax_s.set_xlabel("ω (rad/s)")
    ax_s.set_ylabel("S(ω) (m² s/rad)")
    ax_s.set_title(v.title(f"Wave spectrum ({spec.components} components, heading {spec.heading_deg:g} deg)"))
    u = v.rec["wave_velocity"]  # (n, n_bodies, 3) m/s, world
    bodies = list(v.names) + (["payload"] if u.shape[1] > len(v.names) else [])
    rms = (v.metrics.get("sea") or {}).get("waves", {}).get("orbital_velocity_rms_mps", {})
    for i, body in enumerate(bodies):
        colour = _PAYLOAD if body == "payload" else _colour(i)
        label = f"at the {body}" + (f" (RMS {rms[body]:.3g} m/s)" if rms.get(body) is not None else "")
        ax_u.plot(v.t, np.linalg.norm(u[:, i], axis=1), color=colour, label=label, linewidth=0.9)
    ax_u.set_xlabel("time (s)")
    ax_u.set_ylabel("|u_w| (m/s)")
    ax_u.set_title(v.title(f"Orbital velocity ({spec.mission_depth_m:g} m below the surface at z = 0)"))
    for ax in (ax_s, ax_u):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small")
    _mark_faults((ax_u,), v)
    return fig


#: file name -> maker, in the order written; a maker that does not apply is skipped.
FIGURES = (("plane", plot_plane), ("position", plot_position), ("heading", plot_heading),
           ("wrench", plot_wrench), ("thrusters", plot_thrusters), ("payload", plot_payload), ("kf", plot_kf),
           ("link", plot_link), ("current", plot_current), ("waves", plot_waves), ("dashboard", plot_dashboard))


def _save(fig: Figure, path: Path, dpi: int) -> None:
    try:
        fig.savefig(path, dpi=dpi)
    finally:
        fig.clear()  # pyplot-free figures: clearing frees them; nothing global to close


def save_figures(result, out_dir, *, dpi: int = 120) -> list[Path]:
    """Write every figure that applies to the run into ``out_dir`` (created if missing).

    Returns
    -------
    list of Path
        The files written, in :data:`FIGURES` order.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in FIGURES:
        if name == "payload" and not result.geometry.payload:
            continue
        if name == "kf" and not result.scenario.estimation.enabled:
            continue
        if name == "link" and not (result.followers and knowledge.needed(result.scenario)):
            continue
        if name == "current" and getattr(result.scenario, "sea", None) is None:
            continue
        if name == "waves" and not has_waves(result.scenario):
            continue
        path = out / f"{name}.png"
        interrupt.check()  # a Ctrl-C under the CLI's handler (lfmujoco.interrupt) stops between figures
        _save(make(result), path, dpi)
        paths.append(path)
    return paths


def save_seed_figures(metrics: list[dict], out_dir, *, dpi: int = 120) -> Path:
    """``seeds.png``: distributions across the seeds of a Monte Carlo run."""
    path = Path(out_dir) / "seeds.png"
    _save(plot_seeds(metrics), path, dpi)
    return path
