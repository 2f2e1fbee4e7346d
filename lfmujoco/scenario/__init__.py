"""Scenarios: a declared schema (pydantic v2), the built-in registry and user TOML files.

The package by subject: fields (the value types, :class:`ScenarioError`, the section
base), the sections (control, payload, sensing, actuation,
environment), the root model and its cross-section checks (model), overrides and
loading (overrides, loading), and the schema and reference (reference). Every
name is importable from here.

A scenario file is a TOML table whose keys are the fields of :class:`Scenario` and its
sections; ``python -m lfmujoco.run --schema`` prints the JSON Schema (for editors), and
``docs/scenario-reference.md`` is generated from it, with every key, unit, default and
source. Every model is frozen and forbids unknown keys; an error names the dotted key
(``formation.k.0``) and what is allowed.

Multi-run scenarios list ``[[variant]]`` tables: each has a ``label`` and any keys of
the main file, which override it for that run. Command-line overrides apply last, and
before validation, so that ``--no-payload`` can rescue a file that is only valid
without its payload.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> sc = load_scenario("nominal")
>>> sc.trajectory.segment_times
(50.0, 50.0, 50.0)
>>> [v.label for v in load_scenario("methods").variants()]
['method1', 'method2', 'method3']
>>> sc.replace(**{"payload.enabled": False}).payload.enabled
False
"""

from __future__ import annotations

from lfmujoco.scenario.actuation import THRUSTER_PRESETS, Fault, Hydro, Pulse, Thrusters
from lfmujoco.scenario.control import Depth, Follower, FollowerSpec, Formation, Leader, Requirements, Trajectory
from lfmujoco.scenario.environment import MAX_WAVE_COMPONENTS, GaussMarkovSpec, Sea, SeaProfile, SpeedSpec, Waves
from lfmujoco.scenario.fields import (
    RESERVED_NAMES,
    Name,
    NonNegative,
    NonNegativeInt,
    Positive,
    Probability,
    Real,
    ScenarioError,
    Section,
    Vec3,
    Vec3NonNegative,
    Vec3Positive,
    Vec6NonNegative,
    Vec6Positive,
    VehicleName,
)
from lfmujoco.scenario.loading import SCENARIO_DIR, builtin_scenarios, first_line, load_scenario, read_scenario_file
from lfmujoco.scenario.model import Scenario, parse_scenario
from lfmujoco.scenario.payload import CableFault, Cables, PayloadOptions, SoftElement
from lfmujoco.scenario.reference import scenario_json_schema, scenario_reference_markdown
from lfmujoco.scenario.sensing import Estimation, GilbertElliott, Link, Quantisation

__all__ = [
    "Scenario",
    "ScenarioError",
    "SCENARIO_DIR",
    "builtin_scenarios",
    "load_scenario",
    "parse_scenario",
    "scenario_json_schema",
    "scenario_reference_markdown",
    "first_line",
]
