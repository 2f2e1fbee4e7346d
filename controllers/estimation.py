"""State estimation for the leader HAUV: linear model, controllability and observability,
Kalman filter, smoothing.

The paper (Section 2.4, eq. (17)-(21)) linearises the planar Minerva model about
zero heading::

    x_dot = A x + B u + w(t)        (17)
    y     = C x + v(t)              (18)

with state ``x = (x, y, psi, u, v, r)`` (m, m, rad, m/s, m/s, rad/s), input ``u``
the applied body wrench (surge N, sway N, yaw N m) and, with pose-only sensing,
``C = [I3 0]`` (eq. (21)). Section 7.2 checks controllability and observability
and then designs a Kalman filter "based on the LQE" to estimate the full state.

Interpretation of Table 8
-------------------------
Table 8 gives, for w(t), "Position rand(0,2), Orientation rand(0,2), Covariance
0.1" and, for v(t), "Position rand(0,1), Covariance 1". The paper's notation
(Vd, Vn, uDist, uNoise, Kf from LQE, a 100 N test pulse) follows S. Brunton's
"Control Bootcamp" LQE example, ``Kf = lqe(A, Vd, C, Vd, Vn)``. This project
reads it as follows:

* ``process_psd`` (default 0.1) is V_d, the continuous-time process-noise
  spectral density of w(t), one value per state, used to *design* the filter.
  Units: (state unit)^2 / s, e.g. m^2/s for x, y.
* ``measurement_cov`` (default 1.0) is V_n, the covariance of one sampled pose
  measurement: m^2 for x and y and, as the same design value, rad^2 for psi.
  This agrees with v(t) position "rand(0,1)" read as zero-mean Gaussian with
  std 1 m.
* The disturbance and noise actually *simulated* are separate scenario
  parameters; :class:`lfmujoco.controllers.noise.NoiseBank` draws them from their
  standard deviations.

Discretisation
--------------
The filter runs at the control period ``dt``. (A, B) are discretised by
zero-order hold (the matrix exponential of python-control's ``ss(...).sample(dt, "zoh")``), and the process
noise by Van Loan's method (filterpy's ``van_loan_discretization``),
``Qd = int_0^dt e^{A s} V_d e^{A' s} ds``. ``R_d = V_n`` unchanged, because V_n
is already a per-sample covariance. The steady-state gain comes from the
discrete algebraic Riccati equation; the continuous ``control.lqe`` gain is
kept for reference (see ``docs/estimation.md``).

Batches
-------
The filter's estimate may hold many runs at once, ``(..., 6)``. Its covariance and
gain do not depend on the data, so one recursion serves them all; the state update
follows filterpy's ``KalmanFilter`` equation for equation (a test checks that each
run equals a filterpy filter of its own).

Filters on the followers
------------------------
Only the leader is estimated so far. The followers' filters go here too, beside
:class:`LeaderKalmanFilter` and on the same :func:`linear_model`, checks and
:func:`discretise`: each follower's own KF of itself, and a filter of the hull it
follows (from what that hull tells it), batched the same way, ``(n_runs, ...)``.

Examples
--------
>>> import numpy as np
>>> from lfmujoco.controllers.estimation import LeaderKalmanFilter
>>> kf = LeaderKalmanFilter((753.0, 762.0, 107.31), (29.0, 41.0, 45.0), dt=0.1)
>>> x_hat = kf.step(z=np.zeros(3), u=np.zeros(3))
>>> x_hat.shape
(6,)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from lfmujoco import validation
from lfmujoco.kinematics import mat_vec, wrap_angle

__all__ = [
    "STATE_NAMES",
    "INPUT_NAMES",
    "POSE_ONLY",
    "NotControllableError",
    "NotObservableError",
    "linear_model",
    "check_controllable",
    "check_observable",
    "discretise",
    "continuous_lqe_gain",
    "steady_state_kalman",
    "LeaderKalmanFilter",
    "MovingAverage",
    "controllability",
    "observability",
    "zoh",
]

# State order of eq. (19): positions in the earth frame, then body velocities.
STATE_NAMES = ("x", "y", "psi", "u", "v", "r")
# Input order of eq. (20): body wrench.
INPUT_NAMES = ("surge force X", "sway force Y", "yaw moment N")
_PSI = 2  # index of the heading in the state

# eq. (21): pose-only sensing, y = (x, y, psi).
POSE_ONLY = np.hstack([np.eye(3), np.zeros((3, 3))])
POSE_ONLY.setflags(write=False)


class NotControllableError(ValueError):
    """The pair (A, B) is not controllable."""


class NotObservableError(ValueError):
    """The pair (A, C) is not observable."""


# --------------------------------------------------------------------------- helpers


_wrap = wrap_angle


def _matrix(value, name: str, shape: tuple[int, int] | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix, got shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _square(value, name: str) -> np.ndarray:
    arr = _matrix(value, name)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be square, got shape {arr.shape}")
    return arr


def _covariance(value, n: int, name: str, *, strict: bool) -> np.ndarray:
    """Turn a scalar, an (n,) vector of per-component values or an (n, n) matrix
    into a symmetric covariance; ``strict`` demands positive definite."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 or arr.shape == (n,):
        diag = np.broadcast_to(arr, (n,))
        if not np.all(np.isfinite(diag)):
            raise ValueError(f"{name} must be finite, got {diag.tolist()}")
        if strict and np.any(diag <= 0):
            raise ValueError(f"{name} must be > 0 in every component, got {diag.tolist()}")
        if not strict and np.any(diag < 0):
            raise ValueError(f"{name} must be >= 0 in every component, got {diag.tolist()}")
        return np.diag(diag)
    if arr.shape == (n, n):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
        if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(arr).max())):
            raise ValueError(f"{name} must be symmetric")
        eig = np.linalg.eigvalsh(arr)
        tol = 1e-12 * max(1.0, np.abs(eig).max())
        if strict and eig.min() <= 0:
            raise ValueError(f"{name} must be positive definite, smallest eigenvalue {eig.min():g}")
        if not strict and eig.min() < -tol:
            raise ValueError(f"{name} must be positive semidefinite, smallest eigenvalue {eig.min():g}")
        return 0.5 * (arr + arr.T)
    raise ValueError(f"{name} must be a scalar, shape ({n},) or ({n}, {n}), got shape {arr.shape}")


