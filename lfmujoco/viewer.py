"""Watch a run in MuJoCo's interactive viewer, with the video's overlays.

``python -m lfmujoco.run --scenario current --viewer`` opens
``mujoco.viewer.launch_passive`` on run 0 and updates it every control period: the
thrust arrows, the drop line, the current, the trails and the reference are drawn into
the viewer's user scene, the cables are coloured by tension, and the panel text of the
video is shown in a corner. It needs a display; without one it fails in one line.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from lfmujoco._mujoco import mujoco
from lfmujoco.validation import ViewerError
from lfmujoco.render.painters import FramePainter, display_reference, tension_scale

__all__ = ["LiveViewer", "require_viewer", "ViewerError"]


def require_viewer() -> None:
    """Raise :class:`ViewerError` (one line) if no display can show the viewer."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ViewerError("the interactive viewer needs a display (DISPLAY is not set); on a headless machine "
                          "record a video or render offscreen instead")
    if os.environ.get("MUJOCO_GL", "").strip().lower() in ("egl", "osmesa"):
        raise ViewerError(f"the interactive viewer opens a window, which MUJOCO_GL={os.environ['MUJOCO_GL']} "
                          "cannot; unset it")


class LiveViewer:
    """MuJoCo's passive viewer on run 0 of a :class:`~lfmujoco.sim.Simulation`.

    Parameters
    ----------
    scene : lfmujoco.scene.Scene
    scenario : Scenario, optional
        For the current, the thrust limit and the reference path.
    overlay_text : callable(k) -> str, optional
        Lines for the corner panel.
    """

    def __init__(self, scene, *, scenario=None, overlay_text=None):
        self.scene = scene
        self.scenario = scenario
        self.overlay_text = overlay_text
        reference = display_reference(scenario) if scenario is not None else None
        limit = scenario.thrust_limit if scenario is not None else float(scene.model.actuator_ctrlrange[0, 1])
        self.painter = FramePainter(scene.model, scene.hulls, scene.payload, thrust_limit=limit,
                                    tension_scale=tension_scale(scene), reference=reference)
        self.current = np.array(scenario.current if scenario is not None else (0.0, 0.0, 0.0), dtype=float)
        self.data = mujoco.MjData(self.painter.model)
        self.handle = None

    def on_step(self, sim, k: int) -> None:
        import mujoco.viewer  # GLFW: only once a window is opened (it fails without a display)

        src = sim.data(0)
        mujoco.mj_copyData(self.data, sim.model, src)
        if self.handle is None:
            try:
                self.handle = mujoco.viewer.launch_passive(self.painter.model, self.data)
            except Exception as exc:  # GLFW fails in its own ways without a usable display
                raise ViewerError(f"cannot open the viewer ({type(exc).__name__}: {exc})") from None
        if not self.handle.is_running():
            return
        self.painter.record(self.data)
        with self.handle.lock():
            self.painter.colour_cables(self.data)
            scn = self.handle.user_scn
            scn.ngeom = 0
            self.painter.add(scn, self.data, self.current)
            if self.overlay_text is not None:
                text = f"t = {self.data.time:.1f} s\n" + str(self.overlay_text(k))
                self.handle.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                                       "lfmujoco", text))
        self.handle.sync()

    def close(self) -> None:
        if self.handle is not None:
            self.handle.close()
            self.handle = None
