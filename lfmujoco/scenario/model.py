"""Scenarios: a declared schema (pydantic v2), the built-in registry and user TOML files.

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

import copy
import json
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from lfmujoco.controllers.estimation import STATE_NAMES
from lfmujoco.params import CABLE, OPERATING_THRUST_N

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

SCENARIO_DIR = resources.files("lfmujoco.scenarios")


class ScenarioError(ValueError):
    """A scenario file or name that cannot be used; the message names the key."""


# -- value types -----------------------------------------------------------------------
def _broadcast(n: int):
    """A single number stands for all n entries (``kp = 2.0`` is ``[2, 2, 2]``)."""

    def before(v):
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return [v] * n
        return v

    return BeforeValidator(before)


Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
NonNegativeInt = Annotated[int, Field(strict=True, ge=0)]
Vec3 = Annotated[tuple[Real, Real, Real], _broadcast(3)]
Vec3NonNegative = Annotated[tuple[NonNegative, NonNegative, NonNegative], _broadcast(3)]
Vec3Positive = Annotated[tuple[Positive, Positive, Positive], _broadcast(3)]
Vec6NonNegative = Annotated[tuple[NonNegative, NonNegative, NonNegative, NonNegative, NonNegative, NonNegative],
                            _broadcast(6)]
Vec6Positive = Annotated[tuple[Positive, Positive, Positive, Positive, Positive, Positive], _broadcast(6)]
#: Names a hull may not take: the payload's model prefix, and the time series' own column
#: prefixes (``ref_x_m``, ``meas_x_m``, ``est_x_m``, ``payload_x_m``, ``t_s``).
RESERVED_NAMES = ("payload", "ref", "meas", "est", "t")


def _not_reserved(name: str) -> str:
    if name in RESERVED_NAMES:
        raise ValueError(f"{name!r} is reserved (the payload or a time-series column); reserved names: "
                         f"{list(RESERVED_NAMES)}")
    return name


Name = Annotated[str, Field(strict=True, pattern=r"^[A-Za-z][A-Za-z0-9_]*$"), AfterValidator(_not_reserved)]


def _known_vehicle(name: str) -> str:
    """A built-in vehicle's name or a vehicle folder's path, checked (lfmujoco.vehicles)."""
    from lfmujoco.vehicles import VehicleError, load_vehicle

    try:
        load_vehicle(name)
    except VehicleError as exc:
        raise ValueError(str(exc)) from None
    return name


VehicleName = Annotated[str, Field(strict=True, min_length=1), AfterValidator(_known_vehicle)]
_VEHICLE_TEXT = ("a built-in vehicle ('minerva', 'bluerov2_heavy'; models/vehicles/) or the path of a vehicle "
                 "folder (docs/vehicles.md)")


def _one_or_per_sensor(element):
    """A number (one value for every sensor) or a list, one per sensor."""
    return Union[Annotated[element, Field()], tuple[element, ...]]


class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True)


# -- sections ------------------------------------------------------------------------
class Trajectory(_Section):
    """The leader's reference: waypoints with segment times, or a constant goal."""

    waypoints: Optional[tuple[Vec3, ...]] = Field(
        None, description="waypoints (x m, y m, psi rad), at least 2 [Paper Table 5]")
    segment_times: Optional[tuple[Positive, ...]] = Field(
        None, description="duration of each segment, s; one per segment [Paper Sec. 7.1: 50 s]")
    continuity: Literal["rest", "minsnap"] = Field(
        "rest", description="'rest': 7th-order rest-to-rest segments (reproduces Table 7); "
        "'minsnap': one C6-continuous 7th-order spline [Paper Sec. 6]")
    goal: Optional[Vec3] = Field(None, description="constant reference (x m, y m, psi rad) instead of waypoints "
                                 "[Paper Sec. 7: (30, 20)]")

    @model_validator(mode="after")
    def _consistent(self):
        if self.goal is None:
            if self.waypoints is None or self.segment_times is None:
                missing = "waypoints" if self.waypoints is None else "segment_times"
                raise ValueError(f"needs waypoints and segment_times (or a goal); missing trajectory.{missing}")
            if len(self.waypoints) < 2:
                raise ValueError(f"trajectory.waypoints needs at least 2 waypoints, got {len(self.waypoints)}")
            if len(self.segment_times) != len(self.waypoints) - 1:
                raise ValueError(
                    f"trajectory.segment_times must have one entry per segment ({len(self.waypoints) - 1}), "
                    f"got {len(self.segment_times)}")
        elif self.waypoints is not None or self.segment_times is not None:
            raise ValueError("give either trajectory.goal, or trajectory.waypoints with segment_times, not both")
        return self

    @property
    def duration(self) -> float:
        return 0.0 if self.segment_times is None else float(sum(self.segment_times))


_CONTROLLER_TEXT = ("'pid' (the PID keys of this table), 'lqr' (LQR with integral action, controllers/lqr.py) or "
                    "'package.module:Class' (a class following lfmujoco.controllers.protocol); the table's other "
                    "keys are that controller's parameters, validated by its own Params (docs/controllers.md)")


def _controller_params(section, role: str):
    """Check a ``[leader]`` or ``[follower]`` table's controller and its parameters: the keys
    beyond the section's own go to the controller's schema (none for the PID)."""
    from lfmujoco.controllers.protocol import ControllerParamsError, ProtocolError, resolve_controller, validate_params

    extra = dict(section.model_extra or {})
    if section.controller == "pid":
        if extra:
            key = sorted(extra)[0]
            pid_keys = sorted(set(type(section).model_fields) - {"controller"})
            raise ValueError(f"{role}.{key}: unknown key; allowed keys in this table: {pid_keys} and controller "
                             "(another controller takes its own keys)")
        return section
    try:
        validate_params(resolve_controller(section.controller, role, f"{role}.controller"), extra)
    except ProtocolError as exc:
        text = str(exc)
        raise ValueError(text if text.startswith(role) else f"{role}.controller: {text}") from None
    except ControllerParamsError as exc:
        raise ValueError(f"{role}.{exc}") from None
    return section


def _lqr_keys_schema(schema: dict) -> None:
    """The JSON Schema of a controller table: its own keys and the LQR's; a plug-in's keys are
    checked by its Params at load time, not by an editor (docs/controllers.md)."""
    import dataclasses as _dc

    from lfmujoco.controllers.lqr import LQIParams

    for f in _dc.fields(LQIParams):
        schema["properties"].setdefault(f.name, {"description": f"controller = 'lqr' only: LQIParams.{f.name} "
                                                 "(controllers/lqr.py)"})
    schema["additionalProperties"] = False


