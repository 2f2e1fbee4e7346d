"""Which OpenGL backend MuJoCo renders with, chosen when a renderer is made, never on import.

``MUJOCO_GL`` is honoured when set. Otherwise: GLFW where there is a display; headless,
EGL where a GPU render node and ``libEGL`` are both present, else OSMesa (software,
Debian's ``libosmesa6``). The choice is made by handing MuJoCo's ``Renderer`` the
backend's ``GLContext`` class; no environment variable is written.

A run that will render calls :func:`require_gl` before it simulates, so that a machine
without a usable backend fails in one line, before any time is spent.
"""

from __future__ import annotations

import ctypes
import glob
import os

from lfmujoco._mujoco import GLConfigError, mujoco

__all__ = ["GLConfigError", "choose_backend", "context_class", "require_gl", "NO_GL_HINT"]

#: What every "cannot render" message ends with.
NO_GL_HINT = (
    "install Debian's libosmesa6 for software rendering (apt-get install libosmesa6), "
    "or set MUJOCO_GL=egl on a machine with a GPU, or pass --no-video"
)
_DISABLED = ("disable", "disabled", "off", "false", "0")


def _egl_available() -> bool:
    if not (glob.glob("/dev/dri/renderD*") or os.path.exists("/dev/nvidia0")):
        return False
    try:
        ctypes.CDLL("libEGL.so.1")
    except OSError:
        return False
    return True


def choose_backend() -> str:
    """``"osmesa"``, ``"egl"``, ``"glfw"`` or ``"glx"``: the backend a renderer would use.

    Raises
    ------
    GLConfigError
        If ``MUJOCO_GL`` disables rendering.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen in _DISABLED:
        raise GLConfigError(f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} disables rendering: unset it for OSMesa "
                            "(Debian's libosmesa6), set MUJOCO_GL=egl on a machine with a GPU, or pass --no-video")
    if chosen in ("", "enable", "enabled", "on", "true", "1"):
        if os.environ.get("DISPLAY"):
            return "glfw"
        return "egl" if _egl_available() else "osmesa"
    return chosen


def context_class(backend: str):
    """The ``GLContext`` class of ``backend``; raises :class:`GLConfigError` if it cannot load."""
    try:
        if backend == "osmesa":
            if os.environ.get("PYOPENGL_PLATFORM", "osmesa").lower() != "osmesa":
                raise ImportError(f"PYOPENGL_PLATFORM={os.environ['PYOPENGL_PLATFORM']!r} is not osmesa")
            from mujoco.osmesa import GLContext
        elif backend == "egl":
            from mujoco.egl import GLContext
        else:
            from mujoco.glfw import GLContext
    except Exception as exc:  # ImportError, or PyOpenGL failing to load the library
        raise GLConfigError(f"cannot load the {backend} OpenGL backend ({_short(exc)}): {NO_GL_HINT}") from None
    return GLContext


def use_backend(backend: str) -> None:
    """Make MuJoCo's ``Renderer`` create its contexts with ``backend``."""
    from mujoco.rendering.classic import gl_context

    gl_context.GLContext = context_class(backend)


def require_gl(width: int = 16, height: int = 16) -> str:
    """Choose the backend, install it for MuJoCo's renderer, and make one context to prove it.

    Returns
    -------
    str
        The backend in use.

    Raises
    ------
    GLConfigError
        One line, naming libosmesa6 and MUJOCO_GL=egl, if no context can be made.
    """
    backend = choose_backend()
    use_backend(backend)
    from mujoco.rendering.classic import gl_context

    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # GLFW reports its failures as warnings, then returns nothing
            ctx = gl_context.GLContext(width, height)
            if backend == "glfw" and not getattr(ctx, "_context", None):
                raise RuntimeError("GLFW made no window (no display?)")
            ctx.make_current()
            from OpenGL import GL

            if not GL.glGetString(GL.GL_VERSION):
                raise RuntimeError("no current context")
            ctx.free()
    except Exception as exc:  # each backend fails in its own way: RuntimeError, AttributeError, GLFWError
        raise GLConfigError(f"cannot make a {backend} OpenGL context ({_short(exc)}): {NO_GL_HINT}") from None
    return backend


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")
