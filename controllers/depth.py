"""Depth and roll hold through the vertical thrusters (2 and 3).

The paper controls the horizontal plane only. In 6DOF the cables pull the hulls
down and sideways, so each hull holds its depth and stays level with two PIDs whose
output is the (heave N, roll N m) request for the vertical block of T_a. Pitch has
no actuator (the pitch row of T_a is zero) and is left to the hydrostatic righting
moment.

Example
-------
>>> hold = DepthRollHold(heave=(400.0, 20.0, 800.0), roll=(300.0, 0.0, 400.0), dt=0.1)
>>> bool(hold.step(z=-0.1, z_desired=0.0, roll=0.0)[0] > 0)   # too deep: push up
True
"""

from __future__ import annotations

import numpy as np

from lfmujoco.controllers.pid import PID

__all__ = ["DepthRollHold"]


class DepthRollHold:
    """Two PIDs: heave on the depth error (z up), roll on the roll angle.

    Parameters
    ----------
    heave : (kp N/m, ki N/(m s), kd N s/m)
    roll : (kp, ki, kd) in N m per rad, rad s, rad/s
    dt : float
        Control period, s.
    """

    def __init__(self, heave, roll, dt: float):
        gains = np.array([heave, roll], dtype=float)
        if gains.shape != (2, 3):
            raise ValueError(f"heave and roll must each be (kp, ki, kd), got {heave!r}, {roll!r}")
        # No derivative kick at the first step: the hull starts at its depth.
        self.pid = PID(kp=gains[:, 0], ki=gains[:, 1], kd=gains[:, 2], dt=dt, first_step="hold")

    def reset(self) -> None:
        self.pid.reset()

    def step(self, z: float, z_desired: float, roll: float) -> np.ndarray:
        """(heave N, roll N m) in the body frame for world depth z (m, up) and roll (rad)."""
        return self.pid.step([z_desired - z, -roll])
