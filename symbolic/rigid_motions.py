"""Chapter 3 of *Modern Robotics*: rigid-body motions, SO(3) and SE(3).

Each function implements one formula of the sheet and is named like the
Modern Robotics library's function, in snake_case (``MatrixExp6`` ->
:func:`matrix_exp6`). NumPy input gives NumPy output; SymPy (or SymEngine)
input gives the exact symbolic result — ``matrix_exp6`` of a symbolic twist is
the closed form of the sheet.

Where the library is fragile the numeric path is not: :func:`matrix_log3` and
:func:`matrix_log6` are exact at and near theta = pi about any axis and down to
theta = 1e-12 near the identity (the library's branch tests on trace(R) have no
tolerance and its ``arccos`` is not clamped).
"""

from __future__ import annotations

import math

import numpy as np

from ._backend import NUMPY, backend_of

__all__ = [
    "ROTATION_TOL",
    "ad",
    "adjoint",
    "axis_ang3",
    "axis_ang6",
    "distance_to_se3",
    "distance_to_so3",
    "matrix_exp3",
    "matrix_exp6",
    "matrix_log3",
    "matrix_log6",
    "near_zero",
    "normalize",
    "project_to_se3",
    "project_to_so3",
    "rot_inv",
    "rotate",
    "rp_to_trans",
    "screw_motion",
    "screw_to_axis",
    "se3_to_vec",
    "so3_to_vec",
    "solve_linear_ode",
    "test_if_se3",
    "test_if_so3",
    "trans_inv",
    "trans_to_rp",
    "transform_twist",
    "transform_wrench",
    "twist_from_trajectory",
    "vec_to_se3",
    "vec_to_so3",
]

#: How far (Frobenius norm of R^T R - I, as the library's ``DistanceToSO3``) a
#: numeric matrix may be from SO(3) before it is rejected: the library's own
#: ``TestIfSO3`` tolerance, so hand-typed rotations with 4 decimals pass.
ROTATION_TOL = 1e-3


# --------------------------------------------------------------------------- checks
def _rotation(xp, R, name="R"):
    R = xp.mat(R, (3, 3), name)
    if not xp.symbolic:
        d = distance_to_so3(R)
        if d > ROTATION_TOL:
            raise ValueError(f"{name} is not a rotation matrix: |R^T R - I| = {d:.3g} (det {np.linalg.det(R):.3g})")
    return R


def checked_transform(xp, T, name="T"):
    """``T`` as a 4x4 matrix of backend ``xp``; numeric input is checked to be a homogeneous transform (ch 3)."""
    T = xp.mat(T, (4, 4), name)
    if not xp.symbolic:
        if np.max(np.abs(T[3] - [0, 0, 0, 1])) > ROTATION_TOL:
            raise ValueError(f"{name} is not a homogeneous transform: its last row is {T[3].tolist()}")
        _rotation(xp, T[:3, :3], f"{name}[:3, :3]")
    return T


def near_zero(z, tol: float = 1e-6) -> bool:
    """True when ``|z| < tol`` (the library's ``NearZero``)."""
    return abs(z) < tol


def normalize(V):
    """``V / |V|`` (the library's ``Normalize``); a zero vector is an error."""
    xp = backend_of(V)
    V = xp.mat(V, (None,), "V")
    n = xp.norm(V)
    if xp.is_zero(n, 0.0):
        raise ValueError("V is the zero vector and has no direction")
    return V / n


# --------------------------------------------------------------------------- SO(3)
def vec_to_so3(omg):
    """The skew-symmetric matrix ``[omega]`` with ``[omega] x = omega x x`` (ch 3, eq 3.30)."""
    xp = backend_of(omg)
    w = xp.mat(omg, (3,), "omg")
    z = 0 * w[0]
    return xp.matrix([[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]])


def so3_to_vec(so3mat):
    """The vector ``omega`` of a skew-symmetric matrix ``[omega]`` (inverse of :func:`vec_to_so3`)."""
    xp = backend_of(so3mat)
    m = xp.mat(so3mat, (3, 3), "so3mat")
    if not xp.symbolic and np.max(np.abs(m + m.T)) > ROTATION_TOL * max(1.0, np.max(np.abs(m))):
        raise ValueError("so3mat is not skew-symmetric")
    return xp.vec([m[2, 1], m[0, 2], m[1, 0]])


def axis_ang3(expc3):
    """Split exponential coordinates ``omega*theta`` into ``(omega_hat, theta)`` (ch 3.2.3.3).

    Symbolic input that is a constant vector times one expression (``[0, 0, q1]``)
    gives that expression as theta, so joint variables come out unsquared.
    """
    xp = backend_of(expc3)
    v = xp.mat(expc3, (3,), "expc3")
    return _axis_and_distance(xp, v)


