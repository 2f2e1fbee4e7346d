"""The vehicle library: a vehicle is a folder, and a new one is a new folder, no code.

A folder holds

- ``vehicle.xml``: the MJCF of one hull: a body ``hull`` with a collision box
  ``hull_collision``, the cable's site, one site per thruster with a site actuator of
  the same name acting on it (in the order of ``vehicle.toml``'s list), and the sensors
  ``position``, ``orientation``, ``linear_velocity`` and ``angular_velocity``;
- ``vehicle.toml``: its hydrodynamic parameters (mass, volume, CG and CB, added mass,
  linear and quadratic damping), its hull box, and its thrusters (their sites and the
  forward and reverse limits). :mod:`lfmujoco.scene` writes the parameters into the
  body's ``user`` data, which the C callback (``lfmujoco/_hydro.c``) reads;
- ``README.md``: where every number comes from.

The built-in folders are ``models/vehicles/minerva`` (the paper's vehicle) and
``models/vehicles/bluerov2_heavy``. :func:`load_vehicle` takes a built-in name or the
path of any folder, checks everything, and refuses a bad folder naming the file and the
key: a missing parameter, a negative mass, a non-finite entry, a thruster site the model does
not have. :func:`hull_rates` gives a hull's fastest rates, and :func:`check_timestep` holds the
physics step against them (docs/vehicles.md, "The timestep").

Example
-------
>>> v = load_vehicle("bluerov2_heavy")
>>> v.rigid_mass, v.n_thrusters, round(v.folded_mass, 2)
(13.5, 8, 19.86)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

from lfmujoco.params import WATER, PlanarModel, Water

__all__ = ["Vehicle", "VehicleError", "load_vehicle", "builtin_vehicles", "VEHICLES_DIR", "SENSORS", "DOFS",
           "HullRates", "hull_rates", "check_timestep", "StepWarning", "STEP_ACCURACY_LIMIT", "STEP_STABILITY_LIMIT"]

#: The built-in vehicle folders, shipped inside the package (``lfmujoco.models``).
VEHICLES_DIR = resources.files("lfmujoco.models") / "vehicles"
#: The sensors every hull must carry, read by name (:class:`lfmujoco.sim.Simulation`).
SENSORS = ("position", "orientation", "linear_velocity", "angular_velocity")
_HYDRO_KEYS = ("rigid_mass_kg", "rigid_inertia_kgm2", "cog_m", "cob_m", "added_mass", "linear_damping",
               "quadratic_damping")


class VehicleError(ValueError):
    """A vehicle folder that cannot be used: the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class Vehicle(PlanarModel):
    """One vehicle of the library. Order of 6-vectors: surge, sway, heave, roll, pitch, yaw;
    body frame x forward, y to port, z up; SI units."""

    name: str
    folder: str  # the folder it was read from
    description: str
    rigid_mass: float  # kg
    rigid_inertia: tuple[float, float, float]  # kg m^2, principal, about the CG
    volume: float | None  # m^3, displaced; None: neutrally buoyant (B = W)
    cog: tuple[float, float, float]  # m, from the body origin
    cob: tuple[float, float, float]  # m, from the body origin
    added_mass: tuple[float, ...]  # kg, kg m^2
    linear_damping: tuple[float, ...]  # N s/m, N m s/rad
    quadratic_damping: tuple[float, ...]  # N s^2/m^2, N m s^2/rad^2
    hull_size: tuple[float, float, float]  # m: length, width, height of the collision box
    cable_site: str
    thruster_sites: tuple[str, ...]
    forward_limit: float  # N, each thruster along its site's +z
    reverse_limit: float  # N, each thruster along its site's -z (a positive number)
    # read from the compiled vehicle.xml: each thruster's unit axis and position, body frame
    thruster_axes: tuple[tuple[float, float, float], ...] = ()
    thruster_positions: tuple[tuple[float, float, float], ...] = ()

    @property
    def n_thrusters(self) -> int:
        return len(self.thruster_sites)

    @property
    def length(self) -> float:
        """The characteristic length L of the non-dimensional systems, m: the hull's length."""
        return self.hull_size[0]

    @property
    def thrust_limit(self) -> float:
        """The forward limit, N (what the paper's symmetric thruster calls its limit)."""
        return self.forward_limit

    @property
    def xml_path(self) -> Path:
        return Path(self.folder) / "vehicle.xml"

    def buoyancy(self, water: Water = WATER) -> float:
        """B = rho g V, N; W for a neutral vehicle."""
        if self.volume is None:
            return self.rigid_mass * water.gravity
        return water.density * water.gravity * self.volume

    def net_buoyancy(self, water: Water = WATER) -> float:
        """B - W, N: what the vertical thrusters must hold besides any payload."""
        return self.buoyancy(water) - self.rigid_mass * water.gravity

    @property
    def folded_mass(self) -> float:
        """Isotropic body mass in MuJoCo: rigid mass plus the smallest translational added mass, kg."""
        return self.rigid_mass + min(self.added_mass[:3])

    @property
    def folded_inertia(self) -> np.ndarray:
        """Principal inertia with the rotational added mass folded in, kg m^2."""
        return np.array(self.rigid_inertia) + np.array(self.added_mass[3:])


