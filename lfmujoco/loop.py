"""The closed loop: read, control, apply, step, log, for one run or a batch of runs.

Each control period (0.1 s by default) the loop reads every hull's sensors, forms the
leader's measurement (the true pose and velocity, or, with estimation on, a noisy
measurement through the Kalman filter), runs the leader's and the followers'
controllers and every hull's depth and roll hold, allocates the thrust within the
limits, tells the integrators what the thrusters delivered (anti-windup), applies the
disturbance, and steps the physics. It logs one record per period and feeds the
metrics; then it checks every run for divergence.

Runs that share a structure (:func:`lfmujoco.batching.structure_key`) are stepped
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
import sys
import time
from typing import Callable, Sequence

import numpy as np

from lfmujoco import interrupt
from lfmujoco.batching import group_by_structure, structure_key
from lfmujoco.controllers.formation import desired_pose
from lfmujoco.controllers.trajectory import ReferencePath  # re-exported: its home was here
from lfmujoco.geometry import resolved_initial
from lfmujoco.kinematics import HEAVE_ROLL, SURGE_SWAY_YAW, euler_from_quat, mat_vec, tilt_from_quat
from lfmujoco.logs import LogWriter, record_dtype
from lfmujoco.metrics import MetricsAccumulator
from lfmujoco.result import HullLog, PayloadLog, SimResult  # re-exported: their home was here
from lfmujoco.scenario import Scenario
from lfmujoco.scene import Scene, scene_for
from lfmujoco.sea import Sea, SeaWaves, has_waves
from lfmujoco.sim import Simulation
from lfmujoco.team import build_team
from lfmujoco.thrusters import thrust_allocation_matrix, thruster_ids

__all__ = ["SimResult", "HullLog", "PayloadLog", "simulate", "simulate_batch", "SimulationInterrupted", "run_seeds",
           "ReferencePath"]


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`simulate`: ``results`` holds what every run logged so far,
    marked ``status = "interrupted"``."""

    def __init__(self, results):
        super().__init__("interrupted")
        self.results = results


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


@dataclasses.dataclass
class Requests:
    """What the team's controllers ask for in one control period, and what they saw.

    ``horizontal`` (n_runs, n_hulls, 3) surge N, sway N, yaw N m and ``vertical``
    (n_runs, n_hulls, 2) heave N, roll N m; a policy may overwrite rows of either (an
    agent flying a hull) before :meth:`Episode.apply`.
    """

    horizontal: np.ndarray
    vertical: np.ndarray
    states: object  # lfmujoco.sim.BodyState of every hull, (n_runs, n_hulls, ...)
    leader_eta: np.ndarray  # (n_runs, 3) the leader as it knows itself (truth or KF)
    leader_nu: np.ndarray
    told_eta: np.ndarray  # (n_runs, n_hulls, 3) every hull as its followers know it
    told_nu: np.ndarray
    reference: np.ndarray  # (n_runs, 3)
    reference_velocity: np.ndarray
    # (n_runs, 6) eq. (17)'s w drawn this period, applied by Episode.apply; None without estimation
    disturbance: np.ndarray | None = None
    # (n_runs, n_followers, 3) what each follower knows of the hull it follows and of itself
    target_eta: np.ndarray | None = None
    target_nu: np.ndarray | None = None
    own_eta: np.ndarray | None = None
    own_nu: np.ndarray | None = None


