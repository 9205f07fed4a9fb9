"""Chapter 3: every function against the Modern Robotics library, identities, edge cases, symbolic forms."""

from __future__ import annotations

import modern_robotics as mr
import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import mr_gym.symbolic as S
from tests.conftest import rotations, transforms, unit_quat, vec3, vec6

# --------------------------------------------------------------------------- against the library


@given(vec3)
def test_so3_round_trip_matches_library(w):
    np.testing.assert_allclose(S.vec_to_so3(w), mr.VecToso3(w))
    np.testing.assert_allclose(S.so3_to_vec(S.vec_to_so3(w)), mr.so3ToVec(mr.VecToso3(w)))


@given(vec3.filter(lambda w: 1e-6 < np.linalg.norm(w) < 3.1))
def test_axis_ang3_and_matrix_exp3_match_library(w):
    om, th = S.axis_ang3(w)
    om_r, th_r = mr.AxisAng3(w)
    np.testing.assert_allclose(om, om_r)
    assert th == pytest.approx(th_r)
    R = S.matrix_exp3(S.vec_to_so3(w))
    np.testing.assert_allclose(R, mr.MatrixExp3(mr.VecToso3(w)), atol=1e-12)
    np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-12)  # SciPy as a second oracle


@given(rotations)
def test_matrix_log3_matches_library_away_from_pi(R):
    theta = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    assume(theta <= np.pi - 1e-3)  # the library is wrong there; see the pi tests below
    # and below about 1.5e-8 rad, where the trace it reads the angle from rounds to 3 (no rotation): there SciPy's
    # rotation vector is the oracle
    w = Rotation.from_matrix(R).as_rotvec()
    want = mr.MatrixLog3(R) if np.linalg.norm(w) > 1e-6 else S.vec_to_so3(w)
    np.testing.assert_allclose(S.matrix_log3(R), want, atol=1e-9)


@given(rotations, vec3)
def test_transforms_match_library(R, p):
    T = S.rp_to_trans(R, p)
    np.testing.assert_allclose(T, mr.RpToTrans(R, p))
    R2, p2 = S.trans_to_rp(T)
    np.testing.assert_allclose(R2, R)
    np.testing.assert_allclose(p2, p)
    np.testing.assert_allclose(S.trans_inv(T), mr.TransInv(T), atol=1e-12)
    np.testing.assert_allclose(S.rot_inv(R), mr.RotInv(R))
    np.testing.assert_allclose(S.adjoint(T), mr.Adjoint(T), atol=1e-12)


@given(st.floats(-20, -3).map(lambda e: 10.0**e), vec3.filter(lambda w: np.linalg.norm(w) > 1e-3), vec3)
def test_se3_exp_is_exact_at_small_angles(theta, w, v):
    """A screw turning by a small angle: ``(1 - cos theta)`` computed as written loses every digit below about
    1e-8 rad, and ``v`` over ``|omega|`` is large there, so the lost term is the translation's part ``theta v x
    w / 2`` (5e-11 m of a metre at 1e-10 rad). Against SciPy's ``expm`` of ``[V]`` (Pade, to the matrix's
    rounding), not the library, whose exp takes such angles for no rotation."""
    from scipy.linalg import expm

    V = np.r_[theta * w / np.linalg.norm(w), v]
    want = expm(S.vec_to_se3(V))
    np.testing.assert_allclose(S.matrix_exp6(S.vec_to_se3(V)), want, rtol=1e-12, atol=1e-15)