class _ControllerSection(_Section):
    # a controller other than the PID reads the table's other keys (validated by its Params)
    model_config = ConfigDict(frozen=True, extra="allow", validate_default=True, json_schema_extra=_lqr_keys_schema)

    def controller_params(self) -> dict:
        """The table's keys for a controller other than the PID (none for 'pid')."""
        return dict(self.model_extra or {})


class Leader(_ControllerSection):
    """The leader's controller: by default the PID on its pose error (output: body force), [Paper Sec. 3]."""

    controller: Annotated[str, Field(strict=True, min_length=1)] = Field("pid", description=_CONTROLLER_TEXT)
    vehicle: VehicleName = Field("minerva", description="the leader's vehicle: " + _VEHICLE_TEXT)
    kp: Optional[Vec3NonNegative] = Field(None, description="surge N/m, sway N/m, yaw N m/rad [Paper Tables 3, 6, 9]; "
                                          "required with controller = 'pid'")
    ki: Vec3NonNegative = Field((0.0, 0.0, 0.0), description="N/(m s), N/(m s), N m/(rad s)")
    kd: Vec3NonNegative = Field((0.0, 0.0, 0.0), description="N s/m, N s/m, N m s/rad")
    first_step: Literal["zero", "hold"] = Field(
        "zero", description="previous error at the first step: 'zero' (the paper's derivative kick) or 'hold'")
    derivative: Literal["difference", "velocity"] = Field(
        "difference", description="'difference': backward difference of the pose error (reproduces Table 7); "
        "'velocity': the error rate from the measured or estimated velocity [Paper Sec. 7.2]")
    anti_windup: bool = Field(True, description="conditional integration while the thrusters saturate "
                              "(docs/teams.md); only acts where ki > 0")

    @model_validator(mode="after")
    def _controller(self):
        if self.controller == "pid" and self.kp is None:
            raise ValueError("missing required key leader.kp (the PID's; or choose another leader.controller)")
        return _controller_params(self, "leader")


class Follower(_ControllerSection):
    """Every follower's controller: by default the PID of one of the paper's Methods 1-3 [Paper Sec. 3]."""

    controller: Annotated[str, Field(strict=True, min_length=1)] = Field("pid", description=_CONTROLLER_TEXT)
    method: Literal[1, 2, 3] = Field(1, description="1: PID on the velocity error; 2: on the pose from integrated "
                                     "velocities; 3: on the eq. (34) pose [Paper Sec. 3]")
    output: Literal["acceleration", "force"] = Field(
        "acceleration", description="gain reading: PID output times M (acceleration), or as a force "
        "(docs/follower-gains.md)")
    kp: Vec3NonNegative = Field((5.0, 5.0, 5.0), description="per axis surge, sway, yaw [Paper Tables 3, 6, 9]")
    ki: Vec3NonNegative = Field((0.0, 0.0, 0.0), description="per axis surge, sway, yaw")
    kd: Vec3NonNegative = Field((0.0, 0.0, 0.0), description="per axis surge, sway, yaw")
    first_step: Literal["zero", "hold"] = Field("zero", description="as leader.first_step")
    derivative_filter_tau: NonNegative = Field(0.0, description="s, first-order low-pass on the derivative; 0 is off")
    formation_control: bool = Field(True, description="false: hold the start pose (a negative control)")
    anti_windup: bool = Field(True, description="conditional integration while the thrusters saturate "
                              "(docs/teams.md); only acts where ki > 0")

    @model_validator(mode="after")
    def _controller(self):
        return _controller_params(self, "follower")


class FollowerSpec(_Section):
    """One follower of the team: where it flies, relative to which hull."""

    name: Optional[Name] = Field(None, description="default 'follower' for one, else 'follower1', 'follower2', ...")
    offset: Vec3 = Field(description="(lambda_x m, lambda_y m, psi_LF rad): its position in the body frame of the "
                         "hull it follows (x forward, y to port) and the heading difference, eq. (22)-(26)")
    follows: Name = Field("leader", description="'leader' or the name of another follower (a chain)")
    vehicle: Optional[VehicleName] = Field(None, description="this follower's vehicle: " + _VEHICLE_TEXT +
                                           "; default the leader's")


class Formation(_Section):
    """The team's shape: one leader and its followers [Paper Sec. 3, Table 2]."""

    k: Vec3Positive = Field((1.0, 1.0, 1.0), description="formation gain, 1/s, eq. (33) [Paper: 0.5 (Table 3), 1]")
    offset: Optional[Vec3] = Field(
        None, description="the single follower's offset (lambda_x m, lambda_y m, psi_LF rad); default "
        "(-4.24, 0, 0), 4.24 m behind [Paper Table 2]")
    shape: Optional[Literal["column", "abreast", "vee"]] = Field(
        None, description="a named shape of `count` followers, `spacing` apart (docs/teams.md)")
    count: NonNegativeInt = Field(1, description="number of followers of a named shape")
    spacing: Positive = Field(4.24, description="m between neighbouring hulls of a named shape [Paper Table 2]")
    followers: Optional[tuple[FollowerSpec, ...]] = Field(
        None, description="[[formation.followers]] tables, one per follower; [] for the leader alone")

    @model_validator(mode="after")
    def _one_way(self):
        given = [k for k in ("offset", "shape", "followers") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"give one of formation.offset, formation.shape, formation.followers; got {given}")
        if "count" in self.model_fields_set and self.shape is None:
            raise ValueError("formation.count only applies to a named formation.shape")
        if "spacing" in self.model_fields_set and self.shape is None:
            raise ValueError("formation.spacing only applies to a named formation.shape")
        return self


class Depth(_Section):
    """Depth and roll hold through the vertical thrusters (not in the paper; needed in 6DOF)."""

    depth: Real = Field(0.0, description="operating depth below z = 0, m")
    heave: Vec3NonNegative = Field((1500.0, 100.0, 2000.0), description="kp N/m, ki N/(m s), kd N s/m")
    roll: Vec3NonNegative = Field((300.0, 0.0, 400.0), description="kp, ki, kd in N m per rad")
    pitch: Optional[Vec3NonNegative] = Field(None, description="kp, ki, kd in N m per rad: pitch hold, for vehicles "
                                             "whose vertical thrusters can pitch them (BlueROV2 Heavy); default the "
                                             "roll gains. Minerva cannot pitch (no actuator) and ignores it")


