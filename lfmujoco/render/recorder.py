"""Offscreen video of a run: the scene under water, the physics drawn on it, to H.264 MP4.

What a frame shows (docs/outputs.md has a still):

- the hulls in their team colours (:mod:`lfmujoco.colours`, the figures' colours too),
  each with a dark heading arrow on its float and its name beside it;
- one arrow per thruster, as long as its force (2 m at the limit), pointing the way
  it pushes the hull, pink when the thruster is at its limit;
- the cables coloured by tension (a colour bar gives the scale), a slack one (no
  tension) cyan;
- a drop line from the payload to the seabed, whose 1 m grid and a scale bar give
  distances; the current as an arrow above the team, with its speed;
- the reference path and the paths travelled;
- a panel with the time, the speed-up, depth, the RMSE so far, the least clearance and
  the greatest tension, on a dark backing so it reads on any background.

Frames are rendered with :class:`mujoco.Renderer` on the backend :mod:`lfmujoco._gl`
chooses when the renderer is made (EGL with a GPU, else OSMesa), and piped to an
``ffmpeg`` process (imageio-ffmpeg) that encodes them in parallel with the simulation.
Under OSMesa two settings dominate the cost of a frame, shadow mapping and
multisampling; both are off by default.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.loop import simulate
>>> from lfmujoco.scene import scene_for
>>> from lfmujoco.render import VideoRecorder
>>> sc = load_scenario("nominal").replace(duration=4.0)
>>> with VideoRecorder(scene_for(sc), "/tmp/nominal.mp4", speedup=1.0, fps=10, scenario=sc,
...                    resolution=(160, 120), progress=False, quiet=True) as rec:
...     result = simulate(sc, progress=False, on_step=rec.on_step)
>>> rec.frames_written
41
"""

from __future__ import annotations

import copy
import math
import os
import pickle
import signal
import sys
import tempfile
import threading
import time
import weakref
from fractions import Fraction
from pathlib import Path
from typing import Callable

import numpy as np

from lfmujoco import _gl, colours, interrupt, validation
from lfmujoco._mujoco import mujoco
from lfmujoco.scene import cable_tension_sensors
from lfmujoco.thrusters import thruster_ids

__all__ = ["VideoRecorder", "FramePainter", "display_reference", "benchmark_render", "gl_renderer_string",
           "select_gl", "project", "CAMERAS"]

#: --camera names and the model cameras they use.
CAMERAS = {"tracking": "tracking", "top": "top", "side": "side", "payload": "payload/view"}
_TRAIL_SPACING = 0.2  # m, least distance between stored points of a travelled path
_REFERENCE_TOLERANCE = 0.02  # m, largest deviation of the simplified reference polyline
_MAX_TRAIL_POINTS = 600  # per path; beyond it every other point is dropped
_ARROW_AT_LIMIT = 2.0  # m, a thrust arrow's length at the thrust limit
_CURRENT_ARROW_PER_MPS = 5.0  # m of arrow per m/s of current
_SEABED_Z = -20.0  # m, models/scene.xml
_PULSE_S = 0.6  # s, how long a delivered message's pulse or a lost one's flash is drawn
_GHOST_ALPHA = 0.3  # opacity of a follower's belief of the hull it follows
LINK_DELIVERED = (0.3, 0.85, 1.0, 1.0)  # cyan: a message heard
LINK_LOST = (1.0, 0.15, 0.1, 1.0)  # red: a message lost
_LINK_DTYPE = np.dtype([("x", float), ("y", float), ("psi", float), ("pulse_age", float), ("flash_age", float)])
_FRAMES_PER_TASK = 8  # frames a render worker takes at a time
_clock = time.perf_counter  # the overlay's wall clock (a test fixes it)


def select_gl() -> str:
    """The OpenGL backend a renderer uses: ``"osmesa"``, ``"egl"``, ``"glfw"``, ..."""
    return _gl.choose_backend()


def gl_renderer_string() -> str:
    """The ``GL_RENDERER`` string of the current OpenGL context, e.g. ``"llvmpipe (...)"``;
    the backend name if it cannot be read."""
    backend = select_gl()
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # any PyOpenGL platform/import failure: we just cannot tell
        return backend
    if not name:
        return backend
    return name.decode(errors="replace") if isinstance(name, bytes) else str(name)


def _model_of(sim) -> mujoco.MjModel:
    if isinstance(sim, mujoco.MjModel):
        return sim
    model = getattr(sim, "model", None)
    if isinstance(model, mujoco.MjModel):
        return model
    raise TypeError(f"sim must be a Simulation, a Scene or an MjModel, got {type(sim).__name__}")


def display_reference(scenario) -> np.ndarray:
    """The leader's reference path of ``scenario`` as the video and the viewer draw it.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    ndarray, shape (n, 3)
        x m, y m, psi rad: one point per second of sim time over the whole duration
        (and a second beyond), at least two points.
    """
    from lfmujoco.controllers.trajectory import ReferencePath  # moved to the package in the next commit

    ref = ReferencePath([scenario], 1.0, chunk=max(2, int(scenario.duration) + 2))
    ref.at(0)
    return ref.pos[0]


def _simplify(points: np.ndarray, tol: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the fewest points within ``tol`` (m) of the polyline."""
    if len(points) < 3:
        return points
    keep = np.zeros(len(points), bool)
    keep[[0, -1]] = True
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        ab = b - a
        L = np.linalg.norm(ab)
        seg = points[i + 1: j] - a
        d = np.linalg.norm(seg, axis=1) if L < 1e-12 else np.abs(seg[:, 0] * ab[1] - seg[:, 1] * ab[0]) / L
        m = int(np.argmax(d))
        if d[m] > tol:
            keep[i + 1 + m] = True
            stack += [(i, i + 1 + m), (i + 1 + m, j)]
    return points[keep]


def project(points, scene: mujoco.MjvScene, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (n, 2) of world points (n, 3) in a rendered scene's first camera;
    NaN for points behind the camera."""
    cam = scene.camera[0]
    pos, forward, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
    right = np.cross(forward, up)
    rel = np.atleast_2d(np.asarray(points, dtype=float)) - pos
    x, y, z = rel @ right, rel @ up, rel @ forward
    out = np.full((len(rel), 2), np.nan)
    ahead = z > 1e-6
    if cam.orthographic:
        xn, yn = x, y
    else:
        xn = np.where(ahead, x / np.where(ahead, z, 1) * cam.frustum_near, np.nan)
        yn = np.where(ahead, y / np.where(ahead, z, 1) * cam.frustum_near, np.nan)
    half_h = (cam.frustum_top - cam.frustum_bottom) / 2
    mid = (cam.frustum_top + cam.frustum_bottom) / 2
    half_w = half_h * width / height  # mjv_updateScene sets the width from the aspect at render time
    u = (xn - cam.frustum_center) / half_w
    v = (yn - mid) / half_h
    out[:, 0] = (u + 1) / 2 * width
    out[:, 1] = (1 - v) / 2 * height
    if not cam.orthographic:
        out[~ahead] = np.nan
    return out


class _Path:
    """A travelled path, kept as points at least ``_TRAIL_SPACING`` apart."""

    def __init__(self, body: int, rgba):
        self.body = body
        self.rgba = np.array(rgba, np.float32)
        self.points: list[np.ndarray] = []

    def record(self, p: np.ndarray) -> None:
        if not self.points or np.linalg.norm(p - self.points[-1]) >= _TRAIL_SPACING:
            self.points.append(np.array(p, dtype=float))
            if len(self.points) > _MAX_TRAIL_POINTS:
                self.points = self.points[::2]


_ZERO3 = np.zeros(3)  # a new geom's size and position, before its connector sets them
_EYE9 = np.eye(3).ravel()
_DECOR = mujoco.mjtCatBit.mjCAT_DECOR
_LINE = mujoco.mjtGeom.mjGEOM_LINE


def _add_geom(scene: mujoco.MjvScene, kind, rgba) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, _ZERO3, _ZERO3, _EYE9, np.asarray(rgba, np.float32))
    g.category = _DECOR
    scene.ngeom += 1
    return g


