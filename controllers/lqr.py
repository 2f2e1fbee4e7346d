"""LQR with integral action (LQI) for the leader and the followers, as the paper's Sec. 8 proposes.

The plant is one hull in the horizontal plane, eq. (6), with the errors in its own body
frame: the folded mass M = M_RB + M_A (eq. (7)-(8)) and the damping linearised about the
operating speed ``u0``, ``D_lin = D_L + 2 D_Q |u0|`` (eq. (9)-(10)). In the body frame the
model does not depend on the heading (M and D are diagonal there), so one gain serves every
heading and no gain schedule is needed; the turns' Coriolis coupling ``r x nu`` is left to
the feedback (docs/controllers.md measures it on a turning path).

Design (:func:`lqi_design`): the error state ``s = (eta - eta_d, nu - nu_d)`` in the body
frame, ``s' = A s + B u`` with ``(A, B)`` of eq. (19)-(20) at ``D_lin``
(:func:`lfmujoco.controllers.estimation.linear_model`), sampled with a zero-order hold at
the control period (:func:`~lfmujoco.controllers.estimation.discretise`) and augmented with
the running sum of the pose error, ``z_{k+1} = z_k + dt s_pose,k``, which works against the
current's steady push. :func:`control.dlqr` gives ``u = -K (s, z)``. The weights come by
default from Bryson's rule (:func:`bryson`) on the requirements [Paper Sec. 4]: 3 m and 300 N
per thruster for a follower; for the leader, which drags the payload, 15 m and a third of the
thrust (:class:`LQILeaderParams` says why).

Control law (:class:`LQILeader`, :class:`LQIFollower`): the requested wrench is the drag at
the desired velocity, ``D_L nu_d + D_Q |nu_d| nu_d`` (feedforward), plus ``K (e, e_nu, I)``
with ``e`` the body-frame pose error, ``e_nu = nu_d - nu`` and ``I`` the running sum of
``e``. After allocation, :meth:`feedback` undoes a period's integration on an axis the
thrusters fell short of, in the direction the integral was pushing (conditional
integration, as :class:`lfmujoco.controllers.pid.PID`).

The follower tracks its own desired pose, eq. (34) from the hull it follows, and that
pose's rate, ``p_d_dot = R(psi_T) (u_T - r_T lambda_y, v_T + r_T lambda_x)`` and
``psi_d_dot = r_T``: the same plant and the same design as the leader's tracking. The
formation error dynamics of eq. (25) with the follower's velocity as input are the
kinematic half of this model; controlling them by LQR would need the same velocity loop
underneath (docs/controllers.md).

Examples
--------
>>> import numpy as np
>>> from lfmujoco.controllers.lqr import lqi_design, bryson
>>> d = lqi_design((753.0, 762.0, 107.31), (29.0, 41.0, 45.0), (292.0, 584.0, 100.0),
...                operating_speed=(0.3, 0.3, 0.0), dt=0.1,
...                q=bryson([5, 5, 0.1745, 0.5, 0.5, 0.2, 150, 150, 5.2]), r=bryson([300, 300, 60]))
>>> d.K.shape, bool(np.all(np.abs(d.poles) < 1.0))
((3, 9), True)
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import control
import numpy as np

from lfmujoco import validation
from lfmujoco.controllers.estimation import discretise, linear_model
from lfmujoco.controllers.follower import body_pose_error
from lfmujoco.controllers.formation import desired_follower_pose
from lfmujoco.kinematics import body_to_earth, earth_to_body

__all__ = ["bryson", "lqi_design", "LQIDesign", "LQIParams", "LQILeaderParams", "LQIFollowerParams",
           "LQILeader", "LQIFollower", "bryson_weights"]

#: The state of the augmented design model: pose error (body frame), velocity error, and the
#: running sum of the pose error.
STATE_NAMES = ("x", "y", "psi", "u", "v", "r", "int_x", "int_y", "int_psi")
_POSE, _VEL, _INT = slice(0, 3), slice(3, 6), slice(6, 9)


def _vector(value, name: str, n: int, *, positive: bool = True) -> np.ndarray:
    """A length-``n`` float vector (a scalar stands for all), each entry > 0 (or >= 0)."""
    arr = validation.array(value, name, minimum=0.0, strictly=positive)
    return validation.array(np.full(n, float(arr)) if arr.ndim == 0 else arr, name, (n,))


def bryson(maxima) -> np.ndarray:
    """Bryson's rule: the diagonal weight ``1 / x_max^2`` for each largest acceptable value.

    Parameters
    ----------
    maxima : array_like, shape (n,)
        The largest acceptable value of each state or input, in its unit, > 0.

    Returns
    -------
    ndarray, shape (n, n)
        ``diag(1 / maxima^2)``, in 1 / unit^2.

    Raises
    ------
    ValueError
        If ``maxima`` is empty, not finite or not positive.

    Examples
    --------
    >>> bryson([5.0, 300.0]).diagonal().tolist()
    [0.04, 1.1111111111111112e-05]
    """
    m = np.atleast_1d(np.array(maxima, dtype=float))
    if m.ndim != 1 or m.size == 0:
        raise ValueError(f"maxima must be a non-empty vector, got shape {m.shape}")
    if not np.all(np.isfinite(m)) or np.any(m <= 0):
        raise ValueError(f"maxima must be finite and > 0, got {m.tolist()}")
    return np.diag(1.0 / m**2)


@dataclasses.dataclass(frozen=True)
class LQIDesign:
    """A discrete LQI design (see :func:`lqi_design`).

    Attributes
    ----------
    K : ndarray, (3, 9)
        State feedback ``u = -K s`` on :data:`STATE_NAMES`; u in N, N, N m.
    A, B : ndarray, (9, 9) and (9, 3)
        The sampled, augmented model.
    Q, R : ndarray, (9, 9) and (3, 3)
        The weights.
    S : ndarray, (9, 9)
        The solution of the discrete algebraic Riccati equation.
    poles : ndarray, (9,)
        Eigenvalues of ``A - B K``, inside the unit circle.
    damping : ndarray, (3,)
        ``D_lin = D_L + 2 D_Q |u0|``, N s/m, N s/m, N m s/rad.
    dt : float
        s.
    """

    K: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    S: np.ndarray
    poles: np.ndarray
    damping: np.ndarray
    dt: float


def augmented_model(mass, linear_damping, quadratic_damping, operating_speed, dt):
    """The sampled plant of one hull with the running sum of its pose error: A (9, 9), B (9, 3)
    and the linearised damping D_lin (3,).

    ``D_lin = D_L + 2 D_Q |u0|`` per axis, ``(A, B)`` of eq. (19)-(20) at ``D_lin``, a
    zero-order hold at ``dt``, and ``z_{k+1} = z_k + dt s_pose,k``. Arguments as
    :func:`lqi_design`.
    """
    m = _vector(mass, "mass", 3)
    d_l = _vector(linear_damping, "linear_damping", 3, positive=False)
    d_q = _vector(quadratic_damping, "quadratic_damping", 3, positive=False)
    u0 = np.abs(_vector(operating_speed, "operating_speed", 3, positive=False))
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a finite number > 0, s, got {dt!r}")
    d_lin = d_l + 2.0 * d_q * u0  # quadratic damping linearised at the operating speed
    Ac, Bc = linear_model(m, d_lin)  # eq. (19)-(20)
    Ad, Bd, _ = discretise(Ac, Bc, 0.0, dt)  # ZOH at the control period
    A = np.zeros((9, 9))
    A[:6, :6] = Ad
    A[_INT, _POSE] = dt * np.eye(3)  # z_{k+1} = z_k + dt s_pose,k
    A[_INT, _INT] = np.eye(3)
    B = np.zeros((9, 3))
    B[:6] = Bd
    return A, B, d_lin


def lqi_design(mass, linear_damping, quadratic_damping, operating_speed, dt, *, q, r) -> LQIDesign:
    """Discrete LQR with integral action for one hull, designed with :func:`control.dlqr`.

    Parameters
    ----------
    mass : array_like, shape (3,)
        Folded planar mass M = M_RB + M_A, kg, kg, kg m^2 (Minerva: 753, 762, 107.31).
    linear_damping : array_like, shape (3,)
        D_L, N s/m, N s/m, N m s/rad (Minerva: 29, 41, 45), >= 0.
    quadratic_damping : array_like, shape (3,)
        D_Q, N s^2/m^2, N s^2/m^2, N m s^2/rad^2 (Minerva: 292, 584, 100), >= 0.
    operating_speed : float or array_like, shape (3,)
        ``u0``: the speed in surge, sway (m/s) and yaw (rad/s) the damping is linearised
        about; a scalar for all three.
    dt : float
        Control period, s, > 0.
    q : array_like, shape (9, 9) or (9,)
        State weight on :data:`STATE_NAMES` (a vector is the diagonal), positive semidefinite.
    r : array_like, shape (3, 3) or (3,)
        Input weight on (X N, Y N, N N m), positive definite.

    Returns
    -------
    LQIDesign

    Raises
    ------
    ValueError
        If an argument has the wrong shape or sign (the message names it), ``q`` is zero
        (the gain would be 0), or the Riccati equation has no stabilising solution (a
        closed-loop pole on or outside the unit circle).

    Examples
    --------
    >>> d = lqi_design((753.0, 762.0, 107.31), (29.0, 41.0, 45.0), (292.0, 584.0, 100.0), 0.3, 0.1,
    ...                q=[0.04] * 3 + [1.0] * 3 + [1e-4] * 3, r=[1e-5] * 3)
    >>> round(float(d.damping[0]), 1)  # 29 + 2 * 292 * 0.3
    204.2
    """
    A, B, d_lin = augmented_model(mass, linear_damping, quadratic_damping, operating_speed, dt)
    Q = _weight(q, "q", 9, definite=False)
    _some_state_weighted(np.diagonal(Q), "q")  # Q >= 0: no positive diagonal entry means Q = 0
    R = _weight(r, "r", 3, definite=True)
    try:
        K, S, E = control.dlqr(A, B, Q, R)
    except np.linalg.LinAlgError as exc:  # no finite solution: q weights too little of the state
        raise ValueError(f"q leaves the Riccati equation without a finite solution ({exc}): weight the pose or "
                         f"its integral on every axis, got diagonal {np.diagonal(Q).tolist()}") from None
    K, S, E = np.asarray(K), np.asarray(S), np.asarray(E)
    if np.abs(E).max() >= 1.0 - 1e-9:
        # a state q leaves unweighted and the loop cannot see (an integrator's) keeps its pole at 1
        raise ValueError(f"q leaves a mode of the plant unstabilised (closed-loop poles of magnitude up to "
                         f"{np.abs(E).max():.9g}, need < 1): weight the pose or its integral on every axis, got "
                         f"diagonal {np.diagonal(Q).tolist()}")
    return LQIDesign(K, A, B, Q, R, S, E, d_lin, float(dt))


def _some_state_weighted(q: np.ndarray, name: str) -> None:
    """Refuse a state weight with no positive entry: with Q = 0 the cost is the input's
    alone, so the LQR's optimum is u = 0 (K = 0) and nothing is controlled."""
    if not np.any(q > 0):
        raise ValueError(f"{name} must weight some state (an entry > 0): an all-zero state weight makes the "
                         f"LQR's gain 0 (u = 0, nothing controlled), got {q.tolist()}")