class PayloadOptions(_Section):
    """The cubic payload and its cables [Paper Sec. 5; DNV-RP-H103]."""

    enabled: bool = Field(True, description="false: the paper's hulls-only setting")
    side: Positive = Field(0.5, description="cube side, m (the paper gives none; docs/payload.md)")
    net_buoyancy_fraction: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=-1)] = Field(
        0.0, description="(B - W) / W; -0.1 is 10 % heavy, 0 neutral [Paper Sec. 5]")
    cog_below_cob: NonNegative = Field(0.1, description="m, ballast in the floor (our choice)")
    swing_angle_deg: Annotated[float, Field(strict=True, gt=0, lt=90)] = Field(
        45.0, description="angle below the horizontal of the cables to the farthest hulls, deg [Paper Sec. 5]")
    cable_length: Optional[Positive] = Field(
        None, description="m: length of the cables to the farthest hulls, instead of swing_angle_deg "
        "[Paper Sec. 5: 3 m at 45 deg]")
    cable_lengths: Optional[tuple[Positive, ...]] = Field(
        None, description="m, one per hull (leader first), overriding the lengths the geometry gives")
    padeye_spread: NonNegative = Field(
        0.0, description="m: each padeye sits this far from the top-face centre, towards its hull")

    @model_validator(mode="after")
    def _geometry(self):
        if self.cog_below_cob >= self.side / 2:
            raise ValueError(f"payload.cog_below_cob ({self.cog_below_cob} m) must be below half the side "
                             f"({self.side / 2} m)")
        if self.padeye_spread > self.side / 2:
            raise ValueError(f"payload.padeye_spread ({self.padeye_spread} m) must lie on the top face, "
                             f"at most side/2 = {self.side / 2} m")
        if self.cable_length is not None and "swing_angle_deg" in self.model_fields_set:
            raise ValueError("give payload.cable_length or payload.swing_angle_deg, not both")
        return self


class SoftElement(_Section):
    """[cables.soft_element]: a soft in-line element (a shock absorber or soft sling) in series
    with each rope; once its stroke is used up it bottoms out onto the rope (docs/payload.md, "Ropes")."""

    stiffness_N_per_m: Positive = Field(description="N/m, the element's stiffness k_s; in series with the rope's "
                                        "EA / L until it bottoms out")
    stroke_m: Positive = Field(description="m, the element's stroke s: it bottoms out at tension k_s s, and the "
                               "rope alone carries any further stretch")


class Cables(_Section):
    """[cables]: the ropes from the hulls to the payload, each a spring EA / L with a damper,
    slack when shorter than its length (docs/payload.md)."""

    material: Optional[Literal["polyester", "nylon", "hmpe", "wire"]] = Field(
        None, description="the rope's material: MBL, EA and mass per metre at diameter_m from NREL MoorPy's "
        "line-property coefficients (lfmujoco.ropes, docs/payload.md 'Ropes'); absent: the default rope, 12 mm "
        "polyester, MBL 22.6 kN [The Engineering ToolBox], EA 452 kN")
    safety_factor: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1)] = Field(
        CABLE.safety_factor, description="WLL = MBL / safety_factor [ASME B30.9: design factor 5 for synthetic-rope "
        "and wire-rope slings]")
    soft_element: Optional[SoftElement] = Field(None, description="a soft in-line element in series with each rope "
                                                "(absent: none)")
    EA_N: Positive = Field(CABLE.EA_N, description="N, each rope's axial stiffness EA; its spring is EA / L "
                           "[12 mm polyester, MBL 22.6 kN: EA = 20 x MBL, docs/payload.md]; with a material, "
                           "set only to override the material's static EA")
    damping_ratio: NonNegative = Field(CABLE.damping_ratio, description="damping ratio of each taut rope's axial "
                                       "mode on its effective mass (our choice, docs/payload.md)")
    diameter_m: Positive = Field(CABLE.diameter_m, description="m, the rope's nominal diameter [12 mm polyester]; "
                                 "with a material, the diameter its MBL, EA and mass per metre are evaluated at")
    snap_rate_N_per_s: Positive = Field(
        CABLE.snap_rate_N_per_s, description="N/s: a slack rope that turns taut with its tension rising faster than this (EA / L "
        "times its stretch rate at that instant) counts as a snap (docs/payload.md)")


class CableFault(_Section):
    """[[cable_faults]]: a cable that breaks (docs/payload.md)."""

    hull: Name = Field(description="the hull whose cable breaks: 'leader', 'follower', ...")
    start_s: NonNegative = Field(description="s, when it breaks (from the first control period at or after it); "
                                 "it carries nothing from then on")


class Estimation(_Section):
    """Section 7.2: disturbance, noise, pose-only sensing and the leader's Kalman filter."""

    enabled: bool = Field(False, description="disturbance w(t), noise v(t) and the leader's KF")
    process_psd: Vec6Positive = Field((0.1,) * 6, description="V_d for the filter design, per state "
                                      "[Paper Table 8]; docs/estimation.md")
    sensors: tuple[Literal[STATE_NAMES], ...] = Field(("x", "y", "psi"), description=f"measured states from "
                                                      f"{list(STATE_NAMES)} [Paper eq. (21): the pose]")
    measurement_cov: _one_or_per_sensor(Positive) = Field(1.0, description="V_n per sensor, filter design [Paper Table 8]")
    disturbance_std: Vec6NonNegative = Field((0.01,) * 6, description="simulated w(t), std per state and period")
    pose_disturbance: Literal["jump", "kick"] = Field(
        "jump", description="how w(t)'s pose part moves the leader each period: 'jump' displaces its pose by w dt "
        "at once (the paper's discrete model, eq. 17); 'kick' adds w_k - w_(k-1) to its velocity, so that it drifts "
        "by about w dt over the period, which a rope can carry (docs/estimation.md, docs/payload.md)")
    measurement_std: _one_or_per_sensor(NonNegative) = Field((1.0, 1.0, 0.0), description="simulated v(t), std per sensor "
                                                      "(m, m, rad) [Paper Table 8]")
    moving_average: NonNegativeInt = Field(0, description="window of the Section 8 filter, samples; 0 is off")
    followers_see: Literal["truth", "estimate"] = Field(
        "truth", description="what the followers know of the leader [Paper Sec. 7: communication ignored]")
    followers: bool = Field(False, description="each follower measures its own pose with noise and runs its own "
                            "filter, instead of reading the truth [Paper Sec. 8, future work]")
    follower_sensors: tuple[Literal[STATE_NAMES], ...] = Field(("x", "y", "psi"), description="what each follower "
                                                               "measures of itself; default pose-only, as the leader")
    follower_measurement_std: _one_or_per_sensor(NonNegative) = Field(
        (1.0, 1.0, 0.0), description="simulated noise of a follower's own measurement, std per follower_sensors "
        "entry [Paper Table 8]")
    follower_measurement_cov: _one_or_per_sensor(Positive) = Field(
        1.0, description="V_n of a follower's own filter, per follower_sensors entry [Paper Table 8]")
    follower_process_psd: Vec6Positive = Field((0.1,) * 6, description="V_d of a follower's own filter, per state "
                                               "[Paper Table 8, as the leader's]")
    target_model: Literal["linear", "constant_velocity"] = Field(
        "linear", description="how a follower predicts the hull it follows between messages: its body velocity "
        "decaying through the linear damping of eq. (19) (its thrust unknown), or held")
    target_process_psd: Vec6Positive = Field((1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-4), description="V_d of a "
                                             "follower's filter of its target, per state, (state unit)^2/s "
                                             "(docs/communication.md)")
    message_cov: Vec6Positive = Field((0.25, 0.25, 1e-4, 0.01, 0.01, 1e-4), description="covariance of a received "
                                      "state (the sender's own estimate error), per state: 0.5 m, 0.01 rad, "
                                      "0.1 m/s, 0.01 rad/s")
    compensate_delay: bool = Field(True, description="apply each message at its send time and carry it forward; "
                                   "false: as if it were sent now")

    @model_validator(mode="after")
    def _check_sensors(self):
        if not self.sensors:
            raise ValueError("estimation.sensors must name at least one state")
        if len(set(self.sensors)) != len(self.sensors):
            raise ValueError(f"estimation.sensors lists a state twice: {list(self.sensors)}")
        self._one_per_sensor(("measurement_cov", "measurement_std"), self.sensors, "sensor")
        if not self.follower_sensors or len(set(self.follower_sensors)) != len(self.follower_sensors):
            raise ValueError(f"estimation.follower_sensors must name each state once, got {list(self.follower_sensors)}")
        self._one_per_sensor(("follower_measurement_cov", "follower_measurement_std"), self.follower_sensors,
                             "follower sensor")
        return self

    def _one_per_sensor(self, keys, sensors, what: str) -> None:
        """Each of ``keys`` a number, or a list with one entry per sensor."""
        for name in keys:
            value = getattr(self, name)
            if isinstance(value, tuple) and len(value) != len(sensors):
                raise ValueError(f"estimation.{name} must have one entry per {what} {list(sensors)}, "
                                 f"got {len(value)}")

    def per_sensor(self, name: str) -> tuple[float, ...]:
        value = getattr(self, name)
        n = len(self.follower_sensors if name.startswith("follower_") else self.sensors)
        return tuple(value) if isinstance(value, tuple) else (float(value),) * n


