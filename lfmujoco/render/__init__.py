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

The package, by subject (each module imports only those above it):

- :mod:`~lfmujoco.render.painters`: what is drawn into the 3-D scene (the video's and
  the interactive viewer's): :class:`FramePainter`, :class:`LinkPainter`;
- :mod:`~lfmujoco.render.overlay`: the 2-D overlay drawn on a rendered frame (panel,
  labels, scale bar, legend) and :func:`project`;
- :mod:`~lfmujoco.render.frames`: one process's GL renderer, painters and overlay
  (``FrameMaker``), and the GL backend (:func:`select_gl`, :func:`gl_renderer_string`);
- :mod:`~lfmujoco.render.workers`: the render worker processes of a parallel video;
- :mod:`~lfmujoco.render.recorder`: :class:`VideoRecorder`, which logs a run's frames
  and has them rendered and encoded by ``ffmpeg`` (imageio-ffmpeg).

The render floor is the bench's: :func:`lfmujoco.bench.benchmark_render`.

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

from lfmujoco.render.frames import gl_renderer_string, select_gl
from lfmujoco.render.overlay import project
from lfmujoco.render.painters import (LINK_DELIVERED, LINK_LOST, FramePainter, LinkPainter, display_reference,
                                      painted_breaks, painted_faults, tension_scale)
from lfmujoco.render.recorder import CAMERAS, VideoRecorder

__all__ = ["VideoRecorder", "FramePainter", "LinkPainter", "display_reference", "gl_renderer_string", "select_gl",
           "project", "CAMERAS", "LINK_DELIVERED", "LINK_LOST", "tension_scale", "painted_faults", "painted_breaks"]