def _weight(value, name: str, n: int, *, definite: bool) -> np.ndarray:
    w = np.array(value, dtype=float)
    if w.ndim == 1:
        if w.shape != (n,):
            raise ValueError(f"{name} must be ({n},) or ({n}, {n}), got shape {w.shape}")
        w = np.diag(w)
    if w.shape != (n, n) or not np.all(np.isfinite(w)):
        raise ValueError(f"{name} must be a finite ({n},) or ({n}, {n}) array, got shape {w.shape}")
    if not np.allclose(w, w.T):
        raise ValueError(f"{name} must be symmetric")
    eig = np.linalg.eigvalsh(0.5 * (w + w.T))
    if (definite and eig.min() <= 0) or eig.min() < -1e-12:
        raise ValueError(f"{name} must be positive {'definite' if definite else 'semidefinite'}, "
                         f"got eigenvalues {eig.tolist()}")
    return w


# -- parameters, as a scenario gives them ---------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class LQIParams:
    """The LQI's parameters: the keys of ``[leader]`` or ``[follower]`` with ``controller = "lqr"``.

    Attributes
    ----------
    operating_speed : float or 3 floats
        ``u0`` of ``D_lin = D_L + 2 D_Q |u0|``: surge m/s, sway m/s, yaw rad/s. Default
        (0.3, 0.3, 0): about the mean speed of the Table 5 legs (16.6, 18 and 11.2 m in 50 s).
    position_max : float
        m, Bryson's largest position error: a follower's 3 m (requirement 1); the leader's 15 m
        (:class:`LQILeaderParams`; requirement 2 is 5 m).
    heading_max_deg : float
        deg, Bryson's largest heading error (requirements.heading_error_deg: 10 deg).
    velocity_max : float or 3 floats
        Bryson's largest velocity errors, m/s, m/s, rad/s.
    integral_time : float
        s; the integral states' Bryson maxima are ``integral_time`` times the pose maxima.
    wrench_max : float or 3 floats
        Bryson's largest inputs, N, N, N m: one thruster's 300 N [Paper Sec. 4, requirement
        3]; in yaw on the axial thrusters' 0.2 m arm, 60 N m. The leader's: a third of these.
    q : 9 floats, optional
        The state weight's diagonal on :data:`STATE_NAMES`, instead of Bryson's.
    r : 3 floats, optional
        The input weight's diagonal, instead of Bryson's.
    feedforward : bool
        Add the drag at the desired velocity, ``D_L nu_d + D_Q |nu_d| nu_d``.
    anti_windup : bool
        Conditional integration while the thrusters fall short.
    """

    operating_speed: object = (0.3, 0.3, 0.0)
    position_max: float = 5.0
    heading_max_deg: float = 10.0
    velocity_max: object = (0.5, 0.5, 0.2)
    integral_time: float = 30.0
    wrench_max: object = (300.0, 300.0, 60.0)
    q: object = None
    r: object = None
    feedforward: bool = True
    anti_windup: bool = True

    def __post_init__(self):
        for key in ("operating_speed", "velocity_max", "wrench_max"):
            object.__setattr__(self, key, tuple(_vector(getattr(self, key), key, 3, positive=key != "operating_speed")
                                                .tolist()))
        for key in ("position_max", "heading_max_deg", "integral_time"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"{key} must be a number > 0, got {value!r}")
        if self.q is not None:
            q = _vector(self.q, "q", 9, positive=False)
            _some_state_weighted(q, "q")
            object.__setattr__(self, "q", tuple(q.tolist()))
        if self.r is not None:
            object.__setattr__(self, "r", tuple(_vector(self.r, "r", 3).tolist()))
        for key in ("feedforward", "anti_windup"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key} must be true or false, got {getattr(self, key)!r}")


