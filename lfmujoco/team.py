"""The team's controllers: for a batch of runs, the ones that fly it (one place).

:func:`build_team` makes, for a batch of runs that share one structure, the leader
controller, the followers' controllers (all followers of all runs in one object,
arrays ``(n_runs, n_followers, 3)``), a depth and roll hold for every hull, one
allocator, and the Kalman filter and noise bank when estimation is on.

The team's geometry (stations, padeyes, cable lengths, team lift and their checks) is
:mod:`lfmujoco.geometry`'s; its names are re-exported here, where users import them.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.team import team_geometry
>>> g = team_geometry(load_scenario("nominal"))
>>> g.names, g.stations.round(2).tolist()
(('leader', 'follower'), [[0.0, 0.0, 0.0], [-4.24, 0.0, 0.0]])
>>> round(float(g.cable_lengths[0]), 3), round(float(g.drop), 3)
(2.998, 2.12)
"""

from __future__ import annotations

import dataclasses
import functools
import json
import warnings

import numpy as np

from lfmujoco.batching import group_by_structure, structure_key
from lfmujoco.controllers.allocation import TeamAllocator, team_allocator
from lfmujoco.controllers.depth import DepthRollHold
from lfmujoco.controllers.estimation import STATE_NAMES, LeaderKalmanFilter, MovingAverage
from lfmujoco.controllers.follower import (FollowerMethod1, FollowerMethod2, FollowerMethod3, LeaderController,
                                           StationKeeping)
from lfmujoco.controllers.formation import FormationController
from lfmujoco.controllers.noise import NoiseBank
from lfmujoco.controllers.pid import PID
from lfmujoco.controllers.protocol import (ControllerContext, PIDFollower, PIDLeader, resolve_controller,
                                           validate_params)
from lfmujoco.geometry import (MIN_CABLE_DROP, MIN_HULL_GAP, ROPE_STEP_LIMIT, SEABED_Z, SettingWarning, TeamError,
                               TeamGeometry, follower_specs, hull_params, hull_vehicles, n_thrusters,
                               resolved_contacts, resolved_initial, shape_offsets, team_geometry, team_lift,
                               vehicle_names)
from lfmujoco.knowledge import TeamKnowledge, needed
from lfmujoco.params import MINERVA
from lfmujoco.scaling import DIMENSIONS, bis_units, from_bis

__all__ = ["TeamGeometry", "team_geometry", "shape_offsets", "MIN_CABLE_DROP", "TeamError", "build_team", "Team",
           "structure_key", "group_by_structure", "SettingWarning", "hull_vehicles", "team_lift", "SEABED_Z",
           # the geometry's, re-exported (lfmujoco.geometry)
           "MIN_HULL_GAP", "ROPE_STEP_LIMIT", "follower_specs", "hull_params", "n_thrusters", "resolved_contacts",
           "resolved_initial", "vehicle_names", "bis_gains"]


# -- the controllers -----------------------------------------------------------------------
@dataclasses.dataclass
class Team:
    """The controllers of a batch of runs (arrays lead with the run axis)."""

    leader: object
    followers: object | None  # one follower controller for (n_runs, n_followers, 3)
    depth: object  # DepthRollHold over (n_runs, n_hulls)
    allocator: object
    kf: object | None
    noise: object | None
    smoother: object | None
    sensors: list[int]
    targets: np.ndarray  # (n_followers,) index of each follower's target hull
    mass: np.ndarray
    # the followers' own navigation, the link and their estimates of their targets
    # (lfmujoco.knowledge.TeamKnowledge); None where they read the truth as the paper's do
    knowledge: object | None = None


def _plugin(section, role: str, context):
    """The controller a ``[leader]`` or ``[follower]`` table names (not the PID), built as
    ``Class(params, context)`` (lfmujoco.controllers.protocol)."""
    cls = resolve_controller(section.controller, role)
    return cls(validate_params(cls, section.controller_params()), context)


