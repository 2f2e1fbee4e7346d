"""The scenario's field types and the base of every section.

A field's own range lives on its type here (``Positive``, ``Probability``, ``Vec3``...):
pydantic refuses a value out of range and names the key (docs/architecture.md, "Where
a check lives").

Every field also declares, in its schema metadata (``"batch"``), whether runs that differ
in it can be stepped in one batch; :mod:`lfmujoco.batching` derives the structure key
from these declarations. Declare a field with one of :func:`per_run`, :func:`shared`,
:func:`derived` or :func:`table` instead of ``Field``; a test fails for a field that
declares nothing.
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


# -- batch declarations (lfmujoco.batching) ----------------------------------------------
#: What a field's ``"batch"`` metadata may say: runs that differ in it may share a batch
#: ("per_run"); they must agree on it ("shared"); it reaches the batch's structure only
#: through an item derived from the scenario ("derived": the team's geometry, ...); or it
#: is a section whose own fields declare ("table").
BATCH_KINDS = ("per_run", "shared", "derived", "table")


def _declared(kind: str, args, kwargs, **decl):
    extra = {"kind": kind, **{k: v for k, v in decl.items() if v is not None and v is not False}}
    return Field(*args, json_schema_extra={"batch": extra}, **kwargs)


def per_run(*args, **kwargs):
    """``Field(...)`` of a key that may differ between the runs of one batch (a gain, an
    offset, a current, a seed): each run reads its own."""
    return _declared("per_run", args, kwargs)


def shared(*args, when: str | None = None, via: str | None = None, **kwargs):
    """``Field(...)`` of a key the runs of one batch must share (one filter design, one
    model layout). ``when`` names a condition of :data:`lfmujoco.batching.CONDITIONS` under
    which alone it matters; ``via`` a method of the section, called with the key's name,
    whose value the runs share instead of the key's own (its normal form)."""
    return _declared("shared", args, kwargs, when=when, via=via)


def derived(*args, through: str, **kwargs):
    """``Field(...)`` of a key that reaches the batch's structure only through ``through``,
    an item :mod:`lfmujoco.batching` derives from the scenario (:data:`lfmujoco.batching.DERIVED`:
    the team's hull names and targets, its resolved contacts, its vehicles)."""
    return _declared("derived", args, kwargs, through=through)


def table(*args, presence: bool = False, via: str | None = None, when: str | None = None, **kwargs):
    """``Field(...)`` of a section (or a list of them), whose own fields declare. With
    ``presence``, the runs share whether it is given (a list: whether it is empty); with
    ``via``, the value of that attribute of the section; ``when`` as :func:`shared`."""
    return _declared("table", args, kwargs, presence=presence, via=via, when=when)
