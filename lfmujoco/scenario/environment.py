"""The sea and the environment: the current's Gauss-Markov processes, its depth profile, and
the irregular waves whose orbital motion reaches the team (``[sea.waves]``, docs/sea.md)."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional

from pydantic import Field, model_validator

from lfmujoco.scenario.fields import NonNegative, Positive, Real, Section, per_run, shared, table

#: The most wave components a scenario may ask for (``sea.waves.components``): the cost of
#: the wave kinematics grows with the count (64, the default, costs at most 1.2x a run
#: without waves, issue 33); 256 leaves room for a finer spectrum at about 4x that.
MAX_WAVE_COMPONENTS = 256
#: m, world z of the scene's seabed (models/scene.xml; lfmujoco.geometry.SEABED_Z, tested equal
#: in tests/scenario/test_waves_section.py): written here so that the scenario package does
#: not import the team's geometry.
SCENE_SEABED_Z = -20.0
#: DNV's range of the JONSWAP peak-enhancement factor gamma [DNV-RP-C205, the JONSWAP
#: spectrum, Sec. 3.5.5 in the 2010/2014 editions: section number not checked here].
GAMMA_RANGE = (1.0, 7.0)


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


class Waves(Section):
    """Irregular linear waves whose orbital velocity and acceleration act on every hull and the
    payload (docs/sea.md, "Waves"): a JONSWAP or Pierson-Moskowitz spectrum spread over
    directions, as ``components`` regular waves with random phases from the run's own seed.

    The still free surface lies ``mission_depth_m`` above world z = 0 (where the hulls fly
    at ``depth.depth = 0``) and the seabed ``water_depth_m`` below the surface."""

    spectrum: Literal["jonswap", "pierson-moskowitz"] = per_run(
        "jonswap", description="the wave spectrum: 'jonswap' (peak enhancement gamma) or 'pierson-moskowitz' "
        "(fully developed sea, JONSWAP with gamma = 1) [DNV-RP-C205 Sec. 3.5.5; Fossen 2011 Sec. 8.2]")
    hs_m: Positive = per_run(description="significant wave height Hs = 4 sqrt(m0), m (> 0)")
    tp_s: Positive = per_run(description="spectral peak period Tp, s (> 0)")
    gamma: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=GAMMA_RANGE[0], le=GAMMA_RANGE[1])] = per_run(
        3.3, description="JONSWAP peak-enhancement factor, 1 to 7 (DNV's range; 3.3 the North Sea's mean) "
        "[DNV-RP-C205 Sec. 3.5.5]; JONSWAP only")
    heading_deg: Real = per_run(0.0, description="the waves' mean direction of travel, deg from +x world "
                                "(towards which they go: 0 travels along +x)")
    spreading_s: Optional[NonNegative] = per_run(
        None, description="exponent s of the cos-2s directional spreading D(theta) ~ cos^2s((theta - heading) / 2) "
        "(>= 0; larger is narrower; 0 spreads evenly over every direction) [DNV-RP-C205 Sec. 3.5.8]; none: "
        "long-crested, every component along heading_deg")
    components: Annotated[int, Field(strict=True, ge=1, le=MAX_WAVE_COMPONENTS)] = shared(
        64, description=f"regular waves summed, 1 to {MAX_WAVE_COMPONENTS}; each its own frequency (drawn inside "
        "its band, so that the record does not repeat within the run) and direction")
    mission_depth_m: Positive = per_run(
        description="depth of world z = 0 below the still free surface, m (> 0): the surface is at world "
        "z = +mission_depth_m; the hulls fly depth.depth below z = 0")
    water_depth_m: Optional[Positive] = per_run(
        None, description="still surface to seabed, m, for the dispersion omega^2 = g k tanh(k h) and the "
        f"kinematics; at least mission_depth_m + {-SCENE_SEABED_Z:g} (the scene's seabed at world z = "
        f"{SCENE_SEABED_Z:g} m lies within the water); none: exactly that")

    @model_validator(mode="after")
    def _consistent(self):
        if self.spectrum == "pierson-moskowitz" and "gamma" in self.model_fields_set and self.gamma != 1.0:
            raise ValueError(f"gamma ({self.gamma:g}) applies to spectrum = 'jonswap' only (Pierson-Moskowitz is "
                             "JONSWAP with gamma = 1): drop it, or set spectrum = 'jonswap'")
        h, d = self.water_depth_m, self.mission_depth_m
        if h is not None:
            if not h > d:
                raise ValueError(f"water_depth_m ({h:g} m) must be greater than mission_depth_m ({d:g} m): the "
                                 "seabed lies below the team")
            if h < d - SCENE_SEABED_Z - 1e-9:
                raise ValueError(f"water_depth_m ({h:g} m) must be at least mission_depth_m + {-SCENE_SEABED_Z:g} = "
                                 f"{d - SCENE_SEABED_Z:g} m: the scene's seabed is at world z = {SCENE_SEABED_Z:g} m, "
                                 f"{d - SCENE_SEABED_Z:g} m below the surface (mission_depth_m = {d:g} m)")
        return self

    @property
    def surface_z(self) -> float:
        """World z of the still free surface, m."""
        return float(self.mission_depth_m)

    @property
    def water_depth(self) -> float:
        """Still surface to seabed, m: ``water_depth_m``, or the scene's seabed's depth."""
        return float(self.water_depth_m) if self.water_depth_m is not None else self.mission_depth_m - SCENE_SEABED_Z

    @property
    def peak_frequency(self) -> float:
        """omega_p = 2 pi / Tp, rad/s."""
        return 2.0 * math.pi / self.tp_s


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
    waves: Optional[Waves] = table(None, description="[sea.waves]: irregular waves whose orbital motion acts on "
                                   "the hulls and the payload; none: no waves", presence=True)
