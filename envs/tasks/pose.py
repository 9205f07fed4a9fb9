"""Full-pose reaching: bring the end-effector frame to a target pose in SE(3), position and orientation.

The pose error is the matrix logarithm of ch 3: the body error twist ``V_b = log(T_sb^-1 T_sd)`` (eq 3.87; the
twist Newton-Raphson IK drives to zero, ch 6.2), whose angular part's norm is the rotation angle between the
two frames. A rotation enters the observation in the continuous 6D representation (its first two columns;
Zhou et al., CVPR 2019): unlike Euler angles or a quaternion (``q`` and ``-q``), it has no jumps for a network
to learn across.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import VectorEnv

from mr_gym.symbolic.checks import check_number, check_vector

from ..env import ArmEnv, ArmVectorEnv
from ..kernels import pose_goal_rewards, rotation_angles_6d, rotations_from_6d
from .reach import GoalConditioned, GoalEnv, ReachTask
from .sampling import sample_around_home

__all__ = [
    "GoalPoseReachEnv",
    "GoalPoseReachTask",
    "GoalPoseReachVectorEnv",
    "PoseReachEnv",
    "PoseReachTask",
    "PoseReachVectorEnv",
    "rotation_angle_6d",
    "rotation_from_6d",
]


def _rows(x, width: int, name: str) -> np.ndarray:
    """``x`` as float64 C rows of ``width`` (any leading shape flattened); ``ValueError`` naming it otherwise."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape[-1:] != (width,):
        raise ValueError(f"{name} must end in {width} numbers; got shape {a.shape}")
    return a.reshape(-1, width)


def rotation_from_6d(x) -> np.ndarray:
    """The rotation matrices ``(..., 3, 3)`` of 6D representations ``x`` ``(..., 6)`` (the first column, then the
    second), by Gram-Schmidt: the first column normalised, the second made orthogonal to it and normalised, the
    third their cross product (Zhou et al. 2019, eq 16), so any 6 numbers whose two halves are independent give a
    rotation and those of a rotation give it back; compiled (:func:`mr_gym.envs.kernels.rotations_from_6d`, the
    Gram-Schmidt the goal reward uses)."""
    x = np.asarray(x, dtype=float)
    out = np.empty((*x.shape[:-1], 3, 3))
    rotations_from_6d(_rows(x, 6, "x"), out.reshape(-1, 3, 3))
    return out


def rotation_angle_6d(x, y) -> np.ndarray:
    """The angle (rad, in [0, pi]) of ``R_x^T R_y`` for rotations in 6D representation (:func:`rotation_from_6d`),
    over any leading batch shape: ``|log(R_x^T R_y)|`` (ch 3.2.3.3), from ``sin`` and ``cos`` of the angle
    (``atan2``: accurate at 0 and at pi, where ``arccos`` of the trace is not); compiled
    (:func:`mr_gym.envs.kernels.rotation_angles_6d`)."""
    X, Y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    out = np.empty(X.shape[:-1])
    rotation_angles_6d(_rows(X, 6, "x"), _rows(Y, 6, "y"), out.reshape(-1))
    return out


