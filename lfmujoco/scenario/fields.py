"""The scenario's field types and the base of every section.

A field's own range lives on its type here (``Positive``, ``Probability``, ``Vec3``...):
pydantic refuses a value out of range and names the key (docs/architecture.md, "Where
a check lives").
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

from lfmujoco.vehicles import VehicleError, load_vehicle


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
    try:
        load_vehicle(name)
    except VehicleError as exc:
        raise ValueError(str(exc)) from None
    return name


VehicleName = Annotated[str, Field(strict=True, min_length=1), AfterValidator(_known_vehicle)]


def one_or_per_sensor(element):
    """A number (one value for every sensor) or a list, one per sensor."""
    return Union[Annotated[element, Field()], tuple[element, ...]]


class Section(BaseModel):
    """The base of every section: frozen, unknown keys refused, defaults validated too."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True)


Probability = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1)]
