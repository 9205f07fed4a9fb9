"""The robot-independent numba kernels of the tasks: the quintic time scaling, the tracking task's
observations and rewards, the full-pose goal reward (the angle between 6D rotations), and the observation noise of
randomized arms (the kernels that call a robot's model
are in :mod:`mr_gym.envs.fused` and :mod:`mr_gym.envs.fused_random`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mr_gym.symbolic.jit.angles import wrap_angle
from mr_gym.symbolic.jit.pcg64 import pcg64_double, pcg64_seed

__all__ = [
    "add_noise",
    "fill_normal",
    "pose_goal_rewards",
    "quintic",
    "restart_noise",
    "rotation_angles_6d",
    "rotations_from_6d",
    "track",
]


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


def _ziggurat(layers: int = 256, r: float = 3.6541528853610088, v: float = 0.00492867323399):
    """The ziggurat of the standard normal density ``f(x) = exp(-x^2 / 2)`` (Marsaglia and Tsang, 2000): ``layers``
    strips of area ``v`` each, the base strip's edge at ``r``. Returns ``(X, K, F)``: each strip's right edge
    ``X[i]`` (the base's ``v / f(r)``), the share ``K[i] = X[i - 1] / X[i]`` of it that lies under the curve for
    every height (the base's ``r f(r) / v``; the top strip's 0) and ``F[i] = f(X[i])`` (``F[0] = f(0) = 1``, the
    top strip's upper edge)."""
    X, K, F = np.zeros(layers), np.zeros(layers), np.zeros(layers)
    f = math.exp(-0.5 * r * r)
    X[0], X[-1], K[0], F[0], F[-1] = v / f, r, r * f / v, 1.0, f
    for i in range(layers - 2, 0, -1):  # each strip's left edge from the one below: v = x_i (f(x_{i-1}) - f(x_i))
        X[i] = math.sqrt(-2.0 * math.log(v / X[i + 1] + math.exp(-0.5 * X[i + 1] ** 2)))
        K[i + 1] = X[i] / X[i + 1]
        F[i] = math.exp(-0.5 * X[i] ** 2)
    return X, K, F


_X, _K, _F = _ziggurat()
_R = _X[-1]


@njit(cache=True, nogil=True)
def _beyond_the_core(st, i, x):
    """The ziggurat's rare draws (:func:`fill_normal`): the point ``x`` of strip ``i`` fell outside the strip's
    part under the curve. A point of a cap is kept if it lies under ``f``; the base strip's tail beyond ``r`` is
    ``r + E / r`` given ``2 E' > E^2 / r^2`` (``E, E'`` exponential); else a new strip and point are drawn."""
    while True:
        if i == 0:
            while True:
                x = -math.log1p(-pcg64_double(st)) / _R
                y = -math.log1p(-pcg64_double(st))
                if y + y > x * x:
                    return _R + x
        if _F[i] + pcg64_double(st) * (_F[i - 1] - _F[i]) < math.exp(-0.5 * x * x):
            return x
        u = pcg64_double(st) * 256.0
        i = int(u)
        u -= i
        x = u * _X[i]
        if u < _K[i]:
            return x


@njit(cache=True, nogil=True)
def fill_normal(out, std, st):
    """``out`` = ``std`` times standard normal numbers from the PCG64 stream ``st`` (uint64[4]), by the ziggurat
    method (Marsaglia and Tsang, 2000; :func:`_ziggurat`): each uniform number picks a sign and a strip (its top 9
    bits) and a point ``u`` across the strip (the other 44 bits); a point in the strip's part under the curve
    (``u < K[i]``, 99 % of draws) is the answer, the others go to :func:`_beyond_the_core`."""
    for k in range(out.shape[0]):
        u = pcg64_double(st) * 512.0
        j = int(u)
        i = j >> 1
        u -= j
        x = u * _X[i]
        if u >= _K[i]:
            x = _beyond_the_core(st, i, x)
        out[k] = std * (1.0 - 2.0 * (j & 1)) * x


@njit(cache=True, nogil=True)
def restart_noise(idx, words, std, noise, streams):
    """Arms ``idx``: their noise streams seeded from ``words[r]`` (4 uint64 each: a PCG64 seed), then the
    noise of their first observation drawn (:func:`fill_normal`) if ``std > 0``."""
    for r in range(idx.shape[0]):
        b = idx[r]
        pcg64_seed(words[r], streams[b])
        if std > 0.0:
            fill_normal(noise[b], std, streams[b])


@njit(cache=True, nogil=True)
def add_noise(obs, noise, low, high):
    """``obs += noise``, each entry then clipped into ``[low, high]`` (the observation space's bounds)."""
    for b in range(obs.shape[0]):
        for k in range(obs.shape[1]):
            obs[b, k] = min(high[k], max(low[k], obs[b, k] + noise[b, k]))


@njit(cache=True, nogil=True)
def _unit_columns(x, R):
    """``R`` (3, 3): the rotation of the 6D representation ``x`` (6,) by Gram-Schmidt (first column normalised, the
    second made orthogonal to it and normalised, the third their cross product)."""
    n0 = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    for i in range(3):
        R[i, 0] = x[i] / n0
    d = R[0, 0] * x[3] + R[1, 0] * x[4] + R[2, 0] * x[5]
    for i in range(3):
        R[i, 1] = x[3 + i] - d * R[i, 0]
    n1 = math.sqrt(R[0, 1] * R[0, 1] + R[1, 1] * R[1, 1] + R[2, 1] * R[2, 1])
    for i in range(3):
        R[i, 1] /= n1
    R[0, 2] = R[1, 0] * R[2, 1] - R[2, 0] * R[1, 1]
    R[1, 2] = R[2, 0] * R[0, 1] - R[0, 0] * R[2, 1]
    R[2, 2] = R[0, 0] * R[1, 1] - R[1, 0] * R[0, 1]


@njit(cache=True, nogil=True)
def rotations_from_6d(x, out):
    """``out[b]`` (3, 3): the rotation of the 6D representation ``x[b]`` ((B, 6)) by Gram-Schmidt (:func:`_unit_columns`)."""
    for b in range(x.shape[0]):
        _unit_columns(x[b], out[b])


@njit(cache=True, nogil=True)
def rotation_angles_6d(x, y, out):
    """``out[b]``: the angle (rad, in [0, pi]) of ``R_x^T R_y`` for the 6D representations ``x[b]``, ``y[b]``
    ((B, 6) each): ``atan2(|w| / 2, (tr - 1) / 2)`` with ``w`` the skew part's vector (ch 3.2.3.3), accurate at 0
    and at pi."""
    Rx = np.empty((3, 3))
    Ry = np.empty((3, 3))
    for b in range(x.shape[0]):
        _unit_columns(x[b], Rx)
        _unit_columns(y[b], Ry)
        E = np.zeros((3, 3))  # R_x^T R_y
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    E[i, j] += Rx[k, i] * Ry[k, j]
        c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
        w0, w1, w2 = E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]
        out[b] = math.atan2(0.5 * math.sqrt(w0 * w0 + w1 * w1 + w2 * w2), c)


@njit(cache=True, nogil=True)
def pose_goal_rewards(a, d, w_pos, w_rot, pos_threshold, rot_threshold, sparse, out):
    """The full-pose goal reward of each row of ``a``, ``d`` ((B, 9): a position and a 6D rotation): sparse, ``-1``
    unless within both thresholds, then ``0``; dense, ``-(w_pos distance + w_rot angle)``."""
    angle = np.empty(a.shape[0])
    rotation_angles_6d(a[:, 3:9], d[:, 3:9], angle)
    for b in range(a.shape[0]):
        e0, e1, e2 = a[b, 0] - d[b, 0], a[b, 1] - d[b, 1], a[b, 2] - d[b, 2]
        dist = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        if sparse:
            out[b] = -1.0 if dist >= pos_threshold or angle[b] >= rot_threshold else 0.0
        else:
            out[b] = -(w_pos * dist + w_rot * angle[b])
