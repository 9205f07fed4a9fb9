"""Chapter 6: analytic IK, Newton-Raphson as the sheet states it, and the robust solver."""

from __future__ import annotations

import math

import modern_robotics as mr
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

import mr_gym.symbolic as S
from mr_gym.symbolic import robots

UR5 = robots.ur5()
BLIST = mr.Adjoint(mr.TransInv(UR5.M)) @ UR5.Slist


def _tip_2r(t, L1, L2):
    return np.array([L1 * np.cos(t[0]) + L2 * np.cos(t[0] + t[1]), L1 * np.sin(t[0]) + L2 * np.sin(t[0] + t[1])])


def test_law_of_cosines():
    assert S.law_of_cosines(3, 4, 5) == pytest.approx(math.pi / 2)
    assert S.law_of_cosines(1, 1, 1) == pytest.approx(math.pi / 3)
    a, b, c = sp.symbols("a b c", positive=True)
    assert sp.simplify(sp.cos(S.law_of_cosines(a, b, c)) - (a**2 + b**2 - c**2) / (2 * a * b)) == 0
    with pytest.raises(ValueError, match="no triangle"):
        S.law_of_cosines(1, 1, 3)


@given(st.floats(-np.pi, np.pi), st.floats(0.05, np.pi - 0.05), st.floats(0.3, 2.0), st.floats(0.3, 2.0))
def test_2r_analytic_ik_finds_both_branches(t1, t2, L1, L2):
    x, y = _tip_2r([t1, t2], L1, L2)
    sols = S.ik_planar_2r(x, y, L1, L2)
    assert sols.shape == (2, 2)
    for s in sols:
        np.testing.assert_allclose(_tip_2r(s, L1, L2), [x, y], atol=1e-9)
    assert np.sign(sols[0, 1]) == -np.sign(sols[1, 1])  # righty and lefty elbows
    # the configuration we started from is one of them
    assert min(np.abs(S.wrap_angles(sols - [t1, t2])).max(axis=1)) < 1e-7


def test_2r_workspace_edges():
    assert S.ik_planar_2r(3.0, 0.0, 1.0, 1.0).shape == (0, 2)  # too far
    assert S.ik_planar_2r(0.1, 0.0, 1.0, 0.5).shape == (0, 2)  # inside the hole of the annulus
    edge = S.ik_planar_2r(0.0, 2.0, 1.0, 1.0)  # fully stretched: one solution
    assert edge.shape == (1, 2)
    np.testing.assert_allclose(edge[0], [np.pi / 2, 0.0], atol=1e-7)


def test_3r_analytic_ik():
    L = (1.0, 0.8, 0.6)
    t = np.array([0.3, 0.9, -0.4])
    r = robots.planar_3r(lengths=L)
    T = S.fkin_space(r.M, r.Slist, t)
    sols = S.ik_planar_3r(T[0, 3], T[1, 3], t.sum(), *L)
    assert len(sols) == 2
    for s in sols:
        np.testing.assert_allclose(S.fkin_space(r.M, r.Slist, s), T, atol=1e-9)


def test_newton_raphson_root_finding():
    """The sheet's iteration on a scalar and a vector problem."""
    th, ok, it = S.newton_raphson(lambda t: t**2, lambda t: np.array([[2 * t[0]]]), [2.0], [1.0])
    assert ok and th[0] == pytest.approx(math.sqrt(2)) and it < 10
    L1, L2 = 1.0, 1.0
    th, ok, _ = S.newton_raphson(
        lambda t: _tip_2r(t, L1, L2),
        lambda t: np.array(
            [
                [-np.sin(t[0]) - np.sin(t[0] + t[1]), -np.sin(t[0] + t[1])],
                [np.cos(t[0]) + np.cos(t[0] + t[1]), np.cos(t[0] + t[1])],
            ]
        ),
        [0.5, 1.2],
        [0.2, 1.4],  # near the righty solution (0.313, 1.726): Newton-Raphson is local
    )
    assert ok
    np.testing.assert_allclose(_tip_2r(th, L1, L2), [0.5, 1.2], atol=1e-9)


