"""Compiled inverse kinematics: :func:`mr_gym.symbolic.ikin`'s damped Newton-Raphson in one numba kernel.

The same algorithm as the NumPy loop (ch 6.2; Levenberg-Marquardt on the body error twist): forward
kinematics by the product of exponentials (ch 4, eq 4.14), the space Jacobian (ch 5, eq 5.11) and
``J_b = Ad_{T_bs} J_s`` (eq 5.22), the error twist ``V_b = log(T_sb^{-1} T_sd)`` by the matrix logarithm
exact at theta = pi (ch 3, the sheet's eq 0.1), each step ``(J_b^T J_b + lambda I) dtheta = J_b^T V_b``
with ``lambda`` lowered after a step that reduces ``|V_b|`` and raised after one that does not, angles
wrapped or clipped to the joint limits (a joint at a limit whose step points out of it is held there and
the step solved for the others: box-constrained LM by its active set), restarts from given random
configurations drawn inside the kernel by NumPy's own generator (:func:`pcg64_double`: PCG64, the bit
generator of ``np.random.default_rng``, the same numbers in the same order). No Python runs per
iteration or per restart; one solve is a couple of microseconds an iteration. :func:`ik_batch` solves many poses at once,
each in the same arithmetic as alone (split across threads for large batches).

The kernels take any screw list ``S`` (6, n) and home ``M``: they serve every arm, with no code
generated per robot (an arm's generated ``fk_1`` is the same product, and this one needs the
intermediate transforms for the Jacobian anyway).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit

__all__ = [
    "defects_one", "exp6_into", "ik_batch", "ik_one", "ik_single", "log6_into", "mul4", "pcg64_double", "pcg64_seed",
    "poe_fk_jacobian", "seed_sequence_words", "transform_defects",
]  # fmt: skip

#: the damping schedule, shared with the NumPy reference loop: an accepted step divides lambda by LAMBDA_DOWN
#: (not below LAMBDA_MIN), a rejected one multiplies it by LAMBDA_UP; past LAMBDA_STALL the attempt has stalled
LAMBDA_DOWN, LAMBDA_UP, LAMBDA_MIN, LAMBDA_STALL = 3.0, 8.0, 1e-12, 1e6
#: an attempt has stalled too when its error |V_b|, still above STAGNATION_ERROR, has not fallen below
#: STAGNATION_RATIO of what it was STAGNATION_WINDOW iterations before (crawling along a joint limit or
#: into a local minimum: a restart is cheaper); shared with the NumPy reference loop
STAGNATION_WINDOW, STAGNATION_RATIO, STAGNATION_ERROR = 4, 0.5, 1e-3

#: ``out`` columns of the kernels: success, iterations (all attempts), restarts used, |omega_b|, |v_b|
SUCCESS, ITERATIONS, RESTARTS, ERR_OMEGA, ERR_V = range(5)


# --------------------------------------------------------------------------- NumPy's generator, in the kernel
# The restarts' configurations come from the same stream as ``np.random.default_rng(seed).uniform(lo, hi)``:
# NumPy's SeedSequence (O'Neill's seed_seq_fe: a pool of four 32-bit words mixed from the seed's words) seeds
# PCG64 (PCG XSL RR 128/64), both written out here and tested equal number for number. The stream is seeded
# and drawn only when an attempt fails: no Python per solve beyond splitting the seed into words, none per
# restart. A PCG64 state is uint64[4]: (state high, state low, increment high, increment low), 128-bit
# arithmetic in 64-bit halves; a state whose increment is even (PCG's is odd) is not seeded yet.
_U = np.uint64
_MULT_HI, _MULT_LO = _U(2549297995355413924), _U(4865540595714422341)  # PCG_DEFAULT_MULTIPLIER_128
_M32, _ONE, _ZERO = _U(0xFFFFFFFF), _U(1), _U(0)
_S11, _S32, _S58, _S63, _S64 = _U(11), _U(32), _U(58), _U(63), _U(64)


_INIT_A, _MULT_A, _INIT_B, _MULT_B = _U(0x43B0D7E5), _U(0x931E8875), _U(0x8B51F9DD), _U(0x58F38DED)
_MIX_L, _MIX_R, _S16 = _U(0xCA01F9DD), _U(0x4973F715), _U(16)


@njit(cache=True, nogil=True)
def _hashmix(v, h):
    """SeedSequence's ``hashmix`` (32-bit words held in uint64: numba widens narrow integers); ``h`` (1,)
    the running hash constant, advanced."""
    v = (v ^ h[0]) & _M32
    h[0] = (h[0] * _MULT_A) & _M32
    v = (v * h[0]) & _M32
    return v ^ (v >> _S16)


@njit(cache=True, nogil=True)
def _mix(x, y):
    r = (_MIX_L * x - _MIX_R * y) & _M32
    return r ^ (r >> _S16)


@njit(cache=True, nogil=True)
def seed_sequence_words(entropy, out):
    """``out`` (uint64[4]) = ``SeedSequence(...).generate_state(4, np.uint64)`` from the sequence's assembled
    entropy (its seed's 32-bit words, least significant first; padded to four and followed by the spawn
    key's words for a spawned child): the pool mixed, then drawn through the second hash."""
    pool = np.zeros(4, np.uint64)
    h = np.full(1, _INIT_A)
    n = entropy.shape[0]
    for i in range(4):
        pool[i] = _hashmix(_U(entropy[i]) if i < n else _ZERO, h)
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                pool[i_dst] = _mix(pool[i_dst], _hashmix(pool[i_src], h))
    for i_src in range(4, n):
        for i_dst in range(4):
            pool[i_dst] = _mix(pool[i_dst], _hashmix(_U(entropy[i_src]), h))
    hb = _INIT_B
    for i in range(4):
        pair = _ZERO
        for half in range(2):
            v = (pool[(2 * i + half) % 4] ^ hb) & _M32
            hb = (hb * _MULT_B) & _M32
            v = (v * hb) & _M32
            pair |= (v ^ (v >> _S16)) << (_S32 * _U(half))
        out[i] = pair


@njit(cache=True, nogil=True)
def _mulhi64(a, b):
    """The high 64 bits of the 128-bit product ``a b``."""
    a0, a1, b0, b1 = a & _M32, a >> _S32, b & _M32, b >> _S32
    p0, p1, p2, p3 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    return p3 + (p1 >> _S32) + (p2 >> _S32) + (((p0 >> _S32) + (p1 & _M32) + (p2 & _M32)) >> _S32)


@njit(cache=True, nogil=True)
def _pcg64_step(st):
    """``state = state * MULT + inc`` (mod 2^128)."""
    hi = _mulhi64(st[1], _MULT_LO) + st[0] * _MULT_LO + st[1] * _MULT_HI
    lo = st[1] * _MULT_LO
    lo2 = lo + st[3]
    st[0] = hi + st[2] + (_ONE if lo2 < lo else _ZERO)
    st[1] = lo2


@njit(cache=True, nogil=True)
def pcg64_seed(words, st):
    """``st`` = the PCG64 state NumPy seeds from ``words = SeedSequence(seed).generate_state(4, np.uint64)``
    (``pcg64_set_seed``: initstate ``words[0:2]``, sequence ``words[2:4]``, high word first)."""
    st[2] = (words[2] << _ONE) | (words[3] >> _S63)
    st[3] = (words[3] << _ONE) | _ONE
    st[0], st[1] = _ZERO, _ZERO
    _pcg64_step(st)
    lo = st[1] + words[1]
    st[0] = st[0] + words[0] + (_ONE if lo < st[1] else _ZERO)
    st[1] = lo
    _pcg64_step(st)


@njit(cache=True, nogil=True)
def pcg64_double(st):
    """The next double in [0, 1) of the stream, as ``Generator.random()``: 53 bits of the XSL RR output."""
    _pcg64_step(st)
    x = st[0] ^ st[1]
    rot = st[0] >> _S58
    r = (x >> rot) | (x << ((_S64 - rot) & _S63))
    return np.float64(r >> _S11) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def _draw(theta, lo, hi, st, entropy):
    """``theta = lo + (hi - lo) * U[0, 1)``, joint by joint: ``Generator.uniform(lo, hi)``'s numbers; the
    stream ``st`` seeded from ``entropy`` first if it is not yet."""
    if (st[3] & _ONE) == _ZERO:
        words = np.empty(4, np.uint64)
        seed_sequence_words(entropy, words)
        pcg64_seed(words, st)
    for j in range(theta.shape[0]):
        theta[j] = lo[j] + (hi[j] - lo[j]) * pcg64_double(st)


@njit(cache=True, nogil=True)
def exp6_into(S, j, t, E):
    """``E = e^{[S_j] t}`` (ch 3, Proposition 3.25), the screw normalised as ``matrix_exp6`` does."""
    w0, w1, w2 = S[0, j] * t, S[1, j] * t, S[2, j] * t
    v0, v1, v2 = S[3, j] * t, S[4, j] * t, S[5, j] * t
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    for a in range(4):
        for b in range(4):
            E[a, b] = 1.0 if a == b else 0.0
    if th < 1e-100:  # a prismatic joint (or no motion): a translation
        E[0, 3], E[1, 3], E[2, 3] = v0, v1, v2
        return
    w0, w1, w2 = w0 / th, w1 / th, w2 / th
    v0, v1, v2 = v0 / th, v1 / th, v2 / th
    s, c = math.sin(th), math.cos(th)
    # W = [w], W2 = W @ W
    W = ((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0))
    W2 = ((-(w1 * w1 + w2 * w2), w0 * w1, w0 * w2), (w0 * w1, -(w0 * w0 + w2 * w2), w1 * w2),
          (w0 * w2, w1 * w2, -(w0 * w0 + w1 * w1)))  # fmt: skip
    v = (v0, v1, v2)
    for a in range(3):
        p = 0.0
        for b in range(3):
            E[a, b] = (1.0 if a == b else 0.0) + s * W[a][b] + (1.0 - c) * W2[a][b]
            G = (th if a == b else 0.0) + (1.0 - c) * W[a][b] + (th - s) * W2[a][b]
            p += G * v[b]
        E[a, 3] = p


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
def _adjoint_times(T, x, out, k):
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
        _adjoint_times(P, S[:, j], Js, j)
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
def _body_error(S, M, theta, Tsd, V, T, Js, work, Terr):
    """``T = T_sb(theta)``, ``J_s(theta)`` and the body error twist ``V = log(T^{-1} T_sd)``; returns |V|."""
    poe_fk_jacobian(S, M, theta, T, Js, work)
    for a in range(3):  # T^{-1} T_sd = [R^T R_d, R^T (p_d - p)]
        for b in range(3):
            Terr[a, b] = T[0, a] * Tsd[0, b] + T[1, a] * Tsd[1, b] + T[2, a] * Tsd[2, b]
        Terr[a, 3] = T[0, a] * (Tsd[0, 3] - T[0, 3]) + T[1, a] * (Tsd[1, 3] - T[1, 3]) + T[2, a] * (Tsd[2, 3] - T[2, 3])
    Terr[3, 0], Terr[3, 1], Terr[3, 2], Terr[3, 3] = 0.0, 0.0, 0.0, 1.0
    log6_into(Terr, V)
    e = 0.0
    for a in range(6):
        e += V[a] * V[a]
    return math.sqrt(e)


@njit(cache=True, nogil=True)
def _solve_spd(A, lam, g, L, x):
    """``x = (A + lam I)^{-1} g`` by Cholesky (``A + lam I`` is symmetric positive definite for ``lam > 0``;
    only its lower triangle is read), ``L`` the work matrix."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j] + (lam if i == j else 0.0)
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = math.sqrt(acc) if acc > 0.0 else 1e-300
            else:
                L[i, j] = acc / L[j, j]
    for i in range(n):  # L y = g
        acc = g[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@njit(cache=True, nogil=True)
def _fix_at_limits(theta, step, lo, hi, wrap, fixed):
    """Mark the joints (not wrapping) that sit at a limit and whose step points out of it; whether any is."""
    any_fixed = False
    for j in range(theta.shape[0]):
        fixed[j] = (not wrap[j]) and ((theta[j] <= lo[j] and step[j] < 0.0) or (theta[j] >= hi[j] and step[j] > 0.0))
        any_fixed = any_fixed or fixed[j]
    return any_fixed


@njit(cache=True, nogil=True)
def _legal(theta, lo, hi, wrap):
    for j in range(theta.shape[0]):
        x = theta[j]
        if wrap[j]:  # into (-pi, pi], as wrap_angles
            x = (x + math.pi) % (2.0 * math.pi) - math.pi
            if x == -math.pi:
                x = math.pi
        theta[j] = min(hi[j], max(lo[j], x))


@njit(cache=True, nogil=True)
def ik_one(S, M, Tsd, theta, restarts, rng, entropy, draw_first, lo, hi, wrap, eomg, ev, max_iterations, damping, out):
    """Solve one pose; ``theta`` (n,) holds the first guess (already legal; drawn from ``rng`` instead when
    ``draw_first``) and is overwritten by the answer. Each of up to ``restarts`` restarts starts from a
    configuration drawn from ``rng`` (a PCG64 state, advanced; seeded from ``entropy`` at its first draw
    if it is not yet). ``out`` gets :data:`SUCCESS` ..."""
    n = S.shape[1]
    V, Vc = np.empty(6), np.empty(6)
    T, Tc, Terr = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    Js, Jb = np.empty((6, n)), np.empty((6, n))
    work = np.empty((3, 4, 4))
    Tinv = np.empty((4, 4))
    A, L, K = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    g, g2, step = np.empty(n), np.empty(n), np.empty(n)
    fixed = np.zeros(n, np.bool_)
    history = np.empty(STAGNATION_WINDOW)
    cand = np.empty(n)
    best = np.empty(n)
    best_err, best_wo, best_wv = np.inf, 0.0, 0.0
    total = 0
    for attempt in range(restarts + 1):
        if attempt or draw_first:
            _draw(theta, lo, hi, rng, entropy)
        err = _body_error(S, M, theta, Tsd, V, T, Js, work, Terr)
        lam = damping
        history[:] = np.inf
        for it in range(max_iterations):
            wo = math.sqrt(V[0] * V[0] + V[1] * V[1] + V[2] * V[2])
            wv = math.sqrt(V[3] * V[3] + V[4] * V[4] + V[5] * V[5])
            if wo <= eomg and wv <= ev:
                break
            k = it % STAGNATION_WINDOW
            if err > STAGNATION_ERROR and err > STAGNATION_RATIO * history[k]:
                break  # stalled: no real progress for a while
            history[k] = err
            total += 1
            for a in range(3):  # T^{-1}, then J_b = Ad_{T^{-1}} J_s
                for b in range(3):
                    Tinv[a, b] = T[b, a]
                Tinv[a, 3] = -(T[0, a] * T[0, 3] + T[1, a] * T[1, 3] + T[2, a] * T[2, 3])
            for j in range(n):
                _adjoint_times(Tinv, Js[:, j], Jb, j)
            for a in range(n):
                x = 0.0
                for r in range(6):
                    x += Jb[r, a] * V[r]
                g[a] = x
                for b in range(a + 1):  # the lower triangle: all the Cholesky solve reads
                    x = 0.0
                    for r in range(6):
                        x += Jb[r, a] * Jb[r, b]
                    A[a, b] = x
            while True:
                _solve_spd(A, lam, g, L, step)
                if _fix_at_limits(theta, step, lo, hi, wrap, fixed):  # joints pushed past a limit stay there
                    for a in range(n):
                        g2[a] = 0.0 if fixed[a] else g[a]
                        for b in range(a + 1):
                            K[a, b] = (1.0 - lam if a == b else 0.0) if (fixed[a] or fixed[b]) else A[a, b]
                    _solve_spd(K, lam, g2, L, step)
                for j in range(n):
                    cand[j] = theta[j] + step[j]
                _legal(cand, lo, hi, wrap)
                ec = _body_error(S, M, cand, Tsd, Vc, Tc, Js, work, Terr)
                if ec < err:
                    theta[:] = cand
                    V[:] = Vc
                    T[:, :] = Tc
                    err = ec
                    lam = max(lam / LAMBDA_DOWN, LAMBDA_MIN)
                    break
                lam *= LAMBDA_UP
                if lam > LAMBDA_STALL:
                    break
            if lam > LAMBDA_STALL:
                break  # stalled: a local minimum or a joint limit
            # J_s and T now hold the accepted candidate's (the last one evaluated): theta's
        wo = math.sqrt(V[0] * V[0] + V[1] * V[1] + V[2] * V[2])
        wv = math.sqrt(V[3] * V[3] + V[4] * V[4] + V[5] * V[5])
        if err < best_err:
            best[:] = theta
            best_err, best_wo, best_wv = err, wo, wv
        if wo <= eomg and wv <= ev:
            out[SUCCESS], out[ITERATIONS], out[RESTARTS], out[ERR_OMEGA], out[ERR_V] = 1.0, total, attempt, wo, wv
            return
    theta[:] = best
    out[SUCCESS], out[ITERATIONS], out[RESTARTS], out[ERR_OMEGA], out[ERR_V] = 0.0, total, restarts, best_wo, best_wv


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
def ik_single(S, M, Tsd, theta, restarts, rng, entropy, draw_first, lo, hi, wrap, eomg, ev, max_iterations, damping, tol,
              defects, out):  # fmt: skip
    """One pose from the user: ``Tsd`` checked first (``defects``; 1, nothing solved, if it is not a
    transform within ``tol`` or needs projecting onto SO(3): the caller decides), ``theta`` (2 if it is not
    finite; unless it is to be drawn) made legal (wrapped, clipped), then :func:`ik_one`; 0."""
    if not defects_one(Tsd, defects, tol):
        return 1
    if not draw_first:
        for j in range(theta.shape[0]):
            if not math.isfinite(theta[j]):
                return 2
        _legal(theta, lo, hi, wrap)
    ik_one(S, M, Tsd, theta, restarts, rng, entropy, draw_first, lo, hi, wrap, eomg, ev, max_iterations, damping,
           out)  # fmt: skip
    return 0


def _batch(parallel: bool):
    @njit(cache=True, nogil=True, parallel=parallel)
    def batch(S, M, Tsd, theta, restarts, rng, entropy, draw_first, lo, hi, wrap, eomg, ev, max_iterations, damping,
              out):  # fmt: skip
        for b in numba.prange(Tsd.shape[0]):
            ik_one(S, M, Tsd[b], theta[b], restarts, rng[b], entropy[b], draw_first, lo, hi, wrap, eomg, ev, max_iterations,
                   damping, out[b])  # fmt: skip

    return batch


#: ``ik_batch[parallel]``: every pose of a batch (``rng`` (B, 4), ``entropy`` (B, k): a stream each), each exactly as
#: :func:`ik_one` alone
ik_batch = {False: _batch(False), True: _batch(True)}


@njit(cache=True, nogil=True)
def transform_defects(T, out):
    """For each ``T[b]`` (B, 4, 4): ``out[b] = (finite?, max |last row - (0 0 0 1)|, |R^T R - I|_F, det R)``,
    the numbers :func:`~mr_gym.symbolic.rigid_motions.checked_transform` judges, without its Python cost."""
    for b in range(T.shape[0]):
        defects_one(T[b], out[b], 0.0)
