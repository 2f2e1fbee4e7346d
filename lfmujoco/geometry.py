"""The team's geometry: who flies where, and how the payload hangs below them.

One leader and N - 1 followers. Each follower flies at an offset
``(lambda_x, lambda_y, psi_LF)`` in the body frame of the hull it follows (the
leader, or another follower: a chain), eq. (22)-(26). Composing the offsets along
the chain gives every hull's *station* in the leader's frame. Named shapes
(``column``, ``abreast``, ``vee``) are offsets from the leader, ``spacing`` apart.

The payload hangs below the centroid of the stations. Each cable runs from its
hull's bottom centre to a padeye on the payload's top face, ``padeye_spread`` from
the face centre towards that hull. The drop ``h`` from the hulls' bottoms to the
payload's top puts the cables to the farthest hulls at the swing angle
(``h = d_max tan(angle)``, the paper's 45 deg), or gives them ``cable_length``; each
cable is then as long as its straight run, ``sqrt(d_i^2 + h^2)``, unless
``cable_lengths`` says otherwise. For the paper's pair 4.24 m apart this is 3 m at
45 deg (Sec. 5). Every check is geometric, and an error names the hull and the numbers.

The scene (:mod:`lfmujoco.scene`), the scenario's checks and the metrics read the team
from here; the controllers that fly it are assembled in :mod:`lfmujoco.team`, which
re-exports these names.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.geometry import team_geometry
>>> g = team_geometry(load_scenario("nominal"))
>>> g.names, g.stations.round(2).tolist()
(('leader', 'follower'), [[0.0, 0.0, 0.0], [-4.24, 0.0, 0.0]])
>>> round(float(g.cable_lengths[0]), 3), round(float(g.drop), 3)
(2.998, 2.12)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lfmujoco.cables import payload_parameters, rope_of, static_hang_of
from lfmujoco.controllers.formation import BEHIND_4_24
from lfmujoco.kinematics import body_to_earth, wrap_angle
from lfmujoco.params import MINERVA, PAYLOAD, WATER, Minerva
from lfmujoco.vehicles import load_vehicle

__all__ = ["TeamGeometry", "team_geometry", "shape_offsets", "follower_specs", "vehicle_names", "hull_vehicles",
           "hull_params", "n_thrusters", "team_lift", "SEABED_Z", "MIN_CABLE_DROP", "MIN_HULL_GAP",
           "ROPE_STEP_LIMIT", "TeamError", "SettingWarning", "resolved_initial", "resolved_contacts"]

#: Least vertical gap between a hull's bottom and the payload's top, m. Below it the
#: payload would touch the hull as soon as the cables swing.
MIN_CABLE_DROP = 0.3
#: Least gap between two hull boxes in the formation, m.
MIN_HULL_GAP = 0.0
_REFERENCE_CABLE = 3.0  # m, the paper's cable, for a lone hull's vertical cable [Paper Sec. 5]


class TeamError(ValueError):
    """A team whose geometry cannot be flown: the message names the hull and the numbers."""


class SettingWarning(UserWarning):
    """A scenario setting that has no effect for the chosen method."""


@dataclasses.dataclass(frozen=True)
class TeamGeometry:
    """Stations, chain and payload geometry of a team, in the leader's frame at its start.

    Attributes
    ----------
    names : tuple of str
        Hull names, leader first.
    targets : ndarray of int, (n_hulls,)
        Index of the hull each one follows (-1 for the leader).
    offsets : ndarray, (n_hulls, 3)
        Each follower's desired ``chi`` relative to its target (zeros for the leader).
    stations : ndarray, (n_hulls, 3)
        ``(x, y, psi)`` of every hull in the leader's frame.
    payload : bool
    payload_centre : ndarray, (2,)
        Below it the payload hangs, in the leader's frame, m.
    padeyes : ndarray, (n_hulls, 3)
        Each cable's padeye in the payload's frame (origin at the cube centre), m.
    drop : float
        From the hulls' bottoms down to the payload's top, m.
    cable_lengths : ndarray, (n_hulls,)
        m.
    design_angles : ndarray, (n_hulls,)
        Each cable's angle below the horizontal at its station, rad.
    hull_bottoms : ndarray, (n_hulls,)
        m, how far each hull's cable site (the centre of its hull box's bottom face) lies
        below its origin: half its own hull's height (a Minerva's 0.40 m, a BlueROV2's
        0.127 m). The cables' lengths, the scene's payload and the static hang
        (:func:`lfmujoco.cables.static_hang`) all take the hulls from here.
    """

    names: tuple[str, ...]
    targets: np.ndarray
    offsets: np.ndarray
    stations: np.ndarray
    payload: bool
    payload_centre: np.ndarray
    padeyes: np.ndarray
    drop: float
    cable_lengths: np.ndarray
    design_angles: np.ndarray
    hull_bottoms: np.ndarray

    @property
    def n_hulls(self) -> int:
        return len(self.names)

    @property
    def followers(self) -> tuple[str, ...]:
        return self.names[1:]

    def world_poses(self, start) -> np.ndarray:
        """(n_hulls, 3) poses of the stations for a leader starting at ``start`` (x, y, psi)."""
        start = np.asarray(start, dtype=float)
        xy = start[:2] + body_to_earth(start[2], self.stations[:, :2])
        return np.column_stack([xy, wrap_angle(start[2] + self.stations[:, 2])])

    def payload_world_xy(self, start) -> np.ndarray:
        start = np.asarray(start, dtype=float)
        return start[:2] + body_to_earth(start[2], self.payload_centre)


def shape_offsets(shape: str, count: int, spacing: float) -> list[tuple[float, float, float]]:
    """Offsets from the leader of a named shape, in its body frame (x forward, y to port).

    - ``column``: one behind the other, ``spacing`` apart.
    - ``abreast``: side by side, alternately to starboard and port, ``spacing`` apart.
    - ``vee``: two lines back from the leader at 30 deg either side of its wake,
      alternately starboard and port; three hulls make an equilateral triangle.
    """
    out = []
    for i in range(count):
        rank, side = i // 2 + 1, (-1.0 if i % 2 == 0 else 1.0)
        if shape == "column":
            out.append((-(i + 1) * spacing, 0.0, 0.0))
        elif shape == "abreast":
            out.append((0.0, side * rank * spacing, 0.0))
        elif shape == "vee":
            half = math.radians(30.0)
            out.append((-rank * spacing * math.cos(half), side * rank * spacing * math.sin(half), 0.0))
        else:
            raise TeamError(f"formation.shape must be one of ['column', 'abreast', 'vee'], got {shape!r}")
    return out


def follower_specs(sc) -> list[tuple[str | None, tuple, str]]:
    """Each follower of scenario ``sc`` as (name or None, offset in its target's frame m, the hull
    it follows), in order: the one reading of ``[formation]`` (explicit followers, a shape, or
    the paper's single follower), cheap beside :func:`team_geometry`."""
    f = sc.formation
    if f.followers is not None:
        return [(s.name, tuple(s.offset), s.follows) for s in f.followers]
    if f.shape is not None:
        return [(None, off, "leader") for off in shape_offsets(f.shape, f.count, f.spacing)]
    offset = f.offset if f.offset is not None else BEHIND_4_24.tolist()  # Table 2, behind
    return [(None, tuple(offset), "leader")]


def vehicle_names(sc) -> list[str]:
    """Every hull's vehicle name (or folder), leader first; a follower without one flies the leader's."""
    lead = sc.leader.vehicle
    f = sc.formation
    if f.followers is not None:
        return [lead] + [s.vehicle or lead for s in f.followers]
    return [lead] * (1 + len(follower_specs(sc)))


def hull_vehicles(sc) -> tuple | None:
    """Each hull's :class:`lfmujoco.vehicles.Vehicle`, None for a Minerva; None for a team of
    Minervas (the paper's: built as before the vehicle library)."""
    names = vehicle_names(sc)
    if all(n == "minerva" for n in names):
        return None
    return tuple(None if n == "minerva" else load_vehicle(n) for n in names)


def hull_params(sc, minerva: Minerva) -> list:
    """Each hull's parameters, leader first: its :class:`lfmujoco.vehicles.Vehicle`, or ``minerva``
    (both give hull_size, planar_mass, planar damping, rigid_mass)."""
    vehicles = hull_vehicles(sc)
    n = len(vehicle_names(sc))
    return [minerva] * n if vehicles is None else [minerva if v is None else v for v in vehicles]


def _upward_thrust(p, reverse_fraction: float) -> float:
    """The most vertical thrust a hull's thrusters give upwards, N: Minerva's vertical pair at
    its limit, or a library vehicle's thrusters by their axes and limits."""
    if isinstance(p, Minerva):
        return sum(abs(t.direction[2]) * p.thrust_limit if t.direction[2] > 0 else
                   -t.direction[2] * reverse_fraction * p.thrust_limit for t in p.thrusters)
    return sum(max(0.0, d[2]) * p.forward_limit + max(0.0, -d[2]) * reverse_fraction * p.reverse_limit
               for d in p.thruster_axes)


def n_thrusters(sc) -> int:
    """Thrusters per hull in a scenario's records: 5 for a team of Minervas, else the most
    any hull has (the others padded with zeros)."""
    vehicles = hull_vehicles(sc)
    if vehicles is None:
        return 5
    return max(5 if v is None else v.n_thrusters for v in vehicles)


def team_lift(sc, minerva: Minerva = MINERVA) -> tuple[float, list[float]]:
    """(N, per hull N): the vertical thrust the team can spare for a payload, each hull's
    upward thrust less its own net weight (W - B)."""
    spare = []
    for p in hull_params(sc, minerva):
        weight = (-p.net_buoyancy_fraction * p.rigid_mass * WATER.gravity if isinstance(p, Minerva)
                  else -p.net_buoyancy(WATER))
        spare.append(_upward_thrust(p, sc.thrusters.reverse_fraction) - weight)
    return float(sum(spare)), spare


def _check_lift(sc, names, minerva: Minerva) -> None:
    """Refuse a payload heavier in water than the team's vertical thrust can hold."""
    p = sc.payload
    payload = dataclasses.replace(PAYLOAD, side=p.side, net_buoyancy_fraction=p.net_buoyancy_fraction,
                                  cog_below_cob=p.cog_below_cob)
    net = (payload.dry_mass(WATER) - payload.displaced_mass(WATER)) * WATER.gravity  # N, W - B
    lift, each = team_lift(sc, minerva)
    if net > lift:
        per = ", ".join(f"{n} {e:.1f} N" for n, e in zip(names, each))
        raise TeamError(f"the payload weighs {net:.1f} N in water (side {p.side} m, net_buoyancy_fraction "
                        f"{p.net_buoyancy_fraction}), more than the team's vertical thrust can hold: {lift:.1f} N "
                        f"({per}). Lighten it (payload.net_buoyancy_fraction nearer 0, a smaller side) or add hulls")


def _hull_corners(pose, size) -> np.ndarray:
    length, width = size[0], size[1]
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], float) * [length / 2, width / 2]
    return pose[:2] + body_to_earth(pose[2], local)


