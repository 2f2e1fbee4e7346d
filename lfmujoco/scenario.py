"""Scenarios: the built-in registry and user TOML files, read with ``tomllib``.

A scenario file is a TOML table whose keys mirror the frozen dataclasses below;
each field's metadata says what it accepts. Unknown keys, missing required keys
and values of the wrong type or shape are rejected with the dotted key named.
Multi-run scenarios list ``[[variant]]`` tables: each has a ``label`` and any keys
of the main file, which override it for that run.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> sc = load_scenario("nominal")
>>> sc.trajectory.segment_times
(50.0, 50.0, 50.0)
>>> [v.label for v in load_scenario("methods").variants()]
['method1', 'method2', 'method3']
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
import typing
from importlib import resources
from pathlib import Path


__all__ = [
    "Scenario",
    "ScenarioError",
    "SCENARIO_DIR",
    "builtin_scenarios",
    "load_scenario",
    "parse_scenario",
]

SCENARIO_DIR = resources.files("lfmujoco.scenarios")


class ScenarioError(ValueError):
    """A scenario file or name that cannot be used; the message names the key."""


# -- value checkers: each takes (value, key) and returns the cleaned value --------------
def _real(v, key):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{key} must be a number, got {type(v).__name__} {v!r}")
    if not math.isfinite(v):
        raise ScenarioError(f"{key} must be finite, got {v!r}")
    return float(v)


def positive(v, key):
    v = _real(v, key)
    if v <= 0:
        raise ScenarioError(f"{key} must be > 0, got {v}")
    return v


def non_negative(v, key):
    v = _real(v, key)
    if v < 0:
        raise ScenarioError(f"{key} must be >= 0, got {v}")
    return v


real = _real


def integer(v, key):
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(f"{key} must be an integer, got {type(v).__name__} {v!r}")
    return v


def non_negative_int(v, key):
    v = integer(v, key)
    if v < 0:
        raise ScenarioError(f"{key} must be >= 0, got {v}")
    return v


def boolean(v, key):
    if not isinstance(v, bool):
        raise ScenarioError(f"{key} must be true or false, got {v!r}")
    return v


def text(v, key):
    if not isinstance(v, str):
        raise ScenarioError(f"{key} must be a string, got {type(v).__name__} {v!r}")
    return v


def choice(*options):
    def check(v, key):
        if v not in options:
            raise ScenarioError(f"{key} must be one of {list(options)}, got {v!r}")
        return v

    return check


def vector(n, element=real):
    """A list of n numbers; a single number is broadcast to all n."""

    def check(v, key):
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise ScenarioError(f"{key} must be a list of {n} numbers, got {v!r}")
        return tuple(element(x, f"{key}[{i}]") for i, x in enumerate(v))

    return check


def vector_any(element=real, minimum=1):
    def check(v, key):
        if not isinstance(v, (list, tuple)) or len(v) < minimum:
            raise ScenarioError(f"{key} must be a list of at least {minimum} numbers, got {v!r}")
        return tuple(element(x, f"{key}[{i}]") for i, x in enumerate(v))

    return check


def rows(n, minimum=1):
    def check(v, key):
        if not isinstance(v, (list, tuple)) or len(v) < minimum:
            raise ScenarioError(f"{key} must be a list of at least {minimum} rows of {n} numbers, got {v!r}")
        return tuple(vector(n)(row, f"{key}[{i}]") if isinstance(row, (list, tuple)) else
                     _bad_row(row, f"{key}[{i}]", n) for i, row in enumerate(v))

    return check


def _bad_row(row, key, n):
    raise ScenarioError(f"{key} must be a list of {n} numbers, got {row!r}")


def scalar_or_list(element):
    """A number (broadcast later) or a list of numbers."""

    def check(v, key):
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return element(v, key)
        if not isinstance(v, (list, tuple)) or not v:
            raise ScenarioError(f"{key} must be a number or a list of numbers, got {v!r}")
        return tuple(element(x, f"{key}[{i}]") for i, x in enumerate(v))

    return check


STATE_NAMES = ("x", "y", "psi", "u", "v", "r")


def sensor_list(v, key):
    if not isinstance(v, (list, tuple)) or not v:
        raise ScenarioError(f"{key} must be a non-empty list of state names from {list(STATE_NAMES)}, got {v!r}")
    for i, name in enumerate(v):
        if name not in STATE_NAMES:
            raise ScenarioError(f"{key}[{i}] must be one of {list(STATE_NAMES)}, got {name!r}")
    if len(set(v)) != len(v):
        raise ScenarioError(f"{key} lists a state twice: {list(v)}")
    return tuple(v)


def optional(check):
    def wrapped(v, key):
        return None if v is None else check(v, key)

    return wrapped


REQUIRED = dataclasses.MISSING


def field(check, default=REQUIRED, doc=""):
    """A scenario key: its checker, its default (none: required) and a short doc."""
    required = default is REQUIRED
    return dataclasses.field(
        default=None if required else default,
        metadata={"check": check, "doc": doc, "required": required},
    )


# -- sections ------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Gains:
    """Per-axis PID gains for (surge, sway, yaw)."""

    kp: tuple = field(vector(3, non_negative))
    ki: tuple = field(vector(3, non_negative), (0.0, 0.0, 0.0))
    kd: tuple = field(vector(3, non_negative), (0.0, 0.0, 0.0))


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Leader reference: waypoints (x m, y m, psi rad) with segment times, or a goal."""

    waypoints: typing.Optional[tuple] = field(optional(rows(3, minimum=2)), None)
    segment_times: typing.Optional[tuple] = field(optional(vector_any(positive)), None)
    continuity: str = field(choice("rest", "minsnap"), "rest")
    goal: typing.Optional[tuple] = field(optional(vector(3)), None, "constant reference instead")


