"""Argument checks shared by the numeric functions and the environments: a bad value is a ``ValueError``
that names the argument, never a silent wrong number (a NaN tolerance, a negative count, ``"False"`` as true)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["LARGEST", "check_count", "check_flag", "check_number", "check_vector"]


#: the largest weight, cost or time an argument may take: the rewards and clocks built from them stay finite
LARGEST = 1e12


def check_number(name: str, value, *, positive: bool = False, allow_none: bool = False, most: float = LARGEST):
    """``value`` as a float if it is a finite number ``>= 0`` (``> 0`` with ``positive``) and at most ``most``."""
    if type(value) is float and (value > 0.0 if positive else value >= 0.0) and value <= most:
        return value  # the common case, at once (NaN and inf fail these comparisons and go on to the message)
    if value is None and allow_none:
        return None
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if ok:
        value = float(value)
        ok = math.isfinite(value) and (value > 0 if positive else value >= 0) and value <= most
    if not ok:
        raise ValueError(
            f"{name} must be {'positive' if positive else 'non-negative'} and finite, at most {most:g}; got {value!r}"
        )
    return value


def check_count(name: str, value, least: int = 1, most: int | None = None) -> int:
    """``value`` as an int if it is a whole number ``>= least`` (and ``<= most``, if given)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < least:
        raise ValueError(f"{name} must be a whole number >= {least}; got {value!r}")
    if most is not None and value > most:
        raise ValueError(f"{name} must be at most {most}; got {value!r}")
    return int(value)


def check_flag(name: str, value) -> bool:
    """``value`` if it is a bool; a string such as ``"False"`` is an error, never true."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r}")
    return bool(value)


def check_vector(name: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a float array of ``shape`` whose entries are finite real numbers no larger than
    :data:`LARGEST` in size; anything else (a scalar where a vector is due, a string, NaN) names the argument."""
    shape = tuple(shape)
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers of shape {shape}; got {value!r}") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}; got {a.shape} ({value!r})")
    if not np.all(np.isfinite(a)) or np.abs(a).max(initial=0.0) > LARGEST:
        raise ValueError(f"{name} contains NaN or infinite entries, or one beyond {LARGEST:g}: {a.tolist()}")
    return a