Probability = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1)]


class Quantisation(_Section):
    """The resolution of each field of a link message; 0 keeps a field exact."""

    position_m: NonNegative = Field(0.0, description="x and y, m")
    heading_rad: NonNegative = Field(0.0, description="psi, rad")
    velocity_mps: NonNegative = Field(0.0, description="u and v, m/s")
    yaw_rate_radps: NonNegative = Field(0.0, description="r, rad/s")


class GilbertElliott(_Section):
    """A two-state burst-loss channel, stepped once per message (Gilbert 1960; Elliott 1963)."""

    p_good_to_bad: Probability = Field(description="per message, from the good state to the bad")
    p_bad_to_good: Probability = Field(description="per message, from the bad state to the good")
    loss_in_good: Probability = Field(0.0, description="probability that a message is lost in the good state")
    loss_in_bad: Probability = Field(1.0, description="probability that a message is lost in the bad state")


class Link(_Section):
    """The acoustic link from each hull to its followers (lfmujoco.link; docs/communication.md).

    Every key at its default is the paper's ideal link (Sec. 7: "these limitations were
    ignored"): the follower reads the state of the hull it follows in the same period."""

    period_s: NonNegative = Field(0.0, description="each sender broadcasts once per period, s; 0: every control "
                                  "period")
    latency_s: NonNegative = Field(0.0, description="fixed processing delay, s")
    sound_speed_mps: Positive = Field(1500.0, description="m/s; range / c is added to the delay [sea water: "
                                      "1450-1550 m/s]")
    loss: Probability = Field(0.0, description="probability that a message is lost")
    burst_length_s: NonNegative = Field(0.0, description="mean length of a burst of losses, s; 0: independent "
                                        "losses")
    gilbert_elliott: Optional[GilbertElliott] = Field(None, description="the burst channel given directly, instead "
                                                      "of loss and burst_length_s")
    tdma: bool = Field(False, description="the senders share one channel in slots: sender j sends in slot j of each "
                       "cycle of max(period_s, n_senders x slot)")
    slot_s: NonNegative = Field(0.0, description="TDMA slot, s; 0: message_bits / bit_rate_bps")
    bit_rate_bps: NonNegative = Field(0.0, description="bits/s; with message_bits, the time on the water is added to "
                                      "the delay [WHOI Micro-Modem: 80-5400 bps]")
    message_bits: NonNegativeInt = Field(0, description="bits in one message")
    quantisation: Quantisation = Field(Quantisation(), description="field resolutions of a message")
    usbl_period_s: NonNegative = Field(0.0, description="a USBL-like range and bearing of the target from the "
                                       "follower every period, s; 0: none")
    usbl_range_std_m: NonNegative = Field(0.1, description="m, std of the USBL range")
    usbl_bearing_std_rad: NonNegative = Field(0.01, description="rad, std of the USBL bearing")

    @model_validator(mode="after")
    def _consistent(self):
        if self.gilbert_elliott is not None and self.model_fields_set & {"loss", "burst_length_s"}:
            raise ValueError("give link.gilbert_elliott or link.loss (with link.burst_length_s), not both")
        if self.message_bits and not self.bit_rate_bps:
            raise ValueError("link.message_bits needs link.bit_rate_bps")
        if self.bit_rate_bps and not self.message_bits:
            raise ValueError("link.bit_rate_bps needs link.message_bits")
        if self.tdma and not (self.slot_s or self.bit_rate_bps):
            raise ValueError("link.tdma needs link.slot_s, or link.bit_rate_bps and link.message_bits")
        if self.tdma:
            self._check_slot()
        # bursts that fit the loss are checked by Scenario._check_link: they are counted in
        # cycles, which depend on the control period and the team's senders
        return self

    def _check_slot(self) -> None:
        """A message that fits its TDMA slot, and a slot that fits the period."""
        from lfmujoco.link import link_slot

        transmit, slot = link_slot(self)
        if self.slot_s and transmit > self.slot_s + 1e-12:
            raise ValueError(f"link.message_bits ({self.message_bits}) at link.bit_rate_bps ({self.bit_rate_bps:g}) "
                             f"is {transmit * 1e3:.4g} ms on the water, longer than its TDMA slot, link.slot_s "
                             f"({self.slot_s * 1e3:.4g} ms): give link.slot_s >= {transmit:.4g} s, fewer bits or a "
                             "faster bit rate")
        if self.period_s and slot > self.period_s + 1e-12:
            what = (f"link.slot_s ({self.slot_s:g} s)" if self.slot_s else
                    f"link.message_bits / link.bit_rate_bps ({transmit:.4g} s, the TDMA slot with link.slot_s = 0)")
            raise ValueError(f"{what} is longer than link.period_s ({self.period_s:g} s): one slot would stretch "
                             "every sender's cycle past the period; give a slot no longer than link.period_s, or a "
                             "longer link.period_s")

    @property
    def ideal(self) -> bool:
        """Every key at its default (the sound speed aside): the paper's link."""
        return (self.period_s == 0 and self.latency_s == 0 and self.loss == 0 and self.gilbert_elliott is None
                and not self.tdma and not self.bit_rate_bps and self.usbl_period_s == 0
                and self.quantisation == Quantisation())