def _axis_and_distance(xp, v):
    """``(v / |v|, |v|)``; symbolically, factor ``v = axis * theta`` with a constant unit axis."""
    if not xp.symbolic:
        theta = xp.norm(v)
        return (v / theta if theta > 0 else v.copy()), theta
    entries = [e for e in v if e != 0]
    if not entries:
        return v, 0 * v[0]
    lead = entries[0]
    ratios = [e / lead for e in v]
    if all(getattr(r, "is_number", False) for r in ratios):
        scale = xp.sqrt(sum(r**2 for r in ratios))
        return xp.vec([r / scale for r in ratios]), lead * scale
    theta = xp.norm(v)
    return v / theta, theta


def matrix_exp3(so3mat):
    """Rodrigues' formula ``e^{[omega]theta} = I + sin(theta)[omega] + (1 - cos(theta))[omega]^2`` (ch 3, eq 3.51)."""
    xp = backend_of(so3mat)
    m = xp.mat(so3mat, (3, 3), "so3mat")
    omega, theta = _axis_and_distance(xp, so3_to_vec(m))
    return _rodrigues(xp, vec_to_so3(omega), theta)


def _rodrigues(xp, w, theta):
    return _tidy(xp, xp.eye(3) + xp.sin(theta) * w + (1 - xp.cos(theta)) * xp.mm(w, w))


def _tidy(xp, m):
    """Expand a small symbolic result so ``1 - (1 - cos q)`` reads ``cos q``."""
    return m.applyfunc(xp.lib.expand) if xp.symbolic else m


def matrix_log3(R):
    """The matrix logarithm ``[omega]theta`` of a rotation, ``theta`` in ``[0, pi]`` (ch 3, Algorithm p. 85).

    General case ``theta = arccos((tr R - 1)/2)``, ``[omega] = (R - R^T)/(2 sin theta)``.
    Numerically theta is taken as ``atan2(|vee(R - R^T)|/2, (tr R - 1)/2)``, which is
    accurate at every angle; for theta > pi/2 the axis comes from the symmetric part
    ``(R + R^T)/2 = cos(theta) I + (1 - cos(theta)) omega omega^T`` (exact at pi, where
    the skew part vanishes), its sign from the skew part. A numeric input within
    :data:`ROTATION_TOL` of SO(3) is first projected onto it.
    """
    xp = backend_of(R)
    R = _rotation(xp, R)
    if xp.symbolic:
        theta = xp.lib.acos((R.trace() - 1) / 2)
        return theta / (2 * xp.sin(theta)) * (R - R.T)
    if distance_to_so3(R) > 1e-12:
        R = project_to_so3(R)
    s = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    sin_t = float(np.linalg.norm(s))
    cos_t = min(1.0, max(-1.0, (np.trace(R) - 1.0) / 2.0))
    theta = math.atan2(sin_t, cos_t)
    if cos_t >= 0.0:
        # theta/sin(theta) -> 1 at the identity; series below 1e-6 keeps it exact.
        k = 1.0 + theta * theta / 6.0 if theta < 1e-6 else theta / sin_t
        return vec_to_so3(k * s)
    B = 0.5 * (R + R.T) - cos_t * np.eye(3)
    j = int(np.argmax(np.diag(B)))
    omega = B[:, j] / math.sqrt(B[j, j] * (1.0 - cos_t))
    if omega @ s < 0.0:
        omega = -omega
    return vec_to_so3(omega * theta)


def rot_inv(R):
    """``R^{-1} = R^T`` for ``R`` in SO(3) (ch 3, Proposition 3.1)."""
    xp = backend_of(R)
    return _rotation(xp, R).T


def rotate(R, omega_hat, theta, frame: str = "space"):
    """Rotate ``{a}`` (orientation ``R``) about the unit axis ``omega_hat`` by ``theta`` (ch 3.2.1).

    ``frame="space"``: ``R1 R`` (omega in the fixed frame); ``frame="body"``: ``R R1``.
    """
    xp = backend_of(R, omega_hat, theta)
    R = _rotation(xp, R)
    w = xp.mat(omega_hat, (3,), "omega_hat")
    if not xp.symbolic and abs(xp.norm(w) - 1.0) > 1e-9:
        raise ValueError(f"omega_hat must be a unit vector; |omega_hat| = {xp.norm(w)}")
    R1 = _rodrigues(xp, vec_to_so3(w), xp.scalar(theta, "theta"))
    return _compose(xp, R1, R, frame)