def build_team(scenarios, geometry: TeamGeometry, matrix: np.ndarray, seeds, limits=None) -> Team:
    """The controllers of a batch of runs of one structure (see :func:`structure_key`).

    Parameters
    ----------
    scenarios : list of Scenario
        One per run.
    geometry : TeamGeometry
        Of the first run (the structure is shared).
    matrix : (6, 5) array
        T_a of one hull, from the compiled model.
    seeds : list of numpy.random.SeedSequence
        One per run, for its disturbance and noise.
    limits : (lower, upper), each (n_hulls, n) N, optional
        With a ``matrix`` of every hull, (n_hulls, 6, n): a team with library vehicles
        (lfmujoco.vehicles), each hull allocated by its own layout within its ranges.
    """
    sc0 = scenarios[0]
    dt = sc0.control_period
    hulls = hull_params(sc0, MINERVA)
    lead = hulls[0]  # the leader's vehicle (Minerva's params, or a library Vehicle)
    mass = lead.planar_mass
    stack = functools.partial(_stack, scenarios)
    context = functools.partial(ControllerContext, dt=dt, n_runs=len(scenarios), mass=mass,
                                linear_damping=lead.planar_linear_damping,
                                quadratic_damping=lead.planar_quadratic_damping,
                                thrust_limit=sc0.thrust_limit, allocation=np.asarray(matrix))
    leader = _leader(scenarios, context, bis_gains(scenarios) if sc0.gains == "bis" else None)
    followers = None
    n_f = geometry.n_hulls - 1
    if n_f:
        chi_d = np.array([team_geometry(s).offsets[1:] for s in scenarios])  # (n_runs, n_f, 3)
        if sc0.follower.controller != "pid":
            followers = _plugin(sc0.follower, "follower", context(role="follower", n_followers=n_f,
                                                                  chi_desired=chi_d))
        else:
            f_mass = mass if all(h is hulls[0] for h in hulls) else np.array([h.planar_mass for h in hulls[1:]])
            followers = _pid_followers(scenarios, chi_d, f_mass, bis_gains(scenarios) if sc0.gains == "bis" else None)
    allocator = team_allocator(scenarios, geometry, matrix) if limits is None else _layout_allocator(
        scenarios, np.asarray(matrix), limits)
    pitch = None  # pitch hold where some hull's vertical thrusters can pitch it
    bis = bis_gains(scenarios) if sc0.gains == "bis" else None
    if limits is not None and any(a.pitch for a in allocator.hulls):
        pitch = (stack(lambda s: s.depth.pitch if s.depth.pitch is not None else s.depth.roll)[:, None]
                 if bis is None else bis["depth.pitch"])
    if bis is None:
        depth = DepthRollHold(stack(lambda s: s.depth.heave)[:, None], stack(lambda s: s.depth.roll)[:, None], dt,
                              pitch=pitch)
    else:
        depth = DepthRollHold(bis["depth.heave"], bis["depth.roll"], dt, pitch=pitch)
    kf, noise, smoother, sensors = _leader_estimation(scenarios, seeds, mass, lead.planar_linear_damping)
    knowledge = None
    if n_f and needed(sc0):
        knowledge = TeamKnowledge(scenarios, geometry.targets[1:], geometry.n_hulls, seeds, mass,
                                  lead.planar_linear_damping)
    return Team(leader, followers, depth, allocator, kf, noise, smoother, sensors, geometry.targets[1:], mass,
                knowledge)


def _layout_allocator(scenarios, matrices: np.ndarray, limits):
    """The allocator of a team with library vehicles: ideal thrusters, no faults (yet). The refusal
    is a TeamError (lfmujoco.geometry's), so it stays with the team: the allocators' module is pure
    NumPy and does not import the geometry."""
    sc0 = scenarios[0]
    if not sc0.thrusters.ideal or sc0.faults:
        raise TeamError("[thrusters] responses other than the ideal one, and [[faults]], are not yet supported for "
                        "teams with library vehicles (leader.vehicle / formation.followers.vehicle); "
                        "use them with Minerva teams")
    return TeamAllocator(matrices, limits, sc0.saturation)


def bis_gains(scenarios) -> dict[str, np.ndarray]:
    """The SI gains of runs whose scenario gives them in Fossen's Bis units (``gains = "bis"``),
    each hull's by its own vehicle's mass and length (lfmujoco.scaling): ``leader.kp`` ...
    (n_runs, 3); ``follower.kp`` ..., ``formation.k`` (n_runs, n_followers, 3);
    ``depth.heave``, ``depth.roll``, ``depth.pitch`` (n_runs, n_hulls, 3); and
    ``follower.derivative_filter_tau`` (s, the first follower's time unit). The scenario's
    root has checked that its controllers are those (lfmujoco.scenario.model)."""
    sc0 = scenarios[0]
    f = sc0.follower
    units = [bis_units(h) for h in hull_params(sc0, MINERVA)]
    out = {}
    for g in ("kp", "ki", "kd"):
        out[f"leader.{g}"] = np.array([[from_bis(v, DIMENSIONS["leader"][i][g], units[0])
                                        for i, v in enumerate(getattr(s.leader, g))] for s in scenarios])
        out[f"follower.{g}"] = np.array([[[from_bis(v, DIMENSIONS["follower"][i][g], u)
                                           for i, v in enumerate(getattr(s.follower, g))] for u in units[1:]]
                                         for s in scenarios])
    out["formation.k"] = np.array([[[from_bis(v, DIMENSIONS["formation.k"], u) for v in s.formation.k]
                                    for u in units[1:]] for s in scenarios])
    for axis in ("heave", "roll", "pitch"):
        dims = DIMENSIONS[f"depth.{axis}"]
        out[f"depth.{axis}"] = np.array([[[from_bis(v, dims[g], u) for v, g in zip(
            getattr(s.depth, axis) if getattr(s.depth, axis) is not None else s.depth.roll, ("kp", "ki", "kd"))]
            for u in units] for s in scenarios])
    tau = f.derivative_filter_tau
    out["follower.derivative_filter_tau"] = tau * (units[1].time if len(units) > 1 else 1.0)
    return out


