"""The NumPy reference of the compiled inverse kinematics (:mod:`~mr_gym.symbolic.ik.lm_kernel`).

:func:`ikin_numpy` is the robust solver of :func:`~mr_gym.symbolic.ik.robust.ikin` written as a NumPy loop
(``ikin(..., compiled=False)``): damped Newton-Raphson (Levenberg-Marquardt) on the body error twist
``[V_b] = log(T_sb(theta)^{-1} T_sd)`` (ch 6.2), each step ``(J_b^T J_b + lambda I) dtheta = J_b^T V_b`` with
``J_b = Ad_{T_bs} J_s`` (ch 5, eq 5.22). It is kept on purpose beside the kernel: the tests compare the two
iteration for iteration. The damping schedule and the stall rules below are the kernel's too.
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics import fkin_space, jacobian_space
from ..rigid_motions import adjoint, matrix_log6, se3_to_vec, trans_inv
from .textbook import wrap_angles

__all__ = [
    "LAMBDA_DOWN", "LAMBDA_MIN", "LAMBDA_STALL", "LAMBDA_UP", "STAGNATION_ERROR", "STAGNATION_RATIO",
    "STAGNATION_WINDOW", "ikin_numpy", "legal_angles",
]  # fmt: skip

#: the damping schedule: an accepted step divides lambda by LAMBDA_DOWN (not below LAMBDA_MIN), a rejected one
#: multiplies it by LAMBDA_UP; past LAMBDA_STALL the attempt has stalled
LAMBDA_DOWN, LAMBDA_UP, LAMBDA_MIN, LAMBDA_STALL = 3.0, 8.0, 1e-12, 1e6
#: an attempt has stalled too when its error |V_b|, still above STAGNATION_ERROR, has not fallen below
#: STAGNATION_RATIO of what it was STAGNATION_WINDOW iterations before (crawling along a joint limit or
#: into a local minimum: a restart is cheaper)
STAGNATION_WINDOW, STAGNATION_RATIO, STAGNATION_ERROR = 4, 0.5, 1e-3


def _body_error(M, Slist, theta, T):
    """``V_b = log(T(theta)^{-1} X)`` as a twist, and ``T(theta)`` (ch 6.2)."""
    Tsb = fkin_space(M, Slist, theta)
    return se3_to_vec(matrix_log6(trans_inv(Tsb) @ T)), Tsb


def legal_angles(theta, lo, hi, wrap):
    """``theta`` with the wrapping joints wrapped into ``(-pi, pi]`` (:func:`wrap_angles`), then clipped to
    ``[lo, hi]``."""
    theta = np.where(wrap, wrap_angles(theta), theta)
    return np.clip(theta, lo, hi)


def ikin_numpy(S, M, eomg, ev, max_iterations, damping, lo, hi, wrap, T, theta, restarts, rng):
    """One pose by the NumPy reference loop, from the legal first guess ``theta``, each of up to ``restarts``
    restarts from ``rng.uniform(lo, hi)``; returns ``(theta, success, iterations, restarts, |omega_b|, |v_b|)``."""
    n = S.shape[1]
    total = 0
    best = None
    for attempt in range(restarts + 1):
        if attempt:
            theta = rng.uniform(lo, hi)
        V, Tsb = _body_error(M, S, theta, T)
        err = float(np.linalg.norm(V))
        lam = damping
        history = [math.inf] * STAGNATION_WINDOW
        for it in range(max_iterations):
            if np.linalg.norm(V[:3]) <= eomg and np.linalg.norm(V[3:]) <= ev:
                break
            k = it % STAGNATION_WINDOW
            if err > STAGNATION_ERROR and err > STAGNATION_RATIO * history[k]:
                break  # stalled: no real progress for a while
            history[k] = err
            total += 1
            Jb = adjoint(trans_inv(Tsb)) @ jacobian_space(S, theta)
            JtJ = Jb.T @ Jb
            g = Jb.T @ V
            while True:
                K = JtJ + lam * np.eye(n)
                step = np.linalg.solve(K, g)
                fixed = ~wrap & (((theta <= lo) & (step < 0)) | ((theta >= hi) & (step > 0)))
                if fixed.any():  # joints pushed past a limit stay there; the step is solved for the others
                    K[fixed, :] = 0.0
                    K[:, fixed] = 0.0
                    K[fixed, fixed] = 1.0
                    step = np.linalg.solve(K, np.where(fixed, 0.0, g))
                cand = legal_angles(theta + step, lo, hi, wrap)
                Vc, Tc = _body_error(M, S, cand, T)
                ec = float(np.linalg.norm(Vc))
                if ec < err:
                    theta, V, Tsb, err = cand, Vc, Tc, ec
                    lam = max(lam / LAMBDA_DOWN, LAMBDA_MIN)
                    break
                lam *= LAMBDA_UP
                if lam > LAMBDA_STALL:
                    break
            if lam > LAMBDA_STALL:
                break  # stalled: a local minimum or a joint limit
        wo, wv = float(np.linalg.norm(V[:3])), float(np.linalg.norm(V[3:]))
        if best is None or err < best[1]:
            best = (theta.copy(), err, wo, wv)
        if wo <= eomg and wv <= ev:
            return theta, True, total, attempt, wo, wv
    theta, _, wo, wv = best
    return theta, False, total, restarts, wo, wv