def _compose(xp, motion, X, frame):
    if frame == "space":
        return xp.mm(motion, X)
    if frame == "body":
        return xp.mm(X, motion)
    raise ValueError(f"frame must be 'space' or 'body'; got {frame!r}")


# --------------------------------------------------------------------------- SE(3)
def rp_to_trans(R, p):
    """``T = [[R, p], [0, 1]]`` in SE(3) (ch 3, eq 3.62)."""
    xp = backend_of(R, p)
    R = _rotation(xp, R)
    p = xp.mat(p, (3,), "p")
    return _homogeneous(xp, R, p)


def _homogeneous(xp, R, p):
    if not xp.symbolic:
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        return T
    return xp.block([[R, p], [xp.zeros(1, 3), xp.eye(1)]])


def trans_to_rp(T):
    """Split ``T`` into ``(R, p)``."""
    xp = backend_of(T)
    T = checked_transform(xp, T)
    p = T[:3, 3]
    return T[:3, :3], (p.copy() if not xp.symbolic else p)


def trans_inv(T):
    """``T^{-1} = [[R^T, -R^T p], [0, 1]]`` (ch 3, eq 3.64)."""
    xp = backend_of(T)
    R, p = trans_to_rp(T)
    return _homogeneous(xp, R.T, -xp.mm(R.T, p))


def vec_to_se3(V):
    """``[V] = [[[omega], v], [0, 0]]`` in se(3) of a twist ``V = (omega, v)`` (ch 3, eq 3.69)."""
    xp = backend_of(V)
    V = xp.mat(V, (6,), "V")
    return xp.block([[vec_to_so3(xp.seg(V, 0, 3)), xp.as_column(xp.seg(V, 3, 6))], [xp.zeros(1, 4)]])


def se3_to_vec(se3mat):
    """The twist ``(omega, v)`` of ``[V]`` in se(3) (inverse of :func:`vec_to_se3`)."""
    xp = backend_of(se3mat)
    m = xp.mat(se3mat, (4, 4), "se3mat")
    if not xp.symbolic:
        top = m[:3, :3]
        if np.max(np.abs(top + top.T)) > ROTATION_TOL * max(1.0, np.max(np.abs(m))) or np.any(m[3] != 0):
            raise ValueError("se3mat is not in se(3): it must be [[[omega], v], [0, 0]] with [omega] skew-symmetric")
    return xp.vec([m[2, 1], m[0, 2], m[1, 0], m[0, 3], m[1, 3], m[2, 3]])


def adjoint(T):
    """``[Ad_T] = [[R, 0], [[p]R, R]]`` (ch 3, Definition 3.20); ``V_s = [Ad_Tsb] V_b``."""
    xp = backend_of(T)
    R, p = trans_to_rp(T)
    return xp.block([[R, xp.zeros(3, 3)], [xp.mm(vec_to_so3(p), R), R]])


def transform_twist(T_ab, V_b):
    """A twist in frame ``{b}`` expressed in ``{a}``: ``V_a = [Ad_{T_ab}] V_b`` (ch 3, eq 3.83).

    ``V_b`` may be a ``6 x n`` matrix of twists, such as a Jacobian:
    ``J_b = Ad_{T_bs} J_s`` (ch 5, eq 5.22) is ``transform_twist(trans_inv(T_sb), J_s)``.
    """
    xp = backend_of(T_ab, V_b)
    return xp.mm(adjoint(T_ab), _twists(xp, V_b, "V_b"))


def _twists(xp, V, name):
    """A twist ``(6,)`` or a ``6 x n`` matrix of twists."""
    shape = np.shape(V) if not xp.symbolic else xp.lib.Matrix(V).shape
    return xp.mat(V, (6, None) if len(shape) == 2 and shape[1] != 1 else (6,), name)


def transform_wrench(T_ab, F_a):
    """A wrench in frame ``{a}`` expressed in ``{b}``: ``F_b = [Ad_{T_ab}]^T F_a`` (ch 3, eq 3.95).

    ``F_b = Ad_{T_sb}^T F_s`` is ``transform_wrench(T_sb, F_s)``; the reverse,
    ``F_s = Ad_{T_bs}^T F_b``, is ``transform_wrench(trans_inv(T_sb), F_b)``.
    Power is frame-independent: ``F_a . V_a = F_b . V_b``.
    """
    xp = backend_of(T_ab, F_a)
    return xp.mm(xp.T(adjoint(T_ab)), xp.mat(F_a, (6,), "F_a"))


