"""MuJoCo, imported once for the whole package, with two of its import-time habits tamed.

- ``import mujoco`` raises ``RuntimeError`` for an ``MUJOCO_GL`` it does not know;
  that becomes :class:`GLConfigError`, a one-line ``ValueError`` naming the variable.
- On a machine without a display, MuJoCo's and dm_control's default GLFW backend
  warns at import that ``DISPLAY`` is missing; lfmujoco renders headless (it picks OSMesa or EGL when a
  renderer is made, see :mod:`lfmujoco.render`), so that warning is silenced here,
  for this import only.

Nothing in the environment is changed.
"""

from __future__ import annotations

import os
import warnings

__all__ = ["mujoco", "GLConfigError", "MUJOCO_GL_VALUES"]

#: What MuJoCo accepts in MUJOCO_GL on Linux (mujoco/rendering/classic/gl_context.py).
MUJOCO_GL_VALUES = ("osmesa", "egl", "glfw", "glx", "disable", "disabled", "off", "false", "0",
                    "enable", "enabled", "on", "true", "1")


from lfmujoco.validation import GLConfigError  # noqa: E402


_value = os.environ.get("MUJOCO_GL", "").strip().lower()
if _value and _value not in MUJOCO_GL_VALUES:
    raise GLConfigError(
        f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not a backend MuJoCo knows; use one of "
        "osmesa (software, needs Debian's libosmesa6), egl (GPU), glfw (a display), or unset it"
    )

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*DISPLAY environment variable is missing")
    import mujoco  # noqa: E402
    import mujoco.batch  # noqa: E402, F401  (a submodule: not imported with mujoco)
    # dm_control picks its own renderer on import, and tries GLFW headless too
    from dm_control import mjcf  # noqa: E402, F401
