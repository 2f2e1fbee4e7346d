"""Waypoint trajectory of 7th-order polynomial segments (paper Section 6).

The paper joins the waypoints of Table 5 with one seventh-order polynomial per
segment ("minimum snap", 50 s per segment, Section 7.1). Two forms are offered:

``continuity="rest"`` (default)
    Rest-to-rest: every segment starts and ends with zero velocity,
    acceleration and jerk, which fixes it in closed form,
    ``p(tau) = p_i + (p_{i+1} - p_i) (35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7)``,
    ``tau = (t - t_i) / T_i``. This form reproduces the paper's leader RMSE and
    thrust peaks (facts file, section 5).
``continuity="minsnap"``
    One piecewise 7th-order polynomial through all waypoints, at rest (zero
    velocity, acceleration, jerk) at the first and last waypoint, with
    derivatives 1 to 6 continuous at the interior waypoints. That is
    8 (n - 1) linear conditions on 8 (n - 1) coefficients, and it is the
    unconstrained minimum of the integrated squared snap for those waypoints
    and times (Mellinger & Kumar, 2011).

Every coordinate (including a heading column) is interpolated as given; unwrap
angles before passing them.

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

import math

import numpy as np

__all__ = ["WaypointTrajectory"]

_CONTINUITY = ("rest", "minsnap")
_ORDER = 7  # polynomial degree per segment
_NCOEF = _ORDER + 1
# Septic rest-to-rest blend s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7.
_SEPTIC = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])


def _falling(j: int, m: int) -> float:
    """j (j-1) ... (j-m+1): the factor d^m/dtau^m brings down from tau^j."""
    return float(math.perm(j, m)) if j >= m else 0.0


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
    coefficients : ndarray, shape (n - 1, 8, d)
        Coefficients of segment ``i`` in normalised time
        ``tau = (t - knot_times[i]) / segment_times[i]``, lowest order first:
        ``p(t) = sum_j coefficients[i, j] tau^j``.
    continuity : str
    """

    def __init__(self, waypoints, segment_times, *, continuity: str = "rest"):
        try:
            wp = np.array(waypoints, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"waypoints must be a 2-D array of real numbers, got {waypoints!r}") from None
        if wp.ndim != 2 or wp.shape[0] < 2 or wp.shape[1] < 1:
            raise ValueError(
                f"waypoints must have shape (n, d) with n >= 2 waypoints, got shape {wp.shape}"
            )
        if not np.all(np.isfinite(wp)):
            raise ValueError("waypoints must be finite")
        try:
            times = np.array(segment_times, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"segment_times must be real numbers, got {segment_times!r}") from None
        n = wp.shape[0]
        if times.ndim == 0 and n == 2:
            times = times.reshape(1)
        if times.shape != (n - 1,):
            raise ValueError(
                f"segment_times must have shape ({n - 1},) for {n} waypoints, got {times.shape}"
            )
        if not np.all(np.isfinite(times)) or np.any(times <= 0):
            raise ValueError(f"segment_times must be finite and > 0, got {times.tolist()}")
        if continuity not in _CONTINUITY:
            raise ValueError(f"continuity must be one of {_CONTINUITY}, got {continuity!r}")

        self.waypoints = wp
        self.segment_times = times
        self.knot_times = np.concatenate([[0.0], np.cumsum(times)])
        self.continuity = continuity
        if continuity == "rest":
            delta = np.diff(wp, axis=0)  # (n-1, d)
            self.coefficients = _SEPTIC[None, :, None] * delta[:, None, :]
            self.coefficients[:, 0, :] = wp[:-1]
        else:
            self.coefficients = self._solve_minsnap(wp, times)

    @property
    def duration(self) -> float:
        """Total duration, s."""
        return float(self.knot_times[-1])

    @staticmethod
    def _solve_minsnap(wp: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Solve the 8 (n - 1) conditions for the coefficients in normalised time."""
        n_seg = wp.shape[0] - 1
        size = _NCOEF * n_seg
        a = np.zeros((size, size))
        b = np.zeros((size, wp.shape[1]))
        row = 0

        def col(seg: int, j: int) -> int:
            return _NCOEF * seg + j

        for i in range(n_seg):  # positions at both ends of every segment
            a[row, col(i, 0)] = 1.0
            b[row] = wp[i]
            row += 1
            a[row, col(i, 0) : col(i, 0) + _NCOEF] = 1.0
            b[row] = wp[i + 1]
            row += 1
        for m in (1, 2, 3):  # rest at the first and last waypoint
            a[row, col(0, m)] = _falling(m, m)
            row += 1
            for j in range(m, _NCOEF):
                a[row, col(n_seg - 1, j)] = _falling(j, m)
            row += 1
        for i in range(n_seg - 1):  # derivatives 1..6 continuous at interior waypoints
            ratio = times[i] / times[i + 1]
            for m in range(1, _ORDER):
                # p_i^(m)(1) / T_i^m = p_{i+1}^(m)(0) / T_{i+1}^m, times T_i^m / m!
                for j in range(m, _NCOEF):
                    a[row, col(i, j)] = _falling(j, m) / math.factorial(m)
                a[row, col(i + 1, m)] = -(ratio**m)
                row += 1
        if row != size:  # pragma: no cover - the count is fixed by construction
            raise RuntimeError(f"minsnap system has {row} conditions for {size} unknowns")
        coef = np.linalg.solve(a, b)
        return coef.reshape(n_seg, _NCOEF, wp.shape[1])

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
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
            raise TypeError(f"order must be an integer, got {order!r}")
        if not 0 <= order <= _ORDER:
            raise ValueError(f"order must be between 0 and {_ORDER}, got {order}")
        try:
            tt = np.asarray(t, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"t must be a real number or an array of real numbers, got {t!r}") from None
        if not np.all(np.isfinite(tt)):
            raise ValueError("t must be finite")
        flat = tt.reshape(-1)
        seg = np.clip(np.searchsorted(self.knot_times, flat, side="right") - 1, 0, len(self.segment_times) - 1)
        big_t = self.segment_times[seg]
        tau = (flat - self.knot_times[seg]) / big_t
        coef = self.coefficients[seg]  # (N, 8, d)
        out = np.zeros((flat.size, self.waypoints.shape[1]))
        for j in range(_NCOEF - 1, order - 1, -1):  # Horner on d^m/dtau^m
            out = out * tau[:, None] + _falling(j, order) * coef[:, j, :]
        out /= big_t[:, None] ** order  # d/dt = (1/T) d/dtau
        before, after = flat < 0.0, flat > self.duration
        if order == 0:
            out[before] = self.waypoints[0]
            out[after] = self.waypoints[-1]
        else:
            out[before | after] = 0.0
        return out.reshape(tt.shape + (self.waypoints.shape[1],))

    def evaluate(self, t):
        """Position, velocity and acceleration at time ``t``.

        Parameters
        ----------
        t : float or array_like
            Time(s), s.

        Returns
        -------
        pos, vel, acc : ndarray
            Shape (d,) for scalar ``t``, else ``t.shape + (d,)`` (``(len(t), d)``
            for 1-D ``t``). Units: waypoint unit, per s, per s^2.
        """
        return self.derivative(t, 0), self.derivative(t, 1), self.derivative(t, 2)
