"""The sea and the environment: the current's Gauss-Markov processes and its depth profile."""

from __future__ import annotations

from typing import Annotated, Optional

from pydantic import Field, model_validator

from lfmujoco.scenario.fields import NonNegative, Positive, Real, Section, per_run, table


class GaussMarkovSpec(Section):
    """One quantity of the current as a first-order Gauss-Markov process, its mean from current.

    The process relaxes to its mean with the time constant and wanders by ``std`` about it,
    clipped to [min, max] (docs/sea.md)."""

    std: NonNegative = per_run(0.0, description="stationary standard deviation (m/s, or deg for an angle); 0: "
                               "constant at the mean (UUV Simulator's noiseAmp, here independent of the period) [Fossen 2011 Sec. 8.3]")
    time_constant_s: Positive = per_run(60.0, description="s, 1/mu: how long a departure from the mean lasts "
                                        "[UUV Simulator mu; ours: 60 s]")
    min: Optional[Real] = per_run(None, description="lower limit (m/s, or deg); the process is clipped to it; "
                                  "none: unbounded")
    max: Optional[Real] = per_run(None, description="upper limit (m/s, or deg); none: unbounded")

    @model_validator(mode="after")
    def _limits(self):
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"min ({self.min}) must be less than max ({self.max})")
        return self


class SpeedSpec(GaussMarkovSpec):
    """The current's speed as a Gauss-Markov process, m/s, its mean the norm of current."""

    min: Optional[NonNegative] = per_run(0.0, description="m/s, lower limit of the speed (>= 0)")
    max: Optional[Positive] = per_run(None, description="m/s, upper limit of the speed; none: unbounded")


class SeaProfile(Section):
    """The current against depth: a power law of the height above the seabed (docs/sea.md)."""

    seabed_z_m: Real = per_run(-20.0, description="m, world z of the seabed, where the current is 0 "
                               "(models/scene.xml's seabed)")
    reference_z_m: Real = per_run(0.0, description="m, world z at which the current is the scenario's (the hulls "
                                  "fly at z = 0)")
    exponent: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = per_run(
        1.0 / 7.0, description="alpha of ((z - z_bed) / (z_ref - z_bed))^alpha [the 1/7 power law of tidal "
        "currents]")

    @model_validator(mode="after")
    def _above(self):
        if not self.reference_z_m > self.seabed_z_m:
            raise ValueError(f"reference_z_m ({self.reference_z_m} m) must be above seabed_z_m "
                             f"({self.seabed_z_m} m)")
        return self


class Sea(Section):
    """A sea current that varies in time and with depth (docs/sea.md); absent, the constant current.

    Absent, the current is the constant ``current`` on every body."""

    speed: SpeedSpec = table(SpeedSpec(), description="the speed as a Gauss-Markov process, mean |current|")
    horizontal_angle_deg: GaussMarkovSpec = table(
        GaussMarkovSpec(), description="the direction in the horizontal plane from +x, deg, mean that of current")
    vertical_angle_deg: GaussMarkovSpec = table(
        GaussMarkovSpec(), description="the angle above the horizontal plane, deg, mean that of current")
    profile: Optional[SeaProfile] = table(None, description="the current against depth; none: the same at "
                                          "every depth", presence=True)
