"""Lie-group kernels for compiled code (ch 3-5), on any screw list ``S`` (6, n) and home ``M``: no code
generated per robot.

``e^{[S_j] t}`` (Proposition 3.25), transform products, ``[Ad_T] x`` (Definition 3.20), the matrix logarithm
exact at theta = pi (ch 3, the sheet's eq 0.1), the product of exponentials with the space Jacobian (eq 4.14,
eq 5.11), and the checks of a homogeneous transform that
:func:`~mr_gym.symbolic.rigid_motions.checked_transform` makes, without its Python cost.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = [
    "adjoint_times",
    "defects_one",
    "exp6_into",
    "exp6_parts",
    "joint_exp_parts",
    "log6_into",
    "mul4",
    "poe_fk_jacobian",
    "screw_exp_parts",
    "transform_defects",
]


@njit(cache=True, nogil=True)
def exp6_parts(S, j, t):
    """``e^{[S_j] t}`` (ch 3, Proposition 3.25) as twelve numbers: its rotation ``R = I + sin(th) [w] + (1 -
    cos(th)) [w]^2`` row by row (``[w]^2 = w w^T - I`` for a unit ``w``), then its translation ``G(th) v = th v +
    (1 - cos(th)) w x v + (th - sin(th)) (w (w . v) - v)``, the screw normalised as ``matrix_exp6`` does (``th =
    |w t|``; a screw of no rotation, prismatic: ``R = I``, the translation ``v t``). Scalars, not an array, so a
    caller that composes transforms keeps them in registers (:func:`mr_gym.envs.kernels.skeleton_into`)."""
    w0, w1, w2 = S[0, j] * t, S[1, j] * t, S[2, j] * t
    v0, v1, v2 = S[3, j] * t, S[4, j] * t, S[5, j] * t
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if th < 1e-100:  # a prismatic joint (or no motion): a translation
        return 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, v0, v1, v2
    inv = 1.0 / th
    return screw_exp_parts(w0 * inv, w1 * inv, w2 * inv, v0 * inv, v1 * inv, v2 * inv, th, math.sin(th), math.cos(th))


@njit(cache=True, nogil=True)
def joint_exp_parts(S, j, t, s, c):
    """:func:`exp6_parts` of a joint's screw, its ``sin t`` and ``cos t`` given (a caller that has them already
    computes no more): a revolute joint's unit ``w`` turns by ``th = t`` (Proposition 3.25 as written, no
    normalisation), a prismatic joint's (``w = 0``) moves by ``v t``; any other screw goes to :func:`exp6_parts`."""
    ww = S[0, j] * S[0, j] + S[1, j] * S[1, j] + S[2, j] * S[2, j]
    if ww == 0.0:
        return 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, S[3, j] * t, S[4, j] * t, S[5, j] * t
    if abs(ww - 1.0) > 1e-12:
        return exp6_parts(S, j, t)
    return screw_exp_parts(S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j], t, s, c)


@njit(cache=True, nogil=True)
def screw_exp_parts(w0, w1, w2, v0, v1, v2, th, s, c):
    """Proposition 3.25's ``e^{[S] th}`` of a unit screw ``S = (w, v)`` (``|w| = 1``), ``s = sin th``, ``c = cos
    th``, as :func:`exp6_parts`' twelve numbers."""
    k, m = 1.0 - c, th - s
    x01, x02, x12 = k * w0 * w1, k * w0 * w2, k * w1 * w2
    wv = w0 * v0 + w1 * v1 + w2 * v2
    return (c + k * w0 * w0, x01 - s * w2, x02 + s * w1,
            x01 + s * w2, c + k * w1 * w1, x12 - s * w0,
            x02 - s * w1, x12 + s * w0, c + k * w2 * w2,
            th * v0 + k * (w1 * v2 - w2 * v1) + m * (w0 * wv - v0),
            th * v1 + k * (w2 * v0 - w0 * v2) + m * (w1 * wv - v1),
            th * v2 + k * (w0 * v1 - w1 * v0) + m * (w2 * wv - v2))  # fmt: skip


@njit(cache=True, nogil=True)
def exp6_into(S, j, t, E):
    """``E = e^{[S_j] t}`` (ch 3, Proposition 3.25; :func:`exp6_parts`), a 4x4 transform."""
    e = exp6_parts(S, j, t)
    for a in range(3):
        E[a, 0], E[a, 1], E[a, 2], E[a, 3] = e[3 * a], e[3 * a + 1], e[3 * a + 2], e[9 + a]
    E[3, 0], E[3, 1], E[3, 2], E[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, nogil=True)
def mul4(A, B, out):
    """``out = A B`` for transforms (the last rows ``0 0 0 1``)."""
    for a in range(3):
        for b in range(4):
            x = A[a, 0] * B[0, b] + A[a, 1] * B[1, b] + A[a, 2] * B[2, b]
            if b == 3:
                x += A[a, 3]
            out[a, b] = x
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, nogil=True)
def adjoint_times(T, x, out, k):
    """``out[:, k] = [Ad_T] x`` (ch 3, Definition 3.20), ``x`` a twist ``(omega, v)``: ``(R omega, [p] R omega
    + R v)``."""
    w0 = T[0, 0] * x[0] + T[0, 1] * x[1] + T[0, 2] * x[2]
    w1 = T[1, 0] * x[0] + T[1, 1] * x[1] + T[1, 2] * x[2]
    w2 = T[2, 0] * x[0] + T[2, 1] * x[1] + T[2, 2] * x[2]
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]
    out[0, k], out[1, k], out[2, k] = w0, w1, w2
    out[3, k] = py * w2 - pz * w1 + T[0, 0] * x[3] + T[0, 1] * x[4] + T[0, 2] * x[5]
    out[4, k] = pz * w0 - px * w2 + T[1, 0] * x[3] + T[1, 1] * x[4] + T[1, 2] * x[5]
    out[5, k] = px * w1 - py * w0 + T[2, 0] * x[3] + T[2, 1] * x[4] + T[2, 2] * x[5]