def builtin_vehicles() -> dict[str, object]:
    """Name -> folder of every built-in vehicle."""
    return {p.name: p for p in sorted(VEHICLES_DIR.iterdir(), key=lambda p: p.name)
            if p.is_dir() and (p / "vehicle.toml").is_file()}


def _folder(name_or_path) -> Path:
    registry = builtin_vehicles()
    text = str(name_or_path)
    if text in registry:
        with resources.as_file(registry[text]) as real:
            return Path(real)
    path = Path(text)
    if not path.is_dir():
        raise VehicleError(f"unknown vehicle {text!r}; built-in vehicles: {sorted(registry)} (or give the path of "
                           "a vehicle folder)")
    return path


def _vec(table: dict, key: str, n: int, where: str, *, section: str, minimum=None,
         strict=False) -> tuple[float, ...]:
    """``table[key]``: a list of ``n`` finite numbers (every one of them), each >= ``minimum``
    (> with ``strict``); a message names ``section.key``."""
    name = f"{section}.{key}"
    if key not in table:
        raise VehicleError(f"{where}: missing key {name}")
    value = table[key]
    if not isinstance(value, list) or len(value) != n or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise VehicleError(f"{where}: {name} must be a list of {n} numbers, got {value!r}")
    out = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise VehicleError(f"{where}: {name} must be finite in every entry, got {list(out)}")
    if minimum is not None and any((v <= minimum) if strict else (v < minimum) for v in out):
        rel = ">" if strict else ">="
        raise VehicleError(f"{where}: {name} must be {rel} {minimum:g} in every entry, got {list(out)}")
    return out


def _number(table: dict, key: str, where: str, *, section: str) -> float:
    name = f"{section}.{key}"
    if key not in table:
        raise VehicleError(f"{where}: missing key {name}")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise VehicleError(f"{where}: {name} must be a finite number, got {value!r}")
    if value <= 0:
        raise VehicleError(f"{where}: {name} must be > 0, got {value!r}")
    return float(value)


def _table(raw: dict, key: str, where: str, allowed: set[str]) -> dict:
    table = raw.get(key)
    if not isinstance(table, dict):
        raise VehicleError(f"{where}: missing table [{key}]")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise VehicleError(f"{where}: unknown key {key}.{unknown[0]}; allowed keys in [{key}]: {sorted(allowed)}")
    return table


