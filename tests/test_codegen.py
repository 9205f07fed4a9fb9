"""The compiler: disk cache (cold, warm, concurrent, corrupt), pickling, shapes and errors."""

from __future__ import annotations

import copy
import os
import pickle
import re
import subprocess
import sys

import numpy as np
import pytest

import mr_gym.symbolic as S
from mr_gym.symbolic import compiler, robots

# A child process: compile planar_3r in $MR_GYM_CACHE and print a fingerprint of its numbers.
CHILD = """
import numpy as np, sys
from mr_gym.symbolic import compile_model, robots
m = compile_model(robots.planar_3r())
rng = np.random.default_rng(0)
q, qd, tau = rng.normal(size=(3, 3))
out = np.concatenate([m.mass_matrix(q).ravel(), m.christoffel(q).ravel(), m.forward_dynamics(q, qd, tau)])
sys.stdout.write(out.tobytes().hex())
"""


def _child(cache, *, wait=True):
    env = dict(os.environ, MR_GYM_CACHE=str(cache))
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD], env=env, cwd=cache, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )  # a fresh process outside the repository: it finds the installed package
    if not wait:
        return p
    out, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    return out, err


def test_cold_then_warm_give_identical_numbers(tmp_path):
    cold, err_cold = _child(tmp_path)
    assert "deriving planar_3r" in err_cold
    warm, err_warm = _child(tmp_path)
    assert "deriving" not in err_warm and "numba compiled" not in err_warm  # nothing rebuilt
    assert cold == warm
    src = sorted(tmp_path.glob("mr_model_planar_3r_*.py"))  # the core module and (asked for) the Christoffel one
    assert [p.name.endswith("_christoffel.py") for p in src] == [False, True]
    assert all(p.read_text().startswith("# sha256: ") for p in src)


def test_concurrent_compiles_derive_once_and_all_succeed(tmp_path):
    procs = [_child(tmp_path, wait=False) for _ in range(4)]
    results = [(*p.communicate(timeout=600), p.returncode) for p in procs]
    assert all(rc == 0 for _, _, rc in results), [e for _, e, _ in results]
    assert len({out for out, _, _ in results}) == 1
    for part in ("core", "christoffel"):  # each part derived once: the others waited for it
        assert sum(len(re.findall(rf"deriving planar_3r\S* \({part}\)", err)) for _, err, _ in results) == 1
    assert len(list(tmp_path.glob("mr_model_*.py"))) == 2
    assert not list(tmp_path.glob("*.tmp"))


def test_a_truncated_cache_file_is_rebuilt(tmp_path):
    good, _ = _child(tmp_path)
    src = next(tmp_path.glob("mr_model_planar_3r_*.py"))
    text = src.read_text()
    src.write_text(text[: len(text) // 2])  # a crash mid-write, a full disk...
    again, err = _child(tmp_path)
    assert "deriving planar_3r" in err
    assert again == good
    # a corrupt numba cache too
    for f in (tmp_path / "__pycache__").glob("*.nbi"):
        f.write_bytes(b"garbage")
    third, _ = _child(tmp_path)
    assert third == good


def test_compiled_models_pickle_and_deepcopy(ur5_model):
    q = np.linspace(-1, 1, 6)
    for clone in (pickle.loads(pickle.dumps(ur5_model)), copy.deepcopy(ur5_model)):
        assert isinstance(clone, S.CompiledModel)
        np.testing.assert_array_equal(clone.mass_matrix(q), ur5_model.mass_matrix(q))
    assert len(pickle.dumps(ur5_model)) < 20_000  # the robot's data, not the machine code


def test_cache_key_follows_the_robot_and_cache_dir_is_configurable(tmp_path, monkeypatch):
    a, b = robots.planar_2r(), robots.planar_2r(L1=1.1)
    assert a.key() != b.key() and a.key() == robots.planar_2r().key()
    monkeypatch.setenv("MR_GYM_CACHE", str(tmp_path))
    assert compiler.cache_dir() == tmp_path
    assert compiler.module_path(a).parent == tmp_path


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda m: m.mass_matrix(np.zeros(5)), r"q must have shape \(6,\) or \(B, 6\)"),
        (lambda m: m.mass_matrix(np.zeros((2, 3, 6))), r"q must have shape"),
        (lambda m: m.velocity_forces(np.zeros(6), np.zeros(5)), "qd must have the shape of q"),
        (
            lambda m: m.forward_dynamics(np.zeros((4, 6)), np.zeros((4, 6)), np.zeros((3, 6))),
            "tau must have the shape of q",
        ),
        (lambda m: m.coriolis_matrix(np.zeros(6), np.zeros(3)), "qd must have the shape of q"),
        (lambda m: m.step(np.zeros(6), np.zeros(6), np.zeros(6), dt=-1.0), "dt must be a positive"),
        (lambda m: m.step(np.zeros(6), np.zeros(6), np.zeros(6), dt=0.01, method="verlet"), "method must be one of"),
        (lambda m: m.step(np.zeros(6), np.zeros(6), np.zeros(6), dt=0.01, substeps=0), "substeps must be a positive"),
    ],
)
def test_bad_shapes_raise_naming_the_argument(ur5_model, call, match):
    with pytest.raises(ValueError, match=match):
        call(ur5_model)