class Pulse(_Section):
    """An open-loop body wrench on the leader instead of its PID (the Fig. 7 test)."""

    wrench: Vec3 = Field(description="surge N, sway N, yaw N m")
    start: NonNegative = Field(0.0, description="s")
    stop: NonNegative = Field(0.0, description="s")

    @model_validator(mode="after")
    def _order(self):
        if self.stop < self.start:
            raise ValueError(f"pulse.stop ({self.stop}) must not precede pulse.start ({self.start})")
        return self


class Hydro(_Section):
    """The hydrodynamic model of every body (docs/performance.md)."""

    coriolis: Literal["full", "paper"] = Field(
        "full", description="'full': Fossen's added-mass Coriolis and Munk terms; 'paper': dropped, as eq. (11)'s "
        "assumption 3")


#: ``thrusters = "realistic"``: values from Blue Robotics' T200 data sheet where it gives
#: them ("T200 Thruster" technical details, 16 V), our choice where it does not
#: (docs/thrusters.md says which is which).
THRUSTER_PRESETS = {
    "ideal": {},  # the paper's thruster: every key at its default
    "realistic": {
        "reverse_fraction": 4.1 / 5.25,  # T200 at 16 V: 4.1 kgf reverse / 5.25 kgf forward [T200 data sheet]
        # T200 ESC: +-25 us dead band about 1500 us in a +-400 us range [T200 data sheet]; with thrust
        # ~ n|n| (Fossen 2011, propeller thrust) and command ~ n, (25/400)^2 of the 340 N maximum (our reading)
        "dead_band_N": (25.0 / 400.0) ** 2 * 340.0,
        "time_constant_s": 0.2,  # s, the example; no data sheet gives one (our choice)
        "slew_rate_N_per_s": 500.0,  # N/s, the example; no data sheet gives one (our choice)
    },
}


def _preset(value):
    """``thrusters = "realistic"`` is ``[thrusters] preset = "realistic"``."""
    return {"preset": value} if isinstance(value, str) else value


class Thrusters(_Section):
    """[thrusters]: every hull's thruster response (docs/thrusters.md). A preset gives
    every key it names; a key set in the table beside it wins."""

    preset: Literal["ideal", "realistic"] = Field("ideal", description="'ideal': the paper's thruster; "
                                                  "'realistic': the values of docs/thrusters.md (T200 data sheet)")
    time_constant_s: NonNegative = Field(0.0, description="s, first-order lag of each thruster's force behind its "
                                         "command [Yoerger et al. 1990; MuJoCo filterexact]; 0: none")
    slew_rate_N_per_s: Optional[Positive] = Field(None, description="N/s, the fastest the force may change; "
                                                  "none: unlimited")
    dead_band_N: NonNegative = Field(0.0, description="N, below thrust_limit: a requested force of smaller "
                                     "magnitude is not delivered (the thruster is asked for none)")
    reverse_fraction: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = Field(
        1.0, description="reverse limit as a fraction of the forward one [T200: 4.1/5.25 kgf at 16 V]")

    @model_validator(mode="before")
    @classmethod
    def _fill_preset(cls, data):
        if isinstance(data, dict) and data.get("preset") in THRUSTER_PRESETS:
            return {**THRUSTER_PRESETS[data["preset"]], **data}
        return data

    @property
    def ideal(self) -> bool:
        """Whether every thruster is the paper's: no lag, no slew limit, no dead band, symmetric."""
        return (self.time_constant_s == 0 and self.slew_rate_N_per_s is None and self.dead_band_N == 0
                and self.reverse_fraction == 1)


class Fault(_Section):
    """[[faults]]: one thruster that fails (docs/thrusters.md)."""

    hull: Name = Field(description="the hull's name: 'leader', 'follower', ...")
    thruster: Annotated[int, Field(strict=True, ge=1, le=5)] = Field(description="1 to 5, the paper's numbering "
                                                                     "(1 sway, 2 and 3 vertical, 4 and 5 axial)")
    start_s: NonNegative = Field(description="s, when it fails (from the first control period at or after it)")
    kind: Literal["dead", "stuck", "weak"] = Field(description="'dead': no thrust; 'stuck': holds value_N; 'weak': "
                                                   "gives fraction of its thrust")
    value_N: Real = Field(0.0, description="N, the force a stuck thruster holds")
    fraction: Probability = Field(1.0, description="what a weak thruster gives of its thrust, in [0, 1]")
    known: bool = Field(False, description="true: the allocator is told and plans without it; false: only the "
                        "delivered-force feedback tells the controllers")


class GaussMarkovSpec(_Section):
    """One quantity of the current as a first-order Gauss-Markov process, its mean from current.

    The process relaxes to its mean with the time constant and wanders by ``std`` about it,
    clipped to [min, max] (docs/sea.md)."""

    std: NonNegative = Field(0.0, description="stationary standard deviation (m/s, or deg for an angle); 0: "
                             "constant at the mean (UUV Simulator's noiseAmp, here independent of the period) [Fossen 2011 Sec. 8.3]")
    time_constant_s: Positive = Field(60.0, description="s, 1/mu: how long a departure from the mean lasts "
                                      "[UUV Simulator mu; ours: 60 s]")
    min: Optional[Real] = Field(None, description="lower limit (m/s, or deg); the process is clipped to it; "
                                "none: unbounded")
    max: Optional[Real] = Field(None, description="upper limit (m/s, or deg); none: unbounded")

    @model_validator(mode="after")
    def _limits(self):
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"min ({self.min}) must be less than max ({self.max})")
        return self


class SpeedSpec(GaussMarkovSpec):
    """The current's speed as a Gauss-Markov process, m/s, its mean the norm of current."""

    min: Optional[NonNegative] = Field(0.0, description="m/s, lower limit of the speed (>= 0)")
    max: Optional[Positive] = Field(None, description="m/s, upper limit of the speed; none: unbounded")


