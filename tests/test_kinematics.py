"""Chapters 4 and 5: PoE forward kinematics, Jacobians, statics, singularities, manipulability."""

from __future__ import annotations

import modern_robotics as mr
import numpy as np
import pytest
import sympy as sp
from hypothesis import given

import mr_gym.symbolic as S
from mr_gym.symbolic import robots
from tests.conftest import joint_angles, vec6

UR5 = robots.ur5()
BLIST = mr.Adjoint(mr.TransInv(UR5.M)) @ UR5.Slist  # B_i = Ad_{M^-1} S_i


@given(joint_angles(6))
def test_fk_and_jacobians_match_library(q):
    np.testing.assert_allclose(S.fkin_space(UR5.M, UR5.Slist, q), mr.FKinSpace(UR5.M, UR5.Slist, q), atol=1e-12)
    np.testing.assert_allclose(S.fkin_body(UR5.M, BLIST, q), mr.FKinBody(UR5.M, BLIST, q), atol=1e-12)
    np.testing.assert_allclose(S.jacobian_space(UR5.Slist, q), mr.JacobianSpace(UR5.Slist, q), atol=1e-12)
    np.testing.assert_allclose(S.jacobian_body(BLIST, q), mr.JacobianBody(BLIST, q), atol=1e-12)


@given(joint_angles(6))
def test_space_and_body_forms_agree(q):
    """T from the space and body PoE are equal; J_b = Ad_{T_bs} J_s and J_s = Ad_{T_sb} J_b (ch 5, eq 5.22)."""
    T = S.fkin_space(UR5.M, UR5.Slist, q)
    np.testing.assert_allclose(S.fkin_body(UR5.M, BLIST, q), T, atol=1e-12)
    Js, Jb = S.jacobian_space(UR5.Slist, q), S.jacobian_body(BLIST, q)
    np.testing.assert_allclose(S.transform_twist(S.trans_inv(T), Js), Jb, atol=1e-12)
    np.testing.assert_allclose(S.transform_twist(T, Jb), Js, atol=1e-12)


@given(joint_angles(6), joint_angles(6))
def test_jacobian_is_the_derivative_of_fk(q, qdot):
    """[V_s] = T_dot T^-1 with T_dot by central differences equals J_s(q) q_dot (ch 5.1)."""
    h = 1e-6
    Tp = S.fkin_space(UR5.M, UR5.Slist, q + h * qdot)
    Tm = S.fkin_space(UR5.M, UR5.Slist, q - h * qdot)
    Tdot = (Tp - Tm) / (2 * h)
    T = S.fkin_space(UR5.M, UR5.Slist, q)
    np.testing.assert_allclose(S.twist_from_trajectory(T, Tdot), S.jacobian_space(UR5.Slist, q) @ qdot, atol=1e-6)


def test_symbolic_fk_and_jacobians_substitute_to_numeric():
    th = sp.symbols("theta1:7", real=True)
    q = np.array([0.3, -1.1, 0.8, 2.0, -0.4, 1.3])
    vals = dict(zip(th, q, strict=True))
    T = S.fkin_space(UR5.M, UR5.Slist, sp.Matrix(th))
    assert isinstance(T, sp.MatrixBase) and T.free_symbols == set(th)
    np.testing.assert_allclose(np.array(T.subs(vals), dtype=float), S.fkin_space(UR5.M, UR5.Slist, q), atol=1e-12)
    Js = S.jacobian_space(UR5.Slist, sp.Matrix(th))
    np.testing.assert_allclose(np.array(Js.subs(vals), dtype=float), S.jacobian_space(UR5.Slist, q), atol=1e-12)
    Jb = S.jacobian_body(BLIST, sp.Matrix(th))
    np.testing.assert_allclose(np.array(Jb.subs(vals), dtype=float), S.jacobian_body(BLIST, q), atol=1e-12)


def test_planar_2r_closed_form_fk():
    """The 2R arm's symbolic PoE is the textbook x = L1 c1 + L2 c12, y = L1 s1 + L2 s12."""
    r = robots.planar_2r(L1=1.5, L2=0.5)
    t1, t2 = sp.symbols("theta1 theta2", real=True)
    T = S.fkin_space(r.M, r.Slist, [t1, t2])
    x = sp.Rational(3, 2) * sp.cos(t1) + sp.Rational(1, 2) * sp.cos(t1 + t2)
    y = sp.Rational(3, 2) * sp.sin(t1) + sp.Rational(1, 2) * sp.sin(t1 + t2)
    assert sp.simplify(T[0, 3] - x) == 0 and sp.simplify(T[1, 3] - y) == 0
    J = S.coordinate_jacobian(sp.Matrix([x, y]), [t1, t2])
    assert sp.simplify(
        J - sp.Matrix([[-y, -sp.Rational(1, 2) * sp.sin(t1 + t2)], [x, sp.Rational(1, 2) * sp.cos(t1 + t2)]])
    ) == sp.zeros(2, 2)