@given(vec6)
def test_se3_exp_log_match_library(V):
    np.testing.assert_allclose(S.vec_to_se3(V), mr.VecTose3(V))
    np.testing.assert_allclose(S.se3_to_vec(S.vec_to_se3(V)), V)
    np.testing.assert_allclose(S.ad(V), mr.ad(V))
    # The library counts |omega| < 1e-6 as zero (a translation); we keep the rotation there. (omega exactly zero is
    # tested entry by entry: np.linalg.norm of (0, 0, 1.5e-266) underflows to 0, and that omega is a rotation.)
    if np.linalg.norm(V[:3]) > 1e-6 or (not np.any(V[:3]) and np.linalg.norm(V[3:]) > 0):
        Sx, th = S.axis_ang6(V)
        Sr, thr = mr.AxisAng6(V)
        np.testing.assert_allclose(Sx, Sr)
        assert th == pytest.approx(thr)
    T = S.matrix_exp6(S.vec_to_se3(V))
    np.testing.assert_allclose(T[:3, :3], Rotation.from_rotvec(V[:3]).as_matrix(), atol=1e-12)
    if not 0 < np.linalg.norm(V[:3]) < 1e-6:  # the library's exp ignores such rotations
        np.testing.assert_allclose(T, mr.MatrixExp6(mr.VecTose3(V)), atol=1e-10)
    theta = np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1, 1))
    # the library's log reads the angle off the trace, whose cos rounds to 1 below about 1.5e-8 rad (a rotation
    # read as none: the oracle off by the angle), so there it is the identity exp(log T) = T that is checked
    if theta < np.pi - 1e-3 and not 0 < np.linalg.norm(V[:3]) < 1e-6:
        np.testing.assert_allclose(S.matrix_log6(T), mr.MatrixLog6(T), atol=1e-8)
    np.testing.assert_allclose(S.matrix_exp6(S.matrix_log6(T)), T, atol=1e-12)


@given(vec3, vec3.filter(lambda s: np.linalg.norm(s) > 1e-3), st.floats(-5, 5))
def test_screw_to_axis_matches_library(q, s, h):
    s = s / np.linalg.norm(s)
    np.testing.assert_allclose(S.screw_to_axis(q, s, h), mr.ScrewToAxis(q, s, h), atol=1e-12)


@given(st.lists(st.floats(-2, 2), min_size=9, max_size=9).map(lambda v: np.array(v).reshape(3, 3)))
def test_projections_and_distances_match_library(A):
    A = np.eye(3) + 0.2 * A
    assume(np.linalg.det(A) > 0.05)
    np.testing.assert_allclose(S.project_to_so3(A), mr.ProjectToSO3(A), atol=1e-9)
    assert S.distance_to_so3(A) == pytest.approx(mr.DistanceToSO3(A))
    assert S.test_if_so3(A) == mr.TestIfSO3(A)
    T = np.eye(4)
    T[:3, :3] = A
    T[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(S.project_to_se3(T), mr.ProjectToSE3(T), atol=1e-9)
    assert S.distance_to_se3(T) == pytest.approx(mr.DistanceToSE3(T))
    assert S.test_if_se3(T) == mr.TestIfSE3(T)


def test_library_docstring_examples():
    """The inputs of the library's own docstring examples, with the values its docstrings print."""
    np.testing.assert_allclose(
        S.matrix_exp3([[0, -3, 2], [3, 0, -1], [-2, 1, 0]]),
        [
            [-0.69492056, 0.71352099, 0.08929286],
            [-0.19200697, -0.30378504, 0.93319235],
            [0.69297817, 0.6313497, 0.34810748],
        ],
        atol=1e-8,
    )
    np.testing.assert_allclose(
        S.matrix_log3([[0, 0, 1], [1, 0, 0], [0, 1, 0]]),
        [[0, -1.20919958, 1.20919958], [1.20919958, 0, -1.20919958], [-1.20919958, 1.20919958, 0]],
        atol=1e-8,
    )
    se3 = [[0, 0, 0, 0], [0, 0, -1.57079632, 2.35619449], [0, 1.57079632, 0, 2.35619449], [0, 0, 0, 0]]
    np.testing.assert_allclose(S.matrix_exp6(se3), [[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 3], [0, 0, 0, 1]], atol=1e-7)
    np.testing.assert_allclose(S.matrix_log6([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 3], [0, 0, 0, 1]]), se3, atol=1e-8)
    np.testing.assert_allclose(S.screw_to_axis([3, 0, 0], [0, 0, 1], 2), [0, 0, 1, 0, -3, 2])
    np.testing.assert_allclose(S.axis_ang6([1, 0, 0, 1, 2, 3])[0], [1, 0, 0, 1, 2, 3])