def _positive_scalar(value, name: str) -> float:
    return validation.positive(value, name)


def _names(n: int) -> tuple[str, ...]:
    return STATE_NAMES if n == len(STATE_NAMES) else tuple(f"x[{i}]" for i in range(n))


def _describe_row(row: np.ndarray, names: Sequence[str]) -> str:
    """Readable linear combination, e.g. 'x' or '0.5*x + u'."""
    terms = []
    for coeff, nm in zip(row, names):
        if coeff == 0:
            continue
        terms.append(nm if coeff == 1 else f"{coeff:g}*{nm}")
    return " + ".join(terms) if terms else "0"


def _involved(basis: np.ndarray, names: Sequence[str]) -> list[str]:
    """States with a non-negligible component in the columns of ``basis``."""
    if basis.size == 0:
        return []
    weight = np.linalg.norm(basis, axis=1)
    return [nm for nm, w in zip(names, weight) if w > 1e-8]


# --------------------------------------------------------------------------- model


def linear_model(mass, linear_damping) -> tuple[np.ndarray, np.ndarray]:
    """Planar linear model of eq. (19)-(20), linearised about psi = 0.

    Parameters
    ----------
    mass : array_like, shape (3,) or (3, 3)
        Planar mass matrix M = M_RB + M_A in surge, sway, yaw (kg, kg, kg m^2);
        a (3,) vector is its diagonal, e.g. ``(753, 762, 107.31)`` for Minerva.
    linear_damping : array_like, shape (3,) or (3, 3)
        Linear damping D_L (N s/m, N s/m, N m s/rad); a (3,) vector is its
        diagonal, e.g. ``(29, 41, 45)``.

    Returns
    -------
    A : ndarray, shape (6, 6)
        ``[[0, I3], [0, -M^-1 D_L]]`` (eq. (19); the paper's ``-N_r/(I_z+N_r)``
        is read as ``-N_r/(I_z+N_rdot)``).
    B : ndarray, shape (6, 3)
        ``[[0], [M^-1]]`` (eq. (20)), per unit N, N, N m.

    Raises
    ------
    ValueError
        If ``mass`` is not symmetric positive definite or ``linear_damping``
        is negative or not finite.

    Examples
    --------
    >>> A, B = linear_model((753.0, 762.0, 107.31), (29.0, 41.0, 45.0))
    >>> round(float(A[3, 3]), 5), round(float(B[3, 0]), 7)
    (-0.03851, 0.001328)
    """
    m = np.asarray(mass, dtype=float)
    if m.shape == (3,):
        if not np.all(np.isfinite(m)) or np.any(m <= 0):
            raise ValueError(f"mass must be finite and > 0, got {m.tolist()}")
        m = np.diag(m)
    else:
        m = _covariance(m, 3, "mass", strict=True)
    d = np.asarray(linear_damping, dtype=float)
    if d.shape == (3,):
        if not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ValueError(f"linear_damping must be finite and >= 0, got {d.tolist()}")
        d = np.diag(d)
    elif d.shape != (3, 3) or not np.all(np.isfinite(d)):
        raise ValueError(f"linear_damping must be finite with shape (3,) or (3, 3), got shape {d.shape}")
    m_inv = np.linalg.inv(m)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)  # eta_dot = nu at psi = 0 (eq. (1)-(2) linearised)
    A[3:, 3:] = -m_inv @ d  # nu_dot = -M^-1 D_L nu (eq. (19))
    B = np.zeros((6, 3))
    B[3:, :] = m_inv  # nu_dot += M^-1 tau (eq. (20))
    return A, B


