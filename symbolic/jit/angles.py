"""The angle wrap: a revolute joint's angle lives on the circle S^1 (ch 2.3.1), and one representative is kept."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["wrap_angle", "wrap_angle_closed"]


@njit(cache=True, nogil=True)
def wrap_angle(x):
    """``x`` into ``[-pi, pi)``: ``(x + pi) mod 2 pi - pi`` (the modulo with the divisor's sign, as Python's)."""
    return (x + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, nogil=True)
def wrap_angle_closed(x):
    """``x`` into ``(-pi, pi]``: :func:`wrap_angle` with ``-pi`` taken to ``pi`` (as ``wrap_angles``)."""
    y = wrap_angle(x)
    return math.pi if y == -math.pi else y