def twist_from_trajectory(T, T_dot, frame: str = "space"):
    """The twist of a moving frame: ``[V_s] = T_dot T^{-1}`` or ``[V_b] = T^{-1} T_dot`` (ch 3, eqs 3.70, 3.71)."""
    xp = backend_of(T, T_dot)
    Td = xp.mat(T_dot, (4, 4), "T_dot")
    Tinv = trans_inv(T)
    if frame == "space":
        return se3_to_vec(xp.mm(Td, Tinv))
    if frame == "body":
        return se3_to_vec(xp.mm(Tinv, Td))
    raise ValueError(f"frame must be 'space' or 'body'; got {frame!r}")


def screw_to_axis(q, s, h):
    """The normalized screw axis ``S = (s, -s x q + h s)`` of a screw through ``q`` along ``s`` with pitch ``h`` (ch 3.3.2)."""
    xp = backend_of(q, s, h)
    q = xp.mat(q, (3,), "q")
    s = xp.mat(s, (3,), "s")
    h = xp.scalar(h, "h")
    v = xp.mm(vec_to_so3(q), s) + h * s  # -s x q = q x s
    return xp.vstack(s, v) if xp.symbolic else np.concatenate([s, v])


def axis_ang6(expc6):
    """Split exponential coordinates ``S*theta`` into ``(S, theta)`` (ch 3.3.3.2).

    theta is ``|omega|`` for a rotating screw and ``|v|`` for a pure translation.
    """
    xp = backend_of(expc6)
    V = xp.mat(expc6, (6,), "expc6")
    _, theta = _axis_and_distance(xp, xp.seg(V, 0, 3))
    _, dist = _axis_and_distance(xp, xp.seg(V, 3, 6))
    # omega counts as zero only where v / |omega| would overflow (the library's cut is 1e-6)
    if xp.is_zero(theta, 0.0) or (not xp.symbolic and theta < 1e-150 * dist):
        theta = dist
    if xp.is_zero(theta, 0.0):
        return V, theta
    return V / theta, theta


def matrix_exp6(se3mat):
    """The screw motion ``e^{[S]theta}`` (ch 3, Proposition 3.25).

    ``[[e^{[omega]theta}, (I theta + (1 - cos theta)[omega] + (theta - sin theta)[omega]^2) v], [0, 1]]``
    for ``|omega| = 1``, and ``[[I, v theta], [0, 1]]`` for ``omega = 0``. On numbers ``1 - cos theta`` is
    ``2 sin^2(theta/2)`` and ``theta - sin theta`` a series below 1e-3 rad: exact to rounding at any angle.
    """
    xp = backend_of(se3mat)
    m = xp.mat(se3mat, (4, 4), "se3mat")
    S, theta = axis_ang6(se3_to_vec(m))
    w, v = xp.seg(S, 0, 3), xp.seg(S, 3, 6)
    if xp.is_zero(theta, 0.0):
        return xp.eye(4) if xp.symbolic else np.eye(4)
    if xp.is_zero(xp.norm(w) if not xp.symbolic else sum(e**2 for e in w), 1e-100):
        return _homogeneous(xp, xp.eye(3), v * theta)
    W = vec_to_so3(w)
    if xp.symbolic:
        one_minus_cos, theta_minus_sin = 1 - xp.cos(theta), theta - xp.sin(theta)
    else:  # without cancellation at small angles, where v (over |omega|) is large: 2 sin^2(theta/2), a series
        one_minus_cos = 2.0 * math.sin(0.5 * theta) ** 2
        theta_minus_sin = theta**3 / 6.0 * (1.0 - theta**2 / 20.0) if theta < 1e-3 else theta - math.sin(theta)
    G = theta * xp.eye(3) + one_minus_cos * W + theta_minus_sin * xp.mm(W, W)
    return _homogeneous(xp, _rodrigues(xp, W, theta), _tidy(xp, xp.mm(G, v)))


