"""Leader and follower controllers of Section 3 (Figure 3).

Each controller holds a 3-axis :class:`~lfmujoco.controllers.pid.PID` (surge, sway,
yaw) and returns the desired body wrench ``tau_d = (X, Y, N)`` (N, N, N m) that the
caller passes on to thrust allocation and saturation. Inputs may carry leading
batch axes, ``(..., 3)``: runs, and followers within a run.

- :class:`LeaderController`: PID on the pose error, with the earth-frame
  position error rotated into the leader's body frame. The output is a force
  (this reproduces the paper's leader to the printed digits, docs/reproduction.md).
- :class:`FollowerMethod1`: PID on the velocity error ``nu_d - nu_F``, where
  ``nu_d`` comes from the formation controller, eq. (32)-(33).
- :class:`FollowerMethod2`: ``nu_d`` is integrated through the follower
  kinematics, eq. (1)-(3), to a desired pose; PID on the pose error.
- :class:`FollowerMethod3`: desired pose from eq. (34); PID on the pose error.
- :class:`StationKeeping`: formation control off, a negative control.

Gain interpretation of the followers (named option ``output``)
--------------------------------------------------------------
``"force"``: the PID output is the body force/moment (N, N m).
``"acceleration"`` (default): the PID output is a body acceleration (m/s^2,
rad/s^2), multiplied per axis by ``mass`` = M = M_RB + M_A =
diag(753, 762, 107.31) kg, kg, kg m^2 (eq. (7)-(8)). The printed follower gains
of Tables 3, 6 and 9 fail Routh-Hurwitz as force for Method 1 (see
:mod:`lfmujoco.controllers.stability` and ``docs/follower-gains.md``). With the raw
backward-difference derivative the sampled "acceleration" loop of Method 1 is
unstable when ``Kd >= 1``; use the PID's ``derivative_filter_tau`` (about 1 s at
dt = 0.1 s) with that reading.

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

from lfmujoco import validation
from lfmujoco.controllers.formation import FormationController, desired_follower_pose, desired_pose, vec3
from lfmujoco.controllers.pid import PID
from lfmujoco.kinematics import broadcast_shape, earth_to_body, eta_dot, wrap_angle

__all__ = ["LeaderController", "FollowerMethod1", "FollowerMethod2", "FollowerMethod3", "StationKeeping",
           "body_pose_error"]

_OUTPUTS = ("force", "acceleration")


def _check_pid(pid) -> PID:
    if not isinstance(pid, PID):
        raise TypeError(f"pid must be a lfmujoco.controllers.pid.PID, got {type(pid).__name__}")
    if pid.n != 3:
        raise ValueError(f"pid must have 3 axes (surge, sway, yaw), got {pid.n}")
    return pid


def body_pose_error(eta_ref, eta) -> np.ndarray:
    """Pose error (..., 3) with the position part in the body frame of ``eta``.

    ``e_xy = R(psi)' (p_ref - p)`` (inverse of eq. (1)-(2)) and ``e_psi = wrap(psi_ref - psi)``.
    """
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    dx, dy = eta_ref[..., 0] - eta[..., 0], eta_ref[..., 1] - eta[..., 1]
    out = np.empty(broadcast_shape(eta_ref.shape, eta.shape))
    out[..., 0] = c * dx + s * dy
    out[..., 1] = -s * dx + c * dy
    out[..., 2] = wrap_angle(eta_ref[..., 2] - eta[..., 2])
    return out


class LeaderController:
    """PID tracking of a pose reference by the leader.

    Parameters
    ----------
    pid : PID
        3-axis PID (surge, sway, yaw); its output is the body force/moment
        (Table 6 leader: Kp = (10, 20, 5), Ki = 0, Kd = (30, 30, 1)).

    Attributes
    ----------
    error : ndarray, shape (..., 3)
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
        """Body wrench ``(X, Y, N)`` (N, N, N m) that drives the leader towards ``eta_ref``.

        Parameters
        ----------
        eta, eta_ref : array_like, shape (..., 3)
            Leader pose and reference pose ``(x, y, psi)``, m, m, rad.
        nu, eta_ref_rate : array_like, shape (..., 3), optional
            Body velocity and earth-frame reference rate. When both are given, the
            derivative term uses the error rate ``R(psi)' p_ref_dot - (u, v)`` and
            ``psi_ref_dot - r`` instead of differencing the pose error: with a Kalman
            filter this is "the velocities as estimated by the KF" (Sec. 7.2).
        """
        eta = vec3(eta, "eta")
        eta_ref = vec3(eta_ref, "eta_ref")
        self.error = body_pose_error(eta_ref, eta)
        if (nu is None) != (eta_ref_rate is None):
            raise ValueError("give both nu and eta_ref_rate, or neither")
        if nu is None:
            return self.pid.step(self.error)
        nu = vec3(nu, "nu")
        rate = vec3(eta_ref_rate, "eta_ref_rate")
        xy = earth_to_body(eta[..., 2], rate[..., :2]) - nu[..., :2]
        error_rate = np.concatenate([xy, (rate[..., 2] - nu[..., 2])[..., None]], axis=-1)
        return self.pid.step(self.error, np.broadcast_to(error_rate, self.error.shape))

    def feedback(self, wrench_delivered) -> None:
        """The part of the last wrench the thrusters delivered (anti-windup)."""
        self.pid.feedback(wrench_delivered)

    def reset_rows(self, rows) -> None:
        """Reset some runs of a batch (a mask over the first axis)."""
        self.pid.reset_rows(rows)


