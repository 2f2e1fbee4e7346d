"""The closed loop: read, control, apply, step, log, for one run or a batch of runs.

Each control period (0.1 s by default) the loop reads every hull's sensors, forms the
leader's measurement (the true pose and velocity, or, with estimation on, a noisy
measurement through the Kalman filter), runs the leader's and the followers'
controllers and every hull's depth and roll hold, allocates the thrust within the
limits, tells the integrators what the thrusters delivered (anti-windup), applies the
disturbance, and steps the physics. It logs one record per period and feeds the
metrics; then it checks every run for divergence.

Runs that share a structure (:func:`lfmujoco.team.structure_key`) are stepped
together; a single run is a batch of one. Each run's random stream comes from its
own seed (``numpy.random.SeedSequence``), so a run gives the same bits alone and
inside any batch.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.loop import simulate
>>> result = simulate(load_scenario("nominal").replace(duration=5.0), progress=False)
>>> result.t.shape, result.status
((50,), 'completed')
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from typing import Callable, Sequence

import numpy as np

from lfmujoco.allocation import thrust_allocation_matrix
from lfmujoco.controllers.formation import desired_follower_pose
from lfmujoco.controllers.trajectory import WaypointTrajectory
from lfmujoco.kinematics import wrap_angle
from lfmujoco.logs import LogWriter, RawLog, record_dtype
from lfmujoco.metrics import MetricsAccumulator
from lfmujoco.scenario import Scenario
from lfmujoco.scene import Scene, scene_for
from lfmujoco.sim import Simulation
from lfmujoco.team import build_team, resolved_initial, structure_key, team_geometry

__all__ = ["SimResult", "HullLog", "PayloadLog", "simulate", "simulate_batch", "SimulationInterrupted", "run_seeds"]


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`simulate`: ``results`` holds what every run logged so far,
    marked ``status = "interrupted"``."""

    def __init__(self, results):
        super().__init__("interrupted")
        self.results = results


# -- results ----------------------------------------------------------------------------
@dataclasses.dataclass
class HullLog:
    """Per control period, for one hull: views of the records."""

    eta: np.ndarray  # (n, 3) x m, y m, psi rad (true)
    nu: np.ndarray  # (n, 3) u, v m/s, r rad/s (true, body)
    position: np.ndarray  # (n, 3) m, world
    euler: np.ndarray  # (n, 3) roll, pitch, yaw rad
    tilt: np.ndarray  # (n,) rad, body z-axis from the vertical
    forces_requested: np.ndarray  # (n, 5) N
    forces: np.ndarray  # (n, 5) N, applied
    saturated: np.ndarray  # (n, 5) bool
    wrench_requested: np.ndarray  # (n, 6) N, N m: surge sway heave roll pitch yaw
    wrench_applied: np.ndarray  # (n, 6) T_a f


@dataclasses.dataclass
class PayloadLog:
    position: np.ndarray  # (n, 3) m, geometric centre
    euler: np.ndarray  # (n, 3) rad
    tilt: np.ndarray  # (n,) rad
    velocity: np.ndarray  # (n, 3) m/s, world
    tension: np.ndarray  # (n, n_cables) N
    cable_vector: np.ndarray  # (n, n_cables, 3) m, padeye -> hull cable site, world
    hull_clearance: np.ndarray  # (n, n_hulls) m, payload-hull surface gap

    @property
    def contacts(self) -> np.ndarray:
        return (self.hull_clearance.min(axis=1) <= 0.0).astype(int)


