"""The entry points of a model's derivatives module: the partial derivatives of inverse and forward dynamics.

A derivatives module (:func:`mr_gym.symbolic.compiler.generate_source` with ``part="derivatives"``, generated and
compiled on first use, as the Christoffel symbols are) is the compiler's template head
(:mod:`mr_gym.symbolic.compiler.template`, ``N`` set), an import of ``bias_1`` from the robot's own model module
(compiled once for both), the generated kernel ``id_partials(q, qd, qdd, dq, dqd)`` (``dtau/dq`` and
``dtau/dqd`` of the Newton-Euler torques ``tau = M(q) qdd + c(q, qd) + g(q)``, ch 8.3.2, differentiated
symbolically and printed after common-subexpression elimination), then this file below the line
``# -- end of template --``. Between the two ``template`` lines, imports of the template's unit model (``M = I``,
``h = 0``) and a stand-in ``id_partials`` (zero) make this file a module of its own that the linter reads and the
tests run.

Forward dynamics' derivatives follow from inverse dynamics' by the chain rule through the Cholesky solve: with
``qdd = M(q)^-1 (tau - h(q, qd))``, differentiating ``ID(q, qd, qdd(q, qd, tau)) = tau`` gives

    dqdd/dq = -M^-1 dID/dq,   dqdd/dqd = -M^-1 dID/dqd,   dqdd/dtau = M^-1,

the partials of ``ID`` taken at that ``qdd`` (Carpentier and Mansard, RSS 2018, eq 7; ``ID`` is linear in ``qdd``
with the slope ``M``). One factorisation ``M = L L^T`` serves the ``2 N + N`` right-hand sides. The batch kernels
run their states across numba's threads, :data:`CHUNK` at a time.

The parametric model's derivatives (``part="parametric_derivatives"``, keyed by the kinematic chain) are the same
helpers with the inertial parameters ``p`` passed through (``None`` for a baked model) and the entry points below
``# -- a parametric model's entry points --`` instead of the baked ones (the generator takes one set or the
other): they import ``bias_1`` and ``all_finite`` from the parametric module, and their generated ``id_partials``
reads ``params``.
"""

import numpy as np

# isort: split
# -- template --
from mr_gym.symbolic.compiler.template import N, bias_1, helper, integrate, kernel, prange, solve_fd  # M = I, h = 0
from mr_gym.symbolic.compiler.template_parametric import all_finite
from mr_gym.symbolic.jit.linalg import cholesky_solve_inplace


@helper
def id_partials(q, qd, qdd, dq, dqd, params=None):
    """Stand-in for the generated kernel: ``dtau/dq`` into ``dq`` and ``dtau/dqd`` into ``dqd`` (both (N, N));
    the unit model's torques ``tau = qdd`` depend on neither (a parametric model's read ``params``)."""
    for i in range(N):
        for j in range(N):
            dq[i, j] = 0.0
            dqd[i, j] = 0.0


# -- end of template --


@helper
def mass_matrix_into(q, M, hw, p=None):
    """The whole of ``M(q)`` into ``M`` (``bias_1`` writes its lower triangle, and ``h`` into ``hw``; ``p``: a
    parametric model's inertial parameters, ``None`` for a baked one, as for every helper here)."""
    bias_1(q, q, M, hw, p)
    for i in range(N):
        for j in range(i):
            M[j, i] = M[i, j]


