"""Symbols where numbers stand (issue 21, item 1) and the symbolic regressor (item 2): the book's Example 8.1 in
its own symbols (eq 8.9-8.11, written out here from the text), the rod model worked by hand, robots with SymPy and
SymEngine symbols, their checks, ``Robot.subs``, and ``derive(robot, parameters="inertial")`` with its regressor
``Y`` against the Modern Robotics library and pinocchio."""

from __future__ import annotations

import pickle

import modern_robotics as mr
import numpy as np
import pinocchio as pin
import pytest
import symengine as se
import sympy as sp

import mr_gym.symbolic as S
from mr_gym.symbolic import robots
from mr_gym.symbolic.parameters import inertial_parameters, spatial_inertia_from_parameters
from mr_gym.symbolic.robots.interop import to_pinocchio
from mr_gym.symbolic.robots.model import MASS_MATRIX_UNCHECKED, UncheckedWarning

L1, L2, L3, m1, m2, m3, g = sp.symbols("L_1 L_2 L_3 m_1 m_2 m_3 g", positive=True)
BOOK_VALUES = {L1: 1.5, L2: 0.75, m1: 2.0, m2: 0.5, g: 9.81}


def _book_2r(point_mass=True):
    return robots.planar_2r(L1=L1, L2=L2, m1=m1, m2=m2, point_mass=point_mass, gravity=(0, -g, 0))


def _states(n, k=5, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (k, n)), rng.normal(scale=2, size=(k, n)), rng.normal(scale=3, size=(k, n))


def _zero(e):
    return sp.simplify(e) == sp.zeros(*e.shape)


def example_8_1(theta, thetadot, L1, L2, m1, m2, g):
    """``M``, ``c`` and ``g`` of the book's Example 8.1, eq 8.9-8.11, as the text writes them (SymPy)."""
    (t1, t2), (td1, td2) = theta, thetadot
    c2, s2 = sp.cos(t2), sp.sin(t2)
    M_book = sp.Matrix(
        [
            [m1 * L1**2 + m2 * (L1**2 + 2 * L1 * L2 * c2 + L2**2), m2 * (L1 * L2 * c2 + L2**2)],
            [m2 * (L1 * L2 * c2 + L2**2), m2 * L2**2],
        ]
    )
    c_book = sp.Matrix([-m2 * L1 * L2 * s2 * (2 * td1 * td2 + td2**2), m2 * L1 * L2 * td1**2 * s2])
    g_book = sp.Matrix([(m1 + m2) * L1 * g * sp.cos(t1) + m2 * g * L2 * sp.cos(t1 + t2), m2 * g * L2 * sp.cos(t1 + t2)])
    return M_book, c_book, g_book


def test_example_8_1_in_the_books_symbols():
    """Example 8.1 (Figure 8.1: masses at the link ends, theta_1 from the x axis, gravity -y), eq 8.9-8.11."""
    d = S.derive(_book_2r())
    M_book, c_book, g_book = example_8_1(d.q, d.qd, L1, L2, m1, m2, g)
    assert _zero(d.M - M_book) and _zero(d.c - c_book) and _zero(d.g - g_book)
    assert S.identically_zero(d.tau_newton_euler - (M_book * d.qdd + c_book + g_book))
    # the derivation's symbols are the ones given, assumptions and all (positive=True survives SymEngine)
    assert {L1, L2, m1, m2, g} == d.M.free_symbols - set(d.q) | d.g.free_symbols - set(d.q)


def test_the_rod_model_worked_by_hand():
    """Uniform rods (radius r = 2 cm): I_zz = m (3 r^2 + L^2) / 12 about the centre, the centre at L / 2, so
    M22 = I2 + m2 L2^2 / 4 = m2 L2^2 / 3 + m2 r^2 / 4, and the parallel-axis and cos terms of M11, M12."""
    d = S.derive(_book_2r(point_mass=False))
    t1, t2 = d.q
    r = sp.Rational(1, 50)
    I1, I2 = (m * (3 * r**2 + L**2) / 12 for m, L in ((m1, L1), (m2, L2)))
    c2 = sp.cos(t2)
    M_hand = sp.Matrix(
        [
            [
                I1 + I2 + m1 * L1**2 / 4 + m2 * (L1**2 + L2**2 / 4 + L1 * L2 * c2),
                I2 + m2 * (L2**2 / 4 + L1 * L2 * c2 / 2),
            ],
            [I2 + m2 * (L2**2 / 4 + L1 * L2 * c2 / 2), I2 + m2 * L2**2 / 4],
        ]
    )
    assert _zero(d.M - M_hand)
    assert sp.expand(d.M[1, 1] - (m2 * L2**2 / 3 + m2 * r**2 / 4)) == 0
    g_hand = sp.Matrix(
        [
            m1 * g * L1 / 2 * sp.cos(t1) + m2 * g * (L1 * sp.cos(t1) + L2 / 2 * sp.cos(t1 + t2)),
            m2 * g * L2 / 2 * sp.cos(t1 + t2),
        ]
    )
    assert _zero(d.g - g_hand)
    assert robots.planar_2r(L1=L1, L2=L2, m1=m1, m2=m2).unchecked == (MASS_MATRIX_UNCHECKED,)  # all decided


