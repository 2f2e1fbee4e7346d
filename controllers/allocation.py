"""Saturating thrust allocation: wrench -> thruster forces (paper Sec. 3, Fig. 3).

The desired wrench is mapped to thruster forces through the inverses of the
invertible blocks of T_a (the full 6x5 matrix has a zero pitch row): the horizontal
block (surge, sway, yaw from thrusters 1, 4, 5) and the vertical block (heave, roll
from thrusters 2, 3). Each block is then kept within the +-limit per thruster, and
the wrench actually applied is T_a f. Both are returned, with a flag per thruster
whose request exceeded the limit, so nothing is clipped silently.

Three ways to stay within the limits (``saturation``):

``"priority"`` (default)
    A feasible request is met exactly. An infeasible one keeps the block's moment
    (yaw; roll) exactly, and scales the forces (surge and sway; heave) down
    together, by the largest factor the limits allow, so their direction is kept.
    If no factor keeps the moment, the moment is scaled down and the forces dropped.
    Each is closed form: the forces are ``f = a + s b`` with ``a`` the moment's
    allocation, ``b`` the forces', and ``s`` the largest factor in [0, 1] with
    ``|a + s b| <= limit`` in every thruster. The factors that satisfy one thruster
    form an interval, so all of them together do too; it need not contain 0 (the
    moment alone may need more than the limit while the forces' thrust cancels part
    of it). Why not bounded least squares on the rest: it would
    rotate the requested force towards what the free thrusters can give, and a
    follower whose sway thruster saturates would then be pushed along its path
    rather than towards its station (docs/teams.md).
``"clip"`` (the paper's)
    Each force is clipped on its own. That changes the direction of the applied
    wrench, and adds a yaw moment nobody asked for when the sway thruster
    saturates: a sideways request of 600 N gives about -70 N m.
``"scale"``
    A block's forces are scaled down together until the largest meets the limit:
    the wrench keeps the requested direction, moment included.

Requests may carry leading batch axes, ``(..., 3)`` and ``(..., 2)``.

**Thrusters that are not ideal** (:class:`ThrusterResponse`, ``[thrusters]`` of a
scenario; the response and the faults live in :mod:`lfmujoco.controllers.thruster_model`):
each thruster's force lags its command by a first-order filter of time constant tau,
changes no faster than a slew rate, cannot hold a force inside its dead band, and gives
less in reverse than forward. The allocator is then given each thruster's *reachable
range* for the end of the next control period, ``allocate(..., lower=, upper=)``, and
applies the same rule within it: the priority rule keeps holding for the force that will
be delivered, not for a command the thruster cannot follow.
:meth:`ThrusterResponse.command_for` turns the planned end-of-period force into the
command that reaches it.

Where this sits: **lfmujoco/ reads and drives MuJoCo; controllers/ is pure NumPy and
never imports mujoco.** The allocator takes T_a as a plain array, so it can be tested
without a physics engine; :mod:`lfmujoco.thrusters` reads T_a and the thrusters from
the compiled model.

Example
-------
>>> import numpy as np
>>> T = np.zeros((6, 5)); T[1, 0] = T[5, 0] = 1.0
>>> T[2, 1] = T[2, 2] = 1.0; T[3, 1], T[3, 2] = 0.2, -0.2
>>> T[0, 3] = T[0, 4] = 1.0; T[5, 3], T[5, 4] = -0.3, 0.3
>>> alloc = ThrustAllocator(T, limit=300.0)
>>> out = alloc.allocate(np.array([100.0, 0.0, 0.0]))
>>> out.forces[[3, 4]]
array([50., 50.])
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from lfmujoco import validation
from lfmujoco.controllers.thruster_model import FAULT_KINDS, ThrusterFaults, ThrusterResponse
from lfmujoco.kinematics import mat_vec
from lfmujoco.params import OPERATING_THRUST_N

__all__ = ["Allocation", "ThrustAllocator", "LayoutAllocator", "TeamAllocator", "team_allocator", "HORIZONTAL",
           "VERTICAL", "SATURATION_MODES", "factor_interval",
           # the thruster model's, re-exported (lfmujoco.controllers.thruster_model)
           "ThrusterResponse", "ThrusterFaults", "FAULT_KINDS"]

#: Horizontal block of eq. (16): (rows surge, sway, yaw), (thrusters 1, 4, 5).
HORIZONTAL = ((0, 1, 5), (0, 3, 4))
#: Vertical block: (rows heave, roll), (thrusters 2, 3).
VERTICAL = ((2, 3), (1, 2))
SATURATION_MODES = ("priority", "clip", "scale")
(_H_ROWS, _H_COLS), (_V_ROWS, _V_COLS) = ([list(x) for x in HORIZONTAL], [list(x) for x in VERTICAL])


@dataclasses.dataclass(frozen=True)
class Allocation:
    """One allocation: requested and applied forces, requested and applied wrench."""

    forces_requested: np.ndarray  # (..., 5) N, T_block^-1 tau
    forces: np.ndarray  # (..., 5) N, within the limit
    saturated: np.ndarray  # (..., 5) bool, request beyond the limit
    wrench_requested: np.ndarray  # (..., 6) N, N m: surge sway heave roll pitch yaw
    wrench_applied: np.ndarray  # (..., 6) T_a f

    @property
    def any_saturated(self) -> bool:
        return bool(self.saturated.any())


_mv = mat_vec  # m v for a small matrix and (..., c) vectors, element by element
#: A request within this relative margin of the limit fits: the block inverse leaves
#: rounding of a few ulp (a request built from 300 N forces comes back as 300.00000000000006).
ROUNDING = 1e-12


def factor_interval(a: np.ndarray, b: np.ndarray, lower, upper=None) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``: the factors s in [0, 1] with ``lower <= a + s b <= upper`` in every
    entry (last axis) are ``lo <= s <= hi``; none when ``lo > hi``. With ``upper`` None,
    ``lower`` is a limit L and the bounds are -L and L."""
    if upper is None:
        lower, upper = -lower, lower
    with np.errstate(divide="ignore", invalid="ignore"):
        to_top, to_bottom = (upper - a) / b, (lower - a) / b
    fits = (lower <= a) & (a <= upper)  # an entry with b = 0 allows every s, or none
    upper_s = np.where(b > 0, to_top, np.where(b < 0, to_bottom, np.where(fits, np.inf, -np.inf)))
    lower_s = np.where(b > 0, to_bottom, np.where(b < 0, to_top, np.where(fits, -np.inf, np.inf)))
    return np.maximum(lower_s.max(axis=-1), 0.0), np.minimum(upper_s.min(axis=-1), 1.0)