# --------------------------------------------------------------------------- identities


@given(rotations)
def test_rotation_properties(R):
    """R^T R = I, det R = 1, R^-1 = R^T, exp(log R) = R."""
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(S.rot_inv(R) @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(S.matrix_exp3(S.matrix_log3(R)), R, atol=1e-9)


@given(transforms(), transforms(), vec6)
def test_se3_identities(T1, T2, V):
    """T T^-1 = I; exp(log T) = T; Ad_T1 Ad_T2 = Ad_T1T2; Ad_T^-1 = Ad_T^-1; [V_s] = T [V_b] T^-1."""
    np.testing.assert_allclose(T1 @ S.trans_inv(T1), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(S.matrix_exp6(S.matrix_log6(T1)), T1, atol=1e-9)
    np.testing.assert_allclose(S.adjoint(T1) @ S.adjoint(T2), S.adjoint(T1 @ T2), atol=1e-9)
    np.testing.assert_allclose(np.linalg.inv(S.adjoint(T1)), S.adjoint(S.trans_inv(T1)), atol=1e-9)
    Vs = S.transform_twist(T1, V)
    np.testing.assert_allclose(S.vec_to_se3(Vs), T1 @ S.vec_to_se3(V) @ S.trans_inv(T1), atol=1e-9)


@given(transforms(), vec6, vec6)
def test_wrench_change_of_frame_preserves_power(Tsb, Vb, Fs):
    """F_b = Ad_Tsb^T F_s, F_s = Ad_Tbs^T F_b, and F_s . V_s = F_b . V_b."""
    Vs = S.transform_twist(Tsb, Vb)
    Fb = S.transform_wrench(Tsb, Fs)
    assert Fs @ Vs == pytest.approx(Fb @ Vb, abs=1e-8)
    np.testing.assert_allclose(S.transform_wrench(S.trans_inv(Tsb), Fb), Fs, atol=1e-9)


@given(vec6, vec6)
def test_lie_bracket_is_the_matrix_commutator(V1, V2):
    """[V1, V2] = ad_V1 V2 corresponds to [V1][V2] - [V2][V1]."""
    A, B = S.vec_to_se3(V1), S.vec_to_se3(V2)
    np.testing.assert_allclose(S.vec_to_se3(S.ad(V1) @ V2), A @ B - B @ A, atol=1e-9)


@given(transforms(), vec6, st.floats(0.01, 2.0))
def test_twist_from_trajectory(T0, V, t):
    """T(t) = T0 e^{[V]t} has body twist V and space twist Ad_T V (T^-1 Tdot, Tdot T^-1)."""
    T = T0 @ S.matrix_exp6(S.vec_to_se3(V * t))
    Tdot = T @ S.vec_to_se3(V)
    np.testing.assert_allclose(S.twist_from_trajectory(T, Tdot, "body"), V, atol=1e-9)
    np.testing.assert_allclose(S.twist_from_trajectory(T, Tdot, "space"), S.adjoint(T) @ V, atol=1e-8)


@given(rotations, unit_quat, st.floats(-3, 3))
def test_space_and_body_rotation(R, q, theta):
    """R1 R rotates about a space-frame axis; R R1 about a body-frame axis (ch 3.2.1)."""
    w = q[:3] / np.linalg.norm(q[:3]) if np.linalg.norm(q[:3]) > 1e-3 else np.array([0, 0, 1.0])
    R1 = Rotation.from_rotvec(w * theta).as_matrix()
    np.testing.assert_allclose(S.rotate(R, w, theta, "space"), R1 @ R, atol=1e-12)
    np.testing.assert_allclose(S.rotate(R, w, theta, "body"), R @ R1, atol=1e-12)


@given(transforms(), vec6, st.floats(-2, 2))
def test_screw_motion_space_and_body(T, Sv, theta):
    # The library treats rotations below 1e-6 rad as none at all; keep to where it is exact.
    assume(not 0 < np.linalg.norm(Sv[:3] * theta) < 1e-5)
    E = mr.MatrixExp6(mr.VecTose3(Sv * theta))
    np.testing.assert_allclose(S.screw_motion(T, Sv, theta, "space"), E @ T, atol=1e-9)
    np.testing.assert_allclose(S.screw_motion(T, Sv, theta, "body"), T @ E, atol=1e-9)


def _revolute(w):
    """A unit axis through the point (0.3, -0.1, 0.2): ``v = -w x q`` (ch 3.3.2), no pitch."""
    w = w / np.linalg.norm(w)
    return np.r_[w, np.cross(-w, [0.3, -0.1, 0.2])]


def _prismatic(v):
    return np.r_[0.0, 0.0, 0.0, v / np.linalg.norm(v)]


screw_axes = st.one_of(
    vec6,  # any screw: a rotation with any pitch (its axis not unit: matrix_exp6 normalises it)
    vec3.filter(lambda w: np.linalg.norm(w) > 1e-3).map(_revolute),
    vec3.filter(lambda v: np.linalg.norm(v) > 1e-3).map(_prismatic),
)


@given(screw_axes, st.floats(-4, 4))
def test_compiled_exp6_is_the_library_exponential(Sv, theta):
    """The compiled kernels' ``e^{[S] theta}`` (:func:`exp6_parts`, :func:`exp6_into`, :func:`joint_exp_parts`:
    Proposition 3.25) against the library's MatrixExp6, on revolute, prismatic and pitched screws."""
    from mr_gym.symbolic.jit.lie import exp6_into, exp6_parts, joint_exp_parts

    assume(not 0 < np.linalg.norm(Sv[:3] * theta) < 1e-5)  # the library treats those as no rotation at all
    want = mr.MatrixExp6(mr.VecTose3(Sv * theta))
    Scol = np.ascontiguousarray(np.c_[np.zeros(6), Sv])  # the screw as column 1 of a screw list
    E = np.full((4, 4), np.nan)
    exp6_into(Scol, 1, theta, E)
    np.testing.assert_allclose(E, want, atol=1e-9)
    e = np.array(exp6_parts(Scol, 1, theta))
    np.testing.assert_allclose(e[:9].reshape(3, 3), want[:3, :3], atol=1e-9)
    np.testing.assert_allclose(e[9:], want[:3, 3], atol=1e-9)
    # joint_exp_parts: the same from a joint's sin and cos (a pitched screw of no unit w: exp6_parts itself)
    j = np.array(joint_exp_parts(Scol, 1, theta, np.sin(theta), np.cos(theta)))
    np.testing.assert_allclose(j[:9].reshape(3, 3), want[:3, :3], atol=1e-9)
    np.testing.assert_allclose(j[9:], want[:3, 3], atol=1e-9)


def test_linear_ode_solution_is_the_matrix_exponential():
    """x(t) = e^{At} x0 solves x_dot = A x: with A = [omega] it is a rotation, checked against Rodrigues."""
    w = np.array([0.3, -0.2, 0.9])
    x0 = np.array([1.0, 2.0, -1.0])
    x = S.solve_linear_ode(S.vec_to_so3(w), x0, 1.7)
    np.testing.assert_allclose(x, S.matrix_exp3(S.vec_to_so3(w * 1.7)) @ x0, atol=1e-12)
    t = sp.symbols("t", real=True)
    xs = S.solve_linear_ode(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([1, 1]), t)
    assert sp.simplify(xs - sp.Matrix([1 + t, 1])) == sp.zeros(2, 1)


# --------------------------------------------------------------------------- the logarithm at its edges


def _axes():
    rng = np.random.default_rng(7)
    fixed = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1], [1, 1, 1], [1, 2, 3], [-1, 1, 0]]
    rand = rng.normal(size=(200, 3))
    return [np.array(a, float) / np.linalg.norm(a) for a in list(fixed) + list(rand)]