def test_generalized_inverses():
    rng = np.random.default_rng(3)
    wide, tall, sq = rng.normal(size=(3, 5)), rng.normal(size=(5, 3)), rng.normal(size=(4, 4))
    np.testing.assert_allclose(wide @ S.right_inverse(wide), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(S.left_inverse(tall) @ tall, np.eye(3), atol=1e-12)
    for J in (wide, tall, sq):
        np.testing.assert_allclose(S.generalized_inverse(J), np.linalg.pinv(J), atol=1e-10)
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    np.testing.assert_allclose(S.generalized_inverse(singular), np.linalg.pinv(singular), atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_ikin_body_and_space_match_library(seed):
    """Same algorithm, same inputs: the same iterates and verdict as IKinBody / IKinSpace."""
    rng = np.random.default_rng(seed)
    target = rng.uniform(-np.pi, np.pi, 6)
    T = mr.FKinSpace(UR5.M, UR5.Slist, target)
    guess = target + rng.normal(scale=0.3, size=6)
    th, ok = S.ikin_body(BLIST, UR5.M, T, guess, 1e-4, 1e-4)
    th_r, ok_r = mr.IKinBody(BLIST, UR5.M, T, guess, 1e-4, 1e-4)
    assert ok == ok_r
    np.testing.assert_allclose(th, th_r, atol=1e-8)
    th, ok = S.ikin_space(UR5.Slist, UR5.M, T, guess, 1e-4, 1e-4)
    th_r, ok_r = mr.IKinSpace(UR5.Slist, UR5.M, T, guess, 1e-4, 1e-4)
    assert ok == ok_r
    np.testing.assert_allclose(th, th_r, atol=1e-8)


def test_ikin_with_non_square_jacobians():
    """3 joints, 6-dof twist: the left inverse (least squares). A 2R arm reaching a reachable pose converges."""
    r = robots.planar_2r()
    Bl = S.transform_twist(S.trans_inv(r.M), r.Slist)
    T = S.fkin_space(r.M, r.Slist, [0.4, 1.1])
    th, ok = S.ikin_body(Bl, r.M, T, [0.3, 0.9], 1e-8, 1e-8)
    assert ok
    np.testing.assert_allclose(S.fkin_space(r.M, r.Slist, th), T, atol=1e-7)


def test_robust_ikin_solves_random_reachable_ur5_poses():
    """Random reachable targets, uniformly random initial guesses: at least 99 % solved to 1e-7.
    (The benchmark measures the rate on 1000 targets beside the library's IKinBody.)"""
    rng = np.random.default_rng(2024)
    solved = 0
    n = 100
    for i in range(n):
        T = S.fkin_space(UR5.M, UR5.Slist, rng.uniform(-np.pi, np.pi, 6))
        res = S.ikin(UR5.Slist, UR5.M, T, rng.uniform(-np.pi, np.pi, 6), seed=i)
        if res.success:
            solved += 1
            np.testing.assert_allclose(S.fkin_space(UR5.M, UR5.Slist, res.theta), T, atol=1e-6)
            assert np.all(res.theta > -np.pi) and np.all(res.theta <= np.pi)
    assert solved >= 99


def test_robust_ikin_respects_joint_limits_and_is_seeded():
    lim = np.array([[-1.0, 1.0]] * 6)
    rng = np.random.default_rng(5)
    target = rng.uniform(-0.9, 0.9, 6)
    T = S.fkin_space(UR5.M, UR5.Slist, target)
    a = S.ikin(UR5.Slist, UR5.M, T, joint_limits=lim, seed=11)
    b = S.ikin(UR5.Slist, UR5.M, T, joint_limits=lim, seed=11)
    assert a.success
    assert np.all(a.theta >= -1.0) and np.all(a.theta <= 1.0)
    np.testing.assert_array_equal(a.theta, b.theta)
    _theta, success = a  # unpacks like the library's (theta, success)
    assert success


def test_robust_ikin_reports_unreachable():
    T = np.eye(4)
    T[:3, 3] = [5.0, 0.0, 0.0]  # 5 m away: outside the UR5's reach
    res = S.ikin(UR5.Slist, UR5.M, T, seed=0, restarts=2)
    assert not res.success and res.error_v > 1.0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: S.ikin(UR5.Slist, UR5.M, np.eye(3)), r"T must have shape \(4, 4\)"),
        (lambda: S.ikin(UR5.Slist, UR5.M, np.eye(4), theta0=[0, 0]), r"theta0 must have shape \(6,\)"),
        (lambda: S.ikin(UR5.Slist, UR5.M, np.eye(4), joint_limits=[[1, -1]] * 6), "low < high"),
        (lambda: S.ik_planar_2r(1, 1, -1, 1), "link lengths must be positive"),
        (lambda: S.ikin_body(BLIST, UR5.M, np.eye(4), [np.nan] * 6), "thetalist0 contains NaN"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