class Episode:
    """A batch of runs in progress, one control period at a time: :meth:`decide`,
    :meth:`apply`, :meth:`advance`. :func:`simulate_batch` loops over it; the
    reinforcement-learning environments (:mod:`lfmujoco.envs`) put a policy between
    :meth:`decide` and :meth:`apply`.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Single runs sharing :func:`lfmujoco.batching.structure_key`.
    seeds : sequence of numpy.random.SeedSequence, optional
        One per run; default ``SeedSequence(scenario.seed)``.
    log : "memory", None, or a sequence of paths
        As :func:`simulate_batch`.
    nthread : int
        Threads stepping the physics.
    """

    def __init__(self, scenarios: Sequence[Scenario], *, seeds=None, log="memory", nthread: int = 1):
        scenarios = list(scenarios)
        scenes = _episode_scenes(scenarios)
        first = scenarios[0]
        geometry = scenes[0].geometry
        # -- what the batch is: fixed for the episode's life
        self.scenarios = scenarios  # the runs, one Scenario each
        self.first_scenario = first  # what every run shares (structure_key) is read from it
        self.n_runs = len(scenarios)
        self.scenes = scenes  # one Scene per run
        self.scene = scenes[0]  # the model every run's physics is built from when they agree
        self.geometries = [s.geometry for s in scenes]  # one TeamGeometry per run
        self.geometry = geometry  # run 0's: names, payload and hull count are the batch's
        self.n_hulls = geometry.n_hulls
        self.n_followers = geometry.n_hulls - 1
        self.matrix = thrust_allocation_matrix(self.scene.model, geometry.names[0])  # T_a (6, 5), eq. (13)
        self.limits = None  # each hull's thruster ranges (lower, upper), (n_hulls, n) N, for library vehicles
        if self.scene.vehicles is not None:  # each hull its own T_a, (n_hulls, 6, n_max), zero-padded
            self.matrix, self.limits = _hull_matrices(self.scene)
        self.period = first.control_period  # s, one control period
        self.substeps = first.substeps  # physics timesteps per control period
        self.n_steps = np.array([sc.n_steps for sc in scenarios])  # (n_runs,) periods each run lasts
        self.reference = ReferencePath(scenarios, self.period)  # the leader's reference of every run
        self.depth = np.array([-sc.depth.depth for sc in scenarios])[:, None]  # (n_runs, 1) m, z set-point
        self.pulse = _pulse(scenarios)  # (wrench (n_runs, 3), start s, stop s) of the open-loop leader's, or None
        # (n_runs, n_followers, 3) each follower's desired formation state chi_d, m, m, rad
        self.chi_d = np.array([geo.offsets[1:] for geo in self.geometries]) if self.n_followers else None
        self.leader_told = first.estimation.followers_see == "estimate"  # followers see the KF's leader
        self.kick = np.array([sc.estimation.pose_disturbance == "kick" for sc in scenarios])  # (n_runs,) w's pose part as a velocity
        self.water = np.array([sc.estimation.pose_disturbance == "water" for sc in scenarios])  # (n_runs,) as the water's
        self.pairs = np.triu_indices(self.n_hulls, 1)  # every pair of hulls, for the least separation
        self.sim = Simulation(self.scene, self.n_runs,
                              scenes=None if all(_same_model(s, self.scene) for s in scenes[1:]) else scenes,
                              current=np.array([sc.current for sc in scenarios]), nthread=nthread)
        self.cable_breaks = _cable_breaks(scenarios, self.geometries)  # (n_runs, n_hulls) s, or None
        # -- what a restart renews
        self.seeds = [np.random.SeedSequence(sc.seed) for sc in scenarios] if seeds is None else list(seeds)
        self.team = build_team(scenarios, geometry, self.matrix, self.seeds, limits=self.limits)  # every controller
        n_sensors = len(self.team.sensors) if first.estimation.enabled else 0
        self.sea = Sea(scenarios, self.seeds) if first.sea is not None else None  # the current as it varies
        # each run's wave field ([sea.waves]), its velocity at the bodies and the surface check; or None
        self.waves = SeaWaves(scenarios, self.seeds, self.geometries) if has_waves(first) else None
        self._dtype = record_dtype(self.n_hulls, self.n_followers, n_sensors, geometry.payload,
                                   knowledge=self.team.knowledge is not None,
                                   sea=self.sea is not None,
                                   n_thrusters=self.matrix.shape[-1],
                                   waves=self.waves is not None)  # one period's record
        self._log = log  # where the records go: "memory", None or one path per run
        self.metrics, self.writer = self._new_log()  # MetricsAccumulator, LogWriter
        self.status = ["completed"] * self.n_runs  # each run's "completed", "diverged" or "interrupted"
        self.reasons: list[str | None] = [None] * self.n_runs  # why each run diverged
        self.active = self.n_steps > 0  # (n_runs,) not diverged (nor of zero length)
        # -- what changes every period
        self.period_index = 0  # control periods stepped since the episode (re)started, every run together
        self.run_start = np.zeros(self.n_runs, int)  # (n_runs,) the period_index each run last started at
        self.u_prev = np.zeros((self.n_runs, 3))  # (n_runs, 3) N, N, N m: the leader's last applied tau, for the KF
        self.t_wall = time.perf_counter()  # s, wall clock at the start, for the metrics' wall time

    def _new_log(self):
        """A fresh (MetricsAccumulator, LogWriter) for every run."""
        dtype, log, n_runs = self._dtype, self._log, self.n_runs
        metrics = MetricsAccumulator(self.scenarios, self.geometry, self.geometries)
        kw = dict(on_chunk=metrics.update, complete=self._complete)
        if log == "memory":
            writer = LogWriter(dtype, n_runs, **kw)
        elif log is None:
            writer = LogWriter(dtype, n_runs, keep=False, **kw)
        else:
            writer = LogWriter(dtype, n_runs, paths=list(log), **kw)
        # every body's quaternion per period of the chunk, for the fields _complete derives
        self._quaternions = np.zeros((n_runs, writer.chunk, self.n_hulls + self.geometry.payload, 4))
        return metrics, writer

    def _complete(self, block: np.ndarray) -> None:
        """Fill the fields of a chunk of records that only the metrics and the log read,
        derived a chunk at a time from what each period logged: every body's Euler angles
        and tilt, the least hull separation, each follower's eq. (34) pose. The same
        element-wise arithmetic as one period at a time, so the same bits."""
        n_hulls = self.n_hulls
        q = self._quaternions[:, : block.shape[1]]
        hull = block["hull"]
        hull["euler"], hull["tilt"] = euler_from_quat(q[:, :, :n_hulls]), tilt_from_quat(q[:, :, :n_hulls])
        if self.geometry.payload:
            pl = block["payload"]
            pl["euler"], pl["tilt"] = euler_from_quat(q[:, :, n_hulls]), tilt_from_quat(q[:, :, n_hulls])
        if self.n_followers:
            eta = hull["eta"]
            block["hull_separation"] = _least_separation(hull["position"], self.pairs)
            # eq. (34) from the hull it follows as it truly is: the formation as it physically is
            block["follower"]["desired_pose"] = desired_pose(eta[:, :, self.team.targets], self.chi_d[:, None])

    def __enter__(self) -> "Episode":
        self.sim.__enter__()
        self.reset()
        return self

    def restart(self, seeds=None) -> None:
        """Start every run over, with fresh controllers, metrics and log (and new
        ``seeds``, one SeedSequence per run, if given): a new episode on the same scene."""
        if seeds is not None:
            self.seeds = list(seeds)
        self.team = build_team(self.scenarios, self.geometry, self.matrix, self.seeds, limits=self.limits)
        if self.sea is not None:
            self.sea = Sea(self.scenarios, self.seeds)
        if self.waves is not None:
            self.waves = SeaWaves(self.scenarios, self.seeds, self.geometries)
        self.metrics, self.writer = self._new_log()
        self.status = ["completed"] * self.n_runs
        self.reasons = [None] * self.n_runs
        self.active = self.n_steps > 0
        self.reset()

    def __exit__(self, *exc):
        self.sim.__exit__(*exc)
        return None

    @property
    def steps(self) -> np.ndarray:
        """(n_runs,) each run's own period count since its start."""
        return self.period_index - self.run_start

    @property
    def running(self) -> np.ndarray:
        """(n_runs,) the runs still going at this period."""
        return self.active & (self.steps < self.n_steps)

    def _place_at_start(self, runs=None) -> np.ndarray:
        """Put every run (or the runs of the mask ``runs``) at its start: the team in
        formation (or at the origin), at rest. Returns every run's leader state for the
        KF to start from, (n_runs, 6): its pose and zero velocity."""
        poses = np.stack([_initial(sc, geo) for sc, geo in zip(self.scenarios, self.geometries)])
        self.sim.reset(poses, depth=np.array([sc.depth.depth for sc in self.scenarios]), runs=runs)
        eta0 = self.sim.hull_state(self.geometry.names[0]).eta
        return np.concatenate([eta0, np.zeros((self.n_runs, 3))], axis=1)

    def reset(self) -> None:
        """Every run at its start: the team in formation (or at the origin), at rest."""
        x0 = self._place_at_start()
        if self.team.knowledge is not None:
            start = self.sim.hull_states()
            self.team.knowledge.reset(np.ones(self.n_runs, bool), start.eta, start.nu)
        if self.team.kf is not None:
            self.team.kf.reset(x0)
        self.u_prev = np.zeros((self.n_runs, 3))
        if self.sea is not None:
            self.sea.reset()
        self.period_index = 0
        self.run_start[:] = 0
        self.t_wall = time.perf_counter()
        if self.waves is not None:
            self.waves.reset()
            self.waves.install(self.sim)
            self._surface_stops(self.active)  # a run that starts at the surface never steps

    def reset_runs(self, rows, seeds=None) -> None:
        """Restart the runs of the mask ``rows`` from their start, the others going on
        (a vector environment's autoreset). ``seeds``: new seed sequences, one per run."""
        rows = np.asarray(rows, bool)
        if not rows.any():
            return
        team = self.team
        if team.smoother is not None:
            raise ValueError("estimation.moving_average cannot restart single runs of a batch; set it to 0")
        x0 = self._place_at_start(rows)
        if team.knowledge is not None:
            start = self.sim.hull_states()
            team.knowledge.reset(rows, start.eta, start.nu, seeds=seeds)
        team.leader.reset_rows(rows)
        if team.followers is not None:
            team.followers.reset_rows(rows)
        team.depth.reset_rows(rows)
        if team.kf is not None:
            team.kf.reset_rows(rows, x0)
        if team.noise is not None and seeds is not None:
            team.noise.reseed(rows, [np.random.default_rng(s) if s is not None else None for s in seeds])
        if self.sea is not None:
            self.sea.reset(rows, seeds)
        self.u_prev[rows] = 0.0
        self.run_start[rows] = self.period_index
        self.active[rows] = self.n_steps[rows] > 0
        for r in np.flatnonzero(rows):
            self.status[r], self.reasons[r] = "completed", None
        if self.waves is not None:
            self.waves.reset(rows, seeds)
            self.waves.install(self.sim)
            self._surface_stops(rows & self.active)  # a run that starts at the surface never steps

    def decide(self) -> Requests:
        """Read every hull, estimate the leader, and run every controller for this period."""
        team, sim = self.team, self.sim
        ks = self.steps
        same = bool((ks == ks[0]).all())
        t = ks * self.period
        states = sim.hull_states()
        eta, nu = states.eta, states.nu  # (n_runs, n_hulls, 3)
        eta_l, nu_l = eta[:, 0], nu[:, 0]
        rec = self.writer.row  # this period's record of every run, filled in place
        # what the leader knows of itself: the truth, or the KF estimate
        w = None  # eq. (17)'s process disturbance, drawn with the measurement noise
        if team.kf is not None:
            w, v = team.noise.draw()
            z = np.concatenate([eta_l, nu_l], axis=1)[:, team.sensors] + v
            x_hat = team.kf.step(z, self.u_prev)
            if team.smoother is not None:
                x_hat = team.smoother.step(x_hat)
            rec["measurement"], rec["estimate"] = z, x_hat
            eta_used, nu_used = x_hat[:, :3], x_hat[:, 3:]
        else:
            eta_used, nu_used = eta_l, nu_l
        ref, ref_vel = self.reference.at(int(ks[0])) if same else self.reference.at_each(ks)
        horizontal = np.empty((self.n_runs, self.n_hulls, 3))
        if self.pulse is not None:
            wrench, start, stop = self.pulse
            on = (start <= t) & (t < stop)
            horizontal[:, 0] = wrench * on[:, None]
        else:  # the leader's controller (lfmujoco.controllers.protocol)
            horizontal[:, 0] = team.leader.step(eta_used, ref, nu=nu_used, eta_ref_rate=ref_vel, t=t)
        told_eta, told_nu = eta, nu
        if self.leader_told:
            told_eta, told_nu = eta.copy(), nu.copy()
            told_eta[:, 0], told_nu[:, 0] = eta_used, nu_used
        target_eta = target_nu = own_eta = own_nu = None
        if self.n_followers:
            targets = team.targets
            target_eta, target_nu, own_eta, own_nu = told_eta[:, targets], told_nu[:, targets], eta[:, 1:], nu[:, 1:]
            if team.knowledge is not None:  # through the link and each follower's own navigation
                known = team.knowledge.step(t, eta, nu, states.position, eta_used, nu_used)
                target_eta, target_nu, own_eta, own_nu = known.target_eta, known.target_nu, known.own_eta, known.own_nu
                _record_knowledge(rec["follower"], known)
            horizontal[:, 1:] = team.followers.step(target_eta, target_nu, own_eta, own_nu, t=t)
            rec["follower"]["desired_velocity"] = team.followers.desired_velocity  # desired_pose: _complete
        vertical = team.depth.step(states.position[..., 2], self.depth, states.roll,
                                   states.euler[..., 1] if team.depth.pitch else None)  # pitch: its layout's
        return Requests(horizontal, vertical, states, eta_used, nu_used, told_eta, told_nu, ref, ref_vel, w,
                        target_eta, target_nu, own_eta, own_nu)

    def apply(self, req: Requests, forces=None) -> object:
        """Allocate ``req`` within the thrust limits, tell the integrators what was
        delivered, apply the thrust and the disturbance, and log the period.

        ``forces`` (n_runs, n_hulls, 5), where not NaN, replaces the allocated forces
        of those thrusters (an agent flying its thrusters directly). Returns the allocation.
        """
        team, sim = self.team, self.sim
        if self.sea is not None:
            self._sea_step(req)
        if self.waves is not None:
            self._wave_record(req)
        response = team.allocator.response  # None: ideal thrusters, the force is the command
        if response is None:
            out = team.allocator.allocate(req.horizontal, req.vertical)
        else:  # plan within what each thruster can deliver by the period's end (controllers/allocation.py)
            faults, t = team.allocator.faults, self.steps * self.period
            f0 = sim.thruster_forces()
            lower, upper = response.reachable(f0, self.period)
            if faults is not None:  # the known faults narrow it
                lower, upper = faults.known_bounds(lower, upper, t)
            out = team.allocator.allocate(req.horizontal, req.vertical, lower=lower, upper=upper)
        if forces is not None:
            given = np.isfinite(forces)
            f = np.where(given, forces, out.forces)
            out = type(out)(out.forces_requested, f, out.saturated, out.wrench_requested, self.matrix_apply(f))
        command = out.forces
        if response is not None:  # the command that reaches the plan, and what it delivers (dead band included)
            command = response.command_for(out.forces if faults is None else faults.target(out.forces, t), f0,
                                           self.period)
            if faults is not None:  # what the failed thrusters make of it, in the physics
                command = faults.effective(command, t)
                sim.hold_thrusters(*faults.held(t))
                f0 = sim.thruster_forces()
            delivered = response.delivered(command, f0, self.period)
            out = type(out)(out.forces_requested, delivered, out.saturated, out.wrench_requested,
                            self.matrix_apply(delivered))
        applied = out.wrench_applied  # the anti-windup and the filters see the delivered wrench
        if self.pulse is None:
            team.leader.feedback(applied[:, 0, SURGE_SWAY_YAW])
        if self.n_followers:
            team.followers.feedback(applied[:, 1:, SURGE_SWAY_YAW])
        team.depth.feedback(applied[..., HEAVE_ROLL] if not team.depth.pitch else applied[..., 2:5])
        if team.knowledge is not None:
            team.knowledge.applied(applied[:, 1:, SURGE_SWAY_YAW])
        sim.set_thrust(None, command)
        self.u_prev = applied[:, 0, SURGE_SWAY_YAW]
        if team.noise is not None:
            sim.disturb(self.geometry.names[0], req.disturbance, team.mass, self.period, kick=self.kick,
                        water=self.water)
        self._record(req, out)
        return out

    def _sea_step(self, req: Requests) -> None:
        """This period's sea current (lfmujoco.sea) into the physics and the record: the
        Gauss-Markov step of the running runs, and with a depth profile the current at each
        hydrodynamic body's height."""
        sea, sim = self.sea, self.sim
        current = sea.step(self.running)
        per_body = sea.at(sim.hydro_body_heights()) if sea.profiled else None
        sim.set_current(current, per_body)
        self.writer.row["current"] = sea.at(req.states.position[..., 2])

    def _body_poses(self, states=None) -> tuple[np.ndarray, np.ndarray]:
        """(position (n_runs, n_bodies, 3), quaternion (n_runs, n_bodies, 4)) of every
        hydrodynamic body now, the hulls (or ``states``' hulls) then the payload."""
        states = self.sim.hull_states() if states is None else states
        if not self.geometry.payload:
            return states.position, states.quaternion
        ps = self.sim.body_state("payload")
        return (np.concatenate([states.position, ps.position[:, None]], axis=1),
                np.concatenate([states.quaternion, ps.quaternion[:, None]], axis=1))

    def _wave_record(self, req: Requests) -> None:
        """The waves' orbital velocity at every body and the elevation at the origin, at the
        period's start, into the record (lfmujoco.sea.SeaWaves)."""
        t, now = self.steps * self.period, self.running  # a stopped run's bodies may be above the surface
        position, _ = self._body_poses(req.states)
        rec = self.writer.row
        rec["wave_velocity"] = self.waves.velocity(position, t, now)
        rec["wave_elevation"] = self.waves.elevation((0.0, 0.0), t, now)

    def _surface_stops(self, rows) -> list[int]:
        """Stop the runs of the mask ``rows`` whose hull or payload reaches the still surface
        ([sea.waves]), as a divergence stops a run; return them."""
        stopped = []
        for r, why in enumerate(self.waves.breaches(*self._body_poses())):
            if why is not None and self.active[r] and rows[r]:
                self.status[r], self.reasons[r] = "diverged", why
                self.active[r] = False
                stopped.append(r)
        return stopped

    def _record(self, req: Requests, out) -> None:
        """This period's record of every run: the hulls, their thrust, the payload; committed."""
        sim, applied = self.sim, out.wrench_applied
        rec = self.writer.row
        states = req.states
        hull = rec["hull"]
        hull["eta"], hull["nu"], hull["position"] = states.eta, states.nu, states.position  # euler, tilt: _complete
        quaternions = self._quaternions[:, self.writer.index]
        quaternions[:, : self.n_hulls] = states.quaternion
        hull["forces_requested"], hull["forces"], hull["saturated"] = out.forces_requested, out.forces, out.saturated
        hull["wrench_requested"], hull["wrench_applied"] = out.wrench_requested, applied
        rec["t"], rec["reference"], rec["reference_velocity"] = self.steps * self.period, req.reference, req.reference_velocity
        if self.n_followers:
            rec["hull_clearance"] = sim.hull_clearances().min(axis=1)  # hull_separation: _complete
        else:
            rec["hull_clearance"] = rec["hull_separation"] = np.inf
        if self.geometry.payload:
            ps = sim.body_state("payload")
            pl = rec["payload"]
            pl["position"], quaternions[:, self.n_hulls] = ps.position, ps.quaternion  # euler, tilt: _complete
            pl["velocity"] = sim.payload_velocity()
            pl["tension"], pl["clearance"] = sim.cable_tensions(), sim.payload_clearances()
            pl["cable_vector"] = sim.cable_vectors()
            rope = sim.rope  # over the substeps since the record before
            pl["tension_peak"], pl["tension_low"], pl["slack_steps"] = rope.peak, rope.low, rope.slack_steps
            pl["slack_run"], pl["snaps"] = rope.slack_run, rope.snaps
        self.writer.commit(self.running)

    def matrix_apply(self, forces: np.ndarray) -> np.ndarray:
        """T_a f for (..., 5) forces: the wrench they give, (..., 6)."""
        return mat_vec(self.matrix, forces)

    def advance(self) -> list[int]:
        """Step the physics of the running runs one period; return the runs that diverged."""
        now = self.running
        if self.cable_breaks is not None:  # [[cable_faults]]: from the period at or after the break on
            self.sim.break_cables(self.cable_breaks <= (self.steps * self.period)[:, None] + 1e-9)
        self.sim.step(self.substeps, runs=now)
        diverged = []
        for r, why in enumerate(self.sim.divergence(expected_time=np.where(now, (self.steps + 1) * self.period, 0.0))):
            if why is not None and self.active[r] and now[r]:
                self.status[r], self.reasons[r] = "diverged", why
                self.active[r] = False
                diverged.append(r)
        if self.waves is not None:
            diverged += self._surface_stops(now)
        self.period_index += 1
        return diverged

    @property
    def done(self) -> bool:
        return not self.running.any()

    def finish(self, *, interrupted: bool = False) -> list[SimResult]:
        """Close the logs and return one :class:`SimResult` per run."""
        if interrupted:
            for r in range(self.n_runs):
                if self.active[r] and self.steps[r] < self.n_steps[r]:
                    self.status[r] = "interrupted"
        return _finish(self.scenarios, self.geometries, self.metrics, self.writer, self.status, self.reasons,
                       self.t_wall, self.sim.thrust_limit)