@pytest.mark.parametrize("delta", [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3])
def test_log3_exact_at_and_near_pi_about_any_axis(delta):
    """The library fails ~30% of exact-pi rotations (axis [1,1,0] gives a zero log); checked
    against the mathematics: exp(log R) = R to 1e-9 and the angle is pi - delta."""
    for w in _axes():
        R = Rotation.from_rotvec(w * (np.pi - delta)).as_matrix()
        L = S.matrix_log3(R)
        np.testing.assert_allclose(S.matrix_exp3(L), R, atol=1e-9)
        assert np.linalg.norm(S.so3_to_vec(L)) == pytest.approx(np.pi - delta, abs=1e-9)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = w[::-1] * 0.7
        L6 = S.matrix_log6(T)
        assert np.all(np.isfinite(L6))  # the library's MatrixLog6 returns NaN for ~31% of these
        np.testing.assert_allclose(S.matrix_exp6(L6), T, atol=1e-9)


def test_library_fails_at_pi_where_we_do_not():
    """Documents the oracle's defect this project fixes, on exact-pi rotations R = 2 w w^T - I about
    random axes: the library's MatrixLog3 fails for a large share, MatrixLog6 returns NaN; ours never."""
    lib3 = lib6 = 0
    for w in _axes():
        R = 2 * np.outer(w, w) - np.eye(3)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = [0.1, 0.2, 0.3]
        with np.errstate(all="ignore"):
            lib3 += not np.allclose(mr.MatrixExp3(mr.MatrixLog3(R)), R, atol=1e-6)
            lib6 += not np.all(np.isfinite(mr.MatrixLog6(T)))
        np.testing.assert_allclose(S.matrix_exp3(S.matrix_log3(R)), R, atol=1e-9)
        np.testing.assert_allclose(S.matrix_exp6(S.matrix_log6(T)), T, atol=1e-9)
    assert lib3 > 0.1 * len(_axes()) and lib6 > 0.1 * len(_axes()), (lib3, lib6)


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-9, 1e-6, 1e-3])
def test_logs_near_identity(theta):
    for w in _axes()[:50]:
        R = Rotation.from_rotvec(w * theta).as_matrix()
        L = S.matrix_log3(R)
        np.testing.assert_allclose(S.so3_to_vec(L), w * theta, atol=1e-12)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = [0.1, -0.2, 0.3]
        np.testing.assert_allclose(S.matrix_exp6(S.matrix_log6(T)), T, atol=1e-12)


