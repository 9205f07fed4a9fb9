"""Chapter 6 of *Modern Robotics*: inverse kinematics, as the book and the sheet state it.

- Analytic: the law of cosines and the planar 2R / 3R arms (both elbow branches).
- Newton-Raphson root finding, the generalized (right, left) inverses, and ``ikin_body`` / ``ikin_space``
  exactly as the Modern Robotics library states them, returning ``(theta, success)``.

The robust solver for real use is :func:`~mr_gym.symbolic.ik.robust.ikin`; the UR family's closed form is
:func:`~mr_gym.symbolic.ik.closed_form.analytic_ik`.
"""

from __future__ import annotations

import math

import numpy as np

from .._backend import NUMPY, backend_of
from ..checks import check_count, check_number
from ..kinematics import fkin_body, fkin_space, jacobian_body, jacobian_space
from ..rigid_motions import adjoint, checked_transform, matrix_log6, se3_to_vec, trans_inv

__all__ = [
    "generalized_inverse",
    "ik_planar_2r",
    "ik_planar_3r",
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
    """Angles (any shape) into ``(-pi, pi]``: a revolute joint's angle lives on the circle (ch 2.3.1). The
    NumPy form of the compiled kernels' :func:`~mr_gym.symbolic.jit.angles.wrap_angle_closed`."""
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