def check_controllable(A, B) -> int:
    """Rank test of the controllability matrix ``[B, AB, ..., A^(n-1) B]``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix; columns ordered as :data:`INPUT_NAMES` when m = 3.

    Returns
    -------
    int
        The rank, equal to n.

    Raises
    ------
    NotControllableError
        If the rank is below n; the message names the uncontrollable states
        and any all-zero input columns.
    """
    A = _square(A, "A")
    n = A.shape[0]
    B = _matrix(B, "B")
    if B.shape[0] != n:
        raise ValueError(f"B must have {n} rows to match A, got shape {B.shape}")
    wc = controllability(A, B)
    rank = int(np.linalg.matrix_rank(wc))
    if rank < n:
        names = _names(n)
        u, _, _ = np.linalg.svd(wc)
        lost = _involved(u[:, rank:], names)  # left null space of Wc
        inputs = INPUT_NAMES if B.shape[1] == len(INPUT_NAMES) else tuple(f"u[{j}]" for j in range(B.shape[1]))
        dead = [inputs[j] for j in range(B.shape[1]) if not np.any(B[:, j])]
        extra = f"; input columns {dead} of B are zero" if dead else ""
        raise NotControllableError(
            f"input matrix B leaves the state uncontrollable: rank {rank} of {n}; "
            f"the uncontrollable directions involve states {lost}{extra}"
        )
    return rank


def check_observable(A, C) -> int:
    """Rank test of the observability matrix ``[C; CA; ...; C A^(n-1)]``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    C : array_like, shape (p, n)
        Sensor matrix, e.g. :data:`POSE_ONLY`.

    Returns
    -------
    int
        The rank, equal to n.

    Raises
    ------
    NotObservableError
        If the rank is below n; the message lists what each row of C measures
        and which states are unobservable.
    """
    A = _square(A, "A")
    n = A.shape[0]
    C = _matrix(C, "C")
    if C.shape[1] != n:
        raise ValueError(f"C must have {n} columns to match A, got shape {C.shape}")
    wo = observability(A, C)
    rank = int(np.linalg.matrix_rank(wo))
    if rank < n:
        names = _names(n)
        _, _, vt = np.linalg.svd(wo)
        lost = _involved(vt[rank:].T, names)  # null space of Wo
        rows = [_describe_row(row, names) for row in C]
        raise NotObservableError(
            f"sensor matrix C with rows {rows} leaves the state unobservable: "
            f"rank {rank} of {n}; the unobservable directions involve states {lost}"
        )
    return rank