def test_pure_translation_log_and_exp():
    T = np.eye(4)
    T[:3, 3] = [3.0, 4.0, 0.0]
    L = S.matrix_log6(T)
    np.testing.assert_allclose(L[:3, 3], [3, 4, 0])
    Sv, th = S.axis_ang6(S.se3_to_vec(L))
    np.testing.assert_allclose(Sv, [0, 0, 0, 0.6, 0.8, 0])
    assert th == pytest.approx(5.0)


# --------------------------------------------------------------------------- symbolic forms


def test_symbolic_exp6_is_the_closed_form_of_the_sheet():
    """matrix_exp6 of [S] theta with a symbolic theta is Prop. 3.25 exactly."""
    th = sp.symbols("theta", real=True)
    w = sp.Matrix([0, 0, 1])
    v = sp.Matrix([0, -2, 0])
    T = S.matrix_exp6(S.vec_to_se3(sp.Matrix.vstack(w, v) * th))
    W = S.vec_to_so3(w)
    R = sp.eye(3) + sp.sin(th) * W + (1 - sp.cos(th)) * W * W
    p = (sp.eye(3) * th + (1 - sp.cos(th)) * W + (th - sp.sin(th)) * W * W) * v
    assert sp.simplify(T[:3, :3] - R) == sp.zeros(3, 3)
    assert sp.simplify(T[:3, 3] - p) == sp.zeros(3, 1)
    assert isinstance(T, sp.MatrixBase)


