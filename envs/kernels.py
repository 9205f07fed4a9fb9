"""The robot-independent numba kernels of the tasks: the quintic time scaling, the tracking task's
observations and rewards, the full-pose goal reward (the angle between 6D rotations), the arm's skeleton and the
clearance of its capsule links from spheres (reaching around obstacles), and the observation noise of
randomized arms (the kernels that call a robot's model
are in :mod:`mr_gym.envs.fused` and :mod:`mr_gym.envs.fused_random`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mr_gym.symbolic.jit.angles import wrap_angle
from mr_gym.symbolic.jit.lie import exp6_parts, joint_exp_parts
from mr_gym.symbolic.jit.pcg64 import pcg64_double, pcg64_seed

__all__ = [
    "add_noise",
    "fill_normal",
    "link_clearances",
    "place_spheres",
    "pose_goal_rewards",
    "quintic",
    "restart_noise",
    "rotation_angles_6d",
    "rotations_from_6d",
    "segment_point_distance",
    "skeleton_into",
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


@njit(cache=True, nogil=True)
def skeleton_into(S, home, q, pts, sc=None):
    """The arm's skeleton at ``q``: ``pts`` (n + 2, 3) holds the base (the origin), each joint's axis point, then the
    tool's origin. ``home`` (n + 1, 3) holds those points at ``q = 0`` (:func:`mr_gym.envs.skeleton.home_points`): a
    point on joint ``i``'s axis moves with ``e^[S_1]q_1 ... e^[S_(i-1)]q_(i-1)`` (joint ``i`` turns about it; the
    product of exponentials, ch 4 eq 4.14), the tool's with all ``n``. So the segment from point ``i + 1`` to point
    ``i + 2`` is fixed in link ``i + 1``: the axis of the capsule that models it. The product ``(R, p)`` is kept in
    scalars (:func:`~mr_gym.symbolic.jit.lie.exp6_parts`): twice as fast as a product of 4x4 arrays. ``sc`` (2, n):
    ``sin q``, ``cos q`` if the caller has them (:func:`~mr_gym.symbolic.jit.lie.joint_exp_parts`)."""
    n = S.shape[1]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    pts[0, 0], pts[0, 1], pts[0, 2] = 0.0, 0.0, 0.0
    for j in range(n + 1):
        h0, h1, h2 = home[j, 0], home[j, 1], home[j, 2]
        pts[j + 1, 0] = r00 * h0 + r01 * h1 + r02 * h2 + p0
        pts[j + 1, 1] = r10 * h0 + r11 * h1 + r12 * h2 + p1
        pts[j + 1, 2] = r20 * h0 + r21 * h1 + r22 * h2 + p2
        if j == n:
            break
        if sc is None:
            e00, e01, e02, e10, e11, e12, e20, e21, e22, f0, f1, f2 = exp6_parts(S, j, q[j])
        else:  # the joint's sin and cos given
            e00, e01, e02, e10, e11, e12, e20, e21, e22, f0, f1, f2 = joint_exp_parts(S, j, q[j], sc[0, j], sc[1, j])
        p0, p1, p2 = (r00 * f0 + r01 * f1 + r02 * f2 + p0, r10 * f0 + r11 * f1 + r12 * f2 + p1,
                      r20 * f0 + r21 * f1 + r22 * f2 + p2)  # fmt: skip
        r00, r01, r02 = (r00 * e00 + r01 * e10 + r02 * e20, r00 * e01 + r01 * e11 + r02 * e21,
                         r00 * e02 + r01 * e12 + r02 * e22)  # fmt: skip
        r10, r11, r12 = (r10 * e00 + r11 * e10 + r12 * e20, r10 * e01 + r11 * e11 + r12 * e21,
                         r10 * e02 + r11 * e12 + r12 * e22)  # fmt: skip
        r20, r21, r22 = (r20 * e00 + r21 * e10 + r22 * e20, r20 * e01 + r21 * e11 + r22 * e21,
                         r20 * e02 + r21 * e12 + r22 * e22)  # fmt: skip


@njit(cache=True, nogil=True)
def segment_point_distance(a, b, c):
    """The distance from the point ``c`` (3,) to the segment from ``a`` to ``b``, and the fraction ``t`` in [0, 1] of
    its nearest point ``a + t (b - a)``: ``t`` is the projection ``(c - a) . (b - a) / |b - a|^2`` clamped into
    [0, 1] (0 for a segment of no length, a point)."""
    e0, e1, e2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    f0, f1, f2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    L2 = e0 * e0 + e1 * e1 + e2 * e2
    t = 0.0
    if L2 > 1e-24:
        t = min(1.0, max(0.0, (f0 * e0 + f1 * e1 + f2 * e2) / L2))
    d0, d1, d2 = f0 - t * e0, f1 - t * e1, f2 - t * e2
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), t


@njit(cache=True, nogil=True)
def link_clearances(pts, spheres, radius, cap, out):
    """``out[k]`` (n,): the clearance of link ``k + 1``'s capsule (the segment ``pts[k + 1]`` to ``pts[k + 2]`` of
    :func:`skeleton_into`, ``radius`` thick) from the nearest sphere of ``spheres`` (K, 4: centre, radius; a row of
    radius 0 or less is no sphere): the segment-centre distance less both radii, negative when they overlap, at
    most ``cap``. Returns the smallest clearance."""
    least = cap
    for k in range(out.shape[0]):
        c = cap
        for s in range(spheres.shape[0]):
            if spheres[s, 3] > 0.0:
                d, _ = segment_point_distance(pts[k + 1], pts[k + 2], spheres[s])
                c = min(c, d - radius - spheres[s, 3])
        out[k] = c
        least = min(least, c)
    return least


@njit(cache=True, nogil=True)
def sphere_clearance(pts, centre, r, radius):
    """The clearance of the sphere (``centre`` (3,), radius ``r``) from the nearest link capsule of the skeleton
    ``pts`` (:func:`link_clearances`' capsules, ``radius`` thick)."""
    c = math.inf
    for k in range(pts.shape[0] - 2):
        d, _ = segment_point_distance(pts[k + 1], pts[k + 2], centre)
        c = min(c, d - radius - r)
    return c


@njit(cache=True, nogil=True)
def place_spheres(S, home, q0, qt, target, dims, draws, radii, radius, margin, reach, floor, count, out):
    """Up to ``count`` spheres into ``out`` (slots, 4; the rows not placed left 0) from the uniform ``draws``
    (tries, 2 + len(dims)) in [0, 1): each try's radius ``radii[0] + (radii[1] - radii[0]) draws[0]``, its centre
    ``tip + u (target - tip) + r w`` on the way from the tip at ``q0`` to ``target`` (``u = 0.3 + 0.4 draws[1]``; ``w``
    the rest of the draws mapped into the unit ball), kept if it clears by ``margin`` the arm at ``q0`` and at ``qt``
    (if it is finite), the target by ``radius + margin`` (the tool's capsule there) and the height ``floor``
    (``-inf``: none), its centre within ``reach`` of the origin (the observation's bounds). Returns the count
    placed and the count of tries taken (the draws' rows up to the last sphere placed, or all of them)."""
    n = S.shape[1]
    k = dims.shape[0]
    p0 = np.empty((n + 2, 3))
    pt = np.empty((n + 2, 3))
    skeleton_into(S, home, q0, p0)
    use_qt = math.isfinite(qt[0])
    if use_qt:
        skeleton_into(S, home, qt, pt)
    c = np.zeros(3)
    placed = used = 0
    for t in range(draws.shape[0]):
        if placed == count:
            break
        used = t + 1
        r = radii[0] + (radii[1] - radii[0]) * draws[t, 0]
        u = 0.3 + 0.4 * draws[t, 1]
        w2 = 0.0
        for i in range(k):
            w = 2.0 * draws[t, 2 + i] - 1.0
            w2 += w * w
        scale = r / max(1.0, math.sqrt(w2))
        d2 = 0.0
        c2 = 0.0
        for i in range(k):
            tip = p0[n + 1, dims[i]]
            c[dims[i]] = tip + u * (target[i] - tip) + scale * (2.0 * draws[t, 2 + i] - 1.0)
            e = c[dims[i]] - target[i]
            d2 += e * e
            c2 += c[dims[i]] * c[dims[i]]
        if c[2] - r < floor or math.sqrt(d2) < r + radius + margin or math.sqrt(c2) > reach:
            continue
        if sphere_clearance(p0, c, r, radius) < margin:
            continue
        if use_qt and sphere_clearance(pt, c, r, radius) < margin:
            continue
        for i in range(3):
            out[placed, i] = c[i]
        out[placed, 3] = r
        placed += 1
    return placed, used
