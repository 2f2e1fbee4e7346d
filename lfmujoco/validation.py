"""One vocabulary for checking input: the controllers, the parameters, the scenario
schema and the command line all use these, so a bad value reads the same everywhere.

Each check takes the value and the name of the argument, returns the cleaned value,
and raises ``TypeError`` (wrong kind) or ``ValueError`` (wrong value) with a message
that names the argument and says what is allowed.

>>> positive(0.1, "dt")
0.1
>>> positive(-1, "dt")
Traceback (most recent call last):
...
ValueError: dt must be a finite number > 0, got -1
"""

from __future__ import annotations

import math
import numbers
from typing import Iterable

import numpy as np

__all__ = ["real", "positive", "non_negative", "integer", "choice", "array", "gains", "GLConfigError"]


class ViewerError(RuntimeError):
    """The interactive viewer cannot open here (no display, or an offscreen-only MUJOCO_GL)."""


class GLConfigError(ValueError):
    """MUJOCO_GL names a backend that MuJoCo does not know, or one that cannot render.

    Defined here, away from MuJoCo, so that the command line can catch it even when
    ``import mujoco`` is what raised it."""


def real(value, name: str) -> float:
    """A finite real number (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def positive(value, name: str) -> float:
    """A finite real number > 0."""
    out = real(value, name)
    if out <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return out


def non_negative(value, name: str) -> float:
    """A finite real number >= 0."""
    out = real(value, name)
    if out < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return out


def integer(value, name: str, *, minimum: int | None = None) -> int:
    """An integer (not a bool), at least ``minimum`` if given."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {out}")
    return out


def choice(value, name: str, options: Iterable):
    """One of ``options``."""
    options = tuple(options)
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")
    return value


def array(value, name: str, shape: tuple | None = None, *, minimum: float | None = None,
          strictly: bool = False) -> np.ndarray:
    """A finite float array; ``shape`` may hold ``None`` for any length on that axis.

    ``minimum`` bounds every entry from below (``> minimum`` if ``strictly``).
    """
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be an array of real numbers, got {value!r}")
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got {value!r}") from None
    if shape is not None:
        ok = out.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, out.shape))
        if not ok:
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
            raise ValueError(f"{name} must have shape {want}, got {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be finite, got {out.tolist()}")
    if minimum is not None:
        bad = out <= minimum if strictly else out < minimum
        if np.any(bad):
            op = ">" if strictly else ">="
            raise ValueError(f"{name} must be {op} {minimum:g} in every entry, got {out.tolist()}")
    return out


def gains(value, name: str, n: int | None = None, *, positive: bool = False) -> np.ndarray:
    """Per-axis gains: a scalar or an array whose last axis has ``n`` entries (or 1).

    Leading axes are batch axes (one set of gains per run). Entries are >= 0, or > 0
    with ``positive``.
    """
    out = array(value, name, minimum=0.0, strictly=positive)
    if n is not None and out.ndim > 0 and out.shape[-1] not in (1, n):
        raise ValueError(f"{name} must be a scalar or have {n} entries on its last axis, got shape {out.shape}")
    return out
