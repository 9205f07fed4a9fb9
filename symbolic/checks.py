"""Argument checks shared by the numeric functions and the environments: a bad value is a ``ValueError``
that names the argument, never a silent wrong number (a NaN tolerance, a negative count, ``"False"`` as true);
and whether a SymPy expression is identically zero (:func:`expands_to_zero`, :func:`decide_zero`), for the symbolic
robots' checks and the derivation's identities."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = [
    "LARGEST",
    "check_count",
    "check_fields",
    "check_flag",
    "check_number",
    "check_vector",
    "decide_zero",
    "expands_to_zero",
]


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


def check_fields(name: str, value, cls, what: str) -> dict:
    """``value`` as keyword arguments of the dataclass ``cls``: a dict whose keys are all its fields' names; else a
    ``ValueError`` that names ``name`` (``what``: the values it takes, for the message) or the unknown keys, and
    lists the fields."""
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be {what}; got {value!r}")
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(str(k) for k in value if k not in names)
    if unknown:
        raise ValueError(f"{name}: unknown field(s) {', '.join(unknown)}; the fields are {', '.join(names)}")
    return value


def expands_to_zero(expr, tol: float = 1e-10) -> bool:
    """Whether a SymPy expression, polynomial in its symbols and in ``sin``/``cos`` of them, is identically zero:
    ``sin``/``cos`` rewritten as exponentials and expanded leave a sum of distinct monomials, zero exactly when
    every coefficient is (below ``tol``: floats such as ``g = 9.81`` are inexact)."""
    import sympy as sp

    e = sp.expand(sp.expand(sp.sympify(expr)).rewrite(sp.exp))
    return e == 0 or max(abs(complex(c)) for c in e.as_coefficients_dict().values()) <= tol


def decide_zero(expr, tol: float = 1e-10):
    """``True`` if the SymPy expression is identically zero (:func:`expands_to_zero`), ``False`` if it is not
    (a nonzero number, or nonzero at sample values of its symbols that keep their signs: ``positive=True``
    symbols positive, ``negative=True`` negative), ``None`` where neither is shown."""
    import sympy as sp

    expr = sp.sympify(expr)
    if expands_to_zero(expr, tol):
        return True
    if not expr.free_symbols:
        return False
    rng = np.random.default_rng(0)
    values = {
        s: sp.Float((-1 if s.is_negative or s.is_nonpositive else 1) * rng.uniform(0.5, 1.5))
        for s in sorted(expr.free_symbols, key=str)
    }
    try:
        value = complex(expr.xreplace(values).evalf())
    except (TypeError, ValueError):
        return None
    return False if abs(value) > 1e-8 else None
