"""The thrusters as the compiled model has them: which actuators and sites they are, and
the allocation matrix T_a they give (paper eq. (13)-(16)). Their dynamics (the lag, slew,
dead band and reverse limit) and their faults are the thruster model's,
:mod:`lfmujoco.controllers.thruster_model`, whose response also writes the actuators'
filter (:func:`lfmujoco.scene.build_scene`); their power is :mod:`lfmujoco.metrics.energy`'s.

Where this sits: **lfmujoco/ reads and drives MuJoCo; controllers/ is pure NumPy and
never imports mujoco.** This module reads the thruster geometry from the model, so it
lives here; the allocator that inverts T_a, :mod:`lfmujoco.controllers.allocation`,
works on the plain array it returns and can be tested without a physics engine. The
matrix is computed from the model's thruster sites, so the model and the controller
cannot drift apart (STYLE 5).

T_a maps the five thruster forces f (N) to the body wrench tau = T_a f (eq. 13),
ordered surge, sway, heave, roll, pitch, yaw (N, N m). Each column is the
thruster's unit direction d and its moment r x d about the hull's CO, both read
from the thruster site in the compiled model.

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

__all__ = ["N_THRUSTERS", "thruster_ids", "thrust_allocation_matrix", "hull_thrusters"]

N_THRUSTERS = 5  # per hull: 1, 4 and 5 horizontal, 2 and 3 vertical (eq. 16)


def hull_thrusters(model: mujoco.MjModel, hull: str) -> np.ndarray:
    """The site actuators on ``hull``'s body ``{hull}/hull``, in their order in the model:
    any vehicle's thrusters (lfmujoco.vehicles), ids (n,)."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{hull}/hull")
    if body < 0:
        raise ValueError(f"the model has no hull {hull!r} (body '{hull}/hull')")
    site = mujoco.mjtTrn.mjTRN_SITE
    return np.array([a for a in range(model.nu) if model.actuator_trntype[a] == site
                     and model.site_bodyid[model.actuator_trnid[a, 0]] == body], dtype=np.int64)


def thruster_ids(model: mujoco.MjModel, hulls) -> tuple[np.ndarray, np.ndarray]:
    """The actuators ``{hull}/thruster1..5`` of each of ``hulls`` and the sites they push at.

    The one place the thrusters are looked up in a model: the allocation matrix, the
    simulation's commands and the rendered arrows all read them here.

    Parameters
    ----------
    model : mujoco.MjModel
    hulls : sequence of str
        Hull names, e.g. ``("leader", "follower")``.

    Returns
    -------
    actuators, sites : ndarray of int, shape (n_hulls, 5)
        Model ids, thruster 1 to 5 in the paper's order.

    Raises
    ------
    ValueError
        If a hull lacks one of its thrusters, or one is not a site actuator.
    """
    def _other_layout(h) -> bool:  # a library vehicle's hull: not Minerva's five
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{h}/hull") < 0:
            return False  # no such hull: the named lookup below says so
        return len(hull_thrusters(model, h)) != N_THRUSTERS or mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{h}/thruster1") < 0

    if any(_other_layout(h) for h in hulls):
        return _layout_ids(model, hulls)  # a team with a library vehicle: each hull its own thrusters
    actuators = []
    for hull in hulls:
        for i in range(1, N_THRUSTERS + 1):
            name = f"{hull}/thruster{i}"
            act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if act < 0:
                raise ValueError(f"hull {hull!r} has no actuator {name!r} in the model")
            if model.actuator_trntype[act] != mujoco.mjtTrn.mjTRN_SITE:
                raise ValueError(f"actuator {name!r} must be a site actuator")
            actuators.append(act)
    actuators = np.array(actuators, dtype=np.int64).reshape(len(hulls), N_THRUSTERS)
    return actuators, model.actuator_trnid[actuators, 0]


def _layout_ids(model, hulls) -> tuple[np.ndarray, np.ndarray]:
    """(actuators, sites), (n_hulls, n_max), of hulls with any thruster count: each hull's
    site actuators in model order, padded with -1 to the most any hull has."""
    per = [hull_thrusters(model, h) for h in hulls]
    n_max = max(len(p) for p in per)
    actuators = np.full((len(hulls), n_max), -1, dtype=np.int64)
    for i, p in enumerate(per):
        actuators[i, : len(p)] = p
    sites = np.where(actuators >= 0, model.actuator_trnid[np.maximum(actuators, 0), 0], -1)
    return actuators, sites


def thrust_allocation_matrix(model: mujoco.MjModel, hull: str) -> np.ndarray:
    """The 6xn T_a of ``hull`` (e.g. ``"leader"``), from its thruster sites (6x5 for Minerva).

    Raises
    ------
    ValueError
        If ``hull`` has no thrusters ``{hull}/thruster1..5`` in the model, or their
        sites are not on its body ``{hull}/hull``.
    """
    columns = []
    actuators, sites = thruster_ids(model, [hull])
    for i, (act, site) in enumerate(zip(actuators[0], sites[0]), start=1):
        if act < 0:
            continue
        body = model.site_bodyid[site]
        if model.body(body).name != f"{hull}/hull":
            raise ValueError(f"thruster site of '{hull}/thruster{i}' must sit on body '{hull}/hull'")
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.site_quat[site])
        rot = rot.reshape(3, 3)  # site -> body
        gear = model.actuator_gear[act]
        force = rot @ gear[:3]
        torque = rot @ gear[3:] + np.cross(model.site_pos[site], force)  # about the CO
        columns.append(np.concatenate([force, torque]))
    return np.array(columns).T
