"""What a video frame and the viewer draw into the 3-D scene: the physics as decor geoms.

:class:`FramePainter` draws one arrow per thruster (as long as its force, pink at its
limit), colours the cables by tension (a slack one cyan, a broken one hidden), drops a
line from the payload to the seabed, shows the current as an arrow above the team, and
draws the reference path and the paths travelled. :class:`LinkPainter` draws the
acoustic link's events. Both append geoms to a ``mujoco.MjvScene`` after
``mjv_updateScene``: the offscreen video's (:mod:`lfmujoco.render.frames`) and the
interactive viewer's user scene (:mod:`lfmujoco.viewer`).

The functions below them read, from a scenario and its scene, what the painters are
given: the reference as drawn, the faults, the cable breaks and the tension scale.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from lfmujoco import colours
from lfmujoco._mujoco import mujoco
from lfmujoco.controllers.trajectory import ReferencePath
from lfmujoco.scene import cable_tension_sensors
from lfmujoco.thrusters import thruster_ids

__all__ = ["FramePainter", "LinkPainter", "display_reference", "tension_scale", "painted_faults", "painted_breaks",
           "LINK_DELIVERED", "LINK_LOST", "ARROW_AT_LIMIT", "GHOST_ALPHA", "SEABED_Z"]

_TRAIL_SPACING = 0.2  # m, least distance between stored points of a travelled path
_REFERENCE_TOLERANCE = 0.02  # m, largest deviation of the simplified reference polyline
_MAX_TRAIL_POINTS = 600  # per path; beyond it every other point is dropped
ARROW_AT_LIMIT = 2.0  # m, a thrust arrow's length at the thrust limit (the legend says so)
_CURRENT_ARROW_PER_MPS = 5.0  # m of arrow per m/s of current
SEABED_Z = -20.0  # m, models/scene.xml (the drop line ends there; the panel gives the height above it)
_PULSE_S = 0.6  # s, how long a delivered message's pulse or a lost one's flash is drawn
GHOST_ALPHA = 0.3  # opacity of a follower's belief of the hull it follows (the legend's swatch too)
LINK_DELIVERED = (0.3, 0.85, 1.0, 1.0)  # cyan: a message heard
LINK_LOST = (1.0, 0.15, 0.1, 1.0)  # red: a message lost
_LINK_DTYPE = np.dtype([("x", float), ("y", float), ("psi", float), ("pulse_age", float), ("flash_age", float)])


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

    @property
    def bodies(self) -> list[int]:
        """Each hull's body id in :attr:`model`, leader first (the overlay labels them)."""
        return self._bodies

    @property
    def limits(self) -> np.ndarray:
        """(n_hulls, n) N, each thruster's limit: its arrow is ``ARROW_AT_LIMIT`` long there."""
        return self._limits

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
                end = start + direction * ARROW_AT_LIMIT * min(abs(f) / self._limits[h, j], 1.0)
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
            _add_polyline(scene, np.array([p, [p[0], p[1], SEABED_Z + 0.02]]), (0.85, 0.9, 0.95, 0.9), 1.5)
            g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (0.1, 0.1, 0.1, 0.55))
            if g is not None:
                g.size[:] = (0.35, 0.35, 0.005)
                g.pos[:] = (p[0], p[1], SEABED_Z + 0.01)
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
            g = _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, colours.hull_rgba(sender)[:3] + (GHOST_ALPHA,))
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


def painted_breaks(sc, scene) -> tuple:
    """(hull index, start s) of the scenario's ``[[cable_faults]]``, for the painter."""
    hulls = tuple(getattr(scene, "hulls", ()))
    if sc is None or not getattr(sc, "cable_faults", ()) or not getattr(scene, "payload", False):
        return ()
    return tuple((hulls.index(f.hull), float(f.start_s)) for f in sc.cable_faults if f.hull in hulls)


def painted_faults(sc, scene) -> tuple:
    """(hull index, thruster index 0-4, start s) of the scenario's thruster faults, for the painter."""
    hulls = tuple(getattr(scene, "hulls", ()))
    if sc is None or not getattr(sc, "faults", ()):
        return ()
    return tuple((hulls.index(f.hull), f.thruster - 1, float(f.start_s)) for f in sc.faults
                 if f.hull in hulls and getattr(f, "thruster", None) is not None)


def tension_scale(scene) -> float:
    """N at which a cable is drawn red: three times its share of the payload's net weight,
    at least 100 N, rounded up to 50 N."""
    p = getattr(scene, "payload_params", None)
    water = getattr(scene, "water", None)
    n = len(getattr(scene, "hulls", ())) or 1
    if p is None or water is None:
        return 100.0
    net = abs(p.dry_mass(water) - p.displaced_mass(water)) * water.gravity
    return float(max(100.0, math.ceil(3 * net / n / 50.0) * 50.0))
