"""Actuation: an open-loop pulse, the hydrodynamic model, the thrusters' response and
its presets, and thrusters that fail."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, model_validator

from lfmujoco.scenario.fields import Name, NonNegative, Positive, Probability, Real, Section, Vec3, per_run, shared


class Pulse(Section):
    """An open-loop body wrench on the leader instead of its PID (the Fig. 7 test)."""

    wrench: Vec3 = per_run(description="surge N, sway N, yaw N m")
    start: NonNegative = per_run(0.0, description="s")
    stop: NonNegative = per_run(0.0, description="s")

    @model_validator(mode="after")
    def _order(self):
        if self.stop < self.start:
            raise ValueError(f"pulse.stop ({self.stop}) must not precede pulse.start ({self.start})")
        return self


class Hydro(Section):
    """The hydrodynamic model of every body (docs/performance.md)."""

    coriolis: Literal["full", "paper"] = shared(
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


def preset_table(value):
    """``thrusters = "realistic"`` is ``[thrusters] preset = "realistic"``."""
    return {"preset": value} if isinstance(value, str) else value


class Thrusters(Section):
    """[thrusters]: every hull's thruster response (docs/thrusters.md). A preset gives
    every key it names; a key set in the table beside it wins."""

    preset: Literal["ideal", "realistic"] = per_run("ideal", description="'ideal': the paper's thruster; "
                                                    "'realistic': the values of docs/thrusters.md (T200 data sheet)")
    time_constant_s: NonNegative = shared(0.0, description="s, first-order lag of each thruster's force behind its "
                                          "command [Yoerger et al. 1990; MuJoCo filterexact]; 0: none")
    slew_rate_N_per_s: Optional[Positive] = shared(None, description="N/s, the fastest the force may change; "
                                                   "none: unlimited")
    dead_band_N: NonNegative = shared(0.0, description="N, below thrust_limit: a requested force of smaller "
                                      "magnitude is not delivered (the thruster is asked for none)")
    reverse_fraction: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = shared(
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


class Fault(Section):
    """[[faults]]: one thruster that fails (docs/thrusters.md)."""

    hull: Name = per_run(description="the hull's name: 'leader', 'follower', ...")
    thruster: Annotated[int, Field(strict=True, ge=1, le=5)] = per_run(description="1 to 5, the paper's numbering "
                                                                       "(1 sway, 2 and 3 vertical, 4 and 5 axial)")
    start_s: NonNegative = per_run(description="s, when it fails (from the first control period at or after it)")
    kind: Literal["dead", "stuck", "weak"] = per_run(description="'dead': no thrust; 'stuck': holds value_N; 'weak': "
                                                     "gives fraction of its thrust")
    value_N: Real = per_run(0.0, description="N, the force a stuck thruster holds")
    fraction: Probability = per_run(1.0, description="what a weak thruster gives of its thrust, in [0, 1]")
    known: bool = per_run(False, description="true: the allocator is told and plans without it; false: only the "
                          "delivered-force feedback tells the controllers")
