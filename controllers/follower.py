"""Leader and follower controllers of Section 3 (Figure 3).

Each controller holds a 3-axis :class:`~lfmujoco.controllers.pid.PID` (surge, sway,
yaw) and returns the desired body wrench ``tau_d = (X, Y, N)`` (N, N, N m) that
the caller passes on to thrust allocation and saturation.

- :class:`LeaderController`: PID on the pose error, with the earth-frame
  position error rotated into the leader's body frame. The output is a force
  (this reproduces the paper's leader to the printed digits, facts file, sec. 5).
- :class:`FollowerMethod1`: PID on the velocity error ``nu_d - nu_F``, where
  ``nu_d`` comes from the formation controller, eq. (32)-(33).
- :class:`FollowerMethod2`: ``nu_d`` is integrated through the follower
  kinematics, eq. (1)-(3), to a desired pose; PID on the pose error.
- :class:`FollowerMethod3`: desired pose from eq. (34); PID on the pose error.

Gain interpretation of the followers (named option ``output``)
--------------------------------------------------------------
``"force"``: the PID output is the body force/moment (N, N m).
``"acceleration"`` (default): the PID output is a body acceleration (m/s^2,
rad/s^2), multiplied per axis by ``mass`` = M = M_RB + M_A =
diag(753, 762, 107.31) kg, kg, kg m^2 (eq. (7)-(8)). The printed follower gains
of Tables 3, 6 and 9 fail Routh-Hurwitz as force for Method 1 (see
:mod:`lfmujoco.controllers.stability` and ``docs/follower-gains.md``). Note that with
the raw backward-difference derivative the sampled "acceleration" loop of
Method 1 is unstable when ``Kd >= 1`` (the derivative term alone changes the
velocity by ``-Kd`` times its last change every period); use the PID's
``derivative_filter_tau`` (about 1 s at dt = 0.1 s) with that reading.

Examples
--------
>>> import numpy as np
>>> from lfmujoco.controllers.pid import PID
>>> from lfmujoco.controllers.formation import FormationController
>>> from lfmujoco.controllers.follower import FollowerMethod1
>>> pid = PID([5.0, 5.0, 5.0], [3.0, 5.0, 0.0], [10.0, 10.0, 1.0], dt=0.1)  # Table 6
>>> follower = FollowerMethod1(pid, FormationController(1.0), output="force")
>>> z = np.zeros(3)
>>> np.round(follower.step(z, z, z, z), 2)  # both hulls at the origin
array([-446.47,    0.  ,    0.  ])
"""

from __future__ import annotations

import numpy as np

from lfmujoco.controllers.formation import (
    FormationController,
    _vector3,
    desired_follower_pose,
    wrap_angle,
)
from lfmujoco.controllers.pid import PID

__all__ = ["LeaderController", "FollowerMethod1", "FollowerMethod2", "FollowerMethod3", "StationKeeping"]

_OUTPUTS = ("force", "acceleration")


def _check_pid(pid) -> PID:
    if not isinstance(pid, PID):
        raise TypeError(f"pid must be a lfmujoco.controllers.pid.PID, got {type(pid).__name__}")
    if pid.n != 3:
        raise ValueError(f"pid must have 3 axes (surge, sway, yaw), got {pid.n}")
    return pid


