"""The compiled ``ikin``: the NumPy loop's algorithm iteration for iteration, every answer a solution of the
forward kinematics, joint limits kept, a batch equal to the same poses one by one, bad input named."""

from __future__ import annotations

import numpy as np
import pytest

from mr_gym.symbolic import fkin_space, ikin, matrix_log6, robots, se3_to_vec, trans_inv


@pytest.fixture(scope="module")
def ur5():
    return robots.ur5()


def _problems(robot, count, seed):
    rng = np.random.default_rng(seed)
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    qs = rng.uniform(lim[:, 0], lim[:, 1], (count, robot.n))
    guesses = rng.uniform(lim[:, 0], lim[:, 1], (count, robot.n))
    return np.array([fkin_space(robot.M, robot.Slist, q) for q in qs]), guesses


def _error_twist(robot, theta, T):
    return se3_to_vec(matrix_log6(trans_inv(fkin_space(robot.M, robot.Slist, theta)) @ T))


def test_iterate_for_iterate_equal_to_the_numpy_loop(ur5):
    """Stopped after k iterations (one restart-free attempt), the kernel and the NumPy loop are at the same
    configuration: the same steps accepted and rejected, the same damping, to rounding."""
    Ts, guesses = _problems(ur5, 30, 1)
    for T, g in zip(Ts, guesses, strict=True):
        for k in (1, 2, 3, 5, 8):
            c = ikin(ur5.Slist, ur5.M, T, g, max_iterations=k, restarts=0)
            p = ikin(ur5.Slist, ur5.M, T, g, max_iterations=k, restarts=0, compiled=False)
            np.testing.assert_allclose(
                c.theta, p.theta, atol=1e-7, rtol=0
            )  # damped steps near a singularity amplify rounding
            assert c.iterations == p.iterations and c.success == p.success


def test_whole_solves_agree_and_every_answer_is_a_solution(ur5):
    """From the same guess and seed, restarts and all: the same success and (up to the tolerance) the same
    answer. Far from the solution LM's accept / reject decisions are chaotic, so rounding can change an
    iteration count by one or two; the restarts and the solution found agree."""
    Ts, guesses = _problems(ur5, 150, 2)
    same_restarts = same_iterations = 0
    for i, (T, g) in enumerate(zip(Ts, guesses, strict=True)):
        c = ikin(ur5.Slist, ur5.M, T, g, seed=i)
        p = ikin(ur5.Slist, ur5.M, T, g, seed=i, compiled=False)
        assert c.success and p.success
        V = _error_twist(ur5, c.theta, T)
        assert np.linalg.norm(V[:3]) <= 1e-7 and np.linalg.norm(V[3:]) <= 1e-7
        assert np.isclose(c.error_omega, np.linalg.norm(V[:3]), atol=1e-12)
        same_restarts += c.restarts == p.restarts
        same_iterations += c.iterations == p.iterations
        if c.restarts == p.restarts:
            np.testing.assert_allclose(c.theta, p.theta, atol=1e-6)
    assert same_restarts >= 0.9 * len(Ts), same_restarts
    assert same_iterations >= 0.8 * len(Ts), same_iterations


def test_restarts_draw_the_numpy_loops_configurations(ur5):
    """A pose no first guess reaches within one iteration: both run through their restarts, drawing the same
    configurations from the seed (the kernel draws them itself, from NumPy's own stream)."""
    Ts, guesses = _problems(ur5, 40, 3)
    for i, (T, g) in enumerate(zip(Ts, guesses, strict=True)):
        c = ikin(ur5.Slist, ur5.M, T, g, seed=i, max_iterations=3, restarts=4)
        p = ikin(ur5.Slist, ur5.M, T, g, seed=i, max_iterations=3, restarts=4, compiled=False)
        assert c.restarts == p.restarts and c.success == p.success and c.iterations == p.iterations
        np.testing.assert_allclose(c.theta, p.theta, atol=1e-9)


SEEDS = [0, 1, 5, 2**32 - 1, 2**32, 2**64 + 7, 2**200 + 3, [1, 2, 3], [2**33, 5]]


@pytest.mark.parametrize("seed", [*SEEDS, "fresh", "child", "grandchild"])
def test_the_kernels_stream_is_numpys_default_rng(seed):
    """The kernel's SeedSequence and PCG64 (written out in numba) give ``default_rng(seed).uniform(lo, hi)``'s
    numbers exactly, for small, 32-bit-edge, huge and list seeds, fresh OS entropy and spawned children."""
    from mr_gym.symbolic.ik.seeds import stream
    from mr_gym.symbolic.jit.pcg64 import draw_uniform

    seq = {"fresh": np.random.SeedSequence(), "child": np.random.SeedSequence(3).spawn(4)[3],
           "grandchild": np.random.SeedSequence(2**40).spawn(3)[2].spawn(2)[1]}.get(str(seed))  # fmt: skip
    seq = seq if seq is not None else np.random.SeedSequence(seed)
    lo, hi = np.array([-np.pi, -1.0, 0.0]), np.array([np.pi, 2.5, 1e-3])
    state, words, _ = stream(seed if isinstance(seed, int) else seq)
    drawn = np.empty((200, 3))
    for row in drawn:
        draw_uniform(row, lo, hi, state, words)
    np.testing.assert_array_equal(drawn, np.random.default_rng(seq).uniform(lo, hi, (200, 3)))


