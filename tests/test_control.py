"""Controllers on the derivatives: the symbolic linearization, LQR and iLQR.

Oracles: Example 8.1's closed-form ``M`` and ``g`` of the book's point-mass 2R arm (written out here, not taken
from the derivation), the compiled forward-dynamics derivatives, the discrete Riccati equation itself, the compiled
step (an iLQR trajectory is replayed through it), and Crocoddyl's box-FDDP on the same problem.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from mr_gym.symbolic import compile_model, derive, robots
from mr_gym.symbolic.control import PoseCost, ilqr, lqr

L1, L2, m1, m2, g = sp.symbols("L1 L2 m1 m2 g", positive=True)


def _book_2r():
    return robots.planar_2r(L1=L1, L2=L2, m1=m1, m2=m2, point_mass=True, gravity=(0, -g, 0))


def test_the_2r_arm_about_upright_in_the_books_symbols():
    """About upright (``q = (pi/2, 0)``, at rest, holding torque 0) the linearization is
    ``A = [[0, 1], [-M^-1 dg/dq, 0]]``, ``B = [[0], [M^-1]]`` with Example 8.1's ``M(q2 = 0) = [[m1 L1^2 + m2 (L1 +
    L2)^2, m2 L2 (L1 + L2)], [., m2 L2^2]]`` and ``dg/dq = -g [[(m1 + m2) L1 + m2 L2, m2 L2], [m2 L2, m2 L2]]``
    (from ``g1 = (m1 + m2) g L1 cos q1 + m2 g L2 cos(q1 + q2)``, ``g2 = m2 g L2 cos(q1 + q2)``); no velocity
    terms at rest. Upright is unstable: an eigenvalue of ``A`` is real and positive for any positive lengths and
    masses; hanging oscillates (purely imaginary eigenvalues)."""
    A, B = derive(_book_2r()).linearize([sp.pi / 2, 0])
    M = sp.Matrix([[m1 * L1**2 + m2 * (L1 + L2) ** 2, m2 * L2 * (L1 + L2)], [m2 * L2 * (L1 + L2), m2 * L2**2]])
    dg = -g * sp.Matrix([[(m1 + m2) * L1 + m2 * L2, m2 * L2], [m2 * L2, m2 * L2]])
    assert sp.simplify(A[2:, :2] + M.inv() * dg) == sp.zeros(2, 2)
    assert A[2:, 2:] == sp.zeros(2, 2) and A[:2, :2] == sp.zeros(2, 2) and A[:2, 2:] == sp.eye(2)
    assert sp.simplify(B[2:, :] - M.inv()) == sp.zeros(2, 2) and B[:2, :] == sp.zeros(2, 2)
    values = {L1: 1.0, L2: 0.7, m1: 1.3, m2: 0.6, g: 9.81}
    up = np.linalg.eigvals(np.array(A.subs(values), dtype=float))
    assert up.real.max() > 1.0
    down, _ = derive(_book_2r()).linearize([-sp.pi / 2, 0])
    hang = np.linalg.eigvals(np.array(down.subs(values), dtype=float))
    np.testing.assert_allclose(hang.real, 0, atol=1e-9)


def test_the_symbolic_linearization_is_the_compiled_derivatives():
    """With numbers, at a state that moves (``qd0 != 0``, ``tau0`` not the holding torque) and for the rod arm
    (not the point masses), the closed form equals the compiled ``forward_dynamics_derivatives``."""
    r = robots.planar_2r()
    q0, qd0, tau0 = [0.3, -0.8], [0.5, -1.2], [2.0, -1.0]
    A, B = derive(r).linearize([sp.Float(v) for v in q0], qd0, tau0)
    aq, aqd, Minv = compile_model(r, progress=False).forward_dynamics_derivatives(q0, qd0, tau0)
    A = np.array(A, dtype=float)
    np.testing.assert_allclose(A[2:, :2], aq, atol=1e-10)
    np.testing.assert_allclose(A[2:, 2:], aqd, atol=1e-10)
    np.testing.assert_allclose(np.array(B, dtype=float)[2:], Minv, atol=1e-12)
    with pytest.raises(ValueError, match="q0 must have 2 entries"):
        derive(r).linearize([0.0])


def test_lqr_solves_the_riccati_equation_and_stabilises():
    """``P`` satisfies the discrete algebraic Riccati equation, ``K = (R + B^T P B)^-1 B^T P A``, and
    ``A - B K`` has every eigenvalue inside the unit circle, about the 2R arm's unstable upright."""
    r = robots.planar_2r(damping=0.0)
    m = compile_model(r, progress=False)
    q0 = np.array([np.pi / 2, 0.0])
    A, B = m.step_derivatives(q0, np.zeros(2), m.gravity_forces(q0), 0.01, method="rk4")
    assert np.abs(np.linalg.eigvals(A)).max() > 1.0  # upright: the open loop is unstable
    Q, R = np.diag([10, 10, 1, 1.0]), 0.1 * np.eye(2)
    K, P = lqr(A, B, Q, R)
    riccati = A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q
    np.testing.assert_allclose(P, riccati, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(K, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), rtol=1e-12)
    assert np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0
    for bad, match in (((A[:3], B, Q, R), "A must be square"), ((A, B[:3], Q, R), "B must have 4 rows"),
                       ((A, B, Q, -R), "R must be positive definite"), ((A, B, -Q, R), "Q must be positive semi"),
                       ((A, B, Q[:2], R), "Q must be a finite 2-D matrix of shape")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            lqr(*bad)


def test_lqr_balances_the_2r_arm_upright_in_the_compiled_step():
    """The LQR gains of the linearization hold the real (nonlinear, compiled RK4) arm upright from 0.1 rad off,
    torques within the limits: the state converges to upright."""
    r = robots.planar_2r(damping=0.0)
    m = compile_model(r, progress=False)
    up = np.array([np.pi / 2, 0.0])
    hold = m.gravity_forces(up)
    A, B = m.step_derivatives(up, np.zeros(2), hold, 0.01)
    K, _ = lqr(A, B, np.diag([10, 10, 1, 1.0]), 0.1 * np.eye(2))
    q, qd = up + np.array([0.1, -0.1]), np.zeros(2)
    for _ in range(500):
        tau = np.clip(hold - K @ np.concatenate([q - up, qd]), -r.tau_limits, r.tau_limits)
        q, qd = m.step(q, qd, tau, 0.01)
    assert np.abs(q - up).max() < 1e-4 and np.abs(qd).max() < 1e-3


@pytest.fixture(scope="module")
def ur5_reach():
    r = robots.ur5()
    m = compile_model(r, progress=False)
    q0 = np.asarray(r.home, dtype=float)
    target = m.fk(q0 + np.array([0.5, -0.4, 0.6, 0.3, -0.5, 0.4]))
    return r, m, q0, PoseCost(m, target, q0)


def test_ilqr_reaches_the_pose_its_cost_falling_every_iteration(ur5_reach):
    """iLQR from rest: every accepted iteration lowers the cost, the trajectory it returns is the compiled
    step's own (replayed: bit-identical), within the torque limits, and it ends within 1 mm and 1 mrad of the
    target pose, nearly at rest."""
    r, m, q0, cost = ur5_reach
    res = ilqr(m, q0, np.zeros(6), cost, 100, 0.01, tau_limits=r.tau_limits)
    assert res.converged and len(res.costs) >= 3
    assert np.all(np.diff(res.costs) < 0)
    q, qd = q0.copy(), np.zeros(6)
    for t in range(100):
        q, qd = m.step(q, qd, res.tau[t], 0.01, method="euler")
        np.testing.assert_array_equal(q, res.q[t + 1])
        np.testing.assert_array_equal(qd, res.qd[t + 1])
    assert np.all(np.abs(res.tau) <= r.tau_limits)
    e_p, e_r = cost.errors(res.q[-1])
    assert np.linalg.norm(e_p) < 1e-3 and np.linalg.norm(e_r) < 1e-3 and np.abs(res.qd[-1]).max() < 0.05


def test_ilqr_keeps_tight_torque_limits(ur5_reach):
    """Limits the unconstrained solution would break (a third of its largest torque on each joint) are met, and
    the solution is another trajectory of the step."""
    _, m, q0, cost = ur5_reach
    free = ilqr(m, q0, np.zeros(6), cost, 100, 0.01)
    limits = np.abs(free.tau).max(axis=0) / 3
    tight = ilqr(m, q0, np.zeros(6), cost, 100, 0.01, tau_limits=limits, tau_init=np.zeros((100, 6)))
    assert np.all(np.abs(tight.tau) <= limits + 1e-12)
    assert np.any(np.isclose(np.abs(tight.tau), limits))  # some are active
    assert tight.cost > free.cost and np.all(np.diff(tight.costs) < 0)


def test_ilqr_finds_crocoddyls_optimum(ur5_reach):
    """Crocoddyl's box-FDDP (pinocchio's ABA and its derivatives; its residual cost models) on the same problem
    reaches the same cost, within 1e-4; Crocoddyl's own cost of our trajectory is ours (the same problem)."""
    pytest.importorskip("crocoddyl")
    from benchmarks.derivatives import crocoddyl_problem, solve_crocoddyl

    r, m, q0, cost = ur5_reach
    res = ilqr(m, q0, np.zeros(6), cost, 100, 0.01, tau_limits=r.tau_limits)
    problem = crocoddyl_problem(r, cost, q0)
    _, croc_cost, *_ = solve_crocoddyl(problem, np.tile(m.gravity_forces(q0), (100, 1)))
    assert abs(res.cost - croc_cost) <= 1e-4 * croc_cost
    X = np.hstack([res.q, res.qd])
    assert problem.calc(list(X), list(res.tau)) == pytest.approx(res.cost, rel=1e-9)


def test_ilqr_checks_its_arguments(ur5_reach):
    _, m, q0, cost = ur5_reach
    with pytest.raises(ValueError, match="q0 and qd0 must have shape"):
        ilqr(m, q0[:3], np.zeros(6), cost, 10, 0.01)
    with pytest.raises(ValueError, match="horizon must be a positive integer"):
        ilqr(m, q0, np.zeros(6), cost, 0, 0.01)
    with pytest.raises(ValueError, match="tau_init must have shape"):
        ilqr(m, q0, np.zeros(6), cost, 10, 0.01, tau_init=np.zeros((9, 6)))
    with pytest.raises(ValueError, match=r"tau_limits must be non-negative \(0: a passive joint\), not all 0"):
        ilqr(m, q0, np.zeros(6), cost, 10, 0.01, tau_limits=0.0)
    with pytest.raises(ValueError, match="tau_limits must be non-negative"):
        ilqr(m, q0, np.zeros(6), cost, 10, 0.01, tau_limits=[1, 1, 1, 1, 1, -1])
    with pytest.raises(ValueError, match="target must be a finite 4 x 4 pose"):
        PoseCost(m, np.eye(3), q0)
    with pytest.raises(ValueError, match="w_torque must be positive"):
        PoseCost(m, np.eye(4), q0, w_torque=0.0)


def test_the_example_plans_and_replays_a_reach():
    """``python examples/ilqr_reach.py`` as a user runs it, in a fresh process: it converges and its replayed
    plan ends on the pose."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "examples" / "ilqr_reach.py"), "ur5"], capture_output=True,
                         text=True, timeout=600, check=True).stdout  # fmt: skip
    position, rotation = map(float, re.search(r"final errors ([\d.]+) mm, ([\d.]+) mrad", out).groups())
    assert position < 1.0 and rotation < 1.0, out
    assert "iteration   1" in out


def test_the_planned_reacher_reaches_in_the_env():
    """``baselines.PlannedReacher``: an iLQR plan through ``mr/ReachUR5-v0``'s own physics each episode, tracked in
    the env with its gains, reaches every one of 10 seeded targets; it refuses velocity control."""
    from mr_gym.envs import baselines

    res = baselines.evaluate("mr/ReachUR5-v0", baselines.PlannedReacher, episodes=10)
    assert res["success_rate"] == 1.0, res
    import gymnasium as gym

    with pytest.raises(ValueError, match="control='torque'"):
        baselines.PlannedReacher(gym.make("mr/ReachUR5-v0", control="velocity"))
