"""Offscreen video of a run (the module lfmujoco/render.py becomes a package: see the next commit)."""

from lfmujoco.render import recorder
from lfmujoco.render.recorder import *  # noqa: F401,F403
from lfmujoco.render.recorder import __all__, _clock, _painted_breaks, _render_logged, _tension_scale  # noqa: F401