class PoseReachTask(ReachTask):
    """Targets are the tool poses of random configurations (within the joint limits, so every one is reachable);
    success within ``success_threshold`` metres and ``rotation_threshold`` radians of the target."""

    name = "pose_reach"
    info_keys = ("distance", "rotation_error", "reward_dist", "reward_rot", "reward_fine", "reward_ctrl")
    reset_options = {"target_pose": "pose", "q": "joints", "qd": "speeds"}
    observe_kernel = "pose_reach"

    def __init__(
        self,
        num=1,
        robot="ur5",
        *,
        rotation_weight: float = 0.2,
        fine_weight: float = 0.5,
        fine_scales=(0.05, 0.25),
        success_threshold: float = 0.02,
        rotation_threshold: float = 0.1,
        **kwargs,
    ):
        self.rotation_weight = check_number("rotation_weight", rotation_weight)
        self.fine_weight = check_number("fine_weight", fine_weight)
        self.fine_scales = check_vector("fine_scales", fine_scales, (2,))
        if np.any(self.fine_scales <= 0):
            raise ValueError(f"fine_scales must be positive (metres, radians); got {self.fine_scales.tolist()}")
        self.rotation_threshold = check_number("rotation_threshold", rotation_threshold, positive=True)
        super().__init__(num, robot, success_threshold=success_threshold, **kwargs)
        #: the kernel's weights (w_pos, w_rot, w_fine, s_pos, s_rot, ctrl_cost) and thresholds (metres, radians)
        self._weights = np.array([self.distance_weight, self.rotation_weight, self.fine_weight, *self.fine_scales,
                                  self.ctrl_cost])  # fmt: skip
        self._thresholds = np.array([self.success_threshold, self.rotation_threshold])
        if self.physics.robot.planar:
            raise ValueError(
                f"robot {self.physics.robot.name!r} is planar: a full pose (6 numbers) needs a spatial arm; "
                "reach a point with mr/Reach-v0"
            )
        self.target_rotation = np.tile(np.eye(3), (self.physics.num, 1, 1))

    def _fields(self, n, k):
        return [("cos_q", n), ("sin_q", n), ("qd", n), ("tip", 3), ("tip_rot", 6), ("target", 3), ("target_rot", 6),
                ("error", 6)]  # fmt: skip

    def _bounds(self):
        R = self.reach  # |v_b| <= (pi / 2) |p_d - p| <= pi R: the twist's linear part is G^-1(theta) of it
        err = np.array([np.pi] * 3 + [4 * R] * 3)
        return {"cos_q": (-1, 1), "sin_q": (-1, 1), "qd": (-1, 1), "tip": (-R, R), "tip_rot": (-1, 1),
                "target": (-R, R), "target_rot": (-1, 1), "error": (-err, err)}  # fmt: skip

    def sample(self, i, rng, options):
        p = self.physics
        T = self.target_pose(rng)
        p.q[i] = sample_around_home(p, self.home, rng, 0.3)
        p.qd[i] = 0.0
        if "target_pose" in options:
            T = options["target_pose"]
        self.target[i] = T[:3, 3]
        self.target_rotation[i] = T[:3, :3]
        for key, where in (("q", p.q), ("qd", p.qd)):
            if key in options:
                where[i] = options[key]

    def target_poses(self) -> np.ndarray:
        """Every arm's target pose ``T_sd``, ``(num, 4, 4)``."""
        T = np.tile(np.eye(4), (self.physics.num, 1, 1))
        T[:, :3, :3] = self.target_rotation
        T[:, :3, 3] = self.target
        return T

    def observe_args(self, rows=slice(None)):
        p = self.physics
        return (p.q[rows], p.qd[rows], p.a[rows], self.target[rows], self.target_rotation[rows], p.qd_limits,
                self._weights, self._thresholds, self._offsets, self.obs[rows], self.out[rows])  # fmt: skip

    def render_targets(self, i):
        p = self.physics
        return {"target": self.target[i].copy(), "target_frame": self.target_poses()[i],
                "tip_frame": p.model.fk(p.q[i])}  # fmt: skip


class GoalPoseReachTask(GoalConditioned, PoseReachTask):
    """The full-pose task as ``observation / achieved_goal / desired_goal`` (each goal: a position and a 6D
    rotation) for hindsight experience replay."""

    name = "goal_pose_reach"
    GOAL_KEYS = {"observation": ("cos_q", "tip_rot"), "achieved_goal": ("tip", "tip_rot"),
                 "desired_goal": ("target", "target_rot")}  # fmt: skip

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """Vectorised over any leading batch shape (SB3's ``HerReplayBuffer``): sparse ``-1`` until within both
        thresholds, then ``0``; dense ``-(distance_weight |p_a - p_d| + rotation_weight angle)``."""
        A, D = np.broadcast_arrays(np.asarray(achieved_goal, dtype=float), np.asarray(desired_goal, dtype=float))
        out = np.empty(A.shape[:-1])
        pose_goal_rewards(_rows(A, 9, "achieved_goal"), _rows(D, 9, "desired_goal"), self.distance_weight,
                          self.rotation_weight, self.success_threshold, self.rotation_threshold,
                          self.reward_type == "sparse", out.reshape(-1))  # fmt: skip
        return out[()] if out.ndim == 0 else out

    def compute(self, rows=None):
        super().compute(rows)
        # the env's reward is compute_reward of the observed goals, so the rewards HER relabels are the env's own
        for r in self.passes(rows):
            self.out[r, 0] = self.compute_reward(self.obs[r, self.layout.span("tip", "tip_rot")],
                                                 self.obs[r, self.layout.span("target", "target_rot")])  # fmt: skip