@helper
def accel_partials(q, qd, tau, b, h, a, aq, aqd, G, L, col, p=None):
    """``a = (M + h B)^-1 (tau - h(q, qd) - B qd)`` (the template's ``solve_fd``: ``B = diag(b)`` the viscous
    damping, ``h`` the step semi-implicit Euler treats it implicitly with, 0 for forward dynamics) into ``a``, and
    its partials ``da/dq = -K^-1 dID/dq``, ``da/dqd = -K^-1 (dID/dqd + B)``, ``da/dtau = K^-1`` (``K = M + h B``;
    ``ID`` the torques at ``qdd = a``: differentiate ``ID(q, qd, a) + B (qd + h a) = tau``) into ``aq``, ``aqd``,
    ``G``. ``L`` (N, N) and ``col`` (N,) are work arrays; NaN everywhere if ``K`` is not positive definite."""
    if not solve_fd(q, qd, tau, b, h, a, L, col, p):  # a NaN, and so is every partial
        for i in range(N):
            for j in range(N):
                aq[i, j] = np.nan
                aqd[i, j] = np.nan
                G[i, j] = np.nan
        return
    id_partials(q, qd, a, aq, aqd, p)  # L holds the factor of M + h B
    for k in range(N):
        aqd[k, k] += b[k]
        for i in range(N):
            col[i] = -aq[i, k]
        cholesky_solve_inplace(L, col, N)
        for i in range(N):
            aq[i, k] = col[i]
        for i in range(N):
            col[i] = -aqd[i, k]
        cholesky_solve_inplace(L, col, N)
        for i in range(N):
            aqd[i, k] = col[i]
        for i in range(N):
            col[i] = 1.0 if i == k else 0.0
        cholesky_solve_inplace(L, col, N)
        for i in range(N):
            G[i, k] = col[i]


@helper
def chain(out, aq, aqd, G, Pq, Pqd):
    """``out = aq Pq + aqd Pqd + G E``: the derivative (N, 3N) of an acceleration with the partials ``aq``,
    ``aqd``, ``G`` at a state whose derivatives with respect to ``(q0, qd0, tau)`` are ``Pq``, ``Pqd`` (N, 3N);
    ``E = [0 0 1]`` picks ``tau``, which is constant over the step."""
    for i in range(N):
        for c in range(3 * N):
            s = 0.0
            for k in range(N):
                s += aq[i, k] * Pq[k, c] + aqd[i, k] * Pqd[k, c]
            out[i, c] = s
        for c in range(N):
            out[i, 2 * N + c] += G[i, c]


