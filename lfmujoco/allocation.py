"""Thrust allocation matrices computed from the compiled model (paper eq. (13)-(16)).

T_a maps the five thruster forces f (N) to the body wrench tau = T_a f (eq. 13),
ordered surge, sway, heave, roll, pitch, yaw (N, N m). Each column is the
thruster's unit direction d and its moment r x d about the hull's CO, both read
from the thruster site in the compiled model, so the model and the controller
cannot drift apart.

Compared with the paper's eq. (15)/(16): our surge, sway, heave and roll rows equal
the printed ones entry for entry (with z up, the vertical thrusters push up and the
heave row reads +1). The yaw row differs in one entry: the paper prints
l_x4 s(sigma) + l_y4 c(sigma) = +0.2017 m for thruster 4, but r x F at thruster 4's
position (-0.54, 0.3) along (c sigma, -s sigma) is l_x4 (-s sigma) - l_y4 c sigma
= -0.2017 m. Thruster 5 has +0.2017 m, as printed. The paper's row gives both axial
thrusters the same yaw arm, which cannot be: they sit symmetrically about the
centreline and push almost parallel.
"""

from __future__ import annotations

from lfmujoco._mujoco import mujoco
import numpy as np

from lfmujoco.controllers.allocation import HORIZONTAL, VERTICAL

__all__ = ["thrust_allocation_matrix", "HORIZONTAL", "VERTICAL"]


def thrust_allocation_matrix(model: mujoco.MjModel, hull: str) -> np.ndarray:
    """The 6x5 T_a of ``hull`` (e.g. ``"leader"``), from its thruster sites.

    Raises
    ------
    ValueError
        If ``hull`` has no thrusters ``{hull}/thruster1..5`` in the model.
    """
    columns = []
    for i in range(1, 6):
        name = f"{hull}/thruster{i}"
        act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if act < 0:
            raise ValueError(f"hull {hull!r} has no actuator {name!r} in the model")
        if model.actuator_trntype[act] != mujoco.mjtTrn.mjTRN_SITE:
            raise ValueError(f"actuator {name!r} must be a site actuator")
        site = model.actuator_trnid[act, 0]
        body = model.site_bodyid[site]
        if model.body(body).name != f"{hull}/hull":
            raise ValueError(f"thruster site of {name!r} must sit on body '{hull}/hull'")
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.site_quat[site])
        rot = rot.reshape(3, 3)  # site -> body
        gear = model.actuator_gear[act]
        force = rot @ gear[:3]
        torque = rot @ gear[3:] + np.cross(model.site_pos[site], force)  # about the CO
        columns.append(np.concatenate([force, torque]))
    return np.array(columns).T