class ThrustAllocator:
    """Allocate the horizontal (surge, sway, yaw) and vertical (heave, roll) wrench.

    Parameters
    ----------
    matrix : (6, 5) array
        T_a of eq. (13), e.g. from ``lfmujoco.thrusters.thrust_allocation_matrix``.
    limit : float
        Per thruster, N; default the 300 N operating limit (paper Sec. 3).
    saturation : {"priority", "clip", "scale"}
        See the module docstring.
    response : ThrusterResponse, optional
        How the thrusters follow their commands, for the loop to ask each period's
        reachable range (:meth:`ThrusterResponse.reachable`); None: ideal thrusters.
    faults : ThrusterFaults, optional
        The runs' thruster faults; the known ones narrow the reachable range
        (:meth:`ThrusterFaults.known_bounds`). Needs a ``response``.
    """

    def __init__(self, matrix, limit: float = OPERATING_THRUST_N, saturation: str = "priority",
                 response: "ThrusterResponse | None" = None, faults: "ThrusterFaults | None" = None):
        t = np.asarray(matrix, dtype=float)
        if t.shape != (6, 5) or not np.all(np.isfinite(t)):
            raise ValueError(f"matrix must be a finite 6x5 array, got shape {t.shape}")
        self.matrix = t
        self.limit = validation.positive(limit, "limit")
        self.saturation = validation.choice(saturation, "saturation", SATURATION_MODES)
        if response is not None and not isinstance(response, ThrusterResponse):
            raise TypeError(f"response must be a ThrusterResponse or None, got {type(response).__name__}")
        self.response = response  # the thrusters' dynamics; None: ideal
        if faults is not None and response is None:
            raise ValueError("faults need a response (ThrusterResponse(limit) for ideal thrusters)")
        self.faults = faults  # the runs' thruster faults; None: none
        (hr, hc), (vr, vc) = HORIZONTAL, VERTICAL
        self.horizontal = t[np.ix_(hr, hc)]
        self.vertical = t[np.ix_(vr, vc)]
        for name, block in (("horizontal", self.horizontal), ("vertical", self.vertical)):
            if abs(np.linalg.det(block)) < 1e-9:
                raise ValueError(f"the {name} block of matrix is singular: {block.tolist()}")
        self._h_inv = np.linalg.inv(self.horizontal)
        self._v_inv = np.linalg.inv(self.vertical)

    def _block(self, inv: np.ndarray, tau: np.ndarray, moment: int, bounds=None) -> tuple[np.ndarray, np.ndarray]:
        """(requested, applied) forces of one block for requests tau (..., k), within
        ``bounds`` (lower, upper), each (..., k) N, or within +-limit where None."""
        f_req = _mv(inv, tau)  # f = T_block^-1 tau, eq. (16) inverted
        L = self.limit
        if bounds is None:
            lower, upper = -L, L
            lo_r, hi_r = -L * (1.0 + ROUNDING), L * (1.0 + ROUNDING)
        else:
            lower, upper = bounds
            lo_r, hi_r = lower - ROUNDING * L, upper + ROUNDING * L  # absolute: a bound may be 0 (a dead thruster)
        if self.saturation == "clip":
            return f_req, np.clip(f_req, lower, upper)
        fits = np.all((lo_r <= f_req) & (f_req <= hi_r), axis=-1, keepdims=True)
        if self.saturation == "scale":
            if bounds is None:
                scaled = f_req * (L / np.maximum(np.abs(f_req).max(axis=-1, keepdims=True), 1e-300))
            else:  # the largest factor of the whole request within the bounds (none: the bounds' nearest)
                s = factor_interval(np.zeros_like(f_req), f_req, lower, upper)[1]
                scaled = np.clip(f_req * np.maximum(s, 0.0)[..., None], lower, upper)
            return f_req, np.where(fits, np.clip(f_req, lower, upper), scaled)
        if np.all(fits):
            return f_req, np.clip(f_req, lower, upper)  # the clip only removes rounding at the bound
        only_moment = np.zeros_like(tau)
        only_moment[..., moment] = tau[..., moment]
        a = _mv(inv, only_moment)  # the moment's allocation
        b = f_req - a  # the forces'
        lo, hi = factor_interval(a, b, lo_r, hi_r)
        keeps = (lo <= hi)[..., None]  # some factor of the forces keeps the whole moment
        keep_moment = a + np.where(keeps, hi[..., None], 0.0) * b
        if bounds is None:
            a_peak = np.abs(a).max(axis=-1, keepdims=True)
            moment_only = a * (L / np.maximum(a_peak, 1e-300))
        else:  # the moment scaled as far as the bounds allow; where they exclude zero, their nearest
            m = factor_interval(np.zeros_like(a), a, lower, upper)[1]
            moment_only = a * np.maximum(m, 0.0)[..., None]
        f = np.where(fits, f_req, np.where(keeps, keep_moment, moment_only))
        return f_req, np.clip(f, lower, upper)  # the clip only removes rounding at the bound

    def allocate(self, horizontal, vertical=(0.0, 0.0), *, lower=None, upper=None) -> Allocation:
        """Forces for (surge N, sway N, yaw N m) and (heave N, roll N m) requests, (..., 3) and (..., 2).

        ``lower`` and ``upper`` (..., 5), N, given together: each thruster's reachable
        range this period (:meth:`ThrusterResponse.reachable`), instead of +-limit; the
        same rule (``saturation``) holds within it."""
        tau_h = np.asarray(horizontal, dtype=float)
        tau_v = np.asarray(vertical, dtype=float)
        if tau_h.ndim == 0 or tau_h.shape[-1] != 3 or tau_v.ndim == 0 or tau_v.shape[-1] != 2:
            raise ValueError(
                f"horizontal must have 3 entries and vertical 2 on their last axis, got {tau_h.shape} and {tau_v.shape}"
            )
        if not (np.isfinite(tau_h).all() and np.isfinite(tau_v).all()):
            raise ValueError(f"wrench request must be finite, got {tau_h.tolist()}, {tau_v.tolist()}")
        batch = np.broadcast_shapes(tau_h.shape[:-1], tau_v.shape[:-1])  # the blocks broadcast into it below
        bh = bv = None
        if (lower is None) != (upper is None):
            raise ValueError("lower and upper must be given together")
        if lower is not None:
            lower = np.broadcast_to(np.asarray(lower, dtype=float), batch + (5,))
            upper = np.broadcast_to(np.asarray(upper, dtype=float), batch + (5,))
            if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower <= upper)):
                raise ValueError("lower and upper must be finite with lower <= upper")
            bh, bv = (lower[..., _H_COLS], upper[..., _H_COLS]), (lower[..., _V_COLS], upper[..., _V_COLS])
            tau_h, tau_v = np.broadcast_to(tau_h, batch + (3,)), np.broadcast_to(tau_v, batch + (2,))
        fh_req, fh = self._block(self._h_inv, tau_h, moment=2, bounds=bh)
        fv_req, fv = self._block(self._v_inv, tau_v, moment=1, bounds=bv)
        f_req, f = np.empty(batch + (5,)), np.empty(batch + (5,))
        f_req[..., _H_COLS], f_req[..., _V_COLS] = fh_req, fv_req
        f[..., _H_COLS], f[..., _V_COLS] = fh, fv
        wrench_req = np.zeros(batch + (6,))
        wrench_req[..., _H_ROWS] = tau_h
        wrench_req[..., _V_ROWS] = tau_v
        return Allocation(
            forces_requested=f_req,
            forces=f,
            saturated=(np.abs(f_req) > self.limit * (1.0 + ROUNDING)) if lower is None
            else (f_req > upper + ROUNDING * self.limit) | (f_req < lower - ROUNDING * self.limit),
            wrench_requested=wrench_req,
            wrench_applied=_mv(self.matrix, f),  # tau = T_a f, eq. (13)
        )


