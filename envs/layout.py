"""Observation layouts declared once, as named slices.

An env's flat observation vector is a sequence of named fields
(``cos_q``, ``sin_q``, ``qd``, ``tip``, ...). :class:`ObsLayout` says where
each one lies; the fused kernels write at its offsets, the observation space
is built from its per-field bounds, the goal-conditioned env cuts its
``achieved_goal`` / ``desired_goal`` from it, and the baselines and tests read
fields by name (``obs[layout["tip"]]``) instead of by index arithmetic.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["ObsLayout"]


class ObsLayout:
    """Named, consecutive fields of a flat observation: ``ObsLayout([("cos_q", 2), ("sin_q", 2), ...])``."""

    def __init__(self, fields):
        self.fields = tuple((str(name), int(size)) for name, size in fields)
        self._slices: dict[str, slice] = {}
        start = 0
        for name, size in self.fields:
            if name in self._slices or size < 1:
                raise ValueError(f"field {name!r} is repeated or empty")
            self._slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def __getitem__(self, name: str) -> slice:
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(f"no observation field {name!r}; the fields are {list(self._slices)}") from None

    def __contains__(self, name) -> bool:
        return name in self._slices

    def __iter__(self):
        return iter(self._slices)

    def start(self, name: str) -> int:
        """Where field ``name`` begins (what the kernels take)."""
        return self[name].start

    def offsets(self, fields) -> np.ndarray:
        """The start of each of ``fields``, in that order: a fused kernel's ``off`` argument."""
        return np.array([self.start(f) for f in fields], dtype=np.int64)

    def span(self, first: str, last: str) -> slice:
        """The slice from the start of ``first`` to the end of ``last``."""
        return slice(self[first].start, self[last].stop)

    def box(self, bounds: dict) -> gym.spaces.Box:
        """A float32 ``Box`` with ``bounds[name] = (low, high)`` (scalars or arrays) for every field."""
        missing = [name for name in self._slices if name not in bounds]
        if missing:
            raise ValueError(f"bounds missing for the fields {missing}")
        lo = np.empty(self.size)
        hi = np.empty(self.size)
        for name, s in self._slices.items():
            lo[s], hi[s] = bounds[name]
        return gym.spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)

    def split(self, obs) -> dict:
        """``{name: obs[..., slice]}`` for every field (views)."""
        return {name: obs[..., s] for name, s in self._slices.items()}

    def __repr__(self):
        return "ObsLayout(" + ", ".join(f"{n}[{s.start}:{s.stop}]" for n, s in self._slices.items()) + ")"
