"""The parametric model: compiled kernels that take the inertial parameters at run time, and the regressor.

Oracles: the baked model (the same robot with its inertias compiled in as constants), pinocchio (``rnea``, ``aba``,
``crba``, ``nonLinearEffects``, ``computeJointTorqueRegressor``) on a model whose link inertias are the given
parameters moved into pinocchio's joint frames, and the Modern Robotics library with ``Glist`` built from the
parameters by :func:`spatial_inertia_from_parameters` (the mathematics of ch 8, eq 8.42).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import modern_robotics as mr
import numpy as np
import pinocchio as pin
import pytest

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.compiler import generate_source, module_path
from mr_gym.symbolic.compiler.cache import kinematic_key
from mr_gym.symbolic.parameters import inertial_parameters, spatial_inertia_from_parameters
from mr_gym.symbolic.robots import Robot
from mr_gym.symbolic.robots.interop import to_pinocchio

ROBOTS = {"planar_2r": robots.planar_2r, "ur5": robots.ur5, "panda": robots.panda}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot_model(request):
    r = ROBOTS[request.param]()
    return r, compile_model(r, progress=False)


@pytest.fixture(scope="module")
def ur5_model():
    r = robots.ur5()
    return r, compile_model(r, progress=False)


def states(n, count, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (count, n)), rng.normal(size=(count, n)), rng.normal(size=(count, n))


def point_mass(m, c):
    """The ten parameters of a point mass ``m`` at ``c`` (I about the origin ``m (c.c 1 - c c^T)``)."""
    c = np.asarray(c, dtype=float)
    inertia = m * (c @ c * np.eye(3) - np.outer(c, c))
    return np.array([m, *(m * c), inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2],
                     inertia[2, 2]])  # fmt: skip


def shifted(link, d):
    """A link's ten parameters with its centre of mass moved by ``d``, its inertia about the centre of mass kept."""
    m, h = link[0], link[1:4]
    c = h / m
    return link - point_mass(m, c) + point_mass(m, c + d)


def perturbations(r):
    """The robot's own parameters, and masses scaled, a payload at the last link, a centre of mass shifted."""
    own = inertial_parameters(r)
    rng = np.random.default_rng(1)
    scaled = own * np.repeat(rng.uniform(0.6, 1.5, r.n), 10)  # each link's m, m c and I scaled together
    payload = own.copy()
    payload[-10:] += point_mass(2.5, [0.03, -0.02, 0.08])
    com = own.copy()
    k = r.n // 2
    com[10 * k : 10 * k + 10] = shifted(own[10 * k : 10 * k + 10], [0.02, -0.05, 0.03])
    return {"own": own, "masses scaled": scaled, "payload": payload, "com shifted": com}


def pinocchio_with(r, params):
    """pinocchio's model of ``r`` (``to_pinocchio``) with each link's inertia replaced by ``params``: its ten
    parameters are about the link frame, which sits in pinocchio's joint frame at the robot's own centre of mass
    (the lever of ``to_pinocchio``'s inertia, the same axes), so they are moved by that placement."""
    model = to_pinocchio(r)
    for i in range(r.n):
        link_in_joint = pin.SE3(np.eye(3), np.asarray(model.inertias[i + 1].lever))
        model.inertias[i + 1] = pin.Inertia.FromDynamicParameters(params[10 * i : 10 * i + 10]).se3Action(link_in_joint)
    return model


def glist(r, params):
    return [spatial_inertia_from_parameters(params[10 * i : 10 * i + 10]) for i in range(r.n)]


def close(a, b, rtol=1e-10):
    scale = max(1.0, float(np.abs(b).max()))
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * scale)


