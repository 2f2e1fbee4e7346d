"""Compose the MuJoCo scene: N Minerva hulls, an optional payload and its cables.

The pieces are the files in ``models/``, put together with dm_control's
``mjcf.attach``, which prefixes every name: ``leader/``, ``follower/`` (or
``follower1/``, ``follower2/``, ... for more than one), ``payload/``.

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

import dataclasses
import math
from importlib import resources

from lfmujoco._mujoco import mujoco
import numpy as np
from dm_control import mjcf

from lfmujoco.params import CABLE, MINERVA, PAYLOAD, WATER, Cable, Minerva, Payload, Water

__all__ = ["MODELS_DIR", "Scene", "HydroBody", "build_scene", "hull_names"]

#: The MJCF files, shipped inside the package (``lfmujoco.models``).
MODELS_DIR = resources.files("lfmujoco.models")

#: Least vertical gap between a hull's bottom and the payload's top, m. Below it the
#: payload would touch the hull as soon as the cables swing.
MIN_CABLE_DROP = 0.3


@dataclasses.dataclass(frozen=True)
class HydroBody:
    """What lfmujoco.hydro needs to know about one body, in its body frame."""

    name: str  # MuJoCo body name
    dry_mass: float  # kg, the mass gravity acts on
    buoyancy: float  # N, rho g V
    cob: tuple[float, float, float]  # m, centre of buoyancy in the body frame
    linear_damping: tuple[float, ...]  # 6, N s/m and N m s/rad
    quadratic_damping: tuple[float, ...]  # 6, N s^2/m^2 and N m s^2/rad^2
    added_mass_remainder: tuple[float, float, float]  # kg, surge/sway/heave not folded in


@dataclasses.dataclass(frozen=True)
class Scene:
    """A compiled scene and the names needed to drive and read it."""

    mjcf_model: mjcf.RootElement
    model: mujoco.MjModel
    hulls: tuple[str, ...]
    payload: bool
    cables: tuple[str, ...]  # tendon names, one per hull, in hull order
    hydro_bodies: tuple[HydroBody, ...]
    minerva: Minerva
    payload_params: Payload
    cable: Cable
    water: Water
    hull_contacts: bool
    radius: float  # m, horizontal hull-to-payload distance of the nominal geometry

    @property
    def leader(self) -> str:
        return self.hulls[0]

    @property
    def followers(self) -> tuple[str, ...]:
        return self.hulls[1:]


def hull_names(n_hulls: int) -> tuple[str, ...]:
    """``('leader', 'follower')`` for two hulls, ``('leader', 'follower1', ...)`` beyond."""
    if isinstance(n_hulls, bool) or not isinstance(n_hulls, (int, np.integer)) or n_hulls < 1:
        raise ValueError(f"n_hulls must be an integer >= 1, got {n_hulls!r}")
    if n_hulls == 2:
        return ("leader", "follower")
    return ("leader",) + tuple(f"follower{i}" for i in range(1, n_hulls))


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _load(name: str) -> mjcf.RootElement:
    path = MODELS_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"model file {name!r} is missing from lfmujoco.models ({MODELS_DIR})")
    with resources.as_file(path) as real:
        return mjcf.from_path(str(real))


def _minerva_model(p: Minerva) -> mjcf.RootElement:
    """models/minerva.xml with the parameters of ``p`` written onto it."""
    hull = _load("minerva.xml")
    body = hull.find("body", "hull")
    body.inertial.mass = p.folded_mass
    body.inertial.diaginertia = p.folded_inertia
    length, width, height = p.hull_size
    hull.find("geom", "hull_collision").size = [length / 2, width / 2, height / 2]
    hull.find("geom", "hull_frame").size = [length / 2, width / 2, height / 2 - 0.06]
    hull.find("geom", "hull_float").pos = [0, 0, height / 2 - 0.04]
    hull.find("geom", "hull_float").size = [length / 2 - 0.02, width / 2 - 0.02, 0.04]
    hull.find("site", "cob").pos = [0, 0, p.cob_above_cog]
    hull.find("site", "cable").pos = [0, 0, -height / 2]
    for i, thruster in enumerate(p.thrusters, start=1):
        site = hull.find("site", f"thruster{i}")
        site.pos = thruster.position
        site.zaxis = thruster.direction
        hull.find("actuator", f"thruster{i}").ctrlrange = [-p.thrust_limit, p.thrust_limit]
    return hull


def _payload_model(p: Payload, water: Water, n_cables: int) -> mjcf.RootElement:
    payload = _load("payload.xml")
    body = payload.find("body", "container")
    a = p.side
    dry = p.dry_mass(water)
    body.inertial.pos = [0, 0, -p.cog_below_cob]
    body.inertial.mass = dry + p.added_mass(water)
    body.inertial.diaginertia = [dry * a**2 / 6.0] * 3
    payload.find("geom", "box").size = [a / 2] * 3
    for i in range(n_cables):
        site = payload.find("site", f"padeye{i}")
        if site is None:
            site = body.add("site", name=f"padeye{i}", dclass=payload.find("default", "padeye"))
        site.pos = [0, 0, a / 2]
    return payload


def build_scene(
    n_hulls: int = 2,
    *,
    payload: bool = True,
    hull_contacts: bool = False,
    minerva: Minerva = MINERVA,
    payload_params: Payload = PAYLOAD,
    cable: Cable = CABLE,
    water: Water = WATER,
    timestep: float = 0.01,
    cable_angle_deg: float = 45.0,
) -> Scene:
    """Build and compile the scene.

    Parameters
    ----------
    n_hulls : int
        Number of hulls: one leader and ``n_hulls - 1`` followers.
    payload : bool
        Include the payload and one cable per hull. ``False`` gives the paper's
        hulls-only setting.
    hull_contacts : bool
        Collide hulls with each other. Off by default because the paper starts
        both hulls at the origin.
    minerva, payload_params, cable, water : dataclasses from lfmujoco.params
    timestep : float
        Physics step, s; at most 0.01.
    cable_angle_deg : float
        Cable angle below the horizontal in the nominal geometry, deg (paper: 45).
        Hulls sit on a circle of radius ``cable.length * cos(angle)`` around the
        payload; for two hulls that is 2.12 m, so 4.24 m apart (Table 2).

    Returns
    -------
    Scene
    """
    names = hull_names(n_hulls)
    if not (isinstance(timestep, (int, float)) and 0 < timestep <= 0.01):
        raise ValueError(f"timestep must be in (0, 0.01] s, got {timestep!r}")
    if not 0 < cable_angle_deg < 90:
        raise ValueError(f"cable_angle_deg must be in (0, 90), got {cable_angle_deg!r}")
    radius = cable.length * math.cos(math.radians(cable_angle_deg)) if payload else 0.0
    if payload:
        drop = cable.length * math.sin(math.radians(cable_angle_deg))
        if drop < MIN_CABLE_DROP:
            raise ValueError(
                f"cable.length = {cable.length} m is too short: at {cable_angle_deg} deg it "
                f"hangs the payload {drop:.2f} m below the hull, less than the "
                f"{MIN_CABLE_DROP} m hull-payload clearance"
            )

    root = _load("scene.xml")
    root.option.timestep = timestep
    root.option.gravity = [0.0, 0.0, -water.gravity]  # the g that buoyancy uses too
    hydro: list[HydroBody] = []
    hull_weight = minerva.rigid_mass * water.gravity
    hull_models = []
    for i, name in enumerate(names):
        hull = _minerva_model(minerva)
        hull.model = name
        hull_models.append(hull)
        frame = root.worldbody.attach(hull)
        frame.add("freejoint", name="root")
        angle = 2 * math.pi * i / n_hulls  # leader ahead (+x), followers around
        frame.pos = [radius * math.cos(angle), radius * math.sin(angle), 0.0]
        hydro.append(
            HydroBody(
                name=f"{name}/hull",
                dry_mass=minerva.rigid_mass,
                buoyancy=hull_weight * (1.0 + minerva.net_buoyancy_fraction),
                cob=(0.0, 0.0, minerva.cob_above_cog),
                linear_damping=minerva.linear_damping,
                quadratic_damping=minerva.quadratic_damping,
                added_mass_remainder=tuple(minerva.added_mass_remainder),
            )
        )

    cables: list[str] = []
    if payload:
        box = _payload_model(payload_params, water, n_hulls)
        box.model = "payload"
        frame = root.worldbody.attach(box)
        frame.add("freejoint", name="root")
        drop = math.sqrt(cable.length**2 - radius**2)
        frame.pos = [0, 0, -minerva.hull_size[2] / 2 - drop - payload_params.side / 2]
        hydro.append(
            HydroBody(
                name="payload/container",
                dry_mass=payload_params.dry_mass(water),
                buoyancy=payload_params.displaced_mass(water) * water.gravity,
                cob=(0.0, 0.0, 0.0),
                linear_damping=tuple(payload_params.linear_damping(water)),
                quadratic_damping=tuple(payload_params.quadratic_damping(water)),
                added_mass_remainder=(0.0, 0.0, 0.0),
            )
        )
        for i, name in enumerate(names):
            tendon = root.tendon.add(
                "spatial",
                name=f"cable_{name}",
                limited=True,
                range=[0, cable.length],
                solreflimit=cable.solref,
                width=cable.width,
                rgba=[0.9, 0.9, 0.85, 1],
            )
            tendon.add("site", site=hull_models[i].find("site", "cable"))
            tendon.add("site", site=box.find("site", f"padeye{i}"))
            root.sensor.add("tendonlimitfrc", name=f"cable_{name}_tension", tendon=tendon)
            cables.append(f"cable_{name}")

    if hull_contacts:
        for i, a in enumerate(hull_models):
            for b in hull_models[i + 1 :]:
                root.contact.add(
                    "pair",
                    name=f"{a.model}_{b.model}",
                    geom1=a.find("geom", "hull_collision"),
                    geom2=b.find("geom", "hull_collision"),
                )

    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    return Scene(
        mjcf_model=root,
        model=model,
        hulls=names,
        payload=payload,
        cables=tuple(cables),
        hydro_bodies=tuple(hydro),
        minerva=minerva,
        payload_params=payload_params,
        cable=cable,
        water=water,
        hull_contacts=hull_contacts,
        radius=radius,
    )
