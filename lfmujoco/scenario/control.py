"""The control sections: the leader's reference, the controllers, the team's shape, depth
hold and the verdicts' thresholds."""

from __future__ import annotations

import dataclasses
import json
from typing import Annotated, Literal, Optional

from pydantic import ConfigDict, Field, model_validator

from lfmujoco.controllers.protocol import ControllerParamsError, ProtocolError, resolve_controller, validate_params
from lfmujoco.scenario.fields import (
    Name,
    NonNegative,
    NonNegativeInt,
    Positive,
    Real,
    Section,
    Vec3,
    Vec3NonNegative,
    Vec3Positive,
    VehicleName,
    derived,
    per_run,
    shared,
    table,
)

_VEHICLE_TEXT = ("a built-in vehicle ('minerva', 'bluerov2_heavy'; models/vehicles/) or the path of a vehicle "
                 "folder (docs/vehicles.md)")


class Trajectory(Section):
    """The leader's reference: waypoints with segment times, or a constant goal."""

    waypoints: Optional[tuple[Vec3, ...]] = per_run(
        None, description="waypoints (x m, y m, psi rad), at least 2 [Paper Table 5]")
    segment_times: Optional[tuple[Positive, ...]] = per_run(
        None, description="duration of each segment, s; one per segment [Paper Sec. 7.1: 50 s]")
    continuity: Literal["rest", "minsnap"] = per_run(
        "rest", description="'rest': 7th-order rest-to-rest segments (reproduces Table 7); "
        "'minsnap': one C6-continuous 7th-order spline [Paper Sec. 6]")
    goal: Optional[Vec3] = per_run(None, description="constant reference (x m, y m, psi rad) instead of waypoints "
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
    from lfmujoco.controllers.lqr import LQIParams  # lazy: lqr imports python-control, heavy

    for f in dataclasses.fields(LQIParams):
        schema["properties"].setdefault(f.name, {"description": f"controller = 'lqr' only: LQIParams.{f.name} "
                                                 "(controllers/lqr.py)"})
    schema["additionalProperties"] = False


class _ControllerSection(Section):
    # a controller other than the PID reads the table's other keys (validated by its Params)
    model_config = ConfigDict(frozen=True, extra="allow", validate_default=True, json_schema_extra=_lqr_keys_schema)

    def controller_params(self) -> dict:
        """The table's keys for a controller other than the PID (none for 'pid')."""
        return dict(self.model_extra or {})

    def design(self, name: str = "controller") -> tuple:
        """The controller (the key ``name``) and, for one other than the PID, its parameters:
        what the runs of a batch share, one design serving them all (the PID's gains, its own
        keys, may differ per run; lfmujoco.batching)."""
        controller = getattr(self, name)
        if controller == "pid":
            return ("pid",)
        return (controller, json.dumps(self.controller_params(), sort_keys=True))


class Leader(_ControllerSection):
    """The leader's controller: by default the PID on its pose error (output: body force), [Paper Sec. 3]."""

    controller: Annotated[str, Field(strict=True, min_length=1)] = shared("pid", description=_CONTROLLER_TEXT,
                                                                          via="design")
    vehicle: VehicleName = derived("minerva", description="the leader's vehicle: " + _VEHICLE_TEXT, through="vehicles")
    kp: Optional[Vec3NonNegative] = per_run(
        None, description="surge N/m, sway N/m, yaw N m/rad [Paper Tables 3, 6, 9]; "
        "required with controller = 'pid'")
    ki: Vec3NonNegative = per_run((0.0, 0.0, 0.0), description="N/(m s), N/(m s), N m/(rad s)")
    kd: Vec3NonNegative = per_run((0.0, 0.0, 0.0), description="N s/m, N s/m, N m s/rad")
    first_step: Literal["zero", "hold"] = shared(
        "zero", description="previous error at the first step: 'zero' (the paper's derivative kick) or 'hold'")
    derivative: Literal["difference", "velocity"] = shared(
        "difference", description="'difference': backward difference of the pose error (reproduces Table 7); "
        "'velocity': the error rate from the measured or estimated velocity [Paper Sec. 7.2]")
    anti_windup: bool = shared(True, description="conditional integration while the thrusters saturate "
                               "(docs/teams.md); only acts where ki > 0")

    @model_validator(mode="after")
    def _controller(self):
        if self.controller == "pid" and self.kp is None:
            raise ValueError("missing required key leader.kp (the PID's; or choose another leader.controller)")
        return _controller_params(self, "leader")


class Follower(_ControllerSection):
    """Every follower's controller: by default the PID of one of the paper's Methods 1-3 [Paper Sec. 3]."""

    controller: Annotated[str, Field(strict=True, min_length=1)] = shared("pid", description=_CONTROLLER_TEXT,
                                                                          via="design")
    method: Literal[1, 2, 3] = shared(1, description="1: PID on the velocity error; 2: on the pose from integrated "
                                      "velocities; 3: on the eq. (34) pose [Paper Sec. 3]")
    output: Literal["acceleration", "force"] = shared(
        "acceleration", description="gain reading: PID output times M (acceleration), or as a force "
        "(docs/follower-gains.md)")
    kp: Vec3NonNegative = per_run((5.0, 5.0, 5.0), description="per axis surge, sway, yaw [Paper Tables 3, 6, 9]")
    ki: Vec3NonNegative = per_run((0.0, 0.0, 0.0), description="per axis surge, sway, yaw")
    kd: Vec3NonNegative = per_run((0.0, 0.0, 0.0), description="per axis surge, sway, yaw")
    first_step: Literal["zero", "hold"] = shared("zero", description="as leader.first_step")
    derivative_filter_tau: NonNegative = shared(0.0, description="s, first-order low-pass on the derivative; 0 is off")
    formation_control: bool = shared(True, description="false: hold the start pose (a negative control)")
    anti_windup: bool = shared(True, description="conditional integration while the thrusters saturate "
                               "(docs/teams.md); only acts where ki > 0")

    @model_validator(mode="after")
    def _controller(self):
        return _controller_params(self, "follower")


class FollowerSpec(Section):
    """One follower of the team: where it flies, relative to which hull."""

    name: Optional[Name] = derived(None, description="default 'follower' for one, else 'follower1', 'follower2', ...",
                                   through="team")
    offset: Vec3 = per_run(description="(lambda_x m, lambda_y m, psi_LF rad): its position in the body frame of the "
                           "hull it follows (x forward, y to port) and the heading difference, eq. (22)-(26)")
    follows: Name = derived("leader", description="'leader' or the name of another follower (a chain)", through="team")
    vehicle: Optional[VehicleName] = derived(None, description="this follower's vehicle: " + _VEHICLE_TEXT +
                                             "; default the leader's", through="vehicles")


class Formation(Section):
    """The team's shape: one leader and its followers [Paper Sec. 3, Table 2]."""

    k: Vec3Positive = per_run((1.0, 1.0, 1.0), description="formation gain, 1/s, eq. (33) [Paper: 0.5 (Table 3), 1]")
    offset: Optional[Vec3] = per_run(
        None, description="the single follower's offset (lambda_x m, lambda_y m, psi_LF rad); default "
        "(-4.24, 0, 0), 4.24 m behind [Paper Table 2]")
    shape: Optional[Literal["column", "abreast", "vee"]] = derived(
        None, description="a named shape of `count` followers, `spacing` apart (docs/teams.md)", through="team")
    count: NonNegativeInt = derived(1, description="number of followers of a named shape", through="team")
    spacing: Positive = per_run(4.24, description="m between neighbouring hulls of a named shape [Paper Table 2]")
    followers: Optional[tuple[FollowerSpec, ...]] = table(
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


class Depth(Section):
    """Depth and roll hold through the vertical thrusters (not in the paper; needed in 6DOF)."""

    depth: Real = per_run(0.0, description="operating depth below z = 0, m")
    heave: Vec3NonNegative = per_run((1500.0, 100.0, 2000.0), description="kp N/m, ki N/(m s), kd N s/m")
    roll: Vec3NonNegative = per_run((300.0, 0.0, 400.0), description="kp, ki, kd in N m per rad")
    pitch: Optional[Vec3NonNegative] = per_run(None, description="kp, ki, kd in N m per rad: pitch hold, for vehicles "
                                               "whose vertical thrusters can pitch them (BlueROV2 Heavy); default the "
                                               "roll gains. Minerva cannot pitch (no actuator) and ignores it")


class Requirements(Section):
    """Thresholds of the verdicts [Paper Sec. 4] and of station keeping (ours, docs/teams.md)."""

    follower_rmse_m: Positive = per_run(3.0, description="requirement 1, per axis [Paper Sec. 4]")
    leader_rmse_m: Positive = per_run(5.0, description="requirement 2, per axis [Paper Sec. 4]")
    station_error_m: Positive = per_run(1.0, description="largest station error of each follower after the settle "
                                        "time, m (ours: a third of the paper's 3 m cable)")
    heading_error_deg: Positive = per_run(10.0, description="largest heading error of each follower after the "
                                          "settle time, deg (ours)")
    slack_sling_fraction: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = per_run(
        0.9, description="the payload's slack-sling criterion: each cable's dynamic unloading (its static tension "
        "less its least) at most this fraction of its static tension [DNV-RP-H103, Sec. 4.4.3: F_hyd <= 0.9 "
        "F_static-min]")
    max_daf: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1)] = per_run(
        2.0, description="the payload's rigging verdict: each cable's dynamic amplification factor (peak tension "
        "over static) at most this, >= 1 [Noble Denton 0027/ND Rev 11, Table 5-1: 1.10 to 2.44 for an offshore lift "
        "in air; subsea, a lift analysis sets it (docs/payload.md)]")
    max_snaps: NonNegativeInt = per_run(0, description="the payload's rigging verdict: snaps (a slack cable turning "
                                        "taut, docs/payload.md) allowed over the run, all cables [ours]")
