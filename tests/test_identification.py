"""Inertial parameters, the joint-torque regressor, base parameters and identification (ch 8: tau = Y pi).

Oracles: the Modern Robotics library's ``InverseDynamics`` (the torques of any ``Glist``, the payload's included),
pinocchio's ``Inertia.toDynamicParameters`` (the parameter order) and the rank of its stacked
``computeJointTorqueRegressor`` (the number of base parameters), and the mathematics (derivatives of sinusoids)."""

from __future__ import annotations

import modern_robotics as mr
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mr_gym.symbolic import robots
from mr_gym.symbolic.identification import (
    base_parameters,
    differentiate,
    excitation_trajectory,
    identify,
    identify_payload,
    stacked_regressor,
)
from mr_gym.symbolic.parameters import (
    PARAMETER_NAMES,
    inertial_parameters,
    joint_torque_regressor,
    link_parameters,
    point_mass_parameters,
    spatial_inertia_from_parameters,
)
from mr_gym.symbolic.robots.interop import to_pinocchio
from tests.conftest import joint_angles

ARMS = {"ur5": robots.ur5, "panda": robots.panda, "planar_2r": robots.planar_2r, "planar_3r": robots.planar_3r}


def _library_torques(robot, Glist, q, qd, qdd):
    """The Modern Robotics library's inverse dynamics of ``robot``'s kinematics with inertias ``Glist``, row by row."""
    return np.array([mr.InverseDynamics(a, b, c, robot.gravity, np.zeros(6), robot.Mlist, Glist, robot.Slist)
                     for a, b, c in zip(q, qd, qdd, strict=True)])  # fmt: skip