@functools.lru_cache(maxsize=32)
def _load(folder: str) -> Vehicle:
    path = Path(folder)
    toml_path = path / "vehicle.toml"
    where = str(toml_path)
    if not toml_path.is_file():
        raise VehicleError(f"{path}: a vehicle folder needs vehicle.toml (and vehicle.xml, README.md)")
    try:
        raw = tomllib.loads(toml_path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise VehicleError(f"{where}: not valid TOML: {exc}") from None
    unknown = sorted(set(raw) - {"name", "description", "model", "hydro", "hull", "thrusters"})
    if unknown:
        raise VehicleError(f"{where}: unknown key {unknown[0]}; allowed: ['description', 'hull', 'hydro', 'model', "
                           "'name', 'thrusters']")
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise VehicleError(f"{where}: missing key name (the vehicle's name)")
    if raw.get("model", "vehicle.xml") != "vehicle.xml":
        raise VehicleError(f"{where}: model must be 'vehicle.xml', got {raw['model']!r}")
    hydro = _table(raw, "hydro", where, set(_HYDRO_KEYS) | {"volume_m3", "neutral"})
    k = "hydro."
    for key in _HYDRO_KEYS:
        if key not in hydro:
            raise VehicleError(f"{where}: missing key {k}{key}")
    mass = hydro["rigid_mass_kg"]
    if isinstance(mass, bool) or not isinstance(mass, (int, float)) or not math.isfinite(mass) or mass <= 0:
        raise VehicleError(f"{where}: {k}rigid_mass_kg must be a positive mass in kg, got {mass!r}")
    inertia = _vec(hydro, "rigid_inertia_kgm2", 3, where, section="hydro", minimum=0.0, strict=True)
    if ("volume_m3" in hydro) == bool(hydro.get("neutral", False)):
        raise VehicleError(f"{where}: give {k}volume_m3 (m^3) or {k}neutral = true, one of them")
    volume = None if hydro.get("neutral", False) else _number(hydro, "volume_m3", where, section="hydro")
    cog = _vec(hydro, "cog_m", 3, where, section="hydro")
    cob = _vec(hydro, "cob_m", 3, where, section="hydro")
    added = _vec(hydro, "added_mass", 6, where, section="hydro", minimum=0.0)
    linear = _vec(hydro, "linear_damping", 6, where, section="hydro", minimum=0.0)
    quadratic = _vec(hydro, "quadratic_damping", 6, where, section="hydro", minimum=0.0)
    hull = _table(raw, "hull", where, {"size_m", "cable_site"})
    size = _vec(hull, "size_m", 3, where, section="hull", minimum=0.0, strict=True)
    cable_site = hull.get("cable_site", "cable")
    thr = _table(raw, "thrusters", where, {"sites", "forward_limit_N", "reverse_limit_N"})
    sites = thr.get("sites")
    if not isinstance(sites, list) or not sites or not all(isinstance(s, str) for s in sites):
        raise VehicleError(f"{where}: thrusters.sites must be a non-empty list of site names, got {sites!r}")
    if len(set(sites)) != len(sites):
        raise VehicleError(f"{where}: thrusters.sites names a site twice: {sites}")
    forward = _number(thr, "forward_limit_N", where, section="thrusters")
    reverse = _number(thr, "reverse_limit_N", where, section="thrusters")
    vehicle = Vehicle(name=name, folder=str(path), description=str(raw.get("description", "")),
                      rigid_mass=float(mass), rigid_inertia=inertia, volume=volume, cog=cog, cob=cob,
                      added_mass=added, linear_damping=linear, quadratic_damping=quadratic, hull_size=size,
                      cable_site=str(cable_site), thruster_sites=tuple(sites), forward_limit=forward,
                      reverse_limit=reverse)
    axes, positions = _check_model(vehicle)
    return dataclasses.replace(vehicle, thruster_axes=axes, thruster_positions=positions)


def _check_model(v: Vehicle) -> tuple[tuple, tuple]:
    """vehicle.xml must hold what vehicle.toml and lfmujoco.scene name. Returns each
    thruster's unit axis and position in the body frame."""
    from lfmujoco._mujoco import mujoco  # MuJoCo and dm_control (~0.3 s): only to check a model, not to read one

    xml = v.xml_path
    where = str(xml)
    if not xml.is_file():
        raise VehicleError(f"{Path(v.folder)}: a vehicle folder needs vehicle.xml")
    try:
        model = mujoco.MjModel.from_xml_path(str(xml))
    except ValueError as exc:
        raise VehicleError(f"{where}: MuJoCo cannot compile it: {exc}") from None

    def find(kind, name):
        return mujoco.mj_name2id(model, kind, name)

    body = find(mujoco.mjtObj.mjOBJ_BODY, "hull")
    if body < 0:
        raise VehicleError(f"{where}: needs a body named 'hull'")
    if find(mujoco.mjtObj.mjOBJ_GEOM, "hull_collision") < 0:
        raise VehicleError(f"{where}: needs a geom named 'hull_collision' (the hull's collision box)")
    for sensor in SENSORS:
        if find(mujoco.mjtObj.mjOBJ_SENSOR, sensor) < 0:
            raise VehicleError(f"{where}: needs a sensor named {sensor!r} (all of {list(SENSORS)})")
    site_names = [model.site(i).name for i in range(model.nsite)]
    toml = str(Path(v.folder) / "vehicle.toml")
    if v.cable_site not in site_names:
        raise VehicleError(f"{toml}: hull.cable_site = {v.cable_site!r} is not a site of vehicle.xml; its sites: "
                           f"{site_names}")
    for i, s in enumerate(v.thruster_sites):
        sid = find(mujoco.mjtObj.mjOBJ_SITE, s)
        if sid < 0:
            raise VehicleError(f"{toml}: thrusters.sites[{i}] = {s!r} is not a site of vehicle.xml; its sites: "
                               f"{site_names}")
        if model.site_bodyid[sid] != body:
            raise VehicleError(f"{toml}: thrusters.sites[{i}] = {s!r} must sit on the body 'hull'")
    thrusters = [a for a in range(model.nu) if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_SITE]
    acting = [model.site(model.actuator_trnid[a, 0]).name for a in thrusters]
    if acting != list(v.thruster_sites):
        raise VehicleError(f"{toml}: thrusters.sites must list the sites of vehicle.xml's site actuators in their "
                           f"order: {acting}, got {list(v.thruster_sites)}")
    axes, positions = [], []
    for a, s in zip(thrusters, v.thruster_sites):
        if model.actuator(a).name != s:
            raise VehicleError(f"{where}: the actuator on site {s!r} must be named {s!r}, got "
                               f"{model.actuator(a).name!r}")
        sid = model.actuator_trnid[a, 0]
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.site_quat[sid])
        axis = rot.reshape(3, 3) @ model.actuator_gear[a, :3]
        axes.append(tuple(float(x) for x in axis))
        positions.append(tuple(float(x) for x in model.site_pos[sid]))
    return tuple(axes), tuple(positions)


