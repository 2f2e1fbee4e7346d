"""Hydrodynamic and hydrostatic forces, applied through ``mujoco.set_mjcb_passive``.

Per body, in 6DOF and in the body frame (Fossen's notation, paper eq. (5) with
nu replaced by the relative velocity nu_r = nu - nu_c, Sec. 7.2):

    tau_hydro = -(D_L + D_Q |nu_r|) nu_r          damping, eq. (9)-(10)
              - dM_A nu_dot                       added-mass remainder
              + buoyancy at the COB, and the weight of the folded-in added mass
                cancelled, which together give g(eta)

The added mass that is the same on every translational axis is folded into the
body's MuJoCo mass and inertia (exact and stable). Only the small anisotropic
remainder dM_A (Minerva: 9 kg sway, 33 kg heave) is applied explicitly, from the
previous step's acceleration: that one-step lag is stable because dM_A is far below
the body mass (facts file §3). MuJoCo's gravity acts on the folded mass, so the
callback pushes (m_folded - m_dry) g back up at the COM; with the buoyancy rho g V
at the COB this leaves the true net weight and the righting moment.

The sea current is ``model.opt.wind`` (world frame, m/s): one source of truth.
MuJoCo's own fluid model stays off (``opt.density = opt.viscosity = 0``).

Python callbacks are process-global. :class:`Hydrodynamics` registers itself in a
module dispatcher keyed by model, inside a context manager, so two simulations in
one process each get only their own forces, and the callback is removed when the
last one leaves.

Example
-------
>>> import mujoco
>>> from lfmujoco.scene import build_scene
>>> from lfmujoco.hydro import Hydrodynamics
>>> scene = build_scene(1, payload=False)
>>> data = mujoco.MjData(scene.model)
>>> with Hydrodynamics(scene.model, scene.hydro_bodies):
...     mujoco.mj_step(scene.model, data)
"""

from __future__ import annotations

import contextlib
from typing import Sequence

from lfmujoco._mujoco import mujoco
import numpy as np

from lfmujoco.scene import HydroBody

__all__ = ["Hydrodynamics", "installed_models"]

_REGISTRY: dict[int, "Hydrodynamics"] = {}
_UP = np.array([0.0, 0.0, 1.0])  # buoyancy acts against MuJoCo's default gravity


