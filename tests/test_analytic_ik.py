"""Closed-form IK of the UR family: every solution solves the pose, every branch the numerical solver finds
is among them, none is spurious, singular and unreachable poses are reported, other arms are refused."""

from __future__ import annotations

import numpy as np
import pytest

from mr_gym.symbolic import analytic_ik, fkin_space, ikin, robots, wrap_angles


def _same(a, b, tol=1e-6):
    return np.abs(wrap_angles(a - b)).max() < tol


@pytest.mark.parametrize("name", ["ur5", "ur10"])
def test_every_solution_solves_the_pose_and_the_generating_one_is_among_them(name):
    robot = getattr(robots, name)()
    rng = np.random.default_rng(1)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, 6)
        T = fkin_space(robot.M, robot.Slist, q)
        res = analytic_ik(robot, T)
        assert 1 <= len(res) <= 8 and res.solutions.shape[1] == 6
        for th in res.solutions:
            assert np.abs(fkin_space(robot.M, robot.Slist, th) - T).max() < 1e-8
            assert np.all(th > -np.pi) and np.all(th <= np.pi)
        assert any(_same(th, q) for th in res.solutions), (q, res)
        for i in range(len(res)):  # distinct branches
            assert all(not _same(res.solutions[i], res.solutions[j], 1e-9) for j in range(i))


def test_every_branch_the_numerical_solver_finds_is_there_and_none_is_spurious():
    """200 random starts of the numerical solver on each pose: each of its answers is one of the closed form's
    solutions; and each closed-form solution solves the pose (above), so none is spurious."""
    ur5 = robots.ur5()
    rng = np.random.default_rng(2)
    for _ in range(4):
        T = fkin_space(ur5.M, ur5.Slist, rng.uniform(-np.pi, np.pi, 6))
        closed = analytic_ik(ur5, T).solutions
        found = ikin(ur5.Slist, ur5.M, np.repeat(T[None], 200, axis=0), None, seed=3)
        assert found.success.all()
        for th in found.theta:
            assert any(_same(th, c, 1e-5) for c in closed), th
        hit = {i for th in found.theta for i, c in enumerate(closed) if _same(th, c, 1e-5)}
        assert len(hit) >= len(closed) - 2  # random starts reach (nearly) every branch


def test_singular_and_unreachable_poses_are_reported():
    ur5 = robots.ur5()
    q = np.array([0.3, -1.0, 1.2, 0.4, 0.0, 0.7])  # theta_5 = 0: axes 4 and 6 parallel
    res = analytic_ik(ur5, fkin_space(ur5.M, ur5.Slist, q))
    assert "wrist" in res.singular and len(res) >= 1
    for th in res.solutions:
        assert np.abs(fkin_space(ur5.M, ur5.Slist, th) - fkin_space(ur5.M, ur5.Slist, q)).max() < 1e-8
    q = np.array([0.3, -1.0, 0.0, 0.4, 1.1, 0.7])  # theta_3 = 0: the arm straight
    res = analytic_ik(ur5, fkin_space(ur5.M, ur5.Slist, q))
    assert "elbow" in res.singular and any(_same(th, q) for th in res.solutions)
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.5]
    res = analytic_ik(ur5, far)
    assert len(res) == 0 and res.solutions.shape == (0, 6) and "out of reach" in res.reason


def test_other_arms_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="no closed form known here: the UR family has 6 joints"):
        analytic_ik(robots.panda(), np.eye(4))
    with pytest.raises(ValueError, match="no closed form known here"):
        analytic_ik(robots.planar_3r(), np.eye(4))
    with pytest.raises(ValueError, match="T is not a homogeneous transform"):
        analytic_ik(robots.ur5(), np.zeros((4, 4)))


def test_the_shoulder_singularity_is_reported():
    """The wrist point on the cylinder of radius |w| about axis 1 (its reach across the shoulder offset zero):
    the two shoulder branches merge, reported as ``"shoulder"``, and the pose is still solved."""
    from scipy.optimize import brentq

    from mr_gym.symbolic import ur_family_parameters

    ur5 = robots.ur5()
    g = ur_family_parameters(ur5.Slist, ur5.M)

    def reach(t2):  # the wrist point's signed distance across axis 1, normal to the offset along u
        q = np.array([0.4, t2, 1.0, 0.3, 0.9, 0.2])
        T = fkin_space(ur5.M, ur5.Slist, q)
        P = T[:3, 3] - T[:3, :3] @ ur5.M[:3, :3].T @ (ur5.M[:3, 3] - g["p56"]) - g["q1"]
        u = fkin_space(np.eye(4), ur5.Slist[:, :1], q[:1])[:3, :3] @ g["u0"]
        return np.cross(g["w1"], u) @ P

    grid = np.linspace(-np.pi, np.pi, 73)
    signs = np.sign([reach(t) for t in grid])
    i = int(np.flatnonzero(signs[:-1] != signs[1:])[0])
    t2 = brentq(reach, grid[i], grid[i + 1], xtol=1e-14)
    q = np.array([0.4, t2, 1.0, 0.3, 0.9, 0.2])
    T = fkin_space(ur5.M, ur5.Slist, q)
    res = analytic_ik(ur5, T)
    assert "shoulder" in res.singular and any(_same(th, q, 1e-5) for th in res.solutions)
    for th in res.solutions:
        assert np.abs(fkin_space(ur5.M, ur5.Slist, th) - T).max() < 1e-8


def test_a_pose_needing_projection_takes_the_checked_path():
    """A rotation 1e-10 off SO(3) is projected (the kernel's own check sends it the long way) and solved."""
    ur5 = robots.ur5()
    q = np.array([0.3, -1.0, 1.2, 0.4, 1.1, 0.7])
    T = fkin_space(ur5.M, ur5.Slist, q)
    noisy = T.copy()
    noisy[:3, :3] *= 1 + 1e-10
    res = analytic_ik(ur5, noisy.tolist())
    assert any(_same(th, q, 1e-7) for th in res.solutions)
    with pytest.raises(ValueError, match="T must"):
        analytic_ik(ur5, np.stack([T, T]))