def load_vehicle(name_or_path) -> Vehicle:
    """The vehicle of a built-in name (``"bluerov2_heavy"``) or of a folder's path, checked.

    Raises
    ------
    VehicleError
        Naming the file and the key: a missing or malformed parameter, a negative mass,
        a thruster site or sensor the model lacks.
    """
    return _load(str(_folder(name_or_path).resolve()))


# -- the physics timestep against each hull's fastest rate ----------------------------------------
#: The six degrees of freedom, in the order of every 6-vector.
DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: The largest rate x timestep at which a hull's velocities stay within 1 % of an exact
#: integration: beyond it a :class:`StepWarning` (docs/vehicles.md, "The timestep"). Measured on
#: the BlueROV2 Heavy (fastest rate 34.7 1/s) against a DOP853 Fossen integration, 12 random
#: thrust profiles: the drift is first order in the step, at worst 12.3 % per unit of
#: rate x timestep (4.26 % at 10 ms, 0.80 % at 2 ms), so 1 % at 0.081.
STEP_ACCURACY_LIMIT = 0.08
#: Beyond this rate x timestep the damping, applied explicitly (MuJoCo's passive forces are
#: not in its implicit step), overshoots within one step: no integration at all, refused.
STEP_STABILITY_LIMIT = 1.0


class StepWarning(UserWarning):
    """A physics timestep too coarse for a vehicle's fastest rate: the run goes on, its
    velocities more than about 1 % from an exact integration (docs/vehicles.md)."""


@dataclasses.dataclass(frozen=True)
class HullRates:
    """The rates of one hull's velocity dynamics, per degree of freedom (:data:`DOFS`).

    Attributes
    ----------
    wrench : ndarray, (6,)
        The largest force (N) or moment (N m) its thrusters give on that axis alone, each
        thruster at its forward or reverse limit, whichever pushes that way.
    top_speed : ndarray, (6,)
        m/s, rad/s: where the damping ``D_L nu + D_Q nu^2`` equals ``wrench``.
    damping : ndarray, (6,)
        1/s: the damping linearised at the top speed over the mass with its added mass,
        ``(D_L + 2 D_Q nu_top) / (M_RB + M_A)`` (Fossen 2011, eq. (6.2), diagonal).
    restoring : ndarray, (6,)
        rad/s: the hydrostatic natural frequency ``sqrt(B z_BG / (I + A))`` in roll and
        pitch (Fossen 2011, Sec. 4.1), 0 on the other axes.
    """

    wrench: np.ndarray
    top_speed: np.ndarray
    damping: np.ndarray
    restoring: np.ndarray

    @property
    def rates(self) -> np.ndarray:
        """Each axis's fastest rate, 1/s: its damping rate or its natural frequency."""
        return np.maximum(self.damping, self.restoring)

    @property
    def fastest(self) -> tuple[float, str]:
        """The largest rate, 1/s, and its axis's name."""
        i = int(np.argmax(self.rates))
        return float(self.rates[i]), DOFS[i]


