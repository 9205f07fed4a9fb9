"""Chapters 4 and 5 of *Modern Robotics*: product-of-exponentials forward
kinematics, space and body Jacobians, statics, singularities, manipulability.

All functions take numeric or symbolic joint values: ``fkin_space(M, Slist,
sympy.symbols("q1:7"))`` is the closed-form ``T(theta)``. Screw-axis lists are
``6 x n`` with one axis per column, as in the Modern Robotics library.
"""

from __future__ import annotations

import numpy as np

from ._backend import NUMPY, backend_of
from .rigid_motions import adjoint, checked_transform, matrix_exp6, vec_to_se3

__all__ = [
    "TWIST_ROWS",
    "coordinate_jacobian",
    "fkin_body",
    "fkin_space",
    "is_singular",
    "jacobian_body",
    "jacobian_rank",
    "jacobian_space",
    "joint_torques",
    "manipulability",
]

#: Named subspaces of a twist ``(omega, v)`` for :func:`jacobian_rank` and :func:`manipulability`.
TWIST_ROWS = {"angular": (0, 1, 2), "linear": (3, 4, 5), "full": (0, 1, 2, 3, 4, 5)}


def _chain(xp, M, Xlist, thetalist, xname):
    M = checked_transform(xp, M, "M")
    X = xp.mat(Xlist, (6, None), xname)
    n = X.shape[1]
    theta = xp.mat(thetalist, (n,), "thetalist")
    return M, X, theta, n


def _exp(xp, X, theta, i):
    return matrix_exp6(vec_to_se3(xp.col(X, i) * theta[i]))


def fkin_space(M, Slist, thetalist):
    """Space-frame PoE forward kinematics ``T = e^{[S1]th1} ... e^{[Sn]thn} M`` (ch 4, eq 4.14)."""
    xp = backend_of(M, Slist, thetalist)
    M, S, theta, n = _chain(xp, M, Slist, thetalist, "Slist")
    T = M
    for i in reversed(range(n)):
        T = xp.mm(_exp(xp, S, theta, i), T)
    return T


def fkin_body(M, Blist, thetalist):
    """Body-frame PoE forward kinematics ``T = M e^{[B1]th1} ... e^{[Bn]thn}`` (ch 4, eq 4.16)."""
    xp = backend_of(M, Blist, thetalist)
    M, B, theta, n = _chain(xp, M, Blist, thetalist, "Blist")
    T = M
    for i in range(n):
        T = xp.mm(T, _exp(xp, B, theta, i))
    return T


def jacobian_space(Slist, thetalist):
    """Space Jacobian, columns ``J_si = Ad_{e^{[S1]th1} ... e^{[S(i-1)]th(i-1)}}(S_i)`` (ch 5, eq 5.11)."""
    xp = backend_of(Slist, thetalist)
    _, S, theta, n = _chain(xp, np.eye(4), Slist, thetalist, "Slist")
    T = xp.eye(4)
    cols = [xp.col(S, 0)]
    for i in range(1, n):
        T = xp.mm(T, _exp(xp, S, theta, i - 1))
        cols.append(xp.mm(adjoint(T), xp.col(S, i)))
    return _columns(xp, cols)


def jacobian_body(Blist, thetalist):
    """Body Jacobian, columns ``J_bi = Ad_{e^{-[Bn]thn} ... e^{-[B(i+1)]th(i+1)}}(B_i)`` (ch 5, eq 5.18)."""
    xp = backend_of(Blist, thetalist)
    _, B, theta, n = _chain(xp, np.eye(4), Blist, thetalist, "Blist")
    T = xp.eye(4)
    cols = [xp.col(B, n - 1)]
    for i in reversed(range(n - 1)):
        T = xp.mm(T, matrix_exp6(vec_to_se3(xp.col(B, i + 1) * -theta[i + 1])))
        cols.append(xp.mm(adjoint(T), xp.col(B, i)))
    return _columns(xp, cols[::-1])


def _columns(xp, cols):
    return xp.hstack(*cols) if xp.symbolic else np.column_stack(cols)


def coordinate_jacobian(f, theta):
    """The Jacobian ``J = df/dtheta`` of forward kinematics in coordinates ``x = f(theta)``, ``x_dot = J theta_dot`` (ch 5, eq 5.1).

    ``f`` is a SymPy (or SymEngine) column of expressions in the symbols ``theta``.
    """
    xp = backend_of(f, theta)
    if not xp.symbolic:
        raise ValueError("coordinate_jacobian differentiates symbolic expressions: f and theta must be SymPy objects")
    f = xp.mat(f, (None,), "f")
    th = xp.mat(theta, (None,), "theta")
    return f.jacobian(th)


def joint_torques(J, F):
    """Statics: the joint torques ``tau = J^T F`` that resist the wrench ``F`` in the Jacobian's frame (ch 5, eq 5.26)."""
    xp = backend_of(J, F)
    J = xp.mat(J, (6, None), "J")
    F = xp.mat(F, (6,), "F")
    return xp.mm(xp.T(J), F)


def _rows(J, rows):
    J = NUMPY.mat(J, (None, None), "J")
    idx = TWIST_ROWS[rows] if isinstance(rows, str) and rows in TWIST_ROWS else rows
    try:
        return J[list(idx), :]
    except (TypeError, IndexError) as exc:
        raise ValueError(
            f"rows must be one of {sorted(TWIST_ROWS)} or a list of row indices of J; got {rows!r}"
        ) from exc


def jacobian_rank(J, rows="full", tol: float = 1e-6) -> int:
    """The rank of ``J`` restricted to the rows of a twist subspace (``"full"``, ``"angular"``, ``"linear"`` or indices).

    Singular values below ``tol`` times the largest count as zero (ch 5.3).
    """
    s = np.linalg.svd(_rows(J, rows), compute_uv=False)
    return int(np.sum(s > tol * max(s[0], 1e-300))) if s.size else 0


def is_singular(J, rows="full", tol: float = 1e-6) -> bool:
    """True when the rank of ``J`` (on the chosen subspace) is below its maximum, ``min(rows, joints)`` (ch 5.3).

    For the end-effector's linear velocity use the body Jacobian with ``rows="linear"``.
    """
    Jr = _rows(J, rows)
    return jacobian_rank(Jr, list(range(Jr.shape[0])), tol) < min(Jr.shape)


def manipulability(J, rows="linear"):
    """The manipulability ellipsoid of ``A = J J^T`` on a twist subspace (ch 5.4).

    Returns a dict with ``axes`` (columns: unit principal directions), ``lengths``
    (``sqrt(lambda_i)``, longest first), ``mu1 = sqrt(lambda_max/lambda_min)``
    (isotropy, >= 1), ``mu2 = lambda_max/lambda_min`` (condition number) and
    ``mu3 = sqrt(det A)`` (volume). The force ellipsoid is the same with
    ``1/lengths``. ``mu1``/``mu2`` are ``inf`` at a singularity.
    """
    Jr = _rows(J, rows)
    lam, vecs = np.linalg.eigh(Jr @ Jr.T)
    order = np.argsort(lam)[::-1]
    lam = np.clip(lam[order], 0.0, None)
    vecs = vecs[:, order]
    tiny = lam[-1] <= 1e-14 * max(lam[0], 1e-300)
    return {
        "axes": vecs,
        "lengths": np.sqrt(lam),
        "mu1": np.inf if tiny else float(np.sqrt(lam[0] / lam[-1])),
        "mu2": np.inf if tiny else float(lam[0] / lam[-1]),
        "mu3": float(np.sqrt(np.prod(lam))),
    }