class SeaProfile(_Section):
    """The current against depth: a power law of the height above the seabed (docs/sea.md)."""

    seabed_z_m: Real = Field(-20.0, description="m, world z of the seabed, where the current is 0 "
                             "(models/scene.xml's seabed)")
    reference_z_m: Real = Field(0.0, description="m, world z at which the current is the scenario's (the hulls "
                                "fly at z = 0)")
    exponent: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = Field(
        1.0 / 7.0, description="alpha of ((z - z_bed) / (z_ref - z_bed))^alpha [the 1/7 power law of tidal "
        "currents]")

    @model_validator(mode="after")
    def _above(self):
        if not self.reference_z_m > self.seabed_z_m:
            raise ValueError(f"reference_z_m ({self.reference_z_m} m) must be above seabed_z_m "
                             f"({self.seabed_z_m} m)")
        return self


class Sea(_Section):
    """A sea current that varies in time and with depth (docs/sea.md); absent, the constant current.

    Absent, the current is the constant ``current`` on every body."""

    speed: SpeedSpec = Field(SpeedSpec(), description="the speed as a Gauss-Markov process, mean |current|")
    horizontal_angle_deg: GaussMarkovSpec = Field(
        GaussMarkovSpec(), description="the direction in the horizontal plane from +x, deg, mean that of current")
    vertical_angle_deg: GaussMarkovSpec = Field(
        GaussMarkovSpec(), description="the angle above the horizontal plane, deg, mean that of current")
    profile: Optional[SeaProfile] = Field(None, description="the current against depth; none: the same at "
                                          "every depth")


class Requirements(_Section):
    """Thresholds of the verdicts [Paper Sec. 4] and of station keeping (ours, docs/teams.md)."""

    follower_rmse_m: Positive = Field(3.0, description="requirement 1, per axis [Paper Sec. 4]")
    leader_rmse_m: Positive = Field(5.0, description="requirement 2, per axis [Paper Sec. 4]")
    station_error_m: Positive = Field(1.0, description="largest station error of each follower after the settle "
                                      "time, m (ours: a third of the paper's 3 m cable)")
    heading_error_deg: Positive = Field(10.0, description="largest heading error of each follower after the "
                                        "settle time, deg (ours)")
    slack_sling_fraction: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = Field(
        0.9, description="the payload's slack-sling criterion: each cable's dynamic unloading (its static tension "
        "less its least) at most this fraction of its static tension [DNV-RP-H103, Sec. 4.4.3: F_hyd <= 0.9 "
        "F_static-min]")
    max_daf: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1)] = Field(
        2.0, description="the payload's rigging verdict: each cable's dynamic amplification factor (peak tension "
        "over static) at most this, >= 1 [Noble Denton 0027/ND Rev 11, Table 5-1: 1.10 to 2.44 for an offshore lift "
        "in air; subsea, a lift analysis sets it (docs/payload.md)]")
    max_snaps: NonNegativeInt = Field(0, description="the payload's rigging verdict: snaps (a slack cable turning "
                                      "taut, docs/payload.md) allowed over the run, all cables [ours]")


