"""The backward pass of :func:`mr_gym.symbolic.control.ilqr`, compiled: the Riccati recursion with a box QP per
step (projected Newton, Tassa, Mansard and Todorov 2014, Algorithm 1), in numba (cached on disk), so that an
iteration costs microseconds a knot instead of a Python loop's tens."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..jit.linalg import cholesky_inplace, cholesky_solve_inplace

__all__ = ["backward"]


@njit(cache=True, nogil=True)
def _tdot(A, B, out):
    """``out = A^T B``."""
    for i in range(A.shape[1]):
        for j in range(B.shape[1]):
            s = 0.0
            for c in range(A.shape[0]):
                s += A[c, i] * B[c, j]
            out[i, j] = s


@njit(cache=True, nogil=True)
def _objective(H, g, x):
    s = 0.0
    for i in range(x.shape[0]):
        hx = 0.0
        for j in range(x.shape[0]):
            hx += H[i, j] * x[j]
        s += x[i] * (0.5 * hx + g[i])
    return s


@njit(cache=True, nogil=True)
def _free_set(H, g, x, lo, hi, free, grad):
    """The gradient ``g + H x`` into ``grad``; ``free[i]`` False where ``x_i`` sits on a bound the gradient pushes
    it against. Returns the count of free entries."""
    n = x.shape[0]
    count = 0
    for i in range(n):
        s = g[i]
        for j in range(n):
            s += H[i, j] * x[j]
        grad[i] = s
        clamped = (x[i] <= lo[i] and s > 0.0) or (x[i] >= hi[i] and s < 0.0)
        free[i] = not clamped
        count += 0 if clamped else 1
    return count


@njit(cache=True, nogil=True)
def _factor_free(H, free, Lf):
    """``Lf`` the Cholesky factor of ``H`` on the free entries (packed in their order); False if not positive."""
    a = 0
    for i in range(H.shape[0]):
        if free[i]:
            b = 0
            for j in range(H.shape[0]):
                if free[j]:
                    Lf[a, b] = H[i, j]
                    b += 1
            a += 1
    return cholesky_inplace(Lf, a)


@njit(cache=True, nogil=True)
def box_qp(H, g, lo, hi, x, free, Lf, grad, step, xn, col):
    """``x`` (its start in, the answer out) ``= argmin 1/2 x^T H x + g^T x``, ``lo <= x <= hi``; ``free`` and
    ``Lf`` (the factor on the free set) as the gains need them. Returns the count of free entries, or -1 where
    ``H`` is not positive definite on them."""
    n = x.shape[0]
    for i in range(n):
        x[i] = min(hi[i], max(lo[i], x[i]))
    for _ in range(50):
        nf = _free_set(H, g, x, lo, hi, free, grad)
        if nf == 0:
            return 0
        if not _factor_free(H, free, Lf):
            return -1
        big = 0.0
        a = 0
        for i in range(n):
            if free[i]:
                col[a] = -grad[i]
                big = max(big, abs(grad[i]))
                a += 1
        if big < 1e-10:
            break
        cholesky_solve_inplace(Lf, col, nf)
        a = 0
        for i in range(n):
            if free[i]:
                step[i] = col[a]
                a += 1
            else:
                step[i] = 0.0
        f0 = _objective(H, g, x)
        alpha = 1.0
        accepted = False
        while alpha > 1e-8:
            decrease = 0.0
            for i in range(n):
                xn[i] = min(hi[i], max(lo[i], x[i] + alpha * step[i]))
                decrease += grad[i] * (xn[i] - x[i])
            if _objective(H, g, xn) - f0 <= 0.1 * decrease:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            break
        moved = 0.0
        for i in range(n):
            moved = max(moved, abs(xn[i] - x[i]))
            x[i] = xn[i]
        if moved < 1e-12:
            break
    nf = _free_set(H, g, x, lo, hi, free, grad)
    if nf > 0 and not _factor_free(H, free, Lf):
        return -1
    return nf


@njit(cache=True, nogil=True)
def backward(A, B, lx, lu, lxx, luu, Vx, Vxx, mu, U, lo, hi, limited, k, K, out):
    """The Riccati recursion of :func:`~mr_gym.symbolic.control.ilqr` from the last step back: ``A`` ``(N, m, m)``
    and ``B`` ``(N, m, nu)`` the step's linearization along the trajectory, ``lx``, ``lu``, ``lxx`` ``(N, m, m)``,
    ``luu`` ``(N, nu, nu)`` the running cost's derivatives, ``Vx``, ``Vxx`` the final cost's gradient and Hessian
    (overwritten), ``mu`` the regularisation, ``U`` the torques, ``lo``, ``hi`` their limits (infinite for none;
    ``limited``: the QP starts from the last ``k``, else from 0). The feed-forward ``k`` and the gains ``K`` in
    place, ``out = (dV1, dV2)`` the expected reduction's terms. False where a ``Q_uu + mu 1`` is not positive
    definite."""
    N, m, nu = B.shape
    Qx = np.empty(m)
    Qu = np.empty(nu)
    VA = np.empty((m, m))
    VB = np.empty((m, nu))
    Qxx = np.empty((m, m))
    Quu = np.empty((nu, nu))
    H = np.empty((nu, nu))
    Qux = np.empty((nu, m))
    Lf = np.empty((nu, nu))
    free = np.empty(nu, np.bool_)
    grad = np.empty(nu)
    step = np.empty(nu)
    xn = np.empty(nu)
    col = np.empty(nu)
    low = np.empty(nu)
    high = np.empty(nu)
    KQ = np.empty((m, nu))
    dV1 = 0.0
    dV2 = 0.0
    for t in range(N - 1, -1, -1):
        At, Bt = A[t], B[t]
        _tdot(Vxx, At, VA)  # V_xx A (V_xx is symmetric); Q_x = l_x + A^T V_x, Q_u = l_u + B^T V_x,
        _tdot(Vxx, Bt, VB)  # Q_xx = l_xx + A^T V_xx A, Q_uu = l_uu + B^T V_xx B, Q_ux = B^T V_xx A
        _tdot(At, Vx.reshape(m, 1), Qx.reshape(m, 1))
        _tdot(At, VA, Qxx)
        _tdot(Bt, Vx.reshape(m, 1), Qu.reshape(nu, 1))
        _tdot(Bt, VB, Quu)
        _tdot(Bt, VA, Qux)
        for i in range(m):
            Qx[i] += lx[t, i]
            for j in range(m):
                Qxx[i, j] += lxx[t, i, j]
        for i in range(nu):
            Qu[i] += lu[t, i]
            for j in range(nu):
                Quu[i, j] += luu[t, i, j]
                H[i, j] = Quu[i, j] + (mu if i == j else 0.0)
        kt = k[t]
        for i in range(nu):  # the step's bounds (infinite without limits) and its start: the last one's with limits
            low[i] = lo[i] - U[t, i]
            high[i] = hi[i] - U[t, i]
            if not limited:
                kt[i] = 0.0
        nf = box_qp(H, Qu, low, high, kt, free, Lf, grad, step, xn, col)
        if nf < 0:
            return False
        for j in range(m):  # K = -H_ff^-1 Qux on the free rows, 0 on the clamped
            a = 0
            for i in range(nu):
                if free[i]:
                    col[a] = -Qux[i, j]
                    a += 1
            if nf > 0:
                cholesky_solve_inplace(Lf, col, nf)
            a = 0
            for i in range(nu):
                if free[i]:
                    K[t, i, j] = col[a]
                    a += 1
                else:
                    K[t, i, j] = 0.0
        Kt = K[t]
        for i in range(nu):
            dV1 += kt[i] * Qu[i]
            s = 0.0
            for j in range(nu):
                s += Quu[i, j] * kt[j]
            dV2 += 0.5 * kt[i] * s
        _tdot(Kt, Quu, KQ)
        for i in range(m):
            s = Qx[i]
            for c in range(nu):
                s += KQ[i, c] * kt[c] + Kt[c, i] * Qu[c] + Qux[c, i] * kt[c]
            Vx[i] = s
        for i in range(m):  # Vxx = Qxx + K^T Quu K + K^T Qux + Qux^T K, into VA first, then made symmetric
            for j in range(m):
                s = Qxx[i, j]
                for c in range(nu):
                    s += KQ[i, c] * Kt[c, j] + Kt[c, i] * Qux[c, j] + Qux[c, i] * Kt[c, j]
                VA[i, j] = s
        for i in range(m):
            for j in range(m):
                Vxx[i, j] = 0.5 * (VA[i, j] + VA[j, i])
    out[0] = dV1
    out[1] = dV2
    return True
