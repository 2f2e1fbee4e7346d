"""The scenario's JSON Schema (for editors) and ``docs/scenario-reference.md``, generated
from it."""

from __future__ import annotations

import json

from lfmujoco.scenario.model import Scenario


def scenario_json_schema() -> dict:
    """The JSON Schema of a scenario file (for editors and TOML validators)."""
    schema = Scenario.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "lfmujoco scenario"
    return schema


def _type_text(prop: dict, defs: dict) -> str:
    if "$ref" in prop:
        return "table"
    if "anyOf" in prop:
        parts = [_type_text(p, defs) for p in prop["anyOf"] if p.get("type") != "null"]
        return " or ".join(dict.fromkeys(parts))
    if "enum" in prop:
        return " / ".join(json.dumps(v) for v in prop["enum"])
    if "const" in prop:
        return json.dumps(prop["const"])
    kind = prop.get("type", "")
    if kind == "array":
        items = prop.get("prefixItems")
        if items:
            return f"{len(items)} × {_type_text(items[0], defs)}"
        inner = prop.get("items", {})
        return f"list of {_type_text(inner, defs)}" if inner else "list"
    bounds = []
    for key, sym in (("exclusiveMinimum", ">"), ("minimum", "≥"), ("exclusiveMaximum", "<"), ("maximum", "≤")):
        if key in prop:
            bounds.append(f"{sym} {prop[key]:g}")
    return kind + (f" ({', '.join(bounds)})" if bounds else "")


def scenario_reference_markdown() -> str:
    """``docs/scenario-reference.md``: every key, its type, default and description."""
    schema = scenario_json_schema()
    defs = schema.get("$defs", {})
    lines = ["# Scenario reference", "",
             "Generated from the schema by `python -m lfmujoco.run --reference`; do not edit by hand.",
             "`python -m lfmujoco.run --schema` prints the JSON Schema itself, which editors can use to check",
             "TOML files. Units are SI; sources in brackets.", ""]

    def table(title: str, node: dict, prefix: str) -> None:
        lines.extend([f"## {title}", "", "| key | type | default | description |", "|---|---|---|---|"])
        required = set(node.get("required", ()))
        for key, prop in node.get("properties", {}).items():
            default = "required" if key in required else json.dumps(prop.get("default")) if "default" in prop else ""
            desc = prop.get("description", "").replace("|", "\\|")
            lines.append(f"| `{prefix}{key}` | {_type_text(prop, defs)} | {default} | {desc} |")
        lines.append("")

    table("Top level", schema, "")
    for key, prop in schema["properties"].items():
        ref = prop.get("$ref") or next((p.get("$ref") for p in prop.get("anyOf", []) if "$ref" in p), None)
        if ref:
            name = ref.rsplit("/", 1)[-1]
            table(f"[{key}]: {defs[name].get('description', '').splitlines()[0]}", defs[name], f"{key}.")
            if name == "Formation":
                table("[[formation.followers]]: one follower", defs["FollowerSpec"], "formation.followers.")
            if name == "Cables":  # its soft element, a table of its own
                table(f"[cables.soft_element]: {defs['SoftElement'].get('description', '').splitlines()[0]}",
                      defs["SoftElement"], "cables.soft_element.")
            if name == "Sea":  # its processes and its profile, each a table of its own
                for sub, sprop in defs[name]["properties"].items():
                    sref = sprop.get("$ref") or next((p.get("$ref") for p in sprop.get("anyOf", []) if "$ref" in p),
                                                     None)
                    sname = sref.rsplit("/", 1)[-1]
                    table(f"[sea.{sub}]: {defs[sname].get('description', '').splitlines()[0]}", defs[sname],
                          f"sea.{sub}.")
        items = prop.get("items", {}) if prop.get("type") == "array" else {}
        if "$ref" in items:  # a list of tables: [[faults]], [[cable_faults]]
            name = items["$ref"].rsplit("/", 1)[-1]
            table(f"[[{key}]]: {defs[name].get('description', '').splitlines()[0]}", defs[name], f"{key}.")
    return "\n".join(lines)
