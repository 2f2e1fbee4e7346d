"""Physical parameters of the Minerva HAUV, the payload, the cables and the water.

Every number carries its SI unit and its source. Frames follow MuJoCo: the world
is z-up, and each body frame is x forward, y to port, z up. The paper's planar
equations (1)-(11) hold unchanged in that frame; see ``models/README.md`` for how
the source data (given z-down) were carried over.

Sources:
  [Mo15]  S. M. Mo (2015), NTNU M.Sc. thesis, tabulated in the public MATLAB
          project ``enricoande/uuv`` (``preprocessing/Minerva/*.txt``).
  [Paper] the source paper, ``shared/paper``; table numbers are its own.
  [DNV10] DNV-RP-H103 (2010), Modelling and Analysis of Marine Operations.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lfmujoco.kinematics import SURGE_SWAY_YAW
from lfmujoco.ropes import MATERIALS

__all__ = [
    "OPERATING_THRUST_N",
    "MAX_THRUST_N",
    "Water",
    "Minerva",
    "Thruster",
    "Payload",
    "Cable",
    "WATER",
    "MINERVA",
    "PAYLOAD",
    "CABLE",
    "ROPE_IMPEDANCE",
]


#: Thruster operating limit, N: requirement 3, and the paper's saturation [Paper Sec. 3-4].
OPERATING_THRUST_N = 300.0
#: Thruster maximum, N [Paper Sec. 3, from Lysdahl 2010].
MAX_THRUST_N = 340.0


def _vec(values, length: int, name: str) -> tuple[float, ...]:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (length,):
        raise ValueError(f"{name} must have {length} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return value


@dataclasses.dataclass(frozen=True)
class Water:
    """Sea water and gravity."""

    density: float = 1025.0  # kg/m^3 [Mo15]
    gravity: float = 9.807  # m/s^2 [Mo15]

    def __post_init__(self):
        _positive(self.density, "Water.density")
        _positive(self.gravity, "Water.gravity")


@dataclasses.dataclass(frozen=True)
class Thruster:
    """One thruster: position from the CO and unit thrust direction, body frame."""

    name: str
    position: tuple[float, float, float]  # m [Paper, Table 1]
    direction: tuple[float, float, float]  # unit vector [Paper, eq. (15) columns]

    def __post_init__(self):
        object.__setattr__(self, "position", _vec(self.position, 3, f"{self.name}.position"))
        d = np.asarray(_vec(self.direction, 3, f"{self.name}.direction"))
        norm = np.linalg.norm(d)
        if norm == 0:
            raise ValueError(f"{self.name}.direction must be non-zero")
        object.__setattr__(self, "direction", tuple(float(v) for v in d / norm))


_SIGMA = math.radians(10.0)  # rad, toe angle of the axial thrusters [Paper, Sec. 2.3]


def _minerva_thrusters() -> tuple[Thruster, ...]:
    c, s = math.cos(_SIGMA), math.sin(_SIGMA)
    return (
        Thruster("t1", (0.17, 0.0, 0.0), (0.0, 1.0, 0.0)),  # transverse (sway)
        Thruster("t2", (0.0, 0.2, 0.0), (0.0, 0.0, 1.0)),  # vertical
        Thruster("t3", (0.0, -0.2, 0.0), (0.0, 0.0, 1.0)),  # vertical
        Thruster("t4", (-0.54, 0.3, 0.0), (c, -s, 0.0)),  # axial, toed by sigma
        Thruster("t5", (-0.54, -0.3, 0.0), (c, s, 0.0)),  # axial, toed by sigma
    )


class PlanarModel:
    """The planar model of eq. (6)-(10) of a vehicle with ``rigid_mass``, ``rigid_inertia``,
    ``added_mass``, ``linear_damping`` and ``quadratic_damping`` (6-vectors: surge, sway,
    heave, roll, pitch, yaw): Minerva, and every vehicle of the library."""

    @property
    def planar_mass(self) -> np.ndarray:
        """M = M_RB + M_A in surge, sway, yaw, eq. (7)-(8); Minerva's: diag(753, 762, 107.31)."""
        return np.array(
            [
                self.rigid_mass + self.added_mass[0],
                self.rigid_mass + self.added_mass[1],
                self.rigid_inertia[2] + self.added_mass[5],
            ]
        )

    @property
    def planar_linear_damping(self) -> np.ndarray:
        """D_L in surge, sway, yaw, eq. (9)."""
        return np.array(self.linear_damping)[SURGE_SWAY_YAW]

    @property
    def planar_quadratic_damping(self) -> np.ndarray:
        """D_Q in surge, sway, yaw, eq. (10)."""
        return np.array(self.quadratic_damping)[SURGE_SWAY_YAW]