@dataclasses.dataclass(frozen=True)
class LQILeaderParams(LQIParams):
    """:class:`LQIParams` for the leader, which drags the payload: 15 m, a third of the thrust
    per axis, and no drag feedforward (docs/controllers.md, "The designs").

    The leader knows its velocity only through its Kalman filter (pose-only sensing,
    eq. (21)); with requirement 2's 5 m and one thruster's 300 N its velocity gain is about
    450 N s/m, and an estimate 0.2 m/s off then moves it enough to slacken the cables, so
    the payload tilts past 10 deg. Tracking its reference closely, it also flies at the
    reference's speed into the current, and the payload's drag swings the cables past their
    20 deg. A third of the thrust (100 N, 100 N, 20 N m: the follower keeps two thirds to
    follow the leader and correct its own error), 15 m, and no feedforward make the gains
    lower (surge: 14 N/m and 114 N s/m, against 78 and 498) and the tracking 3.8 m RMS on
    ``current``, within requirement 2's 5 m.
    """

    position_max: float = 15.0
    wrench_max: object = (100.0, 100.0, 20.0)
    feedforward: bool = False


@dataclasses.dataclass(frozen=True)
class LQIFollowerParams(LQIParams):
    """:class:`LQIParams` with a follower's 3 m (requirement 1)."""

    position_max: float = 3.0