def _boxes_gap(a, b, size, size_b=None) -> float:
    """Separating-axis gap between two hull rectangles (negative: they overlap), m; the
    second of ``size_b`` where given."""
    ca, cb = _hull_corners(a, size), _hull_corners(b, size if size_b is None else size_b)
    best = -math.inf
    for psi in (a[2], b[2]):
        for axis in (np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])):
            pa, pb = ca @ axis, cb @ axis
            best = max(best, max(pb.min() - pa.max(), pa.min() - pb.max()))
    return best


def team_geometry(sc, minerva: Minerva = MINERVA) -> TeamGeometry:
    """The geometry of scenario ``sc``'s team, checked.

    Raises
    ------
    TeamError
        For a duplicate or unknown name, a cycle of followers, hulls that would
        overlap, a cable that cannot reach or hangs the payload too close, a payload
        that would hang at or below the seabed (:data:`SEABED_Z`), or a depth profile
        whose seabed (``sea.profile.seabed_z_m``) lies at or above the hulls or the payload.
    """
    names, targets, offsets = _links(follower_specs(sc))
    stations = _stations(names, targets, offsets)
    hulls = hull_params(sc, minerva)
    mixed = any(h is not minerva for h in hulls)
    _check_apart(names, stations, minerva.hull_size, [h.hull_size for h in hulls] if mixed else None)
    bottoms = np.array([h.hull_size[2] / 2 for h in hulls])  # m, each cable site below its hull's origin
    p = sc.payload
    if not p.enabled:
        n = len(names)
        _check_profile_seabed(sc, bottoms)
        return TeamGeometry(tuple(names), targets, offsets, stations, False, np.zeros(2), np.zeros((n, 3)), 0.0,
                            np.zeros(n), np.zeros(n), bottoms)
    _check_lift(sc, names, minerva)
    # each hull's bottom above the lowest one, m: its cable runs that much further down
    rise = None
    if mixed:
        rise = bottoms.max() - bottoms
    centre, padeyes, drop, lengths, angles = _rigging(p, names, stations, rise, sc)
    _check_seabed(sc, names, stations, centre, padeyes, drop, bottoms, lengths)
    _check_profile_seabed(sc, bottoms, drop)
    geometry = TeamGeometry(tuple(names), targets, offsets, stations, True, centre, padeyes, float(drop),
                            lengths, angles, bottoms)
    _check_rope_step(sc, geometry)
    return geometry


