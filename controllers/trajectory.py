"""Waypoint trajectory of 7th-order polynomial segments (paper Section 6), on scipy.interpolate.

The paper joins the waypoints of Table 5 with one seventh-order polynomial per
segment ("minimum snap", 50 s per segment, Section 7.1). Two forms are offered:

``continuity="rest"`` (default)
    Rest-to-rest: every segment starts and ends with zero velocity, acceleration
    and jerk, which fixes it: ``p(tau) = p_i + (p_{i+1} - p_i) (35 tau^4 - 84 tau^5
    + 70 tau^6 - 20 tau^7)``, ``tau = (t - t_i) / T_i``. Built as
    ``scipy.interpolate.BPoly.from_derivatives`` with the position and three zero
    derivatives at every waypoint. This form reproduces the paper's leader RMSE and
    thrust peaks (docs/reproduction.md).
``continuity="minsnap"``
    One piecewise 7th-order polynomial through all waypoints, at rest (zero
    velocity, acceleration, jerk) at the first and last waypoint, with
    derivatives 1 to 6 continuous at the interior waypoints: the degree-7
    interpolating spline ``scipy.interpolate.make_interp_spline(k=7)`` with those
    end conditions. It is the unconstrained minimum of the integrated squared snap
    for those waypoints and times (Mellinger & Kumar, 2011).

Every coordinate (including a heading column) is interpolated as given; unwrap
angles before passing them.

:class:`ReferencePath` is the leader's reference of a batch of runs, each from its
scenario's ``trajectory`` section, evaluated a chunk of control periods at a time.

Examples
--------
>>> import numpy as np
>>> from lfmujoco.controllers.trajectory import WaypointTrajectory
>>> wp = [[0, 0, 0], [15, 7, 0], [15, 25, 0], [20, 35, 0]]  # Table 5: x, y (m), psi (rad)
>>> traj = WaypointTrajectory(wp, [50.0, 50.0, 50.0])
>>> pos, vel, acc = traj.evaluate(25.0)
>>> pos
array([7.5, 3.5, 0. ])
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BPoly, PPoly, make_interp_spline

from lfmujoco import validation

__all__ = ["WaypointTrajectory", "ReferencePath"]

_CONTINUITY = ("rest", "minsnap")
_ORDER = 7  # polynomial degree per segment


class WaypointTrajectory:
    """Piecewise 7th-order polynomial trajectory through waypoints.

    Parameters
    ----------
    waypoints : array_like, shape (n, d)
        Waypoints, n >= 2, in the caller's units (m, rad, ...).
    segment_times : array_like, shape (n - 1,)
        Duration of each segment, s, all > 0.
    continuity : {"rest", "minsnap"}, optional
        Form of the trajectory, see the module docstring. Default ``"rest"``.

    Attributes
    ----------
    waypoints : ndarray, shape (n, d)
    segment_times : ndarray, shape (n - 1,)
        s.
    knot_times : ndarray, shape (n,)
        Time at each waypoint, s, starting at 0.
    polynomial : scipy.interpolate.PPoly
        The trajectory as scipy's piecewise polynomial in t.
    continuity : str
    """

    def __init__(self, waypoints, segment_times, *, continuity: str = "rest"):
        wp = validation.array(waypoints, "waypoints")
        if wp.ndim != 2 or wp.shape[0] < 2 or wp.shape[1] < 1:
            raise ValueError(f"waypoints must have shape (n, d) with n >= 2 waypoints, got shape {wp.shape}")
        n = wp.shape[0]
        times = validation.array(segment_times, "segment_times")
        if times.ndim == 0 and n == 2:
            times = times.reshape(1)
        if times.shape != (n - 1,):
            raise ValueError(f"segment_times must have shape ({n - 1},) for {n} waypoints, got {times.shape}")
        if np.any(times <= 0):
            raise ValueError(f"segment_times must be finite and > 0, got {times.tolist()}")
        self.continuity = validation.choice(continuity, "continuity", _CONTINUITY)
        self.waypoints = wp
        self.segment_times = times
        self.knot_times = np.concatenate([[0.0], np.cumsum(times)])
        zero = np.zeros(wp.shape[1])
        if continuity == "rest":
            # position and zero velocity, acceleration, jerk at every waypoint: degree 7
            ends = np.array([[p, zero, zero, zero] for p in wp])
            self.polynomial = PPoly.from_bernstein_basis(BPoly.from_derivatives(self.knot_times, ends, orders=_ORDER))
        else:
            at_rest = [(1, zero), (2, zero), (3, zero)]
            spline = make_interp_spline(self.knot_times, wp, k=_ORDER, bc_type=(at_rest, at_rest))
            # PPoly.from_spline takes one coordinate at a time
            parts = [PPoly.from_spline((spline.t, spline.c[:, j], _ORDER)) for j in range(wp.shape[1])]
            x = parts[0].x
            real = np.diff(x) > 0  # the spline's repeated end knots give empty pieces
            c = np.stack([p.c[:, real] for p in parts], axis=-1)
            self.polynomial = PPoly(c, np.append(x[:-1][real], x[-1]))
        self._derivatives = {0: self.polynomial}

    @property
    def duration(self) -> float:
        """Total duration, s."""
        return float(self.knot_times[-1])

    @property
    def coefficients(self) -> np.ndarray:
        """(n - 1, 8, d): segment ``i`` in normalised time ``tau = (t - t_i) / T_i``,
        lowest order first, ``p(t) = sum_j coefficients[i, j] tau^j``."""
        c = self.polynomial.c  # (8, pieces, d), highest power of (t - t_i) first
        n_seg = len(self.segment_times)
        k = c.shape[0] - 1
        out = np.empty((n_seg, k + 1, c.shape[2]))
        for j in range(k + 1):  # coefficient of tau^j: c[k - j] T^j
            out[:, j, :] = c[k - j, :n_seg] * self.segment_times[:, None] ** j
        return out

    def derivative(self, t, order: int) -> np.ndarray:
        """Derivative of the trajectory with respect to time.

        Parameters
        ----------
        t : float or array_like
            Time(s), s.
        order : int
            Derivative order, 0 (position) to 7.

        Returns
        -------
        ndarray, shape (d,) for scalar ``t``, else ``t.shape + (d,)``
            Unit of the waypoints per s^order. Before 0 the first waypoint is
            held and after :attr:`duration` the last, with zero derivatives.
        """
        order = validation.integer(order, "order")
        if not 0 <= order <= _ORDER:
            raise ValueError(f"order must be between 0 and {_ORDER}, got {order}")
        if isinstance(t, (str, bytes)):
            raise TypeError(f"t must be a real number or an array of real numbers, got {t!r}")
        tt = validation.array(t, "t")
        poly = self._derivatives.get(order)
        if poly is None:
            poly = self._derivatives[order] = self.polynomial.derivative(order)
        inside = np.clip(tt, 0.0, self.duration)
        out = poly(inside)
        if order > 0:
            out = np.where(((tt < 0.0) | (tt > self.duration))[..., None], 0.0, out)
        return out

    def evaluate(self, t):
        """Position, velocity and acceleration at time ``t``.

        Returns
        -------
        pos, vel, acc : ndarray
            Shape (d,) for scalar ``t``, else ``t.shape + (d,)``. Units: waypoint
            unit, per s, per s^2.
        """
        return self.derivative(t, 0), self.derivative(t, 1), self.derivative(t, 2)


class ReferencePath:
    """The leader's reference path, evaluated a chunk of periods at a time for every run.

    ``at(k)`` gives every run's reference pose and velocity at period ``k``, ``(n_runs, 3)``
    each; ``at_each(ks)`` each run's at its own period (runs restarted at other times).
    The loop, the video and the viewer all draw the reference from it.

    Parameters
    ----------
    scenarios : sequence of Scenario
        One per run; each one's ``trajectory`` section: a ``goal`` (a fixed pose) or
        ``waypoints`` and ``segment_times`` (a :class:`WaypointTrajectory`).
    dt : float
        s per period.
    chunk : int
        Periods evaluated at a time.
    """

    def __init__(self, scenarios, dt, chunk=512):
        self.dt, self.chunk = dt, chunk
        self.trajs = []
        made = {}  # runs with the same path (seeds of one scenario) share one trajectory
        for sc in scenarios:
            tr = sc.trajectory
            if tr.goal is not None:
                self.trajs.append(np.array(tr.goal, dtype=float))
                continue
            wp, times = np.array(tr.waypoints, dtype=float), np.array(tr.segment_times, dtype=float)
            key = (wp.shape, wp.tobytes(), times.tobytes(), tr.continuity)  # the same bits
            if key not in made:
                made[key] = WaypointTrajectory(wp, times, continuity=tr.continuity)
            self.trajs.append(made[key])
        self.start = -1
        self.pos = self.vel = None

    def at(self, k: int):
        if self.pos is None or not self.start <= k < self.start + self.chunk:
            self.start = k
            t = (k + np.arange(self.chunk)) * self.dt
            pos, vel, done = [], [], {}
            for tr in self.trajs:
                if isinstance(tr, np.ndarray):
                    pos.append(np.broadcast_to(tr, (self.chunk, 3)))
                    vel.append(np.zeros((self.chunk, 3)))
                else:  # a shared trajectory is evaluated once
                    if id(tr) not in done:
                        done[id(tr)] = tr.derivative(t, 0), tr.derivative(t, 1)
                    pos.append(done[id(tr)][0])
                    vel.append(done[id(tr)][1])
            self.pos, self.vel = np.stack(pos), np.stack(vel)  # (n_runs, chunk, 3)
        i = k - self.start
        return self.pos[:, i], self.vel[:, i]

    def at_each(self, ks: np.ndarray):
        """Each run's reference at its own step ``ks[r]`` (runs reset at other times)."""
        pos, vel = np.empty((len(self.trajs), 3)), np.zeros((len(self.trajs), 3))
        for r, (tr, k) in enumerate(zip(self.trajs, ks)):
            if isinstance(tr, np.ndarray):
                pos[r] = tr
            else:
                pos[r], vel[r] = tr.derivative(k * self.dt, 0), tr.derivative(k * self.dt, 1)
        return pos, vel
