"""lfmujoco: cooperative underwater payload transport by leader-follower HAUVs in MuJoCo."""

from lfmujoco._gl import choose_gl as _choose_gl

# Headless by default. Must run before mujoco's GL bindings (or dm_control) are imported.
_choose_gl()

__version__ = "0.1.0"