#: m, world z of the seabed plane of models/scene.xml (tests/physics/test_team.py reads the compiled
#: model's): the payload must hang above it.
SEABED_Z = -20.0


def _station_key(sc, i: int) -> str:
    """The scenario key that puts hull ``i`` where it is: its follower's offset, the named
    shape's spacing, or the pair's ``formation.offset`` (the leader: the followers' keys)."""
    f = sc.formation
    if f.followers is not None:
        return f"formation.followers[{i - 1}].offset" if i > 0 else "formation.followers (their offsets)"
    if f.shape is not None:
        return f"formation.spacing (formation.shape = {f.shape!r})"
    return "formation.offset"


def _team_heights(sc, bottoms, drop=None) -> tuple[float, float, float | None]:
    """(z of the hulls' origins, z of the lowest hull bottom, z of the payload's bottom at its
    design hang or None), m, world frame, the hulls at the operating depth."""
    z = 0.0 - float(sc.depth.depth)  # (0.0 - 0.0 is +0.0: no "z = -0 m" in a message)
    lowest = z - float(np.max(bottoms))
    return z, lowest, None if drop is None else lowest - drop - sc.payload.side


def _check_seabed(sc, names, stations, centre, padeyes, drop: float, bottoms, lengths) -> None:
    """Refuse a rigging that hangs the payload at or below the seabed (:data:`SEABED_Z`).

    A cable's length follows from its hull's station (the swing angle) or is given
    (``payload.cable_length``): a station far from the payload needs a cable so long that the
    payload hangs through the seabed, where its contact forces blow the physics up (a
    follower 1,000 m astern: a 707 m cable, the payload 500 m down, "bad qacc" at t = 0.04 s).
    The message names the station's key, the cable's length and the distance it must span."""
    z, lowest, bottom = _team_heights(sc, bottoms, drop)
    if bottom > SEABED_Z:
        return
    p = sc.payload
    reach = np.linalg.norm(stations[:, :2] - (centre + padeyes[:, :2]), axis=1)
    i = len(reach) - 1 - int(reach[::-1].argmax())  # the farthest; of equals, the last (a follower)
    room = lowest - p.side - SEABED_Z  # m, the most drop the water leaves
    head = (f"the payload would hang through the seabed: {_station_key(sc, i)} puts {names[i]!r} "
            f"{reach[i]:.2f} m from its padeye horizontally, and its {lengths[i]:.2f} m cable")
    if p.cable_length is not None:
        how = f" (payload.cable_length = {p.cable_length:g} m)"
    else:
        how = f" (at payload.swing_angle_deg = {p.swing_angle_deg:g})"
    tail = (f" hangs the payload {drop:.2f} m below the hulls' bottoms, its bottom at z = {bottom:.2f} m, at or below "
            f"the seabed at z = {SEABED_Z:g} m (models/scene.xml), the hulls at z = {z:g} m (depth.depth = "
            f"{sc.depth.depth:g} m)")
    if room <= 0:
        fix = "; the hulls fly too deep to hang the payload at all: raise depth.depth"
    elif p.cable_length is not None:
        fix = (f"; payload.cable_length must be at most {math.hypot(reach[i], room):.2f} m for this station, "
               "or bring the stations closer")
    else:
        fix = (f"; at {p.swing_angle_deg:g} deg the stations must lie within "
               f"{room / math.tan(math.radians(p.swing_angle_deg)):.2f} m of their padeyes (or give a shorter "
               "payload.cable_length)")
    raise TeamError(head + how + tail + fix)


