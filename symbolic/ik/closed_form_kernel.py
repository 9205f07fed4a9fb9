"""Compiled closed-form inverse kinematics of the UR family (three parallel axes): every branch of a pose in
one numba kernel.

The equations are derived in notebook 06 (SymPy checks each one on the UR5's forward kinematics) and stated in
:func:`~mr_gym.symbolic.ik.closed_form.analytic_ik`; here they are evaluated on the arm's geometry (directions
and points of its screw axes, found once by :func:`~mr_gym.symbolic.ik.closed_form.ur_family_parameters`):

1. the shoulder, ``a cos(theta_1) + b sin(theta_1) = w``: ``theta_1 = atan2(b, a) +- acos(w / rho)``;
2. the wrist, ``cos(theta_5) = +-u(theta_1) . z_6``;
3. ``theta_6`` by Paden-Kahan subproblem 1 (the angle about axis 6 taking one direction to another);
4. the planar 3R arm left: the law of cosines for the elbow ``theta_3``, subproblem 1 for ``theta_2``,
   ``theta_4 = theta_234 - theta_2 - theta_3``.

Every candidate is checked by the product-of-exponentials forward kinematics (ch 4, eq 4.14) before it is
kept, and repeated branches (at a singularity) are kept once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..jit.angles import wrap_angle_closed
from ..jit.lie import defects_one, exp6_into, mul4, poe_fk_jacobian

__all__ = [
    "BEYOND_THE_LINKS",
    "ELBOW",
    "FAR_FROM_AXIS_1",
    "GEOMETRY_ROWS",
    "SHOULDER",
    "WRIST",
    "ur_closed_form",
    "ur_closed_form_checked",
]  # fmt: skip

#: ``flags`` of :func:`ur_closed_form`: the singularities met and why branches had no solution
SHOULDER, ELBOW, WRIST, FAR_FROM_AXIS_1, BEYOND_THE_LINKS = range(5)
#: the rows of the ``geometry`` (11, 3) argument: axis 1's direction and a point on it, the direction u of
#: axes 2-4, points on axes 2 and 4, the directions of axes 5 and 6, the point where axes 5 and 6 meet (at
#: home), the links of the planar arm (axis 2 to 3, 3 to 4, normal to u) and a reference direction normal to u
GEOMETRY_ROWS = ("w1", "q1", "u0", "q2", "q4", "w5", "w6", "p56", "A2", "B2", "ref")
_W1, _Q1, _U0, _Q2, _Q4, _W5, _W6, _P56, _A2, _B2, _REF = range(11)
SINGULAR_TOL = 1e-7  # |sin| below it: a singular branch pair, kept once
FK_TOL = 1e-8  # a candidate off the pose by more (largest entry of T) is a root of one equation only


@njit(cache=True, nogil=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _cross(a, b, out):
    out[0], out[1], out[2] = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@njit(cache=True, nogil=True)
def _rotate(axis, angle, x, out):
    """``out = Rot(axis, angle) x`` by Rodrigues' formula (ch 3, eq 3.51): ``x c + (w x x) s + w (w.x)(1-c)``."""
    c, s = math.cos(angle), math.sin(angle)
    k = _dot(axis, x) * (1.0 - c)
    w0, w1, w2 = axis[0] * s, axis[1] * s, axis[2] * s
    x0, x1, x2 = x[0], x[1], x[2]
    out[0] = x0 * c + (w1 * x2 - w2 * x1) + axis[0] * k
    out[1] = x1 * c + (w2 * x0 - w0 * x2) + axis[1] * k
    out[2] = x2 * c + (w0 * x1 - w1 * x0) + axis[2] * k


@njit(cache=True, nogil=True)
def _signed_angle(a, b, axis):
    """The angle about the unit ``axis`` taking ``a``'s direction to ``b``'s, both projected onto the plane
    normal to it: Paden-Kahan subproblem 1 (ch 6)."""
    da, db = _dot(a, axis), _dot(b, axis)
    a0, a1, a2 = a[0] - da * axis[0], a[1] - da * axis[1], a[2] - da * axis[2]
    b0, b1, b2 = b[0] - db * axis[0], b[1] - db * axis[1], b[2] - db * axis[2]
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    return math.atan2(axis[0] * c0 + axis[1] * c1 + axis[2] * c2, a0 * b0 + a1 * b1 + a2 * b2)


@njit(cache=True, nogil=True)
def _mat_vec(R, x, out, transpose):
    for i in range(3):
        if transpose:
            out[i] = R[0, i] * x[0] + R[1, i] * x[1] + R[2, i] * x[2]
        else:
            out[i] = R[i, 0] * x[0] + R[i, 1] * x[1] + R[i, 2] * x[2]


