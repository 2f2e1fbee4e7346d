"""Paper-style figures (Figs. 6-8) drawn from a run's logs, and nothing else.

Every curve is an array of a :class:`lfmujoco.loop.SimResult`; no figure holds a
constant of its own. Figures are :class:`matplotlib.figure.Figure` objects made
without pyplot, so no GUI backend is touched and nothing is kept in pyplot's
global figure list; they render with Agg when saved.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.loop import simulate
>>> from lfmujoco.plots import plot_plane, save_figures
>>> result = simulate(load_scenario("nominal").replace(duration=10.0), progress=False)
>>> fig = plot_plane(result)
>>> fig.axes[0].get_xlabel()
'x (m)'
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_plane", "plot_surge_sway", "plot_thrust", "plot_heading", "plot_kf", "save_figures"]

_REFERENCE_STYLE = dict(color="k", linestyle="--", linewidth=1.2)
_HULL_COLOURS = ("tab:red", "tab:blue", "tab:purple", "tab:cyan")
_PAYLOAD_COLOUR = "tab:orange"
#: Wrench rows plotted for the horizontal plane, with their legend labels.
_WRENCH_ROWS = ((0, "surge force (N)", "tab:blue"), (1, "sway force (N)", "tab:green"), (5, "yaw moment (N m)", "tab:red"))


def _check(result) -> None:
    for name in ("t", "hulls", "reference"):
        if not hasattr(result, name):
            raise TypeError(f"result must be a lfmujoco.loop.SimResult, got {type(result).__name__}")


def _title(result, what: str) -> str:
    sc = result.scenario
    label = f" [{sc.label}]" if getattr(sc, "label", "") else ""
    return f"{what}: {sc.name}{label}"


def _colour(i: int) -> str:
    return _HULL_COLOURS[i % len(_HULL_COLOURS)]


def plot_plane(result) -> Figure:
    """Fig. 6(a)/8(a): the horizontal plane, reference, hulls and payload, equal aspect."""
    _check(result)
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(result.reference[:, 0], result.reference[:, 1], label="reference", **_REFERENCE_STYLE)
    for i, (name, log) in enumerate(result.hulls.items()):
        ax.plot(log.eta[:, 0], log.eta[:, 1], color=_colour(i), label=name)
    if result.payload is not None:
        ax.plot(result.payload.position[:, 0], result.payload.position[:, 1], color=_PAYLOAD_COLOUR,
                linewidth=1.0, label="payload")
    lead = result.hulls[result.leader].eta
    ax.scatter(lead[:1, 0], lead[:1, 1], marker="o", color="k", zorder=3, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(result, "Horizontal plane"))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig


def plot_surge_sway(result) -> Figure:
    """Fig. 6(b, c)/8(b, c): x and y against time for the reference and every hull."""
    _check(result)
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for j, (ax, axis) in enumerate(zip(axes, ("x", "y"))):
        ax.plot(result.t, result.reference[:, j], label="reference", **_REFERENCE_STYLE)
        for i, (name, log) in enumerate(result.hulls.items()):
            ax.plot(result.t, log.eta[:, j], color=_colour(i), label=name)
        ax.set_ylabel(f"{axis} (m)")
        ax.set_title(_title(result, "Surge response" if axis == "x" else "Sway response"))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    axes[-1].set_xlabel("time (s)")
    return fig


def _saturation_spans(t: np.ndarray, saturated: np.ndarray, dt: float):
    """(start, stop) times of the control periods in which any thruster saturated."""
    any_sat = np.asarray(saturated).any(axis=1)
    edges = np.diff(np.concatenate([[False], any_sat, [False]]).astype(int))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(t[a], t[b - 1] + dt) for a, b in zip(starts, stops)]


def plot_thrust(result) -> Figure:
    """Fig. 6(d, e)/8(d, e): applied surge force, sway force and yaw moment, one axes per hull.

    The wrench is ``wrench_applied`` (after saturation), rows surge, sway and yaw.
    Shaded spans mark control periods with a saturated thruster; the dotted lines
    are the single-thruster limit (+-``thrust_limit``, N) for scale.
    """
    _check(result)
    n = len(result.hulls)
    fig = Figure(figsize=(7.0, 3.0 * n + 0.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    limit = result.thrust_limit
    for ax, (name, log) in zip(axes, result.hulls.items()):
        for row, label, colour in _WRENCH_ROWS:
            ax.plot(result.t, log.wrench_applied[:, row], color=colour, label=label)
        for k, (a, b) in enumerate(_saturation_spans(result.t, log.saturated, result.control_period)):
            ax.axvspan(a, b, color="0.85", zorder=0, label="thruster saturated" if k == 0 else None)
        ax.axhline(limit, color="0.4", linestyle=":", linewidth=1.0, label=f"single-thruster limit ±{limit:g} N")
        ax.axhline(-limit, color="0.4", linestyle=":", linewidth=1.0)
        ax.set_ylabel("force (N), moment (N m)")
        ax.set_title(_title(result, f"Thrust response of the {name}"))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    return fig


def plot_heading(result) -> Figure:
    """Fig. 8(f): heading psi of every hull against time, degrees (unwrapped)."""
    _check(result)
    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    for i, (name, log) in enumerate(result.hulls.items()):
        ax.plot(result.t, np.degrees(np.unwrap(log.eta[:, 2])), color=_colour(i), label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("heading ψ (deg)")
    ax.set_title(_title(result, "Heading angle response"))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig


def plot_kf(result) -> Figure:
    """Fig. 7: the leader's surge position, true, measured and Kalman-filter estimate.

    A second axes shows the surge velocity u, which is not measured: truth against
    the estimate. The thrust pulse, if the scenario has one, is shaded.

    Raises
    ------
    ValueError
        If the run had no estimation (``result.leader_estimate is None``).
    """
    _check(result)
    if result.leader_estimate is None or result.leader_measurement is None:
        raise ValueError(
            "result has no leader estimate: plot_kf needs a run with estimation enabled "
            "([estimation] enabled = true, e.g. the 'kf' or 'current' scenario)"
        )
    lead = result.hulls[result.leader]
    t = result.t
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_x, ax_u = fig.subplots(2, 1, sharex=True)
    sensors = getattr(result, "leader_sensors", ("x", "y", "psi"))
    if "x" in sensors:
        ax_x.plot(t, result.leader_measurement[:, sensors.index("x")], color="0.6", marker=".",
                  markersize=2.5, linestyle="none", label="measured")
    ax_x.plot(t, lead.eta[:, 0], color="k", label="true")
    ax_x.plot(t, result.leader_estimate[:, 0], color="tab:red", linestyle="--", label="KF estimate")
    ax_x.set_ylabel("x (m)")
    ax_x.set_title(_title(result, "Surge response of the leader"))
    ax_u.plot(t, lead.nu[:, 0], color="k", label="true")
    ax_u.plot(t, result.leader_estimate[:, 3], color="tab:red", linestyle="--", label="KF estimate")
    ax_u.set_ylabel("u (m/s)")
    ax_u.set_xlabel("time (s)")
    ax_u.set_title(_title(result, "Surge velocity of the leader (not measured)"))
    pulse = getattr(result.scenario, "pulse", None)
    for ax in (ax_x, ax_u):
        if pulse is not None:
            ax.axvspan(pulse.start, pulse.stop, color="0.9", zorder=0, label="thrust pulse")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    return fig


def save_figures(result, out_dir, *, dpi: int = 150) -> list[Path]:
    """Write plane.png, surge_sway.png, thrust.png, heading.png (and kf.png with an estimate).

    ``out_dir`` is created if missing. Each figure is saved and then cleared.

    Returns
    -------
    list of Path
        The files written, in that order.
    """
    _check(result)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers = [("plane", plot_plane), ("surge_sway", plot_surge_sway), ("thrust", plot_thrust),
              ("heading", plot_heading)]
    if result.leader_estimate is not None:
        makers.append(("kf", plot_kf))
    paths = []
    for name, make in makers:
        fig = make(result)
        path = out / f"{name}.png"
        try:
            fig.savefig(path, dpi=dpi)
        finally:
            fig.clear()  # pyplot-free figures: clearing frees them; nothing global to close
        paths.append(path)
    return paths