def test_the_robots_own_parameters_give_the_baked_model(robot_model):
    """Every parametric quantity at ``params = inertial_parameters(robot)`` equals the baked kernel's, one state
    and a batch (one vector for every state, and one per state)."""
    r, m = robot_model
    p = m.parameters
    np.testing.assert_array_equal(p, inertial_parameters(r))
    Q, QD, QDD = states(r.n, 6)
    for P in (p, np.tile(p, (len(Q), 1))):
        cases = [("inverse_dynamics", (Q, QD, QDD)), ("mass_matrix", (Q,)), ("gravity_forces", (Q,)),
                 ("velocity_forces", (Q, QD)), ("bias_forces", (Q, QD)), ("forward_dynamics", (Q, QD, QDD)),
                 ("potential_energy", (Q,)), ("kinetic_energy", (Q, QD))]  # fmt: skip
        for name, args in cases:
            f = getattr(m, name)
            close(f(*args, params=P), f(*args))
            close(f(*(a[2] for a in args), params=p), f(*(a[2] for a in args)))
    tau = m.inverse_dynamics(Q[0], QD[0], QDD[0])
    assert m.forward_dynamics(Q[0], QD[0], tau, params=list(p)).shape == (r.n,)  # a list is taken too
    p[0] = -1.0  # a copy: the model's own stay
    np.testing.assert_array_equal(m.parameters, inertial_parameters(r))


@pytest.mark.parametrize("name", ["ur5", "panda", "planar_2r"])
def test_other_parameters_against_pinocchio_and_the_library(name):
    r = ROBOTS[name]()
    m = compile_model(r, progress=False)
    Q, QD, QDD = states(r.n, 4, seed=3)
    for what, p in perturbations(r).items():
        model = pinocchio_with(r, p)
        data = model.createData()
        G = glist(r, p)
        for q, qd, qdd in zip(Q, QD, QDD, strict=True):
            tau = pin.rnea(model, data, q, qd, qdd)
            close(m.inverse_dynamics(q, qd, qdd, params=p), tau, 1e-9)
            close(tau, mr.InverseDynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, G, r.Slist), 1e-9)
            close(m.mass_matrix(q, params=p), pin.crba(model, data, q), 1e-9)  # crba fills the upper triangle
            close(m.mass_matrix(q, params=p), mr.MassMatrix(q, r.Mlist, G, r.Slist), 1e-9)
            close(m.bias_forces(q, qd, params=p), pin.nonLinearEffects(model, data, q, qd), 1e-9)
            close(m.gravity_forces(q, params=p), pin.computeGeneralizedGravity(model, data, q), 1e-9)
            close(m.velocity_forces(q, qd, params=p), mr.VelQuadraticForces(q, qd, r.Mlist, G, r.Slist), 1e-9)
            close(m.forward_dynamics(q, qd, tau, params=p), pin.aba(model, data, q, qd, tau), 1e-8)
            close(m.forward_dynamics(q, qd, tau, params=p), qdd, 1e-8)
            com = pin.centerOfMass(model, data, q)  # U = -m_total g . c_total
            close(m.potential_energy(q, params=p), -sum(p[::10]) * r.gravity @ com, 1e-9)
        if what != "own":  # the model did change
            assert np.abs(m.inverse_dynamics(Q, QD, QDD, params=p) - m.inverse_dynamics(Q, QD, QDD)).max() > 1e-3


