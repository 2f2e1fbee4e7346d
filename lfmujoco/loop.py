"""The closed loop: scenario -> scene -> controllers every control period -> logs.

Each control period (0.1 s by default) the loop reads every hull's sensors, forms
the leader's measurement (the true pose and velocity, or, with estimation on, a
noisy pose through the Kalman filter), runs the leader and follower controllers
and the depth/roll hold, allocates and saturates the thrust, applies the
disturbance, and holds the thrust for the physics sub-steps. All logs are
preallocated arrays in :class:`SimResult`.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.loop import simulate
>>> result = simulate(load_scenario("nominal").replace(duration=5.0), progress=False)
>>> result.t.shape
(50,)
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

from lfmujoco._mujoco import mujoco
import numpy as np

from lfmujoco.controllers.allocation import ThrustAllocator
from lfmujoco.controllers.depth import DepthRollHold
from lfmujoco.controllers.estimation import GaussianDisturbance, LeaderKalmanFilter, MovingAverage
from lfmujoco.controllers.follower import (
    FollowerMethod1,
    FollowerMethod2,
    FollowerMethod3,
    LeaderController,
    StationKeeping,
)
from lfmujoco.controllers.formation import FormationController, desired_follower_pose
from lfmujoco.controllers.pid import PID
from lfmujoco.controllers.trajectory import WaypointTrajectory
from lfmujoco.allocation import thrust_allocation_matrix
from lfmujoco.params import CABLE, MINERVA, PAYLOAD
from lfmujoco.scenario import STATE_NAMES, Scenario
from lfmujoco.scene import Scene, build_scene
from lfmujoco.sim import Simulation

__all__ = ["HullLog", "PayloadLog", "SimResult", "simulate", "build_for"]

_METHODS = {1: FollowerMethod1, 2: FollowerMethod2, 3: FollowerMethod3}
#: mj_geomDistance reports at most this distance, m: far beyond any formation we fly.
_DISTMAX = 1.0e4


@dataclasses.dataclass
class HullLog:
    """Per control step, for one hull."""

    eta: np.ndarray  # (n, 3) x m, y m, psi rad (true)
    nu: np.ndarray  # (n, 3) u, v m/s, r rad/s (true, body)
    position: np.ndarray  # (n, 3) m, world
    euler: np.ndarray  # (n, 3) roll, pitch, yaw rad
    forces_requested: np.ndarray  # (n, 5) N, before saturation
    forces: np.ndarray  # (n, 5) N, applied
    saturated: np.ndarray  # (n, 5) bool
    wrench_requested: np.ndarray  # (n, 6) N, N m: surge sway heave roll pitch yaw
    wrench_applied: np.ndarray  # (n, 6) T_a f after saturation

    @classmethod
    def empty(cls, n: int) -> "HullLog":
        z = lambda *shape: np.full((n, *shape), np.nan)
        return cls(z(3), z(3), z(3), z(3), z(5), z(5), np.zeros((n, 5), bool), z(6), z(6))


@dataclasses.dataclass
class PayloadLog:
    position: np.ndarray  # (n, 3) m, geometric centre
    euler: np.ndarray  # (n, 3) rad
    velocity: np.ndarray  # (n, 3) m/s, world frame, of the geometric centre
    tension: np.ndarray  # (n, n_cables) N
    cable_vector: np.ndarray  # (n, n_cables, 3) m, padeye -> hull cable site, world
    hull_clearance: np.ndarray  # (n, n_hulls) m, payload-hull surface distance
    contacts: np.ndarray  # (n,) int, payload-hull contacts at this step

    @classmethod
    def empty(cls, n: int, n_cables: int) -> "PayloadLog":
        z = lambda *shape: np.full((n, *shape), np.nan)
        return cls(z(3), z(3), z(3), z(n_cables), z(n_cables, 3), z(n_cables), np.zeros(n, int))


@dataclasses.dataclass
class SimResult:
    """Everything one run logged, at the control period."""

    scenario: Scenario
    t: np.ndarray  # (n,) s, start of each control period
    hulls: dict[str, HullLog]
    reference: np.ndarray  # (n, 3) leader reference pose
    reference_velocity: np.ndarray  # (n, 3) earth-frame reference rates
    desired_pose: dict[str, np.ndarray]  # follower -> (n, 3), eq. (34) from the true leader
    desired_velocity: dict[str, np.ndarray]  # follower -> (n, 3), formation controller output
    leader_measurement: np.ndarray | None  # (n, n_sensors) noisy measurement (pose-only: x, y, psi)
    leader_estimate: np.ndarray | None  # (n, 6) KF state (x, y, psi, u, v, r)
    leader_sensors: tuple  # names of the leader_measurement columns
    hull_separation: np.ndarray  # (n,) m, least centre distance between hulls
    hull_clearance: np.ndarray  # (n,) m, least surface distance between hull boxes
    payload: PayloadLog | None
    thrust_limit: float
    timestep: float
    control_period: float
    wall_time_s: float

    @property
    def leader(self) -> str:
        return next(iter(self.hulls))

    @property
    def followers(self) -> list[str]:
        return list(self.hulls)[1:]


def build_for(sc: Scenario) -> Scene:
    """The scene a scenario asks for."""
    p = sc.payload
    return build_scene(
        1 + sc.followers,
        payload=p.enabled,
        hull_contacts=sc.hull_contacts,
        minerva=dataclasses.replace(MINERVA, thrust_limit=sc.thrust_limit),
        payload_params=dataclasses.replace(
            PAYLOAD, side=p.side, net_buoyancy_fraction=p.net_buoyancy_fraction, cog_below_cob=p.cog_below_cob
        ),
        cable=dataclasses.replace(CABLE, length=p.cable_length),
        timestep=sc.timestep,
    )


def _initial_poses(sc: Scenario, scene: Scene) -> dict[str, tuple]:
    """'origin': every hull at (0, 0, 0), as the paper; 'formation': followers on station."""
    if sc.initial == "origin":
        return {h: (0.0, 0.0, 0.0) for h in scene.hulls}
    offset = np.array(sc.formation.offset)
    poses = {scene.leader: (0.0, 0.0, 0.0)}
    for i, f in enumerate(scene.followers):
        # followers beyond the first line up further behind
        x, y = offset[0] * (i + 1), offset[1] * (i + 1)
        poses[f] = (x, y, -offset[2])
    return poses


def simulate(
    sc: Scenario,
    *,
    progress: bool = True,
    on_step: Callable[[Simulation, int], None] | None = None,
) -> SimResult:
    """Run one scenario (one variant) and return its logs.

    Parameters
    ----------
    sc : Scenario
        A single run; use ``sc.variants()`` for multi-run scenarios.
    progress : bool
        Show a progress bar on stderr.
    on_step : callable(sim, k), optional
        Called after each control period's physics, e.g. to render a frame. It
        must only read the simulation.
    """
    if sc.variant:
        raise ValueError(f"scenario {sc.name!r} has variants; simulate each of sc.variants()")
    scene = build_for(sc)
    dt_c = sc.control_period
    substeps = int(round(dt_c / sc.timestep))
    n = int(round(sc.duration / dt_c))
    rng = np.random.default_rng(sc.seed)
    mass = MINERVA.planar_mass

    traj = None
    if sc.trajectory.goal is None:
        traj = WaypointTrajectory(
            np.array(sc.trajectory.waypoints), np.array(sc.trajectory.segment_times),
            continuity=sc.trajectory.continuity,
        )
    goal = None if sc.trajectory.goal is None else np.array(sc.trajectory.goal)

    def pid(g, first_step, tau=None, angle_axes=()):
        return PID(g.kp, g.ki, g.kd, dt_c, first_step=first_step, derivative_filter_tau=tau,
                   angle_axes=angle_axes)

    # Pose-error PIDs carry a wrapped heading error on axis 2; Method 1's is a yaw rate.
    leader_ctrl = LeaderController(pid(sc.leader, sc.leader.first_step, angle_axes=(2,)))
    f_cfg = sc.follower
    followers = {}
    for i, name in enumerate(scene.followers):
        offset = np.array(sc.formation.offset) * np.array([i + 1, i + 1, 1.0])
        formation = FormationController(np.array(sc.formation.k), offset)
        tau = f_cfg.derivative_filter_tau or None
        cls = _METHODS[f_cfg.method] if f_cfg.formation_control else StationKeeping
        axes = () if cls is FollowerMethod1 else (2,)
        followers[name] = cls(pid(f_cfg, f_cfg.first_step, tau, axes), formation, output=f_cfg.output, mass=mass)
    depth_hold = {h: DepthRollHold(sc.depth.heave, sc.depth.roll, dt_c) for h in scene.hulls}

    est = sc.estimation
    kf = noise = smoother = None
    sensors = [STATE_NAMES.index(s) for s in est.sensors]
    if est.enabled:
        kf = LeaderKalmanFilter(
            mass, MINERVA.planar_linear_damping, dt_c,
            process_psd=np.array(est.process_psd), measurement_cov=np.array(est.measurement_cov),
            C=np.eye(6)[sensors],  # eq. (21) for pose-only sensing
        )
        noise = GaussianDisturbance(
            rng, disturbance_std=np.array(est.disturbance_std), measurement_std=np.array(est.measurement_std),
            n_measurements=len(sensors),
        )
        if est.moving_average > 0:
            smoother = MovingAverage(est.moving_average, angle_indices=[2])

    hull_logs = {h: HullLog.empty(n) for h in scene.hulls}
    desired_pose = {f: np.full((n, 3), np.nan) for f in scene.followers}
    desired_vel = {f: np.full((n, 3), np.nan) for f in scene.followers}
    reference = np.full((n, 3), np.nan)
    reference_vel = np.full((n, 3), np.nan)
    meas_log = np.full((n, len(sensors)), np.nan) if kf else None
    est_log = np.full((n, 6), np.nan) if kf else None
    separation = np.full(n, np.nan)
    hull_gap = np.full(n, np.nan)
    pay_log = PayloadLog.empty(n, len(scene.hulls)) if scene.payload else None

    t_wall = time.perf_counter()
    with Simulation(scene, current=sc.current) as sim:
        sim.reset(_initial_poses(sc, scene), depth=sc.depth.depth)
        if kf is not None:
            eta0 = sim.hull_state(scene.leader).eta
            kf.reset(np.concatenate([eta0, np.zeros(3)]))
        allocators = {
            h: ThrustAllocator(
                thrust_allocation_matrix(scene.model, h), limit=sc.thrust_limit, saturation=sc.saturation
            )
            for h in scene.hulls
        }
        leader_body = scene.model.body(f"{scene.leader}/hull").id
        probe = _Probe(sim) if scene.payload else None
        hull_geoms = [scene.model.geom(f"{h}/hull_collision").id for h in scene.hulls]
        u_prev = np.zeros(3)
        bar = _progress(n, sc, progress)
        for k in range(n):
            t = k * dt_c
            states = {h: sim.hull_state(h) for h in scene.hulls}
            lead = states[scene.leader]
            eta_l, nu_l = lead.eta, lead.nu
            # What the formation knows of the leader: the truth, or the KF estimate.
            if kf is not None:
                z = np.concatenate([eta_l, nu_l])[sensors] + noise.measurement_noise()
                x_hat = kf.step(z, u_prev)
                if smoother is not None:
                    x_hat = smoother.step(x_hat)
                meas_log[k], est_log[k] = z, x_hat
                eta_used, nu_used = x_hat[:3], x_hat[3:]
            else:
                eta_used, nu_used = eta_l, nu_l
            if est.followers_see == "truth":
                eta_told, nu_told = eta_l, nu_l
            else:
                eta_told, nu_told = eta_used, nu_used

            if traj is not None:
                ref, ref_vel, _ = traj.evaluate(t)
            else:
                ref, ref_vel = goal, np.zeros(3)
            reference[k], reference_vel[k] = ref, ref_vel

            wrench = {}
            if sc.pulse is not None:
                on = sc.pulse.start <= t < sc.pulse.stop
                wrench[scene.leader] = np.array(sc.pulse.wrench) * on
            else:
                if sc.leader.derivative == "velocity":
                    wrench[scene.leader] = leader_ctrl.step(eta_used, ref, nu=nu_used, eta_ref_rate=ref_vel)
                else:
                    wrench[scene.leader] = leader_ctrl.step(eta_used, ref)
            for f, ctrl in followers.items():
                fs = states[f]
                wrench[f] = ctrl.step(eta_told, nu_told, fs.eta, fs.nu)
                desired_vel[f][k] = ctrl.desired_velocity
                desired_pose[f][k] = _desired_pose(eta_l, ctrl)

            for h in scene.hulls:
                s = states[h]
                vertical = depth_hold[h].step(s.position[2], -sc.depth.depth, s.euler[0])
                out = allocators[h].allocate(wrench[h], vertical)
                sim.set_thrust(h, out.forces)
                log = hull_logs[h]
                log.eta[k], log.nu[k], log.position[k], log.euler[k] = s.eta, s.nu, s.position, s.euler
                log.forces_requested[k], log.forces[k], log.saturated[k] = (
                    out.forces_requested, out.forces, out.saturated,
                )
                log.wrench_requested[k], log.wrench_applied[k] = out.wrench_requested, out.wrench_applied
            u_prev = hull_logs[scene.leader].wrench_applied[k][[0, 1, 5]]

            if noise is not None:
                _disturb(sim, scene.leader, leader_body, noise.disturbance(), mass, dt_c)
            separation[k] = _least_separation(states)
            hull_gap[k] = _least_clearance(sim, hull_geoms)
            if probe is not None:
                probe.record(pay_log, k)

            sim.step(substeps)
            if on_step is not None:
                on_step(sim, k)
            bar.update(1)
        bar.close()
    wall = time.perf_counter() - t_wall
    return SimResult(
        scenario=sc, t=np.arange(n) * dt_c, hulls=hull_logs, reference=reference,
        reference_velocity=reference_vel, desired_pose=desired_pose, desired_velocity=desired_vel,
        leader_measurement=meas_log, leader_estimate=est_log, leader_sensors=tuple(est.sensors),
        hull_separation=separation, hull_clearance=hull_gap,
        payload=pay_log, thrust_limit=sc.thrust_limit, timestep=sc.timestep, control_period=dt_c,
        wall_time_s=wall,
    )


def _desired_pose(eta_leader_true, ctrl) -> np.ndarray:
    """Eq. (34) from the *true* leader pose: the formation as it physically is."""
    return desired_follower_pose(eta_leader_true, ctrl.formation.chi_desired)


def _disturb(sim: Simulation, leader: str, body: int, w: np.ndarray, mass: np.ndarray, dt: float) -> None:
    """Eq. (17)'s w(t) on the leader for one control period.

    w[:3] acts on the pose states (m/s, m/s, rad/s): the pose is displaced by w dt.
    w[3:] acts on the velocity states (m/s^2, rad/s^2): a body force M w, held over
    the period through ``xfrc_applied``.
    """
    q = sim.qpos(leader)
    q[0] += w[0] * dt
    q[1] += w[1] * dt
    dpsi = w[2] * dt
    rot = np.array([math.cos(dpsi / 2), 0.0, 0.0, math.sin(dpsi / 2)])
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, rot, q[3:7])
    q[3:7] = quat
    psi = math.atan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]), 1 - 2 * (quat[2] ** 2 + quat[3] ** 2))
    fx, fy, n = mass * w[3:]
    c, s = math.cos(psi), math.sin(psi)
    sim.data.xfrc_applied[body, :3] = (c * fx - s * fy, s * fx + c * fy, 0.0)
    sim.data.xfrc_applied[body, 3:] = (0.0, 0.0, n)


def _least_separation(states) -> float:
    pts = np.array([s.position for s in states.values()])
    if len(pts) < 2:
        return math.inf
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    return float(d[np.triu_indices(len(pts), 1)].min())


def _least_clearance(sim: Simulation, geoms: list[int]) -> float:
    """Least surface distance between any two hull boxes, m (negative: overlap)."""
    m, d = sim.model, sim.data
    fromto = np.zeros(6)
    gaps = [
        mujoco.mj_geomDistance(m, d, a, b, _DISTMAX, fromto)
        for i, a in enumerate(geoms)
        for b in geoms[i + 1 :]
    ]
    return min(gaps) if gaps else math.inf


class _Probe:
    """Payload readings: pose, tensions, cable geometry, clearance and contacts."""

    def __init__(self, sim: Simulation):
        m = sim.model
        self.sim = sim
        self.box = m.geom("payload/box").id
        self.hull_geoms = [m.geom(f"{h}/hull_collision").id for h in sim.scene.hulls]
        self.hull_sites = [m.site(f"{h}/cable").id for h in sim.scene.hulls]
        self.padeyes = [m.site(f"payload/padeye{i}").id for i in range(len(sim.scene.hulls))]
        self.fromto = np.zeros(6)

    def record(self, log: PayloadLog, k: int) -> None:
        sim, m, d = self.sim, self.sim.model, self.sim.data
        s = sim.body_state("payload")
        log.position[k], log.euler[k] = s.position, s.euler
        log.velocity[k] = sim.qvel("payload")[:3]  # free joint: world velocity
        log.tension[k] = list(sim.cable_tensions().values())
        log.cable_vector[k] = d.site_xpos[self.hull_sites] - d.site_xpos[self.padeyes]
        for i, g in enumerate(self.hull_geoms):
            log.hull_clearance[k, i] = mujoco.mj_geomDistance(m, d, self.box, g, _DISTMAX, self.fromto)
        g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
        hulls = self.hull_geoms
        log.contacts[k] = int(
            np.sum(((g1 == self.box) & np.isin(g2, hulls)) | ((g2 == self.box) & np.isin(g1, hulls)))
        )


def _progress(n: int, sc: Scenario, enabled: bool):
    import sys

    from tqdm import tqdm

    label = sc.name + (f" [{sc.label}]" if sc.label else "")
    # In a log file (no terminal) a bar redrawn ten times a second is noise.
    interval = 0.1 if sys.stderr.isatty() else 10.0
    return tqdm(total=n, desc=f"simulate {label}", unit="step", disable=not enabled, leave=False,
                mininterval=interval)
