"""The cables as ropes: the static hang of the payload, each cable's static tension, and
the slack-sling criterion of marine lifting (docs/payload.md).

Each cable is a rope of axial stiffness EA / L (``lfmujoco.params.Cable``), taut when longer
than its length and slack when shorter. :func:`static_hang` finds where the payload hangs at
rest under hulls held at their stations: its net weight (weight less buoyancy, at the centre
of gravity and of buoyancy) against the ropes' pulls, in force and moment. Its tensions are
what a lifting engineer calls the static sling loads; the dynamic amplification factor of a
run is its peak tension over them.

No MuJoCo here: the physics reads the same numbers (:mod:`lfmujoco.scene`,
:mod:`lfmujoco.sim`), and ``tests/physics/test_ropes.py`` checks the two against each other.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.geometry import team_geometry
>>> sc = load_scenario("nominal")
>>> hang = static_hang_of(sc, team_geometry(sc))
>>> [round(float(t), 2) for t in hang.tensions]  # 38.86 N net, shared by two cables at 45 deg
[27.48, 27.48]
"""

from __future__ import annotations

import collections
import dataclasses
import threading

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from lfmujoco.params import CABLE, PAYLOAD, WATER, Cable, Payload, Water
from lfmujoco.ropes import rope_properties

__all__ = ["StaticHang", "static_hang", "static_hang_of", "scene_static_hang", "payload_parameters", "rope_of",
           "water_of", "slack_sling"]


@dataclasses.dataclass(frozen=True)
class StaticHang:
    """The payload at rest on its ropes, in the leader's frame at its start.

    Attributes
    ----------
    tensions : ndarray, (n_hulls,)
        N, each cable's static tension; zeros for a payload that is not heavy in water.
    offset : ndarray, (3,)
        m, the payload centre's displacement from the design hang (cables just at length).
    rotation : ndarray, (3,)
        rad, the payload's rotation vector from the design hang.
    net_weight : float
        N, weight less buoyancy.
    """

    tensions: np.ndarray
    offset: np.ndarray
    rotation: np.ndarray
    net_weight: float


def payload_parameters(sc) -> Payload:
    """The payload of scenario ``sc``: its ``[payload]`` keys on :data:`lfmujoco.params.PAYLOAD`."""
    p = sc.payload
    return dataclasses.replace(PAYLOAD, side=p.side, net_buoyancy_fraction=p.net_buoyancy_fraction,
                               cog_below_cob=p.cog_below_cob)


def rope_of(sc) -> Cable:
    """The rope of scenario ``sc``'s cables (its ``[cables]`` table).

    Without ``cables.material`` it is the project's default rope (:data:`lfmujoco.params.CABLE`)
    with the table's keys. With one, the MBL, static and dynamic EA and mass per metre are the
    material's at ``cables.diameter_m`` (:func:`lfmujoco.ropes.rope_properties`); a
    ``cables.EA_N`` the user sets overrides its static EA. ``[cables.soft_element]`` puts the
    soft element in series with the rope."""
    c = sc.cables
    EA = c.EA_N
    extra = {}
    if c.material is not None:
        p = rope_properties(c.material, c.diameter_m)
        if "EA_N" not in c.model_fields_set:  # the user's EA_N overrides the material's
            EA = p.EA_N
        extra = dict(material=c.material, mbl_N=p.mbl_N, mass_per_m=p.mass_per_m, EA_dynamic_N=p.EA_dynamic_N)
    if c.soft_element is not None:
        extra.update(soft_stiffness_N_per_m=c.soft_element.stiffness_N_per_m, soft_stroke_m=c.soft_element.stroke_m)
    return dataclasses.replace(CABLE, EA_N=EA, damping_ratio=c.damping_ratio, diameter_m=c.diameter_m,
                               snap_rate_N_per_s=c.snap_rate_N_per_s, safety_factor=c.safety_factor, **extra)


