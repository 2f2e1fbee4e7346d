"""The physics: many runs of one scene, stepped together by ``mujoco.batch``, and every
query about their state.

A :class:`Simulation` holds ``n_runs`` simulations of one scene layout (one run is a
batch of one: the same code path). As dm_control's ``suite/swimmer.py`` keeps its
physics queries on ``Physics``, everything the loop and the metrics ask of the
physics lives here: hull and payload states, cable tensions and geometry,
clearances, the disturbance write, and whether a run has diverged. Arrays lead with
the run axis, ``(n_runs, ...)``, then the hull axis where there is one.

Stepping goes through ``mujoco.batch.Batch`` (bit-identical at any thread count)
with the hydrodynamics as a C callback, so no Python runs inside a physics step.
After each :meth:`step`, a forward pass makes every reading describe the state at
:attr:`time` (not one substep old).

Example
-------
>>> from lfmujoco.scene import build_scene
>>> from lfmujoco.sim import Simulation
>>> with Simulation(build_scene(2, payload=True)) as sim:
...     sim.reset({"leader": (0.0, 0.0, 0.0), "follower": (-4.24, 0.0, 0.0)})
...     sim.apply_thrust({"leader": [0, 0, 0, 50, 50]}, duration=5.0)
...     state = sim.hull_state("leader")
...     tensions = sim.cable_tensions()
>>> state.nu.shape, bool(state.nu[0, 0] > 0)     # (n_runs, 3): the leader moves forward
((1, 3), True)
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import math
import numbers
from typing import Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from lfmujoco import kinematics, validation
from lfmujoco._mujoco import mujoco
from lfmujoco.cables import scene_static_hang
from lfmujoco.hydro import Hydrodynamics, check_model, engine, hydro_bodies, python_installed
from lfmujoco.scene import (CURRENT_MAGIC, DISTANCE_CUTOFF, WAVE_COLUMNS, WAVE_HEADER, WAVE_MAGIC, Scene,
                            current_userdata_size, wave_components_of, wave_userdata_offset)
from lfmujoco.thrusters import thruster_ids

__all__ = ["BodyState", "RopeSamples", "Simulation", "DIVERGENCE_SPEED"]

#: A hull or payload faster than this (m/s) has diverged: Minerva flies below 2 m/s.
DIVERGENCE_SPEED = 50.0
#: Below this in every component (m/s), a velocity is surely below DIVERGENCE_SPEED.
_SURELY_SLOW = DIVERGENCE_SPEED / np.sqrt(3.0) * (1.0 - 1e-9)
_BAD_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "bad qpos",
    mujoco.mjtWarning.mjWARN_BADQVEL: "bad qvel",
    mujoco.mjtWarning.mjWARN_BADQACC: "bad qacc",
    mujoco.mjtWarning.mjWARN_BADCTRL: "bad ctrl",
}
_ACC = mujoco.mjtStage.mjSTAGE_ACC


@dataclasses.dataclass(frozen=True)
class BodyState:
    """Pose and body-frame velocity of one body in every run, from its sensors.

    Arrays lead with the run axis (and the hull axis, for :meth:`Simulation.hull_states`).
    The derived quantities are computed once, on first use: treat them as read-only.
    """

    position: np.ndarray  # (..., 3) m, world
    quaternion: np.ndarray  # (..., 4) w x y z
    linear_velocity: np.ndarray  # (..., 3) m/s, body frame
    angular_velocity: np.ndarray  # (..., 3) rad/s, body frame

    @functools.cached_property
    def euler(self) -> np.ndarray:
        """Roll, pitch, yaw, rad."""
        return kinematics.euler_from_quat(self.quaternion)

    @functools.cached_property
    def roll(self) -> np.ndarray:
        """Roll, rad: ``euler[..., 0]``, without the pitch and yaw."""
        if "euler" in self.__dict__:
            return self.euler[..., 0]
        return kinematics.roll_from_quat(self.quaternion)

    @functools.cached_property
    def eta(self) -> np.ndarray:
        """Planar pose (x, y, psi) of eq. (4)."""
        return np.concatenate([self.position[..., :2], kinematics.yaw_from_quat(self.quaternion)[..., None]], -1)

    @functools.cached_property
    def nu(self) -> np.ndarray:
        """Planar body velocity (u, v, r) of eq. (4)."""
        return np.concatenate([self.linear_velocity[..., :2], self.angular_velocity[..., 2:3]], -1)

    @functools.cached_property
    def tilt(self) -> np.ndarray:
        """Angle between the body's z-axis and the world's up, rad."""
        return kinematics.tilt_from_quat(self.quaternion)


#: m: a broken cable's length limit, beyond any reach
_BROKEN_LENGTH = 1e6


@dataclasses.dataclass
class RopeSamples:
    """Every cable over the substeps of the last :meth:`Simulation.step`, (n_runs, n_hulls) each."""

    peak: np.ndarray  # N, the greatest tension
    low: np.ndarray  # N, the least tension
    slack_steps: np.ndarray  # substeps with no tension
    slack_run: np.ndarray  # the longest slack spell reached, in substeps (spells run on across steps)
    snaps: np.ndarray  # slack-to-taut turns faster than the rope's snap rate


def _jump(q: np.ndarray, w: np.ndarray, dt: float) -> None:
    """Displace free-joint poses ``q`` (n, 7), in place, by ``w[:, :3] dt``: x, y and a
    turn about the world's z."""
    q[:, :2] += w[:, :2] * dt
    half = w[:, 2] * dt / 2
    c, s = np.cos(half), np.sin(half)
    qw, qx, qy, qz = q[:, 3].copy(), q[:, 4].copy(), q[:, 5].copy(), q[:, 6].copy()
    # (c, 0, 0, s) (qw, qx, qy, qz): the turn about the world's z, premultiplied
    q[:, 3], q[:, 4], q[:, 5], q[:, 6] = c * qw - s * qz, c * qx - s * qy, c * qy + s * qx, c * qz + s * qw