def _stack(scenarios, get) -> np.ndarray:
    """``get(scenario)`` of every run, stacked: (n_runs, ...)."""
    return np.array([get(sc) for sc in scenarios], dtype=float)


def _leader(scenarios, context, bis=None):
    """The leader's controller: the paper's PID, or a plug-in (controllers/protocol.py)."""
    lead, dt = scenarios[0].leader, scenarios[0].control_period
    if lead.controller != "pid":
        return _plugin(lead, "leader", context(role="leader", n_followers=0))
    stack = functools.partial(_stack, scenarios)
    if bis is not None:  # gains = "bis": the leader's vehicle's SI gains
        gains = (bis["leader.kp"], bis["leader.ki"], bis["leader.kd"])
    else:
        gains = (stack(lambda s: s.leader.kp), stack(lambda s: s.leader.ki), stack(lambda s: s.leader.kd))
    return PIDLeader(LeaderController(PID(*gains, dt, first_step=lead.first_step,
                                          angle_axes=(2,), anti_windup=lead.anti_windup)),
                     use_velocity=lead.derivative == "velocity")


def _pid_followers(scenarios, chi_d: np.ndarray, mass, bis=None):
    """Every follower of every run on the paper's method (Sec. 3), in one controller."""
    f, dt = scenarios[0].follower, scenarios[0].control_period
    stack = functools.partial(_stack, scenarios)
    k = stack(lambda s: s.formation.k)[:, None, :] if bis is None else bis["formation.k"]
    cls = {1: FollowerMethod1, 2: FollowerMethod2, 3: FollowerMethod3}[f.method]
    if not f.formation_control:
        cls = StationKeeping
    if cls in (FollowerMethod3, StationKeeping) and any("k" in s.formation.model_fields_set for s in scenarios):
        what = "Method 3" if cls is FollowerMethod3 else "formation_control = false"
        warnings.warn(f"formation.k has no effect with {what}: the follower flies to a pose, not at the "
                      "formation controller's velocity", SettingWarning, stacklevel=3)
    axes = () if cls is FollowerMethod1 else (2,)
    if bis is None:
        gains = (stack(lambda s: s.follower.kp)[:, None], stack(lambda s: s.follower.ki)[:, None],
                 stack(lambda s: s.follower.kd)[:, None])
        tau = f.derivative_filter_tau
    else:  # gains = "bis": each follower's own vehicle's SI gains
        gains = (bis["follower.kp"], bis["follower.ki"], bis["follower.kd"])
        tau = bis["follower.derivative_filter_tau"]
    pid = PID(*gains, dt, first_step=f.first_step,
              derivative_filter_tau=tau or None, angle_axes=axes,
              anti_windup=f.anti_windup)
    return PIDFollower(cls(pid, FormationController(k, chi_d), output=f.output, mass=mass))


def _leader_estimation(scenarios, seeds, mass, damping=None):
    """The leader's Kalman filter, its noise bank and the moving average (Sec. 7.2, 8), or
    Nones without estimation; and the measured states' indices."""
    est, dt = scenarios[0].estimation, scenarios[0].control_period
    stack = functools.partial(_stack, scenarios)
    sensors = [STATE_NAMES.index(s) for s in est.sensors]
    kf = noise = smoother = None
    if est.enabled:
        kf = LeaderKalmanFilter(mass, MINERVA.planar_linear_damping if damping is None else damping, dt,
                                process_psd=np.array(est.process_psd),
                                measurement_cov=np.array(est.per_sensor("measurement_cov")),
                                C=np.eye(6)[sensors])  # eq. (21) for pose-only sensing
        noise = NoiseBank([np.random.default_rng(s) for s in seeds],
                          disturbance_std=stack(lambda s: s.estimation.disturbance_std),
                          measurement_std=stack(lambda s: s.estimation.per_sensor("measurement_std")))
        if est.moving_average > 0:
            smoother = MovingAverage(est.moving_average, angle_indices=[2])
    return kf, noise, smoother, sensors
