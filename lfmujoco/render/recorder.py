"""The video's recorder: the states of a run logged per frame, rendered and encoded to H.264 MP4.

:class:`VideoRecorder` logs, from :func:`lfmujoco.loop.simulate`'s ``on_step``, the state
of each frame due; when the recording closes (or from
:meth:`VideoRecorder.render_in_background` on) the frames are rendered from those states
by one :class:`lfmujoco.render.frames.FrameMaker` in this process, or by the render
workers (:mod:`lfmujoco.render.workers`), and piped in order to an ``ffmpeg`` process
(imageio-ffmpeg) that encodes them.
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
import os
import pickle
import sys
import tempfile
import threading
import time
from fractions import Fraction
from pathlib import Path
from typing import Callable

import numpy as np

from lfmujoco import interrupt, validation
from lfmujoco._mujoco import mujoco
from lfmujoco.render.frames import FrameMaker, render_logged, select_gl
from lfmujoco.render.painters import (FramePainter, LinkPainter, display_reference, painted_breaks, painted_faults,
                                      tension_scale)
from lfmujoco.render.workers import sigint_ignored, task, worker_ready, worker_render, worker_start
from lfmujoco.geometry import team_geometry
from lfmujoco.sea import has_waves

__all__ = ["VideoRecorder", "CAMERAS"]

#: --camera names and the model cameras they use.
CAMERAS = {"tracking": "tracking", "top": "top", "side": "side", "payload": "payload/view"}
_FRAMES_PER_TASK = 8  # frames a render worker takes at a time


def _model_of(sim) -> mujoco.MjModel:
    if isinstance(sim, mujoco.MjModel):
        return sim
    model = getattr(sim, "model", None)
    if isinstance(model, mujoco.MjModel):
        return model
    raise TypeError(f"sim must be a Simulation, a Scene or an MjModel, got {type(sim).__name__}")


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
    clock : callable() -> float
        The wall clock, s, of the panel's "x real time" (default ``time.perf_counter``); a
        fixed one makes two renderings of a run match pixel for pixel.
    """

    def __init__(self, sim, path, *, resolution=(640, 480), fps: float = 25, speedup: float = 5.0,
                 camera: str = "tracking", scenario=None, reference=None, overlay: bool = True,
                 overlay_text: Callable[[int], str] | None = None, trails: bool = True, shadows: bool = False,
                 samples: int = 0, crf: int = 23, progress: bool = True, quiet: bool = False,
                 render_jobs: int = 1, clock: Callable[[], float] = time.perf_counter):
        model = _model_of(sim)
        if not callable(clock):
            raise ValueError(f"clock must be a callable returning seconds, got {clock!r}")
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
        self._maker: FrameMaker | None = None  # the in-process renderer (render_jobs = 1)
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
        self._clock = clock
        self._wall0 = 0.0
        self._source: mujoco.MjModel | None = None  # the model of the simulation recorded, from the first on_step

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
            self.start(sim)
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
                             due, self._clock() - self._wall0, extra, len(self._trail), current))
        self.frame_times += [t] * due

    def start(self, sim) -> None:
        """Start recording ``sim`` (its renderers, or the render workers) without logging a
        frame: the first :meth:`on_step` does it too. Once only."""
        if self._maker_args is not None:
            raise RuntimeError(f"VideoRecorder for {str(self.path)!r} has started already")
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
            tension_scale=tension_scale(scene_info), reference=self._reference, trails=self.trails,
            overlay=self.overlay, shadows=self.shadows, samples=self.samples, faults=painted_faults(sc, scene_info),
            cable_breaks=painted_breaks(sc, scene_info),
            waves=(sc.sea.waves, sc.seed) if sc is not None and has_waves(sc) else None)
        self._model_arg = model
        self._wall0 = self._clock()
        if self.render_jobs == 1:
            self._use_maker(FrameMaker(model, **self._maker_args))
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
        threads = max(1, (os.cpu_count() or 1) // self.render_jobs)
        fd, self._worker_file = tempfile.mkstemp(prefix="lfmujoco-render-", suffix=".pickle")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump((self._model_arg, self._maker_args), fh, protocol=pickle.HIGHEST_PROTOCOL)
        self._pool = concurrent.futures.ProcessPoolExecutor(
            self.render_jobs, mp_context=multiprocessing.get_context("spawn"), initializer=worker_start,
            initargs=(self._worker_file, threads))
        with sigint_ignored():
            self._ready = [self._pool.submit(worker_ready) for _ in range(self.render_jobs)]

    def _use_maker(self, maker: FrameMaker) -> None:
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
        return self._maker.render(data, self._clock() - self._wall0, extra)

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
                yield render_logged(maker, snap, i), int(snap["due"][i])
            return
        w, h = self.resolution
        for future in self._ready:  # the workers started with the recording (_start)
            self.gl_renderer = future.result()
        targets = self._targets if self._link is not None else None
        starts = range(0, n, _FRAMES_PER_TASK)
        pending = []
        for start in list(starts) + [None] * (2 * self.render_jobs):
            if start is not None:
                pending.append((start, self._pool.submit(worker_render, task(snap, start, _FRAMES_PER_TASK),
                                                         targets)))
            if pending and (start is None or len(pending) >= 2 * self.render_jobs):
                first, future = pending.pop(0)
                frames = np.frombuffer(future.result(), np.uint8).reshape(-1, h, w, 3)
                for j, frame in enumerate(frames):
                    yield frame, int(snap["due"][first + j])

    def _open_writer(self) -> None:
        import imageio_ffmpeg  # the encoder's ffmpeg is looked for only when a video is written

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
            from tqdm import tqdm  # only with a progress bar (the CLI's)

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

    @property
    def painter(self) -> FramePainter | None:
        """The painter of this process, once recording has started (None before): the scene's
        drawing with ``render_jobs = 1``; with more, it only says which bodies leave trails."""
        return self._painter