@dataclasses.dataclass(frozen=True)
class Minerva(PlanarModel):
    """Minerva HAUV. Order of 6-vectors: surge, sway, heave, roll, pitch, yaw."""

    # Rigid-body mass and principal inertia, kg and kg m^2 [Mo15].
    rigid_mass: float = 460.0
    rigid_inertia: tuple[float, float, float] = (105.26, 104.02, 50.31)
    # Added mass, kg and kg m^2 [Mo15].
    added_mass: tuple[float, ...] = (293.0, 302.0, 326.0, 52.0, 52.0, 57.0)
    # Linear damping, N s/m and N m s/rad [Mo15].
    linear_damping: tuple[float, ...] = (29.0, 41.0, 254.0, 34.0, 59.0, 45.0)
    # Quadratic damping, N s^2/m^2 and N m s^2/rad^2 [Mo15].
    quadratic_damping: tuple[float, ...] = (292.0, 584.0, 635.0, 84.0, 148.0, 100.0)
    # Centre of buoyancy above the centre of gravity, m [Mo15: COG z=+0.15, COB
    # z=-0.12 in a z-down frame]. The body origin (CO) is the COG [Paper, Sec. 2.2].
    cob_above_cog: float = 0.27
    # Net buoyancy B - W as a fraction of the dry weight; 0 is neutral [Paper, Sec. 2.1].
    net_buoyancy_fraction: float = 0.0
    # Hull box, m: length, width, height. Commonly quoted for Minerva, approximate [Ours]; one parameter.
    hull_size: tuple[float, float, float] = (1.44, 0.82, 0.80)
    thrusters: tuple[Thruster, ...] = dataclasses.field(default_factory=_minerva_thrusters)
    # Thruster operating limit, N [Paper, Sec. 3 and requirement 3]; 340 N is the maximum.
    thrust_limit: float = OPERATING_THRUST_N

    def __post_init__(self):
        _positive(self.rigid_mass, "Minerva.rigid_mass")
        for name in ("rigid_inertia", "hull_size"):
            vals = _vec(getattr(self, name), 3, f"Minerva.{name}")
            if min(vals) <= 0:
                raise ValueError(f"Minerva.{name} must be positive, got {vals}")
            object.__setattr__(self, name, vals)
        for name in ("added_mass", "linear_damping", "quadratic_damping"):
            vals = _vec(getattr(self, name), 6, f"Minerva.{name}")
            if min(vals) < 0:
                raise ValueError(f"Minerva.{name} must be non-negative, got {vals}")
            object.__setattr__(self, name, vals)
        _positive(self.thrust_limit, "Minerva.thrust_limit")
        if len(self.thrusters) != 5:
            raise ValueError(f"Minerva.thrusters must hold 5 thrusters, got {len(self.thrusters)}")

    @property
    def folded_mass(self) -> float:
        """Isotropic body mass in MuJoCo: rigid mass plus the smallest (surge) added mass, kg."""
        return self.rigid_mass + min(self.added_mass[:3])

    @property
    def added_mass_remainder(self) -> np.ndarray:
        """Translational added mass not folded into the body, kg: (0, 9, 33)."""
        return self.rigid_mass + np.array(self.added_mass[:3]) - self.folded_mass

    @property
    def folded_inertia(self) -> np.ndarray:
        """Principal inertia with rotational added mass folded in, kg m^2."""
        return np.array(self.rigid_inertia) + np.array(self.added_mass[3:])