@given(joint_angles(6), vec6)
def test_statics_power_balance(q, Fb):
    """tau = J_b^T F_b = J_s^T F_s (ch 5, eq 5.26), with F_s = Ad_{T_bs}^T F_b."""
    T = S.fkin_space(UR5.M, UR5.Slist, q)
    Fs = S.transform_wrench(S.trans_inv(T), Fb)
    tau_b = S.joint_torques(S.jacobian_body(BLIST, q), Fb)
    tau_s = S.joint_torques(S.jacobian_space(UR5.Slist, q), Fs)
    np.testing.assert_allclose(tau_b, tau_s, atol=1e-9)
    np.testing.assert_allclose(tau_b, mr.JacobianBody(BLIST, q).T @ Fb, atol=1e-12)


def test_singularities_of_the_2r_arm():
    """The 2R arm's tip velocity loses rank exactly when the elbow is straight or folded (theta2 = 0, pi)."""
    r = robots.planar_2r()
    Bl = S.transform_twist(S.trans_inv(r.M), r.Slist)
    for t2, singular in [(0.0, True), (np.pi, True), (0.5, False), (-2.0, False)]:
        Jb = S.jacobian_body(Bl, [0.7, t2])
        assert S.is_singular(Jb, rows=[3, 4]) == singular
        assert S.jacobian_rank(Jb, rows=[3, 4]) == (1 if singular else 2)
    # the whole twist of a 2-joint arm never has rank above 2
    assert S.jacobian_rank(S.jacobian_body(Bl, [0.7, 0.5])) == 2


def test_ur5_singularities():
    """Wrist singularity (theta5 = 0: axes 4 and 6 parallel) and elbow singularity (theta3 = 0, arm straight)."""
    Js = S.jacobian_space(UR5.Slist, [0.3, -0.7, 0.9, 0.2, 0.0, 0.4])
    assert S.is_singular(Js) and S.jacobian_rank(Js) == 5
    assert not S.is_singular(S.jacobian_space(UR5.Slist, [0.3, -0.7, 0.9, 0.2, 0.6, 0.4]))
    assert S.is_singular(S.jacobian_space(UR5.Slist, [0.3, -0.7, 0.0, 0.2, 0.6, 0.4]))


def test_manipulability_ellipsoid_of_the_2r_arm():
    """For L1 = L2 = 1 at theta2 = pi/2 the linear ellipsoid of A = J J^T has closed-form eigenvalues."""
    r = robots.planar_2r()
    Bl = S.transform_twist(S.trans_inv(r.M), r.Slist)
    q = np.array([0.4, np.pi / 2])
    Jb = S.jacobian_body(Bl, q)
    out = S.manipulability(Jb, rows=[3, 4])
    # tip Jacobian in the base frame: [[-s1 - s12, -s12], [c1 + c12, c12]]; A's eigenvalues are frame-invariant
    s1, c1, s12, c12 = np.sin(0.4), np.cos(0.4), np.sin(0.4 + np.pi / 2), np.cos(0.4 + np.pi / 2)
    J = np.array([[-s1 - s12, -s12], [c1 + c12, c12]])
    lam = np.sort(np.linalg.eigvalsh(J @ J.T))[::-1]
    np.testing.assert_allclose(out["lengths"], np.sqrt(lam), atol=1e-12)
    assert out["mu1"] == pytest.approx(np.sqrt(lam[0] / lam[1]))
    assert out["mu2"] == pytest.approx(lam[0] / lam[1])
    assert out["mu3"] == pytest.approx(abs(np.linalg.det(J)))  # sqrt(det J J^T) = |det J| = L1 L2 |s2|
    assert S.manipulability(S.jacobian_body(Bl, [0.4, 0.0]), rows=[3, 4])["mu1"] == np.inf


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: S.fkin_space(UR5.M, UR5.Slist, [0.1] * 5), r"thetalist must have shape \(6,\)"),
        (lambda: S.fkin_space(UR5.M, UR5.Slist[:5], [0.1] * 6), r"Slist must have shape \(6, n\)"),
        (lambda: S.jacobian_space(UR5.Slist, [np.nan] * 6), "thetalist contains NaN"),
        (lambda: S.manipulability(np.eye(6), rows="elbow"), "rows must be one of"),
        (lambda: S.coordinate_jacobian(np.ones(2), np.ones(2)), "differentiates symbolic"),
        (lambda: S.joint_torques(np.eye(6), [1, 2, 3]), r"F must have shape \(6,\)"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