def _body_pose_error(eta_ref: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Pose error with the position part rotated into the body frame of ``eta``.

    ``e_xy = R(psi)^T (p_ref - p)`` (inverse of eq. (1)-(2)) and
    ``e_psi = wrap(psi_ref - psi)``.
    """
    dx, dy = eta_ref[0] - eta[0], eta_ref[1] - eta[1]
    c, s = np.cos(eta[2]), np.sin(eta[2])
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(eta_ref[2] - eta[2])])


class LeaderController:
    """PID tracking of a pose reference by the leader.

    Parameters
    ----------
    pid : PID
        3-axis PID (surge, sway, yaw); its output is the body force/moment
        (Table 6 leader: Kp = (10, 20, 5), Ki = 0, Kd = (30, 30, 1)).

    Attributes
    ----------
    pid : PID
        The PID, whose state is the controller's state.
    error : ndarray, shape (3,)
        Body-frame pose error of the last step, m, m, rad.
    """

    def __init__(self, pid: PID):
        self.pid = _check_pid(pid)
        self.reset()

    def reset(self) -> None:
        """Reset the PID and forget the last error."""
        self.pid.reset()
        self.error = np.full(3, np.nan)

    def step(self, eta, eta_ref, *, nu=None, eta_ref_rate=None) -> np.ndarray:
        """Body wrench that drives the leader towards ``eta_ref``.

        Parameters
        ----------
        eta : array_like, shape (3,)
            Leader pose ``(x, y, psi)``, m, m, rad.
        eta_ref : array_like, shape (3,)
            Reference pose, m, m, rad.
        nu, eta_ref_rate : array_like, shape (3,), optional
            Body velocity (m/s, m/s, rad/s) and earth-frame reference rate. When
            both are given, the derivative term uses the error rate
            ``R(psi)' p_ref_dot - (u, v)`` and ``psi_ref_dot - r`` instead of
            differencing the pose error: with a Kalman filter this is "the
            velocities as estimated by the KF" (Sec. 7.2).

        Returns
        -------
        ndarray, shape (3,)
            Desired body wrench ``(X, Y, N)``, N, N, N m.
        """
        eta = _vector3(eta, "eta")
        eta_ref = _vector3(eta_ref, "eta_ref")
        self.error = _body_pose_error(eta_ref, eta)
        if (nu is None) != (eta_ref_rate is None):
            raise ValueError("give both nu and eta_ref_rate, or neither")
        if nu is None:
            return self.pid.step(self.error)
        nu = _vector3(nu, "nu")
        rate = _vector3(eta_ref_rate, "eta_ref_rate")
        c, s = np.cos(eta[2]), np.sin(eta[2])
        error_rate = np.array(
            [c * rate[0] + s * rate[1] - nu[0], -s * rate[0] + c * rate[1] - nu[1], rate[2] - nu[2]]
        )
        return self.pid.step(self.error, error_rate)


class _Follower:
    """Shared construction, output scaling and logging of the three methods."""

    def __init__(self, pid: PID, formation: FormationController, *, output="acceleration", mass=None):
        self.pid = _check_pid(pid)
        if not isinstance(formation, FormationController):
            raise TypeError(
                "formation must be a lfmujoco.controllers.formation.FormationController, "
                f"got {type(formation).__name__}"
            )
        self.formation = formation
        if output not in _OUTPUTS:
            raise ValueError(f"output must be one of {_OUTPUTS}, got {output!r}")
        self.output = output
        if mass is None:
            if output == "acceleration":
                raise ValueError(
                    'mass is required when output="acceleration": give the three '
                    "positive entries of M = diag(m_u, m_v, I_r), kg, kg, kg m^2"
                )
            self.mass = None
        else:
            try:
                m = np.asarray(mass, dtype=float)
            except (TypeError, ValueError):
                raise TypeError(f"mass must be 3 real numbers, got {mass!r}") from None
            if m.shape != (3,) or not np.all(np.isfinite(m)) or np.any(m <= 0):
                raise ValueError(
                    f"mass must be 3 finite positive numbers (kg, kg, kg m^2), got {m.tolist()}"
                )
            self.mass = m.copy()
        # Per-axis factor from PID output to wrench: 1 for force, M for acceleration.
        self._scale = self.mass if output == "acceleration" else np.ones(3)
        self.reset()

    def _reset_common(self) -> None:
        self.pid.reset()
        self.formation.reset()
        self.error = np.full(3, np.nan)
        self.desired_velocity = np.full(3, np.nan)
        self.desired_pose = np.full(3, np.nan)

    def _inputs(self, leader_eta, leader_nu, follower_eta, follower_nu):
        return (
            _vector3(leader_eta, "leader_eta"),
            _vector3(leader_nu, "leader_nu"),
            _vector3(follower_eta, "follower_eta"),
            _vector3(follower_nu, "follower_nu"),
        )

    def _finish(self, eta_l: np.ndarray, error: np.ndarray) -> np.ndarray:
        # eq. (34) pose for the position-RMSE metric, whatever the method.
        self.desired_pose = desired_follower_pose(eta_l, self.formation.chi_desired)
        self.error = error
        return self._scale * self.pid.step(error)


class FollowerMethod1(_Follower):
    """Method 1: PID on the velocity error ``nu_d - nu_F``.

    Parameters
    ----------
    pid : PID
        3-axis PID (surge, sway, yaw) on the velocity error (Table 6 follower:
        Kp = (5, 5, 5), Ki = (3, 5, 0), Kd = (10, 10, 1)).
    formation : FormationController
        Gives ``nu_d`` by eq. (32)-(33).
    output : {"acceleration", "force"}, optional
        Gain interpretation, see the module docstring. Default ``"acceleration"``.
    mass : array_like, shape (3,), optional
        M = diag(753, 762, 107.31) kg, kg, kg m^2; required for
        ``"acceleration"``, ignored for ``"force"``.

    Attributes
    ----------
    desired_velocity : ndarray, shape (3,)
        ``nu_d`` of the last step, m/s, m/s, rad/s.
    desired_pose : ndarray, shape (3,)
        Eq. (34) pose from the leader's current pose, m, m, rad.
    error : ndarray, shape (3,)
        Velocity error of the last step, m/s, m/s, rad/s.
    """

    def reset(self) -> None:
        """Reset the PID and the formation controller."""
        self._reset_common()

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        """Body wrench for the current leader and follower states.

        Parameters
        ----------
        leader_eta, follower_eta : array_like, shape (3,)
            Poses, m, m, rad.
        leader_nu, follower_nu : array_like, shape (3,)
            Body velocities, m/s, m/s, rad/s.

        Returns
        -------
        ndarray, shape (3,)
            Desired follower body wrench ``(X, Y, N)``, N, N, N m.
        """
        eta_l, nu_l, eta_f, nu_f = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        self.desired_velocity = self.formation.step(eta_l, nu_l, eta_f)
        return self._finish(eta_l, self.desired_velocity - nu_f)


class FollowerMethod2(_Follower):
    """Method 2: ``nu_d`` integrated through the kinematics to a desired pose.

    The desired pose is the forward-Euler integral of eq. (4) driven by the
    formation controller's ``nu_d``, started at the follower pose given to
    :meth:`reset`: at step ``k`` the PID acts on ``eta_d,k`` and then
    ``eta_d,k+1 = eta_d,k + dt J(psi_d,k) nu_d,k`` (the output of a
    forward-Euler discrete integrator is its state before the update).

    Parameters
    ----------
    pid, formation, output, mass
        As for :class:`FollowerMethod1`; here the PID acts on the pose error in
        the follower body frame (Table 3: Kp = 5, Ki = 0, Kd = 5). ``dt`` is
        taken from ``pid.dt``.

    Attributes
    ----------
    integrated_pose : ndarray, shape (3,)
        Desired pose from the kinematic integration, to be used at the next
        step, m, m, rad.
    desired_velocity, desired_pose, error
        As for :class:`FollowerMethod1`; ``error`` is the body-frame pose error.
    """

    def reset(self, follower_eta=None) -> None:
        """Reset and start the kinematic integration.

        Parameters
        ----------
        follower_eta : array_like, shape (3,), optional
            Follower pose at the start, m, m, rad. ``None`` takes the follower
            pose passed to the first :meth:`step`.
        """
        self._reset_common()
        self.integrated_pose = (
            None if follower_eta is None else _vector3(follower_eta, "follower_eta").copy()
        )

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        """Body wrench for the current leader and follower states.

        Parameters and return value as for :meth:`FollowerMethod1.step`.
        """
        eta_l, nu_l, eta_f, _ = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        if self.integrated_pose is None:
            self.integrated_pose = eta_f.copy()
        eta_d = self.integrated_pose
        nu_d = self.formation.step(eta_l, nu_l, eta_f)
        self.desired_velocity = nu_d
        error = _body_pose_error(eta_d, eta_f)
        c, s = np.cos(eta_d[2]), np.sin(eta_d[2])
        eta_dot = np.array([c * nu_d[0] - s * nu_d[1], s * nu_d[0] + c * nu_d[1], nu_d[2]])  # eq. (1)-(3)
        next_pose = eta_d + self.pid.dt * eta_dot
        next_pose[2] = wrap_angle(next_pose[2])
        self.integrated_pose = next_pose
        return self._finish(eta_l, error)


class FollowerMethod3(_Follower):
    """Method 3: PID on the error to the eq. (34) pose.

    Parameters
    ----------
    pid, formation, output, mass
        As for :class:`FollowerMethod1`; here the PID acts on the pose error in
        the follower body frame, and the desired pose is eq. (34) with
        ``formation.chi_desired`` (heading ``psi_L - psi_LF,d``).

    Attributes
    ----------
    desired_velocity : ndarray, shape (3,)
        The formation controller's ``nu_d`` (for logging only; not used).
    desired_pose, error
        As for :class:`FollowerMethod1`; ``error`` is the body-frame pose error.
    """

    def reset(self) -> None:
        """Reset the PID and the formation controller."""
        self._reset_common()

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        """Body wrench for the current leader and follower states.

        Parameters and return value as for :meth:`FollowerMethod1.step`.
        """
        eta_l, nu_l, eta_f, _ = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        self.desired_velocity = self.formation.step(eta_l, nu_l, eta_f)
        eta_d = desired_follower_pose(eta_l, self.formation.chi_desired)
        return self._finish(eta_l, _body_pose_error(eta_d, eta_f))


class StationKeeping(_Follower):
    """Formation control switched off: the follower holds the pose it started at,
    whatever the leader does. A negative control for the payload checker.

    The formation controller still runs, for logging ``desired_velocity``; the PID
    acts on the pose error to the start pose, in the follower body frame.
    """

    def reset(self) -> None:
        self._reset_common()
        self.station = None

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        eta_l, nu_l, eta_f, _ = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        if self.station is None:
            self.station = eta_f.copy()
        self.desired_velocity = self.formation.step(eta_l, nu_l, eta_f)
        return self._finish(eta_l, _body_pose_error(self.station, eta_f))
