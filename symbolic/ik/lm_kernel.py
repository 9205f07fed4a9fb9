"""Compiled inverse kinematics: :func:`mr_gym.symbolic.ikin`'s damped Newton-Raphson in one numba kernel.

The same algorithm as the NumPy reference (:mod:`~mr_gym.symbolic.ik.reference`; ch 6.2, Levenberg-Marquardt
on the body error twist): forward kinematics by the product of exponentials (ch 4, eq 4.14), the space
Jacobian (ch 5, eq 5.11) and ``J_b = Ad_{T_bs} J_s`` (eq 5.22), the error twist ``V_b = log(T_sb^{-1} T_sd)``
by the matrix logarithm exact at theta = pi (ch 3, the sheet's eq 0.1), each step
``(J_b^T J_b + lambda I) dtheta = J_b^T V_b`` with ``lambda`` lowered after a step that reduces ``|V_b|`` and
raised after one that does not, angles wrapped or clipped to the joint limits (a joint at a limit whose step
points out of it is held there and the step solved for the others: box-constrained LM by its active set),
restarts from random configurations drawn inside the kernel by NumPy's own generator
(:mod:`~mr_gym.symbolic.jit.pcg64`: the numbers of ``np.random.default_rng``, in the same order). No Python
runs per iteration or per restart. :func:`ik_batch` solves many poses at once, each in the same arithmetic as
alone (split across threads for large batches).

The kernels take any screw list ``S`` (6, n) and home ``M``: they serve every arm, with no code generated per
robot (the Lie-group kernels of :mod:`~mr_gym.symbolic.jit.lie`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit

from ..jit.angles import wrap_angle_closed
from ..jit.lie import adjoint_times, defects_one, log6_into, poe_fk_jacobian
from ..jit.linalg import cholesky_inplace, cholesky_solve_inplace
from ..jit.pcg64 import draw_uniform
from .reference import (
    LAMBDA_DOWN,
    LAMBDA_MIN,
    LAMBDA_STALL,
    LAMBDA_UP,
    STAGNATION_ERROR,
    STAGNATION_RATIO,
    STAGNATION_WINDOW,
)

__all__ = ["ERR_OMEGA", "ERR_V", "ITERATIONS", "RESTARTS", "SUCCESS", "ik_batch", "ik_one", "ik_single"]

#: ``out`` columns of the kernels: success, iterations (all attempts), restarts used, |omega_b|, |v_b|
SUCCESS, ITERATIONS, RESTARTS, ERR_OMEGA, ERR_V = range(5)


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
def _solve_damped(A, lam, g, L, x):
    """``x = (A + lam I)^{-1} g`` by Cholesky (``A + lam I`` is symmetric positive definite for ``lam > 0``;
    only its lower triangle is read), ``L`` the work matrix. Where round-off leaves it not positive definite,
    ``x = 0``: a step that changes nothing, rejected, so ``lam`` rises."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            L[i, j] = A[i, j] + (lam if i == j else 0.0)
        x[i] = g[i]
    if not cholesky_inplace(L, n):
        x[:] = 0.0
        return
    cholesky_solve_inplace(L, x, n)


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
    """Wrapping joints into ``(-pi, pi]``, then every joint clipped to ``[lo, hi]`` (as the reference's)."""
    for j in range(theta.shape[0]):
        x = wrap_angle_closed(theta[j]) if wrap[j] else theta[j]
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
            draw_uniform(theta, lo, hi, rng, entropy)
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
                adjoint_times(Tinv, Js[:, j], Jb, j)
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
                _solve_damped(A, lam, g, L, step)
                if _fix_at_limits(theta, step, lo, hi, wrap, fixed):  # joints pushed past a limit stay there
                    for a in range(n):
                        g2[a] = 0.0 if fixed[a] else g[a]
                        for b in range(a + 1):
                            K[a, b] = (1.0 - lam if a == b else 0.0) if (fixed[a] or fixed[b]) else A[a, b]
                    _solve_damped(K, lam, g2, L, step)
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
