"""Compose the MuJoCo scene: a team of hulls (Minerva, or any vehicle of the library in
``models/vehicles/``, :mod:`lfmujoco.vehicles`), an optional payload and its cables.

The pieces are the files in ``models/``, put together with dm_control's
``mjcf.attach``, which prefixes every name: ``leader/``, ``follower/`` (or
``follower1/``, ``follower2/``, ... for more than one), ``payload/``. The hulls stand
at their stations (:mod:`lfmujoco.geometry`) and the payload hangs below them, so the
compiled model's default state is the team in formation with the payload at rest.

Each body's hydrodynamic parameters are written into its ``user`` data, where the C
passive-force callback (:mod:`lfmujoco.hydro`) reads them: the model carries its own
hydrodynamics into every copy, and no two models in a process can mix them up.

Sensors, read by name (:class:`lfmujoco.sim.Simulation`):

- per hull and for the payload: ``<body>/position``, ``/orientation``,
  ``/linear_velocity`` (body frame), ``/angular_velocity`` (body frame);
- per cable: ``cable_<hull>_tension`` (``tendonlimitfrc``: only ever pulls); with a soft
  element (docs/payload.md, "Ropes") a second tendon on the same path, ``cable_<hull>_stop``,
  and its ``cable_<hull>_stop_tension``: the cable's tension is the sum of the two
  (:func:`cable_tension_sensors`, :meth:`lfmujoco.sim.Simulation.cable_tensions`);
- clearances (MuJoCo's ``distance`` sensor, signed, negative when overlapping):
  ``clearance_payload_<hull>`` and ``clearance_<hull>_<hull>``, recomputed once per
  control period.

Example
-------
>>> from lfmujoco.scene import build_scene
>>> scene = build_scene(n_hulls=2, payload=True)
>>> scene.hulls
('leader', 'follower')
>>> scene.model.nu  # five thrusters per hull
10
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import math
from importlib import resources

import numpy as np

from lfmujoco._mujoco import mujoco  # first: it imports MuJoCo quietly
from dm_control import mjcf  # noqa: E402
from lfmujoco import validation
from lfmujoco.cables import rope_of, water_of
from lfmujoco.colours import hull_rgba
from lfmujoco.controllers.thruster_model import ThrusterResponse
from lfmujoco.geometry import MIN_CABLE_DROP, TeamGeometry, hull_vehicles, resolved_contacts, team_geometry
from lfmujoco.params import MINERVA, PAYLOAD, ROPE_IMPEDANCE, WATER, Cable, Minerva, Payload, Water, CABLE
from lfmujoco.scenario import parse_scenario
from lfmujoco.vehicles import check_timestep

__all__ = ["MODELS_DIR", "Scene", "build_scene", "hull_names", "default_geometry", "HYDRO_USER", "MIN_CABLE_DROP",
           "cable_tension_sensors"]

#: The MJCF files, shipped inside the package (``lfmujoco.models``).
MODELS_DIR = resources.files("lfmujoco.models")

#: Layout of a body's ``user`` data for the hydrodynamics, as lfmujoco/_hydro.c reads it.
HYDRO_USER = {
    "magic": 0, "dry_mass": 1, "buoyancy": 2, "cob": slice(3, 6), "linear_damping": slice(6, 12),
    "quadratic_damping": slice(12, 18), "added_mass": slice(18, 21), "folded_added_mass": 21, "coriolis": 22,
}
HYDRO_MAGIC = 7151.0
N_USER = 23
#: ``mjData.userdata`` of a scene with a current per body (a depth profile, lfmujoco.sea):
#: [CURRENT_MAGIC, then the world current (3, m/s) of body b at 1 + 3 b]; the hydrodynamics
#: (lfmujoco/_hydro.c, lfmujoco.hydro) use it instead of ``opt.wind`` while its first value is the magic.
CURRENT_MAGIC = 7152.0


def current_userdata_size(nbody: int) -> int:
    """``nuserdata`` that holds a current per body of a model of ``nbody`` bodies."""
    return 1 + 3 * int(nbody)


#: ``mjData.userdata`` of a scene with waves (lfmujoco.waves): after the per-body currents' room
#: (used or not), at :func:`wave_userdata_offset`, [WAVE_MAGIC, n, water_depth (m, still surface to
#: seabed), surface_z (m, world z of the still surface)], then n rows of WAVE_COLUMNS (a m, omega
#: rad/s, k rad/m, cos b, sin b, phase rad: ``lfmujoco.waves.WaveField.table()``). The hydrodynamics
#: (lfmujoco/_hydro.c, lfmujoco.hydro) add the waves while the block's first value is the magic;
#: :meth:`lfmujoco.sim.Simulation.set_waves` writes it.
WAVE_MAGIC = 7153.0
WAVE_HEADER = 4
WAVE_COLUMNS = 6


def wave_userdata_offset(nbody: int) -> int:
    """Where the wave block starts in ``mjData.userdata`` of a model of ``nbody`` bodies."""
    return current_userdata_size(nbody)


def wave_userdata_size(nbody: int, n_components: int) -> int:
    """``nuserdata`` that holds the per-body currents and a wave block of ``n_components``."""
    n = int(n_components)
    if n < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components!r}")
    return wave_userdata_offset(nbody) + WAVE_HEADER + WAVE_COLUMNS * n


def wave_components_of(model) -> int:
    """The wave components ``model`` has room for (0: none, a model built without waves);
    a ValueError if its ``nuserdata`` holds a wave header but not a whole number of rows."""
    room = model.nuserdata - wave_userdata_offset(model.nbody) - WAVE_HEADER
    if room < 0:
        return 0
    if room % WAVE_COLUMNS or room == 0:
        raise ValueError(f"nuserdata = {model.nuserdata} is not a wave block's size for {model.nbody} bodies: "
                         f"{wave_userdata_offset(model.nbody)} + {WAVE_HEADER} + {WAVE_COLUMNS} n with n >= 1 "
                         "(lfmujoco.scene.wave_userdata_size)")
    return room // WAVE_COLUMNS

DISTANCE_CUTOFF = 100.0  # m: clearances beyond it read as this
#: The tendon group of a soft element's second limit (``cable_<hull>_stop``): MuJoCo's viewer
#: and renderer draw groups 0-2 only (``mjvOption.tendongroup``).
STOP_TENDON_GROUP = 5


@dataclasses.dataclass(frozen=True)
class Scene:
    """A compiled scene and what is needed to drive and read it."""

    model: mujoco.MjModel
    hulls: tuple[str, ...]
    payload: bool
    geometry: TeamGeometry
    minerva: Minerva
    payload_params: Payload
    cable: Cable
    water: Water
    hull_contacts: bool
    coriolis: str
    # each hull's vehicle (lfmujoco.vehicles.Vehicle), or None for a Minerva built from ``minerva``
    vehicles: tuple | None = None

    def vehicle_of(self, i: int):
        """Hull ``i``'s parameters: its Vehicle, or the Minerva dataclass (both give
        hull_size, planar_mass, planar damping, rigid_mass)."""
        if self.vehicles is None or self.vehicles[i] is None:
            return self.minerva
        return self.vehicles[i]

    @property
    def leader(self) -> str:
        return self.hulls[0]

    @property
    def followers(self) -> tuple[str, ...]:
        return self.hulls[1:]

    @property
    def cable_lengths(self) -> np.ndarray:
        return self.geometry.cable_lengths


def hull_names(n_hulls: int) -> tuple[str, ...]:
    """``('leader', 'follower')`` for two hulls, ``('leader', 'follower1', ...)`` beyond."""
    if isinstance(n_hulls, bool) or not isinstance(n_hulls, (int, np.integer)) or n_hulls < 1:
        raise ValueError(f"n_hulls must be an integer >= 1, got {n_hulls!r}")
    if n_hulls == 2:
        return ("leader", "follower")
    return ("leader",) + tuple(f"follower{i}" for i in range(1, n_hulls))


def default_geometry(n_hulls: int, payload: bool = True, payload_params: Payload = PAYLOAD) -> TeamGeometry:
    """A column of ``n_hulls``, 4.24 m apart (Table 2), with the payload below its middle."""
    names = hull_names(n_hulls)
    followers = [{"name": n, "offset": [-4.24, 0.0, 0.0], "follows": names[i]} for i, n in enumerate(names[1:])]
    sc = parse_scenario({
        "name": "default", "trajectory": {"goal": [0.0, 0.0, 0.0]}, "leader": {"kp": 0.0},
        "formation": {"followers": followers},
        "payload": {"enabled": payload, "side": payload_params.side,
                    "cog_below_cob": payload_params.cog_below_cob,
                    "net_buoyancy_fraction": payload_params.net_buoyancy_fraction},
    })
    return team_geometry(sc)


def _load(*parts: str) -> mjcf.RootElement:
    name = "/".join(parts)
    path = MODELS_DIR.joinpath(*parts)
    if not path.is_file():
        raise FileNotFoundError(f"model file {name!r} is missing from lfmujoco.models ({MODELS_DIR})")
    with resources.as_file(path) as real:
        return mjcf.from_path(str(real))


def _hydro_user(*, dry_mass, buoyancy, cob, linear, quadratic, added, folded, coriolis) -> list[float]:
    user = np.zeros(N_USER)
    user[HYDRO_USER["magic"]] = HYDRO_MAGIC
    user[HYDRO_USER["dry_mass"]] = dry_mass
    user[HYDRO_USER["buoyancy"]] = buoyancy
    user[HYDRO_USER["cob"]] = cob
    user[HYDRO_USER["linear_damping"]] = linear
    user[HYDRO_USER["quadratic_damping"]] = quadratic
    user[HYDRO_USER["added_mass"]] = added
    user[HYDRO_USER["folded_added_mass"]] = folded
    user[HYDRO_USER["coriolis"]] = 1.0 if coriolis == "full" else 0.0
    return user.tolist()


def _minerva_model(p: Minerva, water: Water, coriolis: str, response: ThrusterResponse,
                   rgba=None) -> mjcf.RootElement:
    """models/vehicles/minerva/vehicle.xml with the parameters of ``p`` written onto it, its thrusters
    following ``response`` (its lag and reverse limit, :meth:`ThrusterResponse.actuator`) up to
    ``p.thrust_limit``."""
    hull = _load("vehicles", "minerva", "vehicle.xml")
    body = hull.find("body", "hull")
    body.inertial.mass = p.folded_mass
    body.inertial.diaginertia = p.folded_inertia
    length, width, height = p.hull_size
    hull.find("geom", "hull_collision").size = [length / 2, width / 2, height / 2]
    hull.find("geom", "hull_frame").size = [length / 2, width / 2, height / 2 - 0.06]
    hull.find("geom", "hull_float").pos = [0, 0, height / 2 - 0.04]
    hull.find("geom", "hull_float").size = [length / 2 - 0.02, width / 2 - 0.02, 0.04]
    top = height / 2 + 0.005
    hull.find("geom", "heading_marker").pos = [length / 2 - 0.3, 0, top]
    hull.find("geom", "heading_tip").pos = [length / 2 - 0.14, 0, top]
    if rgba is not None:
        hull.find("geom", "hull_frame").rgba = rgba
    hull.find("site", "cob").pos = [0, 0, p.cob_above_cog]
    hull.find("site", "cable").pos = [0, 0, -height / 2]
    for i, thruster in enumerate(p.thrusters, start=1):
        site = hull.find("site", f"thruster{i}")
        site.pos = thruster.position
        site.zaxis = thruster.direction
        _set(hull.find("actuator", f"thruster{i}"), response.actuator(p.thrust_limit))
    body.user = _hydro_user(
        dry_mass=p.rigid_mass, buoyancy=p.rigid_mass * water.gravity * (1.0 + p.net_buoyancy_fraction),
        cob=(0.0, 0.0, p.cob_above_cog), linear=p.linear_damping, quadratic=p.quadratic_damping,
        added=p.added_mass[:3], folded=min(p.added_mass[:3]), coriolis=coriolis,
    )
    return hull


def _vehicle_model(v, water: Water, coriolis: str, response: ThrusterResponse, rgba=None) -> mjcf.RootElement:
    """A library vehicle's ``vehicle.xml`` (lfmujoco.vehicles) with its parameters written
    onto it: the mass and inertia with the added mass folded in, the hydrodynamics in the
    body's user data, and each thruster following ``response`` within its data sheet's
    limits (its range: the reverse limit times the response's reverse fraction, the forward
    limit; and the response's lag)."""
    hull = mjcf.from_path(str(v.xml_path))
    body = hull.find("body", "hull")
    body.inertial.pos = list(v.cog)
    body.inertial.mass = v.folded_mass
    body.inertial.diaginertia = v.folded_inertia
    if rgba is not None:
        hull.find("geom", "hull_frame").rgba = rgba
    for site in v.thruster_sites:
        _set(hull.find("actuator", site), response.actuator(v.forward_limit, v.reverse_limit))
    body.user = _hydro_user(
        dry_mass=v.rigid_mass, buoyancy=v.buoyancy(water), cob=v.cob, linear=v.linear_damping,
        quadratic=v.quadratic_damping, added=v.added_mass[:3], folded=min(v.added_mass[:3]), coriolis=coriolis,
    )
    return hull


def _set(element, attributes: dict) -> None:
    """Set an MJCF element's ``attributes`` (name -> value), in their order."""
    for name, value in attributes.items():
        setattr(element, name, value)


def _payload_model(p: Payload, water: Water, padeyes: np.ndarray, coriolis: str) -> mjcf.RootElement:
    payload = _load("payload.xml")
    body = payload.find("body", "container")
    a = p.side
    dry = p.dry_mass(water)
    added = p.added_mass(water)
    body.inertial.pos = [0, 0, -p.cog_below_cob]
    body.inertial.mass = dry + added
    body.inertial.diaginertia = [dry * a**2 / 6.0] * 3
    payload.find("geom", "box").size = [a / 2] * 3
    for i, pos in enumerate(padeyes):
        site = payload.find("site", f"padeye{i}")
        if site is None:
            site = body.add("site", name=f"padeye{i}", dclass=payload.find("default", "padeye"))
        site.pos = pos
    body.user = _hydro_user(
        dry_mass=dry, buoyancy=p.displaced_mass(water) * water.gravity, cob=(0.0, 0.0, 0.0),
        linear=p.linear_damping(water), quadratic=p.quadratic_damping(water), added=(added,) * 3,
        folded=added, coriolis=coriolis,
    )
    return payload


def _attach_hulls(root, geometry: TeamGeometry, minerva: Minerva, water: Water, coriolis: str,
                  response: ThrusterResponse, vehicles=None) -> list:
    """Attach one hull per station of ``geometry``, named for its hull, each on a free
    joint at its station (x m, y m, heading rad): a Minerva, or the library vehicle
    ``vehicles[i]`` where that is not None, its thrusters following ``response``. Returns
    the hulls' MJCF models."""
    hull_models = []
    for i, (name, station) in enumerate(zip(geometry.names, geometry.stations)):
        if vehicles is not None and vehicles[i] is not None:
            hull = _vehicle_model(vehicles[i], water, coriolis, response, rgba=hull_rgba(i))
        else:
            hull = _minerva_model(minerva, water, coriolis, response, rgba=hull_rgba(i))
        hull.model = name
        hull_models.append(hull)
        frame = root.worldbody.attach(hull)
        frame.add("freejoint", name="root")
        frame.pos = [station[0], station[1], 0.0]
        frame.quat = [math.cos(station[2] / 2), 0.0, 0.0, math.sin(station[2] / 2)]
    return hull_models


def _attach_payload(root, geometry: TeamGeometry, hull_models: list, interval: list, minerva: Minerva,
                    payload_params: Payload, cable: Cable, water: Water, coriolis: str,
                    half_height: float | None = None, cable_sites=None) -> None:
    """Attach the payload ``geometry.drop`` m below the hulls, a cable (a limited spatial
    tendon, with its tension sensor) from each hull to its padeye, and a clearance
    sensor between the payload and each hull, recomputed at ``interval``."""
    names = geometry.names
    box = _payload_model(payload_params, water, geometry.padeyes, coriolis)
    box.model = "payload"
    frame = root.worldbody.attach(box)
    frame.add("freejoint", name="root")
    # below the lowest hull bottom (half_height: of the tallest hull; a Minerva's by default)
    top = -(minerva.hull_size[2] / 2 if half_height is None else half_height) - geometry.drop
    frame.pos = [geometry.payload_centre[0], geometry.payload_centre[1], top - payload_params.side / 2]
    for i, name in enumerate(names):
        tendon = root.tendon.add(
            "spatial", name=f"cable_{name}", limited=True, range=[0, float(geometry.cable_lengths[i])],
            width=cable.width, rgba=[0.9, 0.9, 0.85, 1],  # its rope: _rope_limits, after compiling
        )
        tendon.add("site", site=hull_models[i].find("site", cable_sites[i] if cable_sites else "cable"))
        tendon.add("site", site=box.find("site", f"padeye{i}"))
        root.sensor.add("tendonlimitfrc", name=f"cable_{name}_tension", tendon=tendon)
    if cable.soft_element:  # the rope's share past the soft element's stroke: a second limit on each path
        stops = cable.bottoming_stretch(geometry.cable_lengths)
        for i, name in enumerate(names):
            # drawn in no visible group, clear: the cable above is the one drawn (and coloured)
            stop = root.tendon.add("spatial", name=f"cable_{name}_stop", limited=True,
                                   range=[0, float(geometry.cable_lengths[i] + stops[i])], width=cable.width / 2,
                                   rgba=[0, 0, 0, 0], group=STOP_TENDON_GROUP)
            stop.add("site", site=hull_models[i].find("site", cable_sites[i] if cable_sites else "cable"))
            stop.add("site", site=box.find("site", f"padeye{i}"))
            root.sensor.add("tendonlimitfrc", name=f"cable_{name}_stop_tension", tendon=stop)
    box_geom = box.find("geom", "box")
    for name, hull in zip(names, hull_models):
        root.sensor.add("distance", name=f"clearance_payload_{name}", geom1=box_geom,
                        geom2=hull.find("geom", "hull_collision"), cutoff=DISTANCE_CUTOFF, nsample=1,
                        interval=interval)


def _rope_limits(model, names, cable: Cable) -> None:
    """Make each cable's length limit the rope ``cable``: MuJoCo's direct stiffness and damping
    (negative ``solref``) at a constant, least impedance, from the compiled tendon's
    ``invweight0`` (:meth:`lfmujoco.params.Cable.solref`); the limit stays one-sided, so the
    rope pulls when stretched beyond its length and is slack when shorter.

    With a soft element the first limit is rope and element in series, and the second
    (``cable_<hull>_stop``, from the bottoming stretch on) adds the rest of the rope's stiffness
    (:meth:`lfmujoco.params.Cable.stop_solref`): their sum is the piecewise-linear law."""
    ids = np.array([model.tendon(f"cable_{n}").id for n in names])
    lengths = model.tendon_range[ids, 1]
    model.tendon_solref_lim[ids] = cable.solref(lengths, model.tendon_invweight0[ids])
    model.tendon_solimp_lim[ids] = [ROPE_IMPEDANCE, ROPE_IMPEDANCE, 0.001, 0.5, 2.0]
    if cable.soft_element:
        stops = np.array([model.tendon(f"cable_{n}_stop").id for n in names])
        # the same path, so the same invweight0: the two limits act on one effective mass
        model.tendon_solref_lim[stops] = cable.stop_solref(lengths, model.tendon_invweight0[stops])
        model.tendon_solimp_lim[stops] = [ROPE_IMPEDANCE, ROPE_IMPEDANCE, 0.001, 0.5, 2.0]


def cable_tension_sensors(model, hull: str) -> tuple[int, ...]:
    """The ``sensordata`` addresses whose sum is the tension of ``hull``'s cable, N: its
    ``cable_<hull>_tension``, and with a soft element its ``cable_<hull>_stop_tension`` too."""
    names = [f"cable_{hull}_tension", f"cable_{hull}_stop_tension"]
    found = []
    for n in names:
        try:
            found.append(int(model.sensor(n).adr[0]))
        except KeyError:
            pass
    if not found:
        raise ValueError(f"hull {hull!r} has no cable in this model")
    return tuple(found)


def _pair_hulls(root, hull_models: list, interval: list, hull_contacts: bool) -> None:
    """A clearance sensor between every two hulls, recomputed at ``interval``, and with
    ``hull_contacts`` a contact pair too."""
    for i, a in enumerate(hull_models):
        for b in hull_models[i + 1:]:
            ga, gb = a.find("geom", "hull_collision"), b.find("geom", "hull_collision")
            root.sensor.add("distance", name=f"clearance_{a.model}_{b.model}", geom1=ga, geom2=gb,
                            cutoff=DISTANCE_CUTOFF, nsample=1, interval=interval)
            if hull_contacts:
                root.contact.add("pair", name=f"{a.model}_{b.model}", geom1=ga, geom2=gb)


def _check_build_args(timestep, coriolis) -> None:
    """:func:`build_scene`'s scalar arguments, each refused by name (the thrusters' are the
    response's to check: :func:`_response_of`)."""
    if not (isinstance(timestep, (int, float)) and 0 < timestep <= 0.01):
        raise ValueError(f"timestep must be in (0, 0.01] s, got {timestep!r}")
    if coriolis not in ("full", "paper"):
        raise ValueError(f"coriolis must be 'full' or 'paper', got {coriolis!r}")


def _response_of(response, thruster_time_constant, reverse_fraction, limit: float) -> ThrusterResponse:
    """The thrusters' response :func:`build_scene` writes into the actuators: ``response``, or
    the one its keywords give (the lag and the reverse limit), checked by ThrusterResponse (the
    one check of them outside the scenario's schema) and refused under build_scene's names."""
    if response is not None:
        if not isinstance(response, ThrusterResponse):
            raise TypeError(f"thruster_response must be a ThrusterResponse or None, got {type(response).__name__}")
        if (thruster_time_constant, reverse_fraction) != (0.0, 1.0):
            raise ValueError("give build_scene a thruster_response or its thruster_time_constant and "
                             f"reverse_fraction, not both (got thruster_time_constant={thruster_time_constant!r}, "
                             f"reverse_fraction={reverse_fraction!r})")
        return response
    try:
        return ThrusterResponse(limit, time_constant=thruster_time_constant, reverse_fraction=reverse_fraction)
    except (TypeError, ValueError) as e:
        raise ValueError(f"build_scene(thruster_time_constant={thruster_time_constant!r}, "
                         f"reverse_fraction={reverse_fraction!r}): {e}") from None


def _compile(root, current_per_body: bool, wave_components: int = 0) -> mujoco.MjModel:
    """The compiled model of ``root``; with room in ``mjData.userdata`` for a current per body,
    and for a wave block of ``wave_components`` (> 0; the currents' room comes with it)."""
    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    if current_per_body or wave_components:  # the size needs the body count: compiled again with the room
        root.size.nuserdata = (wave_userdata_size(model.nbody, wave_components) if wave_components else
                               current_userdata_size(model.nbody))
        model = mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    return model


def build_scene(
    n_hulls: int | None = 2,
    *,
    payload: bool = True,
    geometry: TeamGeometry | None = None,
    hull_contacts: bool = True,
    minerva: Minerva = MINERVA,
    payload_params: Payload = PAYLOAD,
    cable: Cable = CABLE,
    water: Water = WATER,
    timestep: float = 0.01,
    control_period: float = 0.1,
    coriolis: str = "full",
    thruster_time_constant: float = 0.0,
    reverse_fraction: float = 1.0,
    current_per_body: bool = False,
    vehicles=None,
    thruster_response: ThrusterResponse | None = None,
    wave_components: int = 0,
) -> Scene:
    """Build and compile the scene.

    Parameters
    ----------
    n_hulls : int
        Number of hulls, when no ``geometry`` is given: a column 4.24 m apart.
    payload : bool
        Include the payload and one cable per hull (ignored with ``geometry``).
    geometry : TeamGeometry, optional
        Stations, padeyes and cable lengths, from :func:`lfmujoco.geometry.team_geometry`.
    hull_contacts : bool
        Collide the hulls with each other (hull-payload and seabed contacts are
        always on). Off only where the hulls start inside each other (the paper's
        origin start).
    minerva, payload_params, cable, water : dataclasses from lfmujoco.params
    timestep : float
        Physics step, s; at most 0.01. Against each hull's fastest rate
        (:func:`lfmujoco.vehicles.check_timestep`): a :class:`~lfmujoco.vehicles.StepWarning`
        where rate x timestep passes 0.08 (its velocities drift more than 1 %), a ValueError past 1.
    control_period : float
        s; the clearance sensors are recomputed once per period.
    coriolis : {"full", "paper"}
        The added-mass Coriolis and Munk terms, or eq. (11)'s assumption without them.
    thruster_time_constant : float
        s, every thruster's first-order lag (MuJoCo's ``filterexact`` dynamics); 0, the
        default, keeps the ideal thruster: the same compiled model as without it. Without a
        ``thruster_response``: the response's ``time_constant``.
    reverse_fraction : float
        In (0, 1]: each thruster's reverse limit (its ``ctrlrange``) as a fraction of the
        forward one; 1, the default, is the paper's symmetric thruster. Without a
        ``thruster_response``: the response's ``reverse_fraction``.
    current_per_body : bool
        Room in ``mjData.userdata`` for a current per body (:func:`current_userdata_size`,
        a depth profile of :mod:`lfmujoco.sea`, or ``estimation.pose_disturbance = "water"``);
        False, the default, keeps the same compiled model.
    vehicles : sequence of (lfmujoco.vehicles.Vehicle or None), optional
        One per hull: a library vehicle, or None for a Minerva built from ``minerva``.
        None (the default): every hull a Minerva, the same model as before the library.
    thruster_response : lfmujoco.controllers.thruster_model.ThrusterResponse, optional
        The response the loop's allocator plans with (:meth:`ThrusterResponse.from_settings`):
        its lag and reverse limit are written into every thruster's actuator
        (:meth:`ThrusterResponse.actuator`), so that the physics and the allocator share one
        time constant. Given, ``thruster_time_constant`` and ``reverse_fraction`` keep their defaults.
    wave_components : int
        Room in ``mjData.userdata`` for a wave block of this many components
        (:func:`wave_userdata_size`, written per run by :meth:`lfmujoco.sim.Simulation.set_waves`),
        with the per-body currents' room before it; 0, the default, keeps the same compiled model.

    Returns
    -------
    Scene
    """
    if geometry is None:
        geometry = default_geometry(n_hulls, payload, payload_params)
    names = geometry.names
    _check_build_args(timestep, coriolis)
    response = _response_of(thruster_response, thruster_time_constant, reverse_fraction, minerva.thrust_limit)

    root = _load("scene.xml")
    root.option.timestep = timestep
    root.option.gravity = [0.0, 0.0, -water.gravity]  # the g that buoyancy uses too
    root.size.nuser_body = N_USER
    if vehicles is not None:
        vehicles = tuple(vehicles)
        if len(vehicles) != len(names):
            raise ValueError(f"vehicles must hold one entry per hull ({len(names)}: {names}), got {len(vehicles)}")
        if all(v is None for v in vehicles):
            vehicles = None  # every hull a Minerva: the same model as without the argument
    # each hull's fastest rate against the step: warned past 1 % drift, refused past stability
    check_timestep([(n, minerva if vehicles is None or vehicles[i] is None else vehicles[i])
                    for i, n in enumerate(names)], timestep, control_period, water, float(response.reverse_fraction))
    hull_models = _attach_hulls(root, geometry, minerva, water, coriolis, response, vehicles)
    interval = [control_period, -timestep / 2]  # recomputed at every control period's boundary
    if geometry.payload:
        if vehicles is None:
            _attach_payload(root, geometry, hull_models, interval, minerva, payload_params, cable, water, coriolis)
        else:
            half = max((minerva if v is None else v).hull_size[2] for v in vehicles) / 2
            sites = [("cable" if v is None else v.cable_site) for v in vehicles]
            _attach_payload(root, geometry, hull_models, interval, minerva, payload_params, cable, water, coriolis,
                            half_height=half, cable_sites=sites)
    _pair_hulls(root, hull_models, interval, hull_contacts)

    wave_components = validation.integer(wave_components, "build_scene(wave_components=...)", minimum=0)
    model = _compile(root, current_per_body, wave_components)
    if geometry.payload:
        _rope_limits(model, names, cable)
    return Scene(
        model=model, hulls=names, payload=geometry.payload, geometry=geometry, minerva=minerva,
        payload_params=payload_params, cable=cable, water=water, hull_contacts=hull_contacts, coriolis=coriolis,
        vehicles=vehicles,
    )


_SCENES: collections.OrderedDict = collections.OrderedDict()
_SCENES_KEPT = 16


def scene_for(sc, *, wave_components: int | None = None) -> Scene:
    """The scene a scenario asks for.

    Scenarios that differ only in what the scene does not hold (seeds, gains,
    trajectories, currents) share one compiled scene: the last few are kept, and each
    call returns the scene with its own copy of the model, so that changing one
    model's options changes no other run. Its thrusters follow the response the loop's
    allocator plans with (:meth:`ThrusterResponse.from_settings` of the same ``[thrusters]``).
    ``wave_components``: room for a wave block of that many components (the bench's cost
    figure); None, the default, the scenario's ``[sea.waves].components`` (none without waves)."""
    p = sc.payload
    minerva = dataclasses.replace(MINERVA, thrust_limit=sc.thrust_limit)
    vehicles = hull_vehicles(sc)
    args = dict(
        geometry=team_geometry(sc, minerva),
        hull_contacts=resolved_contacts(sc),
        minerva=minerva,
        payload_params=dataclasses.replace(PAYLOAD, side=p.side, net_buoyancy_fraction=p.net_buoyancy_fraction,
                                           cog_below_cob=p.cog_below_cob),
        timestep=sc.timestep,
        control_period=sc.control_period,
        coriolis=sc.hydro.coriolis,
        thruster_response=ThrusterResponse.from_settings(sc.thrusters, sc.thrust_limit),
        cable=rope_of(sc),
        water=water_of(sc),  # the metrics' static hang reads the same (lfmujoco.cables.static_hang_of)
    )
    if getattr(sc, "sea", None) is not None and sc.sea.profile is not None:  # a current per body (lfmujoco.sea)
        args["current_per_body"] = True
    if sc.estimation.enabled and sc.estimation.pose_disturbance == "water":  # w's pose part as the leader's water
        args["current_per_body"] = True
    if vehicles is not None:  # a team of Minervas builds exactly as before the vehicle library
        args["vehicles"] = vehicles
    waves = getattr(getattr(sc, "sea", None), "waves", None)
    if wave_components is None and waves is not None:
        wave_components = int(waves.components)
    if wave_components:  # room for a wave block (lfmujoco.sim.Simulation.set_waves writes it per run)
        args["wave_components"] = wave_components
    g, r = args["geometry"], args["thruster_response"]
    key = (g.names, g.payload, g.drop, *(np.asarray(getattr(g, f)).tobytes() for f in
                                          ("targets", "offsets", "stations", "payload_centre", "padeyes",
                                           "cable_lengths", "design_angles")),
           *(v for k, v in args.items() if k not in ("geometry", "thruster_response")),
           r.time_constant, r.reverse_fraction)  # what of the response the model holds (ThrusterResponse.actuator)
    scene = _SCENES.get(key)
    if scene is None:
        scene = _SCENES[key] = build_scene(**args)
        while len(_SCENES) > _SCENES_KEPT:
            _SCENES.popitem(last=False)
    else:
        _SCENES.move_to_end(key)
    return dataclasses.replace(scene, model=copy.copy(scene.model))
