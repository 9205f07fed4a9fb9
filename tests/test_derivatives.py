"""The derivatives of the dynamics, compiled: inverse dynamics ``(dtau/dq, dtau/dqd, M)`` and forward dynamics
``(dqdd/dq, dqdd/dqd, M^-1)``.

As pinocchio tests its own (``unittest/rnea-derivatives.cpp``, ``aba-derivatives.cpp``): central finite differences
of the compiled ``inverse_dynamics`` / ``forward_dynamics`` (an independent kernel: the derivatives come from the
symbolic Jacobian of the Newton-Euler torques, the differences from the torques themselves) at a tolerance that
follows from the step; ``dtau/dqdd = M`` and ``dqdd/dtau = M^-1``; pinocchio's ``computeRNEADerivatives`` and
``computeABADerivatives`` to 1e-9 relative on the UR5, the Panda, example-robot-data's xArm7 and a URDF arm with a
prismatic joint; repeated calls identical, a batch equal to its states one by one.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.robots.interop import to_pinocchio
from tests.test_urdf import _XARM7, TEST_URDF

ARMS = {
    "planar_2r": robots.planar_2r,
    "ur5": robots.ur5,
    "panda": robots.panda,
    "prismatic_urdf": lambda: robots.from_urdf(TEST_URDF, tip_link="tool"),
}
if _XARM7:
    ARMS["xarm7"] = lambda: robots.from_urdf(_XARM7, tip_link="link7")


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    r = ARMS[request.param]()
    return r, compile_model(r, progress=False)


def _state(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n)


def _central(f, x, h):
    """Central differences ``[i, k] = (f(x + h e_k) - f(x - h e_k))_i / 2h``: error O(h^2 f''') + O(eps f / h)."""
    cols = []
    for k in range(x.size):
        e = np.zeros(x.size)
        e[k] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.array(cols).T


def _close(a, b, rtol):
    """Norm-wise: ``|a - b| <= rtol |b|`` (Frobenius)."""
    assert np.linalg.norm(a - b) <= rtol * np.linalg.norm(b), (np.linalg.norm(a - b) / np.linalg.norm(b), rtol)


@pytest.mark.parametrize("h", [1e-6, 1e-7])
def test_the_derivatives_are_the_finite_differences_of_the_dynamics(arm, h):
    """Each partial against central differences of the compiled dynamics, norm-wise, to ``100 (h^2 + eps / h) s``:
    the truncation and the rounding error of a step ``h``, ``s`` the size of the function and of its slope (their
    norms, at least 1), times ``cond(M)`` for forward dynamics (its solve rounds to that many eps)."""
    r, m = arm

    def check(partial, f, x, cond=1.0):
        size = max(1.0, float(np.linalg.norm(f(x))), float(np.linalg.norm(partial))) * cond
        error = np.linalg.norm(partial - _central(f, x, h))
        assert error <= 100 * (h * h + np.finfo(float).eps / h) * size, (error, size)

    for seed in range(3):
        q, qd, qdd = _state(r.n, seed)
        dq, dqd, M = m.inverse_dynamics_derivatives(q, qd, qdd)
        check(dq, lambda x: m.inverse_dynamics(x, qd, qdd), q)  # noqa: B023
        check(dqd, lambda x: m.inverse_dynamics(q, x, qdd), qd)  # noqa: B023
        check(M, lambda x: m.inverse_dynamics(q, qd, x), qdd)  # noqa: B023
        tau = m.inverse_dynamics(q, qd, qdd)
        aq, aqd, Minv = m.forward_dynamics_derivatives(q, qd, tau)
        cond = np.linalg.cond(M)
        check(aq, lambda x: m.forward_dynamics(x, qd, tau), q, cond)  # noqa: B023
        check(aqd, lambda x: m.forward_dynamics(q, x, tau), qd, cond)  # noqa: B023
        check(Minv, lambda x: m.forward_dynamics(q, qd, x), tau, cond)  # noqa: B023
        assert np.linalg.norm(aq) > 1e-3  # not all zero: the check has something to find


def test_the_torque_and_acceleration_slopes_are_the_mass_matrix_and_its_inverse(arm):
    """``dtau/dqdd = M(q)`` (the same Newton-Euler columns, another common-subexpression pass: to rounding) and
    ``dqdd/dtau = M^-1`` (``M^-1 M = 1``), both symmetric."""
    r, m = arm
    q, qd, qdd = _state(r.n, 5)
    _, _, M = m.inverse_dynamics_derivatives(q, qd, qdd)
    _close(M, m.mass_matrix(q), 1e-13)
    np.testing.assert_array_equal(M, M.T)
    _, _, Minv = m.forward_dynamics_derivatives(q, qd, m.inverse_dynamics(q, qd, qdd))
    _close(Minv @ M, np.eye(r.n), 1e-13 * np.linalg.cond(M))
    _close(Minv, Minv.T, 1e-13 * np.linalg.cond(M))


def test_against_pinocchio(arm):
    """pinocchio's ``computeRNEADerivatives`` and ``computeABADerivatives`` on the same arm (``to_pinocchio``, the
    same joint order and conventions) to 1e-9 relative (norm-wise); its ``M`` and ``M^-1`` hold the upper
    triangle. Where the two models themselves differ (the torques of the xArm7, whose URDF writes ``rpy="1.5708"``,
    agree to about 4e-10), the derivatives may differ by that gap (forward dynamics': times ``cond(M)``)."""
    r, m = arm
    model = to_pinocchio(r)
    data = model.createData()
    for seed in range(3):
        q, qd, qdd = _state(r.n, 10 + seed)
        tau = m.inverse_dynamics(q, qd, qdd)
        gap = np.linalg.norm(tau - pin.rnea(model, data, q, qd, qdd)) / np.linalg.norm(tau)
        dq, dqd, M = m.inverse_dynamics_derivatives(q, qd, qdd)
        pin.computeRNEADerivatives(model, data, q, qd, qdd)
        upper = np.triu(data.M)
        tol = max(1e-9, 10 * gap)
        _close(dq, data.dtau_dq, tol)
        _close(dqd, data.dtau_dv, tol)
        _close(M, upper + np.triu(upper, 1).T, tol)
        tol = max(1e-9, 10 * gap * np.linalg.cond(M))
        aq, aqd, Minv = m.forward_dynamics_derivatives(q, qd, tau)
        pin.computeABADerivatives(model, data, q, qd, tau)
        upper = np.triu(data.Minv)
        _close(aq, data.ddq_dq, tol)
        _close(aqd, data.ddq_dv, tol)
        _close(Minv, upper + np.triu(upper, 1).T, tol)
        assert np.linalg.norm(data.ddq_dq) > 1e-3  # pinocchio computed something


def test_repeated_calls_and_a_batch_give_the_same_numbers(arm):
    """A second call gives bit-identical results, and a batch of four states equals its states one by one; the
    results are fresh arrays each call (the caller may keep them)."""
    r, m = arm
    rng = np.random.default_rng(3)
    Q, QD, X = rng.uniform(-2, 2, (4, r.n)), rng.normal(size=(4, r.n)), rng.normal(size=(4, r.n))
    for method in (m.inverse_dynamics_derivatives, m.forward_dynamics_derivatives):
        first = method(Q[0], QD[0], X[0])
        again = method(Q[0], QD[0], X[0])
        for a, b in zip(first, again, strict=True):
            np.testing.assert_array_equal(a, b)
            assert a is not b and not np.shares_memory(a, b)
        batch = method(Q, QD, X)
        assert all(b.shape == (4, r.n, r.n) for b in batch)
        for i in range(4):
            for a, b in zip(batch, method(Q[i], QD[i], X[i]), strict=True):
                np.testing.assert_array_equal(a[i], b)
        lists = method(Q[1].tolist(), QD[1].tolist(), X[1].tolist())  # lists and read-only arrays too
        for a, b in zip(lists, method(Q[1], QD[1], X[1]), strict=True):
            np.testing.assert_array_equal(a, b)


def test_bad_arguments_name_themselves(arm):
    r, m = arm
    q = np.zeros(r.n)
    with pytest.raises(ValueError, match=r"q must have shape"):
        m.forward_dynamics_derivatives(np.zeros(r.n + 1), q, q)
    with pytest.raises(ValueError, match="tau must have the shape of q"):
        m.forward_dynamics_derivatives(q, q, np.zeros((2, r.n)))
    with pytest.raises(ValueError, match="qdd must have the shape of q"):
        m.inverse_dynamics_derivatives(q, q, np.zeros(r.n + 1))


@pytest.mark.parametrize("method", ["euler", "rk4"])
@pytest.mark.parametrize("substeps", [1, 3])
def test_step_derivatives_are_the_finite_differences_of_the_step(method, substeps):
    """``A``, ``B`` of the env's discrete map (semi-implicit Euler with implicit damping, RK4 with the damping in
    each stage; one and several substeps) against central differences of :meth:`step` itself, and the state of
    ``step_with_derivatives`` bit-identical to ``step``'s; a batch equal to its states one by one."""
    r = robots.ur5()
    m = compile_model(r, progress=False)
    rng = np.random.default_rng(4)
    q, qd, tau = rng.uniform(-2, 2, 6), rng.normal(size=6), 20 * rng.normal(size=6)
    dt, h = 0.01, 1e-6

    def step(x):
        return np.concatenate(m.step(x[:6], x[6:12], x[12:], dt, substeps, method, damping=r.damping))

    x = np.concatenate([q, qd, tau])
    A, B = m.step_derivatives(q, qd, tau, dt, substeps, method, damping=r.damping)
    assert A.shape == (12, 12) and B.shape == (12, 6)
    fd = _central(step, x, h)
    np.testing.assert_allclose(np.hstack([A, B]), fd, rtol=0, atol=1e-7)
    assert np.abs(B).max() > 1e-4 and np.abs(A - np.eye(12)).max() > 1e-3  # the check has something to find
    q1, qd1, _ = m.step_with_derivatives(q, qd, tau, dt, substeps, method, damping=r.damping)
    q2, qd2 = m.step(q, qd, tau, dt, substeps, method, damping=r.damping)
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(qd1, qd2)
    Q, QD, T = rng.uniform(-2, 2, (3, 6)), rng.normal(size=(3, 6)), 20 * rng.normal(size=(3, 6))
    AB = m.step_derivatives(Q, QD, T, dt, substeps, method, damping=r.damping)
    for i in range(3):
        for a, b in zip(AB, m.step_derivatives(Q[i], QD[i], T[i], dt, substeps, method, damping=r.damping),
                        strict=True):  # fmt: skip
            np.testing.assert_array_equal(a[i], b)


def test_step_derivatives_check_their_arguments():
    m = compile_model(robots.planar_2r(), progress=False)
    z = np.zeros(2)
    with pytest.raises(ValueError, match="method must be one of"):
        m.step_derivatives(z, z, z, 0.01, method="midpoint")
    with pytest.raises(ValueError, match="dt must be a positive number"):
        m.step_derivatives(z, z, z, -1.0)
    with pytest.raises(ValueError, match="q, qd and tau must share a shape"):
        m.step_derivatives(z, z, np.zeros(3), 0.01)
    with pytest.raises(ValueError, match="damping must be finite and non-negative"):
        m.step_derivatives(z, z, z, 0.01, damping=[-1, 0])


def test_the_derivatives_template_is_a_real_module():
    """The derivatives template runs on its own with the template's unit model (``M = I``, ``h = 0``, the stand-in
    ``id_partials`` zero): ``dqdd/dtau = 1`` and nothing else moves; its Euler step's ``A`` is that of a double
    integrator."""
    from mr_gym.symbolic.compiler import template_derivatives as t

    n = t.N
    z = np.zeros(n)
    out = [np.empty((n, n)) for _ in range(3)]
    t.forward_dynamics_derivatives_1(z, z, np.ones(n), *out)
    np.testing.assert_array_equal(out[0], 0)
    np.testing.assert_array_equal(out[2], np.eye(n))
    P = np.empty((2 * n, 3 * n))
    t.step_derivatives_1(z.copy(), z.copy(), np.ones(n), z, 0.1, 1, 0, P)
    A, B = P[:, : 2 * n], P[:, 2 * n :]
    np.testing.assert_allclose(A, np.block([[np.eye(n), 0.1 * np.eye(n)], [np.zeros((n, n)), np.eye(n)]]))
    np.testing.assert_allclose(B, np.vstack([0.01 * np.eye(n), 0.1 * np.eye(n)]))
    p = np.ones(10 * n)  # the parametric entry points: the same, and False (nothing computed) for a NaN
    assert t.forward_dynamics_derivatives_p_1(z, z, np.ones(n), p, *out)
    np.testing.assert_array_equal(out[2], np.eye(n))
    P2 = np.empty_like(P)
    assert t.step_derivatives_p_1(z.copy(), z.copy(), np.ones(n), z, p, 0.1, 1, 0, P2)
    np.testing.assert_array_equal(P2, P)
    p[0] = np.nan
    assert not t.inverse_dynamics_derivatives_p_1(z, z, z, p, *out)


@pytest.mark.parametrize("name", ["planar_2r", "ur5", "prismatic_urdf"])
def test_parametric_derivatives_against_pinocchio_with_those_inertias(name):
    """The parametric model's derivatives (``params=``): at other inertias (masses scaled, a payload, a centre of
    mass moved) pinocchio's ``computeRNEADerivatives`` / ``computeABADerivatives`` of a model with those inertias,
    to 1e-9 norm-wise; at the robot's own, the baked model's derivatives; a batch with one vector per state equal to
    its states one by one."""
    from tests.test_parametric import perturbations, pinocchio_with

    r = ARMS[name]()
    m = compile_model(r, progress=False)
    for what, p in perturbations(r).items():
        model = pinocchio_with(r, p)
        data = model.createData()
        for seed in range(2):
            q, qd, qdd = _state(r.n, 20 + seed)
            dq, dqd, M = m.inverse_dynamics_derivatives(q, qd, qdd, params=p)
            pin.computeRNEADerivatives(model, data, q, qd, qdd)
            _close(dq, data.dtau_dq, 1e-9)
            _close(dqd, data.dtau_dv, 1e-9)
            _close(M, np.triu(data.M) + np.triu(data.M, 1).T, 1e-9)
            tau = pin.rnea(model, data, q, qd, qdd)
            aq, aqd, Minv = m.forward_dynamics_derivatives(q, qd, tau, params=p)
            pin.computeABADerivatives(model, data, q, qd, tau)
            tol = 1e-9 * max(1.0, 1e-3 * np.linalg.cond(M))
            _close(aq, data.ddq_dq, tol)
            _close(aqd, data.ddq_dv, tol)
            _close(Minv, np.triu(data.Minv) + np.triu(data.Minv, 1).T, tol)
            if what == "own":  # to 1e-10: the parametric model's chain is the robot's rounded to 12 decimals
                for a, b in zip((dq, dqd, M, aq, aqd, Minv), (*m.inverse_dynamics_derivatives(q, qd, qdd),
                                *m.forward_dynamics_derivatives(q, qd, tau)), strict=True):  # fmt: skip
                    _close(a, b, 1e-10)
    rng = np.random.default_rng(5)
    Q, QD, X = rng.uniform(-2, 2, (3, r.n)), rng.normal(size=(3, r.n)), rng.normal(size=(3, r.n))
    P = np.array(list(perturbations(r).values())[1:])  # one vector per state
    for method in (m.inverse_dynamics_derivatives, m.forward_dynamics_derivatives):
        batch = method(Q, QD, X, params=P)
        shared = method(Q, QD, X, params=P[0])  # one vector for every state
        for i in range(3):
            for a, b, c in zip(batch, method(Q[i], QD[i], X[i], params=P[i]), shared, strict=True):
                np.testing.assert_array_equal(a[i], b)
                if i == 0:
                    np.testing.assert_array_equal(c[0], b)


def test_parametric_step_derivatives_are_the_finite_differences_of_the_parametric_step():
    """``step_derivatives(params=)`` against central differences of ``step(params=)`` (a payload on the UR5),
    its state bit-identical to that step's, and different from the robot's own (the payload is felt)."""
    from tests.test_parametric import perturbations

    r = robots.ur5()
    m = compile_model(r, progress=False)
    p = perturbations(r)["payload"]
    rng = np.random.default_rng(6)
    q, qd, tau = rng.uniform(-2, 2, 6), rng.normal(size=6), 20 * rng.normal(size=6)
    for method in ("euler", "rk4"):

        def step(x):
            return np.concatenate(m.step(x[:6], x[6:12], x[12:], 0.01, 2, method, damping=r.damping, params=p))  # noqa: B023

        A, B = m.step_derivatives(q, qd, tau, 0.01, 2, method, damping=r.damping, params=p)
        np.testing.assert_allclose(np.hstack([A, B]), _central(step, np.concatenate([q, qd, tau]), 1e-6), atol=1e-7)
        _, B0 = m.step_derivatives(q, qd, tau, 0.01, 2, method, damping=r.damping)
        assert np.abs(B - B0).max() > 1e-4  # the payload changes the step's slope
        q1, qd1, _ = m.step_with_derivatives(q, qd, tau, 0.01, 2, method, damping=r.damping, params=p)
        q2, qd2 = m.step(q, qd, tau, 0.01, 2, method, damping=r.damping, params=p)
        np.testing.assert_array_equal(q1, q2)
        np.testing.assert_array_equal(qd1, qd2)


def test_parametric_derivatives_refuse_bad_parameters_by_name():
    m = compile_model(robots.planar_2r(), progress=False)
    z = np.zeros(2)
    p = m.parameters
    with pytest.raises(ValueError, match=r"params must have shape \(20,\)"):
        m.forward_dynamics_derivatives(z, z, z, params=p[:-1])
    bad = p.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"params must be finite; entries \[3\]"):
        m.inverse_dynamics_derivatives(z, z, z, params=bad)
    with pytest.raises(ValueError, match="params must be finite"):
        m.step_derivatives(z, z, z, 0.01, params=bad)
    with pytest.raises(ValueError, match=r"or \(2, 20\) for one vector per state"):
        m.forward_dynamics_derivatives(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), params=np.zeros((3, 20)))