class Simulation(contextlib.AbstractContextManager):
    """``n_runs`` simulations of one scene layout; the hydrodynamics are installed inside ``with``.

    Parameters
    ----------
    scene : lfmujoco.scene.Scene
        The scene (its layout: hulls, payload, sensors).
    n_runs : int
        Number of runs, >= 1.
    scenes : sequence of Scene, optional
        One per run, of ``scene``'s layout but other parameters (payload weight,
        cable lengths, ...). Default: every run on ``scene``.
    current : array_like, shape (3,) or (n_runs, 3)
        Sea current, world frame, m/s, per run (``opt.wind`` of its model).
    nthread : int
        Threads that step the runs, >= 1.
    """

    def __init__(self, scene: Scene, n_runs: int = 1, *, scenes=None, current=(0.0, 0.0, 0.0), nthread: int = 1):
        self.scene = scene
        self.model = scene.model
        check_model(self.model)
        self.n_runs = validation.integer(n_runs, "n_runs", minimum=1)
        nthread = validation.integer(nthread, "nthread", minimum=1)
        cur = validation.array(current, "current")
        if cur.shape not in ((3,), (self.n_runs, 3)):
            raise ValueError(f"current must have shape (3,) or (n_runs, 3) = ({self.n_runs}, 3), got {cur.shape}")
        cur = np.broadcast_to(cur, (self.n_runs, 3))
        self._build_batch(scene, scenes, cur, nthread)
        self._current = cur.copy()
        self._kick_prev: dict[str, np.ndarray] = {}  # hull -> (n_runs, 3) the last pose disturbance kicked in
        self._per_body = None  # (n_runs, n_hydro, 3) the last per-body currents set_current wrote, or None
        self._raised: dict[int, str] = {}  # run -> the MuJoCo error a step raised in it since its reset
        self._data_cache = None  # the MjData that data() copies a run into, made on its first call
        m = self.model
        b = self.batch
        self._qpos, self._qvel = b.bind("qpos"), b.bind("qvel")
        self._ctrl, self._xfrc = b.bind("ctrl"), b.bind("xfrc_applied")
        self._warm, self._time = b.bind("qacc_warmstart"), b.bind("time")
        self._sensordata, self._site_xpos = b.bind("sensordata"), b.bind("site_xpos")
        self._qacc = b.bind("qacc")
        self.hulls = scene.hulls
        bodies = {h: f"{h}/hull" for h in scene.hulls}
        if scene.payload:
            bodies["payload"] = "payload/container"
        self._body_id = {name: m.body(body).id for name, body in bodies.items()}
        self._free = {}
        for name, body in bodies.items():
            j = m.body_jntadr[m.body_rootid[m.body(body).id]]  # the free joint at the root
            self._free[name] = (int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]))
        self._index_sensors(scene)
        self._index_thrusters(scene)
        self.thrust_limit = float(scene.minerva.thrust_limit)
        self._hydro = Hydrodynamics()
        self._warnings_seen = np.zeros((self.n_runs, len(_BAD_WARNINGS)), dtype=np.int64)
        self._fresh = np.zeros(self.n_runs, bool)
        clear = [i for i in range(m.nsensor) if m.sensor(i).name.startswith("clearance_")]
        period, phase = (m.sensor_interval[clear[0]] if clear else (0.0, 0.0))
        self._first_clearance = float(period + phase) if period > 0 else 0.0
        self._lin_dofs = np.array([dof + np.arange(3) for _, dof in self._free.values()])  # (n_bodies, 3)
        self._warnings = self.batch.warning
        self._warning_idx = np.array([int(k) for k in _BAD_WARNINGS])
        self._hydro_ids = hydro_bodies(m)  # the bodies the hydrodynamics act on, in id order
        self._hydro_z = m.jnt_qposadr[m.body_jntadr[m.body_rootid[self._hydro_ids]]] + 2  # their free joints' z
        self._userdata = b.bind("userdata") if m.nuserdata else None
        if scene.payload:
            self._init_ropes()

    def _index_thrusters(self, scene: Scene) -> None:
        """The thrusters' actuators of every hull, their ranges for library vehicles, and where
        their lagged forces are read (the actuators' filter states)."""
        m, b = self.model, self.batch
        self._act = thruster_ids(m, scene.hulls)[0]  # (n_hulls, 5) the thrusters' actuators
        self._act_shape = (self.n_runs,) + self._act.shape  # of every thruster's force
        self.n_thrusters = self._act.shape[1]  # per hull: 5 for Minerva; the most any hull has in a mixed team
        self._valid = None  # (n_hulls, n) which entries are thrusters, where hulls have different counts
        self._ranges = None  # (n_hulls, n, 2) each thruster's ctrlrange, N, for library vehicles
        if scene.vehicles is not None:
            self._valid = self._act >= 0
            self._ranges = np.zeros(self._act.shape + (2,))
            self._ranges[self._valid] = m.actuator_ctrlrange[self._act[self._valid]]
            self._act = np.where(self._valid, self._act, self._act.max())  # padding reads a real one, masked
        # where a thruster lags (dyntype filterexact), its force is its filter state times the unit gain
        self._lagged = m.na > 0 and bool(np.all(m.actuator_dyntype[self._act] == mujoco.mjtDyn.mjDYN_FILTEREXACT))
        self._actstate = b.bind("act") if self._lagged else None
        self._act_adr = m.actuator_actadr[self._act] if self._lagged else None  # (n_hulls, 5) into act

    def _build_batch(self, scene: Scene, scenes, cur: np.ndarray, nthread: int) -> None:
        """``self.batch`` of n_runs copies of the model (or one model per run of
        ``scenes``), each with its run's current ``cur`` (n_runs, 3) m/s as opt.wind."""
        if engine() == "c" and not python_installed():
            self.batch = mujoco.batch.Batch(self.model, self.n_runs, nthread, persistent=True)
        else:  # MuJoCo's batch takes C callbacks only: the Python hydrodynamics step run by run
            self.batch = SerialBatch(self.model, self.n_runs)
        if scenes is not None:
            scenes = list(scenes)
            if len(scenes) != self.n_runs:
                raise ValueError(f"scenes must hold one Scene per run ({self.n_runs}), got {len(scenes)}")
            models = []
            for s, c in zip(scenes, cur):
                m = copy.copy(s.model)
                m.opt.wind[:] = c
                models.append(m)
            self._models = models
            self._scenes = scenes
            self.batch.set_models(models)
        else:
            self._models = None
            self._scenes = [scene] * self.n_runs
            self._wind = self.batch.expand("opt.wind")  # (n_runs, 3), kept for set_current
            self._wind[:] = cur

    def _init_ropes(self) -> None:
        """Each run's rope stiffness and snap rate, and the per-substep record of the last step."""
        n, H = self.n_runs, len(self.hulls)
        # (n, H) N/m: the small-load stiffness, the one a slack cable turning taut meets (its snap rate)
        self._rope_k = np.array([s.cable.axial_stiffness(s.geometry.cable_lengths) for s in self._scenes])
        self._snap_rate = np.array([s.cable.snap_rate_N_per_s for s in self._scenes])  # (n,) N/s
        self._tendon_ids = np.array([self.model.tendon(f"cable_{h}").id for h in self.hulls])
        # a soft element's second limits (lfmujoco.scene._rope_limits), or None
        self._stop_ids = (np.array([self.model.tendon(f"cable_{h}_stop").id for h in self.hulls])
                          if self._stop_idx is not None else None)
        self.rope = RopeSamples(np.zeros((n, H)), np.zeros((n, H)), np.zeros((n, H), int),
                                np.zeros((n, H), int), np.zeros((n, H), int))
        self._slack_run = np.zeros((n, H), int)  # substeps each cable has been slack, so far
        self._was_slack = np.zeros((n, H), bool)  # at the last substep sampled
        self._broken = np.zeros((n, H), bool)  # cables that broke (break_cables)

    def _index_sensors(self, scene: Scene) -> None:
        """Where each named sensor's reading and each cable site sit, read by name once."""
        m = self.model
        self._sensor = {m.sensor(i).name: (int(m.sensor_adr[i]), int(m.sensor_dim[i])) for i in range(m.nsensor)}
        self._stop_idx = None  # a soft element's second limits' tension sensors (n_hulls,), or None: none
        kinds = ("position", "orientation", "linear_velocity", "angular_velocity")
        self._state_idx = np.array([np.concatenate([np.arange(*self._span(f"{h}/{k}")) for k in kinds])
                                    for h in scene.hulls])  # (n_hulls, 13)
        if scene.payload:
            self._payload_idx = np.concatenate([np.arange(*self._span(f"payload/{k}")) for k in kinds])
            self._tension_idx = np.array([self._sensor[f"cable_{h}_tension"][0] for h in scene.hulls])
            # with a soft element, each cable's second limit: its tension is the sum of the two sensors
            stop = [self._sensor.get(f"cable_{h}_stop_tension") for h in scene.hulls]
            self._stop_idx = None if stop[0] is None else np.array([a for a, _ in stop])
            self._clear_idx = np.array([self._sensor[f"clearance_payload_{h}"][0] for h in scene.hulls])
            self._hull_sites = np.array([m.site(f"{h}/cable").id for h in scene.hulls])
            self._padeyes = np.array([m.site(f"payload/padeye{i}").id for i in range(len(scene.hulls))])
        pairs = [(a, b) for i, a in enumerate(scene.hulls) for b in scene.hulls[i + 1:]]
        self.hull_pairs = tuple(pairs)
        self._pair_idx = np.array([self._sensor[f"clearance_{a}_{b}"][0] for a, b in pairs], dtype=int)
        # each run's clearances measured at its reset (payload-hull, then the hull pairs), read until the sensors'
        # first computation (_clearances_at_reset)
        self._reset_clear = np.zeros((self.n_runs, (len(scene.hulls) if scene.payload else 0) + len(pairs)))

    def _span(self, name: str) -> tuple[int, int]:
        adr, dim = self._sensor[name]
        return adr, adr + dim

    # -- context: hydrodynamics installed only inside -----------------------------
    def __enter__(self) -> "Simulation":
        self._hydro.__enter__()
        return self

    def __exit__(self, *exc):
        self._hydro.__exit__(*exc)
        return None

    @property
    def installed(self) -> bool:
        """Whether the hydrodynamics are installed (inside ``with``)."""
        return self._hydro.active

    # -- properties ---------------------------------------------------------------
    @property
    def time(self) -> np.ndarray:
        """(n_runs,) s."""
        return self._time.copy()

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def current(self) -> np.ndarray:
        """(n_runs, 3) sea current, world frame, m/s."""
        return self._current.copy()

    def qpos(self, body: str) -> np.ndarray:
        """(n_runs, 7) view of a hull's or the payload's free joint: x, y, z, qw, qx, qy, qz."""
        adr, _ = self._free_of(body)
        return self._qpos[:, adr: adr + 7]

    def qvel(self, body: str) -> np.ndarray:
        """(n_runs, 6) view: world linear velocity, then body angular velocity."""
        _, adr = self._free_of(body)
        return self._qvel[:, adr: adr + 6]

    def _free_of(self, body: str):
        if body not in self._free:
            raise ValueError(f"body must be one of {sorted(self._free)}, got {body!r}")
        return self._free[body]

    def data(self, run: int = 0):
        """Run ``run``'s whole ``MjData`` (for rendering or any mj_ function)."""
        run = validation.integer(run, "run", minimum=0)
        if run >= self.n_runs:
            raise ValueError(f"run must be below n_runs = {self.n_runs}, got {run}")
        if self._data_cache is None:
            self._data_cache = mujoco.MjData(self.model)
        return self.batch.get_data(run, self._data_cache)

    def model_of(self, run: int = 0):
        return self.model if self._models is None else self._models[run]

    # -- placing ------------------------------------------------------------------
    def reset(self, poses: Mapping[str, object] | np.ndarray | None = None, *, depth: float = 0.0,
              runs=None) -> None:
        """Reset every run (or the runs of the mask ``runs``) to rest.

        Parameters
        ----------
        poses : mapping or array, optional
            Hull name -> (x, y, psi) (one for all runs, or (n_runs, 3)), or an array
            (n_runs, n_hulls, 3). Hulls not named keep the scene's stations. The
            payload is hung below the leader's formation at the design drop, its
            cables just taut.
        depth : float or array (n_runs,)
            Operating depth below z = 0, m.
        runs : array_like of bool, shape (n_runs,), optional
            Reset only these runs; the others go on as they are.
        """
        n, H = self.n_runs, len(self.hulls)
        stations = np.array([sc.geometry.world_poses((0.0, 0.0, 0.0)) for sc in self._scenes])  # (n, H, 3)
        if poses is None:
            pass
        elif isinstance(poses, Mapping):
            unknown = set(poses) - set(self.hulls)
            if unknown:
                raise ValueError(f"poses has unknown hull names {sorted(unknown)}; hulls: {self.hulls}")
            for name, pose in poses.items():
                p = validation.array(pose, f"poses[{name!r}]")
                if p.shape not in ((3,), (n, 3)):
                    raise ValueError(f"poses[{name!r}] must be (x, y, psi) or ({n}, 3), got shape {p.shape}")
                stations[:, self.hulls.index(name)] = p
        else:
            p = validation.array(poses, "poses")
            if p.shape != (n, H, 3):
                raise ValueError(f"poses must have shape (n_runs, n_hulls, 3) = ({n}, {H}, 3), got {p.shape}")
            stations = p.copy()
        z = -np.broadcast_to(validation.array(depth, "depth"), (n,))
        mask, ids = self._run_mask(runs)
        if ids is not None and not len(ids):
            return
        keep = self._qpos.copy(), self._qvel.copy()
        for r in np.flatnonzero(mask):  # a MuJoCo error belongs to the run's past
            self._raised.pop(int(r), None)
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        for prev in self._kick_prev.values():  # a reset run is at rest: no kick of its past is left
            prev[mask] = 0.0
        for i, h in enumerate(self.hulls):
            q = self.qpos(h)
            q[mask, 0], q[mask, 1], q[mask, 2] = stations[mask, i, 0], stations[mask, i, 1], z[mask]
            q[mask, 3:] = kinematics.quat_from_yaw(stations[mask, i, 2])
        if self.scene.payload:
            self._hang_payload(stations, z, mask)
            self._slack_run[mask], self._was_slack[mask] = 0, False
            if self._broken[mask].any():  # a reset run's cables are whole again
                self._set_ropes(self._broken & ~mask[:, None])
        if ids is not None:  # the other runs' state is theirs: untouched
            self._qpos[~mask], self._qvel[~mask] = keep[0][~mask], keep[1][~mask]
        self._forward(ids)
        if self.scene.payload:  # the rope record starts from the reset state
            t = self.cable_tensions()
            r = self.rope
            r.peak[mask], r.low[mask] = t[mask], t[mask]
            r.slack_steps[mask] = r.slack_run[mask] = r.snaps[mask] = 0
        self._warnings_seen[mask] = self._warning_counts()[mask]
        self._clearances_at_reset(mask)

    def _clearances_at_reset(self, mask) -> None:
        """The clearance sensors are recomputed at every control period's end, not at
        t = 0: measure the reset state directly, once per run."""
        m = self.model
        n_pay = len(self.hulls) if self.scene.payload else 0
        geoms = [m.geom(f"{h}/hull_collision").id for h in self.hulls]
        pairs = [(m.geom("payload/box").id, g) for g in geoms] if n_pay else []
        pairs += [(geoms[self.hulls.index(a)], geoms[self.hulls.index(b)]) for a, b in self.hull_pairs]
        fromto = np.zeros(6)
        for r in np.flatnonzero(mask):
            d = self.data(r)
            mr = self.model_of(r)
            for j, (g1, g2) in enumerate(pairs):
                self._reset_clear[r, j] = mujoco.mj_geomDistance(mr, d, g1, g2, DISTANCE_CUTOFF, fromto)
        self._fresh = self._fresh | mask

    def _hang_payload(self, stations: np.ndarray, z: np.ndarray, mask: np.ndarray) -> None:
        geos = [sc.geometry for sc in self._scenes]  # each run's own formation and cables
        lead = stations[:, 0]
        centre = lead[:, :2] + kinematics.body_to_earth(lead[:, 2], np.array([g.payload_centre for g in geos]))
        reach = np.linalg.norm(stations[:, :, :2] - centre[:, None, :], axis=-1)
        spread = np.array([np.linalg.norm(g.padeyes[:, :2], axis=1) for g in geos])
        cables = np.array([g.cable_lengths for g in geos])
        too_far = (reach - spread >= cables - 1e-9) & mask[:, None]
        if np.any(too_far):
            r, i = map(int, np.argwhere(too_far)[0])
            raise ValueError(f"{self.hulls[i]!r} is {reach[r, i]:.2f} m from the payload's centre, beyond its "
                             f"{cables[r, i]:.2f} m cable (run {r})")
        q = self.qpos("payload")
        # the design hang: the payload's top g.drop below the lowest hull bottom, as the static hang has it
        drop = np.array([g.drop + np.max(g.hull_bottoms) + sc.payload_params.side / 2
                         for g, sc in zip(geos, self._scenes)])
        # on its ropes' static stretch under each run's own hulls, in its own water (solved once per process)
        hang = [scene_static_hang(sc) for sc in self._scenes]
        shift = np.array([h.offset for h in hang])  # (n, 3) in the leader's frame
        centre = centre + kinematics.body_to_earth(lead[:, 2], shift[:, :2])
        q[mask, 0], q[mask, 1] = centre[mask, 0], centre[mask, 1]
        q[mask, 2] = (z - drop + shift[:, 2])[mask]
        tilt = Rotation.from_rotvec(np.array([h.rotation for h in hang]))
        turned = Rotation.from_euler("z", lead[:, 2:3]) * tilt  # the leader's heading, then the hang's tilt
        q[mask, 3:] = turned.as_quat(scalar_first=True)[mask]

    def _forward(self, ids=None) -> None:
        """mj_forward with the hydrodynamics on, and last step's acceleration set to
        this state's, so that the added-mass remainder starts from the physics."""
        with Hydrodynamics():
            self.batch.forward(ids)
            if ids is None:
                self._warm[:] = self._qacc
            else:
                self._warm[ids] = self._qacc[ids]

    def set_pose(self, body: str, position, quaternion=(1.0, 0.0, 0.0, 0.0), *, velocity=None) -> None:
        """Place ``body`` (a hull name or ``"payload"``) in every run, and set its qvel (6,)."""
        q, v = self.qpos(body), self.qvel(body)
        pos = validation.array(position, "position")
        quat = validation.array(quaternion, "quaternion")
        vel = np.zeros(6) if velocity is None else validation.array(velocity, "velocity")
        if pos.shape[-1:] != (3,) or quat.shape[-1:] != (4,) or vel.shape[-1:] != (6,):
            raise ValueError(f"position must have 3 entries, quaternion 4 and velocity 6; got {pos.shape}, "
                             f"{quat.shape}, {vel.shape}")
        norm = np.linalg.norm(quat, axis=-1, keepdims=True)
        if np.any(norm < 1e-9):
            raise ValueError(f"quaternion must be non-zero, got {quat.tolist()}")
        q[:, :3], q[:, 3:], v[:] = pos, quat / norm, vel
        self._forward()

    # -- driving ------------------------------------------------------------------
    def set_current(self, current, per_body=None) -> None:
        """Set every run's sea current, world frame, m/s: ``current`` (n_runs, 3) as
        ``opt.wind``, and, in a scene built with ``current_per_body``, ``per_body``
        (n_runs, n_hydro, 3), one per hydrodynamic body (:meth:`hydro_body_heights`' order),
        which the hydrodynamics then use instead (lfmujoco.sea's depth profile)."""
        cur = validation.array(current, "current")
        if cur.shape != (self.n_runs, 3):
            raise ValueError(f"current must have shape (n_runs, 3) = ({self.n_runs}, 3), got {cur.shape}")
        self._current = cur.copy()
        if self._models is None:
            self._wind[:] = cur
        else:  # the batch runs on the caller's models (a SerialBatch on its own copies)
            models = self.batch.models if isinstance(self.batch, SerialBatch) else self._models
            for m, c in zip(models, cur):
                m.opt.wind[:] = c
        self._per_body = None
        if per_body is None:
            return
        self._need_per_body("per_body currents")
        pb = validation.array(per_body, "per_body")
        bodies = self._hydro_ids
        if pb.shape != (self.n_runs, len(bodies), 3):
            raise ValueError(f"per_body must have shape (n_runs, n_hydro, 3) = ({self.n_runs}, {len(bodies)}, 3), "
                             f"got {pb.shape}")
        self._per_body = pb.copy()  # the base a disturbance's water adds to (disturb)
        ud = self._userdata
        ud[:, 0] = CURRENT_MAGIC
        idx = 1 + 3 * bodies[:, None] + np.arange(3)  # (n_hydro, 3)
        ud[:, idx] = pb

    def _need_per_body(self, what: str) -> None:
        m = self.model
        if m.nuserdata < current_userdata_size(m.nbody):
            raise ValueError(f"{what} need a scene built with current_per_body=True (a [sea.profile] or "
                             f"estimation.pose_disturbance = 'water', lfmujoco.scene_for)")

    def per_body_currents(self) -> np.ndarray:
        """(n_runs, n_hydro, 3) the world current, m/s, each hydrodynamic body sees now
        (:meth:`hydro_body_heights`' order): its ``mjData.userdata`` entry where a run has set
        the per-body magic, else ``opt.wind``."""
        bodies = self._hydro_ids
        out = np.broadcast_to(self._current[:, None, :], (self.n_runs, len(bodies), 3)).copy()
        m = self.model
        if self._userdata is not None and m.nuserdata >= current_userdata_size(m.nbody):
            on = self._userdata[:, 0] == CURRENT_MAGIC
            out[on] = self._userdata[on][:, 1 + 3 * bodies[:, None] + np.arange(3)]
        return out

    def _run_mask(self, runs) -> tuple[np.ndarray, np.ndarray | None]:
        """``runs`` (a mask of shape (n_runs,), or None: every run) as the mask and the ids it
        selects (None for every run)."""
        n = self.n_runs
        mask = np.ones(n, bool) if runs is None else np.asarray(runs, bool)
        if mask.shape != (n,):
            raise ValueError(f"runs must be a mask of shape ({n},), got {mask.shape}")
        return mask, None if runs is None else np.flatnonzero(mask)

    def set_waves(self, tables, water_depth=None, surface_z=None, *, runs=None) -> None:
        """Write each run's linear wave field into its ``mjData.userdata`` (the block of
        :data:`lfmujoco.scene.WAVE_MAGIC`), where the hydrodynamics read it at every step: the
        waves' velocity and acceleration at each hydrodynamic body's COM (lfmujoco.hydro).

        Parameters
        ----------
        tables : array (n, 6) or (n_runs, n, 6), or None
            ``lfmujoco.waves.WaveField.table()`` rows (a m, omega rad/s, k rad/m, cos b, sin b,
            phase rad), one table for every run or one per run; n the scene's
            ``wave_components``. None: no waves in these runs (the block's magic cleared).
        water_depth : float or array (n_runs,)
            m, the still surface to the seabed (> 0; inf: deep water, as ``lfmujoco.waves`` allows).
        surface_z : float or array (n_runs,)
            m, the world z of the still surface.
        runs : array_like of bool, shape (n_runs,), optional
            Write only these runs (the runs a partial :meth:`reset` restarted).

        A reset clears ``userdata``: call this after every :meth:`reset` of the runs it
        restarts. It runs ``mj_forward`` on them, so that the added-mass remainder starts
        from the accelerations with the waves in.
        """
        m = self.model
        n_room = wave_components_of(m)
        if n_room == 0:
            raise ValueError("waves need a scene built with wave_components = the field's component count "
                             "(build_scene(wave_components=n); scene_for does so for a [sea.waves])")
        n = self.n_runs
        mask, ids = self._run_mask(runs)
        if ids is not None and not len(ids):
            return
        off = wave_userdata_offset(m.nbody)
        ud = self._userdata
        if tables is None:
            ud[mask, off] = 0.0
            self._forward(ids)
            return
        try:
            tab = np.asarray(tables, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"tables must be an array of numbers, got {type(tables).__name__}") from None
        if tab.shape == (n_room, WAVE_COLUMNS):
            tab = np.broadcast_to(tab, (n, n_room, WAVE_COLUMNS))
        if tab.shape != (n, n_room, WAVE_COLUMNS):
            raise ValueError(f"tables must have shape (n, {WAVE_COLUMNS}) or (n_runs, n, {WAVE_COLUMNS}) with n the "
                             f"scene's {n_room} wave components: ({n_room}, {WAVE_COLUMNS}) or ({n}, {n_room}, "
                             f"{WAVE_COLUMNS}), got {tab.shape}")
        if water_depth is None or surface_z is None:
            raise ValueError("set_waves needs water_depth and surface_z with the tables")
        depth = np.broadcast_to(np.asarray(water_depth, dtype=float), (n,))
        top = np.broadcast_to(validation.array(surface_z, "surface_z"), (n,))
        _check_wave_tables(tab[mask], depth[mask], top[mask])
        ud[mask, off] = WAVE_MAGIC
        ud[mask, off + 1] = n_room
        ud[mask, off + 2] = depth[mask]
        ud[mask, off + 3] = top[mask]
        rows = off + WAVE_HEADER + np.arange(WAVE_COLUMNS * n_room)
        ud[np.ix_(mask, rows)] = tab[mask].reshape(-1, WAVE_COLUMNS * n_room)
        self._forward(ids)

    def hydro_body_coms(self) -> np.ndarray:
        """(n_runs, n_hydro, 3) world centre of mass of every hydrodynamic body (hulls, payload), m,
        in id order: the points where the hydrodynamics evaluate the waves."""
        if isinstance(self.batch, SerialBatch):  # its datas hold each run's last forward pass
            return np.array([d.xipos[self._hydro_ids] for d in self.batch.datas])
        return self.batch.bind("xipos")[:, self._hydro_ids]

    def hydro_body_heights(self) -> np.ndarray:
        """(n_runs, n_hydro) world z of every hydrodynamic body (hulls, payload), m, in id order."""
        return self._qpos[:, self._hydro_z]

    def set_thrust(self, hull: str | None, forces) -> None:
        """Command thruster forces (N): ``hull`` and (5,) or (n_runs, 5), or ``None`` and
        (n_runs, n_hulls, 5). Forces beyond the limit are rejected, not clipped:
        saturate them first (:class:`lfmujoco.controllers.allocation.ThrustAllocator`)."""
        if (hull is None and self._ranges is None and type(forces) is np.ndarray and forces.dtype == np.float64
                and forces.shape == self._act_shape and np.abs(forces).max() <= self.thrust_limit + 1e-9):
            self._ctrl[:, self._act] = forces  # the loop's Minerva case, checked in one pass (NaN fails it)
            return
        f = self._check_thrust(hull, forces)
        if self._valid is not None:
            rows = slice(None) if hull is None else self.hulls.index(hull)
            valid = self._valid[rows]
            self._ctrl[:, self._act[rows][valid]] = f[:, valid]
        elif hull is None:
            self._ctrl[:, self._act] = f
        else:
            self._ctrl[:, self._act[self.hulls.index(hull)]] = f

    def _check_thrust(self, hull, forces) -> np.ndarray:
        label = "forces" if hull is None else f"forces for {hull!r}"
        if hull is not None and hull not in self.hulls:
            raise ValueError(f"hull must be one of {self.hulls}, got {hull!r}")
        f = validation.array(forces, label)
        k = self.n_thrusters
        want = (self.n_runs, len(self.hulls), k) if hull is None else (self.n_runs, k)
        if hull is not None and f.shape == (k,):
            f = np.broadcast_to(f, want)
        if f.shape != want:
            raise ValueError(f"{label} must have shape {want if hull is None else f'({k},) or ' + str(want)}, "
                             f"got {f.shape}")
        if self._ranges is not None:  # library vehicles: each thruster's own range
            r = self._ranges if hull is None else self._ranges[self.hulls.index(hull)]
            bad = (f < r[..., 0] - 1e-9) | (f > r[..., 1] + 1e-9)
            if np.any(bad):
                raise ValueError(f"{label} leave their thrusters' ranges (ctrlrange) at {np.argwhere(bad)[0].tolist()}; "
                                 "saturate them first (lfmujoco.controllers.allocation.LayoutAllocator)")
            return f
        if np.any(np.abs(f) > self.thrust_limit + 1e-9):
            raise ValueError(f"{label} exceed the +-{self.thrust_limit:g} N limit (largest {np.abs(f).max():.1f} N); "
                             "saturate them first (lfmujoco.controllers.allocation.ThrustAllocator)")
        return f

    def thruster_forces(self) -> np.ndarray:
        """(n_runs, n_hulls, 5) N: the force every thruster delivers now. Without lag the
        commanded force; with it (dyntype filterexact), the filter's state, which is the
        force the next physics step applies (unit gain)."""
        if self._lagged:
            return self._actstate[:, self._act_adr].copy()
        if self._valid is not None:
            return np.where(self._valid, self._ctrl[:, self._act], 0.0)
        return self._ctrl[:, self._act].copy()

    def hold_thrusters(self, mask, force) -> None:
        """Set the lagged thrusters of ``mask`` (n_runs, n_hulls, 5) to deliver ``force`` (N,
        same shape) at once: a thruster that dies or sticks does not spin down with its lag.
        Without lag the command alone sets the force, and this does nothing."""
        if self._lagged and np.any(mask):
            state = self._actstate[:, self._act_adr]
            self._actstate[:, self._act_adr] = np.where(mask, force, state)

    def thrust(self, hull: str) -> np.ndarray:
        """(n_runs, 5) commanded forces of ``hull``, N."""
        return self._ctrl[:, self._act[self.hulls.index(hull)]].copy()

    def step(self, nstep: int = 1, *, runs=None) -> None:
        """Advance ``nstep`` >= 1 physics steps, in every run or in ``runs`` (a boolean mask
        or indices), then a forward pass so that every reading is at :attr:`time`."""
        if not self._hydro.active:
            raise RuntimeError("use the Simulation inside `with`, which installs the hydrodynamics")
        if type(nstep) is not int or nstep < 1:
            nstep = validation.integer(nstep, "nstep", minimum=1)
        ids = runs
        if runs is not None:
            mask = np.asarray(runs)
            if mask.dtype == bool:  # every run: the batch steps them all
                ids = None if mask.all() else np.flatnonzero(mask)
            if ids is not None and len(ids) == 0:
                return
        try:
            if self.scene.payload:  # every substep's tensions: a rope's peaks are shorter than a period
                rec = self.batch.rollout(nstep, record=("sensordata", "ten_velocity"), ids=ids)
                self.batch.forward(ids, stage=_ACC)
                self._sample_ropes(rec, ids)
            else:
                self.batch.step(ids, nstep=nstep, stage=_ACC)
        except mujoco.batch.SimulationError as exc:
            for i in exc.ids:
                self._raised[int(i)] = self.batch.error(int(i)) or str(exc)
        # the clearance sensors first compute at the first period's end: until then the
        # values measured at the reset stand (the gaps change by millimetres meanwhile)
        self._fresh &= self._time < self._first_clearance - 1e-9

    def _sample_ropes(self, rec: dict, ids) -> None:
        """The cables over the substeps of one :meth:`step`: each one's greatest and least
        tension, its slack substeps, its longest slack spell so far and its snaps (slack to
        taut with EA / L, or with a soft element the series stiffness, times its stretch rate
        above the rope's snap rate), into :attr:`rope`."""
        rows = np.arange(self.n_runs) if ids is None else np.asarray(ids)
        tension = rec["sensordata"][:, :, self._tension_idx]  # (n, nstep, H), each substep's start
        if self._stop_idx is not None:  # a soft element bottomed out: the rope's share past its stroke
            tension = tension + rec["sensordata"][:, :, self._stop_idx]
        rate = self._rope_k[rows, None] * rec["ten_velocity"][:, :, self._tendon_ids]  # N/s while taut
        slack = tension <= 0.0
        before = np.concatenate((self._was_slack[rows, None], slack[:, :-1]), axis=1)  # slack a substep earlier
        snaps = (before & ~slack & (rate > self._snap_rate[rows, None, None])).sum(axis=1)
        k = np.arange(1, slack.shape[1] + 1)[None, :, None]  # substeps 1..nstep
        taut = np.maximum.accumulate(np.where(slack, 0, k), axis=1)  # the last taut substep so far (0: none)
        spell = np.where(taut > 0, k - taut, self._slack_run[rows, None] + k)  # slack substeps in a row, each substep
        self._slack_run[rows], self._was_slack[rows] = spell[:, -1], slack[:, -1]
        r = self.rope
        r.peak[rows], r.low[rows] = tension.max(axis=1), tension.min(axis=1)
        r.slack_steps[rows], r.slack_run[rows], r.snaps[rows] = slack.sum(axis=1), spell.max(axis=1), snaps

    def break_cables(self, broken: np.ndarray) -> None:
        """Break the cables marked in ``broken`` (n_runs, n_hulls), for good: each one's length
        limit moves out of reach (its run's own model), so that it carries nothing."""
        broken = np.asarray(broken, bool)
        if (broken & ~self._broken).any():
            self._set_ropes(self._broken | broken)

    def _set_ropes(self, broken: np.ndarray) -> None:
        """Each run's cable length limits: its scene's, or out of reach where ``broken``."""
        self._broken = broken.copy()
        t = self._tendon_ids
        lengths = np.array([s.geometry.cable_lengths for s in self._scenes])  # (n, H)
        upper = np.where(broken, _BROKEN_LENGTH, lengths)
        if self._stop_ids is not None:  # a soft element's second limit breaks with its cable
            stops = np.array([s.cable.bottoming_stretch(s.geometry.cable_lengths) for s in self._scenes])
            t = np.concatenate([t, self._stop_ids])
            upper = np.concatenate([upper, np.where(broken, _BROKEN_LENGTH, lengths + stops)], axis=1)
        if isinstance(self.batch, SerialBatch):
            for r, m in enumerate(self.batch.models):
                m.tendon_range[t, 1] = upper[r]
        elif self._models is not None:  # one model per run already
            for r, m in enumerate(self._models):
                m.tendon_range[t, 1] = upper[r]
            self.batch.set_models(self._models)
        else:
            self.batch.expand("tendon_range")[:, t, 1] = upper  # (n_runs, ntendon, 2), per run from here on

    def apply_thrust(self, forces: Mapping[str, object], duration: float) -> None:
        """Hold thruster forces (hull -> 5 forces, N, or (n_runs, 5)) for ``duration`` s.

        Every hull's forces are checked before any is applied.
        """
        duration = validation.positive(duration, "duration")
        n = int(round(duration / self.timestep))
        if n < 1:
            raise ValueError(f"duration = {duration} s is shorter than one timestep ({self.timestep} s)")
        if n > 10**9:
            raise ValueError(f"duration = {duration} s is {n} timesteps; at most 1e9")
        checked = {hull: self._check_thrust(hull, f) for hull, f in forces.items()}
        for hull, f in checked.items():
            self._ctrl[:, self._act[self.hulls.index(hull)]] = f
        self.step(n)

    # -- reading ------------------------------------------------------------------
    def hull_states(self) -> BodyState:
        """Every hull of every run: arrays (n_runs, n_hulls, ...)."""
        sd = self._sensordata[:, self._state_idx]
        return BodyState(sd[..., 0:3], sd[..., 3:7], sd[..., 7:10], sd[..., 10:13])

    def body_state(self, body: str) -> BodyState:
        """A hull (e.g. ``"leader"``) or ``"payload"`` in every run: arrays (n_runs, ...)."""
        if body == "payload" and self.scene.payload:
            sd = self._sensordata[:, self._payload_idx]
            return BodyState(sd[:, 0:3], sd[:, 3:7], sd[:, 7:10], sd[:, 10:13])
        if body not in self.hulls:
            raise ValueError(f"body must be one of {sorted(self._free)}, got {body!r}")
        sd = self._sensordata[:, self._state_idx[self.hulls.index(body)]]
        return BodyState(sd[:, 0:3], sd[:, 3:7], sd[:, 7:10], sd[:, 10:13])

    def hull_state(self, hull: str) -> BodyState:
        if hull not in self.hulls:
            raise ValueError(f"hull must be one of {self.hulls}, got {hull!r}")
        return self.body_state(hull)

    def payload_velocity(self) -> np.ndarray:
        """(n_runs, 3) world velocity of the payload's centre, m/s."""
        return self.qvel("payload")[:, :3].copy()

    def cable_tensions(self) -> np.ndarray:
        """(n_runs, n_hulls) tension in each cable, N: zero when slack, never negative (with a
        soft element, the sum of its two limits, lfmujoco.scene.cable_tension_sensors)."""
        if not self.scene.payload:
            return np.zeros((self.n_runs, 0))
        if self._stop_idx is not None:
            return self._sensordata[:, self._tension_idx] + self._sensordata[:, self._stop_idx]
        return self._sensordata[:, self._tension_idx]

    def cable_vectors(self) -> np.ndarray:
        """(n_runs, n_hulls, 3) from each padeye to its hull's cable site, world frame, m."""
        return self._site_xpos[:, self._hull_sites] - self._site_xpos[:, self._padeyes]

    def payload_clearances(self) -> np.ndarray:
        """(n_runs, n_hulls) surface gap between the payload and each hull, m (negative: touching)."""
        out = self._sensordata[:, self._clear_idx]
        if self._fresh.any():
            out = np.where(self._fresh[:, None], self._reset_clear[:, : len(self._clear_idx)], out)
        return out

    def hull_clearances(self) -> np.ndarray:
        """(n_runs, n_pairs) surface gap between each pair of hulls (:attr:`hull_pairs`), m."""
        out = self._sensordata[:, self._pair_idx]
        if self._fresh.any():
            n_pay = len(self._clear_idx) if self.scene.payload else 0
            out = np.where(self._fresh[:, None], self._reset_clear[:, n_pay:], out)
        return out

    # -- the environment ------------------------------------------------------------
    def disturb(self, hull: str, w: np.ndarray, mass: np.ndarray, dt: float, kick=False, water=False) -> None:
        """Eq. (17)'s w(t) on ``hull`` for one control period, in every run.

        ``w[:, :3]`` acts on the pose states (m/s, m/s, rad/s). Where ``kick`` is false
        (one bool, or one per run) the pose is displaced by ``w dt`` at once (a jump).
        Where it is true the hull's velocity gets ``w_k - w_(k-1)`` added, ``w_(k-1)`` the
        pose part this hull was given the period before (zero after :meth:`reset`): the
        hull then moves at ``w_k`` on top of what its own dynamics do, and its pose drifts
        by about ``w_k dt`` over the period, continuously (a kick). The yaw part is a rate
        about the world's z, turned into the free joint's body-frame angular velocity.
        Where ``water`` is true (one bool, or one per run; not with ``kick``) the x, y part is
        the water's velocity at ``hull`` over the period, ``u_w = (w_x, w_y, 0)`` m/s world,
        added to the current that hull sees (its per-body current, on top of what
        :meth:`set_current` last gave it; no other body's changes), so that it acts through
        the hull's relative-velocity drag, and its pose does not jump; the yaw part still
        jumps (irrotational water does not turn a body; docs/estimation.md).
        ``w[:, 3:]`` acts on the velocity states (m/s^2, rad/s^2): a body force ``M w``,
        held over the period through ``xfrc_applied``.
        """
        q = self.qpos(hull)
        w = np.asarray(w, dtype=float)
        kick = np.broadcast_to(np.asarray(kick, dtype=bool), (self.n_runs,))
        water = np.broadcast_to(np.asarray(water, dtype=bool), (self.n_runs,))
        if water.any():
            if (water & kick).any():
                raise ValueError("disturb: a run's pose disturbance is a kick or water, not both")
            self._water(hull, w, water)
            w = w.copy()
            w[water, :2] = 0.0  # their x, y is the water's: only the heading jumps
        if not kick.any():
            _jump(q, w, dt)  # every run jumps: in place on the view, as it always was
        else:
            self._kick(hull, w, q, kick)
            if not kick.all():
                qj = q[~kick]
                _jump(qj, w[~kick], dt)
                q[~kick] = qj
        psi = kinematics.yaw_from_quat(q[:, 3:7])
        force = mass * w[:, 3:]  # (n_runs, 3): X, Y, N in the body frame
        xf = self._xfrc[:, self._body_id[hull]]  # a view
        xf[:, :2] = kinematics.body_to_earth(psi, force[:, :2])
        xf[:, 5] = force[:, 2]

    def _water(self, hull: str, w: np.ndarray, water: np.ndarray) -> None:
        """w's x, y part as the water's velocity at ``hull``, in the runs of the mask ``water``:
        their per-body currents are the base (set_current's) plus u_w at this hull only."""
        self._need_per_body("a pose disturbance of water")
        bodies = self._hydro_ids
        base = (self._per_body if self._per_body is not None
                else np.broadcast_to(self._current[:, None, :], (self.n_runs, len(bodies), 3)))
        pb = base[water].copy()  # (n_water, n_hydro, 3) m/s world
        pb[:, np.flatnonzero(bodies == self._body_id[hull])[0], :2] += w[water, :2]
        rows = np.flatnonzero(water)
        ud = self._userdata
        ud[rows, 0] = CURRENT_MAGIC
        ud[rows[:, None, None], 1 + 3 * bodies[None, :, None] + np.arange(3)] = pb

    def _kick(self, hull: str, w: np.ndarray, q: np.ndarray, kick: np.ndarray) -> None:
        """The pose part of w as a velocity change, in the runs of the mask ``kick``."""
        prev = self._kick_prev.setdefault(hull, np.zeros((self.n_runs, 3)))
        dw = w[kick, :3] - prev[kick]
        prev[kick] = w[kick, :3]
        v = self.qvel(hull)  # world linear velocity, then body angular velocity (MuJoCo's free joint)
        v[kick, :2] += dw[:, :2]
        qw, qx, qy, qz = q[kick, 3], q[kick, 4], q[kick, 5], q[kick, 6]
        # the world's z in the body frame: R^T e_z, R the body's rotation to the world
        z_body = np.stack([2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)], axis=1)
        v[kick, 3:6] += dw[:, 2:3] * z_body

    # -- health ---------------------------------------------------------------------
    def _warning_counts(self) -> np.ndarray:
        return self._warnings[:, self._warning_idx, 1].astype(np.int64)  # (n_runs, mjNWARNING, 2): lastinfo, number

    def divergence(self, expected_time=None) -> list[str | None]:
        """Per run: why it has diverged since :meth:`reset`, or ``None``.

        A run diverges when MuJoCo raised or warned of a bad qpos, qvel, qacc or ctrl
        (MuJoCo then resets it silently), when its state is not finite, when its clock
        fell behind ``expected_time`` (the reset), or when a body moves faster than
        :data:`DIVERGENCE_SPEED`.
        """
        counts = self._warning_counts()
        raised = self._raised
        # the common case first, in a few calls: no warning, no error, every state finite, no
        # clock behind, and every speed surely below the limit (|v| <= sqrt(3) max |v_i|)
        if (not raised and (counts <= self._warnings_seen).all() and np.isfinite(self._qpos.sum())
                and np.abs(self._qvel[:, self._lin_dofs]).max() <= _SURELY_SLOW
                and (expected_time is None or (self._time >= np.asarray(expected_time) - 1e-6).all())):
            return [None] * self.n_runs
        warned = counts > self._warnings_seen
        finite = np.isfinite(self._qpos).all(axis=1) & np.isfinite(self._qvel).all(axis=1)
        speed = np.linalg.norm(self._qvel[:, self._lin_dofs], axis=-1).max(axis=1)
        late = np.zeros(self.n_runs, bool) if expected_time is None else self._time < np.asarray(expected_time) - 1e-6
        bad = warned.any(axis=1) | ~finite | late | ~(speed <= DIVERGENCE_SPEED)
        out: list[str | None] = [None] * self.n_runs
        if not bad.any() and not raised:
            return out
        for r in range(self.n_runs):
            if r in raised:
                out[r] = f"MuJoCo error: {raised[r]}"
            elif warned[r].any():
                out[r] = f"MuJoCo warning: {list(_BAD_WARNINGS.values())[int(np.argmax(warned[r]))]}, state reset"
            elif not finite[r]:
                out[r] = "state not finite"
            elif late[r]:
                out[r] = "MuJoCo reset the state"
            elif bad[r]:
                out[r] = f"speed {speed[r]:.3g} m/s beyond {DIVERGENCE_SPEED:g} m/s"
        return out