class Scenario(_Section):
    """One scenario: a team, its mission, its environment and what is judged."""

    name: Annotated[str, Field(strict=True, min_length=1)] = Field(description="the scenario's name")
    description: str = Field("", description="first line is shown by --list")
    duration: Positive = Field(200.0, description="simulated time, s [Paper Sec. 7: 200 s]")
    control_period: Positive = Field(0.1, description="s, a whole multiple of timestep [Paper: 0.1 s, Sec. 7.1]")
    timestep: Annotated[float, Field(strict=True, gt=0, le=0.01)] = Field(0.01, description="physics step, s, "
                                                                          "at most 0.01")
    seed: NonNegativeInt = Field(0, description="random seed of the disturbance and noise")
    initial: Literal["auto", "origin", "formation"] = Field(
        "auto", description="'origin': every hull at (0, 0, 0) [Paper Sec. 5]; 'formation': on station with the "
        "payload hanging at rest; 'auto': formation with a payload, origin without")
    hull_contacts: Union[bool, Literal["auto"]] = Field("auto", description="hull-hull collisions; 'auto': on "
                                                        "unless the hulls start at the origin")
    current: Vec3 = Field((0.0, 0.0, 0.0), description="sea current, world frame, m/s [Paper Sec. 7.2: 0.2 m/s]; "
                          "with [sea], its mean")
    sea: Optional[Sea] = Field(None, description="[sea]: the current varying in time (Gauss-Markov) and with "
                               "depth; none: the constant current")
    thrust_limit: Positive = Field(OPERATING_THRUST_N, description="per thruster, N [Paper Sec. 3: 300 N operating "
                                   "limit]")
    saturation: Literal["priority", "clip", "scale"] = Field(
        "priority", description="'priority': within the limits exactly, else the moment first (docs/teams.md); "
        "'clip': each thruster on its own [the paper's]; 'scale': the block scaled")
    settle_time: NonNegative = Field(30.0, description="s after which the formation is judged")
    gains: Literal["si", "bis"] = Field(
        "si", description="'si': every gain as given; 'bis': the leader's, followers', depth and formation gains are "
        "non-dimensional in Fossen's Bis system, each hull's scaled by its vehicle's mass, length and g "
        "(lfmujoco.scaling, docs/vehicles.md); Method 1 with output 'acceleration' only")
    hydro: Hydro = Field(Hydro(), description="the hydrodynamic model")
    trajectory: Trajectory = Field(description="the leader's reference")
    leader: Leader = Field(description="the leader's controller")
    follower: Follower = Field(Follower(), description="every follower's controller")
    formation: Formation = Field(Formation(), description="the team")
    depth: Depth = Field(Depth(), description="depth and roll hold")
    payload: PayloadOptions = Field(PayloadOptions(), description="payload and cables")
    estimation: Estimation = Field(Estimation(), description="disturbance, noise and the leader's KF")
    link: Link = Field(Link(), description="the acoustic link from each hull to its followers")
    pulse: Optional[Pulse] = Field(None, description="an open-loop wrench instead of the leader's PID")
    requirements: Requirements = Field(Requirements(), description="verdict thresholds")
    faults: tuple[Fault, ...] = Field((), description="[[faults]] tables: thrusters that fail")
    cables: Cables = Field(Cables(), description="the ropes of the payload's cables")
    cable_faults: tuple[CableFault, ...] = Field((), description="[[cable_faults]] tables: cables that break")
    thrusters: Annotated[Thrusters, BeforeValidator(_preset)] = Field(
        Thrusters(), description="the thrusters' response: a [thrusters] table, or a preset's name "
        "(thrusters = \"realistic\")")
    variant: tuple[dict[str, Any], ...] = Field((), description="[[variant]] tables: a label and overrides")
    label: str = Field("", description="the variant's label")

    @model_validator(mode="after")
    def _whole(self):
        if self.duration < self.control_period:
            raise ValueError(f"duration ({self.duration} s) must be at least one control_period "
                             f"({self.control_period} s)")
        ratio = self.control_period / self.timestep
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"control_period ({self.control_period} s) must be a whole multiple of timestep "
                             f"({self.timestep} s)")
        for i, v in enumerate(self.variant):
            if "label" not in v:
                raise ValueError(f"variant.{i}.label is required")
        link = self.link
        for key in ("period_s", "usbl_period_s"):
            value = getattr(link, key)
            if 0 < value < self.control_period - 1e-12:
                raise ValueError(f"link.{key} ({value} s) must be 0 or at least one control_period "
                                 f"({self.control_period} s)")
        self._check_link()
        self._check_thrusters()
        self._check_faults()
        self._check_sea()
        self._check_cable_faults()
        if self.pulse is not None and self.pulse.stop > self.duration:
            raise ValueError(f"pulse.stop ({self.pulse.stop} s) is after the run ends ({self.duration} s)")
        return self

    def _check_link(self) -> None:
        """The link's timing in this team: a TDMA cycle longer than asked is said, and bursts
        must fit the loss when counted in the messages one sender sends, a cycle apart."""
        link = self.link
        bursts = link.gilbert_elliott is None and link.loss < 1.0 and link.burst_length_s > 0.0
        if not (link.tdma or bursts):
            return
        from lfmujoco.link import LinkWarning, burst_transitions, link_slot, tdma_cycle
        from lfmujoco.team import follower_specs  # who follows whom, without the team's geometry

        n_senders = len({follows for *_, follows in follower_specs(self)})
        _, slot = link_slot(link)
        cycle = tdma_cycle(link.period_s, self.control_period, tdma=link.tdma, slot_s=slot, n_senders=n_senders)
        if cycle > (link.period_s or self.control_period) + 1e-12:
            import warnings

            asked = (f"link.period_s ({link.period_s:g} s)" if link.period_s else
                     f"the control period ({self.control_period:g} s, link.period_s = 0)")
            warnings.warn(f"link: the TDMA cycle is {cycle:g} s ({n_senders} senders x a {slot:g} s slot), longer "
                          f"than {asked}: each sender broadcasts every {cycle:g} s", LinkWarning, stacklevel=2)
        if bursts:
            burst_transitions(link.loss, link.burst_length_s, cycle)

    def _check_thrusters(self) -> None:
        """The dead band below the thrust limit (a dead band of the whole range gives no thrust)."""
        if not self.thrusters.dead_band_N < self.thrust_limit:
            raise ValueError(f"thrusters.dead_band_N ({self.thrusters.dead_band_N:g} N) must be less than "
                             f"thrust_limit ({self.thrust_limit:g} N)")

    def _check_fault_times(self, key: str, faults, names) -> None:
        """Each of ``faults`` (the table ``key``) on a hull of the team, starting before the run ends."""
        for i, f in enumerate(faults):
            if f.hull not in names:
                raise ValueError(f"{key}.{i}.hull: no hull {f.hull!r} in the team; hulls: {list(names)}")
            if f.start_s >= self.duration:
                raise ValueError(f"{key}.{i}.start_s ({f.start_s} s) is not before the run ends "
                                 f"({self.duration} s)")

    def _check_faults(self) -> None:
        if not self.faults:
            return
        from lfmujoco.team import team_geometry  # the hulls' names follow from the formation

        names = team_geometry(self).names
        self._check_fault_times("faults", self.faults, names)
        for i, f in enumerate(self.faults):
            low = -self.thrusters.reverse_fraction * self.thrust_limit
            if f.kind == "stuck" and not low <= f.value_N <= self.thrust_limit:
                raise ValueError(f"faults.{i}.value_N ({f.value_N} N) must be within the thruster's range "
                                 f"[{low:g}, {self.thrust_limit:g}] N")
        seen = [(f.hull, f.thruster) for f in self.faults]
        if len(set(seen)) != len(seen):
            raise ValueError("faults: one fault per thruster")

    def _check_sea(self) -> None:
        """Each process's mean (from ``current``) within its limits."""
        if self.sea is None:
            return
        import math

        speed = math.sqrt(sum(c * c for c in self.current))
        h = math.degrees(math.atan2(self.current[1], self.current[0])) if speed else 0.0
        v = math.degrees(math.asin(max(-1.0, min(1.0, self.current[2] / speed)))) if speed else 0.0
        from lfmujoco.sea import angle_within

        for key, mean, unit in (("speed", speed, "m/s"), ("horizontal_angle_deg", h, "deg"),
                                ("vertical_angle_deg", v, "deg")):
            spec = getattr(self.sea, key)
            if unit == "deg":  # by whole turns into the limits, where it fits
                mean = angle_within(mean, -math.inf if spec.min is None else spec.min,
                                    math.inf if spec.max is None else spec.max, 360.0)
            for side, limit in (("min", spec.min), ("max", spec.max)):
                if limit is not None and (mean < limit if side == "min" else mean > limit):
                    raise ValueError(f"sea.{key}.{side} ({limit:g} {unit}) must bracket the mean, {mean:.6g} {unit} "
                                     f"from current = {list(self.current)}")
        if self.sea.profile is not None:  # its seabed below the hulls and the payload: the team's geometry checks it
            from lfmujoco.team import team_geometry

            team_geometry(self)

    def _check_cable_faults(self) -> None:
        if not self.cable_faults:
            return
        if not self.payload.enabled:
            raise ValueError("cable_faults: there are no cables without a payload (payload.enabled = false)")
        from lfmujoco.team import team_geometry

        self._check_fault_times("cable_faults", self.cable_faults, team_geometry(self).names)
        hulls = [f.hull for f in self.cable_faults]
        if len(set(hulls)) != len(hulls):
            raise ValueError("cable_faults: one break per cable")

    # -- derived ----------------------------------------------------------------------
    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.control_period / self.timestep))

    @property
    def n_steps(self) -> int:
        """Control periods in the run."""
        return int(round(self.duration / self.control_period))

    # -- copies -----------------------------------------------------------------------
    def replace(self, **changes) -> "Scenario":
        """A validated copy with top-level or dotted (``"payload.enabled"``) keys changed."""
        raw = self.model_dump(exclude_unset=True, mode="python")
        for dotted, value in changes.items():
            _set_dotted(raw, dotted, value)
        return parse_scenario(raw, source=self.name)

    def variants(self) -> list["Scenario"]:
        """One scenario per ``[[variant]]``, or ``[self]`` if there are none."""
        if not self.variant:
            return [self]
        base = self.model_dump(exclude_unset=True, mode="python")
        base.pop("variant", None)
        out = []
        for i, over in enumerate(self.variant):
            raw = copy.deepcopy(base)
            _merge(raw, over)
            try:
                out.append(parse_scenario(raw, source=f"{self.name} variant {i}"))
            except ScenarioError as exc:
                raise ScenarioError(f"in [[variant]] {i} ({over.get('label', '?')!r}): {exc}") from None
        return out