def bryson_weights(params: LQIParams) -> tuple[np.ndarray, np.ndarray]:
    """The (9,) and (3,) weight diagonals of ``params``: its ``q`` and ``r``, or Bryson's rule."""
    pose = np.array([params.position_max, params.position_max, math.radians(params.heading_max_deg)])
    maxima = np.concatenate([pose, params.velocity_max, params.integral_time * pose])
    q = np.array(params.q) if params.q is not None else bryson(maxima).diagonal()
    r = np.array(params.r) if params.r is not None else bryson(params.wrench_max).diagonal()
    return q, r


# -- the controllers -------------------------------------------------------------------------------
class _LQITracker:
    """Tracking of a desired pose and rate by one LQI gain, for arrays (..., 3)."""

    def __init__(self, params: LQIParams, context):
        self.params = params
        q, r = bryson_weights(params)
        self.design = lqi_design(context.mass, context.linear_damping, context.quadratic_damping,
                                 params.operating_speed, context.dt, q=q, r=r)
        self.dt = context.dt
        self.linear_damping = np.asarray(context.linear_damping, float)  # D_L, for the feedforward
        self.quadratic_damping = np.asarray(context.quadratic_damping, float)  # D_Q
        self.integral = None  # (..., 3) running sum of the body-frame pose error, m s, m s, rad s
        self.pending = None  # (..., 3) this period's dt e, added next step unless the feedback undoes it
        self.last_output = None  # (..., 3) the last request, N, N, N m
        self.error = None  # (..., 9) the last (e, e_nu, I)

    def track(self, eta, nu, eta_d, rate_d) -> np.ndarray:
        """The wrench towards ``eta_d`` (..., 3) moving at the earth-frame rate ``rate_d``."""
        eta, nu = np.asarray(eta, float), np.asarray(nu, float)
        e = body_pose_error(eta_d, eta)
        nu_d = np.concatenate([earth_to_body(eta[..., 2], rate_d[..., :2]), rate_d[..., 2:3]], axis=-1)
        if self.integral is None:
            self.integral = np.zeros(e.shape)
        elif self.pending is not None:
            self.integral = self.integral + self.pending  # z_{k+1} = z_k + dt e_k, of the design
        x = np.concatenate([e, nu_d - nu, self.integral], axis=-1)
        out = x @ self.design.K.T  # u = -K s with s = -(e, e_nu, I)
        if self.params.feedforward:
            out = out + self.linear_damping * nu_d + self.quadratic_damping * np.abs(nu_d) * nu_d
        self.pending = self.dt * e
        self.last_output, self.error = out, x
        return out

    def feedback(self, delivered) -> None:
        """Undo this period's integration on an axis the thrusters fell short of, where the
        integral pushed the request further the same way."""
        if self.last_output is None:
            raise RuntimeError("feedback needs a step first")
        got = np.asarray(delivered, float)
        want = self.last_output
        if got.shape != want.shape:
            raise ValueError(f"delivered must have the last output's shape {want.shape}, got {got.shape}")
        if not self.params.anti_windup:
            return
        short = np.abs(got) < np.abs(want) - 1e-9 * (1.0 + np.abs(want))
        push = self.pending * np.diagonal(self.design.K[:, _INT])  # the integral's own axis
        self.pending = np.where(short & (np.sign(push) == np.sign(want)), 0.0, self.pending)

    def reset_rows(self, rows) -> None:
        if self.integral is None:
            return
        m = np.asarray(rows, bool).reshape((-1,) + (1,) * (self.integral.ndim - 1))
        self.integral = np.where(m, 0.0, self.integral)
        if self.pending is not None:
            self.pending = np.where(m, 0.0, self.pending)