@helper
def step_partials(q, qd, tau, b, dt, substeps, method, P, w, m, v, p=None):
    """The step of the template's ``integrate`` (the same arithmetic, so it leaves the same ``q``, ``qd``), with
    the derivative of its result with respect to ``(q, qd, tau)`` into ``P`` (2N, 3N): ``A = P[:, :2N]``,
    ``B = P[:, 2N:]``, by the chain rule through each substep (semi-implicit Euler: ``qd' = qd + h a``,
    ``q' = q + h qd'``, the damping implicit; RK4: its four stages, the damping ``-b qd`` in each). ``w`` (8, N, 3N),
    ``m`` (4, N, N) and ``v`` (9, N) are work arrays. Joint stops are not part of it (an environment's clamp at a
    limit is not differentiable there)."""
    for i in range(2 * N):
        for c in range(3 * N):
            P[i, c] = 1.0 if i == c else 0.0
    Pq, Pqd = P[:N], P[N:]
    aq, aqd, G, L = m[0], m[1], m[2], m[3]
    a1, a2, a3, a4, qs, qds, sq, sqd, col = v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]
    d1, d2, d3, d4, dqs, dqds, dsq, dsqd = w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]
    h = dt / substeps
    for _ in range(substeps):
        if method == 0:
            accel_partials(q, qd, tau, b, h, a1, aq, aqd, G, L, col, p)
            chain(d1, aq, aqd, G, Pq, Pqd)
            for i in range(N):
                qd[i] += h * a1[i]
                q[i] += h * qd[i]
                for c in range(3 * N):
                    Pqd[i, c] += h * d1[i, c]
                    Pq[i, c] += h * Pqd[i, c]
            continue
        accel_partials(q, qd, tau, b, 0.0, a1, aq, aqd, G, L, col, p)
        chain(d1, aq, aqd, G, Pq, Pqd)
        for i in range(N):
            qs[i] = q[i] + 0.5 * h * qd[i]
            qds[i] = qd[i] + 0.5 * h * a1[i]
            sq[i] = qd[i]
            sqd[i] = a1[i]
            for c in range(3 * N):
                dqs[i, c] = Pq[i, c] + 0.5 * h * Pqd[i, c]
                dqds[i, c] = Pqd[i, c] + 0.5 * h * d1[i, c]
                dsq[i, c] = Pqd[i, c]
                dsqd[i, c] = d1[i, c]
        accel_partials(qs, qds, tau, b, 0.0, a2, aq, aqd, G, L, col, p)
        chain(d2, aq, aqd, G, dqs, dqds)
        for i in range(N):
            sq[i] += 2.0 * qds[i]
            sqd[i] += 2.0 * a2[i]
            qs[i] = q[i] + 0.5 * h * qds[i]
            qds[i] = qd[i] + 0.5 * h * a2[i]
            for c in range(3 * N):
                dsq[i, c] += 2.0 * dqds[i, c]
                dsqd[i, c] += 2.0 * d2[i, c]
                dqs[i, c] = Pq[i, c] + 0.5 * h * dqds[i, c]
                dqds[i, c] = Pqd[i, c] + 0.5 * h * d2[i, c]
        accel_partials(qs, qds, tau, b, 0.0, a3, aq, aqd, G, L, col, p)
        chain(d3, aq, aqd, G, dqs, dqds)
        for i in range(N):
            sq[i] += 2.0 * qds[i]
            sqd[i] += 2.0 * a3[i]
            qs[i] = q[i] + h * qds[i]
            qds[i] = qd[i] + h * a3[i]
            for c in range(3 * N):
                dsq[i, c] += 2.0 * dqds[i, c]
                dsqd[i, c] += 2.0 * d3[i, c]
                dqs[i, c] = Pq[i, c] + h * dqds[i, c]
                dqds[i, c] = Pqd[i, c] + h * d3[i, c]
        accel_partials(qs, qds, tau, b, 0.0, a4, aq, aqd, G, L, col, p)
        chain(d4, aq, aqd, G, dqs, dqds)
        for i in range(N):
            q[i] += h / 6.0 * (sq[i] + qds[i])
            qd[i] += h / 6.0 * (sqd[i] + a4[i])
            for c in range(3 * N):
                Pq[i, c] += h / 6.0 * (dsq[i, c] + dqds[i, c])
                Pqd[i, c] += h / 6.0 * (dsqd[i, c] + d4[i, c])


#: states a thread takes at a time in the batch kernels (their ``prange`` over chunks)
CHUNK = 32

# -- a baked model's entry points --

_ONE = "void(float64[::1], float64[::1], float64[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])"
_MANY = "void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, :, ::1], float64[:, :, ::1], " \
    "float64[:, :, ::1])"  # fmt: skip


@kernel(_ONE)
def inverse_dynamics_derivatives_1(q, qd, qdd, dq, dqd, M):
    """``dtau/dq``, ``dtau/dqd`` and ``M = dtau/dqdd`` of ``tau = M(q) qdd + c(q, qd) + g(q)`` (ch 8, eq 8.1)."""
    id_partials(q, qd, qdd, dq, dqd)
    mass_matrix_into(q, M, np.empty(N))