def test_symbolic_results_substituted_equal_numeric():
    a, b, c, t = sp.symbols("a b c t", real=True)
    V = sp.Matrix([a, b, c, 1, 2, t])
    vals = {a: 0.3, b: -0.4, c: 1.2, t: 0.7}
    num = np.array([0.3, -0.4, 1.2, 1, 2, 0.7])
    Tsym = S.matrix_exp6(S.vec_to_se3(V))
    np.testing.assert_allclose(np.array(Tsym.subs(vals), dtype=float), S.matrix_exp6(S.vec_to_se3(num)), atol=1e-12)
    Tn = S.matrix_exp6(S.vec_to_se3(num))
    Tsym = sp.Matrix(Tn)
    np.testing.assert_allclose(np.array(S.adjoint(Tsym), dtype=float), S.adjoint(Tn), atol=1e-12)
    np.testing.assert_allclose(np.array(S.ad(V).subs(vals), dtype=float), S.ad(num))
    Rz = sp.Matrix([[sp.cos(t), -sp.sin(t), 0], [sp.sin(t), sp.cos(t), 0], [0, 0, 1]])
    L = S.matrix_log3(Rz).subs(t, 0.7)
    np.testing.assert_allclose(
        np.array(L, dtype=float), S.matrix_log3(np.array(Rz.subs(t, 0.7), dtype=float)), atol=1e-12
    )
    Tz = sp.Matrix(sp.BlockMatrix([[Rz, sp.Matrix([1, 2, 3])], [sp.zeros(1, 3), sp.eye(1)]]))
    L6 = np.array(S.matrix_log6(Tz).subs(t, 0.7), dtype=float)
    np.testing.assert_allclose(L6, S.matrix_log6(np.array(Tz.subs(t, 0.7), dtype=float)), atol=1e-12)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: S.matrix_log3(np.ones((3, 3))), "R is not a rotation"),
        (lambda: S.matrix_log3(np.diag([1.0, 1.0, -1.0])), "R is not a rotation"),
        (lambda: S.matrix_log3(np.eye(4)), r"R must have shape \(3, 3\)"),
        (lambda: S.matrix_log6(np.full((4, 4), np.nan)), "T contains NaN"),
        (lambda: S.vec_to_so3([1, 2]), r"omg must have shape \(3,\)"),
        (lambda: S.trans_inv(np.eye(3)), r"T must have shape \(4, 4\)"),
        (lambda: S.matrix_exp6(np.eye(4)[:3]), "se3mat must have shape"),
        (lambda: S.rp_to_trans(np.eye(3) * 2, [0, 0, 0]), "R is not a rotation"),
        (lambda: S.so3_to_vec(np.eye(3)), "not skew-symmetric"),
        (lambda: S.normalize([0, 0, 0]), "zero vector"),
        (lambda: S.rotate(np.eye(3), [1, 1, 0], 0.3), "unit vector"),
        (lambda: S.screw_motion(np.eye(4), [0, 0, 1, 0, 0, 0], 1.0, frame="world"), "frame must be"),
        (lambda: S.adjoint([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]), "not a homogeneous transform"),
        (lambda: S.matrix_exp3("abc"), "so3mat must be a numeric array"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_nearly_orthonormal_input_is_accepted_and_projected():
    R = np.round(Rotation.from_rotvec([0.3, 0.2, 0.1]).as_matrix(), 4)  # hand-typed, 4 decimals
    L = S.matrix_log3(R)
    np.testing.assert_allclose(S.matrix_exp3(L), S.project_to_so3(R), atol=1e-12)
