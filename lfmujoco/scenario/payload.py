"""The payload and its rigging: the payload's options, the cables (ropes), a soft in-line
element, and cables that break."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, model_validator

from lfmujoco.params import CABLE
from lfmujoco.scenario.fields import Name, NonNegative, Positive, Section, per_run, shared, table


class PayloadOptions(Section):
    """The cubic payload and its cables [Paper Sec. 5; DNV-RP-H103]."""

    enabled: bool = shared(True, description="false: the paper's hulls-only setting")
    side: Positive = per_run(0.5, description="cube side, m (the paper gives none; docs/payload.md)")
    net_buoyancy_fraction: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=-1)] = per_run(
        0.0, description="(B - W) / W; -0.1 is 10 % heavy, 0 neutral [Paper Sec. 5]")
    cog_below_cob: NonNegative = per_run(0.1, description="m, ballast in the floor (our choice)")
    swing_angle_deg: Annotated[float, Field(strict=True, gt=0, lt=90)] = per_run(
        45.0, description="angle below the horizontal of the cables to the farthest hulls, deg [Paper Sec. 5]")
    cable_length: Optional[Positive] = per_run(
        None, description="m: length of the cables to the farthest hulls, instead of swing_angle_deg "
        "[Paper Sec. 5: 3 m at 45 deg]")
    cable_lengths: Optional[tuple[Positive, ...]] = per_run(
        None, description="m, one per hull (leader first), overriding the lengths the geometry gives")
    padeye_spread: NonNegative = per_run(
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


class SoftElement(Section):
    """[cables.soft_element]: a soft in-line element (a shock absorber or soft sling) in series
    with each rope; once its stroke is used up it bottoms out onto the rope (docs/payload.md, "Ropes")."""

    stiffness_N_per_m: Positive = per_run(description="N/m, the element's stiffness k_s; in series with the rope's "
                                          "EA / L until it bottoms out")
    stroke_m: Positive = per_run(description="m, the element's stroke s: it bottoms out at tension k_s s, and the "
                                 "rope alone carries any further stretch")


class Cables(Section):
    """[cables]: the ropes from the hulls to the payload, each a spring EA / L with a damper,
    slack when shorter than its length (docs/payload.md)."""

    material: Optional[Literal["polyester", "nylon", "hmpe", "wire"]] = per_run(
        None, description="the rope's material: MBL, EA and mass per metre at diameter_m from NREL MoorPy's "
        "line-property coefficients (lfmujoco.ropes, docs/payload.md 'Ropes'); absent: the default rope, 12 mm "
        "polyester, MBL 22.6 kN [The Engineering ToolBox], EA 452 kN")
    safety_factor: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1)] = per_run(
        CABLE.safety_factor, description="WLL = MBL / safety_factor [ASME B30.9: design factor 5 for synthetic-rope "
        "and wire-rope slings]")
    soft_element: Optional[SoftElement] = table(None, description="a soft in-line element in series with each rope "
                                                "(absent: none)", presence=True, when="payload.enabled")
    EA_N: Positive = per_run(CABLE.EA_N, description="N, each rope's axial stiffness EA; its spring is EA / L "
                             "[12 mm polyester, MBL 22.6 kN: EA = 20 x MBL, docs/payload.md]; with a material, "
                             "set only to override the material's static EA")
    damping_ratio: NonNegative = per_run(CABLE.damping_ratio, description="damping ratio of each taut rope's axial "
                                         "mode on its effective mass (our choice, docs/payload.md)")
    diameter_m: Positive = per_run(CABLE.diameter_m, description="m, the rope's nominal diameter [12 mm polyester]; "
                                   "with a material, the diameter its MBL, EA and mass per metre are evaluated at")
    snap_rate_N_per_s: Positive = per_run(
        CABLE.snap_rate_N_per_s, description="N/s: a slack rope that turns taut with its tension rising faster than this (EA / L "
        "times its stretch rate at that instant) counts as a snap (docs/payload.md)")


class CableFault(Section):
    """[[cable_faults]]: a cable that breaks (docs/payload.md)."""

    hull: Name = per_run(description="the hull whose cable breaks: 'leader', 'follower', ...")
    start_s: NonNegative = per_run(description="s, when it breaks (from the first control period at or after it); "
                                   "it carries nothing from then on")
