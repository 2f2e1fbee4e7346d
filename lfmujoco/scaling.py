"""Non-dimensional gains and requirements: Fossen's Bis system, scaled by a vehicle's
mass, length and gravity (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, Sec. 7.2.2, Table 7.2).

The paper ends: "the non-dimensional parameters could be used so that they can be used
for any type of autonomous underwater vehicle". In the Bis system every quantity is
divided by the unit its dimensions make of the vehicle's mass m (kg), its length L (m)
and g (m/s^2): time by sqrt(L / g), speed by sqrt(g L), force by m g, moment by m g L.
A gain has the dimensions of its output over its input, so

    kp of a force PID on a position error:   N/m          / (m g / L)
    kd of it:                                N s/m        / (m g / sqrt(g L))
    ki of it:                                N/(m s)      / (m g / (L sqrt(L / g)))
    a moment PID on an angle: kp N m/rad     / (m g L), kd N m s/rad / (m g L sqrt(L / g))
    a PID of accelerations on velocities (the follower's "acceleration" output, Method 1):
    kp 1/s / sqrt(g / L), ki 1/s^2 / (g / L), kd (none) / 1; the formation gain k 1/s / sqrt(g / L)

Two vehicles with one set of Bis gains fly geometrically similar missions (every length
scaled by L_B / L_A, every time by sqrt(L_B / L_A)) with the same non-dimensional errors
where their non-dimensional dynamics agree; the requirements scale as the lengths do.
:data:`DIMENSIONS` names every gain of a scenario by its (mass, length, time) exponents,
and :func:`convert_gains` carries a scenario's gains, path, speeds, current and
requirements from one vehicle to another (the ``bluerov-trio`` scenario is ``team3``'s
on a BlueROV2 Heavy, tests/controllers/test_scaling.py checks it).

Example
-------
>>> from lfmujoco.vehicles import load_vehicle
>>> b = bis_units(load_vehicle("bluerov2_heavy"))
>>> round(b.speed, 3), round(b.time, 4)  # sqrt(g L) m/s, sqrt(L / g) s
(2.117, 0.2159)
"""

from __future__ import annotations

import dataclasses
import math

from lfmujoco.params import WATER

__all__ = ["BisUnits", "bis_units", "DIMENSIONS", "to_bis", "from_bis", "convert_scenario"]


@dataclasses.dataclass(frozen=True)
class BisUnits:
    """The Bis units of one vehicle: mass m (kg), length L (m), gravity g (m/s^2)."""

    mass: float
    length: float
    gravity: float = WATER.gravity

    @property
    def time(self) -> float:
        """sqrt(L / g), s."""
        return math.sqrt(self.length / self.gravity)

    @property
    def speed(self) -> float:
        """sqrt(g L), m/s."""
        return math.sqrt(self.gravity * self.length)

    def unit(self, mass_exp: float, length_exp: float, time_exp: float) -> float:
        """The unit m^a L^b T^c of a quantity of those dimensions."""
        return self.mass ** mass_exp * self.length ** length_exp * self.time ** time_exp


def bis_units(vehicle, water=WATER) -> BisUnits:
    """The Bis units of a vehicle (a library :class:`~lfmujoco.vehicles.Vehicle` or the
    Minerva dataclass): its rigid mass and its hull's length."""
    return BisUnits(float(vehicle.rigid_mass), float(vehicle.hull_size[0]), float(water.gravity))


#: (mass, length, time) exponents of each gain, per axis group: a force PID on a position
#: (surge, sway) and a moment PID on an angle (yaw).
_FORCE_ON_POSITION = {"kp": (1, 0, -2), "ki": (1, 0, -3), "kd": (1, 0, -1)}  # N/m = kg s^-2, ...
_MOMENT_ON_ANGLE = {"kp": (1, 2, -2), "ki": (1, 2, -3), "kd": (1, 2, -1)}  # N m/rad = kg m^2 s^-2, ...
_ACCEL_ON_VELOCITY = {"kp": (0, 0, -1), "ki": (0, 0, -2), "kd": (0, 0, 0)}  # (m/s^2)/(m/s) = 1/s, ...
DIMENSIONS = {
    "leader": (_FORCE_ON_POSITION, _FORCE_ON_POSITION, _MOMENT_ON_ANGLE),  # surge, sway, yaw [Paper Sec. 3]
    "follower": (_ACCEL_ON_VELOCITY,) * 3,  # Method 1 with output = "acceleration" (docs/follower-gains.md)
    "depth.heave": _FORCE_ON_POSITION,
    "depth.roll": _MOMENT_ON_ANGLE,
    "depth.pitch": _MOMENT_ON_ANGLE,
    "formation.k": (0, 0, -1),
}


def to_bis(value: float, dims, units: BisUnits) -> float:
    """A dimensional value over its Bis unit."""
    return float(value) / units.unit(*dims)


def from_bis(value: float, dims, units: BisUnits) -> float:
    """A Bis value times its unit: dimensional again."""
    return float(value) * units.unit(*dims)


def _convert(value, dims, a: BisUnits, b: BisUnits) -> float:
    return from_bis(to_bis(value, dims, a), dims, b)