# -- helpers -----------------------------------------------------------------------------
#: Keys of which a file gives one: an override of one replaces the others.
_ONE_OF = {"formation": ({"offset"}, {"shape", "count", "spacing"}, {"followers"}),
           "payload": ({"swing_angle_deg"}, {"cable_length"})}


def _set_dotted(raw: dict, dotted: str, value) -> None:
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


def _merge(base: dict, over: dict) -> None:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _merge(base[k], v)
        else:
            base[k] = copy.deepcopy(v)


def _fields_of(model: type[BaseModel], loc: tuple) -> list[str]:
    """The allowed keys of the table at ``loc`` (for unknown-key messages)."""
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return []
        ann = field.annotation
        for cand in _model_types(ann):
            model = cand
            break
        else:
            return []
    return sorted(model.model_fields)


def _model_types(annotation):
    args = getattr(annotation, "__args__", ())
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for a in args:
        yield from _model_types(a)


def _field_names() -> set[str]:
    names = set()
    for model in (Scenario, Trajectory, Leader, Follower, FollowerSpec, Formation, Depth, PayloadOptions,
                  Estimation, Pulse, Hydro, Requirements, Link, Quantisation, GilbertElliott, Thrusters, Fault,
                  Sea, SeaProfile, GaussMarkovSpec, SpeedSpec, Cables, SoftElement, CableFault):
        names |= set(model.model_fields)
    return names


def _fixed_length(loc: tuple) -> int | None:
    """N where the key at ``loc`` is a list of exactly N values (a fixed-length tuple such
    as ``Vec3``), else None."""
    import types
    import typing

    def members(ann):  # the types a value may take, through Optional, Union and Annotated
        origin = typing.get_origin(ann)
        if origin is Annotated:
            yield from members(typing.get_args(ann)[0])
        elif origin is Union or origin is types.UnionType:
            for a in typing.get_args(ann):
                yield from members(a)
        else:
            yield ann

    model, ann = Scenario, None
    for part in loc:
        if isinstance(part, int):
            continue  # an entry of a list of tables ([[faults]], formation.followers)
        field = model.model_fields.get(part) if model is not None else None
        if field is None:
            return None
        ann = field.annotation
        model = next(_model_types(ann), None)
    lengths = {len(typing.get_args(t)) for t in members(ann)
               if typing.get_origin(t) is tuple and Ellipsis not in typing.get_args(t)}
    return lengths.pop() if len(lengths) == 1 else None


def _wrong_length(kind: str, loc: tuple, value) -> tuple[tuple, int] | None:
    """(the key's loc, N) where a pydantic error is a list of N values given another number
    of them: too short, pydantic reports each absent entry as missing (``key.3``); too long,
    as ``too_long``. Else None."""
    if kind == "missing" and loc and isinstance(loc[-1], int):
        where = loc[:-1]
    elif kind == "too_long":
        where = loc
    else:
        return None
    needs = _fixed_length(where)
    if needs is None or not isinstance(value, (list, tuple)) or len(value) == needs:
        return None
    return where, needs


def _format(exc: ValidationError) -> str:
    """One line per problem, the most specific first: ``formation.k.0: must be > 0, got -1.0``.

    A value that may take several forms (a number or a list; true, false or "auto") fails
    each branch of its union: the branches' tags (``bool``, ``constrained-float``) are left
    out of the key, and the messages for one key are joined."""
    fields = _field_names()
    problems: dict[str, dict] = {}
    for err in exc.errors():
        kind = err["type"]
        if kind == "extra_forbidden":  # the last part is the user's unknown key itself
            loc = tuple(p for p in err["loc"][:-1] if isinstance(p, int) or p in fields) + (err["loc"][-1],)
        else:
            loc = tuple(p for p in err["loc"] if isinstance(p, int) or p in fields)
        key = ".".join(str(p) for p in loc) or "scenario"
        wrong = _wrong_length(kind, loc, err.get("input"))
        if wrong is not None:  # one line for the list, not one per absent entry; before its entries' own
            where, needs = wrong
            text = (f"{'.'.join(str(p) for p in where)} needs {needs} values, got {len(err['input'])}: "
                    f"{list(err['input'])!r}")
            problems.setdefault(text, {"len": len(where) + 2, "msgs": None, "input": None, "text": text})
            continue
        if kind == "extra_forbidden":
            text = f"unknown key {key}; allowed keys in this table: {_fields_of(Scenario, loc)}"
        elif kind == "missing":
            text = f"missing required key {key}"
        elif kind == "value_error":
            msg = str(err["msg"]).removeprefix("Value error, ")
            text = msg if key == "scenario" or msg.startswith(key) or "." in msg.split(" ")[0] else f"{key}: {msg}"
        else:
            entry = problems.setdefault(key, {"len": len(loc), "msgs": [], "input": err.get("input"), "text": None})
            msg = err["msg"][0].lower() + err["msg"][1:]
            if msg not in entry["msgs"]:
                entry["msgs"].append(msg)
            continue
        problems.setdefault(text, {"len": len(loc), "msgs": None, "input": None, "text": text})
    lines = []
    for key, p in sorted(problems.items(), key=lambda kv: -kv[1]["len"]):
        lines.append(p["text"] if p["text"] else f"{key}: {' / '.join(p['msgs'])}, got {p['input']!r}")
    return lines[0] if len(lines) == 1 else lines[0] + f" (and {len(lines) - 1} more: " + "; ".join(lines[1:]) + ")"


def parse_scenario(raw: dict, *, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a dict (as ``tomllib`` returns it)."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: a scenario must be a table, got {type(raw).__name__}")
    try:
        return Scenario.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(_format(exc)) from None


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
        _set_dotted(raw, dotted, value)
    if overrides and raw.get("variant"):
        for over in raw["variant"]:
            if isinstance(over, dict):
                for dotted, value in overrides.items():
                    _set_dotted(over, dotted, value)
    try:
        sc = parse_scenario(raw, source=source)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    sc.variants()  # every variant must be valid too, and say so now
    return sc


def first_line(sc: Scenario) -> str:
    """The first line of a scenario's description, for listings."""
    return sc.description.strip().splitlines()[0] if sc.description.strip() else ""


# -- schema and reference ---------------------------------------------------------------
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