def _add_polyline(scene: mujoco.MjvScene, points: np.ndarray, rgba, width: float) -> None:
    """Line-segment geoms (``width`` in pixels) joining ``points``, as many as the scene holds.

    A trail is hundreds of segments a frame, so this is :func:`_add_geom` inlined."""
    rgba = np.asarray(rgba, np.float32)
    rows = list(np.asarray(points, dtype=float))
    geoms, k = scene.geoms, scene.ngeom
    for i in range(min(len(rows) - 1, scene.maxgeom - k)):
        g = geoms[k + i]
        mujoco.mjv_initGeom(g, _LINE, _ZERO3, _ZERO3, _EYE9, rgba)
        g.category = _DECOR
        mujoco.mjv_connector(g, _LINE, width, rows[i], rows[i + 1])
        scene.ngeom = k + i + 1


def _add_arrow(scene: mujoco.MjvScene, start, end, rgba, width: float) -> None:
    g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_ARROW, rgba)
    if g is not None:
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, np.asarray(start, float), np.asarray(end, float))


class FramePainter:
    """The physics drawn into a scene: thrust arrows, cable colours, the drop line, the
    current, trails and the reference. Shared by the video and the viewer.

    Parameters
    ----------
    model : mujoco.MjModel
        Of the scene (names are read from it).
    hulls : sequence of str
    payload : bool
    thrust_limit : float
        N; a thruster at it is drawn red.
    tension_scale : float
        N at which a cable is drawn red; a slack cable is drawn ``colours.CABLE_SLACK``.
    reference : array (n, 2) or (n, 3), optional
        The leader's reference path, drawn at its depth.
    trails : bool
    faults : sequence of (hull index, thruster index 0-4, start s)
        Thrusters that fail (the scenario's ``[[faults]]``): each is drawn dark from its
        start on, a black disc over it and its site black.
    cable_breaks : sequence of (hull index, start s)
        Cables that break (the scenario's ``[[cable_faults]]``): each is hidden from its start on.
    """

    def __init__(self, model, hulls, payload: bool, *, thrust_limit: float, tension_scale: float,
                 reference=None, trails: bool = True, faults=(), cable_breaks=()):
        self.model = copy.copy(model)  # tendon colours change per frame: never on the caller's model
        self.hulls = tuple(hulls)
        self.payload = payload
        self.thrust_limit = float(thrust_limit)
        self.tension_scale = float(tension_scale)
        m = self.model
        # (n_hulls, n) thruster actuators and sites: 5 each for Minerva; a team with library
        # vehicles pads the hulls with fewer thrusters with -1 (lfmujoco.thrusters.thruster_ids)
        self._act, self._sites = thruster_ids(m, hulls)
        rot = np.empty(9)
        self._axes = np.zeros(self._sites.shape + (3,))  # thrust axis in the hull frame
        for idx, site in np.ndenumerate(self._sites):
            if site >= 0:
                mujoco.mju_quat2Mat(rot, m.site_quat[site])
                self._axes[idx] = rot.reshape(3, 3)[:, 2]
        # each thruster's limit (its arrow is 2 m long there): its forward ctrlrange where it has one
        act = np.maximum(self._act, 0)
        limited = m.actuator_ctrllimited[act].astype(bool) & (self._act >= 0)
        self._limits = np.where(limited, m.actuator_ctrlrange[act][..., 1], self.thrust_limit)
        boxes = [m.geom_size[m.geom(f"{h}/hull_collision").id] for h in hulls]
        self._tops = [float(box[2]) + 0.08 for box in boxes]  # m above each hull's centre
        self._bodies = [m.body(f"{h}/hull").id for h in hulls]
        self._tendons = [m.tendon(f"cable_{h}").id for h in hulls] if payload else []
        # each cable's tension sensors (two with a soft element: the rope's limit and its stop), summed
        self._tension = [cable_tension_sensors(m, h) for h in hulls] if payload else []
        self._payload_body = m.body("payload/container").id if payload else -1
        self._reference = None
        if reference is not None:
            ref = np.asarray(reference, dtype=float)
            ref = ref[np.all(np.isfinite(ref[:, :2]), axis=1), :2]
            self._reference = _simplify(ref, _REFERENCE_TOLERANCE)
        self.trails = trails
        self.faults = tuple((int(h), int(j), float(t)) for h, j, t in faults)
        self.cable_breaks = tuple((int(h), float(t)) for h, t in cable_breaks)  # (hull index, s): hidden from then on
        self._site_rgba = m.site_rgba.copy()  # the thrusters' own colours, restored when not failed
        self.paths = [_Path(b, colours.hull_rgba(i)) for i, b in enumerate(self._bodies)]
        self.path_labels = list(self.hulls)
        if payload:
            self.paths.append(_Path(self._payload_body, colours.PAYLOAD))
            self.path_labels.append("payload")

    def record(self, data) -> None:
        """Extend the travelled paths with the bodies' positions in ``data``."""
        for p in self.paths:
            p.record(data.xpos[p.body])

    def colour_cables(self, data) -> None:
        """Set each cable's colour from its tension, or the slack colour (before ``update_scene``)."""
        for t, adrs in zip(self._tendons, self._tension):
            tension = float(sum(data.sensordata[a] for a in adrs))
            self.model.tendon_rgba[t] = colours.cable_rgba(tension, self.tension_scale)
        for h, start in self.cable_breaks:  # a broken cable is gone (its length limit out of reach)
            if float(data.time) >= start - 1e-9:
                self.model.tendon_rgba[self._tendons[h], 3] = 0.0

    def failed(self, t: float) -> list[tuple[int, int]]:
        """(hull index, thruster index) of the thrusters failed at time ``t`` s."""
        return [(h, j) for h, j, start in self.faults if t >= start - 1e-9]

    def colour_thrusters(self, data) -> None:
        """Each failed thruster's site black (before ``update_scene``); the others their own colour."""
        if not self.faults:
            return
        rgba = self.model.site_rgba
        for h, j, _ in self.faults:
            rgba[self._sites[h, j]] = self._site_rgba[self._sites[h, j]]
        for h, j in self.failed(float(data.time)):
            rgba[self._sites[h, j]] = colours.THRUSTER_FAILED

    def thrusters(self, data):
        """(n_hulls, n) forces (N) and whether each is at its limit (padding: 0 N)."""
        f = np.where(self._act >= 0, data.ctrl[np.maximum(self._act, 0)], 0.0)
        return f, np.abs(f) >= self._limits * (1 - 1e-9)

    def add(self, scene: mujoco.MjvScene, data, current) -> None:
        """Append the decor geoms for ``data`` to ``scene``."""
        forces, at_limit = self.thrusters(data)
        for h, body in enumerate(self._bodies):
            R = data.xmat[body].reshape(3, 3)
            for j in range(forces.shape[1]):
                f = forces[h, j]
                if abs(f) < 1e-6:
                    continue
                site = self._sites[h, j]
                axis_local = self._axes[h, j]
                # The thrusters sit inside the hull: each arrow is drawn at the thruster's
                # (x, y) on a layer just above the hull (below it for a downward push).
                anchor = self.model.site_pos[site].copy()
                up = abs(axis_local[2]) > 0.5
                anchor[2] = (self._tops[h] if (not up or f > 0) else -self._tops[h])
                start = data.xpos[body] + R @ anchor
                direction = R @ axis_local * np.sign(f)
                end = start + direction * _ARROW_AT_LIMIT * min(abs(f) / self._limits[h, j], 1.0)
                rgba = colours.THRUST_SATURATED if at_limit[h, j] else colours.THRUST
                _add_arrow(scene, start, end, rgba, 0.04)
        for h, j in self.failed(float(data.time)):  # a failed thruster: a black disc over it, on the top layer
            body, site = self._bodies[h], self._sites[h, j]
            R = data.xmat[body].reshape(3, 3)
            anchor = self.model.site_pos[site].copy()
            anchor[2] = self._tops[h]
            g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, colours.THRUSTER_FAILED)
            if g is not None:
                g.size[:] = (0.11, 0.11, 0.015)
                g.pos[:] = data.xpos[body] + R @ anchor
                g.mat[:] = R
        centroid = np.mean([data.xpos[b] for b in self._bodies], axis=0)
        if self.payload:
            p = data.xpos[self._payload_body]
            _add_polyline(scene, np.array([p, [p[0], p[1], _SEABED_Z + 0.02]]), (0.85, 0.9, 0.95, 0.9), 1.5)
            g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (0.1, 0.1, 0.1, 0.55))
            if g is not None:
                g.size[:] = (0.35, 0.35, 0.005)
                g.pos[:] = (p[0], p[1], _SEABED_Z + 0.01)
        c = np.asarray(current, dtype=float)
        speed = float(np.linalg.norm(c))
        if speed > 1e-9:
            base = centroid + np.array([0.0, 0.0, 2.5])
            _add_arrow(scene, base, base + c / speed * min(_CURRENT_ARROW_PER_MPS * speed, 4.0), colours.CURRENT, 0.06)
        z = data.xpos[self._bodies[0]][2]
        if self._reference is not None:
            pts = np.column_stack([self._reference, np.full(len(self._reference), z)])
            _add_polyline(scene, pts, colours.REFERENCE, 2.0)
        if self.trails:
            for p in self.paths:
                if p.points:
                    _add_polyline(scene, np.array(p.points + [data.xpos[p.body]]), p.rgba, 2.0)