@dataclasses.dataclass(frozen=True)
class Leader:
    kp: tuple = field(vector(3, non_negative))
    ki: tuple = field(vector(3, non_negative), (0.0, 0.0, 0.0))
    kd: tuple = field(vector(3, non_negative), (0.0, 0.0, 0.0))
    first_step: str = field(choice("zero", "hold"), "zero")
    # "difference": backward difference of the pose error (reproduces Table 7);
    # "velocity": the error rate from the measured/estimated velocity (Sec. 7.2).
    derivative: str = field(choice("difference", "velocity"), "difference")

    @property
    def gains(self) -> Gains:
        return Gains(self.kp, self.ki, self.kd)


@dataclasses.dataclass(frozen=True)
class Follower:
    method: int = field(choice(1, 2, 3), 1)
    output: str = field(choice("acceleration", "force"), "acceleration")
    kp: tuple = field(vector(3, non_negative), (5.0, 5.0, 5.0))
    ki: tuple = field(vector(3, non_negative), (0.0, 0.0, 0.0))
    kd: tuple = field(vector(3, non_negative), (0.0, 0.0, 0.0))
    first_step: str = field(choice("zero", "hold"), "zero")
    derivative_filter_tau: float = field(non_negative, 0.0, "s; 0 is off")
    formation_control: bool = field(boolean, True, "false: hold the start pose (negative control)")


@dataclasses.dataclass(frozen=True)
class Formation:
    k: tuple = field(vector(3, positive), (1.0, 1.0, 1.0))
    # Desired chi = (lambda_x, lambda_y, psi_LF) of eq. (28), with eq. (22)'s lambda
    # (the follower's position in the leader's frame): -4.24 m is 4.24 m behind.
    offset: tuple = field(vector(3), (-4.24, 0.0, 0.0))


@dataclasses.dataclass(frozen=True)
class Depth:
    """Depth and roll hold through the vertical thrusters (not in the paper)."""

    depth: float = field(real, 0.0, "operating depth below z = 0, m")
    heave: tuple = field(vector(3, non_negative), (1500.0, 100.0, 2000.0), "kp N/m, ki N/(m s), kd N s/m")
    roll: tuple = field(vector(3, non_negative), (300.0, 0.0, 400.0), "kp, ki, kd in N m per rad")


@dataclasses.dataclass(frozen=True)
class PayloadOptions:
    enabled: bool = field(boolean, True)
    side: float = field(positive, 0.5, "m")
    net_buoyancy_fraction: float = field(real, 0.0, "B - W over W; -0.1 is 10 % heavy")
    cog_below_cob: float = field(non_negative, 0.1, "m")
    cable_length: float = field(positive, 3.0, "m")


