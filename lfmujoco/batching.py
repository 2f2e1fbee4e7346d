"""Which runs can be stepped in one batch: the structure key, derived from the schema.

Every field of a scenario declares, in its schema metadata (``"batch"``, set by
:func:`lfmujoco.scenario.fields.per_run`, ``shared``, ``derived`` or ``table``), whether
runs that differ in it can share a batch. :func:`structure_key` walks the declarations:
it holds each ``shared`` key (where its condition holds), each ``table``'s presence or
attribute where it declares one, and the items :data:`DERIVED` computes from the whole
scenario (the team's hull names and targets, its resolved contacts, its vehicles, whether
its followers need knowledge of their own). A new key that declares nothing fails
``tests/scenario/test_batching_schema.py``; a new ``shared`` key separates batches with no edit
here.

>>> from lfmujoco.scenario import load_scenario
>>> sc = load_scenario("current")
>>> structure_key(sc) == structure_key(sc.replace(**{"formation.k": 0.5, "seed": 3}))
True
>>> structure_key(sc) == structure_key(sc.replace(control_period=0.2))
False
>>> group_by_structure([sc, sc.replace(control_period=0.2), sc.replace(seed=1)])
[[0, 2], [1]]
"""

from __future__ import annotations

from typing import Callable

from pydantic import BaseModel

from lfmujoco.knowledge import needed
from lfmujoco.scenario import Scenario
from lfmujoco.scenario.fields import BATCH_KINDS
from lfmujoco.geometry import hull_vehicles, resolved_contacts, team_geometry, vehicle_names

__all__ = ["CONDITIONS", "DERIVED", "declaration", "structure_key", "group_by_structure"]

#: The conditions a declaration's ``when`` may name: under each, the key matters.
CONDITIONS: dict[str, Callable[[Scenario], bool]] = {
    "estimation.enabled": lambda sc: sc.estimation.enabled,
    # the followers' own navigation or a real link (lfmujoco.knowledge.TeamKnowledge)
    "knowledge": needed,
    "payload.enabled": lambda sc: sc.payload.enabled,
}


def _team(sc) -> tuple:
    g = team_geometry(sc)
    return g.names, tuple(g.targets)


def _vehicles(sc) -> tuple | None:
    """Every hull's vehicle name (a follower without one flies the leader's), None for a team
    of Minervas."""
    return None if hull_vehicles(sc) is None else tuple(vehicle_names(sc))


#: The items derived from the whole scenario; a ``derived`` declaration names one in ``through``.
DERIVED: dict[str, Callable[[Scenario], object]] = {
    "team": _team,  # the hulls' names and whom each follows: the model's layout
    "contacts": resolved_contacts,  # hull-hull collisions in the model
    "vehicles": _vehicles,  # each hull's model
    "knowledge": needed,  # the followers' filters and the link, or the truth
}


def declaration(field) -> dict:
    """A field's batch declaration (``{"kind": ..., "when": ..., ...}``); {} where it has none."""
    extra = field.json_schema_extra
    return dict(extra.get("batch", {})) if isinstance(extra, dict) else {}


def _sections(value) -> list[tuple[str, BaseModel]]:
    """The sections a ``table`` field holds, each with its place: one, none, or a list's."""
    if isinstance(value, BaseModel):
        return [("", value)]
    if isinstance(value, tuple):
        return [(f".{i}", v) for i, v in enumerate(value) if isinstance(v, BaseModel)]
    return []


def _declared(sc, section: BaseModel, prefix: str) -> list[tuple]:
    """(dotted key, value) of every item that ``section``'s fields (and its sections', in
    order) declare the runs of a batch share."""
    out = []
    for name, field in type(section).model_fields.items():
        decl, value, key = declaration(field), getattr(section, name), prefix + name
        if decl["kind"] not in BATCH_KINDS:
            raise ValueError(f"{key}: unknown batch declaration {decl}")
        applies = decl.get("when") is None or CONDITIONS[decl["when"]](sc)
        if decl["kind"] == "shared" and applies:
            out.append((key, getattr(section, decl["via"])(name) if "via" in decl else value))
        elif decl["kind"] == "table":
            if applies and decl.get("presence"):
                out.append((key, value is not None and value != ()))
            if applies and "via" in decl:
                out.append((f"{key}.{decl['via']}", getattr(value, decl["via"])))
            for place, sub in _sections(value):
                out.extend(_declared(sc, sub, f"{key}{place}."))
    return out


def structure_key(sc) -> tuple:
    """What runs must share to be stepped in one batch: the derived items, then every
    declared ``shared`` key, as (name, value) pairs; gains, offsets, currents, seeds,
    trajectories, durations and every other ``per_run`` key may differ."""
    return (*((name, get(sc)) for name, get in DERIVED.items()), *_declared(sc, sc, ""))


def group_by_structure(scenarios) -> list[list[int]]:
    """The indices of ``scenarios`` grouped by :func:`structure_key`, each group one batch,
    in the order each structure first appears."""
    groups: dict = {}
    for i, sc in enumerate(scenarios):
        groups.setdefault(structure_key(sc), []).append(i)
    return list(groups.values())
