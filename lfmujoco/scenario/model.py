"""The root model, :class:`Scenario`: its top-level keys, its sections, and the checks
that relate one section to another (docs/architecture.md, "Where a check lives");
:func:`parse_scenario` validates a raw table into it."""

from __future__ import annotations

import copy
import math
import warnings
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import BeforeValidator, Field, ValidationError, model_validator

from lfmujoco.link import LinkWarning, burst_transitions, link_slot, tdma_cycle
from lfmujoco.params import OPERATING_THRUST_N
from lfmujoco.scenario.actuation import Fault, Hydro, Pulse, Thrusters, preset_table
from lfmujoco.scenario.control import Depth, Follower, Formation, Leader, Requirements, Trajectory
from lfmujoco.scenario.environment import Sea
from lfmujoco.scenario.fields import (
    NonNegative,
    NonNegativeInt,
    Positive,
    ScenarioError,
    Section,
    Vec3,
    derived,
    per_run,
    shared,
    table,
)
from lfmujoco.scenario.messages import format_errors
from lfmujoco.scenario.overrides import merge, set_dotted
from lfmujoco.scenario.payload import CableFault, Cables, PayloadOptions
from lfmujoco.scenario.sensing import Estimation, Link
from lfmujoco.sea import angle_within
from lfmujoco.geometry import follower_specs, team_geometry


