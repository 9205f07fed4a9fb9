"""Chapter 8: the compiled Lagrangian / Newton-Euler model against the Modern Robotics library and
pinocchio, the book's closed forms, and the identities of mechanics."""

from __future__ import annotations

import modern_robotics as mr
import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import mr_gym.symbolic as S
from mr_gym.symbolic import robots
from mr_gym.symbolic.robots.interop import to_pinocchio
from tests.conftest import rk4
from tests.test_symbolic_parameters import example_8_1


def _states(robot, k=12, seed=0):
    rng = np.random.default_rng(seed)
    n = robot.n
    return rng.uniform(-np.pi, np.pi, (k, n)), rng.normal(scale=2, size=(k, n)), rng.normal(scale=3, size=(k, n))


def _close(a, b, rel=1e-9):
    scale = max(1.0, float(np.abs(b).max()))
    assert np.abs(np.asarray(a) - np.asarray(b)).max() <= rel * scale, (a, b)


def test_against_modern_robotics(robot_and_model):
    r, m = robot_and_model
    Q, QD, QDD = _states(r)
    zero = np.zeros(6)
    for q, qd, qdd in zip(Q, QD, QDD):
        _close(m.mass_matrix(q), mr.MassMatrix(q, r.Mlist, r.Glist, r.Slist))
        _close(m.velocity_forces(q, qd), mr.VelQuadraticForces(q, qd, r.Mlist, r.Glist, r.Slist))
        _close(m.coriolis_matrix(q, qd) @ qd, mr.VelQuadraticForces(q, qd, r.Mlist, r.Glist, r.Slist))
        _close(m.gravity_forces(q), mr.GravityForces(q, r.gravity, r.Mlist, r.Glist, r.Slist))
        _close(
            m.inverse_dynamics(q, qd, qdd), mr.InverseDynamics(q, qd, qdd, r.gravity, zero, r.Mlist, r.Glist, r.Slist)
        )
        tau = mr.InverseDynamics(q, qd, qdd, r.gravity, zero, r.Mlist, r.Glist, r.Slist)
        _close(
            m.forward_dynamics(q, qd, tau), mr.ForwardDynamics(q, qd, tau, r.gravity, zero, r.Mlist, r.Glist, r.Slist)
        )
        _close(m.forward_dynamics(q, qd, tau), qdd, rel=1e-8)
        _close(m.fk(q), mr.FKinSpace(r.M, r.Slist, q))
        _close(m.jacobian_space(q), mr.JacobianSpace(r.Slist, q))
        _close(m.jacobian_body(q), mr.JacobianBody(mr.Adjoint(mr.TransInv(r.M)) @ r.Slist, q))


def test_against_pinocchio(robot_and_model):
    r, m = robot_and_model
    model = to_pinocchio(r)
    data = model.createData()
    Q, QD, QDD = _states(r, seed=1)
    for q, qd, qdd in zip(Q, QD, QDD):
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        _close(m.mass_matrix(q), Mp)
        _close(m.velocity_forces(q, qd) + m.gravity_forces(q), pin.nonLinearEffects(model, data, q, qd))
        _close(m.bias_forces(q, qd), pin.nonLinearEffects(model, data, q, qd))
        _close(m.gravity_forces(q), pin.computeGeneralizedGravity(model, data, q))
        _close(m.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd))
        _close(m.forward_dynamics(q, qd, qdd), pin.aba(model, data, q, qd, qdd))