def _check_wave_tables(tab: np.ndarray, depth: np.ndarray, top: np.ndarray) -> None:
    """Wave tables (runs, n, 6) and their water depths and surfaces (runs,): finite, a >= 0,
    omega > 0, k > 0, (cos b, sin b) a unit vector, depth > 0 (inf: deep water); each error names
    the column."""
    for name, col in (("amplitude a", 0), ("omega", 1), ("k", 2), ("cos b", 3), ("sin b", 4), ("phase", 5)):
        if not np.all(np.isfinite(tab[..., col])):
            raise ValueError(f"the wave tables' column {col} ({name}) must be finite")
    for name, col, ok, what in (("amplitude a", 0, tab[..., 0] >= 0, ">= 0"), ("omega", 1, tab[..., 1] > 0, "> 0"),
                                ("k", 2, tab[..., 2] > 0, "> 0")):
        if not np.all(ok):
            raise ValueError(f"the wave tables' column {col} ({name}) must be {what}, got {tab[..., col][~ok][0]!r}")
    norm = np.hypot(tab[..., 3], tab[..., 4])
    if np.any(np.abs(norm - 1.0) > 1e-9):
        raise ValueError("the wave tables' columns 3 and 4 (cos b, sin b) must be a unit vector, got a norm of "
                         f"{norm[np.abs(norm - 1.0) > 1e-9][0]!r}")
    if not np.all(depth > 0):  # NaN fails it too
        raise ValueError(f"water_depth must be > 0 (inf: deep water), got {depth.tolist()}")
    if not np.all(np.isfinite(top)):
        raise ValueError(f"surface_z must be finite, got {top.tolist()}")