def _episode_scenes(scenarios) -> list:
    """One Scene per run of an Episode, checked to be of one structure; runs that differ only
    in their seed share one Scene (the simulation copies its model)."""
    if not scenarios:
        raise ValueError("scenarios must hold at least one scenario")
    for sc in scenarios:
        if sc.variant:
            raise ValueError(f"scenario {sc.name!r} has variants; simulate each of sc.variants()")
    if len({structure_key(sc) for sc in scenarios}) > 1:
        raise ValueError("an Episode needs runs of one structure; use simulate() to group them")
    scenes, made = [], {}
    for sc in scenarios:
        key = sc.replace(seed=0)
        if key not in made:
            made[key] = scene_for(sc)
        scenes.append(made[key])
    return scenes


def _pulse(scenarios):
    """(wrench (n_runs, 3), start s, stop s) of the open-loop leader's pulse, or None."""
    if scenarios[0].pulse is None:
        return None
    return (np.array([s.pulse.wrench for s in scenarios]), np.array([s.pulse.start for s in scenarios]),
            np.array([s.pulse.stop for s in scenarios]))


def _cable_breaks(scenarios, geometries):
    """When each run's cables break (s, inf: never), (n_runs, n_hulls); None without a break."""
    if not any(sc.cable_faults for sc in scenarios):
        return None
    out = np.full((len(scenarios), geometries[0].n_hulls), np.inf)
    for r, (sc, g) in enumerate(zip(scenarios, geometries)):
        for f in sc.cable_faults:
            out[r, g.names.index(f.hull)] = f.start_s
    return out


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
        Single runs (no ``[[variant]]``), sharing :func:`lfmujoco.batching.structure_key`.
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
    ep = Episode(scenarios, seeds=seeds, log=log, nthread=nthread)
    bar = _progress(int(ep.n_steps.max()), ep.first_scenario, progress, label)
    with ep:
        try:
            while not ep.done:
                ep.apply(ep.decide())
                k = ep.period_index
                ep.advance()
                if on_step is not None:
                    on_step(ep.sim, k)
                bar.update(1)
                interrupt.check()  # a Ctrl-C under the CLI's handler stops here, at a period's end
        except KeyboardInterrupt:
            bar.close()
            raise SimulationInterrupted(ep.finish(interrupted=True)) from None
    bar.close()
    return ep.finish()


