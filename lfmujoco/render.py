"""Offscreen video of a run: MuJoCo frames, path trails and a text overlay, to H.264 MP4.

Frames are rendered with :class:`mujoco.Renderer` (headless: OSMesa unless
``MUJOCO_GL`` says otherwise), trails are added to the renderer's scene as line
geoms, the overlay is drawn with Pillow, and frames are piped to an ``ffmpeg``
process (imageio-ffmpeg) that encodes them on its own, in parallel with the
simulation.

Under OSMesa (llvmpipe, CPU) two settings dominate the cost of a frame: shadow
mapping and multisampling. Both are off by default, which makes a 640x480 frame
about 4-5x cheaper; ``shadows=True, samples=4`` gives MuJoCo's usual look.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> from lfmujoco.loop import build_for, simulate
>>> from lfmujoco.render import VideoRecorder
>>> sc = load_scenario("nominal").replace(duration=4.0)
>>> with VideoRecorder(build_for(sc), "/tmp/nominal.mp4", speedup=1.0, fps=10,
...                    resolution=(160, 120), progress=False, quiet=True) as rec:
...     result = simulate(sc, progress=False, on_step=rec.on_step)
>>> rec.frames_written
41
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path
from typing import Callable

from lfmujoco import _gl
from lfmujoco._mujoco import mujoco


def select_gl() -> str:
    """The OpenGL backend a renderer uses: ``"osmesa"``, ``"egl"``, ``"glfw"``, ...

    See :mod:`lfmujoco._gl`: ``MUJOCO_GL`` when set, else GLFW with a display, EGL
    with a GPU, OSMesa otherwise.
    """
    return _gl.choose_backend()


import numpy as np

__all__ = ["VideoRecorder", "benchmark_render", "gl_renderer_string", "select_gl"]

#: Trail colours, RGBA.
_REFERENCE_RGBA = (0.25, 1.0, 0.35, 1.0)
_HULL_RGBA = ((1.0, 0.3, 0.2, 1.0), (0.3, 0.75, 1.0, 1.0), (0.85, 0.45, 1.0, 1.0), (1.0, 0.6, 0.9, 1.0))
_PAYLOAD_RGBA = (1.0, 0.75, 0.2, 1.0)
_TRAIL_SPACING = 0.2  # m, least distance between stored points of a travelled path
_REFERENCE_TOLERANCE = 0.02  # m, largest deviation of the simplified reference polyline
_MAX_TRAIL_POINTS = 600  # per path; beyond it every other point is dropped


def gl_renderer_string() -> str:
    """The ``GL_RENDERER`` string of the current OpenGL context, e.g. ``"llvmpipe (...)"``.

    Call it once a context exists (after creating a :class:`mujoco.Renderer`).
    Without PyOpenGL, or without a current context, it returns the backend name
    from :func:`select_gl`.
    """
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
    raise TypeError(
        f"sim must be a Simulation, a Scene or an MjModel, got {type(sim).__name__}"
    )


def _camera_names(model: mujoco.MjModel) -> list[str]:
    return [model.camera(i).name for i in range(model.ncam)]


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
        seg = points[i + 1 : j] - a
        if L < 1e-12:
            d = np.linalg.norm(seg, axis=1)
        else:
            d = np.abs(seg[:, 0] * ab[1] - seg[:, 1] * ab[0]) / L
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
            self.points.append(p.copy())
            if len(self.points) > _MAX_TRAIL_POINTS:
                self.points = self.points[::2]


class VideoRecorder:
    """Record a run to an H.264 MP4, one frame every ``speedup / fps`` seconds of sim time.

    Pass :meth:`on_step` to :func:`lfmujoco.loop.simulate`. The renderer and the
    encoder start with the first frame; :meth:`close` (or leaving ``with``) stops
    both.

    Frames are taken at control-period resolution: ``on_step`` runs once per
    control period, and frame ``i`` (target sim time ``i * speedup / fps``) shows
    the state at the first control-period boundary at or after that time. When
    frames are closer together than the control period, consecutive frames repeat
    the same state; frame 0 shows the state after the first period.

    Parameters
    ----------
    sim : Simulation, Scene or mujoco.MjModel
        What to check the arguments against (cameras, offscreen buffer). The
        frames come from the simulation passed to ``on_step``, which must have the
        same model layout; ``lfmujoco.loop.build_for(scenario)`` gives one.
    path : str or Path
        Output ``.mp4``; its folder must exist. Overwritten.
    resolution : (int, int)
        Width, height in pixels: even (H.264 with 4:2:0 chroma) and within the
        model's offscreen buffer (``<visual><global offwidth offheight>``).
    fps : float
        Frames per second of the video, > 0.
    speedup : float
        Sim seconds per video second, > 0.
    camera : str
        A camera of the model (``"tracking"``, ``"top"`` in models/scene.xml).
    reference : array (n, 2) or (n, 3), optional
        Reference path (x, y[, psi]), m, drawn as a trail at the leader's depth.
    overlay : bool
        Draw sim time and ``overlay_text(k)`` on the frame.
    overlay_text : callable(k) -> str, optional
        Extra overlay text for control step ``k``; may hold newlines.
    trails : bool
        Draw the hulls' and payload's travelled paths.
    shadows : bool
        Shadow mapping (about 3x the cost of a frame under OSMesa).
    samples : int
        Multisample anti-aliasing samples, 0 (off) to 16 (about 2x under OSMesa).
    crf : int
        x264 constant rate factor, 0 (lossless) to 51 (worst); 23 is x264's default.
    progress : bool
        Show a frame counter on stderr.
    quiet : bool
        Do not print the OpenGL renderer when recording starts.

    Attributes
    ----------
    frames_written : int
    frame_times : list of float
        Sim time, s, of the state shown in each frame written.
    """

    def __init__(
        self,
        sim,
        path,
        *,
        resolution=(640, 480),
        fps: float = 25,
        speedup: float = 5.0,
        camera: str = "tracking",
        reference=None,
        overlay: bool = True,
        overlay_text: Callable[[int], str] | None = None,
        trails: bool = True,
        shadows: bool = False,
        samples: int = 0,
        crf: int = 23,
        progress: bool = True,
        quiet: bool = False,
    ):
        model = _model_of(sim)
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
            raise ValueError(
                f"resolution must have an even width and height for H.264 (4:2:0 chroma), got {width}x{height}"
            )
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
        self.camera = camera
        self._check_model(model)
        self._reference = None
        if reference is not None:
            ref = np.asarray(reference, dtype=float)
            if ref.ndim != 2 or ref.shape[1] not in (2, 3) or len(ref) < 2:
                raise ValueError(f"reference must be an (n, 3) or (n, 2) array with n >= 2, got shape {ref.shape}")
            ref = ref[np.all(np.isfinite(ref[:, :2]), axis=1), :2]
            self._reference = _simplify(ref, _REFERENCE_TOLERANCE)
        self.overlay, self.overlay_text, self.trails = bool(overlay), overlay_text, bool(trails)
        self.shadows, self.samples, self.crf = bool(shadows), int(samples), int(crf)
        self.progress, self.quiet = bool(progress), bool(quiet)

        self.frames_written = 0
        self.frame_times: list[float] = []
        self.gl_renderer: str | None = None
        self._renderer: mujoco.Renderer | None = None
        self._model: mujoco.MjModel | None = None
        self._writer = None
        self._bar = None
        self._closed = False
        self._paths: list[_Path] = []
        self._leader_body = -1
        self._font = None

    # -- checks -------------------------------------------------------------------
    def _check_model(self, model: mujoco.MjModel) -> int:
        """Camera id of ``self.camera`` in ``model``, after checking the resolution fits."""
        w, h = self.resolution
        ow, oh = model.vis.global_.offwidth, model.vis.global_.offheight
        if w > ow or h > oh:
            raise ValueError(
                f"resolution {w}x{h} exceeds the model's offscreen buffer {ow}x{oh} "
                "(<visual><global offwidth offheight>)"
            )
        names = _camera_names(model)
        if not isinstance(self.camera, str) or self.camera not in names:
            raise ValueError(f"camera must be one of {names}, got {self.camera!r}")
        return names.index(self.camera)

    # -- context ------------------------------------------------------------------
    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- recording ----------------------------------------------------------------
    def frames_due(self, t: float) -> int:
        """How many frames a video up to sim time ``t`` (s) holds: i * speedup / fps <= t."""
        return int(math.floor(t * self.fps / self.speedup + 1e-9)) + 1

    def on_step(self, sim, k: int) -> None:
        """Write the frames due by ``sim.time``. For ``simulate(on_step=...)``."""
        if self._closed:
            raise RuntimeError(f"VideoRecorder for {str(self.path)!r} is closed")
        t = float(sim.data.time)
        if self._renderer is None:
            self._start(sim)
            self._open_writer()
        elif sim.model is not self._model:
            raise ValueError("on_step got a simulation other than the one this recording started with")
        if self.trails:
            for p in self._paths:
                p.record(sim.data.xpos[p.body])
        due = self.frames_due(t) - self.frames_written
        if due <= 0:
            return
        frame = self.render_frame(sim.data, k)
        for _ in range(due):
            self._writer.send(frame)
            self.frames_written += 1
            self.frame_times.append(t)
        if self._bar is not None:
            self._bar.update(due)

    def _start(self, sim) -> None:
        model = _model_of(sim)
        self._camera_id = self._check_model(model)
        self._model = model
        w, h = self.resolution
        # Multisampling is fixed when the GL context is made; set it only for that.
        _gl.require_gl()
        saved = model.vis.quality.offsamples
        model.vis.quality.offsamples = self.samples
        try:
            self._renderer = mujoco.Renderer(model, height=h, width=w)
        finally:
            model.vis.quality.offsamples = saved
        self.gl_renderer = gl_renderer_string()
        scene = self._renderer.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        self._option = mujoco.MjvOption()
        self._option.tendongroup[:] = 1  # the cables are the only tendons: show every group
        self._option.flags[mujoco.mjtVisFlag.mjVIS_TENDON] = True
        # Trails need the hull names, which a Simulation's scene carries.
        scene_info = getattr(sim, "scene", None)
        hulls = tuple(getattr(scene_info, "hulls", ()))
        bodies = [model.body(f"{h}/hull").id for h in hulls]
        self._leader_body = bodies[0] if bodies else -1
        self._paths = [_Path(b, _HULL_RGBA[i % len(_HULL_RGBA)]) for i, b in enumerate(bodies)]
        self._path_labels = list(hulls)
        if getattr(scene_info, "payload", False):
            self._paths.append(_Path(model.body("payload/container").id, _PAYLOAD_RGBA))
            self._path_labels.append("payload")
        self._buffer = np.empty((h, w, 3), np.uint8)

    def _open_writer(self) -> None:
        import imageio_ffmpeg

        w, h = self.resolution
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path),
            (w, h),
            fps=Fraction(self.fps).limit_denominator(1001),
            codec="libx264",
            quality=None,
            macro_block_size=2,
            ffmpeg_log_level="error",
            output_params=["-crf", str(self.crf), "-preset", "veryfast"],
        )
        self._writer.send(None)  # start ffmpeg
        if not self.quiet:
            print(
                f"video: OpenGL renderer {self.gl_renderer!r} ({select_gl()}), {w}x{h}, "
                f"{self.fps:g} fps, x{self.speedup:g} -> {self.path}",
                file=sys.stderr,
            )
        if self.progress:
            from tqdm import tqdm

            self._bar = tqdm(desc="video", unit="frame", position=1, leave=False, mininterval=0.5)

    # -- one frame ------------------------------------------------------------------
    def render_frame(self, data: mujoco.MjData, k: int = 0) -> np.ndarray:
        """Render ``data`` with trails and overlay: (height, width, 3) uint8.

        Only after recording has started (the first ``on_step``)."""
        r = self._renderer
        if r is None:
            raise RuntimeError("render_frame needs a started recording: call on_step first")
        r.update_scene(data, camera=self._camera_id, scene_option=self._option)
        if self.trails or self._reference is not None:
            self._add_trails(r.scene, data)
        frame = r.render(out=self._buffer)
        if self.overlay:
            frame = self._draw_overlay(frame, float(data.time), k)
        return frame

    def _add_trails(self, scene: mujoco.MjvScene, data: mujoco.MjData) -> None:
        z = data.xpos[self._leader_body][2] if self._leader_body >= 0 else 0.0
        if self._reference is not None:
            pts = np.column_stack([self._reference, np.full(len(self._reference), z)])
            _add_polyline(scene, pts, np.array(_REFERENCE_RGBA, np.float32), 2.0)
        if self.trails:
            for p in self._paths:
                if p.points:
                    pts = np.array(p.points + [data.xpos[p.body]])
                    _add_polyline(scene, pts, p.rgba, 2.0)

    def _draw_overlay(self, frame: np.ndarray, t: float, k: int) -> np.ndarray:
        from PIL import Image, ImageDraw, ImageFont

        w, h = self.resolution
        pad = max(3, h // 100)
        if self._font is None:
            self._font = ImageFont.load_default(size=max(9, h // 32))
            self._style = dict(font=self._font, stroke_width=max(1, h // 300), stroke_fill=(0, 0, 0))
            self._legend = self._make_legend(pad)
        img = Image.fromarray(frame)
        draw = ImageDraw.Draw(img)
        text = f"t = {t:6.1f} s   x{self.speedup:g}"
        if self.overlay_text is not None:
            text += "\n" + str(self.overlay_text(k))
        draw.multiline_text((pad, pad), text, fill=(255, 255, 255), **self._style)
        if self._legend is not None:
            # The legend never changes: drawn once, pasted through its own alpha.
            img.paste(self._legend, (pad, h - pad - self._legend.height), self._legend)
        return np.asarray(img)

    def _make_legend(self, pad: int):
        """The trail legend as an RGBA image, or None without trails."""
        from PIL import Image, ImageDraw

        labels = ([("reference", _REFERENCE_RGBA)] if self._reference is not None else []) + (
            [(n, p.rgba) for n, p in zip(self._path_labels, self._paths)] if self.trails else []
        )
        if not labels:
            return None
        line = self._font.size + pad
        swatch = 3 * pad + 6
        width = swatch + pad + max(int(self._font.getlength(n)) for n, _ in labels) + 2 * pad
        legend = Image.new("RGBA", (width, line * len(labels)), (0, 0, 0, 0))
        draw = ImageDraw.Draw(legend)
        for i, (name, rgba) in enumerate(labels):
            colour = tuple(int(255 * c) for c in rgba[:3])
            y = i * line
            draw.line([(0, y + line // 2), (swatch, y + line // 2)], fill=colour, width=2)
            draw.text((swatch + pad, y), name, fill=colour, **self._style)
        return legend

    # -- closing --------------------------------------------------------------------
    def close(self) -> None:
        """Finish the MP4 and free the renderer. Safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._writer is not None:
                writer, self._writer = self._writer, None
                writer.close()  # flushes and waits for ffmpeg
        finally:
            if self._renderer is not None:
                renderer, self._renderer = self._renderer, None
                renderer.close()
            if self._bar is not None:
                self._bar.close()
                self._bar = None

    @property
    def closed(self) -> bool:
        return self._closed


