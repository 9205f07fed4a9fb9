"""What the IK solvers are given, checked once: poses as (B, 4, 4) transforms, an arm's arrays memoised."""

from __future__ import annotations

import functools

import numpy as np

from .._backend import NUMPY
from ..rigid_motions import ROTATION_TOL, checked_transform, project_to_so3

__all__ = ["checked_transforms", "memo"]


@functools.cache
def _lie():
    """The transform checks' kernel (:mod:`~mr_gym.symbolic.jit.lie`), imported with numba at its first use."""
    from ..jit import lie

    return lie


def memo(cache: dict, values, build):
    """``build()``, once for each set of array-like ``values`` (keyed by their shapes and bytes; at most 64
    entries kept): a loop of calls on one arm checks and prepares the arm once. Values that are not numbers
    are not cached: ``build`` runs and its checks say what is wrong."""
    key = []
    try:
        for v in values:
            a = None if v is None else np.asarray(v, dtype=float)
            key.append(None if a is None else (a.shape, a.tobytes()))
    except (TypeError, ValueError):
        return build()
    key = tuple(key)
    hit = cache.get(key)
    if hit is None:
        hit = build()
        if len(cache) > 64:
            cache.clear()
        cache[key] = hit
    return hit


def checked_transforms(T, name) -> np.ndarray:
    """``T`` as (B, 4, 4) float64, each a homogeneous transform (checked in one compiled pass; a defect goes
    to :func:`checked_transform` for its message); rotations off SO(3) by more than 1e-12 are projected."""
    a = np.asarray(T, dtype=float) if not isinstance(T, np.ndarray) or T.dtype != np.float64 else T
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        checked_transform(NUMPY, T, name)  # raises with the shape
        raise ValueError(f"{name} must have shape (4, 4) or (B, 4, 4); got {np.shape(T)}")
    a = np.ascontiguousarray(a)
    defects = np.empty((a.shape[0], 4))
    _lie().transform_defects(a, defects)
    bad = (defects[:, 0] < 1) | (defects[:, 1] > ROTATION_TOL) | (defects[:, 2] > ROTATION_TOL) | (defects[:, 3] <= 0)
    for b in np.flatnonzero(bad):
        checked_transform(NUMPY, a[b], name if a.shape[0] == 1 else f"{name}[{b}]")
    off = defects[:, 2] > 1e-12
    if off.any():
        a = a.copy()
        for b in np.flatnonzero(off):
            a[b, :3, :3] = project_to_so3(a[b, :3, :3])
    return a
