"""Chapter 2: Grübler's formula and Pfaffian constraints."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import mr_gym.symbolic as S
from tests.conftest import rk4


@pytest.mark.parametrize(
    ("key", "dof"),
    [
        ("four-bar", 1),
        ("slider-crank", 1),
        ("planar 5R", 2),
        ("stephenson six-bar", 1),
        ("stewart-gough", 6),
        ("delta", 15),
    ],
)
def test_grubler_on_the_books_mechanisms(key, dof):
    """The counts the book derives (ch 2.2.3); the Delta's 15 include 12 internal freedoms."""
    assert S.MECHANISMS[key].dof == dof


def test_grubler_by_hand():
    assert S.grubler(N=4, J=4, f=1, m=3) == 3 * (4 - 1 - 4) + 4
    assert S.grubler(7, 6, [1] * 6, 6) == 6  # a 6R open chain
    assert S.grubler(3, 3, [1, 1, 1], 3) == 0  # a triangle of R joints is a structure


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((4, 4, 1, 4), "m must be 3"),
        ((4, 4, [1, 1], 3), "one freedom per joint"),
        ((4, 2, [1, 7], 3), "in 1..3"),
        ((0, 1, 1, 3), "N"),
    ],
)
def test_grubler_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        S.grubler(*args)


def _closed_four_bar(L, th1):
    """A consistent configuration: solve the loop for theta2..theta4 given theta1 (numerically)."""
    L1, L2, L3, L4 = L
    # joint 1 at the origin, link 4 is ground from (L1..)?  Place the chain: p1 = L1 e^{i th1}.
    p1 = L1 * np.exp(1j * th1)
    # the ground link ends at g = -L4 (closing back to the origin along the x axis)
    g = -L4 + 0j
    # find the elbow p2 on the circle |p2 - p1| = L2 with |g - p2| = L3
    d = abs(g - p1)
    a = (L2**2 - L3**2 + d**2) / (2 * d)
    h = np.sqrt(L2**2 - a**2)
    p2 = p1 + a * (g - p1) / d + 1j * h * (g - p1) / d
    angles = np.angle([p1, p2 - p1, g - p2, -g])
    th = np.diff(np.concatenate([[0.0], np.unwrap(angles)]))
    th[3] = 2 * np.pi - th[:3].sum()
    return th


def test_four_bar_pfaffian_constraints_hold_along_a_motion():
    """A(theta) = dg/dtheta from the loop closure; A theta_dot = 0 keeps the loop closed (ch 2.4)."""
    L = (1.0, 2.0, 1.8, 2.2)
    g, th, _ = S.four_bar_loop_closure(L)
    A = S.pfaffian_constraints(g, th)
    assert A.shape == (3, 4)
    assert sp.simplify(A[2, :] - sp.Matrix([[1, 1, 1, 1]])) == sp.zeros(1, 4)
    g_f = sp.lambdify([th], g)
    A_f = sp.lambdify([th], A)
    theta = _closed_four_bar(L, 0.6)
    assert np.abs(np.array(g_f(theta), float)).max() < 1e-9
    # move along the one-dimensional null space of A (RK4, a consistent sign): the loop stays closed
    ref = np.array([1.0, 0, 0, 0])

    def flow(t):
        ns = np.linalg.svd(np.array(A_f(t), float))[2][-1]
        return ns if ns @ ref >= 0 else -ns

    theta = rk4(flow, theta, 5e-3, 100)
    assert np.abs(np.array(g_f(theta), float)).max() < 1e-9
    # and a velocity outside the null space violates the constraint
    assert np.abs(np.array(A_f(theta), float) @ np.array([1.0, 0, 0, 0])).max() > 0.1


def test_pfaffian_needs_theta():
    x = sp.symbols("x")
    with pytest.raises(ValueError, match="does not depend on theta"):
        S.pfaffian_constraints([x], sp.symbols("a b"))
