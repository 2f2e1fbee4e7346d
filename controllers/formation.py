"""Leader-follower formation kinematics and controller, eq. (22)-(34).

Conventions: planar pose ``eta = (x, y, psi)`` in the earth-fixed frame (m, m,
rad), body velocity ``nu = (u, v, r)`` (m/s, m/s, rad/s), kinematics eq. (1)-(3).
Angles are wrapped to (-pi, pi].

The formation state is ``chi = (lambda_x, lambda_y, psi_LF)``, eq. (28).

Sign convention of lambda (read this before choosing ``chi_desired``)
-------------------------------------------------------------------
Eq. (22)-(24), as printed, give

    lambda = [[-cos psi_L, -sin psi_L], [sin psi_L, -cos psi_L]] (p_L - p_F)
           = R(psi_L)^T (p_F - p_L),

that is, the *follower's* position expressed in the *leader's* body frame. So
``lambda_x > 0`` puts the follower ahead of the leader. This module keeps the
printed equations unchanged, including eq. (25), which is their exact time
derivative. The paper's follower sits behind the leader (Fig. 6(e): an initial
axial follower thrust of -445 N, i.e. the follower backs away), so the project
uses Table 2's magnitudes with the sign that puts the follower behind:
``chi_desired = BEHIND_4_24 = (-4.24, 0, 0)``.

Examples
--------
>>> import numpy as np
>>> from lfmujoco.controllers.formation import FormationController
>>> fc = FormationController(k=1.0)
>>> np.round(fc.step(np.zeros(3), np.zeros(3), np.zeros(3)), 3)  # both at origin
array([-4.24,  0.  ,  0.  ])
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BEHIND_4_24",
    "wrap_angle",
    "formation_state",
    "formation_drift",
    "formation_input_matrix",
    "formation_rate",
    "desired_follower_pose",
    "FormationController",
]

# Table 2 magnitudes (4.24 m, 0 m, 0 deg), with the sign that puts the follower
# 4.24 m behind the leader under the printed eq. (23)-(24) (facts file, section 5).
BEHIND_4_24 = np.array([-4.24, 0.0, 0.0])  # m, m, rad


def wrap_angle(angle):
    """Wrap an angle to (-pi, pi].

    Parameters
    ----------
    angle : float or array_like
        Angle(s), rad.

    Returns
    -------
    float or ndarray
        The same angle(s) in (-pi, pi], rad.
    """
    a = np.asarray(angle, dtype=float)
    wrapped = np.pi - np.mod(np.pi - a, 2.0 * np.pi)  # maps -pi to +pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def _vector3(value, name: str, *, batch: bool = False) -> np.ndarray:
    """Validate a finite 3-vector (or an (N, 3) array when ``batch``)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of 3 real numbers, got {value!r}") from None
    ok = arr.shape == (3,) or (batch and arr.ndim == 2 and arr.shape[1] == 3)
    if not ok:
        shape = "(3,) or (N, 3)" if batch else "(3,)"
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _gain3(value, name: str) -> np.ndarray:
    """Validate a scalar or 3-vector of gains > 0; return shape (3,)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number or 3 real numbers, got {value!r}") from None
    if arr.shape not in ((), (1,), (3,)):
        raise ValueError(f"{name} must be a scalar or have shape (3,), got {arr.shape}")
    arr = np.broadcast_to(arr.reshape(-1), (3,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be finite and > 0 on every axis, got {arr.tolist()}")
    return arr


def formation_state(leader_eta, follower_eta) -> np.ndarray:
    """Formation state ``chi = (lambda_x, lambda_y, psi_LF)``, eq. (23), (24), (26).

    Parameters
    ----------
    leader_eta, follower_eta : array_like, shape (3,) or (N, 3)
        Poses ``(x, y, psi)`` of the leader and the follower, m, m, rad.

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        ``lambda_x``, ``lambda_y`` (m): the follower's position in the leader's
        body frame (see the module docstring for the sign), and
        ``psi_LF = psi_L - psi_F`` wrapped to (-pi, pi] (rad).
    """
    eta_l = _vector3(leader_eta, "leader_eta", batch=True)
    eta_f = _vector3(follower_eta, "follower_eta", batch=True)
    dx = eta_l[..., 0] - eta_f[..., 0]
    dy = eta_l[..., 1] - eta_f[..., 1]
    c, s = np.cos(eta_l[..., 2]), np.sin(eta_l[..., 2])
    lam_x = -dx * c - dy * s  # eq. (23)
    lam_y = dx * s - dy * c  # eq. (24)
    psi_lf = wrap_angle(eta_l[..., 2] - eta_f[..., 2])  # eq. (26)
    return np.stack(np.broadcast_arrays(lam_x, lam_y, psi_lf), axis=-1)


def formation_drift(chi, leader_nu) -> np.ndarray:
    """Drift term ``F(chi)`` of the formation dynamics, eq. (30).

    Parameters
    ----------
    chi : array_like, shape (3,)
        Formation state ``(lambda_x, lambda_y, psi_LF)``, m, m, rad.
    leader_nu : array_like, shape (3,)
        Leader body velocity ``(u_L, v_L, r_L)``, m/s, m/s, rad/s.

    Returns
    -------
    ndarray, shape (3,)
        ``(lambda_y r_L - u_L, -lambda_x r_L - v_L, r_L)``, m/s, m/s, rad/s.
    """
    lam_x, lam_y, _ = _vector3(chi, "chi")
    u_l, v_l, r_l = _vector3(leader_nu, "leader_nu")
    return np.array([lam_y * r_l - u_l, -lam_x * r_l - v_l, r_l])  # eq. (30)


def formation_input_matrix(chi) -> np.ndarray:
    """Input matrix ``G(chi)`` of the formation dynamics, eq. (31).

    Parameters
    ----------
    chi : array_like, shape (3,)
        Formation state ``(lambda_x, lambda_y, psi_LF)``, m, m, rad.

    Returns
    -------
    ndarray, shape (3, 3)
        ``[[cos psi_LF, sin psi_LF, 0], [-sin psi_LF, cos psi_LF, 0], [0, 0, -1]]``;
        always invertible (determinant -1).
    """
    psi_lf = _vector3(chi, "chi")[2]
    c, s = np.cos(psi_lf), np.sin(psi_lf)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, -1.0]])  # eq. (31)


def formation_rate(chi, leader_nu, follower_nu) -> np.ndarray:
    """Formation dynamics ``chi_dot = F(chi) + G(chi) nu_F``, eq. (25)/(27).

    Parameters
    ----------
    chi : array_like, shape (3,)
        Formation state, m, m, rad.
    leader_nu, follower_nu : array_like, shape (3,)
        Body velocities of the leader and the follower, m/s, m/s, rad/s.

    Returns
    -------
    ndarray, shape (3,)
        ``(lambda_x_dot, lambda_y_dot, psi_LF_dot)``, m/s, m/s, rad/s.
    """
    nu_f = _vector3(follower_nu, "follower_nu")
    return formation_drift(chi, leader_nu) + formation_input_matrix(chi) @ nu_f  # eq. (27)


def desired_follower_pose(leader_eta, chi_desired) -> np.ndarray:
    """Desired follower pose from the leader's pose, eq. (34).

    Parameters
    ----------
    leader_eta : array_like, shape (3,) or (N, 3)
        Leader pose ``(x_L, y_L, psi_L)``, m, m, rad.
    chi_desired : array_like, shape (3,)
        Desired formation state ``(lambda_x,d, lambda_y,d, psi_LF,d)``, m, m, rad.

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        ``(x_Fd, y_Fd, psi_Fd)``: position from eq. (34),
        ``p_Fd = p_L - A(psi_L)^{-1} lambda_d`` with ``A`` the matrix of
        eq. (22) (``A^{-1} = -R(psi_L)``, so ``p_Fd = p_L + R(psi_L) lambda_d``),
        and heading ``psi_L - psi_LF,d`` (eq. (26) solved for psi_F), wrapped.
    """
    eta_l = _vector3(leader_eta, "leader_eta", batch=True)
    chi_d = _vector3(chi_desired, "chi_desired")
    c, s = np.cos(eta_l[..., 2]), np.sin(eta_l[..., 2])
    lam_x, lam_y, psi_lf = chi_d
    # eq. (34): A^{-1} = [[-c, s], [-s, -c]], the inverse of eq. (22)'s matrix.
    x_fd = eta_l[..., 0] - (-c * lam_x + s * lam_y)
    y_fd = eta_l[..., 1] - (-s * lam_x - c * lam_y)
    psi_fd = wrap_angle(eta_l[..., 2] - psi_lf)
    return np.stack(np.broadcast_arrays(x_fd, y_fd, psi_fd), axis=-1)


class FormationController:
    """Desired follower velocity by dynamic inversion, eq. (32)-(33).

    Parameters
    ----------
    k : float or array_like, shape (3,)
        Diagonal formation gain, 1/s, > 0 (Table 3: 0.5; Tables 6, 9: 1).
    chi_desired : array_like, shape (3,), optional
        Desired formation state ``(lambda_x,d, lambda_y,d, psi_LF,d)``, m, m,
        rad. Default :data:`BEHIND_4_24`, the follower 4.24 m behind the leader.

    Attributes
    ----------
    k : ndarray, shape (3,)
        Gain, 1/s.
    chi_desired : ndarray, shape (3,)
        Desired formation state.
    chi : ndarray, shape (3,)
        Formation state at the last step (NaN after a reset).
    chi_dot_desired : ndarray, shape (3,)
        Commanded formation rate of eq. (33) at the last step.
    desired_velocity : ndarray, shape (3,)
        Follower body velocity ``(u_F, v_F, r_F)`` of eq. (32) at the last step.

    Notes
    -----
    On the kinematic model (the follower moving exactly at the commanded body
    velocity) the formation error then obeys ``chi_dot = -k (chi - chi_d)``
    exactly, so it decays as ``exp(-k t)`` on every axis.
    """

    def __init__(self, k, chi_desired=BEHIND_4_24):
        self.k = _gain3(k, "k")
        self.chi_desired = _vector3(chi_desired, "chi_desired").copy()
        self.reset()

    def reset(self) -> None:
        """Forget the last step (the controller itself has no dynamic state)."""
        self.chi = np.full(3, np.nan)
        self.chi_dot_desired = np.full(3, np.nan)
        self.desired_velocity = np.full(3, np.nan)

    def step(self, leader_eta, leader_nu, follower_eta) -> np.ndarray:
        """Desired follower body velocity for the current poses.

        Parameters
        ----------
        leader_eta : array_like, shape (3,)
            Leader pose, m, m, rad.
        leader_nu : array_like, shape (3,)
            Leader body velocity, m/s, m/s, rad/s.
        follower_eta : array_like, shape (3,)
            Follower pose, m, m, rad.

        Returns
        -------
        ndarray, shape (3,)
            Desired follower body velocity ``(u_F, v_F, r_F)``, m/s, m/s, rad/s.
        """
        eta_l = _vector3(leader_eta, "leader_eta")
        eta_f = _vector3(follower_eta, "follower_eta")
        nu_l = _vector3(leader_nu, "leader_nu")
        chi = formation_state(eta_l, eta_f)
        error = chi - self.chi_desired
        error[2] = wrap_angle(error[2])
        chi_dot = -self.k * error  # eq. (33)
        c, s = np.cos(chi[2]), np.sin(chi[2])
        g_inv = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, -1.0]])  # inverse of eq. (31)
        nu = g_inv @ (chi_dot - formation_drift(chi, nu_l))  # eq. (32)
        self.chi = chi
        self.chi_dot_desired = chi_dot
        self.desired_velocity = nu
        return nu.copy()
