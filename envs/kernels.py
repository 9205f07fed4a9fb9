"""The robot-independent numba kernels of the tasks: the quintic time scaling and the tracking task's
observations and rewards (the kernels that call a robot's model are in :mod:`mr_gym.envs.fused`)."""

from __future__ import annotations

import math

from numba import njit

from mr_gym.symbolic.jit.angles import wrap_angle

__all__ = ["quintic", "track"]


@njit(cache=True, nogil=True)
def quintic(Tf, t):
    """Quintic time scaling ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``, ``tau = t / Tf`` in [0, 1], with
    ``ds/dt`` and ``d2s/dt2`` (Modern Robotics ch 9, eq 9.9): ``(s, sd, sdd)``."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= Tf:
        return 1.0, 0.0, 0.0
    x = t / Tf
    s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
    sd = 30.0 * x * x * (1.0 - x) * (1.0 - x) / Tf
    sdd = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x * x) / (Tf * Tf)
    return s, sd, sdd


@njit(cache=True, nogil=True)
def track(
    q, qd, a, t, q_start, q_goal, hold, duration, qd_lim, episode_seconds, weight, ctrl_cost, threshold, off, obs, out
):
    """Tracking observation fields ``cos q, sin q, qd / qd_lim, e, (qd_ref - qd) / (2 qd_lim),
    phase`` at the offsets ``off``, with ``e = q_ref - q`` wrapped to [-pi, pi), and
    ``out[b] = (reward, max |e|, reward_track, reward_ctrl, success)``."""
    B, n = q.shape
    o_cos, o_sin, o_qd, o_err, o_verr, o_phase = off[0], off[1], off[2], off[3], off[4], off[5]
    for b in range(B):
        s, sd, _ = quintic(duration, t[b] - hold)
        e2 = 0.0
        emax = 0.0
        a2 = 0.0
        for j in range(n):
            dq = q_goal[b, j] - q_start[b, j]
            e = wrap_angle(q_start[b, j] + s * dq - q[b, j])
            ed = (sd * dq - qd[b, j]) / (2.0 * qd_lim[j])
            obs[b, o_cos + j] = math.cos(q[b, j])
            obs[b, o_sin + j] = math.sin(q[b, j])
            obs[b, o_qd + j] = qd[b, j] / qd_lim[j]
            obs[b, o_err + j] = e
            obs[b, o_verr + j] = min(1.0, max(-1.0, ed))
            e2 += e * e
            emax = max(emax, abs(e))
            a2 += a[b, j] * a[b, j]
        obs[b, o_phase] = min(1.0, max(0.0, t[b] / episode_seconds))
        r_track = -weight * math.sqrt(e2)
        out[b, 0] = r_track - ctrl_cost * a2
        out[b, 1] = emax
        out[b, 2] = r_track
        out[b, 3] = -ctrl_cost * a2
        out[b, 4] = 1.0 if emax < threshold else 0.0