def test_a_generator_seed_is_drawn_from_and_advanced(ur5):
    """``seed=`` a Generator: the restarts are its own draws (as the NumPy loop takes them) and it is left
    where the NumPy loop leaves it."""
    Ts, guesses = _problems(ur5, 10, 6)
    for b in range(10):
        g1, g2 = np.random.default_rng(b), np.random.default_rng(b)
        c = ikin(ur5.Slist, ur5.M, Ts[b], guesses[b], seed=g1, max_iterations=3, restarts=3)
        p = ikin(ur5.Slist, ur5.M, Ts[b], guesses[b], seed=g2, max_iterations=3, restarts=3, compiled=False)
        assert c.restarts == p.restarts and c.iterations == p.iterations
        np.testing.assert_allclose(c.theta, p.theta, atol=1e-9)
        assert g1.random() == g2.random()


def test_a_bad_seed_is_numpys_error(ur5):
    T = fkin_space(ur5.M, ur5.Slist, np.zeros(6))
    with pytest.raises(ValueError, match="non-negative"):
        ikin(ur5.Slist, ur5.M, T, np.ones(6), seed=-1)
    with pytest.raises(TypeError):
        ikin(ur5.Slist, ur5.M, T, np.ones(6), seed=1.5)


def test_joint_limits_are_kept():
    panda = robots.panda()
    Ts, guesses = _problems(panda, 60, 4)
    lim = panda.q_limits
    res = ikin(panda.Slist, panda.M, Ts, guesses, joint_limits=lim, seed=0)
    assert res.success.mean() >= 0.95
    assert np.all(res.theta >= lim[:, 0] - 1e-12) and np.all(res.theta <= lim[:, 1] + 1e-12)
    for theta, T in zip(res.theta[res.success], Ts[res.success], strict=True):
        assert np.abs(fkin_space(panda.M, panda.Slist, theta) - T).max() < 1e-6


@pytest.mark.parametrize("with_guesses", [True, False])
def test_a_batch_is_its_poses_one_by_one(ur5, with_guesses):
    Ts, guesses = _problems(ur5, 80, 5)  # 80 poses: the parallel build is among the candidates
    theta0 = guesses if with_guesses else None
    batch = ikin(ur5.Slist, ur5.M, Ts, theta0, seed=11, max_iterations=8)  # some need restarts
    assert batch.theta.shape == (80, 6) and batch.success.shape == (80,) and batch.success.dtype == bool
    children = np.random.SeedSequence(11).spawn(80)
    for b in range(80):
        one = ikin(ur5.Slist, ur5.M, Ts[b], guesses[b] if with_guesses else None, seed=children[b], max_iterations=8)
        np.testing.assert_array_equal(batch.theta[b], one.theta)
        assert (batch.success[b], batch.iterations[b], batch.restarts[b]) == (one.success, one.iterations, one.restarts)
    again = ikin(ur5.Slist, ur5.M, Ts, theta0, seed=11, max_iterations=8)  # the thread choice changes nothing
    np.testing.assert_array_equal(again.theta, batch.theta)
    numpy = ikin(ur5.Slist, ur5.M, Ts[:5], theta0 if theta0 is None else theta0[:5], seed=11, max_iterations=8,
                 compiled=False)  # fmt: skip
    assert numpy.theta.shape == (5, 6)


def test_nearly_orthonormal_targets_are_projected(ur5):
    Ts, guesses = _problems(ur5, 3, 6)
    T = Ts[0].copy()
    T[:3, :3] *= 1 + 1e-7  # off SO(3), within the accepted tolerance
    res = ikin(ur5.Slist, ur5.M, T, guesses[0], seed=0)
    assert res.success
    from mr_gym.symbolic import project_to_so3

    Tp = T.copy()
    Tp[:3, :3] = project_to_so3(T[:3, :3])
    assert np.abs(fkin_space(ur5.M, ur5.Slist, res.theta) - Tp).max() < 1e-6


def test_bad_input_is_named(ur5):
    Ts, guesses = _problems(ur5, 3, 7)
    S, M = ur5.Slist, ur5.M
    with pytest.raises(ValueError, match=r"T must have shape"):
        ikin(S, M, np.eye(3))
    bad = Ts.copy()
    bad[1, :3, :3] = 2 * np.eye(3)
    with pytest.raises(ValueError, match=r"T\[1\]\[:3, :3\] is not a rotation matrix"):
        ikin(S, M, bad)
    with pytest.raises(ValueError, match="theta0 contains NaN"):
        ikin(S, M, Ts[0], [np.nan] * 6)
    with pytest.raises(ValueError, match=r"theta0 must have shape \(3, 6\)"):
        ikin(S, M, Ts, guesses[0])
    with pytest.raises(ValueError, match="T contains NaN"):
        ikin(S, M, np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="M is not a homogeneous transform"):
        ikin(S, np.zeros((4, 4)), Ts[0])
