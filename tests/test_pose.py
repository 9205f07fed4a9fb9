"""Full-pose reaching (``mr/PoseReach*``, ``mr/GoalPoseReach*``): the observation against the Modern Robotics
library's ``MatrixLog6`` and forward kinematics, the 6D rotation representation and its angle against the
mathematics (at pi too, where the library's ``MatrixLog3`` fails), the goal env's vectorised ``compute_reward``,
the ``target_pose`` reset option (checked, and fuzzed), the model-based baseline, rendering of the frames.

The env checkers, determinism, pickling, the vector env equal to single envs in every autoreset mode and the
action fuzzing run on these ids with every other env's (``tests/test_envs.py``, ``tests/test_reliability.py``:
they take every registered id)."""

from __future__ import annotations

import math

import gymnasium as gym
import modern_robotics as mr
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mr_gym  # noqa: F401 - registers the ids
from mr_gym.envs import baselines
from mr_gym.envs.tasks.pose import rotation_angle_6d, rotation_from_6d
from mr_gym.symbolic import matrix_exp3, vec_to_so3


def _rotation(axis, angle):
    axis = np.asarray(axis, float)
    return matrix_exp3(vec_to_so3(axis / np.linalg.norm(axis) * angle))


@pytest.mark.parametrize("env_id", ["mr/PoseReachUR5-v0", "mr/PoseReachPanda-v0"])
def test_the_observation_and_reward_are_the_pose_error(env_id):
    """Each field against an independent computation: the library's ``FKinSpace`` for the tip, ``MatrixLog6`` of
    ``T_sb^-1 T_sd`` for the error twist (angles below 3 rad here, where the library is exact), the first two columns
    for the 6D rotations; the reward and info from the documented weights."""
    env = gym.make(env_id)
    task = env.unwrapped.task
    r, L = task.physics.robot, task.layout
    rng = np.random.default_rng(0)
    checked = 0
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        for _ in range(3):
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            obs, reward, _, _, info = env.step(a)
        q = task.physics.q[0]
        T = mr.FKinSpace(r.M, r.Slist, q)
        Td = task.target_poses()[0]
        V = mr.se3ToVec(mr.MatrixLog6(mr.TransInv(T) @ Td))
        angle = np.linalg.norm(V[:3])
        if angle > 3.0:
            continue
        checked += 1
        np.testing.assert_allclose(obs[L["tip"]], T[:3, 3], atol=1e-6)
        np.testing.assert_allclose(obs[L["tip_rot"]], T[:3, :2].T.ravel(), atol=1e-6)
        np.testing.assert_allclose(obs[L["target"]], Td[:3, 3], atol=1e-6)
        np.testing.assert_allclose(obs[L["target_rot"]], Td[:3, :2].T.ravel(), atol=1e-6)
        np.testing.assert_allclose(obs[L["error"]], V, atol=1e-5)
        dist = np.linalg.norm(Td[:3, 3] - T[:3, 3])
        assert info["distance"] == pytest.approx(dist, abs=1e-12)
        assert info["rotation_error"] == pytest.approx(angle, abs=1e-9)
        fine = 0.25 * (2 - np.tanh(dist / 0.05) - np.tanh(angle / 0.25))
        expected = -dist - 0.2 * angle + fine - task.ctrl_cost * float(np.sum(np.clip(a, -1, 1).astype(float) ** 2))
        assert info["reward_fine"] == pytest.approx(fine, abs=1e-12)
        assert reward == pytest.approx(expected, abs=1e-9)
        assert info["is_success"] == (dist < 0.02 and angle < 0.1)
    assert checked >= 4


