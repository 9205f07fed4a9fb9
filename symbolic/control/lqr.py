"""The discrete linear-quadratic regulator."""

from __future__ import annotations

import numpy as np

__all__ = ["lqr"]


def _matrix(name, a, shape=None) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or not np.all(np.isfinite(a)) or (shape is not None and a.shape != shape):
        want = f" of shape {shape}" if shape is not None else ""
        raise ValueError(f"{name} must be a finite 2-D matrix{want}; got shape {a.shape}")
    return a


def lqr(A, B, Q, R):
    """The discrete LQR of ``x_{k+1} = A x_k + B u_k`` minimising ``sum x^T Q x + u^T R u``: ``(K, P)`` with the
    optimal feedback ``u = -K x``, ``K = (R + B^T P B)^-1 B^T P A``, and ``P`` the solution of the discrete
    algebraic Riccati equation ``P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q`` (scipy's
    ``solve_discrete_are``). ``A`` ``(m, m)``, ``B`` ``(m, k)``, ``Q`` ``(m, m)`` positive semi-definite, ``R``
    ``(k, k)`` positive definite; e.g. ``A, B = model.step_derivatives(q0, 0, tau0, dt)`` about an equilibrium."""
    from scipy.linalg import solve_discrete_are

    A = _matrix("A", A)
    m = A.shape[0]
    if A.shape != (m, m):
        raise ValueError(f"A must be square; got shape {A.shape}")
    B = _matrix("B", B)
    if B.shape[0] != m:
        raise ValueError(f"B must have {m} rows, as A; got shape {B.shape}")
    Q = _matrix("Q", Q, (m, m))
    R = _matrix("R", R, (B.shape[1],) * 2)
    if np.linalg.eigvalsh(0.5 * (R + R.T)).min() <= 0:
        raise ValueError("R must be positive definite")
    if np.linalg.eigvalsh(0.5 * (Q + Q.T)).min() < -1e-12 * max(1.0, np.abs(Q).max()):
        raise ValueError("Q must be positive semi-definite")
    try:
        P = solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise ValueError(f"no stabilising LQR for this (A, B, Q, R): is (A, B) stabilisable? ({e})") from e
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P