def test_inputs_of_any_array_like_are_accepted(ur5_model):
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    ref = ur5_model.forward_dynamics(np.array(q), np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(ur5_model.forward_dynamics(q, [0] * 6, (0,) * 6), ref)
    np.testing.assert_array_equal(ur5_model.forward_dynamics(np.array(q), np.zeros(6, dtype=int), np.zeros(6)), ref)
    Q = np.tile(q, (3, 1))[:, ::1]
    np.testing.assert_array_equal(
        ur5_model.forward_dynamics(np.asfortranarray(Q), np.zeros((3, 6)), np.zeros((3, 6)))[1], ref
    )


def test_compile_model_rejects_non_robots():
    with pytest.raises(ValueError, match="robot must be"):
        S.compile_model("ur5")


def test_the_template_is_a_real_module_that_solves_and_integrates():
    """The numba template runs on its own with its stand-in ``bias_1`` (``M = I``, ``h = 0``): forward dynamics
    is then ``qdd = tau``, and semi-implicit Euler and RK4 integrate a constant acceleration exactly as they should."""
    from mr_gym.symbolic.compiler import template as t

    tau = np.array([0.5, -2.0])
    qdd = np.empty(2)
    t.forward_dynamics_1(np.zeros(2), np.zeros(2), tau, qdd)
    np.testing.assert_array_equal(qdd, tau)
    dt, k = 0.1, 4
    none = np.zeros(2)
    q, qd = np.zeros(2), np.zeros(2)
    t.step_1(q, qd, tau, none, dt, k, 0)  # semi-implicit Euler: qd_i = i h tau, q = h^2 tau (1 + ... + k)
    np.testing.assert_allclose(qd, dt * tau, rtol=1e-12)
    np.testing.assert_allclose(q, (dt / k) ** 2 * tau * k * (k + 1) / 2, rtol=1e-12)
    q, qd = np.zeros(2), np.zeros(2)
    t.step_1(q, qd, tau, none, dt, 1, 1)  # RK4 is exact for constant acceleration
    np.testing.assert_allclose(q, 0.5 * dt**2 * tau, rtol=1e-12)
    # implicit damping (unit masses): qd' = (qd + h tau) / (1 + h b) each step, stable and monotone for any b
    b = np.array([1e6, 3.0])
    q, qd = np.zeros(2), np.array([2.0, -1.0])
    t.step_1(q, qd, np.zeros(2), b, dt, 1, 0)
    np.testing.assert_allclose(qd, np.array([2.0, -1.0]) / (1 + dt * b), rtol=1e-9)  # qd (1 - hb/(1+hb)): rounding
    # RK4 with the damping at every stage: one step of x' = -b x is the 4th-order Taylor polynomial of e^{-b h}
    q, qd = np.zeros(2), np.array([2.0, -1.0])
    t.step_1(q, qd, np.zeros(2), np.array([3.0, 0.5]), dt, 1, 1)
    z = -np.array([3.0, 0.5]) * dt
    np.testing.assert_allclose(qd, np.array([2.0, -1.0]) * (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24), rtol=1e-12)


def test_straight_line_substitutes_into_the_eliminated_program():
    """``straight_line(..., subs=)`` (how ``bias_lanes`` reads ``sin q``, ``cos q`` from its work array): the program
    it prints computes the outputs with the substitution made, and no substituted function call is left in it."""
    import symengine as se

    from mr_gym.symbolic.compiler.printer import straight_line

    q1, q2, s1, c1 = se.symbols("q1 q2 s1 c1")
    outs = [("a", se.sin(q1) * se.cos(q1) + 3 * se.sin(q1) * q2), ("b", (se.cos(q1) + q2) ** 2 - se.sin(q2))]
    lines = straight_line(outs, {q1: "q1", q2: "q2", s1: "s1", c1: "c1"}, indent="", subs={se.sin(q1): s1,
                          se.cos(q1): c1})  # fmt: skip
    code = "\n".join(lines)
    assert "sin(q1" not in code and "cos(q1" not in code and "sin(q2)" in code
    env = {"q1": 0.3, "q2": -1.2, "s1": 0.5, "c1": 2.0, "sin": np.sin, "cos": np.cos}
    exec(code, env)
    assert env["a"] == pytest.approx(0.5 * 2.0 + 3 * 0.5 * -1.2)
    assert env["b"] == pytest.approx((2.0 - 1.2) ** 2 - np.sin(-1.2))


def _step_rows(model, q, qd, tau, damping, method, dt=0.01, W=None):
    """``step_rows`` of the model on ``k <= LANES`` states ``(k, n)``, rows 3 to ``3 + k - 1`` of a batch of
    ``k + 5`` (the rows around them must not move), its lane work array ``W`` (new: full of garbage); the new
    ``(q, qd)``, ``(k, n)`` each."""
    mod = model.kernels._module
    n, L, k = model.n, mod.LANES, len(q)
    rng = np.random.default_rng(k)
    if W is None:
        W = model.kernels["lane_work"]()
        assert W.shape == (mod.ROWS * L,) and not W.any()
        W[:] = rng.normal(scale=1e3, size=W.shape)  # what lanes not in use hold is never read into a state
    Q, QD = rng.normal(size=(k + 5, n)), rng.normal(size=(k + 5, n))
    around = Q.copy(), QD.copy()
    Q[3 : 3 + k], QD[3 : 3 + k] = q, qd
    T, D = rng.normal(size=(L, n)), rng.normal(size=(L, n))
    T[:k], D[:k] = tau, damping
    model.kernels["step_rows"](Q, QD, 3, 3 + k, T, D, dt, method, W, np.empty((n, n)), np.empty((9, n)))
    for x, x0 in zip((Q, QD), around, strict=True):
        np.testing.assert_array_equal(np.delete(x, np.s_[3 : 3 + k], axis=0), np.delete(x0, np.s_[3 : 3 + k], axis=0))
    return Q[3 : 3 + k], QD[3 : 3 + k]


@pytest.mark.parametrize("method", [0, 1], ids=["euler", "rk4"])
def test_step_rows_is_the_scalar_integrator_arm_by_arm(robot_and_model, method):
    """The env's physics steps a block of up to ``LANES`` arms at once (``step_rows``: at least ``MIN_LANES`` side
    by side in lanes, the robot's straight-line ``M`` and ``h`` in one loop over the lanes, which LLVM
    vectorizes, and the Cholesky solve lane by lane; fewer one at a time). Each arm is ``step_work``'s step of its
    own state, torques and damping (the scalar integrator, held to pinocchio and the Modern Robotics library in
    test_dynamics), to rounding (the two may fuse multiply-adds in different places), and exactly when stepped one
    at a time. A state's bits depend neither on its lane nor on its neighbours (lanes permuted: the same bits
    permuted) nor on how many lanes are in use, and a lane whose ``M + h B`` is not positive definite is NaN,
    alone."""
    robot, model = robot_and_model
    n, L, least = model.n, model.kernels._module.LANES, model.kernels._module.MIN_LANES
    assert 1 < least < L
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-np.pi, np.pi, (L, n)), rng.uniform(-2, 2, (L, n))
    tau = rng.uniform(-1, 1, (L, n)) * robot.tau_limits
    damping = rng.uniform(0, 2, (L, n))
    Q, QD = _step_rows(model, q, qd, tau, damping, method)
    alone = q.copy(), qd.copy()
    for i in range(L):
        model.kernels["step_work"](alone[0][i], alone[1][i], tau[i], damping[i], 0.01, 1, method, np.empty((n, n)),
                                   np.empty((9, n)))  # fmt: skip
    np.testing.assert_allclose(Q, alone[0], rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(QD, alone[1], rtol=1e-11, atol=1e-11)
    order = rng.permutation(L)
    Qp, QDp = _step_rows(model, q[order], qd[order], tau[order], damping[order], method)
    np.testing.assert_array_equal(Qp, Q[order])
    np.testing.assert_array_equal(QDp, QD[order])
    same = _step_rows(model, *(np.repeat(x[5:6], L, axis=0) for x in (q, qd, tau, damping)), method)
    np.testing.assert_array_equal(same[0], np.repeat(Q[5:6], L, axis=0))
    for k in (least, L - 1):  # a part block: its lanes as in the full one
        part = _step_rows(model, q[:k], qd[:k], tau[:k], damping[:k], method)
        np.testing.assert_array_equal(part[0], Q[:k])
        np.testing.assert_array_equal(part[1], QD[:k])
    for k in (1, least - 1):  # too few for a block: one at a time, step_work's bits
        part = _step_rows(model, q[:k], qd[:k], tau[:k], damping[:k], method)
        np.testing.assert_array_equal(part[0], alone[0][:k])
        np.testing.assert_array_equal(part[1], alone[1][:k])
    keep = np.arange(L) != 2
    poisoned = qd.copy()
    poisoned[2, 0] = np.nan  # a state that left the numbers: its lane alone
    cases = [(q, poisoned, damping)]
    if method == 0:  # semi-implicit Euler factors M + h B: a negative damping makes a pivot negative
        bad = damping.copy()
        bad[2] = -1e9
        cases.append((q, qd, bad))
    W = model.kernels["lane_work"]()
    for qc, qdc, bc in cases:
        Qb, QDb = _step_rows(model, qc, qdc, tau, bc, method, W=W)
        assert np.isnan(Qb[2]).all() and np.isnan(QDb[2]).all()
        np.testing.assert_array_equal(Qb[keep], Q[keep])
        np.testing.assert_array_equal(QDb[keep], QD[keep])
    again = _step_rows(model, q, qd, tau, damping, method, W=W)  # after a NaN in the lane work array: no trace of it
    np.testing.assert_array_equal(again[0], Q)


def test_the_template_steps_its_unit_model_in_lanes():
    """The template's own ``step_rows`` on its stand-in (``M = I``, ``h = 0``): semi-implicit Euler integrates
    ``qdd = tau - b qd`` with the damping implicit, lane by lane, as ``step_1`` does."""
    from mr_gym.symbolic.compiler import template as t

    L, rng = t.LANES, np.random.default_rng(0)
    q, qd, tau, b = rng.normal(size=(L, 2)), rng.normal(size=(L, 2)), rng.normal(size=(L, 2)), rng.uniform(0, 3, (L, 2))
    Q, QD = q.copy(), qd.copy()
    t.step_rows(Q, QD, 0, L, tau, b, 0.1, 0, t.lane_work(), np.empty((2, 2)), np.empty((9, 2)))
    want_qd = (qd + 0.1 * tau) / (1 + 0.1 * b)
    np.testing.assert_allclose(QD, want_qd, rtol=1e-12)
    np.testing.assert_allclose(Q, q + 0.1 * want_qd, rtol=1e-12)


def test_generated_modules_are_the_template_around_the_robots_kernels():
    from mr_gym.symbolic.compiler import TEMPLATE_PATH, generate_source

    src = generate_source(robots.planar_2r(point_mass=True))
    template = TEMPLATE_PATH.read_text()
    assert "N = 2\n" in src and "Stand-in" not in src  # the stand-in bias_1 is replaced by the robot's
    assert template.split("# -- end of stand-ins --\n")[1] in src  # forward dynamics and integrators, verbatim
    for name in ("fk_1", "mass_matrix_b", "inverse_dynamics_b", "bias_1", "bias_lanes", "solve_fd_lanes", "step_rows"):
        assert f"def {name}(" in src
    assert "christoffel" not in src  # the largest kernel is a module of its own, made when first asked for
    extra = generate_source(robots.planar_2r(point_mass=True), part="christoffel")
    assert "def christoffel_1(" in extra and "def christoffel_b(" in extra and "def step_work" not in extra
    compile(src, "generated", "exec")
    compile(extra, "generated", "exec")


def test_kernels_are_a_documented_attribute(ur5_model):
    k = ur5_model.kernels
    assert "step_work" in k and "fk_1" in set(k)
    T = np.empty((4, 4))
    k.fk_1(np.zeros(6), T)
    np.testing.assert_array_equal(T, ur5_model.fk(np.zeros(6)))
    with pytest.raises(KeyError, match="no kernel 'nope'"):
        k["nope"]


# A child process: a native vector env of 128 planar 2R arms (the parallel builds too) stepped 20 times, and a
# single env (physics_few_serial) 20 times.
VECTOR_CHILD = """
import gymnasium as gym, numpy as np, sys
v = gym.make_vec("mr_gym:mr/Reach2R-v0", num_envs=128, threads=None)
v.reset(seed=0)
a = np.full((128, 2), 0.3, np.float32)
p = v.unwrapped.task.physics
for k in sorted(p.thread_choices["physics"].builds):  # every build of every fused kernel, serial and parallel
    p.thread_choices["physics"].builds[k](p.q, p.qd, p.a, p.tau_limits, p.qd_limits, p.damping.copy(), p.wrap,
                                          p.q_limits, p.dt, 1, 0, False, False, p.unstable, p.at_limit)
for _ in range(20):
    obs = v.step(a)[0]
one = gym.make("mr_gym:mr/Reach2R-v0")  # a single env: its own physics build, without the lane code
one.reset(seed=0)
for _ in range(20):
    obs1 = one.step(a[0])[0]
sys.stdout.write(obs.tobytes().hex() + obs1.tobytes().hex())
"""


def test_a_warm_process_loads_the_fused_env_kernels_instead_of_compiling(tmp_path):
    """The envs' fused step (:mod:`mr_gym.envs.fused` and :mod:`mr_gym.envs.fused_lanes`, serial and parallel
    builds) is generated beside the model
    and cached by numba: a fresh process with a warm cache compiles nothing and computes the same numbers."""
    env = dict(os.environ, MR_GYM_CACHE=str(tmp_path))
    runs = [
        subprocess.run(
            [sys.executable, "-c", VECTOR_CHILD], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600
        )
        for _ in range(2)
    ]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    cold, warm = runs
    assert "writing fused.py" in cold.stderr and "numba compiled physics_parallel" in cold.stderr
    assert "writing" not in warm.stderr and "numba compiled" not in warm.stderr, warm.stderr
    assert "NumbaWarning" not in cold.stderr  # every kernel could be cached
    assert cold.stdout == warm.stdout
    assert len(list(tmp_path.glob("mr_model_planar_2r*_fused_[0-9a-f]*.py"))) == 1
    assert len(list(tmp_path.glob("mr_model_planar_2r*_fused_lanes_*.py"))) == 1  # the batch physics (fused_lanes)


def test_eight_processes_at_once_leave_no_kernel_counted_as_damaged(tmp_path):
    """Eight cold starts at once: one derivation, the same numbers everywhere, and afterwards a manifest that
    vouches for every numba file as it is (the last writer's sums), none of numba's temporary files in it."""
    procs = [_child(tmp_path, wait=False) for _ in range(8)]
    results = [(*p.communicate(timeout=900), p.returncode) for p in procs]
    assert all(rc == 0 for _, _, rc in results), [e for _, e, _ in results]
    assert len({out for out, _, _ in results}) == 1
    assert sum(len(re.findall(r"deriving planar_3r\S* \(core\)", err)) for _, err, _ in results) == 1
    for src in tmp_path.glob("mr_model_*.py"):
        assert compiler.cache.damaged_numba_files(src) == [], src.name
        manifest = src.with_name(src.stem + ".numba.json")
        assert manifest.exists() and ".tmp" not in manifest.read_text()
    _warm, err = _child(tmp_path)
    assert "numba compiled" not in err and "deriving" not in err  # nothing rebuilt afterwards


@pytest.mark.skipif(os.getuid() != 0, reason="mounting a tiny tmpfs needs root")
@pytest.mark.parametrize("size", ["64k", "700k"])
def test_a_full_disk_compiles_in_memory_with_one_warning(tmp_path, size):
    """The cache and the temporary folder on a tmpfs too small for the model (64 KiB) or for numba's cache of
    it (700 KiB): the model still works, its numbers are the warm cache's, and one warning says why."""
    (tmp_path / "roomy").mkdir()
    reference, _ = _child(tmp_path / "roomy")
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        env = dict(os.environ, MR_GYM_CACHE=str(disk / "cache"), TMPDIR=str(disk))
        out = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=tmp_path, capture_output=True, text=True,
                             timeout=600)  # fmt: skip
    finally:
        subprocess.run(["umount", str(disk)], check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout == reference
    if size == "64k":
        assert out.stderr.count("compiling in memory only") == 1, out.stderr
    assert out.stderr.count("UserWarning") <= 1 and "Traceback" not in out.stderr, out.stderr


def test_read_only_arrays_are_taken_as_input():
    """``Robot.home`` and the robot's other arrays are read-only: every method takes them (a copy is made),
    one state or a batch, with the numbers of a writeable copy."""
    r = robots.ur5()
    m = S.compile_model(r, progress=False)
    assert not r.home.flags.writeable
    np.testing.assert_array_equal(m.fk(r.home), m.fk(r.home.copy()))
    batch = np.tile(r.home, (3, 1))
    batch.setflags(write=False)
    np.testing.assert_array_equal(m.mass_matrix(batch), m.mass_matrix(batch.copy()))
    np.testing.assert_array_equal(m.inverse_dynamics(r.home, r.home, r.home), m.inverse_dynamics(*[r.home.copy()] * 3))