class SimResult:
    """One run: its scenario, status, metrics, and its log (in memory or on disk).

    Attributes
    ----------
    scenario : Scenario
    status : {"completed", "diverged", "interrupted"}
    reason : str or None
        Why it diverged.
    metrics : dict
        The ``metrics.json`` dict.
    geometry : lfmujoco.team.TeamGeometry
    log : structured ndarray, RawLog or None
    """

    def __init__(self, scenario, geometry, status, reason, metrics, log, wall_time_s, thrust_limit):
        self.scenario = scenario
        self.geometry = geometry
        self.status = status
        self.reason = reason
        self.metrics = metrics
        self.log = log
        self.wall_time_s = wall_time_s
        self.thrust_limit = thrust_limit
        self.timestep = scenario.timestep
        self.control_period = scenario.control_period
        self._records = None

    @property
    def records(self) -> np.ndarray:
        """Every record (loads a streamed log from disk)."""
        if self._records is None:
            if self.log is None:
                raise ValueError("this run kept no log (simulate(..., log=None))")
            self._records = self.log.read() if isinstance(self.log, RawLog) else self.log
        return self._records

    # views in the shape of earlier versions: result.hulls["leader"].eta, ...
    @property
    def leader(self) -> str:
        return self.geometry.names[0]

    @property
    def followers(self) -> list[str]:
        return list(self.geometry.names[1:])

    @property
    def t(self) -> np.ndarray:
        return self.records["t"]

    @property
    def hulls(self) -> dict[str, HullLog]:
        h = self.records["hull"]
        return {name: HullLog(*(h[name_][:, i] for name_ in h.dtype.names)) for i, name in enumerate(self.geometry.names)}

    @property
    def reference(self) -> np.ndarray:
        return self.records["reference"]

    @property
    def reference_velocity(self) -> np.ndarray:
        return self.records["reference_velocity"]

    @property
    def desired_pose(self) -> dict[str, np.ndarray]:
        if not self.followers:
            return {}
        f = self.records["follower"]["desired_pose"]
        return {name: f[:, i] for i, name in enumerate(self.followers)}

    @property
    def desired_velocity(self) -> dict[str, np.ndarray]:
        if not self.followers:
            return {}
        f = self.records["follower"]["desired_velocity"]
        return {name: f[:, i] for i, name in enumerate(self.followers)}

    @property
    def leader_sensors(self) -> tuple:
        return tuple(self.scenario.estimation.sensors) if self.scenario.estimation.enabled else ()

    @property
    def leader_measurement(self):
        return self.records["measurement"] if "measurement" in self.records.dtype.names else None

    @property
    def leader_estimate(self):
        return self.records["estimate"] if "estimate" in self.records.dtype.names else None

    @property
    def hull_separation(self) -> np.ndarray:
        return self.records["hull_separation"]

    @property
    def hull_clearance(self) -> np.ndarray:
        return self.records["hull_clearance"]

    @property
    def payload(self) -> PayloadLog | None:
        if "payload" not in self.records.dtype.names:
            return None
        p = self.records["payload"]
        return PayloadLog(p["position"], p["euler"], p["tilt"], p["velocity"], p["tension"], p["cable_vector"],
                          p["clearance"])


# -- the loop -----------------------------------------------------------------------------
def _start_pose(sc: Scenario) -> np.ndarray:
    tr = sc.trajectory
    if tr.waypoints is not None:
        return np.array(tr.waypoints[0], dtype=float)
    return np.zeros(3)


def _initial(sc: Scenario, geometry) -> np.ndarray:
    start = _start_pose(sc)
    if resolved_initial(sc) == "origin":
        return np.tile(start, (geometry.n_hulls, 1))
    return geometry.world_poses(start)


class _Reference:
    """The leader's reference, evaluated a chunk of periods at a time for every run."""

    def __init__(self, scenarios, dt, chunk=512):
        self.dt, self.chunk = dt, chunk
        self.trajs = []
        for sc in scenarios:
            tr = sc.trajectory
            if tr.goal is not None:
                self.trajs.append(np.array(tr.goal, dtype=float))
            else:
                self.trajs.append(WaypointTrajectory(np.array(tr.waypoints), np.array(tr.segment_times),
                                                     continuity=tr.continuity))
        self.start = -1
        self.pos = self.vel = None

    def at(self, k: int):
        if self.pos is None or not self.start <= k < self.start + self.chunk:
            self.start = k
            t = (k + np.arange(self.chunk)) * self.dt
            pos, vel = [], []
            for tr in self.trajs:
                if isinstance(tr, np.ndarray):
                    pos.append(np.broadcast_to(tr, (self.chunk, 3)))
                    vel.append(np.zeros((self.chunk, 3)))
                else:
                    pos.append(tr.derivative(t, 0))
                    vel.append(tr.derivative(t, 1))
            self.pos, self.vel = np.stack(pos), np.stack(vel)  # (R, chunk, 3)
        i = k - self.start
        return self.pos[:, i], self.vel[:, i]