@dataclasses.dataclass(frozen=True)
class Payload:
    """Cubic container carried under the hulls [Paper, Sec. 5; DNV10].

    The paper gives neither size nor mass. We choose a 0.5 m cube (125 l), small
    enough that its drag and inertia stay a modest fraction of what two hulls can
    push, as the paper assumes when it models the hulls alone.
    """

    side: float = 0.5  # m, our choice
    # COG below the geometric centre (= COB of a full cube), m. Our choice: a
    # bottom-heavy container (ballast in its floor) gives a righting moment.
    cog_below_cob: float = 0.1
    # Net buoyancy B - W as a fraction of the dry weight; 0 is neutral [Paper, Sec. 5].
    net_buoyancy_fraction: float = 0.0
    added_mass_coefficient: float = 0.67  # C_A, reference volume a^3 [DNV10, cube]
    drag_coefficient: float = 1.05  # C_D, face-on, reference area a^2 [DNV10]
    # Linear (skin-friction) damping as a fraction of the quadratic coefficient
    # times 0.1 m/s: keeps the low-speed response well damped. Our choice.
    linear_damping_fraction: float = 0.1

    def __post_init__(self):
        _positive(self.side, "Payload.side")
        if not (0 <= self.cog_below_cob < self.side / 2):
            raise ValueError(
                f"Payload.cog_below_cob must lie in [0, side/2) = [0, {self.side / 2}), "
                f"got {self.cog_below_cob}"
            )
        if not math.isfinite(self.net_buoyancy_fraction) or self.net_buoyancy_fraction <= -1:
            raise ValueError(
                f"Payload.net_buoyancy_fraction must be finite and > -1, got {self.net_buoyancy_fraction}"
            )
        _positive(self.added_mass_coefficient, "Payload.added_mass_coefficient")
        _positive(self.drag_coefficient, "Payload.drag_coefficient")

    def volume(self) -> float:
        return self.side**3

    def displaced_mass(self, water: Water) -> float:
        """rho a^3, kg."""
        return water.density * self.volume()

    def dry_mass(self, water: Water) -> float:
        """Container plus cargo, kg, from B = (1 + f) W."""
        return self.displaced_mass(water) / (1.0 + self.net_buoyancy_fraction)

    def added_mass(self, water: Water) -> float:
        """C_A rho a^3, kg, the same on all three axes for a cube [DNV10]."""
        return self.added_mass_coefficient * self.displaced_mass(water)

    def quadratic_damping(self, water: Water) -> np.ndarray:
        """6-vector: 0.5 rho C_D a^2 on each axis; strip theory rho C_D a^5 / 16 in rotation."""
        lin = 0.5 * water.density * self.drag_coefficient * self.side**2
        rot = water.density * self.drag_coefficient * self.side**5 / 16.0
        return np.array([lin, lin, lin, rot, rot, rot])

    def linear_damping(self, water: Water) -> np.ndarray:
        return self.linear_damping_fraction * 0.1 * self.quadratic_damping(water)


#: Constraint impedance of a rope's length limit, MuJoCo's least (mjMINIMP): the limit then acts as
#: the rope's spring and damper alone (docs/payload.md, "the rope in MuJoCo").
ROPE_IMPEDANCE = 1e-4


