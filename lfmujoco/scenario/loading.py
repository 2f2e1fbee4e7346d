"""Loading: the built-in scenarios (the package data folder ``lfmujoco/scenarios/``), user
TOML files, and command-line overrides applied before validation."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from lfmujoco.scenario.fields import ScenarioError
from lfmujoco.scenario.model import Scenario, parse_scenario
from lfmujoco.scenario.overrides import set_dotted

SCENARIO_DIR = resources.files("lfmujoco.scenarios")


def builtin_scenarios() -> dict[str, Any]:
    """Name -> file of every built-in scenario."""
    files = [p for p in SCENARIO_DIR.iterdir() if p.name.endswith(".toml")]
    return {p.name[: -len(".toml")]: p for p in sorted(files, key=lambda p: p.name[: -len(".toml")])}  # by name


def read_scenario_file(name_or_path: str | Path) -> tuple[dict, str]:
    """The raw table of a built-in scenario or a TOML file, and where it came from."""
    registry = builtin_scenarios()
    text = str(name_or_path)
    if text in registry:
        data, source = registry[text].read_bytes(), f"built-in scenario {text!r}"
    else:
        path = Path(name_or_path)
        if path.suffix != ".toml":
            raise ScenarioError(
                f"unknown scenario {text!r}; built-in scenarios: {sorted(registry)} (or give a path to a .toml file)")
        if not path.exists():
            raise ScenarioError(f"scenario file {text} not found")
        if not path.is_file():
            raise ScenarioError(f"scenario file {text} is not a file")
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario file {text}: {exc.strerror}") from None
        source = text
    try:
        return tomllib.loads(data.decode("utf-8")), source
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{source}: not UTF-8 text (byte {exc.start}); save the TOML file as UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """A built-in scenario by name, or a TOML file by path, with dotted ``overrides``
    applied before it is validated (and again over each variant)."""
    raw, source = read_scenario_file(name_or_path)
    overrides = dict(overrides or {})
    for dotted, value in overrides.items():
        set_dotted(raw, dotted, value)
    if overrides and raw.get("variant"):
        for over in raw["variant"]:
            if isinstance(over, dict):
                for dotted, value in overrides.items():
                    set_dotted(over, dotted, value)
    try:
        sc = parse_scenario(raw, source=source)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    sc.variants()  # every variant must be valid too, and say so now
    return sc


def first_line(sc: Scenario) -> str:
    """The first line of a scenario's description, for listings."""
    return sc.description.strip().splitlines()[0] if sc.description.strip() else ""
