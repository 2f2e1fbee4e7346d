"""Leader-follower formation kinematics and controller, eq. (22)-(34).

Conventions: planar pose ``eta = (x, y, psi)`` in the earth-fixed frame (m, m,
rad), body velocity ``nu = (u, v, r)`` (m/s, m/s, rad/s), kinematics eq. (1)-(3).
Angles are wrapped to (-pi, pi]. Every function takes arrays with leading batch
axes, ``(..., 3)``: runs, followers, or both.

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

In a chain, "the leader" of these equations is whichever hull the follower follows.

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

from lfmujoco import validation
from lfmujoco.kinematics import body_to_earth, broadcast_shape, earth_to_body, wrap_angle

__all__ = [
    "BEHIND_4_24",
    "wrap_angle",
    "formation_state",
    "formation_drift",
    "formation_input_matrix",
    "formation_rate",
    "desired_follower_pose",
    "desired_pose",
    "vec3",
    "FormationController",
]

# Table 2 magnitudes (4.24 m, 0 m, 0 deg), with the sign that puts the follower
# 4.24 m behind the leader under the printed eq. (23)-(24) (see above).
BEHIND_4_24 = np.array([-4.24, 0.0, 0.0])  # m, m, rad
BEHIND_4_24.setflags(write=False)


def vec3(value, name: str) -> np.ndarray:
    """``value`` as a finite float array whose last axis has 3 entries: a pose ``(x, y, psi)``,
    a velocity ``(u, v, r)`` or a formation state, one or many (not copied when it already is one).

    Raises
    ------
    TypeError
        For a string, or what is not an array of real numbers.
    ValueError
        For another last axis, or entries that are not finite; the message names ``name``.
    """
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of real numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {value!r}") from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (..., 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def formation_state(leader_eta, follower_eta) -> np.ndarray:
    """Formation state ``chi = (lambda_x, lambda_y, psi_LF)``, eq. (23), (24), (26).

    Parameters
    ----------
    leader_eta, follower_eta : array_like, shape (..., 3)
        Poses ``(x, y, psi)`` of the leader and the follower, m, m, rad.

    Returns
    -------
    ndarray, shape (..., 3)
        ``lambda_x``, ``lambda_y`` (m): the follower's position in the leader's
        body frame (see the module docstring for the sign), and
        ``psi_LF = psi_L - psi_F`` wrapped to (-pi, pi] (rad).
    """
    return _state(vec3(leader_eta, "leader_eta"), vec3(follower_eta, "follower_eta"))


def _state(eta_l: np.ndarray, eta_f: np.ndarray) -> np.ndarray:
    c, s = np.cos(eta_l[..., 2]), np.sin(eta_l[..., 2])
    dx, dy = eta_f[..., 0] - eta_l[..., 0], eta_f[..., 1] - eta_l[..., 1]
    out = np.empty(broadcast_shape(eta_l.shape, eta_f.shape))
    out[..., 0] = c * dx + s * dy  # eq. (23)
    out[..., 1] = -s * dx + c * dy  # eq. (24)
    out[..., 2] = wrap_angle(eta_l[..., 2] - eta_f[..., 2])  # eq. (26)
    return out


def formation_drift(chi, leader_nu) -> np.ndarray:
    """Drift term ``F(chi) = (lambda_y r_L - u_L, -lambda_x r_L - v_L, r_L)``, eq. (30)."""
    return _drift(vec3(chi, "chi"), vec3(leader_nu, "leader_nu"))


def _drift(chi: np.ndarray, nu_l: np.ndarray) -> np.ndarray:
    r = nu_l[..., 2]
    out = np.empty(broadcast_shape(chi.shape, nu_l.shape))
    out[..., 0] = chi[..., 1] * r - nu_l[..., 0]  # eq. (30)
    out[..., 1] = -chi[..., 0] * r - nu_l[..., 1]
    out[..., 2] = r
    return out


def formation_input_matrix(chi) -> np.ndarray:
    """Input matrix ``G(chi)`` of eq. (31), shape (..., 3, 3); always invertible (det -1)."""
    psi_lf = vec3(chi, "chi")[..., 2]
    c, s = np.cos(psi_lf), np.sin(psi_lf)
    z, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, -one], -1)], -2)


def formation_rate(chi, leader_nu, follower_nu) -> np.ndarray:
    """Formation dynamics ``chi_dot = F(chi) + G(chi) nu_F``, eq. (25)/(27)."""
    chi = vec3(chi, "chi")
    nu_f = vec3(follower_nu, "follower_nu")
    c, s = np.cos(chi[..., 2]), np.sin(chi[..., 2])
    g_nu = np.stack([c * nu_f[..., 0] + s * nu_f[..., 1], -s * nu_f[..., 0] + c * nu_f[..., 1], -nu_f[..., 2]], -1)
    return formation_drift(chi, leader_nu) + g_nu  # eq. (27)


def desired_follower_pose(leader_eta, chi_desired) -> np.ndarray:
    """Desired follower pose from the leader's pose, eq. (34).

    Parameters
    ----------
    leader_eta : array_like, shape (..., 3)
        Leader pose ``(x_L, y_L, psi_L)``, m, m, rad.
    chi_desired : array_like, shape (..., 3)
        Desired formation state ``(lambda_x,d, lambda_y,d, psi_LF,d)``, m, m, rad.

    Returns
    -------
    ndarray, shape (..., 3)
        ``p_Fd = p_L - A(psi_L)^{-1} lambda_d`` with ``A`` the matrix of eq. (22)
        (``A^{-1} = -R(psi_L)``, so ``p_Fd = p_L + R(psi_L) lambda_d``), and heading
        ``psi_L - psi_LF,d`` (eq. (26) solved for psi_F), wrapped.
    """
    return desired_pose(vec3(leader_eta, "leader_eta"), vec3(chi_desired, "chi_desired"))


def desired_pose(eta_l: np.ndarray, chi_d: np.ndarray) -> np.ndarray:
    """:func:`desired_follower_pose` without its input checks, for arrays already checked
    (the followers' and the loop's every period).

    Parameters
    ----------
    eta_l : ndarray, shape (..., 3)
        Leader pose, m, m, rad: finite floats.
    chi_d : ndarray, shape (..., 3)
        Desired formation state, m, m, rad; broadcast against ``eta_l``.

    Returns
    -------
    ndarray, shape (..., 3)
        The desired follower pose of eq. (34), heading wrapped.
    """
    c, s = np.cos(eta_l[..., 2]), np.sin(eta_l[..., 2])
    out = np.empty(broadcast_shape(eta_l.shape, chi_d.shape))
    out[..., 0] = eta_l[..., 0] + c * chi_d[..., 0] - s * chi_d[..., 1]  # eq. (34)
    out[..., 1] = eta_l[..., 1] + s * chi_d[..., 0] + c * chi_d[..., 1]
    out[..., 2] = wrap_angle(eta_l[..., 2] - chi_d[..., 2])
    return out


class FormationController:
    """Desired follower velocity by dynamic inversion, eq. (32)-(33).

    Parameters
    ----------
    k : float or array_like, shape (3,) or (..., 3)
        Diagonal formation gain, 1/s, > 0 (Table 3: 0.5; Tables 6, 9: 1).
    chi_desired : array_like, shape (3,) or (..., 3), optional
        Desired formation state ``(lambda_x,d, lambda_y,d, psi_LF,d)``, m, m, rad.
        Default :data:`BEHIND_4_24`, the follower 4.24 m behind the leader. Leading
        axes give one per run or per follower.

    Attributes
    ----------
    chi, chi_dot_desired, desired_velocity : ndarray, shape (..., 3)
        Formation state, commanded rate of eq. (33) and the velocity of eq. (32) at
        the last step (NaN after a reset).

    Notes
    -----
    On the kinematic model (the follower moving exactly at the commanded body
    velocity) the formation error then obeys ``chi_dot = -k (chi - chi_d)``
    exactly, so it decays as ``exp(-k t)`` on every axis.
    """

    def __init__(self, k, chi_desired=BEHIND_4_24):
        k = validation.gains(k, "k", 3, positive=True)
        if k.ndim == 0 or k.shape == (1,):
            k = np.broadcast_to(k.reshape(-1), (3,)).copy()
        if k.shape[-1] != 3:
            raise ValueError(f"k must be a scalar or have shape (3,) or (..., 3), got {k.shape}")
        self.k = k
        self.chi_desired = vec3(chi_desired, "chi_desired").copy()
        self.reset()

    def reset(self) -> None:
        """Forget the last step (the controller itself has no dynamic state)."""
        self.chi = np.full(3, np.nan)
        self.chi_dot_desired = np.full(3, np.nan)
        self.desired_velocity = np.full(3, np.nan)

    def step(self, leader_eta, leader_nu, follower_eta) -> np.ndarray:
        """Desired follower body velocity ``(u_F, v_F, r_F)`` for the current poses.

        Parameters
        ----------
        leader_eta, follower_eta : array_like, shape (..., 3)
            Poses, m, m, rad.
        leader_nu : array_like, shape (..., 3)
            Leader body velocity, m/s, m/s, rad/s.
        """
        return self.step_unchecked(vec3(leader_eta, "leader_eta"), vec3(leader_nu, "leader_nu"),
                                   vec3(follower_eta, "follower_eta")).copy()

    def step_unchecked(self, eta_l: np.ndarray, nu_l: np.ndarray, eta_f: np.ndarray) -> np.ndarray:
        """:meth:`step` on inputs already checked (finite float arrays, shape (..., 3), as
        :func:`vec3` gives them), for the followers' every period; the array returned is
        :attr:`desired_velocity` itself, not a copy."""
        chi = _state(eta_l, eta_f)
        error = chi - self.chi_desired
        error[..., 2] = wrap_angle(error[..., 2])
        chi_dot = -self.k * error  # eq. (33)
        rhs = chi_dot - _drift(chi, nu_l)
        c, s = np.cos(chi[..., 2]), np.sin(chi[..., 2])
        nu = np.empty(rhs.shape)  # eq. (32): G^-1 = [[c, -s, 0], [s, c, 0], [0, 0, -1]]
        nu[..., 0] = c * rhs[..., 0] - s * rhs[..., 1]
        nu[..., 1] = s * rhs[..., 0] + c * rhs[..., 1]
        nu[..., 2] = -rhs[..., 2]
        self.chi = chi
        self.chi_dot_desired = chi_dot
        self.desired_velocity = nu
        return nu