def discretise(A, B, process_psd, dt) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold (A, B) and Van Loan process noise at period ``dt``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Continuous state matrix (1/s).
    B : array_like, shape (n, m)
        Continuous input matrix.
    process_psd : float or array_like, shape (n,) or (n, n)
        Continuous process-noise spectral density V_d, (state unit)^2/s;
        a scalar or vector is the diagonal. Must be finite and >= 0.
    dt : float
        Sample period (s), > 0.

    Returns
    -------
    Ad : ndarray, shape (n, n)
        ``e^{A dt}``.
    Bd : ndarray, shape (n, m)
        ``int_0^dt e^{A s} ds B`` (input held over the period).
    Qd : ndarray, shape (n, n)
        ``int_0^dt e^{A s} V_d e^{A' s} ds``, symmetric.
    """
    A = _square(A, "A")
    n = A.shape[0]
    B = _matrix(B, "B")
    if B.shape[0] != n:
        raise ValueError(f"B must have {n} rows to match A, got shape {B.shape}")
    q = _covariance(process_psd, n, "process_psd", strict=False)
    dt = _positive_scalar(dt, "dt")
    # ZOH: expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]], as scipy.signal.cont2discrete builds it
    Ad, Bd = zoh(A, B, dt)
    # Van Loan: x' = A x + G w with unit white w and G G' = V_d
    eig, vec = np.linalg.eigh(q)
    G = vec * np.sqrt(np.clip(eig, 0.0, None))
    from filterpy.common import van_loan_discretization  # filterpy imports scipy.stats (0.4 s): only with a KF

    _, Qd = van_loan_discretization(A, G, dt)
    return Ad, Bd, 0.5 * (Qd + Qd.T)


def controllability(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The controllability matrix ``[B, A B, ..., A^(n-1) B]``, built as ``control.ctrb``
    builds it."""
    n, m = A.shape[0], B.shape[1]
    out = np.zeros((n, n * m))
    out[:, :m] = B
    for k in range(1, n):
        out[:, k * m:(k + 1) * m] = A @ out[:, (k - 1) * m:k * m]
    return out


def observability(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The observability matrix ``[C; C A; ...; C A^(n-1)]``, built as ``control.obsv`` builds it."""
    n, p = A.shape[0], C.shape[0]
    out = np.zeros((n * p, n))
    out[:p] = C
    for k in range(1, n):
        out[k * p:(k + 1) * p] = out[(k - 1) * p:k * p] @ A
    return out


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold sampling of (A, B): the same matrix exponential, term for term, as
    ``scipy.signal.cont2discrete(..., method="zoh")`` (which ``control.StateSpace.sample``
    calls), without importing either package at start-up."""
    n, m = A.shape[0], B.shape[1]
    em = np.vstack((np.hstack((A, B)), np.hstack((np.zeros((m, n)), np.zeros((m, m))))))
    ms = scipy.linalg.expm(dt * em)[:n, :]
    return ms[:, :n], ms[:, n:]


def continuous_lqe_gain(A, C, process_psd, measurement_cov) -> tuple[np.ndarray, np.ndarray]:
    """Continuous steady-state Kalman-Bucy gain via ``control.lqe`` (reference only).

    This is Brunton's ``Kf = lqe(A, Vd, C, Vd, Vn)``: the disturbance enters
    every state (G = I) and ``measurement_cov`` is used as the measurement
    spectral density. The filter that runs is the discrete one,
    :func:`steady_state_kalman`.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Continuous state matrix (1/s).
    C : array_like, shape (p, n)
        Sensor matrix.
    process_psd : float or array_like, shape (n,) or (n, n)
        V_d, (state unit)^2/s, >= 0.
    measurement_cov : float or array_like, shape (p,) or (p, p)
        V_n, > 0.

    Returns
    -------
    L : ndarray, shape (n, p)
        Observer gain (1/s), ``x_hat_dot = A x_hat + B u + L (y - C x_hat)``.
    P : ndarray, shape (n, n)
        Stabilising solution of ``A P + P A' - P C' V_n^-1 C P + V_d = 0``.
    """
    A = _square(A, "A")
    n = A.shape[0]
    C = _matrix(C, "C")
    if C.shape[1] != n:
        raise ValueError(f"C must have {n} columns to match A, got shape {C.shape}")
    q = _covariance(process_psd, n, "process_psd", strict=False)
    r = _covariance(measurement_cov, C.shape[0], "measurement_cov", strict=True)
    import control  # python-control takes seconds to import: only where it is used

    L, P, _ = control.lqe(A, np.eye(n), C, q, r)  # L = P C' V_n^-1
    return np.asarray(L), np.asarray(P)


def steady_state_kalman(Ad, C, Qd, Rd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steady-state discrete Kalman gain from the discrete algebraic Riccati equation.

    Parameters
    ----------
    Ad : array_like, shape (n, n)
        Discrete state-transition matrix.
    C : array_like, shape (p, n)
        Sensor matrix.
    Qd : array_like, shape (n, n)
        Per-step process-noise covariance, symmetric >= 0.
    Rd : array_like, shape (p, p)
        Per-sample measurement-noise covariance, symmetric > 0.

    Returns
    -------
    K : ndarray, shape (n, p)
        ``P_prior C' (C P_prior C' + Rd)^-1``.
    P_prior : ndarray, shape (n, n)
        Predicted covariance, fixed point of ``P = Ad (P - P C' S^-1 C P) Ad' + Qd``.
    P_posterior : ndarray, shape (n, n)
        Updated covariance ``(I - K C) P_prior``.
    """
    Ad = _square(Ad, "Ad")
    n = Ad.shape[0]
    C = _matrix(C, "C")
    if C.shape[1] != n:
        raise ValueError(f"C must have {n} columns to match Ad, got shape {C.shape}")
    Qd = _covariance(Qd, n, "Qd", strict=False)
    Rd = _covariance(Rd, C.shape[0], "Rd", strict=True)
    # filter DARE is the control DARE of the dual pair (Ad', C')
    P_prior = scipy.linalg.solve_discrete_are(Ad.T, C.T, Qd, Rd)
    P_prior = 0.5 * (P_prior + P_prior.T)
    S = C @ P_prior @ C.T + Rd  # S = CPC' + R
    K = np.linalg.solve(S, C @ P_prior).T  # K = PC'S^-1
    I_KC = np.eye(n) - K @ C
    P_post = I_KC @ P_prior @ I_KC.T + K @ Rd @ K.T  # P = (I-KC)P(I-KC)' + KRK'
    return K, P_prior, 0.5 * (P_post + P_post.T)


# --------------------------------------------------------------------------- filter


class LeaderKalmanFilter:
    """Discrete Kalman filter for the leader (Section 7.2), for one run or a batch.

    On construction the linear model (eq. (19)-(20)) is built, controllability
    and observability are checked, the model is discretised at ``dt`` and the
    steady-state Riccati solution is computed. The filter starts at the steady
    *posterior* covariance: each :meth:`step` predicts before it updates, so the
    first predict lands on the steady prior and the gain is the steady gain from
    the first step on. The public ``F, B, H, Q, R, P, K`` follow filterpy's
    ``KalmanFilter``; ``x`` holds the estimate of every run, ``(..., 6)``.

    Parameters
    ----------
    mass : array_like, shape (3,) or (3, 3)
        Planar mass matrix (kg, kg, kg m^2), see :func:`linear_model`.
    linear_damping : array_like, shape (3,) or (3, 3)
        Linear damping (N s/m, N s/m, N m s/rad).
    dt : float
        Filter and control period (s), > 0.
    process_psd : float or array_like, shape (6,), optional
        V_d, continuous process-noise spectral density per state,
        (state unit)^2/s, finite and >= 0. Default 0.1 (Table 8).
    measurement_cov : float or array_like, shape (p,), optional
        V_n, per-sample measurement covariance (m^2, rad^2), finite and > 0.
        Default 1.0 (Table 8).
    C : array_like, shape (p, 6), optional
        Sensor matrix; default :data:`POSE_ONLY` (eq. (21)).
    x0 : array_like, shape (6,) or (..., 6), optional
        Initial estimate; zeros by default. Leading axes make a batch.

    Raises
    ------
    NotControllableError, NotObservableError
        If the model with this ``C`` cannot be controlled or observed.
    ValueError
        If an argument is out of range; the message names it.

    Examples
    --------
    >>> import numpy as np
    >>> f = LeaderKalmanFilter((753.0, 762.0, 107.31), (29.0, 41.0, 45.0), dt=0.1)
    >>> _ = f.step(np.array([0.5, 0.0, 0.0]), np.zeros(3))
    >>> bool(np.allclose(f.K, f.steady_gain))
    True
    """

    def __init__(self, mass, linear_damping, dt, *, process_psd=0.1, measurement_cov=1.0, C=POSE_ONLY, x0=None):
        self.dt = _positive_scalar(dt, "dt")
        self.A, self.B_c = linear_model(mass, linear_damping)
        n = self.A.shape[0]
        self.C = _matrix(C, "C")
        if self.C.shape[1] != n:
            raise ValueError(f"C must have {n} columns, got shape {self.C.shape}")
        p = self.C.shape[0]
        q = _covariance(process_psd, n, "process_psd", strict=False)
        self.Rd = _covariance(measurement_cov, p, "measurement_cov", strict=True)
        check_controllable(self.A, self.B_c)
        check_observable(self.A, self.C)
        self.Ad, self.Bd, self.Qd = discretise(self.A, self.B_c, q, self.dt)
        self.steady_gain, self.P_prior_steady, self.P_posterior_steady = steady_state_kalman(
            self.Ad, self.C, self.Qd, self.Rd
        )
        # filterpy's names
        self.F, self.B, self.H, self.Q, self.R = self.Ad, self.Bd, self.C, self.Qd, self.Rd
        # rows of C that read the heading alone: their innovation is an angle
        e_psi = np.zeros(n)
        e_psi[_PSI] = 1.0
        self._heading_rows = np.array([np.array_equal(row, e_psi) for row in self.C])
        self._wraps = bool(self._heading_rows.any())  # whether the heading is measured
        self.reset(x0)

    @property
    def P(self) -> np.ndarray:
        """Posterior covariance (6, 6), shared by every run of the batch."""
        return self._P

    @P.setter
    def P(self, value) -> None:
        self._P = _covariance(value, self.A.shape[0], "P", strict=False)
        self._steady = False

    def reset(self, x0=None) -> None:
        """Restart at estimate ``x0`` (default zeros, shape (6,) or (..., 6)) with the
        steady posterior covariance."""
        n = self.A.shape[0]
        if x0 is None:
            x = np.zeros(n)
        else:
            x = validation.array(x0, "x0")
            if x.ndim == 0 or x.shape[-1] != n:
                raise ValueError(f"x0 must be a finite vector of shape ({n},) or (..., {n}), got {x.shape}")
        self.x = x.copy()
        self.P = self.P_posterior_steady.copy()
        self.K = self.steady_gain.copy()
        self.P_prior = self.P_prior_steady.copy()

    def reset_rows(self, rows, x0) -> None:
        """Restart some runs of a batch (a mask over the first axis) at estimates ``x0`` (n_runs, 6)."""
        m = np.asarray(rows, bool)
        self.x = np.where(m[:, None], validation.array(x0, "x0"), self.x)

    def step(self, z, u) -> np.ndarray:
        """Predict with last period's wrench, then update with the new measurement.

        Parameters
        ----------
        z : array_like, shape (p,) or (..., p)
            Measurement at this sample (m, m, rad for pose-only).
        u : array_like, shape (3,) or (..., 3)
            Body wrench applied over the previous period (N, N, N m).

        Returns
        -------
        ndarray, shape (..., 6)
            Updated estimate (m, m, rad, m/s, m/s, rad/s); the heading is wrapped to
            (-pi, pi] when it is measured.
        """
        p = self.C.shape[0]
        z = np.asarray(z, dtype=float)
        u = np.asarray(u, dtype=float)
        if z.ndim == 0 or z.shape[-1] != p or not np.isfinite(z).all():
            raise ValueError(f"z must be finite with {p} entries on its last axis, got shape {z.shape}")
        if u.ndim == 0 or u.shape[-1] != self.B_c.shape[1] or not np.isfinite(u).all():
            raise ValueError(f"u must be finite with {self.B_c.shape[1]} entries on its last axis, got shape {u.shape}")
        # predict
        x = _rows_times(self.F, self.x) + _rows_times(self.B, u)  # x = Fx + Bu
        if not self._steady:
            P = self.F @ self.P @ self.F.T + self.Q  # P = FPF' + Q
            # at the Riccati fixed point the recursion has nothing more to change
            self._steady = bool(np.allclose(P, self.P_prior, rtol=1e-14, atol=0.0))
            self.P_prior = P
            S = self.H @ P @ self.H.T + self.R  # S = HPH' + R
            self.K = np.linalg.solve(S, self.H @ P).T  # K = PH'S^-1
            I_KH = np.eye(P.shape[0]) - self.K @ self.H
            self._P = I_KH @ P @ I_KH.T + self.K @ self.R @ self.K.T  # P = (I-KH)P(I-KH)' + KRK'
        # update
        y = z - _rows_times(self.H, x)  # y = z - Hx
        if self._wraps:
            y[..., self._heading_rows] = _wrap(y[..., self._heading_rows])  # an angle's innovation is wrapped
        x = x + _rows_times(self.K, y)  # x = x + Ky
        if self._wraps:
            x[..., _PSI] = _wrap(x[..., _PSI])  # psi has no effect on A, so wrapping is exact
        self.x = x
        return x.copy()


_rows_times = mat_vec  # m v for a small matrix and (..., c) vectors, batch-exact


# --------------------------------------------------------------------------- smoothing


class MovingAverage:
    """First-order moving average over the last ``window`` samples (Section 8 remedy).

    Until ``window`` samples have arrived the mean is over those available. Samples
    may carry leading batch axes; every step must keep the first sample's shape.

    Parameters
    ----------
    window : int
        Number of samples averaged, >= 1.
    angle_indices : sequence of int, optional
        Components (of the last axis) that are angles (rad); they are averaged on
        the circle, ``atan2(mean sin, mean cos)``, and returned in (-pi, pi].

    Examples
    --------
    >>> ma = MovingAverage(3)
    >>> [float(ma.step(v)) for v in (1.0, 2.0, 3.0, 4.0)]
    [1.0, 1.5, 2.0, 3.0]
    """

    def __init__(self, window: int, *, angle_indices: Sequence[int] | None = None):
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)):
            raise TypeError(f"window must be an int, got {window!r}")
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self.window = int(window)
        idx = np.asarray(() if angle_indices is None else angle_indices)
        if idx.size and (idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer)):
            raise TypeError(f"angle_indices must be a sequence of int, got {angle_indices!r}")
        self.angle_indices = tuple(int(i) for i in idx.reshape(-1))
        self.reset()

    def reset(self) -> None:
        """Forget all samples."""
        self._buf: np.ndarray | None = None
        self._shape: tuple[int, ...] | None = None
        self._count = 0
        self._next = 0

    def step(self, x):
        """Add sample ``x`` (scalar or array) and return the mean of the window."""
        arr = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError("x must be finite")
        if self._buf is None:
            k = arr.shape[-1] if arr.ndim else 1
            bad = [i for i in self.angle_indices if not -k <= i < k]
            if bad:
                raise ValueError(f"angle_indices {bad} out of range for samples of size {k}")
            self._shape = arr.shape
            self._buf = np.empty((self.window,) + arr.shape)
        elif arr.shape != self._shape:
            raise ValueError(f"x must keep shape {self._shape}, got {arr.shape}")
        self._buf[self._next] = arr
        self._next = (self._next + 1) % self.window
        self._count = min(self._count + 1, self.window)
        samples = self._buf[: self._count]
        mean = samples.mean(axis=0)  # x_bar = (1/N) sum x_i
        if self.angle_indices and arr.ndim:
            a = samples[..., list(self.angle_indices)]
            mean[..., list(self.angle_indices)] = _wrap(np.arctan2(np.sin(a).mean(axis=0), np.cos(a).mean(axis=0)))
        return float(mean) if arr.ndim == 0 else mean