@dataclasses.dataclass(frozen=True)
class Estimation:
    """Section 7.2: disturbance, noise, pose-only sensing and the leader's KF."""

    enabled: bool = field(boolean, False)
    process_psd: tuple = field(vector(6, positive), (0.1,) * 6, "V_d of Table 8, filter design")
    # What the leader's sensors measure (eq. 21: the pose). A set that leaves the state
    # unobservable stops the run with NotObservableError.
    sensors: tuple = field(sensor_list, ("x", "y", "psi"), "measured states")
    measurement_cov: tuple = field(scalar_or_list(positive), 1.0, "V_n of Table 8, per sensor, filter design")
    disturbance_std: tuple = field(vector(6, non_negative), (0.01,) * 6, "simulated w(t) per state")
    measurement_std: tuple = field(scalar_or_list(non_negative), (1.0, 1.0, 0.0), "simulated v(t) per sensor")
    moving_average: int = field(non_negative_int, 0, "window of the Section 8 filter; 0 is off")
    # What the followers know of the leader. The paper ignores communication limits
    # (Sec. 7) and leaves a KF on the follower to future work (Sec. 8): "truth".
    followers_see: str = field(choice("truth", "estimate"), "truth")


@dataclasses.dataclass(frozen=True)
class Pulse:
    """Open-loop body wrench on the leader instead of its PID (the Fig. 7 test)."""

    wrench: tuple = field(vector(3), doc="surge N, sway N, yaw N m")
    start: float = field(non_negative, 0.0, "s")
    stop: float = field(non_negative, 0.0, "s")


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str = field(text)
    description: str = field(text, "")
    duration: float = field(positive, 200.0, "s")
    control_period: float = field(positive, 0.1, "s")
    timestep: float = field(positive, 0.01, "s, at most 0.01")
    seed: int = field(non_negative_int, 0)
    followers: int = field(non_negative_int, 1, "number of followers")
    initial: str = field(choice("origin", "formation"), "origin")
    hull_contacts: bool = field(boolean, False)
    current: tuple = field(vector(3), (0.0, 0.0, 0.0), "world frame, m/s")
    thrust_limit: float = field(positive, 300.0, "N")
    saturation: str = field(choice("clip", "scale"), "clip", "per-thruster clip (paper) or scale the block")
    settle_time: float = field(non_negative, 30.0, "s after which the formation is judged")
    trajectory: Trajectory = field(None)
    leader: Leader = field(None)
    follower: Follower = field(None, Follower())
    formation: Formation = field(None, Formation())
    depth: Depth = field(None, Depth())
    payload: PayloadOptions = field(None, PayloadOptions())
    estimation: Estimation = field(None, Estimation())
    pulse: typing.Optional[Pulse] = field(None, None)
    variant: tuple = field(None, (), "[[variant]] tables")
    label: str = field(text, "", "variant label")

    _raw: dict = dataclasses.field(default=None, repr=False, compare=False)

    def variants(self) -> list["Scenario"]:
        """One scenario per ``[[variant]]``, or ``[self]`` if there are none."""
        if not self.variant:
            return [self]
        out = []
        for i, over in enumerate(self.variant):
            raw = copy.deepcopy(self._raw)
            raw.pop("variant", None)
            _merge(raw, over)
            try:
                out.append(parse_scenario(raw, source=f"{self.name} variant {i}"))
            except ScenarioError as exc:
                raise ScenarioError(f"in [[variant]] {i} ({over.get('label', '?')!r}): {exc}") from None
        return out

    def replace(self, **changes) -> "Scenario":
        """A copy with top-level or dotted (``"payload.enabled"``) keys changed."""
        raw = copy.deepcopy(self._raw)
        for dotted, value in changes.items():
            node = raw
            *parents, last = dotted.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            node[last] = value
        return parse_scenario(raw, source=self.name)


def _merge(base: dict, over: dict) -> None:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _merge(base[k], v)
        else:
            base[k] = copy.deepcopy(v)


_SECTIONS = {
    "trajectory": Trajectory,
    "leader": Leader,
    "follower": Follower,
    "formation": Formation,
    "depth": Depth,
    "payload": PayloadOptions,
    "estimation": Estimation,
    "pulse": Pulse,
}