# -- any thruster layout ---------------------------------------------------------------
#: Rows of T_a each block of :class:`LayoutAllocator` serves, and which of them are its moments.
_H_BLOCK_ROWS, _H_MOMENTS = (0, 1, 5), (2,)  # surge, sway, yaw; yaw kept
_V_BLOCK_ROWS, _V_MOMENTS = (2, 3, 4), (1, 2)  # heave, roll, pitch; roll and pitch kept
_AXIS_TOL = 1e-9  # a thruster axis component below this is zero (the site quaternion's rounding)


def _vertices_max(a, b, null, lo, hi, tol):
    """Largest s in [0, 1] for which some z gives ``lo <= a + s b + null z <= hi``.

    A linear programme in x = (s, z), solved exactly by enumerating its vertices: every
    choice of 1 + r active constraints (r = null.shape[1]) is solved and kept where it
    satisfies them all; the optimum of a bounded polytope is one of them.

    Parameters
    ----------
    a, b, lo, hi : (..., n)
    null : (n, r), r >= 1, orthonormal columns
    tol : (..., ) or float, N: slack allowed on each bound

    Returns
    -------
    s : (...,) the largest factor, -inf where none is feasible
    z : (..., r) the optimal vertex with the least |z| (the least-norm forces among them)
    """
    n, r = null.shape
    d = 1 + r
    batch = a.shape[:-1]
    # G x <= h: the upper bounds, the lower bounds, s <= 1, -s <= 0
    G = np.zeros(batch + (2 * n + 2, d))
    G[..., :n, 0], G[..., :n, 1:] = b, null
    G[..., n:2 * n, 0], G[..., n:2 * n, 1:] = -b, -null
    G[..., 2 * n, 0], G[..., 2 * n + 1, 0] = 1.0, -1.0
    h = np.empty(batch + (2 * n + 2,))
    h[..., :n], h[..., n:2 * n] = hi - a, a - lo
    h[..., 2 * n], h[..., 2 * n + 1] = 1.0, 0.0
    combos = np.array(list(itertools.combinations(range(2 * n + 2), d)))  # (C, d)
    Gs = G[..., combos, :]  # (..., C, d, d)
    hs = h[..., combos]  # (..., C, d)
    det = np.linalg.det(Gs)
    ok = np.abs(det) > 1e-12
    Gs = np.where(ok[..., None, None], Gs, np.eye(d))
    x = np.linalg.solve(Gs, hs[..., None])[..., 0]  # (..., C, d)
    slack = np.einsum("...kd,...cd->...ck", G, x) - h[..., None, :]  # (..., C, 2n + 2)
    tol = np.asarray(tol, dtype=float)[..., None, None]
    ok &= np.all(slack <= tol, axis=-1)
    s = np.where(ok, x[..., 0], -np.inf)
    best = s.max(axis=-1)  # (...,)
    near = ok & (s >= best[..., None] - 1e-12)
    znorm = np.where(near, np.square(x[..., 1:]).sum(axis=-1), np.inf)
    pick = znorm.argmin(axis=-1)
    z = np.take_along_axis(x[..., 1:], pick[..., None, None], axis=-2)[..., 0, :]
    return best, z


