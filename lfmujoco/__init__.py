"""lfmujoco: cooperative underwater payload transport by leader-follower HAUVs in MuJoCo."""

import os as _os

# Headless by default: with no display, render offscreen through OSMesa (CPU). Set
# MUJOCO_GL=egl yourself on a machine with a GPU. Must happen before mujoco's GL
# bindings (or dm_control) are imported.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "osmesa"

__version__ = "0.1.0"
