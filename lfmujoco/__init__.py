"""lfmujoco: cooperative underwater payload transport by leader-follower HAUVs in MuJoCo.

The names below are the public API; each is imported on first use, so that
``import lfmujoco`` stays light and changes nothing in the environment (OpenGL is
chosen only when a renderer is made).

>>> import lfmujoco
>>> sc = lfmujoco.load_scenario("nominal")
>>> sc.name
'nominal'
"""

from __future__ import annotations

import importlib

__version__ = "0.2.0"

#: public name -> the module that defines it
_EXPORTS = {
    "load_scenario": "lfmujoco.scenario",
    "parse_scenario": "lfmujoco.scenario",
    "builtin_scenarios": "lfmujoco.scenario",
    "Scenario": "lfmujoco.scenario",
    "ScenarioError": "lfmujoco.scenario",
    "simulate": "lfmujoco.loop",
    "simulate_batch": "lfmujoco.loop",
    "run_seeds": "lfmujoco.loop",
    "Episode": "lfmujoco.loop",
    "SimResult": "lfmujoco.loop",
    "team_geometry": "lfmujoco.team",
    "scene_for": "lfmujoco.scene",
    "compute_metrics": "lfmujoco.metrics",
    "build_scene": "lfmujoco.scene",
    "Simulation": "lfmujoco.sim",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'lfmujoco' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