def _with_parameters(pi):
    return [spatial_inertia_from_parameters(pi[10 * i : 10 * i + 10]) for i in range(len(pi) // 10)]


# --------------------------------------------------------------------------- parameters and the regressor
def test_parameters_are_pinocchios_order_and_frame():
    """pinocchio's ``toDynamicParameters`` of a body with its centre of mass at ``c`` (inertia ``I_c`` about it)
    are ours; our ``G`` of them is the book's ``[Ad_{T_ca}]^T G_c [Ad_{T_ca}]`` (ch 8) about the frame's origin."""
    rng = np.random.default_rng(0)
    m, c = 2.5, rng.normal(size=3) * 0.2
    A = rng.normal(size=(3, 3))
    I_c = A @ A.T + np.eye(3)
    pi = pin.Inertia(m, c, I_c).toDynamicParameters()
    G_c = np.zeros((6, 6))
    G_c[:3, :3], G_c[3:, 3:] = I_c, m * np.eye(3)
    T = np.eye(4)
    T[:3, 3] = -c  # {a}'s origin seen from the centre of mass
    np.testing.assert_allclose(spatial_inertia_from_parameters(pi), mr.Adjoint(T).T @ G_c @ mr.Adjoint(T), atol=1e-12)
    np.testing.assert_allclose(link_parameters(spatial_inertia_from_parameters(pi)), pi, atol=1e-12)
    assert PARAMETER_NAMES[:4] == ("m", "mc_x", "mc_y", "mc_z")


def test_parameter_errors_name_the_argument():
    with pytest.raises(ValueError, match="pi must hold the 10"):
        spatial_inertia_from_parameters(np.ones(9))
    with pytest.raises(ValueError, match="G must be"):
        link_parameters(np.ones((6, 6)))


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_regressor_times_the_parameters_is_the_librarys_inverse_dynamics(name):
    r = ARMS[name]()
    rng = np.random.default_rng(1)
    q, qd, qdd = rng.normal(size=(3, 5, r.n))
    Y = np.stack([joint_torque_regressor(r, *s) for s in zip(q, qd, qdd, strict=True)])
    assert Y.shape == (5, r.n, 10 * r.n)
    np.testing.assert_allclose(Y @ inertial_parameters(r), _library_torques(r, r.Glist, q, qd, qdd), atol=1e-10)
    # any other parameters too: the regressor does not depend on them
    pi = inertial_parameters(r) + 0.05 * rng.normal(size=10 * r.n)
    np.testing.assert_allclose(Y @ pi, _library_torques(r, _with_parameters(pi), q, qd, qdd), atol=1e-10)


@settings(max_examples=25, deadline=None)
@given(joint_angles(6), st.lists(st.floats(-3, 3), min_size=12, max_size=12))
def test_the_ur5_regressor_is_linear_in_the_parameters_everywhere(q, x):
    """``q`` through ``joint_angles``: the library's MatrixExp6 takes an angle under 1e-6 for no rotation (its
    NearZero), so for such a joint it is the oracle that is off, by about the angle times the torque."""
    r = robots.ur5()
    qd, qdd = np.reshape(x, (2, 6))
    tau = mr.InverseDynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, r.Glist, r.Slist)
    scale = max(1.0, np.abs(tau).max())  # round-off grows with the torques
    np.testing.assert_allclose(joint_torque_regressor(r, q, qd, qdd) @ inertial_parameters(r), tau, atol=1e-10 * scale)


# --------------------------------------------------------------------------- base parameters
def _pinocchio_rank(robot, samples, seed=0):
    model = to_pinocchio(robot)
    data = model.createData()
    rng = np.random.default_rng(seed)
    W = [pin.computeJointTorqueRegressor(model, data, rng.uniform(-np.pi, np.pi, robot.n),
                                         *rng.normal(size=(2, robot.n))).copy() for _ in range(samples)]  # fmt: skip
    return np.linalg.matrix_rank(np.vstack(W))


@pytest.mark.parametrize("name", sorted(ARMS))
def test_base_parameters_count_is_pinocchios_rank(name):
    r = ARMS[name]()
    base = base_parameters(r)
    assert base.count == _pinocchio_rank(r, 20 * r.n)
    # W pi = W_base (E pi) for any pi, on states the structure was not found from
    rng = np.random.default_rng(7)
    q, qd, qdd = rng.normal(size=(3, 30, r.n))
    W = stacked_regressor(r, q, qd, qdd)
    pi = rng.normal(size=10 * r.n)
    np.testing.assert_allclose(W[:, base.columns] @ base.of(pi), W @ pi, atol=1e-8 * max(1, np.abs(W @ pi).max()))
    assert len(base.describe()) == base.count


def test_ur5_has_36_base_parameters():
    """The UR5's 60 parameters move its joints in 36 independent combinations (pinocchio's stacked regressor has
    that rank, as the test above checks): m_1 and m_c of the base link never appear alone, and so on."""
    assert base_parameters(robots.ur5()).count == 36


# --------------------------------------------------------------------------- excitation and filtering
def test_excitation_stays_within_limits_and_is_well_conditioned():
    r = robots.ur5()
    best = excitation_trajectory(r, candidates=6, seed=0)
    one = excitation_trajectory(r, candidates=1, seed=0)
    assert np.isfinite(best.condition) and best.condition <= one.condition
    assert best.condition < 100
    t, q, qd, qdd = best.sample(rate=200)
    lo, hi = np.maximum(r.q_limits[:, 0], -np.pi), np.minimum(r.q_limits[:, 1], np.pi)
    assert np.all(q >= lo) and np.all(q <= hi) and np.all(np.abs(qd) <= r.qd_limits)
    # its derivatives are the series' own: central differences of q agree
    dt = t[1] - t[0]
    np.testing.assert_allclose((q[2:] - q[:-2]) / (2 * dt), qd[1:-1], atol=1e-3 * np.abs(qd).max())
    np.testing.assert_allclose((qd[2:] - qd[:-2]) / (2 * dt), qdd[1:-1], atol=1e-3 * np.abs(qdd).max())
    # periodic: the end meets the start
    np.testing.assert_allclose(best(best.period)[0], best(0.0)[0], atol=1e-9)


def test_differentiate_recovers_the_derivatives_of_a_noisy_sinusoid():
    dt = 0.01
    t = np.arange(0, 10, dt)
    rng = np.random.default_rng(0)
    q = np.column_stack([np.sin(2 * t), 0.5 * np.cos(3 * t)])
    noisy = q + 1e-4 * rng.normal(size=q.shape)
    _, qd, qdd = differentiate(noisy, dt, window=0.15)
    inner = slice(20, -20)
    qd_true = np.column_stack([2 * np.cos(2 * t), -1.5 * np.sin(3 * t)])
    qdd_true = np.column_stack([-4 * np.sin(2 * t), -4.5 * np.cos(3 * t)])
    assert np.abs(qd - qd_true)[inner].max() < 0.01
    assert np.abs(qdd - qdd_true)[inner].max() < 0.2
    with pytest.raises(ValueError, match="window"):
        differentiate(noisy, dt, window=0.01)
    with pytest.raises(ValueError, match="dt must be positive"):
        differentiate(noisy, 0.0)


# --------------------------------------------------------------------------- identification on simulated data
def _measured(robot, Glist_true, traj, rate=100.0, noise=0.01, seed=0):
    """What a lab records along ``traj``: positions (with encoder noise) filtered to speeds and accelerations, and
    torques from the true arm (the library's inverse dynamics) with ``noise`` (relative) Gaussian noise."""
    _, q, qd, qdd = traj.sample(rate)
    tau = _library_torques(robot, Glist_true, q, qd, qdd)
    rng = np.random.default_rng(seed)
    tau_noisy = tau + noise * tau.std(axis=0) * rng.normal(size=tau.shape)
    q_meas = q + 1e-5 * rng.normal(size=q.shape)
    qf, qdf, qddf = differentiate(q_meas, 1 / rate, window=0.1)
    keep = slice(10, -10)  # the filter's edges
    return qf[keep], qdf[keep], qddf[keep], tau_noisy[keep]


@pytest.fixture(scope="module")
def ur5_trajectories():
    r = robots.ur5()
    return r, excitation_trajectory(r, candidates=4, seed=0), excitation_trajectory(r, candidates=1, seed=11)


def _held_out_error(r, result, Glist_true, held_out):
    _, q, qd, qdd = held_out.sample(50.0)
    truth = _library_torques(r, Glist_true, q, qd, qdd)
    pred = result.predict(r, q, qd, qdd)
    return np.sqrt(np.mean((pred - truth) ** 2)) / np.sqrt(np.mean(truth**2))


@pytest.mark.parametrize("physical", [False, True])
def test_identify_predicts_held_out_torques_within_2_percent(ur5_trajectories, physical):
    r, excite, held_out = ur5_trajectories
    rng = np.random.default_rng(3)
    pi_true = inertial_parameters(r) * (1 + 0.2 * rng.uniform(-1, 1, 60))  # an arm 20 % off its data sheet
    pi_true[-10:] += point_mass_parameters(1.5, np.asarray(r.Mlist[6])[:3, 3])
    G_true = _with_parameters(pi_true)
    result = identify(r, *_measured(r, G_true, excite), physical=physical)
    assert _held_out_error(r, result, G_true, held_out) < 0.02
    if physical:  # every link a physical body: positive mass, positive-definite pseudo-inertia
        for i in range(6):
            m, h, I = result.parameters[10 * i], result.parameters[10 * i + 1 : 10 * i + 4], None
            p = result.parameters[10 * i + 4 : 10 * i + 10]
            I = np.array([[p[0], p[1], p[3]], [p[1], p[2], p[4]], [p[3], p[4], p[5]]])
            J = np.zeros((4, 4))
            J[:3, :3], J[:3, 3], J[3, :3], J[3, 3] = 0.5 * np.trace(I) * np.eye(3) - I, h, h, m
            assert m > 0 and np.linalg.eigvalsh(J).min() > 0


def test_the_nominal_model_misses_what_identification_finds(ur5_trajectories):
    """The test above can fail: the data-sheet model itself is far off the same held-out torques."""
    r, excite, held_out = ur5_trajectories
    pi_true = inertial_parameters(r)
    pi_true[-10:] += point_mass_parameters(1.5, np.asarray(r.Mlist[6])[:3, 3])
    G_true = _with_parameters(pi_true)
    nominal = identify(r, *_measured(r, r.Glist, excite, noise=0.0))
    assert _held_out_error(r, nominal, G_true, held_out) > 0.02


@pytest.mark.parametrize("mass", [0.5, 1.25, 3.0])
def test_identify_payload_finds_the_mass_within_2_percent(ur5_trajectories, mass):
    r, excite, _ = ur5_trajectories
    pi_true = inertial_parameters(r)
    pi_true[-10:] += point_mass_parameters(mass, np.asarray(r.Mlist[6])[:3, 3])  # at the tool frame's origin
    q, qd, qdd, tau = _measured(r, _with_parameters(pi_true), excite, seed=int(mass * 10))
    assert identify_payload(r, q, qd, qdd, tau, damping=0.0).mass == pytest.approx(mass, rel=0.02)
    data = (q, qd, qdd, tau + r.damping * qd)  # motor torques: the joints' viscous friction too (the default)
    assert identify_payload(r, *data).mass == pytest.approx(mass, rel=0.02)
    full = identify_payload(r, *data, full=True)
    assert full.mass == pytest.approx(mass, rel=0.02)
    assert np.linalg.norm(full.com) < 0.02  # metres from the tool frame's origin


def test_identification_errors_name_the_argument():
    r = robots.planar_2r()
    q = np.zeros((5, 2))
    with pytest.raises(ValueError, match="q must have shape"):
        identify(r, np.zeros((5, 3)), q, q, q)
    with pytest.raises(ValueError, match="tau must be"):
        identify(r, q, q, q, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="qd contains NaN"):
        identify(r, q, np.full((5, 2), np.nan), q, q)
    with pytest.raises(ValueError, match="fewer than the"):
        identify(r, q[:2], q[:2], q[:2], q[:2])
    with pytest.raises(ValueError, match="offset must be"):
        identify_payload(r, q, q, q, q, offset=(0.0, 0.0))
    with pytest.raises(ValueError, match="harmonics must be"):
        excitation_trajectory(r, harmonics=0)
    with pytest.raises(ValueError, match="period must be"):
        excitation_trajectory(r, period=-1.0)
    point = robots.planar_2r(point_mass=True)  # point masses: no pseudo-inertia is positive definite
    rng = np.random.default_rng(0)
    Q = rng.normal(size=(20, 2))
    with pytest.raises(ValueError, match="prior: link 1"):
        identify(point, Q, Q, Q, Q, physical=True)


def test_a_symbolic_robots_parameters_are_its_expressions():
    import sympy as sp

    L1, L2, m1, m2 = sp.symbols("L1 L2 m1 m2", positive=True)
    r = robots.planar_2r(L1=L1, L2=L2, m1=m1, m2=m2)
    pi = inertial_parameters(r)
    assert pi.shape == (20, 1) and pi[0] == m1 and pi[10] == m2
    for i in range(2):
        G = sp.Matrix(spatial_inertia_from_parameters(list(pi[10 * i : 10 * i + 10])))
        assert sp.simplify(G - sp.Matrix(r.Glist[i])) == sp.zeros(6, 6)
    numeric = robots.planar_2r()
    values = {L1: 1.0, L2: 1.0, m1: 1.0, m2: 1.0}  # planar_2r's own numbers (its M[0, 3] is L1 + L2)
    assert np.allclose(np.array(pi.subs(values), dtype=float).ravel(), inertial_parameters(numeric))


@pytest.mark.parametrize("physical", [False, True])
def test_identify_finds_the_joints_viscous_damping(ur5_trajectories, physical):
    """Motor torques are ``Y pi + B qd``: with ``damping=True`` the fit finds ``B`` too (within 5 % of the largest)."""
    r, excite, held_out = ur5_trajectories
    b_true = np.array([2.0, 1.5, 1.0, 0.4, 0.3, 0.2])
    q, qd, qdd, tau = _measured(r, r.Glist, excite)
    tau = tau + b_true * qd
    result = identify(r, q, qd, qdd, tau, physical=physical, damping=True)
    assert np.abs(result.damping - b_true).max() < 0.05 * b_true.max()
    assert identify(r, q, qd, qdd, tau).damping is None
    _, q2, qd2, qdd2 = held_out.sample(50.0)
    truth = _library_torques(r, r.Glist, q2, qd2, qdd2) + b_true * qd2
    err = np.sqrt(np.mean((result.predict(r, q2, qd2, qdd2) - truth) ** 2)) / np.sqrt(np.mean(truth**2))
    assert err < 0.02


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_compiled_models_base_parameters_are_the_references(name):
    """``model.base_parameters()`` (the compiled regressor) finds pinocchio's rank and the NumPy reference's
    combinations: the pivots may differ where columns tie, the identifiable subspace (the row space of ``E``) not."""
    from mr_gym.symbolic import compile_model

    r = ARMS[name]()
    compiled = compile_model(r, progress=False).base_parameters()
    reference = base_parameters(r)
    assert compiled.count == reference.count == _pinocchio_rank(r, 20 * r.n)
    both = np.vstack([compiled.E, reference.E])
    assert np.linalg.matrix_rank(both, tol=1e-6 * np.abs(both).max()) == compiled.count
