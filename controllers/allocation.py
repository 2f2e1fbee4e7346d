"""Saturating thrust allocation: wrench -> thruster forces (paper Sec. 3, Fig. 3).

The desired wrench is mapped to thruster forces through the inverses of the
invertible blocks of T_a (the full 6x5 matrix has a zero pitch row), each force is
saturated at the operating limit, and the wrench actually applied is T_a f. Both
are returned, with a flag per thruster that saturated, so nothing is clipped
silently.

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

import numpy as np

__all__ = ["Allocation", "ThrustAllocator", "HORIZONTAL", "VERTICAL"]

#: Horizontal block of eq. (16): (rows surge, sway, yaw), (thrusters 1, 4, 5).
HORIZONTAL = ((0, 1, 5), (0, 3, 4))
#: Vertical block: (rows heave, roll), (thrusters 2, 3).
VERTICAL = ((2, 3), (1, 2))


@dataclasses.dataclass(frozen=True)
class Allocation:
    """One allocation: requested and saturated forces, requested and applied wrench."""

    forces_requested: np.ndarray  # (5,) N
    forces: np.ndarray  # (5,) N, after saturation
    saturated: np.ndarray  # (5,) bool
    wrench_requested: np.ndarray  # (6,) N, N m
    wrench_applied: np.ndarray  # (6,) T_a f

    @property
    def any_saturated(self) -> bool:
        return bool(self.saturated.any())


class ThrustAllocator:
    """Allocate the horizontal (surge, sway, yaw) and vertical (heave, roll) wrench.

    Parameters
    ----------
    matrix : (6, 5) array
        T_a of eq. (13), e.g. from ``lfmujoco.allocation.thrust_allocation_matrix``.
    limit : float
        Saturation per thruster, N (paper: 300).
    saturation : {"clip", "scale"}
        ``"clip"`` (the paper's): each force is clipped on its own, which changes
        the direction of the applied wrench, and so adds a yaw moment nobody asked
        for when the sway thruster saturates. ``"scale"``: a block's forces are
        scaled down together until the largest meets the limit, so the applied
        wrench keeps the requested direction.
    """

    def __init__(self, matrix, limit: float = 300.0, saturation: str = "clip"):
        t = np.asarray(matrix, dtype=float)
        if t.shape != (6, 5) or not np.all(np.isfinite(t)):
            raise ValueError(f"matrix must be a finite 6x5 array, got shape {t.shape}")
        limit = float(limit)
        if not np.isfinite(limit) or limit <= 0:
            raise ValueError(f"limit must be a positive number of newtons, got {limit}")
        if saturation not in ("clip", "scale"):
            raise ValueError(f"saturation must be 'clip' or 'scale', got {saturation!r}")
        self.matrix = t
        self.limit = limit
        self.saturation = saturation
        (hr, hc), (vr, vc) = HORIZONTAL, VERTICAL
        self.horizontal = t[np.ix_(hr, hc)]
        self.vertical = t[np.ix_(vr, vc)]
        for name, block in (("horizontal", self.horizontal), ("vertical", self.vertical)):
            if abs(np.linalg.det(block)) < 1e-9:
                raise ValueError(f"the {name} block of matrix is singular: {block.tolist()}")
        self._h_inv = np.linalg.inv(self.horizontal)
        self._v_inv = np.linalg.inv(self.vertical)

    def allocate(self, horizontal, vertical=(0.0, 0.0)) -> Allocation:
        """Forces for a (surge N, sway N, yaw N m) and a (heave N, roll N m) request."""
        tau_h = np.asarray(horizontal, dtype=float)
        tau_v = np.asarray(vertical, dtype=float)
        if tau_h.shape != (3,) or tau_v.shape != (2,):
            raise ValueError(
                f"horizontal must have 3 entries and vertical 2, got {tau_h.shape} and {tau_v.shape}"
            )
        if not (np.all(np.isfinite(tau_h)) and np.all(np.isfinite(tau_v))):
            raise ValueError(f"wrench request must be finite, got {tau_h}, {tau_v}")
        (hr, hc), (vr, vc) = HORIZONTAL, VERTICAL
        f_req = np.zeros(5)
        f_req[list(hc)] = self._h_inv @ tau_h  # f = T_h^-1 tau_h, eq. (16) inverted
        f_req[list(vc)] = self._v_inv @ tau_v
        if self.saturation == "clip":
            f = np.clip(f_req, -self.limit, self.limit)
        else:
            f = f_req.copy()
            for cols in (list(hc), list(vc)):
                peak = np.max(np.abs(f[cols]))
                if peak > self.limit:
                    f[cols] *= self.limit / peak
        wrench_req = np.zeros(6)
        wrench_req[list(hr)] = tau_h
        wrench_req[list(vr)] = tau_v
        return Allocation(
            forces_requested=f_req,
            forces=f,
            saturated=np.abs(f_req) > self.limit,
            wrench_requested=wrench_req,
            wrench_applied=self.matrix @ f,  # tau = T_a f, eq. (13)
        )