class Scenario(Section):
    """One scenario: a team, its mission, its environment and what is judged."""

    name: Annotated[str, Field(strict=True, min_length=1)] = per_run(description="the scenario's name")
    description: str = per_run("", description="first line is shown by --list")
    duration: Positive = per_run(200.0, description="simulated time, s [Paper Sec. 7: 200 s]")
    control_period: Positive = shared(0.1, description="s, a whole multiple of timestep [Paper: 0.1 s, Sec. 7.1]")
    timestep: Annotated[float, Field(strict=True, gt=0, le=0.01)] = shared(0.01, description="physics step, s, "
                                                                           "at most 0.01")
    seed: NonNegativeInt = per_run(0, description="random seed of the disturbance and noise")
    initial: Literal["auto", "origin", "formation"] = derived(
        "auto", description="'origin': every hull at (0, 0, 0) [Paper Sec. 5]; 'formation': on station with the "
        "payload hanging at rest; 'auto': formation with a payload, origin without", through="contacts")
    hull_contacts: Union[bool, Literal["auto"]] = derived("auto", description="hull-hull collisions; 'auto': on "
                                                          "unless the hulls start at the origin", through="contacts")
    current: Vec3 = per_run((0.0, 0.0, 0.0), description="sea current, world frame, m/s [Paper Sec. 7.2: 0.2 m/s]; "
                            "with [sea], its mean")
    sea: Optional[Sea] = table(None, description="[sea]: the current varying in time (Gauss-Markov) and with "
                               "depth; none: the constant current", presence=True)
    thrust_limit: Positive = shared(OPERATING_THRUST_N, description="per thruster, N [Paper Sec. 3: 300 N operating "
                                    "limit]")
    saturation: Literal["priority", "clip", "scale"] = shared(
        "priority", description="'priority': within the limits exactly, else the moment first (docs/teams.md); "
        "'clip': each thruster on its own [the paper's]; 'scale': the block scaled")
    settle_time: NonNegative = per_run(30.0, description="s after which the formation is judged")
    gains: Literal["si", "bis"] = shared(
        "si", description="'si': every gain as given; 'bis': the leader's, followers', depth and formation gains are "
        "non-dimensional in Fossen's Bis system, each hull's scaled by its vehicle's mass, length and g "
        "(lfmujoco.scaling, docs/vehicles.md); Method 1 with output 'acceleration' only")
    hydro: Hydro = table(Hydro(), description="the hydrodynamic model")
    trajectory: Trajectory = table(description="the leader's reference")
    leader: Leader = table(description="the leader's controller")
    follower: Follower = table(Follower(), description="every follower's controller")
    formation: Formation = table(Formation(), description="the team")
    depth: Depth = table(Depth(), description="depth and roll hold")
    payload: PayloadOptions = table(PayloadOptions(), description="payload and cables")
    estimation: Estimation = table(Estimation(), description="disturbance, noise and the leader's KF")
    link: Link = table(Link(), description="the acoustic link from each hull to its followers",
                       via="ideal", when="knowledge")
    pulse: Optional[Pulse] = table(None, description="an open-loop wrench instead of the leader's PID", presence=True)
    requirements: Requirements = table(Requirements(), description="verdict thresholds")
    faults: tuple[Fault, ...] = table((), description="[[faults]] tables: thrusters that fail", presence=True)
    cables: Cables = table(Cables(), description="the ropes of the payload's cables")
    cable_faults: tuple[CableFault, ...] = table((), description="[[cable_faults]] tables: cables that break")
    thrusters: Annotated[Thrusters, BeforeValidator(preset_table)] = table(
        Thrusters(), description="the thrusters' response: a [thrusters] table, or a preset's name "
        "(thrusters = \"realistic\")")
    variant: tuple[dict[str, Any], ...] = per_run((), description="[[variant]] tables: a label and overrides")
    label: str = per_run("", description="the variant's label")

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
        self._check_bis_gains()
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
        n_senders = len({follows for *_, follows in follower_specs(self)})  # who follows whom, without the geometry
        _, slot = link_slot(link)
        cycle = tdma_cycle(link.period_s, self.control_period, tdma=link.tdma, slot_s=slot, n_senders=n_senders)
        if cycle > (link.period_s or self.control_period) + 1e-12:
            asked = (f"link.period_s ({link.period_s:g} s)" if link.period_s else
                     f"the control period ({self.control_period:g} s, link.period_s = 0)")
            warnings.warn(f"link: the TDMA cycle is {cycle:g} s ({n_senders} senders x a {slot:g} s slot), longer "
                          f"than {asked}: each sender broadcasts every {cycle:g} s", LinkWarning, stacklevel=2)
        if bursts:
            burst_transitions(link.loss, link.burst_length_s, cycle)

    def _check_bis_gains(self) -> None:
        """Bis gains are the PID leader's and Method 1 followers' with output 'acceleration':
        the gains whose dimensions lfmujoco.scaling knows (gains, leader and follower)."""
        f = self.follower
        if self.gains != "bis" or (self.leader.controller == f.controller == "pid" and f.method == 1
                                   and f.output == "acceleration"):
            return
        raise ValueError("gains = 'bis' needs the PID leader and followers on Method 1 with output 'acceleration' "
                         "(the gains whose dimensions lfmujoco.scaling knows); got leader.controller "
                         f"{self.leader.controller!r}, follower.controller {f.controller!r}, follower.method "
                         f"{f.method}, follower.output {f.output!r}")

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
        names = team_geometry(self).names  # the hulls' names follow from the formation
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
        speed = math.sqrt(sum(c * c for c in self.current))
        h = math.degrees(math.atan2(self.current[1], self.current[0])) if speed else 0.0
        v = math.degrees(math.asin(max(-1.0, min(1.0, self.current[2] / speed)))) if speed else 0.0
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
            team_geometry(self)

    def _check_cable_faults(self) -> None:
        if not self.cable_faults:
            return
        if not self.payload.enabled:
            raise ValueError("cable_faults: there are no cables without a payload (payload.enabled = false)")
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
            set_dotted(raw, dotted, value)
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
            merge(raw, over)
            try:
                out.append(parse_scenario(raw, source=f"{self.name} variant {i}"))
            except ScenarioError as exc:
                raise ScenarioError(f"in [[variant]] {i} ({over.get('label', '?')!r}): {exc}") from None
        return out


def parse_scenario(raw: dict, *, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a dict (as ``tomllib`` returns it)."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: a scenario must be a table, got {type(raw).__name__}")
    try:
        return Scenario.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(format_errors(exc, Scenario)) from None