def _least_z(a, b, null, lo, hi, s, z_vertex, tol):
    """At the factor ``s``, the z of least |z| within the bounds: for one redundant
    direction the interval's point nearest 0; for more, 0 where it fits, else the vertex."""
    f0 = a + s[..., None] * b
    if null.shape[1] == 1:
        c = null[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            up, down = (hi - f0) / c, (lo - f0) / c
        zmax = np.where(c > 0, up, np.where(c < 0, down, np.inf)).min(axis=-1)
        zmin = np.where(c > 0, down, np.where(c < 0, up, -np.inf)).max(axis=-1)
        z = np.where(zmin <= zmax, np.clip(0.0, zmin, zmax), z_vertex[..., 0])
        return z[..., None]
    zero_fits = np.all((f0 <= hi + tol[..., None]) & (f0 >= lo - tol[..., None]), axis=-1)
    return np.where(zero_fits[..., None], 0.0, z_vertex)


class _Block:
    """One block of a layout: its rows of T_a, its thrusters, their pseudo-inverse and null space."""

    def __init__(self, matrix: np.ndarray, rows, cols, moments):
        self.rows, self.cols, self.moments = list(rows), list(cols), list(moments)
        B = matrix[np.ix_(self.rows, self.cols)]
        if np.linalg.matrix_rank(B) < len(self.rows):
            raise ValueError(f"the thrusters {[c + 1 for c in self.cols]} cannot give the rows {self.rows} of the "
                             f"wrench independently: their block {np.round(B, 4).tolist()} has rank "
                             f"{np.linalg.matrix_rank(B)}")
        self.B = B
        self.pinv = np.linalg.pinv(B)  # least-norm forces of a request
        u, sv, vt = np.linalg.svd(B)
        self.null = vt[len(self.rows):].T  # (n, r) orthonormal: forces that give no wrench
        self.square = self.null.shape[1] == 0

    def solve(self, tau, lo, hi, saturation: str, scale: float):
        """(requested, applied, exact) forces of this block for requests ``tau`` (..., k)."""
        f_req = _mv(self.pinv, tau)
        tol = np.broadcast_to(ROUNDING * scale * np.ones(()), tau.shape[:-1])
        fits = np.all((f_req >= lo - tol[..., None]) & (f_req <= hi + tol[..., None]), axis=-1)
        if saturation == "clip":
            f = np.clip(f_req, lo, hi)
            return f_req, f, fits
        moment = np.zeros_like(tau)
        moment[..., self.moments] = tau[..., self.moments]
        if saturation == "scale":
            a, b = np.zeros_like(f_req), f_req
        else:
            a = _mv(self.pinv, moment)
            b = f_req - a
        f, factor, kept = self._best(a, b, lo, hi, tol, f_req)
        if saturation == "priority" and not np.all(kept):  # no factor keeps the moments: they are scaled, the forces dropped
            g = self._best(np.zeros_like(a), a, lo, hi, tol, a)[0]
            f = np.where(kept[..., None], f, g)
        exact = fits | (kept & (factor >= 1.0 - 1e-12))
        return f_req, np.clip(f, lo, hi), exact

    def _best(self, a, b, lo, hi, tol, fallback):
        """(forces, s, feasible): a + s b + null z with the largest s in [0, 1] and then the
        least |z|; where no s fits (not ``feasible``), the fallback clipped into the bounds."""
        if self.square:
            s_lo, s_hi = factor_interval(a, b, lo - tol[..., None], hi + tol[..., None])
            feasible = s_lo <= s_hi
            s = np.where(feasible, s_hi, 0.0)
            f = a + s[..., None] * b
        else:
            s, z_vertex = _vertices_max(a, b, self.null, lo, hi, tol)
            feasible = np.isfinite(s)
            s = np.where(feasible, s, 0.0)
            z = _least_z(a, b, self.null, lo, hi, s, z_vertex, tol)
            f = a + s[..., None] * b + _mv(self.null, z)
        return np.where(feasible[..., None], f, np.clip(fallback, lo, hi)), s, feasible


class LayoutAllocator:
    """The priority allocation for any thruster layout (a vehicle of the library).

    The thrusters whose axes lie in the body's horizontal plane serve surge, sway and yaw;
    those along its z-axis serve heave and roll, and pitch where they can (four vertical
    thrusters at the corners). Within each block the rule of :class:`ThrustAllocator`
    holds for any number of thrusters: a request that the thrusters' ranges allow is met
    exactly; otherwise the moments (yaw; roll and pitch) are kept and the forces scaled
    down together by the largest factor that fits, found as a linear programme (the
    thrusters beyond the block's rows make its solutions a family); among the forces that
    give it, the least-norm ones. The horizontal thrusters' own heave, roll and pitch (a
    BlueROV2's sit below its CG) are taken off the vertical block's request, so the
    vertical thrusters cancel them.

    Parameters
    ----------
    matrix : (6, n) array
        T_a, from ``lfmujoco.thrusters.thrust_allocation_matrix``.
    lower, upper : (n,) arrays
        Each thruster's range, N (its ``ctrlrange``: -reverse, +forward).
    saturation, response, faults
        As :class:`ThrustAllocator`'s.

    Example
    -------
    >>> T = np.zeros((6, 4)); c = np.sqrt(0.5)
    >>> T[0] = [c, c, -c, -c]; T[1] = [c, -c, c, -c]; T[5] = [0.19, -0.19, -0.19, 0.19]
    >>> T2 = np.hstack([T, np.zeros((6, 3))]); T2[2, 4:] = 1.0; T2[3, 4:] = [0.2, -0.2, 0.0]
    >>> T2[4, 4:] = [0.1, 0.1, -0.2]
    >>> alloc = LayoutAllocator(T2, lower=-np.full(7, 40.0), upper=np.full(7, 50.0))
    >>> out = alloc.allocate(np.array([20.0, 0.0, 0.0]))
    >>> out.wrench_applied[[0, 1, 5]].round(9).tolist()
    [20.0, 0.0, 0.0]
    """

    def __init__(self, matrix, lower, upper, saturation: str = "priority", response=None, faults=None):
        t = np.asarray(matrix, dtype=float)
        if t.ndim != 2 or t.shape[0] != 6 or not np.all(np.isfinite(t)):
            raise ValueError(f"matrix must be a finite 6 x n array, got shape {t.shape}")
        n = t.shape[1]
        self.matrix = t
        self.n_thrusters = n
        self.lower_limit = np.broadcast_to(np.asarray(lower, dtype=float), (n,)).copy()
        self.upper_limit = np.broadcast_to(np.asarray(upper, dtype=float), (n,)).copy()
        if not (np.all(self.lower_limit <= 0) and np.all(self.upper_limit > 0)):
            raise ValueError("lower must be <= 0 and upper > 0 N for every thruster")
        self.limit = float(max(self.upper_limit.max(), -self.lower_limit.min()))
        self.saturation = validation.choice(saturation, "saturation", SATURATION_MODES)
        self.response, self.faults = response, faults
        # a thruster's axis is its column's force part
        axis = t[:3]
        horizontal = np.flatnonzero(np.abs(axis[2]) < _AXIS_TOL)
        vertical = np.flatnonzero((np.abs(axis[0]) < _AXIS_TOL) & (np.abs(axis[1]) < _AXIS_TOL))
        other = sorted(set(range(n)) - set(horizontal) - set(vertical))
        if other:
            raise ValueError(f"thrusters {[i + 1 for i in other]} are neither horizontal nor vertical; this "
                             "allocator needs each thruster in one of the two blocks")
        self.h = _Block(t, _H_BLOCK_ROWS, horizontal, _H_MOMENTS)
        v_rows = _V_BLOCK_ROWS if np.linalg.matrix_rank(t[np.ix_(_V_BLOCK_ROWS, vertical)]) == 3 else (2, 3)
        self.v = _Block(t, v_rows, vertical, _V_MOMENTS[: len(v_rows) - 1])
        self.pitch = len(v_rows) == 3  # whether the vertical thrusters control pitch

    def allocate(self, horizontal, vertical=(0.0, 0.0), *, lower=None, upper=None) -> Allocation:
        """Forces for (surge N, sway N, yaw N m) and (heave N, roll N m[, pitch N m])
        requests, (..., 3) and (..., 2 or 3); a pitch request is 0 where not given, and
        ignored by a layout that cannot pitch. ``lower``/``upper`` (..., n): this
        period's reachable range instead of the thrusters' limits."""
        tau_h = np.asarray(horizontal, dtype=float)
        tau_v = np.asarray(vertical, dtype=float)
        if tau_h.ndim == 0 or tau_h.shape[-1] != 3 or tau_v.ndim == 0 or tau_v.shape[-1] not in (2, 3):
            raise ValueError(f"horizontal must have 3 entries and vertical 2 or 3 on their last axis, got "
                             f"{tau_h.shape} and {tau_v.shape}")
        if not (np.isfinite(tau_h).all() and np.isfinite(tau_v).all()):
            raise ValueError(f"wrench request must be finite, got {tau_h.tolist()}, {tau_v.tolist()}")
        n = self.n_thrusters
        batch = np.broadcast_shapes(tau_h.shape[:-1], tau_v.shape[:-1])
        if (lower is None) != (upper is None):
            raise ValueError("lower and upper must be given together")
        lo = np.broadcast_to(self.lower_limit if lower is None else np.asarray(lower, dtype=float), batch + (n,))
        hi = np.broadcast_to(self.upper_limit if upper is None else np.asarray(upper, dtype=float), batch + (n,))
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
            raise ValueError("lower and upper must be finite with lower <= upper")
        tau_h = np.broadcast_to(tau_h, batch + (3,))
        wrench_req = np.zeros(batch + (6,))
        wrench_req[..., list(_H_BLOCK_ROWS)] = tau_h
        wrench_req[..., 2:2 + tau_v.shape[-1]] = np.broadcast_to(tau_v, batch + tau_v.shape[-1:])
        h, v = self.h, self.v
        fh_req, fh, exact_h = h.solve(tau_h, lo[..., h.cols], hi[..., h.cols], self.saturation, self.limit)
        # the horizontal thrusters' heave, roll and pitch: the vertical thrusters cancel them
        leak = _mv(self.matrix[np.ix_(v.rows, h.cols)], fh)
        tau_vb = wrench_req[..., v.rows] - leak
        fv_req, fv, exact_v = v.solve(tau_vb, lo[..., v.cols], hi[..., v.cols], self.saturation, self.limit)
        f_req, f = np.zeros(batch + (n,)), np.zeros(batch + (n,))
        f_req[..., h.cols], f_req[..., v.cols] = fh_req, fv_req
        f[..., h.cols], f[..., v.cols] = fh, fv
        tol = ROUNDING * self.limit
        at_bound = (f <= lo + tol) | (f >= hi - tol)
        short = np.zeros(batch + (n,), bool)
        short[..., h.cols] = ~exact_h[..., None]
        short[..., v.cols] = ~exact_v[..., None]
        return Allocation(forces_requested=f_req, forces=f, saturated=at_bound & short, wrench_requested=wrench_req,
                          wrench_applied=_mv(self.matrix, f))


# -- a team's allocators ---------------------------------------------------------------
def team_allocator(scenarios, geometry, matrix: np.ndarray) -> ThrustAllocator:
    """The thrust allocator of a batch of runs of Minervas (one structure), told each
    thruster's response and every run's faults (docs/thrusters.md).

    Parameters
    ----------
    scenarios : list of Scenario
        One per run; the first gives what the batch shares.
    geometry : lfmujoco.geometry.TeamGeometry
        Of the first run: the hulls' names, by which the faults name them.
    matrix : (6, 5) array
        T_a of one hull.
    """
    sc0 = scenarios[0]
    th = sc0.thrusters
    # the thrusters' response, which the loop asks for each period's reachable range; None: ideal
    response = None if th.ideal and not sc0.faults else ThrusterResponse.from_settings(th, sc0.thrust_limit)
    faults = None
    if sc0.faults:  # every run's own faults, on the hulls by their index
        faults = ThrusterFaults(len(scenarios), geometry.n_hulls, [
            [dict(hull=geometry.names.index(f.hull), thruster=f.thruster, start_s=f.start_s, kind=f.kind,
                  value=f.value_N, fraction=f.fraction, known=f.known) for f in s.faults] for s in scenarios])
    return ThrustAllocator(matrix, limit=sc0.thrust_limit, saturation=sc0.saturation, response=response,
                           faults=faults)


class TeamAllocator:
    """Every hull of a team with library vehicles allocated by its own layout
    (:class:`LayoutAllocator`): requests (n_runs, n_hulls, ...), forces (n_runs, n_hulls,
    n_max), a hull with fewer thrusters padded with zeros."""

    def __init__(self, matrices: np.ndarray, limits, saturation: str):
        self.response = None  # ideal thrusters only (the thruster response needs one limit per batch)
        self.faults = None
        lower, upper = limits
        self.matrix = matrices
        self.n_max = matrices.shape[-1]
        self.counts = [int(np.count_nonzero(np.any(m != 0, axis=0) | (upper[i] > 0))) for i, m in enumerate(matrices)]
        self.hulls = [LayoutAllocator(m[:, :k], lower[i, :k], upper[i, :k], saturation)
                      for i, (m, k) in enumerate(zip(matrices, self.counts))]
        self.limit = max(a.limit for a in self.hulls)

    def allocate(self, horizontal, vertical):
        horizontal, vertical = np.asarray(horizontal, float), np.asarray(vertical, float)
        batch = horizontal.shape[:-2]
        n_h = horizontal.shape[-2]
        f_req, f = np.zeros(batch + (n_h, self.n_max)), np.zeros(batch + (n_h, self.n_max))
        sat = np.zeros(batch + (n_h, self.n_max), bool)
        w_req, w = np.zeros(batch + (n_h, 6)), np.zeros(batch + (n_h, 6))
        for i, (a, k) in enumerate(zip(self.hulls, self.counts)):
            out = a.allocate(horizontal[..., i, :], vertical[..., i, :])
            f_req[..., i, :k], f[..., i, :k], sat[..., i, :k] = out.forces_requested, out.forces, out.saturated
            w_req[..., i, :], w[..., i, :] = out.wrench_requested, out.wrench_applied
        return Allocation(f_req, f, sat, w_req, w)