def _build(cls, raw, prefix: str):
    if not isinstance(raw, dict):
        raise ScenarioError(f"{prefix.rstrip('.') or 'scenario'} must be a table, got {raw!r}")
    known = {f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ScenarioError(
            f"unknown key {prefix}{unknown[0]}; allowed keys in this table: {sorted(known)}"
        )
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name.startswith("_"):
            continue
        key = prefix + f.name
        if f.name in _SECTIONS and cls is Scenario:
            if f.name in raw:
                kwargs[f.name] = _build(_SECTIONS[f.name], raw[f.name], key + ".")
            elif f.metadata["required"]:
                raise ScenarioError(f"missing required table [{key}]")
            continue
        if f.name == "variant" and cls is Scenario:
            v = raw.get("variant", [])
            if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
                raise ScenarioError("variant must be an array of tables ([[variant]])")
            for i, x in enumerate(v):
                if "label" not in x:
                    raise ScenarioError(f"missing required key variant[{i}].label")
            kwargs["variant"] = tuple(v)
            continue
        if f.name in raw:
            kwargs[f.name] = f.metadata["check"](raw[f.name], key)
        elif f.metadata["required"]:
            raise ScenarioError(f"missing required key {key}")
    return cls(**kwargs)


def parse_scenario(raw: dict, *, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a dict (as ``tomllib`` returns it)."""
    sc = _build(Scenario, raw, "")
    tr = sc.trajectory
    if tr.goal is None:
        if tr.waypoints is None or tr.segment_times is None:
            raise ScenarioError(
                "trajectory needs waypoints and segment_times (or a goal); "
                f"missing {'trajectory.waypoints' if tr.waypoints is None else 'trajectory.segment_times'}"
            )
        if len(tr.segment_times) != len(tr.waypoints) - 1:
            raise ScenarioError(
                f"trajectory.segment_times must have one entry per segment "
                f"({len(tr.waypoints) - 1}), got {len(tr.segment_times)}"
            )
    elif tr.waypoints is not None or tr.segment_times is not None:
        raise ScenarioError("trajectory: give either goal, or waypoints with segment_times, not both")
    if sc.duration < sc.control_period:
        raise ScenarioError(f"duration ({sc.duration} s) must be at least one control_period ({sc.control_period} s)")
    if sc.hull_contacts and sc.initial == "origin" and sc.followers > 0:
        raise ScenarioError(
            "hull_contacts = true needs initial = 'formation': from the origin start the hulls "
            "begin inside each other and would be thrown apart"
        )
    if sc.timestep > 0.01:
        raise ScenarioError(f"timestep must be at most 0.01 s, got {sc.timestep}")
    ratio = sc.control_period / sc.timestep
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(
            f"control_period ({sc.control_period} s) must be a whole multiple of timestep ({sc.timestep} s)"
        )
    est = sc.estimation
    per_sensor = {}
    for name in ("measurement_cov", "measurement_std"):
        value = getattr(est, name)
        if isinstance(value, float):
            value = (value,) * len(est.sensors)
        if len(value) != len(est.sensors):
            raise ScenarioError(
                f"estimation.{name} must have one entry per sensor {list(est.sensors)}, got {len(value)}"
            )
        per_sensor[name] = value
    sc = dataclasses.replace(sc, estimation=dataclasses.replace(est, **per_sensor))
    if sc.pulse is not None and sc.pulse.stop < sc.pulse.start:
        raise ScenarioError(f"pulse.stop ({sc.pulse.stop}) must not precede pulse.start ({sc.pulse.start})")
    if sc.followers > 1 and sc.payload.enabled:
        raise ScenarioError("followers > 1 with a payload is not supported yet; set payload.enabled = false")
    if sc.payload.net_buoyancy_fraction <= -1:
        raise ScenarioError(f"payload.net_buoyancy_fraction must be > -1, got {sc.payload.net_buoyancy_fraction}")
    return dataclasses.replace(sc, _raw=copy.deepcopy(raw))


def builtin_scenarios() -> dict[str, Path]:
    """Name -> file of every built-in scenario."""
    files = [p for p in SCENARIO_DIR.iterdir() if p.name.endswith(".toml")]
    return {p.name[: -len(".toml")]: p for p in sorted(files, key=lambda p: p.name)}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a TOML file by path."""
    path = Path(name_or_path)
    registry = builtin_scenarios()
    if str(name_or_path) in registry:
        path = registry[str(name_or_path)]
    elif path.suffix != ".toml" or not path.is_file():
        raise ScenarioError(
            f"unknown scenario {str(name_or_path)!r}; built-in scenarios: {sorted(registry)} "
            "(or give a path to a .toml file)"
        )
    with open(path, "rb") as fh:
        try:
            raw = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return parse_scenario(raw, source=str(path))


def first_line(sc: Scenario) -> str:
    """The first line of a scenario's description, for listings."""
    return sc.description.strip().splitlines()[0] if sc.description.strip() else ""