@njit(cache=True, nogil=True)
def ur_closed_form(S, M, Minv, geometry, w, s6, la, lb, phi_home, T, tol, solutions, flags):
    """Every solution of pose ``T`` into ``solutions`` (8, 6); returns how many. ``flags`` (5,) gets the
    singularities met (:data:`SHOULDER`, :data:`ELBOW`, :data:`WRIST`) and why branches failed
    (:data:`FAR_FROM_AXIS_1`: the wrist point too near axis 1; :data:`BEYOND_THE_LINKS`: beyond the reach
    of the planar arm). ``w`` is the offset of the wrist point from axis 1 along u, ``s6`` the sign of
    ``w6 . u``, ``la``/``lb`` the planar links, ``phi_home`` their angle at home."""
    g = geometry
    flags[:] = False
    P, MRt, tmp, v = np.empty(3), np.empty((3, 3)), np.empty(3), np.empty(3)
    for i in range(3):  # MRt = R M_R^T
        for j in range(3):
            MRt[i, j] = T[i, 0] * M[j, 0] + T[i, 1] * M[j, 1] + T[i, 2] * M[j, 2]
    for i in range(3):
        tmp[i] = M[i, 3] - g[_P56, i]
    _mat_vec(MRt, tmp, v, False)
    for i in range(3):  # the wrist point (where axes 5 and 6 meet) of this pose
        P[i] = T[i, 3] - v[i] - g[_Q1, i]
    n1 = np.empty(3)
    _cross(g[_W1], g[_U0], n1)
    a, b = _dot(g[_U0], P), _dot(n1, P)
    rho = math.hypot(a, b)
    if rho < abs(w) - tol:
        flags[FAR_FROM_AXIS_1] = True
        return 0
    delta = math.acos(min(1.0, abs(w) / rho)) if rho > 0.0 else 0.0
    base = math.atan2(b, a) + (0.0 if w >= 0.0 else math.pi)
    shoulder = delta < SINGULAR_TOL
    flags[SHOULDER] = shoulder
    z6 = np.empty(3)
    _mat_vec(MRt, g[_W6], z6, False)
    u, c6, e, d, Bt, link = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    E, F, G, X = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    Tk, Js, work = np.empty((4, 4)), np.empty((6, 6)), np.empty((3, 4, 4))
    theta = np.empty(6)
    count = 0
    for i1 in range(1 if shoulder else 2):
        t1 = base + delta if i1 == 0 else base - delta
        _rotate(g[_W1], t1, g[_U0], u)
        t5 = math.acos(min(1.0, max(-1.0, s6 * _dot(u, z6))))
        wrist = abs(math.sin(t5)) < SINGULAR_TOL
        flags[WRIST] |= wrist
        # c6 = u0 seen from the tool: (Rot(w1, t1)^T R M_R^T)^T u0 = MRt^T Rot(w1, t1) u0 = MRt^T u
        _mat_vec(MRt, u, c6, True)
        for i5 in range(1 if wrist else 2):
            th5 = t5 if i5 == 0 else -t5
            _rotate(g[_W5], -th5, g[_U0], e)
            th6 = 0.0 if wrist else -_signed_angle(e, c6, g[_W6])
            # E = e^{-[S1] t1} T M^{-1} e^{-[S6] th6} e^{-[S5] th5}: joints 2-4's motion alone
            exp6_into(S, 0, -t1, F)
            mul4(F, T, G)
            mul4(G, Minv, X)
            exp6_into(S, 5, -th6, F)
            mul4(X, F, G)
            exp6_into(S, 4, -th5, F)
            mul4(G, F, E)
            _mat_vec(E, g[_REF], tmp, False)
            t234 = _signed_angle(g[_REF], tmp, g[_U0])
            _mat_vec(E, g[_Q4], d, False)
            for i in range(3):
                d[i] += E[i, 3] - g[_Q2, i]
            du = _dot(d, g[_U0])
            for i in range(3):
                d[i] -= du * g[_U0, i]
            cg = (_dot(d, d) - la * la - lb * lb) / (2.0 * la * lb)
            if abs(cg) > 1.0 + 1e-9:
                flags[BEYOND_THE_LINKS] = True
                continue
            gamma = math.acos(min(1.0, max(-1.0, cg)))
            elbow = abs(math.sin(gamma)) < SINGULAR_TOL
            flags[ELBOW] |= elbow
            for i3 in range(1 if elbow else 2):
                gm = gamma if i3 == 0 else -gamma
                th3 = gm - phi_home
                _rotate(g[_U0], th3, g[_B2], Bt)
                for i in range(3):
                    link[i] = g[_A2, i] + Bt[i]
                th2 = _signed_angle(link, d, g[_U0])
                theta[0], theta[1], theta[2] = wrap_angle_closed(t1), wrap_angle_closed(th2), wrap_angle_closed(th3)
                theta[3], theta[4], theta[5] = (
                    wrap_angle_closed(t234 - th2 - th3),
                    wrap_angle_closed(th5),
                    wrap_angle_closed(th6),
                )
                poe_fk_jacobian(S, M, theta, Tk, Js, work)
                off = 0.0
                for r in range(3):
                    for s in range(4):
                        off = max(off, abs(Tk[r, s] - T[r, s]))
                if off > FK_TOL:
                    continue  # a root of one equation that the pose as a whole does not satisfy
                new = True
                for k in range(count):
                    same = True
                    for j in range(6):
                        same = same and abs(wrap_angle_closed(theta[j] - solutions[k, j])) < 1e-9
                    new = new and not same
                if new:
                    solutions[count] = theta
                    count += 1
    return count


@njit(cache=True, nogil=True)
def ur_closed_form_checked(S, M, Minv, geometry, w, s6, la, lb, phi_home, T, tol, transform_tol, defects, solutions,
                           flags):  # fmt: skip
    """:func:`ur_closed_form` of a pose from the user, checked first: -1 (nothing solved; ``defects`` says
    why) unless ``T`` is a transform within ``transform_tol`` already on SO(3) (the caller checks and projects)."""
    if not defects_one(T, defects, transform_tol):
        return -1
    return ur_closed_form(S, M, Minv, geometry, w, s6, la, lb, phi_home, T, tol, solutions, flags)