class LinkPainter:
    """The acoustic link's events drawn into a scene: for each follower, a translucent ghost
    of the hull it follows at the pose it believes (its target estimate), a pulse from that
    hull to the follower for each delivered message and a red flash for each lost one.

    Parameters
    ----------
    model : mujoco.MjModel
    hulls : sequence of str
        Leader first.
    targets : sequence of int
        ``result.geometry.targets``: the hull each hull follows (-1 for the leader).
    """

    def __init__(self, model, hulls, targets):
        self._bodies = [model.body(f"{h}/hull").id for h in hulls]
        self._box = np.array(model.geom_size[model.geom(f"{hulls[0]}/hull_collision").id], dtype=float)
        self.pairs = [(int(targets[i]), i) for i in range(1, len(hulls))]  # (sender, receiver) per follower

    @staticmethod
    def events(records, period: float) -> np.ndarray:
        """Per control period and follower: the believed pose of the hull it follows and the
        age (s) of the last delivered and the last lost message (NaN beyond ``_PULSE_S``).

        Parameters
        ----------
        records : structured ndarray
            ``result.records``; its ``follower`` field must carry ``target_estimate``,
            ``lost`` and ``delivered``.
        period : float
            Control period, s.

        Returns
        -------
        structured ndarray, shape (n_periods, n_followers)
            Fields ``x``, ``y``, ``psi`` (m, m, rad), ``pulse_age`` and ``flash_age`` (s).
        """
        fol = records["follower"]
        out = np.empty(fol.shape, dtype=_LINK_DTYPE)
        est = fol["target_estimate"]
        out["x"], out["y"], out["psi"] = est[..., 0], est[..., 1], est[..., 2]
        rows = np.arange(len(fol))[:, None]
        for field, happened in (("pulse_age", fol["delivered"] > 0), ("flash_age", fol["lost"])):
            last = np.maximum.accumulate(np.where(happened, rows, -1), axis=0)  # last period with the event
            age = (rows - last) * period
            out[field] = np.where((last >= 0) & (age < _PULSE_S), age, np.nan)
        return out

    def add(self, scene: mujoco.MjvScene, data, row) -> None:
        """Append one period's link geoms (``row``: one entry of :meth:`events` per follower)."""
        for (sender, receiver), ev in zip(self.pairs, row):
            target = self._bodies[sender]
            g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, colours.hull_rgba(sender)[:3] + (_GHOST_ALPHA,))
            if g is not None:
                c, s = math.cos(ev["psi"]), math.sin(ev["psi"])
                g.size[:] = self._box
                g.pos[:] = (ev["x"], ev["y"], data.xpos[target][2])
                g.mat[:] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            a, b = data.xpos[target], data.xpos[self._bodies[receiver]]
            for age, rgba in ((ev["pulse_age"], LINK_DELIVERED), (ev["flash_age"], LINK_LOST)):
                if not np.isfinite(age):
                    continue
                fade = 1.0 - age / _PULSE_S
                _add_polyline(scene, np.array([a, b]), rgba[:3] + (0.8 * fade,), 3.0)
                dot = _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, rgba[:3] + (fade,))
                if dot is not None:  # a pulse travels from sender to receiver; a loss flashes where it was heard
                    dot.size[:] = 0.25 if rgba is LINK_DELIVERED else 0.45 * fade + 0.15
                    dot.pos[:] = a + (b - a) * (age / _PULSE_S) if rgba is LINK_DELIVERED else b