def test_a_batch_takes_one_parameter_vector_per_state(ur5_model):
    r, m = ur5_model
    Q, QD, QDD = states(r.n, 5, seed=4)
    P = np.stack([perturbations(r)[k] for k in ("own", "masses scaled", "payload", "com shifted", "own")])
    P[4] *= 1.7
    tau = m.inverse_dynamics(Q, QD, QDD, params=P)
    qdd = m.forward_dynamics(Q, QD, tau, params=P)
    Ms = m.mass_matrix(Q, params=P)
    for b in range(5):
        close(tau[b], m.inverse_dynamics(Q[b], QD[b], QDD[b], params=P[b]))
        close(Ms[b], m.mass_matrix(Q[b], params=P[b]))
    close(qdd, QDD, 1e-8)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_regressor(name):
    """``Y(q, qd, qdd) pi`` is the inverse dynamics at ``pi`` (the robot's own, and others), one state and a batch;
    the numerical rank of ``Y`` stacked over random states is that of pinocchio's stacked
    ``computeJointTorqueRegressor`` (whose link frames are other ones: the same rank)."""
    r = ROBOTS[name]()
    m = compile_model(r, progress=False)
    Q, QD, QDD = states(r.n, 40, seed=6)
    Y = m.regressor(Q, QD, QDD)
    assert Y.shape == (40, r.n, 10 * r.n)
    close(Y @ m.parameters, m.inverse_dynamics(Q, QD, QDD))
    close(m.regressor(Q[0], QD[0], QDD[0]), Y[0])
    for p in perturbations(r).values():
        close(m.regressor(Q[1], QD[1], QDD[1]) @ p, m.inverse_dynamics(Q[1], QD[1], QDD[1], params=p))
    model = to_pinocchio(r)
    data = model.createData()
    ours = Y.reshape(-1, 10 * r.n)
    theirs = np.vstack([pin.computeJointTorqueRegressor(model, data, *x).copy() for x in zip(Q, QD, QDD, strict=True)])
    s_ours, s_theirs = np.linalg.svd(ours, compute_uv=False), np.linalg.svd(theirs, compute_uv=False)
    rank = int(np.sum(s_ours > 1e-9 * s_ours[0]))
    assert rank == int(np.sum(s_theirs > 1e-9 * s_theirs[0]))
    assert s_ours[rank - 1] > 1e-6 * s_ours[0] and s_ours[rank] < 1e-12 * s_ours[0]  # a clear gap
    assert rank < 10 * r.n  # some parameters are not identifiable


def test_step_with_parameters_is_the_step_of_a_robot_with_those_inertias(ur5_model):
    """A robot built with each link's mass and inertia scaled (its centres of mass where they were: a valid
    ``Robot``) steps as the UR5 stepped with those parameters: RK4 and semi-implicit Euler, one arm and a batch."""
    r, m = ur5_model
    s = np.array([1.3, 0.8, 1.1, 1.5, 0.7, 2.0])
    heavier = Robot(name="ur5_heavier", M=r.M, Slist=r.Slist, Mlist=r.Mlist, Glist=r.Glist * s[:, None, None],
                    gravity=r.gravity)  # fmt: skip
    baked = compile_model(heavier, progress=False)
    p = np.repeat(s, 10) * m.parameters
    close(baked.parameters, p)
    Q, QD, TAU = states(r.n, 3, seed=7)
    for method in ("rk4", "euler"):
        got = m.step(Q[0], QD[0], TAU[0] * 5, 0.01, substeps=4, method=method, damping=r.damping, params=p)
        want = baked.step(Q[0], QD[0], TAU[0] * 5, 0.01, substeps=4, method=method, damping=r.damping)
        close(got, want, 1e-9)
        got = m.step(Q, QD, TAU, 0.01, substeps=2, method=method, params=np.tile(p, (3, 1)))
        close(got, baked.step(Q, QD, TAU, 0.01, substeps=2, method=method), 1e-9)
    q, qd = Q[0].copy(), QD[0].copy()
    m.step(q, qd, TAU[0], 0.01, inplace=True, params=p)
    close((q, qd), baked.step(Q[0], QD[0], TAU[0], 0.01), 1e-9)