def _dispatch(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    hydro = _REGISTRY.get(id(m))
    if hydro is not None and hydro.model is m:
        hydro(m, d)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b for (n, 3) arrays; np.cross is several times slower at this size."""
    return np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )


def _apply(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise rot[i] @ v[i] for (n, 3, 3) and (n, 3)."""
    return (rot @ v[:, :, None])[:, :, 0]


def installed_models() -> int:
    """How many models currently have hydrodynamics installed."""
    return len(_REGISTRY)


class Hydrodynamics(contextlib.AbstractContextManager):
    """Vectorised hydrodynamics for the free bodies of one model.

    Parameters
    ----------
    model : mujoco.MjModel
    bodies : sequence of lfmujoco.scene.HydroBody
        Each names a body whose kinematic-tree root has a free joint.
    """

    def __init__(self, model: mujoco.MjModel, bodies: Sequence[HydroBody]):
        self.model = model
        self.bodies = tuple(bodies)
        ids = []
        for b in self.bodies:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b.name)
            if bid < 0:
                known = [model.body(i).name for i in range(1, model.nbody)]
                raise ValueError(f"body name {b.name!r} is not in the model; known bodies: {known}")
            if b.dry_mass <= 0:
                raise ValueError(f"dry_mass of {b.name!r} must be positive, got {b.dry_mass}")
            ids.append(bid)
        self.body_ids = np.array(ids, dtype=int)
        roots = model.body_rootid[self.body_ids]
        jnt = model.body_jntadr[roots]
        if np.any(jnt < 0) or np.any(model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE):
            raise ValueError("every hydrodynamic body must hang from a free joint at its tree root")
        self.root_ids = roots
        dof = model.jnt_dofadr[jnt]
        self._dof_lin = dof[:, None] + np.arange(3)
        self._dof_ang = dof[:, None] + np.arange(3, 6)
        self.dry_mass = np.array([b.dry_mass for b in self.bodies])
        self.buoyancy = np.array([b.buoyancy for b in self.bodies])
        self.cob = np.array([b.cob for b in self.bodies])
        self.d_lin = np.array([b.linear_damping for b in self.bodies])
        self.d_quad = np.array([b.quadratic_damping for b in self.bodies])
        self.dm_added = np.array([b.added_mass_remainder for b in self.bodies])
        # Weight MuJoCo applies beyond the dry weight, because of the folded added mass.
        self.folded_mass = model.body_subtreemass[self.body_ids].copy()
        self._fold_weight = self.folded_mass - self.dry_mass
        self._unique_roots = len(set(roots.tolist())) == len(roots)
        self.active = False

    # -- the callback -------------------------------------------------------------
    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        d.qfrc_passive[:] += self.generalized_force(d)

    def body_wrench(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World-frame force and torque about each body origin, and the origins.

        Returns (force (n,3) N, torque (n,3) N m, origin (n,3) m).
        """
        ids = self.body_ids
        rot = d.xmat[ids].reshape(-1, 3, 3)  # body -> world
        rot_t = rot.transpose(0, 2, 1)
        origin = d.xpos[ids]
        # Spatial velocity: cvel is (angular, linear) at the root subtree COM, world frame.
        cvel = d.cvel[ids]
        omega_w = cvel[:, :3]
        vel_w = cvel[:, 3:] + _cross(omega_w, origin - d.subtree_com[self.root_ids])
        lin_b = _apply(rot_t, vel_w)  # R' v
        omega_b = _apply(rot_t, omega_w)
        rel_b = np.concatenate([_apply(rot_t, vel_w - self.model.opt.wind), omega_b], axis=1)
        # Damping, eq. (9)-(10) on nu_r: -(D_L + D_Q |nu_r|) nu_r.
        damp_b = -(self.d_lin + self.d_quad * np.abs(rel_b)) * rel_b
        # Added-mass remainder from the last step's acceleration of the origin:
        # body-frame nu_dot = R' a - omega x nu.
        nudot_b = _apply(rot_t, d.qacc[self._dof_lin]) - _cross(omega_b, lin_b)
        force = _apply(rot, damp_b[:, :3] - self.dm_added * nudot_b)
        torque = _apply(rot, damp_b[:, 3:])
        # Hydrostatics: buoyancy at the COB; cancel gravity on the folded added mass.
        f_buoy = self.buoyancy[:, None] * _UP
        f_fold = self._fold_weight[:, None] * -self.model.opt.gravity
        torque += _cross(_apply(rot, self.cob), f_buoy) + _cross(d.xipos[ids] - origin, f_fold)
        return force + f_buoy + f_fold, torque, origin

    def generalized_force(self, d: mujoco.MjData) -> np.ndarray:
        """The hydrodynamic and hydrostatic qfrc (nv,) for the current state."""
        force, torque, origin = self.body_wrench(d)
        root_rot_t = d.xmat[self.root_ids].reshape(-1, 3, 3).transpose(0, 2, 1)
        # Free joint: linear dofs take the world force; angular dofs take the torque
        # about the root origin, in the root frame.
        torque_root = torque + _cross(origin - d.xpos[self.root_ids], force)
        qfrc = np.zeros(self.model.nv)
        if self._unique_roots:
            qfrc[self._dof_lin] = force
            qfrc[self._dof_ang] = _apply(root_rot_t, torque_root)
        else:
            np.add.at(qfrc, self._dof_lin, force)
            np.add.at(qfrc, self._dof_ang, _apply(root_rot_t, torque_root))
        return qfrc

    # -- installation -------------------------------------------------------------
    def __enter__(self) -> "Hydrodynamics":
        current = mujoco.get_mjcb_passive()
        if current is not None and current is not _dispatch:
            raise RuntimeError(
                "another passive-force callback is installed; lfmujoco will not replace it"
            )
        if id(self.model) in _REGISTRY:
            raise RuntimeError("hydrodynamics are already installed for this model")
        _REGISTRY[id(self.model)] = self
        mujoco.set_mjcb_passive(_dispatch)
        self.active = True
        return self

    def __exit__(self, *exc) -> None:
        if self.active:
            _REGISTRY.pop(id(self.model), None)
            self.active = False
            if not _REGISTRY:
                mujoco.set_mjcb_passive(None)
        return None