class _FrameMaker:
    """One process's renderer, painter and overlay: frames from an ``MjData``.

    The serial recorder holds one; each worker of a parallel recorder holds its own, with
    its own GL context. Every argument is plain data, so that it can be sent to a worker.
    """

    def __init__(self, model, *, camera_id: int, resolution, speedup: float, current, hulls, payload: bool,
                 thrust_limit: float, tension_scale: float, reference, trails: bool, overlay: bool,
                 shadows: bool, samples: int, targets=None, faults=(), cable_breaks=()):
        self.resolution, self.speedup, self.overlay = tuple(resolution), float(speedup), bool(overlay)
        self._camera_id = int(camera_id)
        self._current = np.asarray(current, dtype=float)
        self.painter = FramePainter(model, hulls, payload, thrust_limit=thrust_limit, tension_scale=tension_scale,
                                    reference=reference, trails=trails, faults=faults, cable_breaks=cable_breaks)
        self.link = None if targets is None else LinkPainter(self.painter.model, hulls, targets)
        self._has_reference = reference is not None
        self._replayed = 0  # trail points recorded into the painter so far
        self._data = mujoco.MjData(self.painter.model)  # where logged states are restored
        model = self.painter.model
        w, h = self.resolution
        _gl.require_gl()
        saved = model.vis.quality.offsamples
        model.vis.quality.offsamples = samples
        try:
            self.renderer = mujoco.Renderer(model, height=h, width=w)
        finally:
            model.vis.quality.offsamples = saved
        # Closed by close(), else when this maker is collected, else at interpreter exit
        # before the modules are torn down: mujoco's Renderer.__del__, run after, found
        # OSMesa's module gone and printed an AttributeError (issue 37, item 8).
        self._close_renderer = weakref.finalize(self, self.renderer.close)
        self.gl_renderer = gl_renderer_string()
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        flags[mujoco.mjtRndFlag.mjRND_FOG] = True  # the water: colour deepens with distance
        flags[mujoco.mjtRndFlag.mjRND_HAZE] = True
        self._option = mujoco.MjvOption()
        self._option.tendongroup[:] = 1  # the cables are the only tendons: show every group
        self._option.flags[mujoco.mjtVisFlag.mjVIS_TENDON] = True
        self._buffer = np.empty((h, w, 3), np.uint8)
        self._font = None

    def replay_trails(self, points: np.ndarray) -> None:
        """Bring the travelled paths up to ``points`` (n_records, n_paths, 3), the positions
        recorded at each control period so far; earlier ones start over."""
        if len(points) < self._replayed:
            for p in self.painter.paths:
                p.points = []
            self._replayed = 0
        for row in points[self._replayed:]:
            for path, p in zip(self.painter.paths, row):
                path.record(p)
        self._replayed = len(points)

    def restore(self, snap, i: int):
        """Frame ``i`` of the logged states ``snap`` in this maker's ``MjData``."""
        d = self._data
        d.time = snap["time"][i]
        d.qpos[:], d.qvel[:], d.ctrl[:] = snap["qpos"][i], snap["qvel"][i], snap["ctrl"][i]
        mujoco.mj_forward(self.painter.model, d)  # kinematics, tendons, cameras, as at the period's end
        d.sensordata[:] = snap["sensordata"][i]  # the readings of the run itself (hydrodynamics included)
        return d

    def render(self, data, wall: float, extra: str, link_row=None, current=None) -> np.ndarray:
        """``data`` with the physics and the overlay: (height, width, 3) uint8.

        ``wall``: s of wall time since recording started; ``extra``: more panel lines;
        ``current``: the sea current of this frame (m/s, world), default the recording's."""
        r = self.renderer
        if current is not None:
            self._current = np.asarray(current, dtype=float)
        self.painter.colour_cables(data)
        self.painter.colour_thrusters(data)
        r.update_scene(data, camera=self._camera_id, scene_option=self._option)
        self.painter.add(r.scene, data, self._current)
        if self.link is not None and link_row is not None:
            self.link.add(r.scene, data, link_row)
        frame = r.render(out=self._buffer)
        if self.overlay:
            frame = self._draw_overlay(frame, data, wall, extra)
        return frame

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer = None
            self._close_renderer()  # the renderer's close(), once

    def _draw_overlay(self, frame: np.ndarray, data, wall: float, extra: str) -> np.ndarray:
        from PIL import Image, ImageDraw, ImageFont

        w, h = self.resolution
        pad = max(3, h // 100)
        if self._font is None:
            self._font = ImageFont.load_default(size=max(9, h // 34))
            self._small = ImageFont.load_default(size=max(8, h // 42))
            self._style = dict(stroke_width=max(1, h // 320), stroke_fill=(0, 0, 0))
            self._legend = self._make_legend(pad)
        img = Image.fromarray(frame)
        draw = ImageDraw.Draw(img, "RGBA")
        t = float(data.time)
        painter = self.painter
        lead = data.xpos[painter._bodies[0]]
        lines = [f"t = {t:6.1f} s   video x{self.speedup:g}   sim {t / wall:.0f}x real time" if wall > 0.5
                 else f"t = {t:6.1f} s   video x{self.speedup:g}",
                 f"depth {max(0.0, -lead[2]):.2f} m   seabed {lead[2] - _SEABED_Z:.1f} m below"]
        speed = float(np.linalg.norm(self._current))
        if speed > 1e-9:
            lines.append(f"current {speed:.2f} m/s towards {math.degrees(math.atan2(self._current[1], self._current[0])):.0f} deg")
        if extra:
            lines += extra.splitlines()
        text = "\n".join(lines)
        box = draw.multiline_textbbox((pad, pad), text, font=self._font)
        draw.rectangle((box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad), fill=(0, 0, 0, 140))
        draw.multiline_text((pad, pad), text, fill=(255, 255, 255), font=self._font)
        # hull labels at their projected positions
        scene = self.renderer.scene
        heads = np.array([data.xpos[b] + [0.0, 0.0, 0.6] for b in painter._bodies])
        for i, (name, (u, v)) in enumerate(zip(painter.hulls, project(heads, scene, w, h))):
            if np.isfinite(u) and 0 <= u < w and 0 <= v < h:
                colour = tuple(int(255 * c) for c in colours.hull_rgba(i)[:3])
                draw.text((u, v), name, fill=colour, font=self._small, anchor="mb", **self._style)
        self._scale_bar(draw, scene, lead, w, h, pad)
        if self._legend is not None:
            img.paste(self._legend, (pad, h - pad - self._legend.height), self._legend)
        return np.asarray(img)

    def _scale_bar(self, draw, scene, at, w, h, pad) -> None:
        """A bar of a round length in metres, measured at the leader's distance."""
        right = np.cross(np.array(scene.camera[0].forward), np.array(scene.camera[0].up))
        ends = project(np.array([at, at + right]), scene, w, h)
        px_per_m = float(np.linalg.norm(ends[1] - ends[0])) if np.all(np.isfinite(ends)) else 0.0
        if px_per_m <= 0:
            return
        metres = next((m for m in (1, 2, 5, 10, 20, 50) if m * px_per_m >= w / 8), 50)
        length = metres * px_per_m
        x1, y = w - pad - 2, h - pad - 4
        x0 = x1 - length
        draw.rectangle((x0 - pad, y - 16 - pad, x1 + pad, y + pad), fill=(0, 0, 0, 120))
        draw.line((x0, y, x1, y), fill=(255, 255, 255), width=3)
        draw.line((x0, y - 5, x0, y + 1), fill=(255, 255, 255), width=2)
        draw.line((x1, y - 5, x1, y + 1), fill=(255, 255, 255), width=2)
        draw.text(((x0 + x1) / 2, y - 4), f"{metres} m (at the leader)", fill=(255, 255, 255), font=self._small,
                  anchor="mb")

    def _make_legend(self, pad: int):
        """Hull colours, the reference, thrust arrows and the cables' colours (a slack
        cable's swatch, then the tension colour bar), as RGBA."""
        from PIL import Image, ImageDraw

        p = self.painter
        rows = [(n, p.paths[i].rgba) for i, n in enumerate(p.path_labels)]
        if self._has_reference:
            rows.insert(0, ("reference", colours.REFERENCE))
        one_limit = bool(np.all(p._limits == p.thrust_limit))  # else each thruster's own (library vehicles)
        rows += [(f"thrust, {_ARROW_AT_LIMIT:g} m = {p.thrust_limit:g} N" if one_limit
                  else f"thrust, {_ARROW_AT_LIMIT:g} m = its limit", colours.THRUST),
                 ("thrust at limit", colours.THRUST_SATURATED)]
        if self.link is not None:
            rows += [("belief of the hull followed", colours.hull_rgba(0)[:3] + (_GHOST_ALPHA,)),
                     ("message delivered", LINK_DELIVERED), ("message lost", LINK_LOST)]
        line = self._small.size + pad
        swatch = 3 * pad + 8
        bar = p.payload
        label_w = max(int(self._small.getlength(n)) for n, _ in rows)
        scale_label = f"cable 0-{p.tension_scale:.0f} N"
        # the slack swatch as wide as its word: on the bar's row, not a row of its own (at a
        # small resolution each row takes a tenth of the frame)
        slack_w = int(self._small.getlength("slack")) if bar else 0
        width = swatch + pad + max(label_w, int(self._small.getlength(scale_label)) if bar else 0) + 3 * pad
        if bar:
            width = max(width, slack_w + int(self._small.getlength(scale_label)) + 4 * pad)
        height = line * len(rows) + (2 * line if bar else 0) + pad
        legend = Image.new("RGBA", (width, height), (0, 0, 0, 130))
        draw = ImageDraw.Draw(legend)
        for i, (name, rgba) in enumerate(rows):
            colour = tuple(int(255 * c) for c in rgba[:3])
            y = pad // 2 + i * line + line // 2
            draw.line([(pad, y), (pad + swatch, y)], fill=colour, width=3)
            draw.text((2 * pad + swatch, y), name, fill=(255, 255, 255), font=self._small, anchor="lm")
        if bar:
            y0 = pad // 2 + len(rows) * line + 2
            draw.rectangle([(pad, y0), (pad + slack_w - 1, y0 + line // 2)],
                           fill=tuple(int(255 * v) for v in colours.CABLE_SLACK[:3]))
            draw.text((pad, y0 + line // 2 + 1), "slack", fill=(255, 255, 255), font=self._small)
            x0 = 2 * pad + slack_w  # the tension bar, from a taut cable's light grey on
            n = width - pad - x0
            for x in range(n):
                c = colours.tension_rgba(x / max(1, n - 1))
                draw.line([(x0 + x, y0), (x0 + x, y0 + line // 2)], fill=tuple(int(255 * v) for v in c[:3]))
            draw.text((x0, y0 + line // 2 + 1), scale_label, fill=(255, 255, 255), font=self._small)
        return legend


class VideoRecorder:
    """Record a run to an H.264 MP4, one frame every ``speedup / fps`` seconds of sim time.

    Pass :meth:`on_step` to :func:`lfmujoco.loop.simulate`; it draws run 0 of the
    simulation. The renderer and the encoder start with the first frame; :meth:`close`
    (or leaving ``with``) stops both.

    Frames are taken at control-period resolution: frame ``i`` (target sim time
    ``i * speedup / fps``) shows the state at the first control-period boundary at or
    after that time; frame 0 shows the state after the first period.

    Parameters
    ----------
    sim : Simulation, Scene or mujoco.MjModel
        What to check the arguments against (cameras, offscreen buffer).
    path : str or Path
        Output ``.mp4``; its folder must exist. Overwritten.
    resolution : (int, int)
        Width, height in pixels: even (H.264 4:2:0) and within the model's offscreen buffer.
    fps : float
        Frames per second of the video, > 0.
    speedup : float
        Sim seconds per video second, > 0.
    camera : str
        ``"tracking"``, ``"top"``, ``"side"``, ``"payload"``, or a camera of the model.
    scenario : Scenario, optional
        Gives the reference path, the current, the thrust limit and the tension scale.
    reference : array (n, 2) or (n, 3), optional
        Reference path (x, y[, psi]), m; default the scenario's.
    overlay : bool
        Draw the panel, labels, legends and scale bar.
    overlay_text : callable(k) -> str, optional
        Extra panel lines for control step ``k``.
    trails : bool
        Draw the hulls' and payload's travelled paths.
    shadows : bool
        Shadow mapping (about 3x the cost of a frame under OSMesa).
    samples : int
        Multisample anti-aliasing samples, 0 (off) to 16.
    crf : int
        x264 constant rate factor, 0 (lossless) to 51; 23 is x264's default.
    progress : bool
        Show a frame counter on stderr.
    quiet : bool
        Do not print the OpenGL renderer when recording starts.
    render_jobs : int
        Processes rendering the frames, >= 1. With 1 they are rendered in this process;
        with more, each worker has its own GL context and takes ranges of frames. Either
        way the frames are rendered, identically, from the states logged by
        :meth:`on_step`, when the recording closes (or from :meth:`render_in_background`
        on), and encoded in order into one MP4. The workers start with the recording,
        so that their start-up overlaps the simulation; under a software GL (llvmpipe),
        each uses ``cores // render_jobs`` rasteriser threads (``LP_NUM_THREADS``, unless
        it is set already), so that together they fill the cores once, not once each.
    """

    def __init__(self, sim, path, *, resolution=(640, 480), fps: float = 25, speedup: float = 5.0,
                 camera: str = "tracking", scenario=None, reference=None, overlay: bool = True,
                 overlay_text: Callable[[int], str] | None = None, trails: bool = True, shadows: bool = False,
                 samples: int = 0, crf: int = 23, progress: bool = True, quiet: bool = False,
                 render_jobs: int = 1):
        model = _model_of(sim)
        self.render_jobs = validation.integer(render_jobs, "render_jobs", minimum=1)
        self._check_output(path, resolution, fps, speedup, samples, crf, overlay_text)
        self.camera = CAMERAS.get(camera, camera) if isinstance(camera, str) else camera
        self._check_model(model)
        self.scenario = scenario
        if reference is None and scenario is not None:
            reference = display_reference(scenario)
        if reference is not None:
            ref = np.asarray(reference, dtype=float)
            if ref.ndim != 2 or ref.shape[1] not in (2, 3) or len(ref) < 2:
                raise ValueError(f"reference must be an (n, 3) or (n, 2) array with n >= 2, got shape {ref.shape}")
        self._reference = reference
        self.overlay, self.overlay_text, self.trails = bool(overlay), overlay_text, bool(trails)
        self.shadows, self.samples, self.crf = bool(shadows), int(samples), int(crf)
        self.progress, self.quiet = bool(progress), bool(quiet)
        self.frames_written = 0
        self.frame_times: list[float] = []
        self.gl_renderer: str | None = None
        self._renderer: mujoco.Renderer | None = None  # the serial maker's renderer (render_jobs = 1)
        self._model: mujoco.MjModel | None = None  # the model it draws (its cables recoloured per frame)
        self._painter: FramePainter | None = None  # whose paths say which bodies leave trails
        self._maker: _FrameMaker | None = None  # the in-process renderer (render_jobs = 1)
        self._maker_args: dict | None = None  # what every renderer is made with, once recording starts
        self._model_arg: mujoco.MjModel | None = None
        self._pool = None  # the render workers (render_jobs > 1)
        self._worker_file: str | None = None  # what they draw, pickled, until they are shut down
        self._ready: list = []  # one future per worker: its GL renderer string, once it can draw
        self._background: threading.Thread | None = None  # rendering and encoding, from render_in_background
        self._background_error: BaseException | None = None
        self._stop = threading.Event()  # set by close(stop=True): the background encoding ends early
        self._writer = None
        self._closed = False
        self._states: list[tuple] = []  # per rendered frame: time, qpos, qvel, ctrl, sensordata, k, due, wall, extra, n_trail, current
        self._trail: list[np.ndarray] = []  # per control period: (n_paths, 3) positions of the bodies leaving trails
        self._link: np.ndarray | None = None  # LinkPainter.events of the run, once draw_link is called
        self._targets: tuple[int, ...] = ()
        self._wall0 = 0.0

    def _check_output(self, path, resolution, fps, speedup, samples, crf, overlay_text) -> None:
        """Check the video's file and encoding options; set ``path``, ``resolution``, ``fps``, ``speedup``."""
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ValueError(f"path must end in .mp4 (H.264 MP4), got {str(path)!r}")
        if not self.path.parent.is_dir():
            raise ValueError(f"path {str(path)!r}: folder {str(self.path.parent)!r} does not exist")
        try:
            width, height = resolution
        except (TypeError, ValueError):
            raise ValueError(f"resolution must be (width, height) in pixels, got {resolution!r}") from None
        for v in (width, height):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
                raise ValueError(f"resolution must be two positive integers (width, height), got {resolution!r}")
        if width % 2 or height % 2:
            raise ValueError(f"resolution must have an even width and height for H.264 (4:2:0), got {width}x{height}")
        self.resolution = (int(width), int(height))
        for name, v in (("fps", fps), ("speedup", speedup)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"{name} must be a number > 0, got {v!r}")
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        self.fps, self.speedup = float(fps), float(speedup)
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 0 <= samples <= 16:
            raise ValueError(f"samples must be an integer in [0, 16], got {samples!r}")
        if isinstance(crf, bool) or not isinstance(crf, (int, np.integer)) or not 0 <= crf <= 51:
            raise ValueError(f"crf must be an integer in [0, 51], got {crf!r}")
        if overlay_text is not None and not callable(overlay_text):
            raise ValueError(f"overlay_text must be a callable k -> str or None, got {overlay_text!r}")

    def _check_model(self, model: mujoco.MjModel) -> int:
        """Camera id of ``self.camera`` in ``model``, after checking the resolution fits."""
        w, h = self.resolution
        ow, oh = model.vis.global_.offwidth, model.vis.global_.offheight
        if w > ow or h > oh:
            raise ValueError(f"resolution {w}x{h} exceeds the model's offscreen buffer {ow}x{oh} "
                             "(<visual><global offwidth offheight>)")
        names = [model.camera(i).name for i in range(model.ncam)]
        if not isinstance(self.camera, str) or self.camera not in names:
            offered = [k for k, v in CAMERAS.items() if v in names]
            if self.camera == CAMERAS["payload"]:
                raise ValueError("camera 'payload' follows the payload, and this scene has none; use one of "
                                 f"{offered}")
            raise ValueError(f"camera must be one of {offered}, got {self.camera!r}")
        return names.index(self.camera)

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- recording ----------------------------------------------------------------
    def frames_due(self, t: float) -> int:
        """How many frames a video up to sim time ``t`` (s) holds: i * speedup / fps <= t."""
        return int(math.floor(t * self.fps / self.speedup + 1e-9)) + 1

    def on_step(self, sim, k: int) -> None:
        """Log the state of the frames due by the simulation's time. For ``simulate(on_step=...)``.

        The frames are rendered from these states, and encoded, by :meth:`close`."""
        if self._closed or self._background is not None:
            raise RuntimeError(f"VideoRecorder for {str(self.path)!r} is closed")
        data = sim.data(0)
        t = float(data.time)
        if self._maker_args is None:
            self._start(sim)
        elif sim.model is not self._source:
            raise ValueError("on_step got a simulation other than the one this recording started with")
        if self.trails:
            self._trail.append(np.array([data.xpos[p.body] for p in self._painter.paths]))
        due = self.frames_due(t) - len(self.frame_times)
        if due <= 0:
            return
        extra = str(self.overlay_text(k)) if self.overlay and self.overlay_text is not None else ""
        current = getattr(sim, "current", None)  # the sea current as it is now (lfmujoco.sea), run 0's
        current = self._maker_args["current"] if current is None else np.asarray(current, dtype=float).reshape(-1, 3)[0]
        self._states.append((t, data.qpos.copy(), data.qvel.copy(), data.ctrl.copy(), data.sensordata.copy(), k,
                             due, _clock() - self._wall0, extra, len(self._trail), current))
        self.frame_times += [t] * due

    def _start(self, sim) -> None:
        model = _model_of(sim)
        self._source = model
        camera_id = self._check_model(model)
        scene_info = getattr(sim, "scene", sim)
        sc = self.scenario
        self._maker_args = dict(
            camera_id=camera_id, resolution=self.resolution, speedup=self.speedup,
            current=np.array(sc.current if sc is not None else (0.0, 0.0, 0.0), dtype=float),
            hulls=tuple(getattr(scene_info, "hulls", ())), payload=bool(getattr(scene_info, "payload", False)),
            thrust_limit=float(sc.thrust_limit) if sc is not None else float(model.actuator_ctrlrange[0, 1]),
            tension_scale=_tension_scale(scene_info), reference=self._reference, trails=self.trails,
            overlay=self.overlay, shadows=self.shadows, samples=self.samples, faults=_painted_faults(sc, scene_info),
            cable_breaks=_painted_breaks(sc, scene_info))
        self._model_arg = model
        self._wall0 = _clock()
        if self.render_jobs == 1:
            self._use_maker(_FrameMaker(model, **self._maker_args))
        else:
            self._painter = FramePainter(model, self._maker_args["hulls"], self._maker_args["payload"],
                                         thrust_limit=1.0, tension_scale=1.0)  # which bodies leave trails
            self._start_workers()  # they import and make their GL contexts while the simulation runs

    def _start_workers(self) -> None:
        """The render worker processes, each with its own GL context, started when recording
        starts. They are spawned with SIGINT ignored, which they keep: a Ctrl-C at the
        terminal reaches this process alone (a worker interrupted half started printed a
        traceback), and this process shuts them down. What they draw (the model and the
        painter's arguments, megabytes) waits for them in a file: handed through the spawn
        pipe, it held this process, and the simulation, until each worker had started."""
        import concurrent.futures
        import multiprocessing

        threads = max(1, (os.cpu_count() or 1) // self.render_jobs)
        fd, self._worker_file = tempfile.mkstemp(prefix="lfmujoco-render-", suffix=".pickle")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump((self._model_arg, self._maker_args), fh, protocol=pickle.HIGHEST_PROTOCOL)
        self._pool = concurrent.futures.ProcessPoolExecutor(
            self.render_jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_start,
            initargs=(self._worker_file, threads))
        with _sigint_ignored():
            self._ready = [self._pool.submit(_worker_ready) for _ in range(self.render_jobs)]

    def _use_maker(self, maker: "_FrameMaker") -> None:
        self._maker = maker
        self._renderer, self._painter, self._model = maker.renderer, maker.painter, maker.painter.model
        self.gl_renderer = maker.gl_renderer

    def draw_link(self, records) -> None:
        """Draw the acoustic link's events from a run's ``result.records`` (before :meth:`close`).

        A run without a real link (no ``target_estimate`` in ``records["follower"]``) is
        drawn as without this call. ``records`` must be of the run this recorder logged."""
        fol = records["follower"] if "follower" in records.dtype.names else None
        if fol is None or "target_estimate" not in fol.dtype.names:
            return
        if self.scenario is None:
            raise ValueError("draw_link needs the recorder's scenario (its control period and team)")
        from lfmujoco.team import team_geometry

        self._link = LinkPainter.events(records, self.scenario.control_period)
        self._targets = tuple(int(t) for t in team_geometry(self.scenario).targets)

    def render_frame(self, data, k: int = 0) -> np.ndarray:
        """Render ``data`` with the physics and the overlay: (height, width, 3) uint8.

        Only after recording has started (the first ``on_step``), and with ``render_jobs = 1``."""
        if self._maker is None:
            raise RuntimeError("render_frame needs a started recording with render_jobs = 1: call on_step first")
        if self.trails and self._trail:
            self._maker.replay_trails(np.asarray(self._trail))
        extra = str(self.overlay_text(k)) if self.overlay and self.overlay_text is not None else ""
        return self._maker.render(data, _clock() - self._wall0, extra)

    def _logged(self) -> dict:
        """The logged states as arrays, one row per rendered frame."""
        names = ("time", "qpos", "qvel", "ctrl", "sensordata", "k", "due", "wall", "extra", "n_trail", "current")
        cols = list(zip(*self._states)) if self._states else [()] * len(names)
        snap = {n: (list(c) if n == "extra" else np.array(c)) for n, c in zip(names, cols)}
        n_paths = len(self._painter.paths) if self._painter is not None else 0
        snap["trail"] = np.asarray(self._trail, dtype=float).reshape(len(self._trail), n_paths, 3)
        snap["link"] = None
        if self._link is not None and len(self._states):
            snap["link"] = self._link[np.minimum(snap["k"], len(self._link) - 1)]
        return snap

    def frames(self):
        """Each logged frame rendered, in order: (frame (height, width, 3) uint8, repeats).

        With ``render_jobs`` > 1 the frames come from the worker processes, each taking
        ``_FRAMES_PER_TASK`` consecutive frames at a time; at most two ranges per worker
        are in flight, so memory stays bounded whatever the run's length."""
        snap = self._logged()
        n = len(snap["due"])
        if self.render_jobs == 1:
            maker = self._maker
            if self._link is not None:
                maker.link = LinkPainter(maker.painter.model, maker.painter.hulls, self._targets)
            for i in range(n):
                yield _render_logged(maker, snap, i), int(snap["due"][i])
            return
        w, h = self.resolution
        for future in self._ready:  # the workers started with the recording (_start)
            self.gl_renderer = future.result()
        targets = self._targets if self._link is not None else None
        starts = range(0, n, _FRAMES_PER_TASK)
        pending = []
        for start in list(starts) + [None] * (2 * self.render_jobs):
            if start is not None:
                pending.append((start, self._pool.submit(_worker_render, _task(snap, start, _FRAMES_PER_TASK),
                                                         targets)))
            if pending and (start is None or len(pending) >= 2 * self.render_jobs):
                first, future = pending.pop(0)
                frames = np.frombuffer(future.result(), np.uint8).reshape(-1, h, w, 3)
                for j, frame in enumerate(frames):
                    yield frame, int(snap["due"][first + j])

    def _open_writer(self) -> None:
        import imageio_ffmpeg

        w, h = self.resolution
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path), (w, h), fps=Fraction(self.fps).limit_denominator(1001), codec="libx264", quality=None,
            macro_block_size=2, ffmpeg_log_level="error", output_params=["-crf", str(self.crf), "-preset", "veryfast"],
        )
        self._writer.send(None)  # start ffmpeg
        if not self.quiet:
            workers = f", {self.render_jobs} render workers" if self.render_jobs > 1 else ""
            print(f"video: OpenGL renderer {self.gl_renderer!r} ({select_gl()}), {w}x{h}, {self.fps:g} fps, "
                  f"x{self.speedup:g}{workers} -> {self.path}", file=sys.stderr)

    # -- closing --------------------------------------------------------------------
    def render_in_background(self) -> None:
        """Render and encode the logged frames on a thread of this process from now on, so
        that the caller can do other work meanwhile (the CLI draws its figures while the
        workers render); :meth:`close` waits for it. Recording ends here (:meth:`on_step`
        refuses). With ``render_jobs = 1`` the frames are rendered by :meth:`close`, as
        the serial renderer's GL context belongs to this thread."""
        if self._closed or self._background is not None:
            raise RuntimeError(f"VideoRecorder for {str(self.path)!r} is closed or already rendering")
        if self.render_jobs == 1 or self._maker_args is None:
            return
        self._background = threading.Thread(target=self._encode_in_background, name="lfmujoco-video", daemon=True)
        self._background.start()

    def _encode_in_background(self) -> None:
        try:
            self._encode(until_interrupted=True)
        except BaseException as exc:  # re-raised by close()
            self._background_error = exc

    def close(self, *, stop: bool = False) -> None:
        """Render the logged frames, finish the MP4 and free the renderers. Safe to call more than once.

        ``stop``: end a background rendering (:meth:`render_in_background`) at the next
        frame (after the first), keeping the frames encoded so far (the CLI does so when
        interrupted).
        Without it, a Ctrl-C under the CLI's handler (:mod:`lfmujoco.interrupt`) ends the
        rendering, in the background or here, at the next frame the same way; the caller
        sees :func:`lfmujoco.interrupt.requested`. With it, the frames logged so far are
        all rendered here (the video of an interrupted simulation)."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._background is not None:
                if stop:
                    self._stop.set()
                self._background.join()
                if self._background_error is not None:
                    raise self._background_error
            elif self._maker_args is not None:
                self._encode(until_interrupted=not stop)
        finally:
            if self._background is not None and self._background.is_alive():
                self._stop.set()  # the wait was interrupted (Ctrl-C): the thread stops at its next frame
            if self._pool is not None:
                pool, self._pool = self._pool, None
                pool.shutdown(wait=True, cancel_futures=True)
            if self._worker_file is not None:
                Path(self._worker_file).unlink(missing_ok=True)
                self._worker_file = None
            if self._maker is not None:
                maker, self._maker, self._renderer = self._maker, None, None
                maker.close()

    def _encode(self, *, until_interrupted: bool) -> None:
        """Render and encode the logged frames; ``until_interrupted``: stop at the next frame
        once :func:`lfmujoco.interrupt.requested` (as at :attr:`_stop`), keeping those encoded.

        A stopped video still gets its first frame: a stop that came before the workers'
        first frames (a Ctrl-C right after the simulation) left no MP4 at all, where the
        CLI promises a ``video.partial.mp4``."""
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(desc="video", unit="frame", total=len(self.frame_times), position=1, leave=False,
                       mininterval=0.5)
        try:
            for frame, repeats in self.frames():
                stopped = self._stop.is_set() or (until_interrupted and interrupt.requested())
                if stopped and self.frames_written:
                    break
                if self._writer is None:
                    self._open_writer()  # once the first frame is rendered: the workers' renderer is known
                for _ in range(repeats):
                    self._writer.send(frame)
                    self.frames_written += 1
                if bar is not None:
                    bar.update(repeats)
        finally:
            if self._writer is not None:
                writer, self._writer = self._writer, None
                writer.close()  # flushes and waits for ffmpeg
            if bar is not None:
                bar.close()

    @property
    def closed(self) -> bool:
        return self._closed


def _render_logged(maker: _FrameMaker, snap: dict, i: int) -> np.ndarray:
    """Frame ``i`` of the logged states ``snap`` (see :meth:`VideoRecorder._logged`)."""
    if snap["trail"].shape[1]:
        maker.replay_trails(snap["trail"][: snap["n_trail"][i]])
    link = None if snap["link"] is None else snap["link"][i]
    current = snap["current"][i] if "current" in snap and len(snap["current"]) else None
    return maker.render(maker.restore(snap, i), float(snap["wall"][i]), snap["extra"][i], link, current)


def _task(snap: dict, start: int, count: int) -> dict:
    """Frames ``start`` to ``start + count`` of ``snap``, with the trail points they need, for a worker."""
    end = min(start + count, len(snap["due"]))
    part = {n: v[start:end] for n, v in snap.items() if n not in ("trail", "link")}
    part["trail"] = snap["trail"][: snap["n_trail"][end - 1]] if len(snap["trail"]) else snap["trail"]
    part["link"] = None if snap["link"] is None else snap["link"][start:end]
    return part


_WORKER: _FrameMaker | None = None  # a render worker process's own renderer


def _worker_start(path: str, threads: int = 1) -> None:
    global _WORKER
    os.environ.setdefault("LP_NUM_THREADS", str(threads))  # llvmpipe's rasteriser threads, read at context creation
    with open(path, "rb") as fh:
        model, maker_args = pickle.load(fh)
    _WORKER = _FrameMaker(model, **maker_args)


class _sigint_ignored:
    """SIGINT ignored while processes are spawned (they inherit it); a no-op off the main thread."""

    def __enter__(self):
        self._changed = threading.current_thread() is threading.main_thread()
        if self._changed:
            self._saved = signal.signal(signal.SIGINT, signal.SIG_IGN)
        return self

    def __exit__(self, *exc) -> None:
        if self._changed:  # a handler installed outside Python reads None: the default then
            signal.signal(signal.SIGINT, signal.SIG_DFL if self._saved is None else self._saved)


def _worker_ready() -> str:
    return _WORKER.gl_renderer


def _worker_render(part: dict, targets) -> bytes:
    """A range of frames rendered in a worker, as one buffer of (n, height, width, 3) uint8."""
    maker = _WORKER
    if targets is not None and maker.link is None:
        maker.link = LinkPainter(maker.painter.model, maker.painter.hulls, targets)
    return b"".join(_render_logged(maker, part, i).tobytes() for i in range(len(part["due"])))


def _painted_breaks(sc, scene) -> tuple:
    """(hull index, start s) of the scenario's ``[[cable_faults]]``, for the painter."""
    hulls = tuple(getattr(scene, "hulls", ()))
    if sc is None or not getattr(sc, "cable_faults", ()) or not getattr(scene, "payload", False):
        return ()
    return tuple((hulls.index(f.hull), float(f.start_s)) for f in sc.cable_faults if f.hull in hulls)


def _painted_faults(sc, scene) -> tuple:
    """(hull index, thruster index 0-4, start s) of the scenario's thruster faults, for the painter."""
    hulls = tuple(getattr(scene, "hulls", ()))
    if sc is None or not getattr(sc, "faults", ()):
        return ()
    return tuple((hulls.index(f.hull), f.thruster - 1, float(f.start_s)) for f in sc.faults
                 if f.hull in hulls and getattr(f, "thruster", None) is not None)


def _tension_scale(scene) -> float:
    """N at which a cable is drawn red: three times its share of the payload's net weight,
    at least 100 N, rounded up to 50 N."""
    p = getattr(scene, "payload_params", None)
    water = getattr(scene, "water", None)
    n = len(getattr(scene, "hulls", ())) or 1
    if p is None or water is None:
        return 100.0
    net = abs(p.dry_mass(water) - p.displaced_mass(water)) * water.gravity
    return float(max(100.0, math.ceil(3 * net / n / 50.0) * 50.0))


def benchmark_render(n_frames: int = 100, resolution=(640, 480), render_jobs: int = 1, *,
                     render_only: bool = True, **recorder_options) -> dict:
    """Frames per second of the video path alone: rendering only, and rendering + encoding.

    The two-hull payload scene is driven forward once beforehand and its states are
    replayed, so neither figure includes physics: the render floor. Each timing runs
    from the first frame's state (with ``render_jobs`` > 1, the workers start there) to
    the last frame rendered, or to the closed file.

    Parameters
    ----------
    n_frames : int
    resolution : (int, int)
    render_jobs : int
        As :class:`VideoRecorder`.
    render_only : bool
        Also time the rendering without the encoder (``render_fps``).

    Returns
    -------
    dict
        ``backend``, ``gl_renderer``, ``resolution``, ``frames``, ``render_jobs``,
        ``render_fps`` (if ``render_only``), ``render_encode_fps`` and ``frames_written``.
    """
    from lfmujoco.scenario import load_scenario
    from lfmujoco.scene import scene_for
    from lfmujoco.sim import Simulation

    n_frames = validation.integer(n_frames, "n_frames", minimum=1)
    sc = load_scenario("current")
    scene = scene_for(sc)
    sim = Simulation(scene)
    states = np.empty((n_frames, sim.model.nq))
    ctrl = np.empty((n_frames, sim.model.nu))
    with sim:
        sim.reset()
        sim.set_thrust("leader", [10.0, 5.0, 0.0, 40.0, 35.0])
        sim.set_thrust("follower", [-5.0, 5.0, 0.0, 300.0, 40.0])
        for i in range(n_frames):
            sim.step(10)  # 0.1 s between frames
            states[i], ctrl[i] = sim._qpos[0], sim._ctrl[0]
    fps = 25.0
    opts = dict(progress=False, quiet=True, scenario=sc, fps=fps, speedup=fps * 0.1) | recorder_options
    result = {"backend": select_gl(), "resolution": tuple(resolution), "frames": int(n_frames),
              "render_jobs": int(render_jobs)}

    class _Replay:
        def __init__(self):
            self.model, self.scene, self.hulls = sim.model, scene, scene.hulls
            self._d = mujoco.MjData(sim.model)

        def data(self, run=0):
            return self._d

    def replay(rec: VideoRecorder, encode: bool) -> float:
        rp = _Replay()
        t0 = time.perf_counter()
        for i in range(n_frames):
            rp._d.qpos[:], rp._d.ctrl[:] = states[i], ctrl[i]
            rp._d.time = i * 0.1
            mujoco.mj_forward(sim.model, rp._d)  # kinematics, tendons, sensors, cameras
            rec.on_step(rp, i)
        if encode:
            rec.close()
        else:
            for _ in rec.frames():
                pass
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        if render_only:
            with VideoRecorder(sim, Path(tmp) / "render.mp4", resolution=resolution, render_jobs=render_jobs,
                               **opts) as rec:
                result["render_fps"] = n_frames / replay(rec, encode=False)
                rec._states.clear()  # nothing left to encode
        with VideoRecorder(sim, Path(tmp) / "encode.mp4", resolution=resolution, render_jobs=render_jobs,
                           **opts) as rec:
            result["render_encode_fps"] = n_frames / replay(rec, encode=True)
            result["frames_written"] = rec.frames_written
            result["gl_renderer"] = rec.gl_renderer
    return result


if __name__ == "__main__":
    for key, value in benchmark_render().items():
        print(f"{key:>18}: {value:.1f}" if isinstance(value, float) else f"{key:>18}: {value}")