def test_the_6d_representation_and_its_angle_are_the_mathematics():
    """``rotation_from_6d`` of a rotation's first two columns gives the rotation back (and of any two independent
    columns, a rotation); ``rotation_angle_6d`` is the angle of ``R_x^T R_y`` (the rotation built from an axis and an
    angle), exact at 0 and at pi (where ``arccos`` of the trace loses half the digits and the library's
    ``MatrixLog3`` is wrong), and vectorised over a batch."""
    rng = np.random.default_rng(1)
    angles = np.concatenate([[0.0, 1e-7, 0.1, np.pi - 1e-7, np.pi], rng.uniform(0, np.pi, 20)])
    X, Y, want = [], [], []
    for th in angles:
        R0 = _rotation(rng.normal(size=3), rng.uniform(0, np.pi))
        R1 = R0 @ _rotation(rng.normal(size=3), th)
        np.testing.assert_allclose(rotation_from_6d(R0[:, :2].T.ravel()), R0, atol=1e-14)
        X.append(R0[:, :2].T.ravel())
        Y.append(R1[:, :2].T.ravel())
        want.append(th)
    np.testing.assert_allclose(rotation_angle_6d(np.array(X), np.array(Y)), want, atol=1e-12)
    R = rotation_from_6d(rng.normal(size=(5, 6)))  # any 6 numbers: a rotation
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), (5, 3, 3)), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_goal_env_compute_reward_is_vectorised_and_is_the_step_reward(reward_type):
    """The goal env's reward each step is ``compute_reward`` of its own observed goals, and ``compute_reward`` of a
    batch (HER's relabelling: any leading shape) equals it goal by goal; the sparse reward is 0 exactly within
    2 cm and 0.1 rad (a goal relabelled with the achieved one is a success)."""
    env = gym.make("mr/GoalPoseReachUR5-v0", reward_type=reward_type)
    obs, _ = env.reset(seed=0)
    achieved, desired, rewards = [], [], []
    for _ in range(5):
        obs, r, *_ = env.step(env.action_space.sample())
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        rewards.append(r)
    batch = env.unwrapped.compute_reward(np.array(achieved), np.array(desired), None)
    np.testing.assert_allclose(batch, rewards, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(env.unwrapped.compute_reward(np.array(achieved)[None], np.array(desired)[None], None),
                                  batch[None])  # fmt: skip
    same = env.unwrapped.compute_reward(np.array(achieved), np.array(achieved), None)
    np.testing.assert_allclose(same, 0.0, atol=1e-6)
    if reward_type == "sparse":
        assert set(np.unique(batch)) <= {-1.0, 0.0}
        g = np.array(achieved[0], float)
        near = g.copy()
        near[:3] += [0.019, 0, 0]  # 1.9 cm away, the same rotation: a success
        R = rotation_from_6d(g[3:]) @ _rotation([0, 0, 1], 0.11)
        turned = np.concatenate([g[:3], R[:, :2].T.ravel()])  # 0.11 rad away: not
        assert env.unwrapped.compute_reward(g, near, None) == 0.0
        assert env.unwrapped.compute_reward(g, turned, None) == -1.0


def test_the_target_pose_reset_option():
    """``reset(options={"target_pose": T})`` sets the target (projected onto SE(3) from within 1e-3); a matrix that
    is not a transform, a position out of reach, NaN or a wrong shape is a ``ValueError`` naming the option, and
    nothing is reset."""
    env = gym.make("mr/PoseReachUR5-v0")
    task = env.unwrapped.task
    T = np.eye(4)
    T[:3, :3] = _rotation([1, 2, 3], 2.0)
    T[:3, 3] = [0.3, -0.2, 0.4]
    noisy = T.copy()
    noisy[:3, :3] += 1e-5
    obs, _ = env.reset(seed=0, options={"target_pose": noisy})
    np.testing.assert_allclose(task.target_poses()[0], T, atol=1e-4)
    np.testing.assert_allclose(np.linalg.det(task.target_rotation[0]), 1.0, atol=1e-12)
    np.testing.assert_allclose(obs[task.layout["target"]], T[:3, 3], atol=1e-6)
    q = task.physics.q.copy()
    bad = {"not SE(3)": (np.diag([1.0, 1.0, -1.0, 1.0]), "is not a homogeneous transform"),
           "far": (np.block([[np.eye(3), np.array([[5.0], [0], [0]])], [np.zeros((1, 3)), 1]]), "out of the arm's reach"),
           "nan": (np.full((4, 4), np.nan), "NaN or infinite"), "shape": (np.eye(3), r"must have shape \(4, 4\)")}  # fmt: skip
    for value, match in bad.values():
        with pytest.raises(ValueError, match=r"options\['target_pose'\]") as e:
            env.reset(seed=1, options={"target_pose": value})
        assert e.match(match)
        np.testing.assert_array_equal(task.physics.q, q)
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['target'\]"):
        env.reset(options={"target": [0.3, 0.0, 0.3]})


_entry = st.one_of(st.floats(-2, 2), st.sampled_from([math.nan, math.inf]))


@settings(max_examples=40, deadline=None)
@given(
    env_id=st.sampled_from(["mr/PoseReachUR5-v0", "mr/GoalPoseReachPanda-v0"]),
    kind=st.sampled_from(["rotation", "matrix", "list"]),
    axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    angle=st.floats(0, math.pi),
    p=st.lists(_entry, min_size=3, max_size=3),
    junk=st.lists(_entry, min_size=0, max_size=17),
)
def test_any_target_pose_is_a_clear_error_or_a_start_in_the_space(env_id, kind, axis, angle, p, junk):
    """Fuzzed ``target_pose`` options: rotations about any axis by any angle at any position (some out of reach,
    some not finite), any 4x4 matrix, any list of numbers; each is a ``ValueError`` naming the option, or a reset
    whose observation (and the next step's) lies in the space."""
    if kind == "rotation":
        value = np.eye(4)
        if np.linalg.norm(axis) > 1e-3:
            value[:3, :3] = _rotation(axis, angle)
        value[:3, 3] = p
    elif kind == "matrix":
        value = np.resize(np.array(junk + p + axis + [angle], float), (4, 4))
    else:
        value = junk
    env = gym.make(env_id)
    try:
        obs, _ = env.reset(seed=0, options={"target_pose": value})
    except ValueError as e:
        assert "options['target_pose']" in str(e)
        return
    assert env.observation_space.contains(obs)
    obs, r, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
    assert env.observation_space.contains(obs) and math.isfinite(r)


def test_a_planar_arm_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="planar: a full pose"):
        gym.make("mr/PoseReach-v0", robot="planar_3r")