class LQILeader:
    """The leader's LQI on its reference (see the module docstring).

    Parameters
    ----------
    params : LQILeaderParams
    context : lfmujoco.controllers.protocol.ControllerContext

    Attributes
    ----------
    design : LQIDesign
    """

    Params = LQILeaderParams

    def __init__(self, params: LQILeaderParams, context):
        self.tracker = _LQITracker(params, context)  # the gain and the integral
        self.design = self.tracker.design

    def step(self, eta, eta_ref, *, nu, eta_ref_rate, t=None) -> np.ndarray:
        """Body wrench (n_runs, 3), N, N, N m, towards ``eta_ref`` (protocol)."""
        return self.tracker.track(eta, nu, np.asarray(eta_ref, float), np.asarray(eta_ref_rate, float))

    def feedback(self, delivered) -> None:
        self.tracker.feedback(delivered)

    def reset_rows(self, rows) -> None:
        self.tracker.reset_rows(rows)


def desired_pose_rate(target_eta, target_nu, chi_desired) -> np.ndarray:
    """Earth-frame rate of the eq. (34) pose, (..., 3): ``R(psi_T) (u_T - r_T lambda_y,
    v_T + r_T lambda_x)`` m/s and ``r_T`` rad/s, for the target's pose and body velocity."""
    nu = np.asarray(target_nu, float)
    chi = np.asarray(chi_desired, float)
    r = nu[..., 2]
    body = np.stack([nu[..., 0] - r * chi[..., 1], nu[..., 1] + r * chi[..., 0]], axis=-1)
    return np.concatenate([body_to_earth(np.asarray(target_eta, float)[..., 2], body), r[..., None]], axis=-1)