def _check_profile_seabed(sc, bottoms, drop=None) -> None:
    """Refuse a depth profile whose seabed (``sea.profile.seabed_z_m``) lies at or above the
    team: the current would be zero at every body the profile is meant to shape."""
    sea = getattr(sc, "sea", None)
    if sea is None or sea.profile is None:
        return
    bed = sea.profile.seabed_z_m
    z, lowest, bottom = _team_heights(sc, bottoms, drop)
    deepest = lowest if bottom is None else bottom
    if bed < deepest:
        return
    where = (f"the hulls fly at z = {z:g} m (depth.depth = {sc.depth.depth:g} m), their bottoms down to "
             f"z = {lowest:.2f} m")
    if bottom is not None:
        where += f", and the payload's bottom hangs at z = {bottom:.2f} m"
    raise TeamError(f"sea.profile.seabed_z_m ({bed:g} m) must lie below the team: {where}")


#: The largest omega x timestep allowed for the payload bouncing on its ropes (docs/payload.md).
ROPE_STEP_LIMIT = 1.0


def _check_rope_step(sc, geometry) -> None:
    """Refuse ropes too stiff for the physics timestep.

    The payload bounces on its ropes at omega = sqrt(sum(k) / m), m its mass with its added
    mass and k each cable's stiffness at its static tension (:meth:`lfmujoco.params.Cable.axial_stiffness`:
    EA / L, or with a soft element the series stiffness until it bottoms out): where omega x
    timestep passes :data:`ROPE_STEP_LIMIT` the integration rings or diverges (a 9 kg payload on
    the 452 kN default rope reached 4 kN peaks, then diverged) and its tensions mean nothing. A
    smaller payload needs a thinner rope, a soft element or a smaller step."""
    payload = payload_parameters(sc)
    mass = payload.dry_mass(WATER) + payload.added_mass_coefficient * payload.displaced_mass(WATER)
    rope = rope_of(sc)
    lengths = np.asarray(geometry.cable_lengths, float)
    # the stiffness the payload rings on at rest: a soft element's, unless the static load bottoms it out
    k = rope.axial_stiffness(lengths, static_hang_of(sc, geometry).tensions if rope.soft_element else None)
    stiffness = float(np.sum(k))  # N/m, the ropes in parallel
    omega = math.sqrt(stiffness / mass)
    if omega * sc.timestep > ROPE_STEP_LIMIT:
        largest = ROPE_STEP_LIMIT ** 2 * mass / sc.timestep ** 2 * rope.EA_N / stiffness
        if rope.soft_element:
            bottomed = int(np.sum(k == rope.stiffness(lengths)))  # cables whose static tension uses up the stroke
            what = (f"the cables with their [cables.soft_element] ({stiffness:.4g} N/m together at their static "
                    f"tensions, the element bottomed out on {bottomed} of them) are")
            fix = ("a longer stroke (cables.soft_element.stroke_m), one that the static tension does not use up,"
                   if bottomed else "a softer element (cables.soft_element.stiffness_N_per_m)")
        elif rope.material is not None and "EA_N" not in sc.cables.model_fields_set:
            what = (f"the {rope.material} rope (cables.material = {rope.material!r}, cables.diameter_m = "
                    f"{rope.diameter_m:g} m: EA {rope.EA_N:.4g} N) is")
            fix = f"a thinner rope, EA <= {largest:.4g} N, a soft element ([cables.soft_element])"
        else:
            what = f"cables.EA_N ({rope.EA_N:g} N) is"
            fix = f"cables.EA_N <= {largest:.4g} N (a thinner rope)"
        raise TeamError(f"{what} too stiff for timestep {sc.timestep:g} s with this "
                        f"payload ({mass:.2f} kg with its added mass, cables {np.round(lengths, 3).tolist()} m): it "
                        f"bounces at {omega:.1f} rad/s, omega x timestep = {omega * sc.timestep:.2f} > "
                        f"{ROPE_STEP_LIMIT:g}. Use {fix} or timestep <= "
                        f"{ROPE_STEP_LIMIT / omega:.4g} s")


