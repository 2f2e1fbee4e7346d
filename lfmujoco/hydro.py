"""Hydrodynamic and hydrostatic forces: MuJoCo's passive-force callback, in C.

Per body, in 6DOF and in the body frame (Fossen 2011, Handbook of Marine Craft
Hydrodynamics and Motion Control, eq. (6.91) with the relative velocity
``nu_r = nu - nu_c`` of Sec. 10.3; the paper's eq. (5) with nu_r of its Sec. 7.2):

    tau = -(D_L + D_Q |nu_r|) nu_r           damping, eq. (9)-(10)
          - dA nu_dot                        added mass not folded into the body
          - C_A(nu_r) nu_r (the part the folded mass does not give), coriolis = "full"
          + g(eta)                           buoyancy at the COB, folded weight cancelled

The added mass that is the same on the three translational axes, and the
rotational added mass, are folded into the body's MuJoCo mass and inertia: exact
and stable (an explicit added-mass force from the last step's acceleration is
unstable once an entry exceeds the rigid-body one, and Minerva's yaw entry does:
57 > 50.31 kg m^2). MuJoCo's own rigid-body Coriolis terms of the folded mass then
carry that part of C_A. The small anisotropic remainder ``dA`` (Minerva: 9 kg sway,
33 kg heave) is applied from the last step's acceleration, and with
``coriolis = "full"`` the rest of C_A: ``-omega x (dA v_r) - dA (omega x c)`` on the
force and the Munk moment ``-v_r x (A v_r)``. ``"paper"`` drops them, as the paper's
eq. (11) does (its assumption 3).

The forces are computed in C (``lfmujoco/_hydro.c``, built at install time against
MuJoCo's headers) and installed as ``mjcb_passive`` through ctypes, so no Python
runs in the physics step and ``mujoco.batch`` can step many simulations on its
threads. The parameters live in each body's ``user`` data (:mod:`lfmujoco.scene`),
so a model carries its own hydrodynamics; a body whose first user value is not the
marker is left alone. :func:`generalized_force` is the same model in NumPy: the
reference the C is tested against, and the fallback when the extension could not
be built (a few times slower, run by run; a warning says so).

Example
-------
>>> from lfmujoco.scene import build_scene
>>> from lfmujoco.hydro import Hydrodynamics
>>> scene = build_scene(1, payload=False)
>>> data = mujoco.MjData(scene.model)
>>> with Hydrodynamics():
...     mujoco.mj_step(scene.model, data)
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
import warnings

import numpy as np

from lfmujoco._mujoco import mujoco
from lfmujoco.kinematics import mat_t_vec, mat_vec
from lfmujoco.scene import (CURRENT_MAGIC, HYDRO_MAGIC, HYDRO_USER, N_USER, WAVE_COLUMNS, WAVE_HEADER, WAVE_MAGIC,
                            wave_userdata_offset)

__all__ = ["Hydrodynamics", "generalized_force", "hydro_bodies", "engine", "check_model", "wave_block",
           "wave_kinematics"]

_FUNC = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
_lock = threading.Lock()
_users = 0
_callback = None  # what we installed (kept alive while installed)
_engine: str | None = None


def _load_c():
    """The C callback as a ctypes function, or None (with the reason) if unusable."""
    try:
        from lfmujoco import _hydro  # the C extension: optional (not built: the Python fallback)
    except ImportError as exc:
        return None, f"the C extension lfmujoco._hydro is not built ({exc})"
    lib = ctypes.CDLL(_hydro.__file__)
    built = int(lib.lfmujoco_header_version())
    running = int(mujoco.mj_version())
    if built != running:
        return None, (f"lfmujoco._hydro was built against MuJoCo {built} but {running} is loaded; reinstall "
                      "lfmujoco to rebuild it")
    return _FUNC(("lfmujoco_passive", lib)), None


def engine() -> str:
    """``"c"`` or ``"python"``: which implementation :class:`Hydrodynamics` installs."""
    global _engine
    if _engine is None:
        fn, why = _load_c()
        _engine = "c" if fn is not None else "python"
        if why:
            warnings.warn(f"{why}: using the Python hydrodynamics, run by run, about three times slower", RuntimeWarning,
                          stacklevel=2)
    return _engine


def _python_callback(m, d):
    d.qfrc_passive[:] += generalized_force(m, d)


class Hydrodynamics(contextlib.AbstractContextManager):
    """Install the passive-force callback for the duration of a ``with`` block.

    The callback is process-global, as MuJoCo's callbacks are; it acts only on the
    bodies that carry lfmujoco's hydrodynamic user data, so other models are left
    alone. Nested and concurrent uses share one installation, removed when the last
    one leaves. Another callback already installed is never replaced: a
    ``RuntimeError`` says so.
    """

    def __init__(self, *, python: bool = False):
        self.python = python  # force the NumPy implementation (tests, benchmarks)
        self.active = False

    def __enter__(self) -> "Hydrodynamics":
        global _users, _callback
        with _lock:
            if _users == 0:
                current = mujoco.get_mjcb_passive()
                if current is not None:
                    raise RuntimeError("another passive-force callback is installed; lfmujoco will not replace it")
                if self.python or engine() == "python":
                    _callback = _python_callback  # plain mj_step only (SerialBatch), not mujoco.batch
                else:
                    _callback, _ = _load_c()
                mujoco.set_mjcb_passive(_callback)
            _users += 1
        self.active = True
        return self

    def __exit__(self, *exc) -> None:
        global _users, _callback
        if not self.active:
            return None
        with _lock:
            _users -= 1
            self.active = False
            if _users == 0:
                mujoco.set_mjcb_passive(None)
                _callback = None
        return None


def installed() -> bool:
    """Whether the callback is installed now."""
    return _users > 0


def python_installed() -> bool:
    """Whether the NumPy callback is the one installed now (plain mj_step only)."""
    return _users > 0 and _callback is _python_callback


# -- the model, in NumPy ----------------------------------------------------------------
def hydro_bodies(model) -> np.ndarray:
    """Ids of the bodies that carry hydrodynamic user data."""
    if model.nuser_body < N_USER:
        return np.zeros(0, int)
    return np.flatnonzero(model.body_user[:, HYDRO_USER["magic"]] == HYDRO_MAGIC)


def check_model(model) -> None:
    """Each hydrodynamic body must share the frame of the free joint at its tree root."""
    for b in hydro_bodies(model):
        root = model.body_rootid[b]
        jnt = model.body_jntadr[root]
        name = model.body(b).name
        if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"hydrodynamic body {name!r} must hang from a free joint at its tree root")
        if b != root and (model.body_parentid[b] != root or np.any(model.body_pos[b] != 0)
                          or np.any(model.body_quat[b] != [1, 0, 0, 0])):
            raise ValueError(f"hydrodynamic body {name!r} must share its root's frame (zero offset)")


def wave_kinematics(table, water_depth: float, surface_z: float, points, t: float):
    """The linear waves' velocity and local acceleration (world, m/s and m/s^2) at ``points``
    (..., 3) world, at time ``t``: the same sums as lfmujoco/_hydro.c, from the wave table
    (n, 6) rows (a, omega, k, cos b, sin b, phase) of ``lfmujoco.waves.WaveField.table()``.

    theta_j = k_j (x cos b_j + y sin b_j) - omega_j t + phase_j, zeta = z - surface_z;
    u = sum omega a F_c cos(theta) (cos b, sin b), w = sum omega a F_s sin(theta) and their time
    derivatives, F_c = cosh k(zeta + h) / sinh kh, F_s = sinh k(zeta + h) / sinh kh written
    without overflow: (e^{k zeta} +- e^{-k (zeta + 2h)}) / (1 - e^{-2 k h}).

    Returns
    -------
    (velocity, acceleration), each of ``points``' shape
    """
    rows = np.asarray(table, dtype=float).reshape(-1, WAVE_COLUMNS)
    p = np.asarray(points, dtype=float)
    a, om, k, cb, sb, phase = rows.T
    x, y, zeta = p[..., 0, None], p[..., 1, None], p[..., 2, None] - surface_z  # (..., 1) against (n,)
    den = 1.0 / -np.expm1(-2.0 * k * water_depth)
    e1, e2 = np.exp(k * zeta), np.exp(-k * (zeta + 2.0 * water_depth))
    fc, fs = (e1 + e2) * den, (e1 - e2) * den
    theta = k * (x * cb + y * sb) - om * t + phase
    ct, st = np.cos(theta), np.sin(theta)
    oa = om * a
    oa2 = oa * om
    uh, ah = oa * fc * ct, oa2 * fc * st
    vel = np.stack([(uh * cb).sum(-1), (uh * sb).sum(-1), (oa * fs * st).sum(-1)], axis=-1)
    acc = np.stack([(ah * cb).sum(-1), (ah * sb).sum(-1), -(oa2 * fs * ct).sum(-1)], axis=-1)
    return vel, acc


def wave_block(m, d):
    """The wave block of ``d.userdata`` (:data:`lfmujoco.scene.WAVE_MAGIC`): ``(table (n, 6),
    water_depth, surface_z)``, or None where the model has no room for one or its magic is not
    set. A block whose component count does not fit the model's room is a ValueError (the C
    callback poisons the forces with NaN instead)."""
    off = wave_userdata_offset(m.nbody)
    if m.nuserdata < off + WAVE_HEADER or d.userdata[off] != WAVE_MAGIC:
        return None
    room = (m.nuserdata - off - WAVE_HEADER) // WAVE_COLUMNS  # as the C reads it
    n = float(d.userdata[off + 1])
    if not (0 <= n <= room and n == np.floor(n)):
        raise ValueError(f"the wave block's component count is {n!r}; the model has room for {room} "
                         "(lfmujoco.scene.wave_userdata_size)")
    n = int(n)
    rows = d.userdata[off + WAVE_HEADER: off + WAVE_HEADER + WAVE_COLUMNS * n].reshape(n, WAVE_COLUMNS)
    return rows, float(d.userdata[off + 2]), float(d.userdata[off + 3])


def generalized_force(m, d) -> np.ndarray:
    """The hydrodynamic and hydrostatic qfrc (nv,) for the state in ``d``: the same
    model as the C callback, in NumPy."""
    out = np.zeros(m.nv)
    bodies = hydro_bodies(m)
    if bodies.size == 0:
        return out
    block = wave_block(m, d)
    u = m.body_user[bodies]
    dofs = m.jnt_dofadr[m.body_jntadr[m.body_rootid[bodies]]]
    lin = dofs[:, None] + np.arange(3)
    ang = dofs[:, None] + np.arange(3, 6)
    R = d.xmat[bodies].reshape(-1, 3, 3)
    v = mat_t_vec(R, d.qvel[lin])  # body-frame velocity of the origin
    w = d.qvel[ang]
    if m.nuserdata >= 1 + 3 * m.nbody and d.userdata[0] == CURRENT_MAGIC:  # a current per body (lfmujoco.sea)
        wind = d.userdata[1: 1 + 3 * m.nbody].reshape(m.nbody, 3)[bodies]
    else:
        wind = np.broadcast_to(m.opt.wind, v.shape)
    if block is not None:  # the waves' orbital velocity at each body's COM joins the current
        u_w, a_w = wave_kinematics(*block, d.xipos[bodies], d.time)
        wind = wind + u_w
    c = mat_t_vec(R, wind)
    vr = v - c  # nu_r = nu - nu_c
    dl, dq = u[:, HYDRO_USER["linear_damping"]], u[:, HYDRO_USER["quadratic_damping"]]
    f = -(dl[:, :3] + dq[:, :3] * np.abs(vr)) * vr  # eq. (9)-(10)
    t = -(dl[:, 3:] + dq[:, 3:] * np.abs(w)) * w
    A = u[:, HYDRO_USER["added_mass"]]
    dA = A - u[:, [HYDRO_USER["folded_added_mass"]]]
    a = mat_t_vec(R, d.qacc_warmstart[lin])
    f -= dA * (a - np.cross(w, v))  # -dA nu_dot
    full = u[:, HYDRO_USER["coriolis"]] != 0
    if np.any(full):
        extra_f = np.cross(w, dA * vr) + dA * np.cross(w, c)
        munk = np.cross(vr, A * vr)
        f -= np.where(full[:, None], extra_f, 0.0)
        t -= np.where(full[:, None], munk, 0.0)
    g = np.linalg.norm(m.opt.gravity)
    up = -m.opt.gravity / g if g > 0 else np.zeros(3)
    fb_unit = mat_t_vec(R, np.broadcast_to(up, v.shape))
    fb = u[:, [HYDRO_USER["buoyancy"]]] * fb_unit
    ff = ((m.body_mass[bodies] - u[:, HYDRO_USER["dry_mass"]]) * g)[:, None] * fb_unit
    t += np.cross(u[:, HYDRO_USER["cob"]], fb) + np.cross(m.body_ipos[bodies], ff)
    f += fb + ff
    if block is not None:  # the accelerating water: Froude-Krylov plus added mass, (rho V + A_i) (R' a_w)_i
        rho_v = u[:, HYDRO_USER["buoyancy"]] / g if g > 0 else np.zeros(len(bodies))
        f += (rho_v[:, None] + A) * mat_t_vec(R, a_w)
    np.add.at(out, lin, mat_vec(R, f))
    np.add.at(out, ang, t)
    return out
