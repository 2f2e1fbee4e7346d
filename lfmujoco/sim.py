"""A small API over one scene: place hulls, drive thrusters, read states and cables.

Example
-------
>>> from lfmujoco.scene import build_scene
>>> from lfmujoco.sim import Simulation
>>> with Simulation(build_scene(2, payload=True)) as sim:
...     sim.reset({"leader": (0.0, 0.0, 0.0), "follower": (-4.24, 0.0, 0.0)})
...     sim.apply_thrust({"leader": [0, 0, 0, 50, 50]}, duration=5.0)
...     state = sim.hull_state("leader")
...     tensions = sim.cable_tensions()
>>> bool(state.nu[0] > 0)
True
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from typing import Mapping

from lfmujoco._mujoco import mujoco
import numpy as np

from lfmujoco.hydro import Hydrodynamics
from lfmujoco.scene import Scene

__all__ = ["BodyState", "Simulation", "yaw_from_quat", "euler_from_quat"]


def euler_from_quat(q) -> np.ndarray:
    """Roll, pitch, yaw (ZYX, rad) of a MuJoCo quaternion (w, x, y, z)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def yaw_from_quat(q) -> float:
    w, x, y, z = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclasses.dataclass(frozen=True)
class BodyState:
    """Pose and body-frame velocity of one body, read from its sensors."""

    position: np.ndarray  # (3,) m, world
    quaternion: np.ndarray  # (4,) w x y z
    linear_velocity: np.ndarray  # (3,) m/s, body frame
    angular_velocity: np.ndarray  # (3,) rad/s, body frame

    @property
    def euler(self) -> np.ndarray:
        """Roll, pitch, yaw, rad."""
        return euler_from_quat(self.quaternion)

    @property
    def eta(self) -> np.ndarray:
        """Planar pose (x, y, psi) of eq. (4)."""
        return np.array([self.position[0], self.position[1], yaw_from_quat(self.quaternion)])

    @property
    def nu(self) -> np.ndarray:
        """Planar body velocity (u, v, r) of eq. (4)."""
        return np.array([self.linear_velocity[0], self.linear_velocity[1], self.angular_velocity[2]])