def simulate_batch(
    scenarios: Sequence[Scenario],
    *,
    seeds=None,
    progress: bool = True,
    on_step: Callable[[Simulation, int], None] | None = None,
    log: str | Sequence | None = "memory",
    nthread: int = 1,
    label: str = "",
) -> list[SimResult]:
    """Run scenarios that share one structure together; one :class:`SimResult` each.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Single runs (no ``[[variant]]``), sharing :func:`lfmujoco.team.structure_key`.
    seeds : sequence of numpy.random.SeedSequence, optional
        One per run; default ``SeedSequence(scenario.seed)``.
    progress : bool
        Show a progress bar on stderr.
    on_step : callable(sim, k), optional
        Called after each control period's physics, e.g. to render a frame. It must
        only read the simulation.
    log : "memory", None, or a sequence of paths (one per run, or None)
        Keep every record in memory, keep none (metrics only), or stream each run's
        to a file.
    nthread : int
        Threads stepping the physics.
    """
    scenarios = list(scenarios)
    for sc in scenarios:
        if sc.variant:
            raise ValueError(f"scenario {sc.name!r} has variants; simulate each of sc.variants()")
    keys = {structure_key(sc) for sc in scenarios}
    if len(keys) > 1:
        raise ValueError("simulate_batch needs runs of one structure; use simulate() to group them")
    R = len(scenarios)
    sc0 = scenarios[0]
    seeds = [np.random.SeedSequence(sc.seed) for sc in scenarios] if seeds is None else list(seeds)
    scenes = [scene_for(sc) for sc in scenarios]
    scene = scenes[0]
    geometries = [s.geometry for s in scenes]
    geometry = geometries[0]
    same = all(_same_model(s, scene) for s in scenes[1:])
    H, F = geometry.n_hulls, geometry.n_hulls - 1
    matrix = thrust_allocation_matrix(scene.model, geometry.names[0])
    team = build_team(scenarios, geometry, matrix, seeds)
    dt = sc0.control_period
    substeps = sc0.substeps
    n_steps = np.array([sc.n_steps for sc in scenarios])
    n_max = int(n_steps.max())
    est = sc0.estimation
    p = len(team.sensors) if est.enabled else 0
    dtype = record_dtype(H, F, p, geometry.payload)
    metrics = MetricsAccumulator(scenarios, geometry, geometries)
    if log == "memory":
        writer = LogWriter(dtype, R, on_chunk=metrics.update)
    elif log is None:
        writer = LogWriter(dtype, R, keep=False, on_chunk=metrics.update)
    else:
        writer = LogWriter(dtype, R, paths=list(log), on_chunk=metrics.update)
    reference = _Reference(scenarios, dt)
    depth = np.array([-sc.depth.depth for sc in scenarios])[:, None]
    pulse = None
    if sc0.pulse is not None:
        pulse = (np.array([s.pulse.wrench for s in scenarios]), np.array([s.pulse.start for s in scenarios]),
                 np.array([s.pulse.stop for s in scenarios]))
    chi_d = np.array([g.offsets[1:] for g in geometries]) if F else None
    targets = team.targets
    leader_told = est.followers_see == "estimate"
    use_velocity = sc0.leader.derivative == "velocity"
    rows = [0, 1, 5]
    pairs = np.triu_indices(H, 1)
    status = ["completed"] * R
    reasons: list[str | None] = [None] * R
    active = n_steps > 0
    bar = _progress(n_max, sc0, progress, label)
    t_wall = time.perf_counter()
    k = 0
    with Simulation(scene, R, scenes=None if same else scenes, current=np.array([sc.current for sc in scenarios]),
                    nthread=nthread) as sim:
        sim.reset(np.stack([_initial(sc, g) for sc, g in zip(scenarios, geometries)]),
                  depth=np.array([sc.depth.depth for sc in scenarios]))
        if team.kf is not None:
            eta0 = sim.hull_state(geometry.names[0]).eta
            team.kf.reset(np.concatenate([eta0, np.zeros((R, 3))], axis=1))
        u_prev = np.zeros((R, 3))
        try:
            for k in range(n_max):
                t = k * dt
                rec = writer.row  # this period's record of every run, filled in place
                states = sim.hull_states()
                eta, nu = states.eta, states.nu  # (R, H, 3)
                position, euler = states.position, states.euler
                eta_l, nu_l = eta[:, 0], nu[:, 0]
                # what the leader knows of itself: the truth, or the KF estimate
                if team.kf is not None:
                    w, v = team.noise.draw()
                    z = np.concatenate([eta_l, nu_l], axis=1)[:, team.sensors] + v
                    x_hat = team.kf.step(z, u_prev)
                    if team.smoother is not None:
                        x_hat = team.smoother.step(x_hat)
                    rec["measurement"], rec["estimate"] = z, x_hat
                    eta_used, nu_used = x_hat[:, :3], x_hat[:, 3:]
                else:
                    eta_used, nu_used = eta_l, nu_l
                ref, ref_vel = reference.at(k)

                horizontal = np.empty((R, H, 3))
                if pulse is not None:
                    on = (pulse[1] <= t) & (t < pulse[2])
                    horizontal[:, 0] = pulse[0] * on[:, None]
                elif use_velocity:
                    horizontal[:, 0] = team.leader.step(eta_used, ref, nu=nu_used, eta_ref_rate=ref_vel)
                else:
                    horizontal[:, 0] = team.leader.step(eta_used, ref)
                if F:
                    told_eta, told_nu = eta, nu
                    if leader_told:
                        told_eta, told_nu = eta.copy(), nu.copy()
                        told_eta[:, 0], told_nu[:, 0] = eta_used, nu_used
                    horizontal[:, 1:] = team.followers.step(told_eta[:, targets], told_nu[:, targets],
                                                            eta[:, 1:], nu[:, 1:])
                    # eq. (34) from the hull it follows as it truly is: the formation as it physically is
                    rec["follower"]["desired_pose"] = (desired_follower_pose(eta[:, targets], chi_d) if leader_told
                                                       else team.followers.desired_pose)
                    rec["follower"]["desired_velocity"] = team.followers.desired_velocity
                vertical = team.depth.step(position[..., 2], depth, euler[..., 0])
                out = team.allocator.allocate(horizontal, vertical)
                applied = out.wrench_applied
                if pulse is None:
                    team.leader.feedback(applied[:, 0, rows])
                if F:
                    team.followers.feedback(applied[:, 1:, rows])
                team.depth.feedback(applied[..., [2, 3]])
                sim.set_thrust(None, out.forces)
                u_prev = applied[:, 0, rows]
                if team.noise is not None:
                    sim.disturb(geometry.names[0], w, team.mass, dt)

                hull = rec["hull"]
                hull["eta"], hull["nu"], hull["position"], hull["euler"] = eta, nu, position, euler
                hull["tilt"] = states.tilt
                hull["forces_requested"], hull["forces"], hull["saturated"] = (
                    out.forces_requested, out.forces, out.saturated)
                hull["wrench_requested"], hull["wrench_applied"] = out.wrench_requested, applied
                rec["t"], rec["reference"], rec["reference_velocity"] = t, ref, ref_vel
                if F:
                    gaps = sim.hull_clearances()
                    rec["hull_clearance"] = gaps.min(axis=1)
                    rec["hull_separation"] = _least_separation(position, pairs)
                else:
                    rec["hull_clearance"] = rec["hull_separation"] = np.inf
                if geometry.payload:
                    ps = sim.body_state("payload")
                    pl = rec["payload"]
                    pl["position"], pl["euler"], pl["tilt"] = ps.position, ps.euler, ps.tilt
                    pl["velocity"] = sim.payload_velocity()
                    pl["tension"], pl["clearance"] = sim.cable_tensions(), sim.payload_clearances()
                    pl["cable_vector"] = sim.cable_vectors()
                now = active & (k < n_steps)
                writer.commit(now)

                sim.step(substeps, runs=now)
                for r, why in enumerate(sim.divergence(expected_time=np.where(now, (k + 1) * dt, 0.0))):
                    if why is not None and active[r] and now[r]:
                        status[r], reasons[r] = "diverged", why
                        active[r] = False
                if on_step is not None:
                    on_step(sim, k)
                bar.update(1)
                if not active.any():
                    break
        except KeyboardInterrupt:
            for r in range(R):
                if active[r] and k < n_steps[r]:
                    status[r] = "interrupted"
            bar.close()
            raise SimulationInterrupted(_finish(scenarios, geometries, metrics, writer, status, reasons, t_wall,
                                                sim.thrust_limit)) from None
    bar.close()
    return _finish(scenarios, geometries, metrics, writer, status, reasons, t_wall, sim.thrust_limit)


