"""Chapter 6 of *Modern Robotics*: inverse kinematics.

- Analytic: the law of cosines and the planar 2R / 3R arms (both elbow branches).
- Newton-Raphson root finding and ``ikin_body`` / ``ikin_space`` exactly as the
  sheet and the Modern Robotics library state them, returning ``(theta, success)``.
- :func:`ikin`: a robust solver (damped least squares with adaptive damping,
  random restarts, angle wrapping, joint limits) for real use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._backend import NUMPY, backend_of
from .checks import check_count, check_number
from .kinematics import fkin_body, fkin_space, jacobian_body, jacobian_space
from .rigid_motions import adjoint, checked_transform, matrix_log6, se3_to_vec, trans_inv

__all__ = [
    "IKResult",
    "generalized_inverse",
    "ik_planar_2r",
    "ik_planar_3r",
    "ikin",
    "ikin_body",
    "ikin_space",
    "law_of_cosines",
    "left_inverse",
    "newton_raphson",
    "right_inverse",
    "wrap_angles",
]


def law_of_cosines(a, b, c):
    """The interior angle ``gamma`` opposite side ``c``: ``c^2 = a^2 + b^2 - 2ab cos(gamma)`` (ch 6.1)."""
    xp = backend_of(a, b, c)
    a, b, c = (xp.scalar(v, n) for v, n in ((a, "a"), (b, "b"), (c, "c")))
    if xp.symbolic:
        return xp.lib.acos((a**2 + b**2 - c**2) / (2 * a * b))
    if min(a, b) <= 0 or c < 0:
        raise ValueError(f"side lengths must be positive; got a={a}, b={b}, c={c}")
    cos_g = (a * a + b * b - c * c) / (2 * a * b)
    if abs(cos_g) > 1 + 1e-12:
        raise ValueError(f"no triangle has sides a={a}, b={b}, c={c}")
    return math.acos(min(1.0, max(-1.0, cos_g)))


def ik_planar_2r(x, y, L1, L2):
    """All joint solutions ``(theta1, theta2)`` placing a planar 2R tip at ``(x, y)`` (ch 6.1, Figure 6.1).

    Returns an array of shape ``(k, 2)``: ``k = 2`` (righty and lefty elbow) inside
    the workspace annulus ``|L1 - L2| <= r <= L1 + L2``, ``k = 1`` on its boundary,
    ``k = 0`` for an unreachable target.
    """
    x, y, L1, L2 = (NUMPY.scalar(v, n) for v, n in ((x, "x"), (y, "y"), (L1, "L1"), (L2, "L2")))
    if L1 <= 0 or L2 <= 0:
        raise ValueError(f"link lengths must be positive; got L1={L1}, L2={L2}")
    r = math.hypot(x, y)
    if r > L1 + L2 + 1e-12 or r < abs(L1 - L2) - 1e-12 or r == 0.0:
        return np.zeros((0, 2))
    r = min(max(r, abs(L1 - L2)), L1 + L2)
    beta = law_of_cosines(L1, L2, r)  # interior angle at the elbow
    alpha = law_of_cosines(L1, r, L2)  # angle between link 1 and the line to the target
    gamma = math.atan2(y, x)
    sols = [(gamma - alpha, math.pi - beta), (gamma + alpha, beta - math.pi)]
    if abs(sols[0][1] - sols[1][1]) < 1e-12:
        sols = sols[:1]
    return wrap_angles(np.array(sols))


def ik_planar_3r(x, y, phi, L1, L2, L3):
    """Planar 3R solutions for tip ``(x, y)`` and orientation ``phi = theta1 + theta2 + theta3`` (ch 6.1).

    The wrist point ``(x - L3 cos phi, y - L3 sin phi)`` is solved as a 2R arm.
    """
    phi = NUMPY.scalar(phi, "phi")
    L3 = NUMPY.scalar(L3, "L3")
    two = ik_planar_2r(x - L3 * math.cos(phi), y - L3 * math.sin(phi), L1, L2)
    return wrap_angles(np.column_stack([two, phi - two.sum(axis=1)])) if len(two) else np.zeros((0, 3))


def wrap_angles(theta):
    """Wrap angles into ``(-pi, pi]``."""
    t = np.asarray(theta, dtype=float)
    w = np.mod(t + math.pi, 2 * math.pi) - math.pi
    return np.where(w == -math.pi, math.pi, w)


# --------------------------------------------------------------------------- generalized inverses
def right_inverse(J):
    """``J^+ = J^T (J J^T)^{-1}`` for a wide ``J`` (n > m) of full row rank (ch 6.2)."""
    J = NUMPY.mat(J, (None, None), "J")
    return J.T @ np.linalg.inv(J @ J.T)


def left_inverse(J):
    """``J^+ = (J^T J)^{-1} J^T`` for a tall ``J`` (n < m) of full column rank (ch 6.2)."""
    J = NUMPY.mat(J, (None, None), "J")
    return np.linalg.inv(J.T @ J) @ J.T


def generalized_inverse(J, rcond: float = 1e-12):
    """``J^{-1}``, the right or the left inverse of the sheet, by the shape of ``J`` (ch 6.2).

    At or near a singularity (condition number above ``1/rcond``) those formulas
    do not exist; the Moore-Penrose pseudoinverse, their limit, is returned instead.
    """
    J = NUMPY.mat(J, (None, None), "J")
    m, n = J.shape
    s = np.linalg.svd(J, compute_uv=False)
    if s.size == 0 or s[-1] <= rcond * s[0] or min(m, n) > len(s):
        return np.linalg.pinv(J)
    if m == n:
        return np.linalg.inv(J)
    return right_inverse(J) if n > m else left_inverse(J)


# --------------------------------------------------------------------------- Newton-Raphson
def newton_raphson(f, jacobian, x_desired, theta0, tol: float = 1e-9, max_iterations: int = 50):
    """Solve ``x_desired = f(theta)`` by ``theta <- theta + J(theta)^{-1} (x_desired - f(theta))`` (ch 6.2, eq 6.7).

    ``f`` and ``jacobian`` are callables of ``theta``; non-square Jacobians use
    :func:`generalized_inverse`. Returns ``(theta, success, iterations)``.
    """
    theta = NUMPY.mat(theta0, (None,), "theta0").copy()
    xd = NUMPY.mat(x_desired, (None,), "x_desired")
    tol, max_iterations = check_number("tol", tol), check_count("max_iterations", max_iterations, 0)
    for i in range(max_iterations + 1):
        e = xd - np.asarray(f(theta), dtype=float)
        if np.linalg.norm(e) < tol:
            return theta, True, i
        if i < max_iterations:
            theta = theta + generalized_inverse(np.atleast_2d(jacobian(theta))) @ e
    return theta, False, max_iterations


def _body_error(M, Slist, theta, T):
    """``V_b = log(T(theta)^{-1} X)`` as a twist, and ``T(theta)`` (ch 6.2)."""
    Tsb = fkin_space(M, Slist, theta)
    return se3_to_vec(matrix_log6(trans_inv(Tsb) @ T)), Tsb


def _ikin(M, Xlist, T, thetalist0, eomg, ev, max_iterations, frame):
    M = checked_transform(NUMPY, M, "M")
    T = checked_transform(NUMPY, T, "T")
    X = NUMPY.mat(Xlist, (6, None), "Blist" if frame == "body" else "Slist")
    theta = NUMPY.mat(thetalist0, (X.shape[1],), "thetalist0").copy()
    eomg, ev = check_number("eomg", eomg), check_number("ev", ev)
    max_iterations = check_count("max_iterations", max_iterations, 0)
    fk, jac = (fkin_body, jacobian_body) if frame == "body" else (fkin_space, jacobian_space)
    for i in range(max_iterations + 1):
        Tsb = fk(M, X, theta)
        V = se3_to_vec(matrix_log6(trans_inv(Tsb) @ T))
        if frame == "space":
            V = adjoint(Tsb) @ V  # V_s = Ad_Tsb V_b
        if np.linalg.norm(V[:3]) <= eomg and np.linalg.norm(V[3:]) <= ev:
            return theta, True
        if i < max_iterations:
            theta = theta + generalized_inverse(jac(X, theta)) @ V
    return theta, False


def ikin_body(Blist, M, T, thetalist0, eomg: float = 1e-3, ev: float = 1e-3, max_iterations: int = 20):
    """Newton-Raphson IK in the body frame, ``theta += J_b^{-1} V_b`` with ``[V_b] = log(T(theta)^{-1} X)`` (ch 6.2, eq 6.8).

    Like the library's ``IKinBody``: returns ``(theta, success)``.
    """
    return _ikin(M, Blist, T, thetalist0, eomg, ev, max_iterations, "body")


def ikin_space(Slist, M, T, thetalist0, eomg: float = 1e-3, ev: float = 1e-3, max_iterations: int = 20):
    """Newton-Raphson IK in the space frame, ``theta += J_s^{-1} V_s``, ``V_s = Ad_{T_sb} V_b`` (ch 6.2).

    Like the library's ``IKinSpace``: returns ``(theta, success)``.
    """
    return _ikin(M, Slist, T, thetalist0, eomg, ev, max_iterations, "space")


# --------------------------------------------------------------------------- robust IK
@dataclass
class IKResult:
    """The outcome of :func:`ikin`."""

    theta: np.ndarray
    success: bool
    iterations: int  # total over all attempts
    restarts: int
    error_omega: float  # |omega_b| of the final error twist
    error_v: float  # |v_b|

    def __iter__(self):  # allows ``theta, success = ikin(...)`` like the library
        return iter((self.theta, self.success))


def ikin(
    Slist,
    M,
    T,
    theta0=None,
    *,
    eomg: float = 1e-7,
    ev: float = 1e-7,
    max_iterations: int = 60,
    restarts: int = 30,
    damping: float = 1e-4,
    joint_limits=None,
    seed=None,
) -> IKResult:
    """Robust numerical IK: damped Newton-Raphson (Levenberg-Marquardt) on the body error twist (ch 6.2).

    Each step solves ``(J_b^T J_b + lambda I) dtheta = J_b^T V_b``; a step that does
    not reduce ``|V_b|`` is rejected and ``lambda`` raised, an accepted one lowers
    it, so the solver is Newton-Raphson near a solution and gradient descent near
    singularities. Angles are wrapped into ``(-pi, pi]`` (revolute joints) or
    clipped to ``joint_limits`` (an ``(n, 2)`` array of ``[low, high]``). When an
    attempt stalls it restarts from a uniformly random configuration (seeded).
    ``theta0=None`` starts from a random configuration too.
    """
    M = checked_transform(NUMPY, M, "M")
    T = checked_transform(NUMPY, T, "T")
    S = NUMPY.mat(Slist, (6, None), "Slist")
    n = S.shape[1]
    eomg, ev = check_number("eomg", eomg, positive=True), check_number("ev", ev, positive=True)
    max_iterations, restarts = check_count("max_iterations", max_iterations), check_count("restarts", restarts, 0)
    damping = check_number("damping", damping, positive=True)
    rng = np.random.default_rng(seed)
    if joint_limits is None:
        lo, hi = np.full(n, -math.pi), np.full(n, math.pi)
    else:
        lim = NUMPY.mat(joint_limits, (n, 2), "joint_limits")
        lo, hi = lim[:, 0], lim[:, 1]
        if np.any(lo >= hi):
            raise ValueError("joint_limits rows must be [low, high] with low < high")
    revolute = np.linalg.norm(S[:3], axis=0) > 0.5
    wrap = revolute & (hi - lo >= 2 * math.pi - 1e-9)

    def legal(theta):
        theta = np.where(wrap, wrap_angles(theta), theta)
        return np.clip(theta, lo, hi)

    def sample():
        return rng.uniform(lo, hi)

    theta = sample() if theta0 is None else legal(NUMPY.mat(theta0, (n,), "theta0"))
    total = 0
    best = None
    for attempt in range(restarts + 1):
        if attempt:
            theta = sample()
        V, Tsb = _body_error(M, S, theta, T)
        err = float(np.linalg.norm(V))
        lam = damping
        for _ in range(max_iterations):
            if np.linalg.norm(V[:3]) <= eomg and np.linalg.norm(V[3:]) <= ev:
                break
            total += 1
            Jb = adjoint(trans_inv(Tsb)) @ jacobian_space(S, theta)
            JtJ = Jb.T @ Jb
            g = Jb.T @ V
            while True:
                step = np.linalg.solve(JtJ + lam * np.eye(n), g)
                cand = legal(theta + step)
                Vc, Tc = _body_error(M, S, cand, T)
                ec = float(np.linalg.norm(Vc))
                if ec < err:
                    theta, V, Tsb, err = cand, Vc, Tc, ec
                    lam = max(lam / 3.0, 1e-12)
                    break
                lam *= 8.0
                if lam > 1e6:
                    break
            if lam > 1e6:
                break  # stalled: a local minimum or a joint limit
        wo, wv = float(np.linalg.norm(V[:3])), float(np.linalg.norm(V[3:]))
        if best is None or err < best[1]:
            best = (theta.copy(), err, wo, wv)
        if wo <= eomg and wv <= ev:
            return IKResult(theta, True, total, attempt, wo, wv)
    theta, _, wo, wv = best
    return IKResult(theta, False, total, restarts, wo, wv)