@pytest.mark.parametrize("method", [0, 1], ids=["euler", "rk4"])
def test_step_rows_p_steps_each_arm_with_its_own_parameters_side_by_side(robot_model, method):
    """``step_rows_p`` (a randomized env's arms with their own inertias, a block of up to ``LANES`` side by side in
    the parametric module's lanes) is ``step_work_p`` of each arm with its own parameters, to rounding, and exactly
    for a block too small for the lanes; an arm's bits do not depend on its lane (the block reversed)."""
    r, m = robot_model
    n, pk = r.n, m.parametric_kernels
    L, least = pk._module.LANES, pk._module.MIN_LANES
    perturbed = list(perturbations(r).values())
    P = np.array([perturbed[i % len(perturbed)] for i in range(L)])
    P *= np.random.default_rng(2).uniform(0.9, 1.1, (L, 1))  # every arm its own
    Q, QD, TAU = states(n, L, seed=3)
    TAU *= np.asarray(r.tau_limits) * 0.3
    B = np.random.default_rng(4).uniform(0, 2, (L, n))
    W = m.kernels["lane_work"]()

    def rows(order, k=L):
        q, qd = Q[order][:k].copy(), QD[order][:k].copy()
        pk["step_rows_p"](q, qd, 0, k, TAU[order], B[order], np.ascontiguousarray(P[order]), 0.01, method, W,
                          np.empty((n, n)), np.empty((9, n)))  # fmt: skip
        return q, qd

    q, qd = rows(np.arange(L))
    alone = Q.copy(), QD.copy()
    for i in range(L):
        pk["step_work_p"](alone[0][i], alone[1][i], TAU[i], B[i], P[i], 0.01, 1, method, np.empty((n, n)),
                          np.empty((9, n)))  # fmt: skip
    close(q, alone[0], 1e-10)
    close(qd, alone[1], 1e-10)
    assert not np.allclose(qd[0], qd[1])  # the arms differ
    back = rows(np.arange(L)[::-1])
    np.testing.assert_array_equal(back[0], q[::-1])
    np.testing.assert_array_equal(back[1], qd[::-1])
    few = rows(np.arange(L), least - 1)
    np.testing.assert_array_equal(few[0], alone[0][: least - 1])
    np.testing.assert_array_equal(few[1], alone[1][: least - 1])


def test_bad_parameters_are_refused_by_name(ur5_model):
    _, m = ur5_model
    p = m.parameters
    q = np.zeros(6)
    Q = np.zeros((3, 6))
    for bad in (p[:-1], np.tile(p, (2, 1)), p.reshape(6, 10), "heavy", [[1.0, 2.0]]):
        with pytest.raises(ValueError, match="params must"):
            m.inverse_dynamics(q, q, q, params=bad)
    for bad in (np.tile(p, (4, 1)), np.tile(p, (2, 1)), p[:30]):
        with pytest.raises(ValueError, match=r"params must have shape \(60,\).*\(3, 60\)"):
            m.forward_dynamics(Q, Q, Q, params=bad)
    for value in (np.nan, np.inf, -np.inf):
        bad = p.copy()
        bad[17] = value
        calls = [(m.forward_dynamics, (q, q, q), bad, r"\[17\]"), (m.mass_matrix, (Q,), bad, r"\[\(0, 17\)\]"),
                 (m.bias_forces, (Q, Q), np.tile(bad, (3, 1)), r"\[\(0, 17\), \(1, 17\), \(2, 17\)\] \(row, index\)"),
                 (m.step, (q, q, q, 0.01), bad, r"\[17\]")]  # fmt: skip
        for f, args, P, where in calls:
            with pytest.raises(ValueError, match=r"params must be finite; entries " + where):
                f(*args, params=P)
    qi, qdi = np.ones(6), np.ones(6)
    with pytest.raises(ValueError, match="params must be finite"):
        m.step(qi, qdi, q, 0.01, inplace=True, params=bad)
    np.testing.assert_array_equal(qi, np.ones(6))  # nothing was stepped
    with pytest.raises(ValueError, match="params must have shape"):
        m.step(Q, Q, Q, 0.01, params=np.tile(p, (2, 1)))


