"""Overrides of a raw scenario table: dotted keys (``"payload.enabled"``) set on it, and a
``[[variant]]``'s keys merged into it, before it is validated (lfmujoco.scenario.model)."""

from __future__ import annotations

import copy

from lfmujoco.scenario.fields import ScenarioError


#: Keys of which a file gives one: an override of one replaces the others.
_ONE_OF = {"formation": ({"offset"}, {"shape", "count", "spacing"}, {"followers"}),
           "payload": ({"swing_angle_deg"}, {"cable_length"})}


def set_dotted(raw: dict, dotted: str, value) -> None:
    """Set ``dotted`` (``"payload.enabled"``) in the raw table ``raw``; a key of a one-of group
    (``formation.offset``, ``formation.shape``...) drops the keys of the group's others."""
    *head, last = dotted.split(".")
    if len(head) == 1 and head[0] in _ONE_OF and isinstance(raw.get(head[0]), dict):
        for group in _ONE_OF[head[0]]:
            if last in group:
                for other in _ONE_OF[head[0]]:
                    if other is not group:
                        for key in other:
                            raw[head[0]].pop(key, None)
    node = raw
    *parents, last = dotted.split(".")
    for p in parents:
        child = node.get(p)
        if child is None:
            child = node[p] = {}
        elif not isinstance(child, dict):
            raise ScenarioError(f"cannot set {dotted}: {p} is not a table")
        node = child
    node[last] = value


def merge(base: dict, over: dict) -> None:
    """Merge the raw table ``over`` into ``base``, table by table (a [[variant]] into its file)."""
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            merge(base[k], v)
        else:
            base[k] = copy.deepcopy(v)