def water_of(sc) -> Water:
    """The water of scenario ``sc``: :data:`lfmujoco.params.WATER`, as no scenario key sets
    another. The one source for both the scene (:func:`lfmujoco.scene.scene_for`) and the
    metrics' static hang (:func:`static_hang_of`), so that the two cannot disagree."""
    return WATER


def static_hang_of(sc, geometry) -> StaticHang:
    """:func:`static_hang` for scenario ``sc`` and its geometry (the metrics' static sling loads).

    ``geometry`` is the scene's (:attr:`lfmujoco.scene.Scene.geometry`): it holds each hull's
    cable site, so that these are the tensions :func:`scene_static_hang` hangs the payload at."""
    return static_hang(geometry, payload_parameters(sc), rope_of(sc), water=water_of(sc))


def scene_static_hang(scene) -> StaticHang:
    """:func:`static_hang` of a compiled :class:`lfmujoco.scene.Scene`, in its own payload, ropes
    and water, under its own hulls (its geometry's): where the simulation's reset hangs the payload."""
    return static_hang(scene.geometry, scene.payload_params, scene.cable, water=scene.water)


#: The last hangs solved, by their inputs: a run's simulation and its metrics, and the seeds
#: of a batch, ask for the same hang (a solve is some 60 ms of least squares).
_SOLVED: collections.OrderedDict = collections.OrderedDict()
_SOLVED_MAX = 128
_SOLVED_LOCK = threading.Lock()


def static_hang(geometry, payload: Payload = PAYLOAD, cable: Cable = CABLE, *, water: Water = WATER) -> StaticHang:
    """Where the payload hangs at rest below hulls held at their stations, and each rope's tension.

    The unknowns are the payload's displacement and rotation from the design hang; the
    equations, its force and moment balance about its centre: net weight at the centre of
    gravity, buoyancy at the centre of the cube, each rope's pull along the rope at its padeye,
    (EA / L) x stretch, or with a soft element in series the piecewise-linear law of
    :meth:`lfmujoco.params.Cable.tension`. Solved by least squares (a rotation the ropes do not hold, the
    yaw of a payload on one padeye, stays zero).

    Each rope runs from its hull's cable site, ``geometry.hull_bottoms`` below the hull's
    origin (each hull its own vehicle's), to its padeye; the payload's top lies
    ``geometry.drop`` below the lowest of those sites. The simulation's reset
    (:func:`scene_static_hang`) and the payload metrics (:func:`static_hang_of`) both solve
    it from the scene's geometry.

    The same inputs (to the last bit: the geometry's arrays by their bytes, the parameters
    by their ``repr``) are solved once in a process; each call returns its own arrays."""
    arrays = (geometry.payload_centre, geometry.stations, geometry.cable_lengths, geometry.padeyes,
              geometry.hull_bottoms)
    key = (geometry.n_hulls, bool(geometry.payload), repr(float(geometry.drop)),
           tuple((np.shape(a), np.asarray(a, float).tobytes()) for a in arrays),
           repr(payload), repr(cable), repr(water))
    with _SOLVED_LOCK:  # runs on threads (a sweep's, a Dask worker's) share the cache
        hang = _SOLVED.get(key)
        if hang is not None:
            _SOLVED.move_to_end(key)
    if hang is None:
        hang = _solve_hang(geometry, payload, cable, water)
        with _SOLVED_LOCK:
            _SOLVED[key] = hang
            while len(_SOLVED) > _SOLVED_MAX:
                _SOLVED.popitem(last=False)
    return StaticHang(hang.tensions.copy(), hang.offset.copy(), hang.rotation.copy(), hang.net_weight)