def matrix_log6(T):
    """The matrix logarithm ``[S]theta`` of ``T`` in SE(3) (ch 3, Algorithm p. 104, eq 0.1 of the sheet).

    ``v = (I/theta - [omega]/2 + (1/theta - cot(theta/2)/2)[omega]^2) p``; for ``R = I``
    it is ``[[0, p], [0, 0]]``. Exact at theta = pi (see :func:`matrix_log3`).
    """
    xp = backend_of(T)
    R, p = trans_to_rp(T)
    W = matrix_log3(R)  # [omega] theta
    if xp.symbolic:
        theta = xp.lib.acos((R.trace() - 1) / 2)
        w = W / theta
        Ginv = xp.eye(3) / theta - w / 2 + (1 / theta - xp.lib.cot(theta / 2) / 2) * xp.mm(w, w)
        return xp.block([[W, theta * xp.mm(Ginv, p)], [xp.zeros(1, 4)]])
    theta = float(np.linalg.norm(so3_to_vec(W)))
    if theta < 1e-3:  # (1 - (theta/2) cot(theta/2)) / theta^2 by its series
        k = 1.0 / 12.0 + theta**2 / 720.0
    else:
        k = (1.0 - 0.5 * theta / math.tan(0.5 * theta)) / theta**2
    v_theta = (np.eye(3) - 0.5 * W + k * (W @ W)) @ p
    out = np.zeros((4, 4))
    out[:3, :3] = W
    out[:3, 3] = v_theta
    return out


def screw_motion(T, S, theta, frame: str = "space"):
    """Displace ``T`` along the screw ``S`` by ``theta``: ``e^{[S]theta} T`` (space) or ``T e^{[S]theta}`` (body) (ch 3.3.3)."""
    xp = backend_of(T, S, theta)
    T = checked_transform(xp, T)
    S = xp.mat(S, (6,), "S")
    E = matrix_exp6(vec_to_se3(S * xp.scalar(theta, "theta")))
    return _compose(xp, E, T, frame)


def solve_linear_ode(A, x0, t):
    """The solution ``x(t) = e^{At} x0`` of ``x_dot = A x`` (ch 3, eq 3.46).

    Symbolic ``A`` gives SymPy's closed-form matrix exponential; numeric uses
    SciPy's ``expm``.
    """
    xp = backend_of(A, x0, t)
    A = xp.mat(A, (None, None), "A")
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be square; got shape {A.shape}")
    x0 = xp.mat(x0, (A.shape[0],), "x0")
    t = xp.scalar(t, "t")
    if xp.symbolic:
        import sympy

        return sympy.simplify((sympy.Matrix(A) * t).exp()) * sympy.Matrix(x0)
    from scipy.linalg import expm

    return expm(A * t) @ x0


# --------------------------------------------------------------------------- projections and tests
def project_to_so3(mat):
    """The rotation nearest ``mat`` in the Frobenius norm (SVD, ``U V^T`` with det +1)."""
    m = NUMPY.mat(mat, (3, 3), "mat")
    U, _, Vt = np.linalg.svd(m)
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, 2] = -U[:, 2]
        R = U @ Vt
    return R


def project_to_se3(mat):
    """The transform nearest ``mat``: its rotation block projected onto SO(3)."""
    m = NUMPY.mat(mat, (4, 4), "mat")
    return _homogeneous(NUMPY, project_to_so3(m[:3, :3]), m[:3, 3])


def distance_to_so3(mat) -> float:
    """``|R^T R - I|_F`` when ``det R > 0``, else ``1e9`` (the library's ``DistanceToSO3``)."""
    m = NUMPY.mat(mat, (3, 3), "mat")
    if np.linalg.det(m) <= 0:
        return 1e9
    return float(np.linalg.norm(m.T @ m - np.eye(3)))


def distance_to_se3(mat) -> float:
    """``|[R^T R, 0; bottom row]  - I|_F`` when ``det R > 0``, else ``1e9`` (the library's ``DistanceToSE3``)."""
    m = NUMPY.mat(mat, (4, 4), "mat")
    R = m[:3, :3]
    if np.linalg.det(R) <= 0:
        return 1e9
    check = np.zeros((4, 4))
    check[:3, :3] = R.T @ R
    check[3] = m[3]
    return float(np.linalg.norm(check - np.eye(4)))


def test_if_so3(mat) -> bool:
    """True when ``mat`` is within :data:`ROTATION_TOL` of SO(3)."""
    return distance_to_so3(mat) < ROTATION_TOL


def test_if_se3(mat) -> bool:
    """True when ``mat`` is within :data:`ROTATION_TOL` of SE(3)."""
    return distance_to_se3(mat) < ROTATION_TOL


test_if_so3.__test__ = False  # not pytest tests, despite the library's names
test_if_se3.__test__ = False


# --------------------------------------------------------------------------- ad
def ad(V):
    """The Lie bracket matrix ``[ad_V] = [[[omega], 0], [[v], [omega]]]`` (ch 8, eq 8.38); ``[V1, V2] = [ad_V1] V2``."""
    xp = backend_of(V)
    V = xp.mat(V, (6,), "V")
    w = vec_to_so3(xp.seg(V, 0, 3))
    return xp.block([[w, xp.zeros(3, 3)], [vec_to_so3(xp.seg(V, 3, 6)), w]])