def _links(specs) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Every hull's name, the index of the hull it follows (-1 for the leader) and its
    desired formation state chi_d (m, m, rad), from the followers' specs."""
    n_f = len(specs)
    default = ["follower"] if n_f == 1 else [f"follower{i + 1}" for i in range(n_f)]
    names = ["leader"] + [name or default[i] for i, (name, _, _) in enumerate(specs)]
    for i, name in enumerate(names):
        if names.index(name) != i:  # the reserved names are refused by the schema
            raise TeamError(f"formation.followers[{i - 1}].name {name!r} is taken; names must be unique and not "
                            "'leader'")
    targets = np.full(len(names), -1)
    offsets = np.zeros((len(names), 3))
    for i, (_, offset, follows) in enumerate(specs, start=1):
        if follows not in names:
            raise TeamError(f"formation.followers[{i - 1}] ({names[i]!r}) follows {follows!r}, which is not in the "
                            f"team {names}")
        if follows == names[i]:
            raise TeamError(f"formation.followers[{i - 1}] ({names[i]!r}) cannot follow itself")
        targets[i] = names.index(follows)
        offsets[i] = offset
    return names, targets, offsets


def _stations(names, targets: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(n_hulls, 3) every hull's station (x m, y m, heading rad), the leader at the
    origin and each follower at chi_d from the hull it follows."""
    stations = np.full((len(names), 3), np.nan)
    stations[0] = 0.0
    for _ in range(len(names)):
        for i in range(1, len(names)):
            t = targets[i]
            if np.isnan(stations[i, 0]) and not np.isnan(stations[t, 0]):
                xy = stations[t, :2] + body_to_earth(stations[t, 2], offsets[i, :2])  # eq. (34) along the chain
                stations[i] = [xy[0], xy[1], wrap_angle(stations[t, 2] - offsets[i, 2])]
    lost = [names[i] for i in range(len(names)) if np.isnan(stations[i, 0])]
    if lost:
        raise TeamError(f"followers {lost} follow each other in a cycle: someone in a chain must follow the leader")
    return stations


def _check_apart(names, stations: np.ndarray, size, sizes=None) -> None:
    """Refuse stations where two hulls' boxes (``size``, m, or each its own of ``sizes``)
    come within MIN_HULL_GAP."""
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            si, sj = (size, size) if sizes is None else (sizes[i], sizes[j])
            gap = _boxes_gap(stations[i], stations[j], si) if sizes is None else _boxes_gap(stations[i], stations[j],
                                                                                            si, sj)
            if gap <= MIN_HULL_GAP:
                dist = float(np.linalg.norm(stations[i, :2] - stations[j, :2]))
                hulls = (f"{si[0]:.2f} x {si[1]:.2f} m hulls" if si == sj else
                         f"a {si[0]:.2f} x {si[1]:.2f} m and a {sj[0]:.2f} x {sj[1]:.2f} m hull")
                raise TeamError(
                    f"{names[i]!r} and {names[j]!r} would overlap: their stations are {dist:.2f} m apart, and "
                    f"{hulls} there are {-gap:.2f} m into each other")


def _rigging(p, names, stations: np.ndarray, rise=None, sc=None):
    """The payload's rigging for hulls at ``stations``: its centre (2,) m, the padeyes
    (n_hulls, 3) m in its frame, the drop below the lowest hull bottom m, the cable
    lengths (n_hulls,) m and the cables' angles from the horizontal (n_hulls,) rad.
    ``rise`` (n_hulls,) m: each hull's bottom above the lowest (hulls of other heights);
    ``sc``: the scenario, whose station keys a refusal names."""
    def put(i):  # which key puts hull i where it is
        return "" if sc is None else f" ({_station_key(sc, i)} puts it there)"

    n = len(names)
    centre = stations[:, :2].mean(axis=0)
    padeyes = np.zeros((n, 3))
    padeyes[:, 2] = p.side / 2
    towards = stations[:, :2] - centre
    norm = np.linalg.norm(towards, axis=1)
    unit = np.divide(towards, norm[:, None], out=np.zeros_like(towards), where=norm[:, None] > 1e-9)
    padeyes[:, :2] = p.padeye_spread * unit
    reach = np.linalg.norm(stations[:, :2] - (centre + padeyes[:, :2]), axis=1)
    d_max = float(reach.max())
    if p.cable_length is not None:
        if p.cable_length <= d_max:
            far = names[int(reach.argmax())]
            raise TeamError(f"payload.cable_length = {p.cable_length} m cannot reach: {far!r} is {d_max:.2f} m "
                            f"from its padeye horizontally{put(int(reach.argmax()))}")
        drop = math.sqrt(p.cable_length**2 - d_max**2)
    elif d_max > 1e-9:
        drop = d_max * math.tan(math.radians(p.swing_angle_deg))
    else:
        drop = _REFERENCE_CABLE  # a lone hull: its cable hangs straight down
    if drop < MIN_CABLE_DROP:
        raise TeamError(f"the payload would hang only {drop:.2f} m below the hulls (payload.cable_length or "
                        f"swing_angle_deg), less than the {MIN_CABLE_DROP} m hull-payload clearance")
    lengths = np.sqrt(reach**2 + drop**2) if rise is None else np.sqrt(reach**2 + (drop + rise)**2)
    if p.cable_lengths is not None:
        if len(p.cable_lengths) != n:
            raise TeamError(f"payload.cable_lengths needs one length per hull ({n}: {names}), got "
                            f"{len(p.cable_lengths)}")
        given = np.array(p.cable_lengths, dtype=float)
        short = np.flatnonzero(given < lengths - 1e-6)
        if short.size:
            i = int(short[0])
            raise TeamError(f"payload.cable_lengths[{i}] = {given[i]} m for {names[i]!r} cannot reach its padeye "
                            f"{lengths[i]:.3f} m away{put(i)}")
        lengths = given
    angles = np.arctan2(drop, reach) if rise is None else np.arctan2(drop + rise, reach)
    return centre, padeyes, drop, lengths, angles


def resolved_initial(sc) -> str:
    """'origin' or 'formation' for the scenario's ``initial = "auto"``."""
    if sc.initial == "auto":
        return "formation" if sc.payload.enabled else "origin"
    if sc.initial == "origin" and sc.payload.enabled and _n_followers(sc) > 0:
        raise TeamError("initial = 'origin' cannot hang a payload: every hull starts at the same point. Use "
                        "'formation' (or 'auto'), or payload.enabled = false (the paper's Sec. 7 setting)")
    return sc.initial


def resolved_contacts(sc) -> bool:
    if sc.hull_contacts == "auto":
        return resolved_initial(sc) == "formation"
    if sc.hull_contacts and resolved_initial(sc) == "origin" and _n_followers(sc) > 0:
        raise TeamError("hull_contacts = true needs the hulls to start apart (initial = 'formation'): from the "
                        "origin they begin inside each other and would be thrown apart")
    return bool(sc.hull_contacts)


def _n_followers(sc) -> int:
    return len(follower_specs(sc))
