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
with the slope ``M``). One factorisation ``M = L L^T`` serves the ``2 N + N`` right-hand sides.
"""

import numpy as np

# isort: split
# -- template --
from mr_gym.symbolic.compiler.template import N, bias_1, helper, kernel  # the unit model: M = I, h = 0
from mr_gym.symbolic.jit.linalg import cholesky_inplace, cholesky_solve_inplace


@helper
def id_partials(q, qd, qdd, dq, dqd):
    """Stand-in for the generated kernel: ``dtau/dq`` into ``dq`` and ``dtau/dqd`` into ``dqd`` (both (N, N));
    the unit model's torques ``tau = qdd`` depend on neither."""
    for i in range(N):
        for j in range(N):
            dq[i, j] = 0.0
            dqd[i, j] = 0.0


# -- end of template --


@helper
def mass_matrix_into(q, M, hw):
    """The whole of ``M(q)`` into ``M`` (``bias_1`` writes its lower triangle, and ``h`` into ``hw``)."""
    bias_1(q, q, M, hw, None)
    for i in range(N):
        for j in range(i):
            M[j, i] = M[i, j]


@helper
def fd_partials(q, qd, tau, dq, dqd, Minv, L, col):
    """``dqdd/dq``, ``dqdd/dqd`` (into ``dq``, ``dqd``) and ``M^-1`` (module doc); ``L`` (N, N) and ``col`` (N,)
    are work arrays. NaN everywhere if ``M`` is not positive definite."""
    bias_1(q, qd, L, col, None)
    if not cholesky_inplace(L, N):
        for i in range(N):
            for j in range(N):
                dq[i, j] = np.nan
                dqd[i, j] = np.nan
                Minv[i, j] = np.nan
        return
    for i in range(N):
        col[i] = tau[i] - col[i]
    cholesky_solve_inplace(L, col, N)  # qdd
    id_partials(q, qd, col, dq, dqd)
    for k in range(N):
        for i in range(N):
            col[i] = -dq[i, k]
        cholesky_solve_inplace(L, col, N)
        for i in range(N):
            dq[i, k] = col[i]
        for i in range(N):
            col[i] = -dqd[i, k]
        cholesky_solve_inplace(L, col, N)
        for i in range(N):
            dqd[i, k] = col[i]
        for i in range(N):
            col[i] = 1.0 if i == k else 0.0
        cholesky_solve_inplace(L, col, N)
        for i in range(N):
            Minv[i, k] = col[i]


_ONE = "void(float64[::1], float64[::1], float64[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])"
_MANY = "void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, :, ::1], float64[:, :, ::1], " \
    "float64[:, :, ::1])"  # fmt: skip


@kernel(_ONE)
def inverse_dynamics_derivatives_1(q, qd, qdd, dq, dqd, M):
    """``dtau/dq``, ``dtau/dqd`` and ``M = dtau/dqdd`` of ``tau = M(q) qdd + c(q, qd) + g(q)`` (ch 8, eq 8.1)."""
    id_partials(q, qd, qdd, dq, dqd)
    mass_matrix_into(q, M, np.empty(N))


@kernel(_MANY)
def inverse_dynamics_derivatives_b(q, qd, qdd, dq, dqd, M):
    hw = np.empty(N)
    for b in range(q.shape[0]):
        id_partials(q[b], qd[b], qdd[b], dq[b], dqd[b])
        mass_matrix_into(q[b], M[b], hw)


@kernel(_ONE)
def forward_dynamics_derivatives_1(q, qd, tau, dq, dqd, Minv):
    """``dqdd/dq``, ``dqdd/dqd`` and ``M^-1 = dqdd/dtau`` of ``qdd = M(q)^-1 (tau - h(q, qd))`` (ch 8.3.3)."""
    fd_partials(q, qd, tau, dq, dqd, Minv, np.empty((N, N)), np.empty(N))


@kernel(_MANY)
def forward_dynamics_derivatives_b(q, qd, tau, dq, dqd, Minv):
    L = np.empty((N, N))
    col = np.empty(N)
    for b in range(q.shape[0]):
        fd_partials(q[b], qd[b], tau[b], dq[b], dqd[b], Minv[b], L, col)