def test_the_3r_and_symengine_symbols():
    """planar_3r with symbols: its gravity torque on joint 3 is m3 g L3/2 cos(t1 + t2 + t3) (rod); SymEngine
    symbols give the same robot as SymPy's of the same names."""
    r3 = robots.planar_3r(lengths=(L1, L2, L3), masses=(m1, m2, m3), gravity=(0, -g, 0))
    d = S.derive(r3)
    t = d.q
    assert _zero(d.g[2:, :] - sp.Matrix([m3 * g * L3 / 2 * sp.cos(t[0] + t[1] + t[2])]))
    assert {s.name for s in r3.symbols} == {"L_1", "L_2", "L_3", "m_1", "m_2", "m_3", "g"}
    a, b = se.symbols("L_1 m_1")
    with pytest.warns(UncheckedWarning):  # SymEngine's symbols carry no assumptions: m_1 > 0 undecided
        r_se = robots.planar_2r(L1=a, m1=b, point_mass=True)
    d_se = S.derive(r_se)
    with pytest.warns(UncheckedWarning):
        ref = S.derive(robots.planar_2r(L1=sp.Symbol("L_1"), m1=sp.Symbol("m_1"), point_mass=True))
    assert sp.simplify(d_se.M - ref.M) == sp.zeros(2, 2)


def test_checks_decide_where_they_can_and_say_so_where_not():
    ok = _book_2r()
    assert ok.is_symbolic and ok.unchecked == (MASS_MATRIX_UNCHECKED,)
    base = dict(name="x", M=ok.M, Slist=ok.Slist, Mlist=ok.Mlist)
    with pytest.raises(ValueError, match="positive mass"):  # -m1 < 0 is decided: m1 is positive
        robots.Robot(**base, Glist=[robots.spatial_inertia([0, 0, 0], -m1), ok.Glist[1]])
    m = sp.Symbol("m")  # no sign: accepted, and said so
    with pytest.warns(UncheckedWarning, match="Glist\\[0\\]'s mass m > 0"):
        r = robots.Robot(**base, Glist=[robots.spatial_inertia([0, 0, 0], m), ok.Glist[1]])
    assert r.unchecked == ("Glist[0]'s mass m > 0", MASS_MATRIX_UNCHECKED)
    with pytest.raises(ValueError, match="product of Mlist"):
        robots.Robot(**dict(base, M=ok.M * 2 - np.diag([1, 1, 1, 1])), Glist=ok.Glist)
    with pytest.raises(ValueError, match="triangle inequality"):
        robots.Robot(**base, Glist=[robots.spatial_inertia([m1, m1, 3 * m1], m1), ok.Glist[1]])
    with pytest.raises(ValueError, match="damping must be non-negative"):
        robots.planar_2r(L1=L1, damping=-m1)
    with pytest.raises(ValueError, match="q_limits must be numbers"):
        robots.Robot(**base, Glist=ok.Glist, q_limits=[[-L1, L1], [-1, 1]])
    with pytest.raises(ValueError, match="rename"):
        S.derive(robots.planar_2r(L1=sp.Symbol("theta_1", positive=True)))


def test_what_needs_numbers_says_so_and_subs_gives_them():
    r = _book_2r()
    for call in (r.key, lambda: S.compile_model(r)):
        with pytest.raises(ValueError, match=r"needs a numeric robot.*L_1, L_2, g, m_1, m_2.*robot.subs"):
            call()
    for point_mass in (True, False):
        numeric = _book_2r(point_mass).subs(BOOK_VALUES)
        ref = robots.planar_2r(L1=1.5, L2=0.75, m1=2.0, m2=0.5, point_mass=point_mass)
        assert not numeric.is_symbolic and numeric.name == ref.name and numeric.unchecked == ()
        for k in ("M", "Slist", "Mlist", "Glist", "gravity", "damping"):
            a, b = getattr(numeric, k), getattr(ref, k)
            assert a.dtype == float and not a.flags.writeable and np.allclose(a, b, rtol=1e-15, atol=0), k
    again = pickle.loads(pickle.dumps(r))
    assert (
        again.symbols == r.symbols and again.unchecked == r.unchecked and "symbols=[L_1, L_2, g, m_1, m_2]" in repr(r)
    )
    partial = r.subs({"g": 9.81})
    assert partial.is_symbolic and {s.name for s in partial.symbols} == {"L_1", "L_2", "m_1", "m_2"}
    with pytest.raises(ValueError, match="not among"):
        r.subs({"L_9": 1.0})
    with pytest.raises(ValueError, match="singular"):  # the numeric robot is checked in full
        r.subs({**BOOK_VALUES, m2: 0.0, m1: 0.0})