def hull_rates(p, water: Water = WATER, reverse_fraction: float = 1.0) -> HullRates:
    """The rates of a hull of parameters ``p``: a library :class:`Vehicle` or
    :class:`lfmujoco.params.Minerva`; each thruster's reverse limit times ``reverse_fraction``.

    Examples
    --------
    >>> rate, axis = hull_rates(load_vehicle("bluerov2_heavy")).fastest
    >>> round(rate, 1), axis
    (34.7, 'roll')
    """
    if isinstance(p, Vehicle):
        axes, arms = np.array(p.thruster_axes), np.array(p.thruster_positions) - np.array(p.cog)
        forward, reverse = p.forward_limit, p.reverse_limit * reverse_fraction
        buoyancy, lever = p.buoyancy(water), p.cob[2] - p.cog[2]
    else:  # Minerva's dataclass: the CG at the body origin, neutral unless its fraction says otherwise
        axes = np.array([t.direction for t in p.thrusters])
        arms = np.array([t.position for t in p.thrusters])
        forward, reverse = p.thrust_limit, p.thrust_limit * reverse_fraction
        buoyancy, lever = p.rigid_mass * water.gravity * (1.0 + p.net_buoyancy_fraction), p.cob_above_cog
    unit = np.vstack([axes.T, np.cross(arms, axes).T])  # (6, n): each thruster's wrench per N
    push = np.maximum(unit * forward, -unit * reverse).sum(axis=1)  # every thruster helping, one way
    pull = np.maximum(-unit * forward, unit * reverse).sum(axis=1)  # or the other
    wrench = np.maximum(push, pull)
    mass = np.concatenate([p.rigid_mass + np.array(p.added_mass[:3]),
                           np.array(p.rigid_inertia) + np.array(p.added_mass[3:])])
    d_l, d_q = np.array(p.linear_damping), np.array(p.quadratic_damping)
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(d_q > 0, (np.sqrt(d_l**2 + 4 * d_q * wrench) - d_l) / (2 * np.where(d_q > 0, d_q, 1.0)),
                         np.where(d_l > 0, wrench / np.where(d_l > 0, d_l, 1.0), np.inf))
    damping = np.where(np.isfinite(speed), (d_l + 2 * d_q * np.where(np.isfinite(speed), speed, 0.0)) / mass, 0.0)
    restoring = np.zeros(6)
    restoring[3:5] = np.sqrt(max(buoyancy * lever, 0.0) / mass[3:5])
    return HullRates(wrench, speed, damping, restoring)


def _round_step(limit: float, control_period: float | None) -> float | None:
    """The largest round step at most ``limit`` s of which ``control_period`` is a whole multiple."""
    for step in (0.01, 0.005, 0.004, 0.0025, 0.002, 0.001, 0.0005, 0.00025, 0.0002, 0.0001):
        ratio = control_period / step if control_period else 1.0
        if step <= limit and abs(ratio - round(ratio)) < 1e-9:
            return step
    return None


def check_timestep(hulls, timestep: float, control_period: float | None = None, water: Water = WATER,
                   reverse_fraction: float = 1.0) -> None:
    """Each hull's fastest rate (:func:`hull_rates`) against the physics timestep.

    Parameters
    ----------
    hulls : iterable of (str, Vehicle or lfmujoco.params.Minerva)
        Each hull's name and parameters.
    timestep : float
        The physics step, s (the scenario's ``timestep``).
    control_period : float, optional
        s; a suggested step divides it.
    water : Water
    reverse_fraction : float
        Each thruster's reverse limit as a fraction of its own.

    Warns
    -----
    StepWarning
        Where rate x timestep passes :data:`STEP_ACCURACY_LIMIT`: the velocities drift more
        than about 1 % from an exact integration.

    Raises
    ------
    ValueError
        Where rate x timestep passes :data:`STEP_STABILITY_LIMIT`.
    """
    import warnings

    seen = set()
    for hull, p in hulls:
        if id(p) in seen:
            continue
        seen.add(id(p))
        rate, axis = hull_rates(p, water, reverse_fraction).fastest
        product = rate * timestep
        if product <= STEP_ACCURACY_LIMIT:
            continue
        name = p.name if isinstance(p, Vehicle) else "minerva"
        limit = STEP_ACCURACY_LIMIT / rate
        step = _round_step(limit, control_period)
        advice = f"use timestep <= {limit:.3g} s" + (f", e.g. {step:g} s" if step else "")
        text = (f"timestep = {timestep:g} s is too coarse for hull {hull!r} ({name}): its fastest rate is "
                f"{rate:.1f} 1/s ({axis}, at the top speed its thrusters drive it to), rate x timestep = "
                f"{product:.3g} > ")
        if product > STEP_STABILITY_LIMIT:
            raise ValueError(text + f"{STEP_STABILITY_LIMIT:g}: the hydrodynamic damping overshoots within one "
                             f"step; {advice}")
        warnings.warn(text + f"{STEP_ACCURACY_LIMIT:g}, where its velocities drift more than 1 % from an exact "
                      f"integration (docs/vehicles.md, \"The timestep\"); {advice}", StepWarning, stacklevel=3)