def _finish(scenarios, geometries, metrics, writer, status, reasons, t_wall, limit) -> list[SimResult]:
    wall = time.perf_counter() - t_wall
    logs = writer.close()
    out = []
    for r, sc in enumerate(scenarios):
        m = metrics.result(r, status=status[r], reason=reasons[r], wall_time_s=wall)
        out.append(SimResult(sc, geometries[r], status[r], reasons[r], m, logs[r], wall, limit))
    return out


def _hull_matrices(scene: Scene) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Every hull's T_a, (n_hulls, 6, n_max), and its thrusters' ranges (lower, upper),
    (n_hulls, n_max) N, from the compiled model; a hull with fewer thrusters is padded with
    zero columns and zero ranges."""
    model = scene.model
    act = thruster_ids(model, scene.hulls)[0]
    n = act.shape[1]
    mats = np.zeros((len(scene.hulls), 6, n))
    lower, upper = np.zeros((len(scene.hulls), n)), np.zeros((len(scene.hulls), n))
    for i, hull in enumerate(scene.hulls):
        t = thrust_allocation_matrix(model, hull)
        mats[i, :, : t.shape[1]] = t
        valid = act[i] >= 0
        lower[i, valid], upper[i, valid] = model.actuator_ctrlrange[act[i, valid]].T
    return mats, (lower, upper)


def _same_model(a: Scene, b: Scene) -> bool:
    """Whether two scenes are the same model and geometry (then one model serves both)."""
    if a is b:
        return True
    ga, gb = a.geometry, b.geometry
    return (all(np.array_equal(getattr(ga, f), getattr(gb, f)) for f in
                ("stations", "padeyes", "cable_lengths", "payload_centre", "design_angles", "targets"))
            and ga.drop == gb.drop and a.payload_params == b.payload_params and a.minerva == b.minerva
            and a.coriolis == b.coriolis and a.hull_contacts == b.hull_contacts and a.vehicles == b.vehicles
            and a.cable == b.cable)  # the rope is in the model: its limits' solref (lfmujoco.scene._rope_limits)


def _record_knowledge(fol: np.ndarray, known) -> None:
    """Log what the followers knew this period (lfmujoco.knowledge) into their records."""
    fol["target_estimate"] = np.concatenate([known.target_eta, known.target_nu], axis=-1)
    fol["own_estimate"] = np.concatenate([known.own_eta, known.own_nu], axis=-1)
    fol["age_s"] = known.age_s
    if known.link is None:  # the ideal link: a message every period, heard at once
        fol["sent"], fol["lost"], fol["delivered"] = True, False, 1
    else:
        fol["sent"], fol["lost"] = known.link.sent, known.link.lost
        fol["delivered"] = [[len(m) for m in run] for run in known.link.messages]


def _least_separation(position: np.ndarray, pairs) -> np.ndarray:
    """(n_runs, ...) least centre distance between any two hulls, m, of positions (n_runs, ..., n_hulls, 3)."""
    d = position[..., pairs[0], :] - position[..., pairs[1], :]
    return np.sqrt(np.square(d).sum(axis=-1).min(axis=-1))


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
    if single:  # None, "memory", or one path (a str or a Path)
        logs = log if log is None or log == "memory" else [log]
        return simulate_batch(runs, progress=progress, on_step=on_step, log=logs, nthread=nthread,
                              seeds=seeds)[0]
    if on_step is not None:
        raise ValueError("on_step needs a single scenario")
    results: list = [None] * len(runs)
    for idx in group_by_structure(runs):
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
    from tqdm import tqdm  # only when a bar is made: the library's import stays light for the envs and the tests

    text = label or (sc.name + (f" [{sc.label}]" if sc.label else ""))
    # In a log file (no terminal) a bar redrawn ten times a second is noise.
    interval = 0.1 if sys.stderr.isatty() else 10.0
    return tqdm(total=n, desc=f"simulate {text}", unit="step", disable=not enabled, leave=False,
                mininterval=interval)