def test_parameters_argument():
    r = robots.planar_2r()
    assert S.derive(r).parameters is None
    d = S.derive(r, parameters="inertial")
    assert [str(p) for p in d.parameters[:10]] == [
        "m_1", "mc_x_1", "mc_y_1", "mc_z_1", "I_xx_1", "I_xy_1", "I_yy_1", "I_xz_1", "I_yz_1", "I_zz_1"
    ]  # fmt: skip
    assert d.parameters.shape == (20, 1) and d.regressor.shape == (2, 20)
    with pytest.raises(ValueError, match="parameters must be one of"):
        S.derive(r, parameters="base")


@pytest.mark.parametrize("factory", [lambda: robots.planar_2r(point_mass=True), robots.planar_3r, _book_2r])
def test_regressor_times_parameters_is_the_torque_exactly(factory):
    """``Y pi - tau`` identically zero (the Newton-Euler torques of the parametric derivation)."""
    d = S.derive(factory(), parameters="inertial")
    assert S.identically_zero(d.symengine.regressor * d.symengine.parameters - d.symengine.tau_newton_euler)
    # and a plain derivation's regressor is the parametric one's
    assert S.derive(factory()).symengine.regressor == d.symengine.regressor


def _lambdify(face, exprs, params=True):
    args = [*face.q, *face.qd, *face.qdd] + ([*face.parameters] if params else [])
    return se.Lambdify(args, exprs)


@pytest.mark.parametrize("name", ["planar_3r", "ur5"])
def test_parametric_model_against_the_library(name):
    """The parametric model at ``pi = inertial_parameters(robot)`` and at a pi with shifted centres of mass
    (nonzero ``m c``: the potential energy's ``R h`` terms) against the library with the same ``G_i``
    (``InverseDynamics``, ``MassMatrix``, ``GravityForces`` take any spatial inertia in the link frame)."""
    r = getattr(robots, name)()
    face = S.derive(r, parameters="inertial").symengine
    tau, M, grav = (_lambdify(face, e) for e in (face.tau_newton_euler, face.M, face.g))
    rng = np.random.default_rng(1)
    shifted = inertial_parameters(r).reshape(r.n, 10).copy()
    shifted[:, 1:4] = shifted[:, :1] * rng.uniform(-0.05, 0.05, (r.n, 3))  # m c, c up to 5 cm
    for pi in (inertial_parameters(r), shifted.ravel()):
        Glist = [spatial_inertia_from_parameters(pi[10 * i : 10 * i + 10]) for i in range(r.n)]
        for q, qd, qdd in zip(*_states(r.n), strict=True):
            x = np.concatenate([q, qd, qdd, pi])
            ref = mr.InverseDynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, Glist, r.Slist)
            np.testing.assert_allclose(np.ravel(tau(x)), ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(np.reshape(M(x), (r.n, r.n)), mr.MassMatrix(q, r.Mlist, Glist, r.Slist),
                                       rtol=1e-9, atol=1e-9)  # fmt: skip
            np.testing.assert_allclose(np.ravel(grav(x)), mr.GravityForces(q, r.gravity, r.Mlist, Glist, r.Slist),
                                       rtol=1e-9, atol=1e-9)  # fmt: skip


def test_ur5_regressor_numerically_against_the_library_and_pinocchio():
    """``Y(q, qd, qdd) pi`` is the library's ``InverseDynamics``; and ``Y`` is pinocchio's
    ``computeJointTorqueRegressor`` with each link's parameters moved from its link frame into pinocchio's joint
    frame (``to_pinocchio``: the link's axes, its origin on the joint axis at ``p``): ``Y = Y_pin A``, ``A``
    block by block the linear map ``Inertia.se3Action`` of the basis vectors, which checks the column order."""
    r = robots.ur5()
    face = S.derive(r, parameters="inertial").symengine
    Y = _lambdify(face, face.regressor, params=False)
    pi = inertial_parameters(r)
    model = to_pinocchio(r)
    data = model.createData()
    blocks = []
    for i in range(r.n):
        joint_from_link = pin.SE3(np.eye(3), np.asarray(model.inertias[i + 1].lever))  # the link origin at -p
        unit = np.array([1.0, 0, 0, 0, 1, 0, 1, 0, 0, 1])  # a valid inertia: the map is linear, c = h / m is not
        moved = [
            pin.Inertia.FromDynamicParameters(p).se3Action(joint_from_link).toDynamicParameters()
            for p in (unit, *(unit + e for e in np.eye(10)))
        ]
        blocks.append(np.column_stack([col - moved[0] for col in moved[1:]]))
    A = np.zeros((10 * r.n, 10 * r.n))
    for i, B in enumerate(blocks):
        A[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = B
    for q, qd, qdd in zip(*_states(r.n, seed=2), strict=True):
        Yq = np.reshape(Y(np.concatenate([q, qd, qdd])), (r.n, 10 * r.n))
        ref = mr.InverseDynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, r.Glist, r.Slist)
        np.testing.assert_allclose(Yq @ pi, ref, rtol=1e-9, atol=1e-9)
        Y_pin = pin.computeJointTorqueRegressor(model, data, q, qd, qdd)
        np.testing.assert_allclose(Yq, Y_pin @ A, rtol=1e-9, atol=1e-9)