@dataclasses.dataclass(frozen=True)
class Cable:
    """A rope from a hull's bottom centre to the payload's top [Paper, Sec. 5]: a linear
    spring EA / L with a damper, taut above its length, slack below it; optionally in series
    with a soft in-line element (a shock absorber or soft sling) of stiffness ``k_s`` and stroke
    ``s``, which bottoms out onto the rope once its stroke is used up.

    The default is a 12 mm polyester rope: minimum breaking load 22.6 kN [ETB, polyester
    rope, 12 mm], axial stiffness EA = 20 x MBL (our reading of a polyester rope's working
    stiffness, EA / MBL of about 15 to 35 in mooring practice; no data sheet at hand gives
    it, so EA_N is a key of its own), mass per metre 679 d^2 [MoorPy, polyester]. A rope of
    ``material`` takes its numbers from :mod:`lfmujoco.ropes` (:func:`lfmujoco.cables.rope_of`).
    docs/payload.md ("Ropes") gives the numbers and their reading.

    The force-stretch law of rope and element in series, with k_r = EA / L, stretch x and
    the bottoming tension T_b = k_s s: T = k x while T < T_b, k = k_r k_s / (k_r + k_s); past
    the bottoming stretch x_b = s (k_r + k_s) / k_r, T = T_b + k_r (x - x_b). Without the
    element, T = k_r x.

    [ETB] The Engineering ToolBox, "Polyester Rope - Strength" (3-strand and 8-strand
    polyester rope: minimum breaking strength, 12 mm: 5085 lbf = 22.6 kN).
    [MoorPy] NREL MoorPy, moorpy/library/MoorProps_default.yaml (lfmujoco.ropes).
    [B30.9] ASME B30.9, Slings: design factor 5 for synthetic-rope and wire-rope slings.
    """

    length: float = 3.0  # m [Paper, Sec. 5]; the scene takes each cable's length from the geometry
    EA_N: float = 20.0 * 22.6e3  # N, axial stiffness EA (see above)
    damping_ratio: float = 0.05  # of the taut rope's axial mode with the payload; our choice (docs/payload.md)
    diameter_m: float = 0.012  # m [ETB, 12 mm]
    # N/s: a slack rope that turns taut with its tension rising faster than this (EA / L times its
    # stretch rate at that instant) is a snap; our threshold (docs/payload.md)
    snap_rate_N_per_s: float = 1000.0
    width: float = 0.015  # m, drawn radius only
    material: str | None = None  # None: the project's default rope (above); else a key of lfmujoco.ropes.MATERIALS
    mbl_N: float = 22.6e3  # N, minimum breaking load [ETB, 12 mm]
    safety_factor: float = 5.0  # WLL = MBL / safety_factor [B30.9, design factor 5]
    mass_per_m: float = 679.0 * 0.012**2  # kg/m, dry [MoorPy, polyester: 679 d^2]
    EA_dynamic_N: float | None = None  # N, the dynamic stiffness where the source gives one (reported; not simulated)
    soft_stiffness_N_per_m: float | None = None  # N/m, the soft in-line element's stiffness k_s; None: none
    soft_stroke_m: float | None = None  # m, its stroke s; past it, it bottoms out onto the rope

    def __post_init__(self):
        _positive(self.length, "Cable.length")
        _positive(self.EA_N, "Cable.EA_N")
        _positive(self.diameter_m, "Cable.diameter_m")
        _positive(self.snap_rate_N_per_s, "Cable.snap_rate_N_per_s")
        if not math.isfinite(self.damping_ratio) or self.damping_ratio < 0:
            raise ValueError(f"Cable.damping_ratio must be a finite number >= 0, got {self.damping_ratio}")
        _positive(self.mbl_N, "Cable.mbl_N")
        _positive(self.mass_per_m, "Cable.mass_per_m")
        if not (math.isfinite(self.safety_factor) and self.safety_factor >= 1):
            raise ValueError(f"Cable.safety_factor must be a finite number >= 1, got {self.safety_factor}")
        if self.EA_dynamic_N is not None:
            _positive(self.EA_dynamic_N, "Cable.EA_dynamic_N")
        if self.material is not None:
            if self.material not in MATERIALS:
                raise ValueError(f"Cable.material must be None or one of {sorted(MATERIALS)}, got {self.material!r}")
        if (self.soft_stiffness_N_per_m is None) != (self.soft_stroke_m is None):
            raise ValueError("Cable.soft_stiffness_N_per_m and Cable.soft_stroke_m come together (a soft element "
                             f"needs both), got {self.soft_stiffness_N_per_m!r} and {self.soft_stroke_m!r}")
        if self.soft_stiffness_N_per_m is not None:
            _positive(self.soft_stiffness_N_per_m, "Cable.soft_stiffness_N_per_m")
            _positive(self.soft_stroke_m, "Cable.soft_stroke_m")

    @property
    def wll_N(self) -> float:
        """N, the working load limit: MBL / safety_factor."""
        return self.mbl_N / self.safety_factor

    @property
    def soft_element(self) -> bool:
        """Whether a soft in-line element is in series with the rope."""
        return self.soft_stiffness_N_per_m is not None

    @property
    def bottoming_tension_N(self) -> float:
        """N, the tension at which the soft element's stroke is used up, k_s s (inf without one)."""
        return self.soft_stiffness_N_per_m * self.soft_stroke_m if self.soft_element else math.inf

    def stiffness(self, length) -> np.ndarray:
        """EA / L of a rope of ``length`` m (one or an array), N/m: the rope alone."""
        return self.EA_N / np.asarray(length, dtype=float)

    def _series(self, k_rope: np.ndarray) -> np.ndarray:
        """N/m, rope ``k_rope`` and soft element in series, k_r k_s / (k_r + k_s)."""
        k_s = self.soft_stiffness_N_per_m
        return k_rope * k_s / (k_rope + k_s)

    def axial_stiffness(self, length, tension=None) -> np.ndarray:
        """N/m, the cable's stiffness dT/dx at ``tension`` (N; None: the small-load value), for
        ``length`` m (one or an array): EA / L alone, or with a soft element the series stiffness
        k_r k_s / (k_r + k_s) while the tension is below k_s s, and k_r = EA / L from there."""
        k_r = self.stiffness(length)
        if not self.soft_element:
            return k_r
        k = self._series(k_r)
        if tension is None:
            return k
        return np.where(np.asarray(tension, dtype=float) < self.bottoming_tension_N, k, k_r)

    def bottoming_stretch(self, length) -> np.ndarray:
        """m, the total stretch at which the soft element bottoms out, s (k_r + k_s) / k_r
        (inf without one), for ``length`` m."""
        k_r = self.stiffness(length)
        if not self.soft_element:
            return np.full(np.shape(k_r), np.inf)
        return self.soft_stroke_m * (k_r + self.soft_stiffness_N_per_m) / k_r

    def tension(self, stretch, length) -> np.ndarray:
        """N, the tension of the cable stretched ``stretch`` m beyond its ``length`` m (zero when
        slack): the piecewise-linear law of the class docstring."""
        x = np.maximum(stretch, 0.0)
        k_r = self.stiffness(length)
        if not self.soft_element:
            return k_r * x
        k = self._series(k_r)
        x_b = self.bottoming_stretch(length)
        return np.where(x < x_b, k * x, self.bottoming_tension_N + k_r * (x - x_b))

    def stretch(self, tension, length) -> np.ndarray:
        """m, the static stretch of rope and soft element under ``tension`` N (<= 0: none), for
        ``length`` m: the inverse of :meth:`tension`."""
        t = np.maximum(np.asarray(tension, dtype=float), 0.0)
        k_r = self.stiffness(length)
        if not self.soft_element:
            return t / k_r
        t_b = self.bottoming_tension_N
        return np.where(t < t_b, t / self._series(k_r), self.bottoming_stretch(length) + (t - t_b) / k_r)

    def solref(self, length, invweight) -> np.ndarray:
        """MuJoCo's direct ``solref`` = (-stiffness, -damping) of a tendon limit that acts as this rope
        (with a soft element, as rope and element in series: :meth:`axial_stiffness` at small load).

        With a constant impedance d (``solimp`` = (d, d, ...)), MuJoCo's limit force is
        f = -(stiffness r + damping v + d a) / ((1 - d) A0), where r is the stretch, v its rate,
        a its acceleration and A0 the tendon's ``invweight0`` (MuJoCo's Computation chapter,
        "Solver parameters", the direct format). So stiffness = (EA / L)(1 - d) A0 gives the rope's
        EA / L exactly, damping = 2 zeta (1 - d) sqrt((EA / L) A0) a damping ratio zeta on the
        effective mass 1 / A0, and d = ROPE_IMPEDANCE leaves a virtual mass of 1e-4 / A0.
        Returns (n, 2) for ``length`` and ``invweight`` (n,).
        """
        k = self.axial_stiffness(length)
        a0 = np.asarray(invweight, dtype=float)
        d = ROPE_IMPEDANCE
        return np.stack([-k * (1 - d) * a0, -2.0 * self.damping_ratio * (1 - d) * np.sqrt(k * a0)], axis=-1)

    def stop_solref(self, length, invweight) -> np.ndarray:
        """``solref`` of the second limit, on the same path from :meth:`bottoming_stretch` on,
        that turns the series stiffness k into the rope's k_r once the soft element bottoms out:
        stiffness k_r - k, and damping that lifts the sum's to the damping ratio on k_r,
        2 zeta (1 - d)(sqrt(k_r A0) - sqrt(k A0)) (:meth:`solref`). Returns (n, 2)."""
        if not self.soft_element:
            raise ValueError("Cable.stop_solref needs a soft element (soft_stiffness_N_per_m and soft_stroke_m)")
        k_r = self.stiffness(length)
        k = self._series(k_r)
        a0 = np.asarray(invweight, dtype=float)
        d = ROPE_IMPEDANCE
        damping = 2.0 * self.damping_ratio * (1 - d) * (np.sqrt(k_r * a0) - np.sqrt(k * a0))
        return np.stack([-(k_r - k) * (1 - d) * a0, -damping], axis=-1)


WATER = Water()
MINERVA = Minerva()
PAYLOAD = Payload()
CABLE = Cable()