@njit(cache=True, nogil=True)
def poe_fk_jacobian(S, M, theta, T, Js, work):
    """``T = e^{[S1]th1} ... e^{[Sn]thn} M`` (ch 4, eq 4.14) and the space Jacobian ``J_s`` (ch 5, eq 5.11)
    with columns ``Ad_{e^{[S1]th1}...e^{[S(i-1)]th(i-1)}} S_i``; ``work`` is (3, 4, 4)."""
    n = S.shape[1]
    P, E, tmp = work[0], work[1], work[2]
    for a in range(4):
        for b in range(4):
            P[a, b] = 1.0 if a == b else 0.0
    for j in range(n):
        adjoint_times(P, S[:, j], Js, j)
        exp6_into(S, j, theta[j], E)
        mul4(P, E, tmp)
        P[:, :] = tmp
    mul4(P, M, T)


@njit(cache=True, nogil=True)
def log6_into(T, V):
    """``V = (omega theta, v theta)`` of ``log T`` (ch 3, Algorithm p. 104; the sheet's eq 0.1), exact at
    theta = pi: the angle by ``atan2``, the axis from the symmetric part beyond pi / 2 (as ``matrix_log3``)."""
    s0 = 0.5 * (T[2, 1] - T[1, 2])
    s1 = 0.5 * (T[0, 2] - T[2, 0])
    s2 = 0.5 * (T[1, 0] - T[0, 1])
    sin_t = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    cos_t = min(1.0, max(-1.0, (T[0, 0] + T[1, 1] + T[2, 2] - 1.0) / 2.0))
    th = math.atan2(sin_t, cos_t)
    if cos_t >= 0.0:
        k = 1.0 + th * th / 6.0 if th < 1e-6 else th / sin_t
        w0, w1, w2 = k * s0, k * s1, k * s2
    else:
        j, best = 0, -1.0
        for a in range(3):
            d = 0.5 * (T[a, a] + T[a, a]) - cos_t
            if d > best:
                j, best = a, d
        scale = math.sqrt(best * (1.0 - cos_t))
        w0 = (0.5 * (T[0, j] + T[j, 0]) - (cos_t if j == 0 else 0.0)) / scale
        w1 = (0.5 * (T[1, j] + T[j, 1]) - (cos_t if j == 1 else 0.0)) / scale
        w2 = (0.5 * (T[2, j] + T[j, 2]) - (cos_t if j == 2 else 0.0)) / scale
        if w0 * s0 + w1 * s1 + w2 * s2 < 0.0:
            w0, w1, w2 = -w0, -w1, -w2
        w0, w1, w2 = w0 * th, w1 * th, w2 * th
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if th < 1e-3:
        kk = 1.0 / 12.0 + th * th / 720.0
    else:
        kk = (1.0 - 0.5 * th / math.tan(0.5 * th)) / (th * th)
    W = ((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0))
    V[0], V[1], V[2] = w0, w1, w2
    for a in range(3):
        x = 0.0
        for b in range(3):
            W2ab = W[a][0] * W[0][b] + W[a][1] * W[1][b] + W[a][2] * W[2][b]
            x += ((1.0 if a == b else 0.0) - 0.5 * W[a][b] + kk * W2ab) * T[b, 3]
        V[3 + a] = x


@njit(cache=True, nogil=True)
def defects_one(T, d, tol):
    """``d = (finite?, last row, |R^T R - I|_F, det R)`` of one transform; whether it passes ``tol`` exactly
    (within 1e-12 of SO(3): no projection needed)."""
    finite = True
    for i in range(4):
        for j in range(4):
            finite = finite and math.isfinite(T[i, j])
    d[0] = 1.0 if finite else 0.0
    d[1] = max(abs(T[3, 0]), abs(T[3, 1]), abs(T[3, 2]), abs(T[3, 3] - 1.0))
    d2 = 0.0
    for i in range(3):
        for j in range(3):
            x = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j] - (1.0 if i == j else 0.0)
            d2 += x * x
    d[2] = math.sqrt(d2)
    d[3] = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
            + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))  # fmt: skip
    return finite and d[1] <= tol and d[2] <= 1e-12 and d[3] > 0.0


@njit(cache=True, nogil=True)
def transform_defects(T, out):
    """For each ``T[b]`` (B, 4, 4): ``out[b] = (finite?, max |last row - (0 0 0 1)|, |R^T R - I|_F, det R)``,
    the numbers :func:`~mr_gym.symbolic.rigid_motions.checked_transform` judges, without its Python cost."""
    for b in range(T.shape[0]):
        defects_one(T[b], out[b], 0.0)