class LQIFollower:
    """Every follower's LQI on its eq. (34) pose (see the module docstring).

    Parameters
    ----------
    params : LQIFollowerParams
    context : lfmujoco.controllers.protocol.ControllerContext
        ``chi_desired`` (n_runs, n_followers, 3) gives each follower's offset.

    Attributes
    ----------
    desired_pose, desired_velocity : ndarray, (n_runs, n_followers, 3)
        Of the last step: the eq. (34) pose (m, m, rad) and the body velocity aimed at.
    """

    Params = LQIFollowerParams

    def __init__(self, params: LQIFollowerParams, context):
        if context.chi_desired is None:
            raise ValueError("context.chi_desired is required for a follower")
        self._pose = desired_follower_pose  # eq. (34)
        self.chi_desired = np.asarray(context.chi_desired, float)
        self.tracker = _LQITracker(params, context)
        self.design = self.tracker.design
        shape = self.chi_desired.shape
        self.desired_pose = np.full(shape, np.nan)
        self.desired_velocity = np.full(shape, np.nan)

    def step(self, target_eta, target_nu, own_eta, own_nu, *, t=None) -> np.ndarray:
        """Body wrenches (n_runs, n_followers, 3), N, N, N m (protocol)."""
        eta_d = self._pose(target_eta, self.chi_desired)
        rate_d = desired_pose_rate(target_eta, target_nu, self.chi_desired)
        out = self.tracker.track(own_eta, own_nu, eta_d, rate_d)
        self.desired_pose = eta_d
        self.desired_velocity = self.tracker.error[..., _VEL] + np.asarray(own_nu, float)
        return out

    def feedback(self, delivered) -> None:
        self.tracker.feedback(delivered)

    def reset_rows(self, rows) -> None:
        self.tracker.reset_rows(rows)