@kernel(_MANY, parallel=True)
def inverse_dynamics_derivatives_b(q, qd, qdd, dq, dqd, M):
    B = q.shape[0]
    for c in prange((B + CHUNK - 1) // CHUNK):
        hw = np.empty(N)
        for b in range(c * CHUNK, min(B, (c + 1) * CHUNK)):
            id_partials(q[b], qd[b], qdd[b], dq[b], dqd[b])
            mass_matrix_into(q[b], M[b], hw)


@kernel(_ONE)
def forward_dynamics_derivatives_1(q, qd, tau, dq, dqd, Minv):
    """``dqdd/dq``, ``dqdd/dqd`` and ``M^-1 = dqdd/dtau`` of ``qdd = M(q)^-1 (tau - h(q, qd))`` (ch 8.3.3)."""
    accel_partials(q, qd, tau, np.zeros(N), 0.0, np.empty(N), dq, dqd, Minv, np.empty((N, N)), np.empty(N))


@kernel(_MANY, parallel=True)
def forward_dynamics_derivatives_b(q, qd, tau, dq, dqd, Minv):
    B = q.shape[0]
    for c in prange((B + CHUNK - 1) // CHUNK):
        L = np.empty((N, N))
        col = np.empty(N)
        a = np.empty(N)
        b0 = np.zeros(N)
        for b in range(c * CHUNK, min(B, (c + 1) * CHUNK)):
            accel_partials(q[b], qd[b], tau[b], b0, 0.0, a, dq[b], dqd[b], Minv[b], L, col)


_STEP = "float64[::1], float64, int64, int64"


@kernel(f"void(float64[::1], float64[::1], float64[::1], {_STEP}, float64[:, ::1])")
def step_derivatives_1(q, qd, tau, b, dt, substeps, method, P):
    """:func:`step_partials`: ``q``, ``qd`` advanced in place, ``P = [A B]`` (2N, 3N) of the step."""
    step_partials(q, qd, tau, b, dt, substeps, method, P, np.empty((8, N, 3 * N)), np.empty((4, N, N)),
                  np.empty((9, N)))  # fmt: skip


@kernel(f"void(float64[:, ::1], float64[:, ::1], float64[:, ::1], {_STEP}, float64[:, :, ::1])", parallel=True)
def step_derivatives_b(q, qd, tau, b, dt, substeps, method, P):
    B = q.shape[0]
    for c in prange((B + CHUNK - 1) // CHUNK):
        w = np.empty((8, N, 3 * N))
        m = np.empty((4, N, N))
        v = np.empty((9, N))
        for i in range(c * CHUNK, min(B, (c + 1) * CHUNK)):
            step_partials(q[i], qd[i], tau[i], b, dt, substeps, method, P[i], w, m, v)


@kernel(
    "boolean(float64[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, :, ::1], float64[:, ::1], "
    "float64, float64[::1], float64[::1], boolean, float64[::1], float64, int64, int64, float64[:, ::1])"
)
def rollout(x0, U, U_ref, k, K, X_ref, alpha, lo, hi, limited, b, dt, substeps, method, X):
    """A trajectory optimiser's forward pass: ``X[0] = x0``, then for each step ``t`` the torques
    ``U[t] = U_ref[t] + alpha k[t] + K[t] (X[t] - X_ref[t])`` (clipped into ``[lo, hi]`` if ``limited``) and the
    template's ``integrate`` (the model's ``step``) to ``X[t + 1]`` (``X`` (T + 1, 2N), ``K`` (T, N, 2N)). False,
    the rest of ``X`` NaN, at the first state that is not finite."""
    Mw = np.empty((N, N))
    work = np.empty((9, N))
    q = x0[:N].copy()
    qd = x0[N:].copy()
    u = np.empty(N)
    for i in range(2 * N):
        X[0, i] = x0[i]
    for t in range(U.shape[0]):
        for i in range(N):
            s = U_ref[t, i] + alpha * k[t, i]
            for j in range(2 * N):
                s += K[t, i, j] * (X[t, j] - X_ref[t, j])
            if limited:
                s = min(hi[i], max(lo[i], s))
            u[i] = s
            U[t, i] = s
        integrate(q, qd, u, b, dt, substeps, method, Mw, work)
        finite = True
        for i in range(N):
            X[t + 1, i] = q[i]
            X[t + 1, N + i] = qd[i]
            finite = finite and np.isfinite(qd[i]) and np.isfinite(q[i])
        if not finite:
            for r in range(t + 1, X.shape[0]):
                for i in range(2 * N):
                    X[r, i] = np.nan
            return False
    return True


# -- a parametric model's entry points --
# The same derivatives of a chain with the inertial parameters ``params`` an argument (after the state; a batch:
# ``(B, 10 N)`` or ``(1, 10 N)``): the generated ``id_partials`` and the parametric module's ``bias_1`` read them.
# Each returns whether ``params`` is all finite (``False``: nothing computed), as the parametric module's kernels.

_ONE_P = "boolean(float64[::1], float64[::1], float64[::1], float64[::1], float64[:, ::1], float64[:, ::1], " \
    "float64[:, ::1])"  # fmt: skip
_MANY_P = "boolean(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, :, ::1], " \
    "float64[:, :, ::1], float64[:, :, ::1])"  # fmt: skip


@kernel(_ONE_P)
def inverse_dynamics_derivatives_p_1(q, qd, qdd, params, dq, dqd, M):
    """:func:`inverse_dynamics_derivatives_1` of the chain with the inertial parameters ``params``."""
    if not all_finite(params):
        return False
    id_partials(q, qd, qdd, dq, dqd, params)
    mass_matrix_into(q, M, np.empty(N), params)
    return True


@kernel(_MANY_P, parallel=True)
def inverse_dynamics_derivatives_p_b(q, qd, qdd, params, dq, dqd, M):
    if not all_finite(params):
        return False
    B = q.shape[0]
    one = params.shape[0] == 1
    for c in prange((B + CHUNK - 1) // CHUNK):
        hw = np.empty(N)
        for b in range(c * CHUNK, min(B, (c + 1) * CHUNK)):
            p = params[0 if one else b]
            id_partials(q[b], qd[b], qdd[b], dq[b], dqd[b], p)
            mass_matrix_into(q[b], M[b], hw, p)
    return True


@kernel(_ONE_P)
def forward_dynamics_derivatives_p_1(q, qd, tau, params, dq, dqd, Minv):
    """:func:`forward_dynamics_derivatives_1` of the chain with the inertial parameters ``params``."""
    if not all_finite(params):
        return False
    accel_partials(q, qd, tau, np.zeros(N), 0.0, np.empty(N), dq, dqd, Minv, np.empty((N, N)), np.empty(N), params)
    return True


@kernel(_MANY_P, parallel=True)
def forward_dynamics_derivatives_p_b(q, qd, tau, params, dq, dqd, Minv):
    if not all_finite(params):
        return False
    B = q.shape[0]
    one = params.shape[0] == 1
    for c in prange((B + CHUNK - 1) // CHUNK):
        L = np.empty((N, N))
        col = np.empty(N)
        a = np.empty(N)
        b0 = np.zeros(N)
        for b in range(c * CHUNK, min(B, (c + 1) * CHUNK)):
            p = params[0 if one else b]
            accel_partials(q[b], qd[b], tau[b], b0, 0.0, a, dq[b], dqd[b], Minv[b], L, col, p)
    return True


@kernel(
    "boolean(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64, int64, int64, "
    "float64[:, ::1])"
)
def step_derivatives_p_1(q, qd, tau, b, params, dt, substeps, method, P):
    """:func:`step_derivatives_1` of the chain with the inertial parameters ``params``."""
    if not all_finite(params):
        return False
    step_partials(q, qd, tau, b, dt, substeps, method, P, np.empty((8, N, 3 * N)), np.empty((4, N, N)),
                  np.empty((9, N)), params)  # fmt: skip
    return True


@kernel(
    "boolean(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64[:, ::1], float64, int64, int64, "
    "float64[:, :, ::1])",
    parallel=True,
)
def step_derivatives_p_b(q, qd, tau, b, params, dt, substeps, method, P):
    if not all_finite(params):
        return False
    B = q.shape[0]
    one = params.shape[0] == 1
    for c in prange((B + CHUNK - 1) // CHUNK):
        w = np.empty((8, N, 3 * N))
        m = np.empty((4, N, N))
        v = np.empty((9, N))
        for i in range(c * CHUNK, min(B, (c + 1) * CHUNK)):
            step_partials(q[i], qd[i], tau[i], b, dt, substeps, method, P[i], w, m, v, params[0 if one else i])
    return True