def convert_scenario(raw: dict, a: BisUnits, b: BisUnits) -> dict:
    """A scenario table's gains, path, times, current, offsets, payload and requirements
    carried from vehicle ``a`` to vehicle ``b`` by keeping their Bis values. The leader
    must fly the PID and the followers Method 1 with output "acceleration"."""
    import copy

    out = copy.deepcopy(raw)
    lam, tau = b.length / a.length, b.time / a.time  # length and time ratios
    bis = raw.get("gains", "si") == "bis"  # non-dimensional gains stay as they are
    form = _convert_gains(out, a, b, tau, bis)
    _convert_layout(out, form, lam, tau)
    _convert_times(out, raw, tau)
    _convert_sea_payload_noise(out, lam, tau)
    return out


def _convert_gains(out: dict, a: BisUnits, b: BisUnits, tau: float, bis: bool) -> dict:
    """The controllers' gains of ``out`` carried from ``a`` to ``b`` (unless they are Bis
    already); returns its ``formation`` table."""
    for role in ("leader", "follower"):
        sec = out.get(role, {})
        for g in (() if bis else ("kp", "ki", "kd")):
            if g in sec:
                vals = sec[g] if isinstance(sec[g], list) else [sec[g]] * 3
                sec[g] = [_convert(v, DIMENSIONS[role][i][g], a, b) for i, v in enumerate(vals)]
        if role == "follower" and "derivative_filter_tau" in sec and not bis:
            sec["derivative_filter_tau"] = sec["derivative_filter_tau"] * tau
    depth = out.setdefault("depth", {})
    for axis, default in (("heave", (1500.0, 100.0, 2000.0)), ("roll", (300.0, 0.0, 400.0))):
        if bis:
            break
        dims = DIMENSIONS[f"depth.{axis}"]
        depth[axis] = [_convert(v, dims[g], a, b) for v, g in zip(depth.get(axis, default), ("kp", "ki", "kd"))]
    if "pitch" in depth and not bis:
        depth["pitch"] = [_convert(v, DIMENSIONS["depth.pitch"][g], a, b) for v, g in zip(depth["pitch"],
                                                                                          ("kp", "ki", "kd"))]
    form = out.setdefault("formation", {})
    k = form.get("k", 1.0)
    if not bis:
        form["k"] = [_convert(v, DIMENSIONS["formation.k"], a, b) for v in (k if isinstance(k, list) else [k] * 3)]
    return form


def _convert_layout(out: dict, form: dict, lam: float, tau: float) -> None:
    """The formation's spacing and offsets and the path's waypoints by the length ratio,
    its segment times by the time ratio."""
    if "spacing" in form:
        form["spacing"] = form["spacing"] * lam
    for f in form.get("followers", []) or []:
        f["offset"] = [f["offset"][0] * lam, f["offset"][1] * lam, f["offset"][2]]
    traj = out.get("trajectory", {})
    if "waypoints" in traj:
        traj["waypoints"] = [[w[0] * lam, w[1] * lam, w[2]] for w in traj["waypoints"]]
        traj["segment_times"] = [t * tau for t in traj["segment_times"]]


def _convert_times(out: dict, raw: dict, tau: float) -> None:
    """The control period, the duration and the settle time, by the time ratio."""
    # the control period is a time too: scaled, then floored to a whole number of physics steps
    dt = out.get("timestep", 0.01)
    period = out.get("control_period", 0.1) * tau
    out["control_period"] = round(max(1, math.floor(period / dt + 1e-9)) * dt, 12)
    for key in ("duration", "settle_time"):
        if key in out:
            out[key] = out[key] * tau
    out["duration"] = out.get("duration", 200.0) * (1.0 if "duration" in raw else tau)
    out["settle_time"] = out.get("settle_time", 30.0) * (1.0 if "settle_time" in raw else tau)


def _convert_sea_payload_noise(out: dict, lam: float, tau: float) -> None:
    """The current, the payload, the noise and the requirements of ``out``."""
    if "current" in out:
        out["current"] = [c * lam / tau for c in out["current"]]
    pay = out.setdefault("payload", {})
    pay["side"] = pay.get("side", 0.5) * lam
    pay["cog_below_cob"] = pay.get("cog_below_cob", 0.1) * lam
    if "padeye_spread" in pay:
        pay["padeye_spread"] = pay["padeye_spread"] * lam
    est = out.get("estimation")
    if est and est.get("enabled"):  # the noise: positions by L, angles as they are, velocities by L / T
        std = est.get("measurement_std", [1.0, 1.0, 0.0])
        est["measurement_std"] = [std[0] * lam, std[1] * lam, std[2]]
        cov = est.get("measurement_cov", 1.0)
        est["measurement_cov"] = [c * lam**2 for c in (cov if isinstance(cov, list) else [cov] * 3)][:2] + [
            (cov[2] if isinstance(cov, list) else cov)]
        d = est.get("disturbance_std", 0.01)
        d = d if isinstance(d, list) else [d] * 6
        est["disturbance_std"] = [d[0] * lam, d[1] * lam, d[2], d[3] * lam / tau, d[4] * lam / tau, d[5] / tau]
    req = out.setdefault("requirements", {})
    for key, default in (("follower_rmse_m", 3.0), ("leader_rmse_m", 5.0), ("station_error_m", 1.0)):
        req[key] = req.get(key, default) * lam