def _add_polyline(scene: mujoco.MjvScene, points: np.ndarray, rgba: np.ndarray, width: float) -> None:
    """Append line-segment geoms (``width`` in pixels) joining ``points`` to ``scene``."""
    zero3, eye = np.zeros(3), np.eye(3).ravel()
    n = min(len(points) - 1, scene.maxgeom - scene.ngeom)
    for i in range(n):
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, zero3, zero3, eye, rgba)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, points[i], points[i + 1])
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        scene.ngeom += 1


def benchmark_render(n_frames: int = 100, resolution=(640, 480), **recorder_options) -> dict:
    """Frames per second of the video path, rendering only and rendering + encoding.

    The two-hull payload scene is driven forward once beforehand and its states are
    replayed, so neither figure includes physics. ``recorder_options`` go to
    :class:`VideoRecorder` (e.g. ``shadows=True, samples=4``).

    Returns
    -------
    dict
        ``backend``, ``gl_renderer``, ``resolution``, ``frames``, ``render_fps``
        (scene update, trails, render, read-back, overlay) and
        ``render_encode_fps`` (the same plus H.264 encoding, up to the closed file).
    """
    from lfmujoco.scene import build_scene
    from lfmujoco.sim import Simulation

    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)) or n_frames < 1:
        raise ValueError(f"n_frames must be an integer >= 1, got {n_frames!r}")
    sim = Simulation(build_scene(2, payload=True))
    sim.reset()
    states = np.empty((n_frames, sim.model.nq))
    with sim:
        sim.set_thrust("leader", [10.0, 5.0, 0.0, 40.0, 35.0])
        sim.set_thrust("follower", [-5.0, 5.0, 0.0, 40.0, 40.0])
        for i in range(n_frames):
            sim.step(10)  # 0.1 s between frames
            states[i] = sim.data.qpos
    reference = np.column_stack([np.linspace(0, 10, 50), np.linspace(0, 4, 50)])
    opts = dict(progress=False, quiet=True, reference=reference) | recorder_options
    fps = 25.0
    result = {"backend": select_gl(), "resolution": tuple(resolution), "frames": int(n_frames)}

    def replay(rec: VideoRecorder, encode: bool) -> float:
        rec._start(sim)  # GL context and ffmpeg start outside the timing
        if encode:
            rec._open_writer()
        t0 = time.perf_counter()
        for i in range(n_frames):
            sim.data.qpos[:] = states[i]
            sim.data.time = i * rec.speedup / rec.fps
            mujoco.mj_forward(sim.model, sim.data)  # kinematics, tendons, cameras
            if encode:
                rec.on_step(sim, i)
            else:
                rec.render_frame(sim.data, i)
        rec.close()
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        with VideoRecorder(sim, Path(tmp) / "render.mp4", resolution=resolution, fps=fps, **opts) as rec:
            render_s = replay(rec, encode=False)
            result["gl_renderer"] = rec.gl_renderer
            result["render_fps"] = n_frames / render_s
        with VideoRecorder(sim, Path(tmp) / "encode.mp4", resolution=resolution, fps=fps, **opts) as rec:
            result["render_encode_fps"] = n_frames / replay(rec, encode=True)
            result["frames_written"] = rec.frames_written
    return result


if __name__ == "__main__":
    for key, value in benchmark_render().items():
        print(f"{key:>18}: {value:.1f}" if isinstance(value, float) else f"{key:>18}: {value}")