_DOC_COMMON = """
    ## Action Space
    ``Box(-1, 1, (n,), float32)``: joint torques as fractions of the robot's
    ``tau_limits`` (``control="torque"``, the default; with
    ``gravity_compensation=True`` the env adds ``g(q)``), or joint speeds as
    fractions of ``qd_limits`` (``control="velocity"``, kinematic).

    ## Starting State
    ``home`` plus uniform noise of +-0.3 rad (the robot's ``home``, or the ``home=`` argument), at rest. The
    target is the tool pose of a random configuration within the joint limits (0.2 m or more from the base axis,
    5 cm or more above the floor for an arm standing on one; under torque control without gravity compensation,
    one the motors can hold still), so every target is reachable in position and orientation.
    ``reset(options={"target_pose": T, "q": ..., "qd": ...})`` fixes any of them (``T`` a 4x4 transform).

    ## Episode End
    Truncation after ``max_episode_steps`` (200 = 4 s). Termination only if the
    integration became unstable (``info["reason"]`` says so; the state is kept finite).

    ## Arguments
    ``robot`` (a name or a spatial ``mr_gym.symbolic.robots.Robot``), ``control``, ``gravity_compensation``,
    ``sim`` or its fields ``dt``, ``substeps``, ``integrator``, ``damping``, ``home``, ``distance_weight``
    (1 per metre), ``rotation_weight`` (0.2 per radian: 0.1 rad weighs as 2 cm), ``fine_weight`` (0.5),
    ``fine_scales`` (0.05 m, 0.25 rad), ``ctrl_cost``,
    ``success_threshold`` (0.02 m), ``rotation_threshold`` (0.1 rad), ``render_mode``.

    ## Version History
    * v0: initial release.
"""


class PoseReachEnv(ArmEnv):
    __doc__ = (
        """Bring a robot arm's end-effector frame to a target pose (position and orientation) by joint torques.

    ## Description
    The compiled model of :mod:`mr_gym.symbolic` integrated as in :class:`~mr_gym.envs.ReachEnv`; the target is a
    frame in SE(3), drawn with its axes when rendered.

    ## Observation Space
    ``Box(float32)`` of ``cos q`` (n), ``sin q`` (n), ``qd / qd_limits`` (n), the tip position (3) and rotation
    (6: the first two columns of ``R_sb``), the target position (3) and rotation (6, the same form), and the body
    error twist ``V_b = log(T_sb^-1 T_sd) = (omega theta, v theta)`` (6; ch 3, eq 3.87).

    ## Rewards
    ``-distance_weight d - rotation_weight theta + fine_weight (2 - tanh(d / 0.05) - tanh(theta / 0.25)) / 2
    - ctrl_cost |action|^2`` each step, with ``d = |p_d - p|`` and ``theta = |omega theta|`` the angle between the
    tool's and the target's orientations (the ``tanh`` term, ``fine_scales = (0.05, 0.25)``, rewards the last
    centimetres, where the linear terms barely change). ``info`` has ``distance``, ``rotation_error``,
    ``reward_dist``, ``reward_rot``, ``reward_fine``, ``reward_ctrl`` and ``is_success`` (within 2 cm and 0.1 rad).
"""
        + _DOC_COMMON
    )
    task_class = PoseReachTask


class PoseReachVectorEnv(ArmVectorEnv, VectorEnv):  # VectorEnv named: skrl reads direct bases
    """The native batched form of :class:`PoseReachEnv`."""

    task_class = PoseReachTask


class GoalPoseReachEnv(GoalEnv, ArmEnv):
    __doc__ = (
        """The full-pose reaching task in goal-conditioned form, for hindsight experience replay.

    ## Description
    As :class:`PoseReachEnv`, with a ``Dict`` observation and a vectorised
    ``compute_reward(achieved_goal, desired_goal, info)``.

    ## Observation Space
    ``Dict(observation=Box(cos q, sin q, qd / qd_limits, tip, tip_rot), achieved_goal=Box(tip, tip_rot),
    desired_goal=Box(target, target_rot))``: each goal a position and a 6D rotation (9 numbers).

    ## Rewards
    ``reward_type="sparse"`` (default): ``-1`` until within 2 cm and 0.1 rad of the goal, then ``0``;
    ``"dense"``: ``-(distance_weight distance + rotation_weight angle)``. The env's reward is exactly
    ``compute_reward`` of the observed goals (no control cost).
"""
        + _DOC_COMMON
    )
    task_class = GoalPoseReachTask


class GoalPoseReachVectorEnv(GoalEnv, ArmVectorEnv, VectorEnv):  # VectorEnv named: skrl reads direct bases
    """The native batched form of :class:`GoalPoseReachEnv`."""

    task_class = GoalPoseReachTask