def test_batches_equal_single_states(robot_and_model):
    r, m = robot_and_model
    Q, QD, QDD = _states(r, k=7, seed=2)
    for name, args in [
        ("fk", (Q,)),
        ("jacobian_space", (Q,)),
        ("jacobian_body", (Q,)),
        ("mass_matrix", (Q,)),
        ("christoffel", (Q,)),
        ("gravity_forces", (Q,)),
        ("coriolis_matrix", (Q, QD)),
        ("velocity_forces", (Q, QD)),
        ("bias_forces", (Q, QD)),
        ("inverse_dynamics", (Q, QD, QDD)),
        ("forward_dynamics", (Q, QD, QDD)),
    ]:
        fn = getattr(m, name)
        batch = fn(*args)
        assert batch.shape[0] == len(Q)
        for b in range(len(Q)):
            np.testing.assert_array_equal(batch[b], fn(*(a[b] for a in args)), err_msg=name)
    np.testing.assert_allclose(m.potential_energy(Q), [m.potential_energy(q) for q in Q])
    np.testing.assert_allclose(m.kinetic_energy(Q, QD), [m.kinetic_energy(q, qd) for q, qd in zip(Q, QD)])


def test_christoffel_symbols_are_those_of_the_mass_matrix(robot_and_model):
    """Gamma_ijk = Gamma_ikj, and Gamma equals 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) with the
    derivatives taken by central differences of M (itself checked against pinocchio above)."""
    r, m = robot_and_model
    Q, _, _ = _states(r, k=4, seed=3)
    h = 1e-6
    for q in Q:
        G = m.christoffel(q)
        np.testing.assert_allclose(G, G.transpose(0, 2, 1), atol=1e-12)
        dM = np.stack(
            [(m.mass_matrix(q + h * e) - m.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(r.n)]
        )  # [k, i, j]
        ref = 0.5 * (
            dM.transpose(1, 2, 0) + dM.transpose(1, 0, 2) - dM.transpose(0, 1, 2).transpose(2, 0, 1).transpose(0, 2, 1)
        )
        # ref[i, j, k] = 1/2 (dM[k, i, j] + dM[j, i, k] - dM[i, j, k])
        ref = 0.5 * (np.einsum("kij->ijk", dM) + np.einsum("jik->ijk", dM) - np.einsum("ijk->ijk", dM))
        np.testing.assert_allclose(G, ref, atol=1e-6)


def test_mdot_minus_2c_is_skew_symmetric_and_m_is_spd(robot_and_model):
    r, m = robot_and_model
    Q, QD, _ = _states(r, k=6, seed=4)
    h = 1e-6
    for q, qd in zip(Q, QD):
        M = m.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0
        Mdot = (m.mass_matrix(q + h * qd) - m.mass_matrix(q - h * qd)) / (2 * h)
        N = Mdot - 2 * m.coriolis_matrix(q, qd)
        np.testing.assert_allclose(N + N.T, 0, atol=1e-6 * max(1, np.abs(Mdot).max()))


def test_undamped_arm_conserves_energy(robot_and_model):
    """Zero torque, RK4, 10 s: |E(t) - E(0)| stays below 1e-6 of the kinetic energy exchanged."""
    r, m = robot_and_model
    rng = np.random.default_rng(5)
    q, qd = rng.uniform(-1, 1, r.n), rng.normal(size=r.n)
    E0 = m.kinetic_energy(q, qd) + m.potential_energy(q)
    tau = np.zeros(r.n)
    drift, kmax = 0.0, 0.0
    for _ in range(1000):  # 1000 x 10 substeps of 1 ms
        q, qd = m.step(q, qd, tau, 0.01, substeps=10, method="rk4")
        K = m.kinetic_energy(q, qd)
        kmax = max(kmax, K)
        drift = max(drift, abs(K + m.potential_energy(q) - E0))
    assert np.all(np.isfinite(q))
    assert drift < 1e-6 * kmax, (drift, kmax)


def test_integrators_against_scipy_and_a_reference_rk4():
    """step() against SciPy's adaptive DOP853 on the compiled forward dynamics: RK4 is 4th order
    (error / 16 when the step halves), semi-implicit Euler 1st order (error / 2); and RK4 equals
    a plain NumPy RK4 of the same steps."""
    from scipy.integrate import solve_ivp

    m = S.compile_model(robots.planar_2r())
    q0, qd0, tau = np.array([0.5, -0.3]), np.array([0.3, -0.2]), np.array([1.0, 0.5])

    def f(x):
        return np.concatenate([x[2:], m.forward_dynamics(x[:2], x[2:], tau)])

    x0 = np.concatenate([q0, qd0])
    ref = solve_ivp(lambda _, x: f(x), (0, 1.0), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errs = {}
    for method in ("rk4", "euler"):
        for sub in (200, 400):
            q, qd = m.step(q0, qd0, tau, 1.0, substeps=sub, method=method)
            errs[method, sub] = np.abs(np.concatenate([q, qd]) - ref).max()
    assert errs["rk4", 400] < 1e-6
    assert 12 < errs["rk4", 200] / errs["rk4", 400] < 22
    assert 1.7 < errs["euler", 200] / errs["euler", 400] < 2.3
    np.testing.assert_array_equal(q0, [0.5, -0.3])  # inputs untouched
    x = rk4(f, x0.copy(), 1.0 / 50, 50)
    q, qd = m.step(q0, qd0, tau, 1.0, substeps=50, method="rk4")
    np.testing.assert_allclose(np.concatenate([q, qd]), x, rtol=1e-13, atol=1e-13)


def _is_zero(e, tol=1e-10):
    """A trigonometric polynomial is identically zero: after expanding sums of angles, substitute
    s_i = sin(theta_i), c_i = cos(theta_i) and reduce modulo s_i^2 + c_i^2 - 1; every remaining
    coefficient must be below tol (floats such as g = 9.81 are inexact)."""
    e = sp.expand(sp.expand_trig(sp.sympify(e)))
    if e == 0:
        return True
    angles = sorted({a.args[0] for a in e.atoms(sp.sin, sp.cos)}, key=str)
    sc = {t: (sp.Dummy(f"s_{t}"), sp.Dummy(f"c_{t}")) for t in angles}
    e = e.subs({sp.sin(t): sc[t][0] for t in angles}).subs({sp.cos(t): sc[t][1] for t in angles})
    gens = [v for t in angles for v in sc[t]] + sorted(e.free_symbols - {v for p in sc.values() for v in p}, key=str)
    rels = [s_**2 + c_**2 - 1 for s_, c_ in sc.values()]
    rem = sp.reduced(e, rels, *gens)[1] if rels else e
    return rem == 0 or all(abs(float(c)) < tol for c in sp.Poly(rem, *gens).coeffs())


def test_book_closed_form_point_mass_2r():
    """M(theta), c and g of the book's 2R arm with point masses at the link ends (ch 8.1.1), term by term."""
    L1, L2, m1, m2, g = sp.Rational(3, 2), sp.Rational(3, 4), 2, sp.Rational(1, 2), sp.Float(9.81)
    r = robots.planar_2r(L1=1.5, L2=0.75, m1=2.0, m2=0.5, point_mass=True)
    d = S.derive(r)
    s2 = sp.sin(d.q[1])
    M_book, c_book, g_book = example_8_1(d.q, d.qd, L1, L2, m1, m2, g)  # the book's expressions, with numbers
    for a, b in [(d.M, M_book), (d.c, c_book), (d.g, g_book)]:
        for x, y in zip(a, b):
            assert _is_zero(x - y), (x, y)
    # Christoffel symbols of the book: Gamma_112 = Gamma_121 = Gamma_122 = -m2 L1 L2 s2, Gamma_211 = m2 L1 L2 s2
    G = d.Gamma
    k = m2 * L1 * L2 * s2
    assert _is_zero(G[0, 0, 1] + k) and _is_zero(G[0, 1, 1] + k) and _is_zero(G[1, 0, 0] - k) and _is_zero(G[1, 1, 1])


def test_lagrangian_and_newton_euler_agree_symbolically():
    """Euler-Lagrange tau, the three forms of the equations of motion and recursive Newton-Euler are one tau."""
    d = S.derive(robots.planar_2r())
    tau = d.tau_newton_euler
    for e in [
        d.euler_lagrange,
        d.equations_of_motion("c"),
        d.equations_of_motion("coriolis"),
        d.equations_of_motion("christoffel"),
    ]:
        for x, y in zip(e, tau):
            assert _is_zero(x - y)
        assert S.identically_zero(e - tau)  # the notebooks' fast check agrees with this test's own


def test_identically_zero_finds_identities_and_rejects_non_identities():
    a, b, w = sp.symbols("a b w", real=True)
    assert S.identically_zero(sp.sin(a + b) - sp.sin(a) * sp.cos(b) - sp.cos(a) * sp.sin(b))
    assert S.identically_zero(sp.Matrix([w**2 * (sp.sin(a) ** 2 + sp.cos(a) ** 2) - w**2, 0]))
    assert S.identically_zero(9.81 * sp.cos(a) * 0.5 - 4.905 * sp.cos(a))  # float round-off is not a difference
    assert not S.identically_zero(sp.sin(a) ** 2 - sp.cos(a) ** 2)
    assert not S.identically_zero(sp.Matrix([0, 1e-6 * sp.cos(b)]))
    d = S.derive(robots.planar_2r(point_mass=True))
    assert not S.identically_zero(d.euler_lagrange - d.tau_newton_euler + sp.Matrix([0, d.qd[0] * 1e-3]))


@pytest.mark.parametrize("name", ["planar_3r", "ur5"])
def test_lagrangian_and_newton_euler_agree_numerically(name):
    """Larger arms: the symbolic Lagrangian equations of motion (and, for the 3R, the Euler-Lagrange
    equations themselves) evaluated by SymEngine against recursive Newton-Euler."""
    import symengine as se

    r = getattr(robots, name)()
    s = S.derive(r).symengine
    args = list(s.q) + list(s.qd) + list(s.qdd)
    exprs = {"coriolis form": list(s.M * s.qdd + s.C * s.qd + s.g), "newton-euler": list(s.tau_newton_euler)}
    if r.n <= 3:  # d/dt dL/dqd - dL/dq differentiates the whole Lagrangian: fine for 3 joints, huge for 6
        exprs["euler-lagrange"] = list(s.euler_lagrange)
    fns = {k: se.Lambdify(args, v, backend="lambda", cse=True) for k, v in exprs.items()}
    Q, QD, QDD = _states(r, k=5, seed=6)
    for q, qd, qdd in zip(Q, QD, QDD):
        x = np.concatenate([q, qd, qdd])
        ref = mr.InverseDynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, r.Glist, r.Slist)
        for _k, fn in fns.items():
            _close(np.ravel(fn(x)), ref, rel=1e-9)


def test_derivation_is_sympy_and_prints_latex():
    d = S.derive(robots.planar_2r(point_mass=True))
    assert isinstance(d.M, sp.MatrixBase) and isinstance(d.Gamma, sp.NDimArray)
    tex = d.latex("M")
    assert r"\cos" in tex and r"\theta_{2}" in tex
    assert r"\dot{\theta}_{1}" in sp.latex(d.c)
    assert isinstance(d.lagrangian, sp.Expr)
    with pytest.raises(ValueError, match="form must be"):
        d.equations_of_motion("hamiltonian")


# --------------------------------------------------------------------------- the library-named functions


def test_library_named_dynamics_functions(ur5):
    r = ur5
    q, qd, qdd = (v[0] for v in _states(r, k=1, seed=7))
    Ftip = np.array([0.1, -0.2, 0.3, 1.0, 2.0, -3.0])
    _close(S.mass_matrix(q, r.Mlist, r.Glist, r.Slist), mr.MassMatrix(q, r.Mlist, r.Glist, r.Slist))
    _close(
        S.vel_quadratic_forces(q, qd, r.Mlist, r.Glist, r.Slist),
        mr.VelQuadraticForces(q, qd, r.Mlist, r.Glist, r.Slist),
    )
    _close(
        S.gravity_forces(q, r.gravity, r.Mlist, r.Glist, r.Slist),
        mr.GravityForces(q, r.gravity, r.Mlist, r.Glist, r.Slist),
    )
    _close(
        S.end_effector_forces(q, Ftip, r.Mlist, r.Glist, r.Slist),
        mr.EndEffectorForces(q, Ftip, r.Mlist, r.Glist, r.Slist),
    )
    _close(
        S.inverse_dynamics(q, qd, qdd, r.gravity, Ftip, r.Mlist, r.Glist, r.Slist),
        mr.InverseDynamics(q, qd, qdd, r.gravity, Ftip, r.Mlist, r.Glist, r.Slist),
    )
    _close(
        S.forward_dynamics(q, qd, qdd, r.gravity, Ftip, r.Mlist, r.Glist, r.Slist),
        mr.ForwardDynamics(q, qd, qdd, r.gravity, Ftip, r.Mlist, r.Glist, r.Slist),
    )


def test_rigid_body_equations():
    """F_b = G_b Vdot_b - [ad_Vb]^T G_b V_b: Euler's equations for the angular part, Newton's for the linear,
    and power V^T F = d/dt (1/2 V^T G V) because ad_V V = 0."""
    rng = np.random.default_rng(8)
    I = np.diag([0.3, 0.5, 0.7])
    m = 2.0
    G = S.robots.spatial_inertia(I, m)
    V, Vd = rng.normal(size=6), rng.normal(size=6)
    F = S.rigid_body_wrench(G, V, Vd)
    w, v, wd, vd = V[:3], V[3:], Vd[:3], Vd[3:]
    np.testing.assert_allclose(F[:3], I @ wd + np.cross(w, I @ w), atol=1e-12)  # Euler
    np.testing.assert_allclose(F[3:], m * (vd + np.cross(w, v)), atol=1e-12)  # Newton, in the body frame
    assert V @ F == pytest.approx(V @ G @ Vd)
    Fs = S.rigid_body_wrench(sp.Matrix(G), sp.Matrix(V), sp.Matrix(Vd))
    np.testing.assert_allclose(np.array(Fs, dtype=float).ravel(), F, atol=1e-12)


# --------------------------------------------------------------------------- robots as data


def test_robot_validation():
    r = robots.planar_2r()
    good = dict(name="x", M=r.M, Slist=r.Slist, Mlist=r.Mlist, Glist=r.Glist)
    S.robots.Robot(**good)
    bad_axis = r.Slist.copy()
    bad_axis[2, 0] = 2.0
    cases = [
        (dict(good, Slist=bad_axis), "not a unit screw axis"),
        (dict(good, Slist=r.Slist[:5]), "Slist must be 6 x n"),
        (dict(good, Mlist=r.Mlist[:2]), r"Mlist must have shape \(3, 4, 4\)"),
        (dict(good, Glist=[-g for g in r.Glist]), "positive mass"),
        (dict(good, Glist=[g + np.diag([-1, 0, 0, 0, 0, 0]) for g in r.Glist]), "not positive semi-definite"),
        (dict(good, M=np.eye(4)), "product of Mlist"),
        (dict(good, q_limits=[[1, -1], [0, 1]]), "low < high"),
        (dict(good, gravity=[0, np.nan, 0]), "gravity contains NaN"),
    ]
    for kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            S.robots.Robot(**kwargs)


def test_ur5_data_matches_the_parameter_sheet(ur5):
    """M = M01 M12 ... M67 (checked on construction) and the home pose of Example 4.5."""
    np.testing.assert_allclose(ur5.M, [[-1, 0, 0, 0.81725], [0, 0, 1, 0.19145], [0, 1, 0, -0.005491], [0, 0, 0, 1]])
    assert ur5.masses.tolist() == [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]