class SerialBatch:
    """The part of ``mujoco.batch.Batch`` that :class:`Simulation` uses, stepping one run
    after another with ``mj_step``: the route when the C hydrodynamics could not be built
    (MuJoCo's batch accepts C callbacks only). The same results, about three times slower."""

    _STATE = ("time", "qpos", "qvel", "ctrl", "xfrc_applied", "qacc_warmstart", "act", "userdata")
    _OUTPUT = ("sensordata", "site_xpos", "qacc")

    def __init__(self, model, nsim: int):
        self.model = model
        self.nsim = nsim
        self.models = [copy.copy(model) for _ in range(nsim)]
        self.datas = [mujoco.MjData(m) for m in self.models]
        self._arrays = {name: np.array([np.array(getattr(d, name), dtype=float) for d in self.datas])
                        for name in self._STATE + self._OUTPUT}
        self.warning = np.zeros((nsim, len(self.datas[0].warning), 2))
        self._wind = None

    def bind(self, name: str) -> np.ndarray:
        return self._arrays[name]

    def expand(self, name: str) -> np.ndarray:
        if name != "opt.wind":
            raise ValueError(f"SerialBatch expands only opt.wind, not {name!r}")
        self._wind = np.array([m.opt.wind for m in self.models])
        return self._wind

    def set_models(self, models) -> None:
        self.models = [copy.copy(m) for m in models]

    def _ids(self, ids):
        return range(self.nsim) if ids is None else [int(i) for i in ids]

    def _run(self, ids, call) -> None:
        for i in self._ids(ids):
            m, d = self.models[i], self.datas[i]
            if self._wind is not None:
                m.opt.wind[:] = self._wind[i]
            for name in self._STATE:
                target = getattr(d, name)
                if name == "time":
                    d.time = float(self._arrays[name][i])
                else:
                    target[...] = self._arrays[name][i].reshape(np.shape(target))
            call(m, d)
            for name in self._STATE + self._OUTPUT:
                self._arrays[name][i] = np.asarray(getattr(d, name), dtype=float)
            for w in range(len(d.warning)):
                self.warning[i, w] = (d.warning[w].lastinfo, d.warning[w].number)

    def reset(self, ids=None, stage=None) -> None:
        for i in self._ids(ids):
            mujoco.mj_resetData(self.models[i], self.datas[i])
            for name in self._STATE + self._OUTPUT:
                self._arrays[name][i] = np.asarray(getattr(self.datas[i], name), dtype=float)
            self.warning[i] = 0

    def forward(self, ids=None, stage=None) -> None:
        self._run(ids, mujoco.mj_forward)

    def step(self, ids=None, nstep: int = 1, stage=None) -> None:
        def call(m, d):
            mujoco.mj_step(m, d, nstep)
            mujoco.mj_forward(m, d)

        self._run(ids, call)

    def rollout(self, nstep: int, record=("qpos",), ids=None) -> dict:
        """As ``Batch.rollout`` without controls: each field after each substep."""
        rows = list(self._ids(ids))
        out = {name: np.zeros((len(rows), nstep, *np.shape(getattr(self.datas[0], name)))) for name in record}

        def call(j, m, d):  # run rows[j]'s substeps into row j of out
            for k in range(nstep):
                mujoco.mj_step(m, d)
                for name in record:
                    out[name][j, k] = getattr(d, name)

        for i in rows:
            self._run([i], functools.partial(call, rows.index(i)))
        return out

    def get_data(self, sim: int, data=None):
        src = self.datas[sim]
        if data is None:
            data = mujoco.MjData(self.models[sim])
        mujoco.mj_copyData(data, self.models[sim], src)
        return data

    def error(self, sim: int) -> str:
        return ""