def _solve_hang(geometry, payload: Payload, cable: Cable, water: Water) -> StaticHang:
    H = geometry.n_hulls
    g = water.gravity
    weight = payload.dry_mass(water) * g
    buoyancy = payload.displaced_mass(water) * g
    net = weight - buoyancy
    if not geometry.payload or net <= 0.0:
        return StaticHang(np.zeros(H), np.zeros(3), np.zeros(3), float(net))
    bottoms = np.asarray(geometry.hull_bottoms, float)  # m, each hull's cable site below its origin
    top = -np.max(bottoms) - geometry.drop  # below the lowest hull bottom (lfmujoco.team._rigging)
    centre = np.array([*geometry.payload_centre, top - payload.side / 2])
    sites = np.column_stack([geometry.stations[:, :2], -bottoms])  # (H, 3), each hull's bottom centre
    lengths = np.asarray(geometry.cable_lengths, float)
    k = cable.axial_stiffness(lengths)  # N/m, at small load: the first guess's
    cog = np.array([0.0, 0.0, -payload.cog_below_cob])
    scale = max(net, 1.0)

    def tensions(x):
        R = Rotation.from_rotvec(x[3:]).as_matrix()
        arm = geometry.padeyes @ R.T  # (H, 3) from the payload centre
        vec = sites - (centre + x[:3] + arm)
        length = np.linalg.norm(vec, axis=1)
        # the rope's force-stretch law (with a soft element, piecewise linear: Cable.tension)
        return cable.tension(length - lengths, lengths), vec / length[:, None], arm, R

    def residual(x):
        t, u, arm, R = tensions(x)
        pull = t[:, None] * u
        force = pull.sum(axis=0) + np.array([0.0, 0.0, -net])
        moment = np.cross(arm, pull).sum(axis=0) + np.cross(R @ cog, [0.0, 0.0, -weight])
        return np.concatenate([force, moment]) / scale

    x0 = np.array([0.0, 0.0, -net / k.sum() * 2.0, 0.0, 0.0, 0.0])
    options = dict(xtol=1e-15, ftol=1e-15, gtol=1e-15)
    sol = least_squares(residual, x0, x_scale=[1e-4] * 3 + [1e-3] * 3, **options)
    if np.abs(sol.fun).max() > 1e-6:
        # not at rest: the solve wandered where every rope is slack and the residual is flat
        # (a payload on one vertical rope, at most weights). Hang it first by translation
        # alone, unrotated, and solve the whole balance from there; a hang the first solve
        # found is never solved again, so every rig that solved before keeps its numbers.
        lift = least_squares(lambda y: residual(np.concatenate([y, np.zeros(3)]))[:3], x0[:3],
                             x_scale=[1e-4] * 3, **options)
        sol = least_squares(residual, np.concatenate([lift.x, np.zeros(3)]),
                            x_scale=[1e-4] * 3 + [1e-3] * 3, **options)
    t = tensions(sol.x)[0]
    return StaticHang(t, sol.x[:3].copy(), sol.x[3:].copy(), float(net))


def slack_sling(least: np.ndarray, static: np.ndarray, fraction: float) -> dict:
    """The slack-sling criterion of DNV-RP-H103 (Sec. 4.4.3) on each cable.

    The RP asks that the hydrodynamic load stay within ``fraction`` (0.9) of the least
    static sling load, so that the slings never go slack and snap. Here the dynamic load
    that unloads a cable is measured, not estimated: its static tension less its least
    tension over the run. ``utilisation`` is that unloading over ``fraction`` times the
    static tension (the criterion holds at <= 1), per cable; a cable with no static
    tension (a payload that is not heavy) has no margin, and utilisation inf.

    >>> r = slack_sling(np.array([10.0, 0.0]), np.array([27.5, 27.5]), 0.9)
    >>> [round(u, 3) for u in r["utilisation"]], r["ok"]
    ([0.707, 1.111], False)
    """
    least, static = np.asarray(least, float), np.asarray(static, float)
    unloading = static - least
    with np.errstate(divide="ignore", invalid="ignore"):
        util = np.where(static > 0, unloading / (fraction * static), np.inf)
    return {"utilisation": [float(u) for u in util], "ok": bool(np.all(util <= 1.0))}