def _forget_rows(state, rows):
    """``state`` (n_runs, ...) with the rows of ``rows`` set to NaN: taken afresh next step."""
    if state is None:
        return None
    m = np.asarray(rows, bool).reshape((-1,) + (1,) * (state.ndim - 1))
    return np.where(m, np.nan, state)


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
        self.output = validation.choice(output, "output", _OUTPUTS)
        if mass is None:
            if output == "acceleration":
                raise ValueError(
                    'mass is required when output="acceleration": give the three '
                    "positive entries of M = diag(m_u, m_v, I_r), kg, kg, kg m^2"
                )
            self.mass = None
        else:
            m = np.asarray(mass, dtype=float)
            # (3,), or (n_followers, 3) for followers of different vehicles
            m = validation.array(mass, "mass", (3,) if m.ndim < 2 else (m.shape[0], 3), minimum=0.0, strictly=True)
            self.mass = m
        # Per-axis factor from PID output to wrench: 1 for force, M for acceleration.
        self._scale = self.mass if output == "acceleration" else np.ones(3)
        self.reset()

    def _reset_common(self) -> None:
        self.pid.reset()
        self.formation.reset()
        self.error = np.full(3, np.nan)
        self.desired_velocity = np.full(3, np.nan)
        self.desired_pose = np.full(3, np.nan)

    @staticmethod
    def _inputs(leader_eta, leader_nu, follower_eta, follower_nu):
        return (
            vec3(leader_eta, "leader_eta"),
            vec3(leader_nu, "leader_nu"),
            vec3(follower_eta, "follower_eta"),
            vec3(follower_nu, "follower_nu"),
        )

    def _finish(self, eta_l: np.ndarray, error: np.ndarray) -> np.ndarray:
        # eq. (34) pose for the position-RMSE metric, whatever the method.
        self.desired_pose = desired_pose(eta_l, self.formation.chi_desired)
        self.error = error
        return self._scale * self.pid.step(error)

    def feedback(self, wrench_delivered) -> None:
        """The part of the last wrench the thrusters delivered (anti-windup)."""
        self.pid.feedback(np.asarray(wrench_delivered, dtype=float) / self._scale)

    def reset_rows(self, rows) -> None:
        """Reset some runs of a batch (a mask over the first axis)."""
        self.pid.reset_rows(rows)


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
        M = diag(753, 762, 107.31) kg, kg, kg m^2; required for ``"acceleration"``.

    Attributes
    ----------
    desired_velocity : ndarray, shape (..., 3)
        ``nu_d`` of the last step, m/s, m/s, rad/s.
    desired_pose : ndarray, shape (..., 3)
        Eq. (34) pose from the leader's current pose, m, m, rad.
    error : ndarray, shape (..., 3)
        Velocity error of the last step, m/s, m/s, rad/s.
    """

    def reset(self) -> None:
        """Reset the PID and the formation controller."""
        self._reset_common()

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        """Desired follower body wrench ``(X, Y, N)`` (N, N, N m) for the current states.

        Parameters
        ----------
        leader_eta, follower_eta : array_like, shape (..., 3)
            Poses, m, m, rad.
        leader_nu, follower_nu : array_like, shape (..., 3)
            Body velocities, m/s, m/s, rad/s.
        """
        eta_l, nu_l, eta_f, nu_f = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        self.desired_velocity = self.formation.step_unchecked(eta_l, nu_l, eta_f)
        return self._finish(eta_l, self.desired_velocity - nu_f)


class FollowerMethod2(_Follower):
    """Method 2: ``nu_d`` integrated through the kinematics to a desired pose.

    The desired pose is the forward-Euler integral of eq. (4) driven by the
    formation controller's ``nu_d``, started at the follower pose given to
    :meth:`reset`: at step ``k`` the PID acts on ``eta_d,k`` and then
    ``eta_d,k+1 = eta_d,k + dt J(psi_d,k) nu_d,k``.

    Parameters
    ----------
    pid, formation, output, mass
        As for :class:`FollowerMethod1`; here the PID acts on the pose error in
        the follower body frame (Table 3: Kp = 5, Ki = 0, Kd = 5). ``dt`` is
        taken from ``pid.dt``.

    Attributes
    ----------
    integrated_pose : ndarray, shape (..., 3)
        Desired pose from the kinematic integration, for the next step.
    """

    def reset(self, follower_eta=None) -> None:
        """Reset and start the kinematic integration at ``follower_eta`` (default:
        the follower pose passed to the first :meth:`step`)."""
        self._reset_common()
        self.integrated_pose = None if follower_eta is None else vec3(follower_eta, "follower_eta").copy()

    def reset_rows(self, rows) -> None:
        super().reset_rows(rows)
        self.integrated_pose = _forget_rows(self.integrated_pose, rows)

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        """Body wrench for the current states; as :meth:`FollowerMethod1.step`."""
        eta_l, nu_l, eta_f, _ = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        if self.integrated_pose is None:
            self.integrated_pose = eta_f.copy()
        elif np.isnan(self.integrated_pose).any():  # runs reset: they start from where they are
            self.integrated_pose = np.where(np.isnan(self.integrated_pose), eta_f, self.integrated_pose)
        eta_d = self.integrated_pose
        nu_d = self.formation.step_unchecked(eta_l, nu_l, eta_f)
        self.desired_velocity = nu_d
        error = body_pose_error(eta_d, eta_f)
        next_pose = eta_d + self.pid.dt * eta_dot(eta_d, nu_d)  # eq. (1)-(3), forward Euler
        next_pose[..., 2] = wrap_angle(next_pose[..., 2])
        self.integrated_pose = next_pose
        return self._finish(eta_l, error)


class FollowerMethod3(_Follower):
    """Method 3: PID on the pose error to the eq. (34) pose.

    ``desired_velocity`` is the formation controller's ``nu_d``, logged only.
    """

    def reset(self) -> None:
        """Reset the PID and the formation controller."""
        self._reset_common()

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        """Body wrench for the current states; as :meth:`FollowerMethod1.step`."""
        eta_l, nu_l, eta_f, _ = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        self.desired_velocity = self.formation.step_unchecked(eta_l, nu_l, eta_f)
        eta_d = desired_pose(eta_l, self.formation.chi_desired)
        return self._finish(eta_l, body_pose_error(eta_d, eta_f))


class StationKeeping(_Follower):
    """Formation control switched off: the follower holds the pose it started at,
    whatever the leader does. A negative control for the payload verdict.

    The formation controller still runs, for logging ``desired_velocity``; the PID
    acts on the pose error to the start pose, in the follower body frame.
    """

    def reset(self) -> None:
        self._reset_common()
        self.station = None

    def reset_rows(self, rows) -> None:
        super().reset_rows(rows)
        self.station = _forget_rows(self.station, rows)

    def step(self, leader_eta, leader_nu, follower_eta, follower_nu) -> np.ndarray:
        eta_l, nu_l, eta_f, _ = self._inputs(leader_eta, leader_nu, follower_eta, follower_nu)
        if self.station is None:
            self.station = eta_f.copy()
        elif np.isnan(self.station).any():
            self.station = np.where(np.isnan(self.station), eta_f, self.station)
        self.desired_velocity = self.formation.step_unchecked(eta_l, nu_l, eta_f)
        return self._finish(eta_l, body_pose_error(self.station, eta_f))
