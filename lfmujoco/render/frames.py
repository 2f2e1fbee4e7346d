"""One process's renderer: its GL context, the painters and the overlay, frames from logged states.

Frames are rendered with :class:`mujoco.Renderer` on the backend :mod:`lfmujoco._gl`
chooses when the renderer is made (EGL with a GPU, else OSMesa). The serial recorder
holds one :class:`FrameMaker`; each render worker (:mod:`lfmujoco.render.workers`) its own.
Under OSMesa two settings dominate the cost of a frame, shadow mapping and
multisampling; both are off by default.
"""

from __future__ import annotations

import weakref

import numpy as np

from lfmujoco import _gl
from lfmujoco._mujoco import mujoco
from lfmujoco.render.overlay import Overlay
from lfmujoco.render.painters import FramePainter, LinkPainter
from lfmujoco.sea import wave_field

__all__ = ["FrameMaker", "render_logged", "select_gl", "gl_renderer_string"]


def select_gl() -> str:
    """The OpenGL backend a renderer uses: ``"osmesa"``, ``"egl"``, ``"glfw"``, ..."""
    return _gl.choose_backend()


def gl_renderer_string() -> str:
    """The ``GL_RENDERER`` string of the current OpenGL context, e.g. ``"llvmpipe (...)"``;
    the backend name if it cannot be read."""
    backend = select_gl()
    try:
        from OpenGL import GL  # PyOpenGL: only to read the context's name, once per renderer

        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # any PyOpenGL platform/import failure: we just cannot tell
        return backend
    if not name:
        return backend
    return name.decode(errors="replace") if isinstance(name, bytes) else str(name)


class FrameMaker:
    """One process's renderer, painter and overlay: frames from an ``MjData``.

    The serial recorder holds one; each worker of a parallel recorder holds its own, with
    its own GL context. Every argument is plain data, so that it can be sent to a worker;
    :meth:`lfmujoco.render.recorder.VideoRecorder.start` says what each one is.
    """

    def __init__(self, model, *, camera_id: int, resolution, speedup: float, current, hulls, payload: bool,
                 thrust_limit: float, tension_scale: float, reference, trails: bool, overlay: bool,
                 shadows: bool, samples: int, targets=None, faults=(), cable_breaks=(), waves=None):
        self.resolution, self.speedup, self.overlay = tuple(resolution), float(speedup), bool(overlay)
        self._camera_id = int(camera_id)
        self._current = np.asarray(current, dtype=float)
        # with [sea.waves], (the validated section, the run's seed): the run's own field, redrawn
        # from its seed (lfmujoco.sea.wave_field), for the overlay's orbital velocity at the leader
        self._waves = None if waves is None else (waves[0], wave_field(waves[0], np.random.SeedSequence(waves[1])))
        self.painter = FramePainter(model, hulls, payload, thrust_limit=thrust_limit, tension_scale=tension_scale,
                                    reference=reference, trails=trails, faults=faults, cable_breaks=cable_breaks)
        self.link = None if targets is None else LinkPainter(self.painter.model, hulls, targets)
        self._overlay = Overlay(self.painter, self.resolution, self.speedup, reference=reference is not None)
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
            frame = self._overlay.draw(frame, data, wall, extra, r.scene, self._current, self.link is not None,
                                       self._wave_reading(data))
        return frame

    def _wave_reading(self, data):
        """(Hs m, Tp s, the orbital velocity at the leader (3,) m/s) now, or None without waves."""
        if self._waves is None:
            return None
        spec, field = self._waves
        at = data.xpos[self.painter.bodies[0]]
        return spec.hs_m, spec.tp_s, np.asarray(field.velocity(np.array(at, dtype=float), float(data.time)))

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer = None
            self._close_renderer()  # the renderer's close(), once


def render_logged(maker: FrameMaker, snap: dict, i: int) -> np.ndarray:
    """Frame ``i`` of the logged states ``snap`` (see :meth:`lfmujoco.render.recorder.VideoRecorder._logged`)."""
    if snap["trail"].shape[1]:
        maker.replay_trails(snap["trail"][: snap["n_trail"][i]])
    link = None if snap["link"] is None else snap["link"][i]
    current = snap["current"][i] if "current" in snap and len(snap["current"]) else None
    return maker.render(maker.restore(snap, i), float(snap["wall"][i]), snap["extra"][i], link, current)
