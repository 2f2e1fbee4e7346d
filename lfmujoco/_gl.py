"""Which OpenGL backend MuJoCo renders with; chosen before mujoco is first imported.

``MUJOCO_GL`` is honoured when set. With a display, MuJoCo's default (GLFW) is left
alone. Headless, EGL is used where a GPU render node and ``libEGL`` are both present,
otherwise OSMesa (software, CPU).
"""

from __future__ import annotations

import ctypes
import glob
import os


def _egl_available() -> bool:
    if not (glob.glob("/dev/dri/renderD*") or os.path.exists("/dev/nvidia0")):
        return False
    try:
        ctypes.CDLL("libEGL.so.1")
    except OSError:
        return False
    return True


def choose_gl() -> str:
    """Set ``MUJOCO_GL`` if it is unset and there is no display; return the backend."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    if os.environ.get("DISPLAY"):
        return "glfw"
    backend = "egl" if _egl_available() else "osmesa"
    os.environ["MUJOCO_GL"] = backend
    return backend
