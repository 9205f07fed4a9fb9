"""Reference trajectories (Modern Robotics ch 9): quintic time scaling of point-to-point joint motions."""

from __future__ import annotations

import numpy as np

from .kernels import quintic

__all__ = ["point_to_point", "quintic_time_scaling"]


def quintic_time_scaling(Tf, t):
    """``s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5`` with ``tau = t / Tf`` clipped to [0, 1], and its first two
    derivatives in time (ch 9, eq 9.9; the library's ``QuinticTimeScaling``): zero velocity and acceleration
    at both ends. ``t`` may be an array; the formula is :func:`mr_gym.envs.kernels.quintic`."""
    if not Tf > 0:
        raise ValueError(f"Tf must be positive; got {Tf!r}")
    t = np.asarray(t, float)
    out = np.array([quintic(float(Tf), float(x)) for x in t.ravel()]).reshape(*t.shape, 3)
    return out[..., 0], out[..., 1], out[..., 2]


def point_to_point(q_start, q_goal, t, t_start, duration):
    """Joint reference ``q(t) = q_start + s(t - t_start) (q_goal - q_start)`` and its two derivatives.

    Arrays broadcast over a batch: ``q_start``, ``q_goal`` ``(B, n)``, ``t`` ``(B,)``.
    """
    s, sd, sdd = quintic_time_scaling(duration, np.asarray(t, float) - t_start)
    dq = np.asarray(q_goal, float) - np.asarray(q_start, float)
    return q_start + s[..., None] * dq, sd[..., None] * dq, sdd[..., None] * dq