class Simulation(contextlib.AbstractContextManager):
    """A scene with its MjData; its hydrodynamics are installed inside ``with``.

    Parameters
    ----------
    scene : lfmujoco.scene.Scene
    current : 3 floats
        Sea current, world frame, m/s. Stored in ``model.opt.wind``.
    """

    def __init__(self, scene: Scene, *, current=(0.0, 0.0, 0.0)):
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.hydro = Hydrodynamics(self.model, scene.hydro_bodies)
        self.current = current
        m = self.model
        self._sensor = {}
        for i in range(m.nsensor):
            adr, dim = m.sensor_adr[i], m.sensor_dim[i]
            self._sensor[m.sensor(i).name] = slice(adr, adr + dim)
        self._qpos = {}
        self._qvel = {}
        bodies = {h: f"{h}/hull" for h in scene.hulls}
        if scene.payload:
            bodies["payload"] = "payload/container"
        for name, body in bodies.items():
            j = m.body_jntadr[m.body_rootid[m.body(body).id]]  # the free joint at the root
            self._qpos[name] = slice(m.jnt_qposadr[j], m.jnt_qposadr[j] + 7)
            self._qvel[name] = slice(m.jnt_dofadr[j], m.jnt_dofadr[j] + 6)
        self._act = {
            h: np.array([m.actuator(f"{h}/thruster{i}").id for i in range(1, 6)]) for h in scene.hulls
        }
        self.thrust_limit = scene.minerva.thrust_limit
        self._initial_qpos = self.data.qpos.copy()

    # -- context: hydrodynamics installed only inside -----------------------------
    def __enter__(self) -> "Simulation":
        self.hydro.__enter__()
        return self

    def __exit__(self, *exc):
        self.hydro.__exit__(*exc)
        return None

    # -- properties ---------------------------------------------------------------
    @property
    def installed(self) -> bool:
        """Whether the hydrodynamics are installed (inside ``with``)."""
        return self.hydro.active

    def qpos(self, body: str) -> np.ndarray:
        """View of the free joint's qpos (x, y, z, qw, qx, qy, qz) of a hull or ``"payload"``."""
        return self.data.qpos[self._free(body)[0]]

    def qvel(self, body: str) -> np.ndarray:
        """View of the free joint's qvel: world linear velocity, then body angular velocity."""
        return self.data.qvel[self._free(body)[1]]

    def _free(self, body: str) -> tuple[slice, slice]:
        if body not in self._qpos:
            raise ValueError(f"body must be one of {sorted(self._qpos)}, got {body!r}")
        return self._qpos[body], self._qvel[body]

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def current(self) -> np.ndarray:
        """Sea current, world frame, m/s (``model.opt.wind``)."""
        return self.model.opt.wind.copy()

    @current.setter
    def current(self, value) -> None:
        c = np.asarray(value, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"current must be 3 finite numbers in m/s, got {value!r}")
        self.model.opt.wind[:] = c

    # -- placing ------------------------------------------------------------------
    def reset(self, poses: Mapping[str, tuple] | None = None, *, depth: float = 0.0) -> None:
        """Reset to rest. ``poses`` maps hull names to (x, y, psi); missing hulls keep
        the scene's nominal geometry. The payload is hung below the hulls' centroid
        with its cables just taut."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self._initial_qpos
        poses = dict(poses or {})
        unknown = set(poses) - set(self.scene.hulls)
        if unknown:
            raise ValueError(f"poses has unknown hull names {sorted(unknown)}; hulls: {self.scene.hulls}")
        for hull in self.scene.hulls:
            q = self.qpos(hull)
            if hull in poses:
                x, y, psi = (float(v) for v in poses[hull])
                q[:3] = (x, y, -depth)
                q[3:] = (math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2))
            else:
                q[2] = -depth
        if self.scene.payload:
            self._hang_payload()
        self._forward()

    def _forward(self) -> None:
        """mj_forward with the hydrodynamics on, so that qacc, which the added-mass
        remainder reads at the next step, is the physical acceleration."""
        if self.hydro.active:
            mujoco.mj_forward(self.model, self.data)
        else:
            with self.hydro:
                mujoco.mj_forward(self.model, self.data)

    def _hang_payload(self) -> None:
        xy = np.array([self.qpos(h)[:2] for h in self.scene.hulls])
        centre = xy.mean(axis=0)
        reach = np.max(np.linalg.norm(xy - centre, axis=1))
        length = self.scene.cable.length
        if reach >= length:
            raise ValueError(
                f"hulls are {reach:.2f} m from their centroid, beyond the {length} m cables"
            )
        drop = math.sqrt(length**2 - reach**2)
        hull_bottom = self.qpos(self.scene.leader)[2] - self.scene.minerva.hull_size[2] / 2
        q = self.qpos("payload")
        # 1 mm slack so the cables start unloaded rather than with a snap.
        q[:3] = (centre[0], centre[1], hull_bottom - drop - self.scene.payload_params.side / 2 + 1e-3)
        q[3:] = (1.0, 0.0, 0.0, 0.0)

    def set_pose(self, body: str, position, quaternion=(1.0, 0.0, 0.0, 0.0), *, velocity=None) -> None:
        """Place ``body`` (a hull name or ``"payload"``) and optionally set its qvel (6,)."""
        q = self.qpos(body)
        q[:3] = position
        q[3:] = quaternion
        self.qvel(body)[:] = 0.0 if velocity is None else velocity
        self._forward()

    # -- driving ------------------------------------------------------------------
    def set_thrust(self, hull: str, forces) -> None:
        """Command the five thruster forces (N) of ``hull``. Forces beyond the limit are
        rejected, not clipped: saturate them first (lfmujoco.controllers.allocation)."""
        if hull not in self._act:
            raise ValueError(f"hull must be one of {self.scene.hulls}, got {hull!r}")
        f = np.asarray(forces, dtype=float)
        if f.shape != (5,) or not np.all(np.isfinite(f)):
            raise ValueError(f"forces for {hull!r} must be 5 finite numbers in N, got {forces!r}")
        if np.any(np.abs(f) > self.thrust_limit + 1e-9):
            raise ValueError(
                f"forces for {hull!r} exceed the +-{self.thrust_limit} N limit: {f.tolist()}; "
                "saturate them first (lfmujoco.controllers.allocation.ThrustAllocator)"
            )
        self.data.ctrl[self._act[hull]] = f

    def thrust(self, hull: str) -> np.ndarray:
        return self.data.ctrl[self._act[hull]].copy()

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps.

        ``mj_step`` leaves the sensors at the state *before* its last integration, so
        a forward pass follows: what :meth:`body_state` and :meth:`cable_tensions`
        read afterwards is the state at :attr:`time`, not one step old.
        """
        if not self.hydro.active:
            raise RuntimeError("use the Simulation inside `with`, which installs the hydrodynamics")
        mujoco.mj_step(self.model, self.data, nstep)
        mujoco.mj_forward(self.model, self.data)

    def apply_thrust(self, forces: Mapping[str, object], duration: float) -> None:
        """Hold the given thruster forces (hull -> 5 forces, N) for ``duration`` seconds."""
        if not duration > 0:
            raise ValueError(f"duration must be positive seconds, got {duration!r}")
        for hull, f in forces.items():
            self.set_thrust(hull, f)
        self.step(int(round(duration / self.timestep)))

    # -- reading ------------------------------------------------------------------
    def _read(self, name: str) -> np.ndarray:
        return self.data.sensordata[self._sensor[name]].copy()

    def body_state(self, body: str) -> BodyState:
        """State of a hull (e.g. ``"leader"``) or of ``"payload"``, from its sensors."""
        self._free(body)  # validates the name
        return BodyState(
            position=self._read(f"{body}/position"),
            quaternion=self._read(f"{body}/orientation"),
            linear_velocity=self._read(f"{body}/linear_velocity"),
            angular_velocity=self._read(f"{body}/angular_velocity"),
        )

    def hull_state(self, hull: str) -> BodyState:
        if hull not in self.scene.hulls:
            raise ValueError(f"hull must be one of {self.scene.hulls}, got {hull!r}")
        return self.body_state(hull)

    def cable_tensions(self) -> dict[str, float]:
        """Tension in each cable, N (``tendonlimitfrc``: zero when slack, never negative)."""
        return {
            hull: float(self._read(f"cable_{hull}_tension")[0]) for hull in self.scene.hulls
        } if self.scene.payload else {}
