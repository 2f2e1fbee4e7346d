"""Discrete multi-axis PID controller, as used for the leader and the follower.

The paper (Section 3, Figure 3) applies one PID per axis to an error signal and
sends the output on as the desired thrust vector. It does not print the
discretisation; this module fixes it so that it reproduces the paper's numbers
(facts file, section 5):

- the integral is a running sum, ``I_k = I_{k-1} + e_k dt``;
- the derivative is a backward difference on the error,
  ``d_k = (e_k - e_{k-1}) / dt``;
- at the first step the previous error is zero by default (``first_step="zero"``),
  which gives the derivative kick ``Kd e_0 / dt``. With Table 6's follower surge
  gains, k = 1, dt = 0.1 s and both hulls at the origin this is the -445 N clue:
  ``5 * 4.24 + 10 * 4.24 / 0.1 = 445.2`` N (plus ``Ki e_0 dt = 1.27`` N from the
  running sum).

Two optional refinements, both off by default: a conditional clamp of the
integral (anti-windup) and a first-order low-pass on the derivative.

Examples
--------
>>> import numpy as np
>>> from lfmujoco.controllers.pid import PID
>>> pid = PID(kp=[5.0, 5.0, 5.0], ki=[3.0, 5.0, 0.0], kd=[10.0, 10.0, 1.0], dt=0.1)
>>> np.round(pid.step([-4.24, 0.0, 0.0]), 3)
array([-446.472,    0.   ,    0.   ])
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["PID"]

_FIRST_STEP_MODES = ("zero", "hold")


def _per_axis(value, name: str, *, positive: bool) -> np.ndarray:
    """Return ``value`` as a 1-D float array (a scalar gives length 1)."""
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be a real number or a sequence of real numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a real number or a sequence of real numbers, got {value!r}"
        ) from None
    if arr.ndim > 1 or arr.size == 0:
        raise ValueError(f"{name} must be a scalar or a non-empty 1-D sequence, got shape {arr.shape}")
    arr = np.atleast_1d(arr).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0 on every axis, got {arr.tolist()}")
    if not positive and np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0 on every axis, got {arr.tolist()}")
    return arr


def _positive_scalar(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value}")
    return value


class PID:
    """Per-axis discrete PID, ``u = Kp e + Ki I + Kd d``.

    Parameters
    ----------
    kp, ki, kd : float or sequence of float
        Proportional, integral and derivative gains, >= 0. Scalars and per-axis
        sequences broadcast to one axis count ``n`` (the length of the vector
        gains, or 1). Units are those of the output per unit error (for example
        N/m, N/(m s), N s/m for a position loop with force output).
    dt : float
        Control period, s, > 0. The integral and the derivative use it.
    first_step : {"zero", "hold"}, optional
        Previous error used by the derivative at the first step after
        :meth:`reset`. ``"zero"`` (default, the paper's behaviour) takes
        ``e_{-1} = 0``, so the first output carries the kick ``Kd e_0 / dt``.
        ``"hold"`` takes ``e_{-1} = e_0``: no kick.
    integral_limit : float or sequence of float, optional
        Anti-windup bound on the integral term, > 0, in output units. On every
        axis with ``Ki > 0`` the running sum is clamped so that
        ``|Ki I| <= integral_limit``. ``None`` (default) leaves it unbounded.
    derivative_filter_tau : float, optional
        Time constant of a first-order low-pass on the derivative, s, > 0.
        ``None`` (default) uses the raw backward difference.
    angle_axes : sequence of int, optional
        Axes whose error is an angle wrapped to (-pi, pi] (a heading error): their
        backward difference is wrapped too, so crossing +-pi gives no 2 pi / dt spike.

    Attributes
    ----------
    n : int
        Number of axes.
    kp, ki, kd : ndarray, shape (n,)
        Gains.
    integral : ndarray, shape (n,)
        Running sum ``I_k`` of ``e dt`` (error unit times s).
    derivative : ndarray, shape (n,)
        Derivative ``d_k`` used at the last step (filtered if a filter is set).
    previous_error : ndarray, shape (n,) or None
        Error of the last step; ``None`` until the first step after a reset.
    last_output : ndarray, shape (n,) or None
        Output of the last step; ``None`` until the first step after a reset.
    steps : int
        Steps taken since the last reset.

    Notes
    -----
    The derivative filter is ``tau d_f' + d_f = d`` discretised with the
    backward-Euler rule, ``d_f,k = d_f,k-1 + a (d_k - d_f,k-1)`` with
    ``a = dt / (tau + dt)``; it starts from zero after a reset.
    """

    def __init__(
        self,
        kp,
        ki,
        kd,
        dt,
        *,
        first_step: str = "zero",
        integral_limit=None,
        derivative_filter_tau=None,
        angle_axes=(),
    ):
        gains = {
            "kp": _per_axis(kp, "kp", positive=False),
            "ki": _per_axis(ki, "ki", positive=False),
            "kd": _per_axis(kd, "kd", positive=False),
        }
        if integral_limit is not None:
            gains["integral_limit"] = _per_axis(integral_limit, "integral_limit", positive=True)
        n = max(arr.size for arr in gains.values())
        for name, arr in gains.items():
            if arr.size not in (1, n):
                raise ValueError(
                    f"{name} has {arr.size} entries but other arguments have {n}; "
                    f"give a scalar or {n} entries"
                )
            gains[name] = np.broadcast_to(arr, (n,)).copy()
        self.n = int(n)
        self.kp = gains["kp"]
        self.ki = gains["ki"]
        self.kd = gains["kd"]
        self.integral_limit = gains.get("integral_limit")
        self.dt = _positive_scalar(dt, "dt")
        if first_step not in _FIRST_STEP_MODES:
            raise ValueError(f"first_step must be one of {_FIRST_STEP_MODES}, got {first_step!r}")
        self.first_step = first_step
        self.derivative_filter_tau = (
            None
            if derivative_filter_tau is None
            else _positive_scalar(derivative_filter_tau, "derivative_filter_tau")
        )
        axes = tuple(int(a) for a in angle_axes)
        if any(a < 0 or a >= self.n for a in axes):
            raise ValueError(f"angle_axes must index the {self.n} axes, got {list(axes)}")
        self.angle_axes = axes
        self.reset()

    def reset(self) -> None:
        """Clear the integral, the derivative filter and the error history."""
        self.integral = np.zeros(self.n)
        self.derivative = np.zeros(self.n)
        self.previous_error = None
        self.last_output = None
        self.steps = 0

    def step(self, error, error_rate=None) -> np.ndarray:
        """Advance one control period and return the output.

        Parameters
        ----------
        error : float or array_like, shape (n,)
            Error ``e_k`` (reference minus measurement). A scalar is accepted
            when ``n == 1``.
        error_rate : array_like, shape (n,), optional
            A measured or estimated rate of the error (e.g. from a Kalman
            filter's velocity states). When given it replaces the backward
            difference in the derivative term (the filter, if any, still applies).

        Returns
        -------
        ndarray, shape (n,)
            ``Kp e_k + Ki I_k + Kd d_k``, in the output unit of the gains.
        """
        e = np.asarray(error, dtype=float)
        if e.ndim == 0 and self.n == 1:
            e = e.reshape(1)
        if e.shape != (self.n,):
            raise ValueError(f"error must have shape ({self.n},), got {e.shape}")
        if not np.all(np.isfinite(e)):
            raise ValueError(f"error must be finite, got {e.tolist()}")

        if self.previous_error is None:
            e_prev = np.zeros(self.n) if self.first_step == "zero" else e
        else:
            e_prev = self.previous_error

        integral = self.integral + e * self.dt  # I_k = I_{k-1} + e_k dt
        if self.integral_limit is not None:
            # Conditional clamp: keep |Ki I| <= limit on axes that integrate.
            active = self.ki > 0
            bound = np.full(self.n, np.inf)
            bound[active] = self.integral_limit[active] / self.ki[active]
            integral = np.clip(integral, -bound, bound)

        if error_rate is None:
            step = e - e_prev
            if self.angle_axes:
                # A wrapped angle error jumps by 2 pi when it crosses +-pi; its change does not.
                idx = list(self.angle_axes)
                step[idx] = (step[idx] + math.pi) % (2 * math.pi) - math.pi
            raw = step / self.dt  # backward difference on the error
        else:
            raw = np.asarray(error_rate, dtype=float).reshape(self.n)
            if not np.all(np.isfinite(raw)):
                raise ValueError(f"error_rate must be finite, got {raw.tolist()}")
        if self.derivative_filter_tau is None:
            derivative = raw
        else:
            a = self.dt / (self.derivative_filter_tau + self.dt)
            derivative = self.derivative + a * (raw - self.derivative)

        output = self.kp * e + self.ki * integral + self.kd * derivative
        self.integral = integral
        self.derivative = derivative
        self.previous_error = e.copy()
        self.last_output = output.copy()
        self.steps += 1
        return output