def test_the_parametric_module_is_keyed_by_the_kinematic_chain_alone(tmp_path):
    """A robot that differs only in its inertias, damping, limits or names (a UR5 with heavier links and another
    name; a Panda from a URDF with another link mass) has the same parametric module, text and path, and a fresh
    process loads it warm; another link frame or gravity is another module."""
    ur5 = robots.ur5()
    other = Robot(name="ur5_other", M=ur5.M, Slist=ur5.Slist, Mlist=ur5.Mlist, Glist=ur5.Glist * 1.7,
                  gravity=ur5.gravity, damping=np.full(6, 3.0), tau_limits=np.full(6, 500.0))  # fmt: skip
    assert other.key() != ur5.key() and kinematic_key(other) == kinematic_key(ur5)
    for part in ("parametric", "regressor"):
        assert module_path(other, tmp_path, part) == module_path(ur5, tmp_path, part)
        assert generate_source(other, part=part) == generate_source(ur5, part=part)
    assert module_path(other, tmp_path) != module_path(ur5, tmp_path)
    moved = Robot(name="ur5", M=ur5.M, Slist=ur5.Slist, Mlist=ur5.Mlist, Glist=ur5.Glist, gravity=[0, 0, -9.8])
    assert kinematic_key(moved) != kinematic_key(ur5)
    urdf = (Path(robots.__file__).parent / "descriptions" / "panda.urdf").read_text()
    assert urdf.count('<mass value="3.228604"/>') == 1
    heavy = robots.from_urdf(urdf.replace('<mass value="3.228604"/>', '<mass value="4.5"/>'), base_link="panda_link0",
                             tip_link="panda_hand", name="panda")  # fmt: skip
    panda = robots.panda()
    assert heavy.key() != panda.key() and kinematic_key(heavy) == kinematic_key(panda)

    first = compile_model(ur5, cache=tmp_path, progress=False).parametric_kernels  # writes it, compiles nothing
    child = (
        "from mr_gym.symbolic import compile_model, robots\nfrom mr_gym.symbolic.robots import Robot\n"
        "r = robots.ur5()\n"
        "r = Robot(name='ur5_other', M=r.M, Slist=r.Slist, Mlist=r.Mlist, Glist=r.Glist * 1.7, gravity=r.gravity)\n"
        "print(compile_model(r, progress=True).parametric_kernels.path)\n"
    )
    env = dict(os.environ, MR_GYM_CACHE=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", child], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(first.path) == str(module_path(ur5, tmp_path, "parametric"))
    assert "(parametric)" not in out.stderr and "(core)" in out.stderr  # its own core module derived, not this


def test_a_companion_takes_parametric_kernels(tmp_path, ur5_model):
    """A fused kernel that names ``step_work_p`` in its ``model kernels`` block gets the parametric module's (the
    model's own module has none), and steps each arm with its own parameters as :meth:`step` does."""
    r, m = ur5_model
    template = tmp_path / "fused_p.py"
    template.write_text(
        "import numpy as np\nfrom numba import njit\n\n"
        "# -- model kernels: fk_1, step_work_p --\n"
        "from mr_gym.symbolic.compiler.template import N  # a stand-in\n"
        "# -- end of model kernels --\n\n"
        "SIGNATURES = {'step_all': 'void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], "
        "float64[:, ::1], float64)'}\n\n\n"
        "@njit(cache=True)\n"
        "def step_all(q, qd, tau, b, params, dt):\n"
        "    Mw = np.empty((q.shape[1], q.shape[1]))\n"
        "    k = np.empty((9, q.shape[1]))\n"
        "    for i in range(q.shape[0]):\n"
        "        step_work_p(q[i], qd[i], tau[i], b, params[i], dt, 2, 1, Mw, k)\n"
    )
    kernels = m.companion(template)
    Q, QD, TAU = states(r.n, 3, seed=8)
    P = np.stack([perturbations(r)[k] for k in ("masses scaled", "payload", "com shifted")])
    q, qd = Q.copy(), QD.copy()
    kernels.step_all(q, qd, TAU, r.damping.copy(), P, 0.01)
    close((q, qd), m.step(Q, QD, TAU, 0.01, substeps=2, damping=r.damping, params=P))
    text = kernels.path.read_text()
    assert "import step_work_p" in text and "import fk_1" in text
    other = tmp_path / "fused_nope.py"
    other.write_text(template.read_text().replace("step_work_p --", "nope --"))
    with pytest.raises(KeyError, match="no kernel 'nope' in the model"):
        m.companion(other)


def test_the_parametric_template_is_a_real_module():
    """The parametric entry points run on their own with the template's unit model (``M = I``, ``h = 0``): forward
    dynamics is ``qdd = tau`` whatever the parameters, and a parameter that is not finite is reported, not used."""
    from mr_gym.symbolic.compiler import template_parametric as t

    tau = np.array([0.5, -2.0])
    qdd = np.full(2, 7.0)
    assert t.forward_dynamics_p_1(np.zeros(2), np.zeros(2), tau, np.ones(20), qdd)
    np.testing.assert_array_equal(qdd, tau)
    p = np.ones(20)
    p[3] = np.nan
    qdd[:] = 7.0
    assert not t.forward_dynamics_p_1(np.zeros(2), np.zeros(2), tau, p, qdd)
    np.testing.assert_array_equal(qdd, 7.0)
    q, qd = np.zeros((2, 2)), np.zeros((2, 2))
    assert t.step_p_b(q, qd, np.tile(tau, (2, 1)), np.zeros(2), np.ones((1, 20)), 0.1, 1, 1)
    np.testing.assert_allclose(q, np.tile(0.5 * 0.01 * tau, (2, 1)), rtol=1e-12)  # RK4: exact for constant qdd


def test_a_sparser_parametric_module_reads_only_its_free_parameters(tmp_path, ur5_model):
    """``parametric_kernels_for(free)``: the kernels of a module that reads only the parameters ``free`` (the others
    the constant 0) equal the full parametric module's, and so the baked model's, for every ``params`` that is 0
    outside ``free`` (the nominal pattern with the masses scaled; with a payload on the last link, whose ten
    entries are then all free); the module has fewer operations, another path, and ``free`` is checked."""
    r, _ = ur5_model
    m = compile_model(r, cache=tmp_path, progress=False)
    cases = perturbations(r)
    free = cases["own"] != 0
    assert 0 < free.sum() < free.size  # the UR5's link frames are at the centres of mass, on the principal axes
    with_payload = free.copy()
    with_payload[-10:] = True
    Q, QD, TAU = states(r.n, 4, seed=3)
    for mask, params in ((free, cases["masses scaled"]), (with_payload, cases["payload"])):
        assert not np.any(params[~mask])
        sparse = m.parametric_kernels_for(mask)
        assert sparse.path != m.parametric_kernels.path and sparse.path.name.startswith("mr_model_parametric_")
        P = np.ascontiguousarray(params[None])
        for name, args, shape in (("forward_dynamics", (Q, QD, TAU), (4, r.n)),
                                  ("inverse_dynamics", (Q, QD, TAU), (4, r.n)),
                                  ("mass_matrix", (Q,), (4, r.n, r.n)), ("gravity_forces", (Q,), (4, r.n)),
                                  ("potential_energy", (Q,), (4, 1))):  # fmt: skip
            out = np.empty(shape)
            assert sparse[f"{name}_p_b"](*args, P, out)
            expected = getattr(m, name)(*args, params=params)
            close(out.reshape(expected.shape), expected)
        q, qd = Q.copy(), QD.copy()
        assert sparse.step_p_b(q, qd, TAU, r.damping.copy(), P, 0.01, 2, 1)
        close((q, qd), m.step(Q, QD, TAU, 0.01, substeps=2, damping=r.damping, params=params))
    dense, fewer = (generate_source(r, part="parametric", free=f) for f in (None, free))
    assert fewer.count("*") < 0.75 * dense.count("*")
    assert m.parametric_kernels_for(np.ones(10 * r.n, bool)) is m.parametric_kernels
    for bad in (free[:-1], free.astype(int)):
        with pytest.raises(ValueError, match="free must be a boolean array of shape"):
            m.parametric_kernels_for(bad)
    with pytest.raises(ValueError, match="free applies to the parametric part only"):
        generate_source(r, part="core", free=free)