@pytest.mark.parametrize("env_id", ["mr/PoseReachUR5-v0", "mr/PoseReachPanda-v0", "mr/GoalPoseReachUR5-v0"])
def test_the_model_based_baseline_reaches_every_pose(env_id):
    """``PoseReacher`` (IK on the body twist, then computed torque) on 10 seeded episodes: all within 2 cm and 0.1
    rad at the end (the benchmark runs 100)."""
    res = baselines.evaluate(env_id, baselines.baseline_for, episodes=10)
    assert res["success_rate"] == 1.0, res


def test_the_baseline_in_velocity_mode_and_its_resolved_rate_fallback():
    """Velocity control reaches too; without a joint goal (``plan`` finds none) the resolved rate on the full body
    twist, ``J_b^+ K_p V_b``, still closes the pose error."""
    assert baselines.evaluate("mr/PoseReachUR5-v0", baselines.PoseReacher, episodes=5, control="velocity")[
        "success_rate"] == 1.0  # fmt: skip

    class RateOnly(baselines.PoseReacher):
        def plan(self, q0, target, **kw):
            return None

    env = gym.make("mr/PoseReachUR5-v0", control="velocity")
    policy = RateOnly(env)
    start = env.unwrapped.task.physics.robot.home
    target = env.unwrapped.task.physics.model.fk(start + 0.3)
    env.reset(seed=0, options={"q": start, "target_pose": target})
    for _ in range(150):
        *_, info = env.step(policy())
    assert info["distance"] < 1e-3 and info["rotation_error"] < 1e-3, info


def test_rendering_draws_both_frames():
    """The rendered frame has the target frame's axes and the tool's (red, green and blue strokes beside the arm's
    blue): the image changes when the target turns."""
    env = gym.make("mr/PoseReachUR5-v0", render_mode="rgb_array")
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.2, 0.3]
    env.reset(seed=0, options={"target_pose": T})
    a = env.render()
    T[:3, :3] = _rotation([0, 1, 0], 1.2)
    env.reset(seed=0, options={"target_pose": T})
    b = env.render()
    assert a.shape == (400, 400, 3) and (a != b).any()
    red = (a[..., 0] > 200) & (a[..., 1] < 60) & (a[..., 2] < 60)
    green = (a[..., 1] > 150) & (a[..., 0] < 60) & (a[..., 2] < 80)
    assert red.sum() > 20 and green.sum() > 20