def _finish(scenarios, geometries, metrics, writer, status, reasons, t_wall, limit) -> list[SimResult]:
    wall = time.perf_counter() - t_wall
    logs = writer.close()
    out = []
    for r, sc in enumerate(scenarios):
        m = metrics.result(r, status=status[r], reason=reasons[r], wall_time_s=wall)
        out.append(SimResult(sc, geometries[r], status[r], reasons[r], m, logs[r], wall, limit))
    return out


def _same_model(a: Scene, b: Scene) -> bool:
    """Whether two scenes compile to the same model (then one model serves both)."""
    return (a.geometry.cable_lengths.tolist() == b.geometry.cable_lengths.tolist()
            and a.geometry.padeyes.tolist() == b.geometry.padeyes.tolist()
            and a.payload_params == b.payload_params and a.minerva == b.minerva and a.coriolis == b.coriolis
            and a.geometry.stations.tolist() == b.geometry.stations.tolist())


def _least_separation(position: np.ndarray, pairs) -> np.ndarray:
    """(R,) least centre distance between any two hulls, m."""
    d = position[:, pairs[0]] - position[:, pairs[1]]
    return np.sqrt(np.square(d).sum(axis=-1).min(axis=1))


def simulate(
    scenario: Scenario | Sequence[Scenario],
    *,
    progress: bool = True,
    on_step: Callable[[Simulation, int], None] | None = None,
    log="memory",
    nthread: int = 1,
    seeds=None,
):
    """Run one scenario (a :class:`SimResult`) or several (a list, grouped into batches).

    Parameters
    ----------
    scenario : Scenario or sequence of Scenario
        Single runs; use ``sc.variants()`` for multi-run scenarios.
    progress, on_step, log, nthread, seeds
        As :func:`simulate_batch`; ``on_step`` only with a single scenario.
    """
    single = isinstance(scenario, Scenario)
    runs = [scenario] if single else list(scenario)
    if single:
        logs = log if log is None or isinstance(log, str) else [log]
        return simulate_batch(runs, progress=progress, on_step=on_step, log=logs, nthread=nthread,
                              seeds=seeds)[0]
    if on_step is not None:
        raise ValueError("on_step needs a single scenario")
    groups: dict = {}
    for i, sc in enumerate(runs):
        groups.setdefault(structure_key(sc), []).append(i)
    results: list = [None] * len(runs)
    for idx in groups.values():
        part = simulate_batch([runs[i] for i in idx], progress=progress, nthread=nthread,
                              log=None if log is None else "memory" if log == "memory" else [log[i] for i in idx],
                              seeds=None if seeds is None else [seeds[i] for i in idx])
        for i, res in zip(idx, part):
            results[i] = res
    return results


def run_seeds(sc: Scenario, seeds: Sequence[int], **kwargs) -> list[SimResult]:
    """The same scenario with several seeds, stepped as one batch."""
    return simulate_batch([sc.replace(seed=int(s)) for s in seeds], **kwargs)


def _progress(n: int, sc: Scenario, enabled: bool, label: str = ""):
    from tqdm import tqdm

    text = label or (sc.name + (f" [{sc.label}]" if sc.label else ""))
    # In a log file (no terminal) a bar redrawn ten times a second is noise.
    interval = 0.1 if sys.stderr.isatty() else 10.0
    return tqdm(total=n, desc=f"simulate {text}", unit="step", disable=not enabled, leave=False,
                mininterval=interval)
