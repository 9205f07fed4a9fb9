"""Reaching: bring the end-effector to a target sampled in the reachable workspace."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv

from mr_gym.symbolic.checks import check_number

from ..env import ArmEnv, ArmVectorEnv
from ..layout import ObsLayout
from ..task import ArmTask
from .sampling import sample_around_home

__all__ = [
    "GoalConditioned",
    "GoalEnv",
    "GoalReachEnv",
    "GoalReachTask",
    "GoalReachVectorEnv",
    "ReachEnv",
    "ReachTask",
    "ReachVectorEnv",
]


class ReachTask(ArmTask):
    """Targets come from forward kinematics of random joint vectors, so every one is reachable."""

    name = "reach"
    info_keys = ("distance", "reward_dist", "reward_ctrl")
    reset_options = {"target": "point", "q": "joints", "qd": "speeds"}
    #: the fused kernel (``<name>_serial`` / ``_parallel`` of :mod:`mr_gym.envs.fused`) that observes the task
    observe_kernel = "reach"

    def __init__(
        self,
        num=1,
        robot="planar_2r",
        *,
        distance_weight: float = 1.0,
        success_threshold: float | None = None,
        home=None,
        **kwargs,
    ):
        super().__init__(num, robot, **kwargs)
        p = self.physics
        r = p.robot
        self.distance_weight = check_number("distance_weight", distance_weight)
        if success_threshold is None:  # 5 % of the arm's length: 10 cm for the 2R, 12 cm for the 3R, 5 cm for the UR5
            success_threshold = 0.05 * (float(r.M[0, 3]) if r.planar else 1.0)
        self.success_threshold = check_number("success_threshold", success_threshold, positive=True)
        if r.planar:  # the links' lengths
            self.reach = float(r.M[0, 3])
        else:  # the farthest tip position over many configurations, with a margin
            qs = np.random.default_rng(0).uniform(r.q_limits[:, 0], r.q_limits[:, 1], (4096, r.n))
            self.reach = 1.2 * float(np.linalg.norm(p.model.fk(qs)[:, :3, 3], axis=1).max())
        self.dims = [0, 1] if r.planar else [0, 1, 2]
        self._dims = np.array(self.dims, dtype=np.int64)
        self.home = self.checked_home(home)
        at_home = p.model.fk(np.zeros(r.n) if self.home is None else self.home)[2, 3]
        self._floor = 0.05 if not r.planar and at_home > 0 else None  # see target_configuration
        low, high = p.clip_bounds if self.home is not None else (r.q_limits[:, 0].copy(), r.q_limits[:, 1].copy())
        #: the fused kernel ``target_tries``' arguments after the draws, up to the torques it holds against
        #: gravity (see :meth:`target_configuration`)
        self._tries = (np.zeros(r.n) if self.home is None else self.home.copy(), self.home is not None,
                       self.TARGET_SPREAD, low, high, bool(r.planar), self.reach,
                       -np.inf if self._floor is None else self._floor,
                       p.control == "torque" and not p.gravity_compensation)  # fmt: skip
        self.target = np.zeros((p.num, len(self.dims)))
        self.layout = ObsLayout(self._fields(p.n, len(self.dims)))
        #: the fused kernel's ``off`` argument: where each of its fields starts, in the layout's order
        self._offsets = self.layout.offsets(list(self.layout))
        self.single_observation_space = self._space()
        self.alloc_obs()
        p.thread_choice("observe", self.observe_kernel)

    def _fields(self, n, k):
        """The observation's fields ``(name, size)`` in order, for ``n`` joints and targets of ``k`` coordinates."""
        return [("cos_q", n), ("sin_q", n), ("qd", n), ("tip", k), ("target", k), ("error", k)]

    def _bounds(self):
        R = self.reach
        return {"cos_q": (-1, 1), "sin_q": (-1, 1), "qd": (-1, 1), "tip": (-R, R), "target": (-R, R),
                "error": (-2 * R, 2 * R)}  # fmt: skip

    def _space(self):
        return self.observation_box()

    def observation_box(self):
        return self.layout.box(self._bounds())

    #: a target's configuration must hold still against gravity with this fraction of the torque limits or less
    HOLD_FRACTION = 0.8
    #: a target's configuration is drawn up to this many times (the last kept if none is good)
    TARGET_TRIES = 1000
    #: a target's configuration is home plus uniform noise of up to this much a joint (radians)
    TARGET_SPREAD = 1.2
    #: tries drawn at once and tested in one kernel call (:attr:`TARGET_TRIES` is a multiple of it)
    TRY_BLOCK = 8

    def target_configuration(self, rng):
        """A target the arm can reach: a random configuration around home (+-:attr:`TARGET_SPREAD`, clipped into the limits;
        without a home, uniform within them) that makes a good target, the last of :attr:`TARGET_TRIES` if none
        does, and its tool pose ``T_sb`` (4, 4).

        A good target keeps away from the base axis (a singular, folded arm), above the floor (an arm whose tip at
        home is above its base stands on one: 5 cm or more; an arm hanging from its base, as a humanoid's does,
        has none) and, under torque control without gravity compensation, where the arm can hold still: the
        gravity torques of its configuration within :attr:`HOLD_FRACTION` of the limits (a target the motors
        cannot hold is no target). A planar arm's tip lies between 0.2 and 0.95 of its reach.

        The tries are the fused kernel ``target_tries``, :attr:`TRY_BLOCK` at a time; ``rng`` then gives up the
        draws of the tries made and no more, so the targets, and every draw after them, are those of one try at
        a time (``tests/test_envs.py`` checks both against such a loop)."""
        p = self.physics
        kernel = p.fused["target_tries"]
        qt, T = np.empty(p.n), np.empty((4, 4))
        hold = self.HOLD_FRACTION * p.tau_limits
        for _ in range(self.TARGET_TRIES // self.TRY_BLOCK):
            state = rng.bit_generator.state
            k = kernel(rng.random((self.TRY_BLOCK, p.n)), *self._tries, hold, qt, T)
            if k >= 0:
                rng.bit_generator.state = state
                rng.random((k + 1) * p.n)  # the draws of the tries made
                break
        return qt, T

    def target_pose(self, rng):
        """The tool pose ``T_sb`` (4, 4) of :meth:`target_configuration`."""
        return self.target_configuration(rng)[1]

    def sample(self, i, rng, options):
        p = self.physics
        T = self.target_pose(rng)
        p.q[i] = sample_around_home(p, self.home, rng, 0.3)
        p.qd[i] = 0.0
        self.target[i] = T[self.dims, 3]
        for key, where in (("target", self.target), ("q", p.q), ("qd", p.qd)):
            if key in options:
                where[i] = options[key]

    # ----- observation and reward
    def observe_args(self, rows=slice(None)):
        p = self.physics
        return (p.q[rows], p.qd[rows], p.a[rows], self.target[rows], p.qd_limits, self.distance_weight,
                self.ctrl_cost, self.success_threshold, self._dims, self._offsets, self.obs[rows],
                self.out[rows])  # fmt: skip

    def render_targets(self, i):
        t = np.zeros(3)
        t[self.dims] = self.target[i]
        return {"target": t}


class GoalConditioned:
    """What makes a task goal-conditioned (mixed in before the task): a ``reward_type`` and a ``Dict`` observation
    of :attr:`GOAL_KEYS`, each a span of the task's flat layout."""

    #: the Dict observation's keys, each a span of the flat layout: (first field, last field)
    GOAL_KEYS: dict = {}

    def __init__(self, num=1, robot="ur5", *, reward_type: str = "sparse", **kwargs):
        if reward_type not in ("sparse", "dense"):
            raise ValueError(f"reward_type must be 'sparse' or 'dense'; got {reward_type!r}")
        self.reward_type = reward_type
        super().__init__(num, robot, **kwargs)

    def _space(self):
        flat = self.observation_box()
        spaces = {}
        for key, (first, last) in self.GOAL_KEYS.items():
            s = self.layout.span(first, last)
            spaces[key] = gym.spaces.Box(flat.low[s], flat.high[s], dtype=np.float32)
        return gym.spaces.Dict(spaces)

    def observe(self):
        parts = {key: self.obs[:, self.layout.span(*span)] for key, span in self.GOAL_KEYS.items()}
        return {key: parts[key].copy() for key in self.single_observation_space.spaces}  # the space's key order


class GoalReachTask(GoalConditioned, ReachTask):
    """The reaching task as ``observation / achieved_goal / desired_goal`` for hindsight experience replay."""

    name = "goal_reach"
    GOAL_KEYS = {"observation": ("cos_q", "tip"), "achieved_goal": ("tip", "tip"), "desired_goal": ("target", "target")}

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """Vectorised over any leading batch shape, as SB3's ``HerReplayBuffer`` calls it."""
        d = np.linalg.norm(np.asarray(achieved_goal, float) - np.asarray(desired_goal, float), axis=-1)
        if self.reward_type == "sparse":
            return -(d >= self.success_threshold).astype(np.float64)
        return -self.distance_weight * d

    def compute(self, rows=None):
        super().compute(rows)
        # the env's reward is compute_reward exactly, so rewards HER relabels match the env's own
        for r in self.passes(rows):
            self.out[r, 0] = self.compute_reward(self.obs[r, self.layout["tip"]], self.target[r])


_DOC_COMMON = """
    ## Action Space
    ``Box(-1, 1, (n,), float32)``: joint torques as fractions of the robot's
    ``tau_limits`` (``control="torque"``, the default; with
    ``gravity_compensation=True`` the env adds ``g(q)``), or joint speeds as
    fractions of ``qd_limits`` (``control="velocity"``, kinematic).

    ## Starting State
    Arms without a ``home`` configuration (the planar ones): joint angles uniform
    within their limits, at rest. Arms with one (the UR5: elbow up, ``Robot.home``;
    or the ``home=`` argument): ``home`` plus uniform noise of +-0.3 rad. The target is the tip of a
    random configuration (planar: 20-95 % of the reach; UR5: 0.2 m or more
    from the base axis and 5 cm or more above the floor, the floor only for arms
    whose tip at home is above their base), so it is reachable; under torque
    control without gravity compensation its configuration is one the motors can
    hold still (gravity torques within 80 % of the limits).
    ``reset(options={"target": xyz, "q": ..., "qd": ...})`` fixes any of them.

    ## Episode End
    Truncation after ``max_episode_steps`` (200 = 4 s). Termination only if the
    integration became unstable (``info["reason"]`` says so; the state is kept finite).

    ## Arguments
    ``robot`` (a name or a ``mr_gym.symbolic.robots.Robot``), ``control``,
    ``gravity_compensation``, ``sim`` (a ``mr_gym.envs.SimSpec``) or its fields
    ``dt``, ``substeps``, ``integrator`` (``"euler"`` semi-implicit or ``"rk4"``)
    and ``damping`` (defaults: 0.02 s, 2, ``"euler"``, the robot's own ``damping``),
    ``home``, ``distance_weight``, ``ctrl_cost``,
    ``success_threshold`` (metres; default 5 % of the arm's length: 0.10 for the 2R,
    0.12 for the 3R, 0.05 for the UR5, whose arm is about 1 m), ``render_mode``.

    ## Version History
    * v0: initial release.
"""


class ReachEnv(ArmEnv):
    __doc__ = (
        """Reach a target with the end-effector of a robot arm driven by joint torques.

    ## Description
    The arm's dynamics are the compiled Lagrangian / Newton-Euler model of
    :mod:`mr_gym.symbolic`; the env integrates them. The agent must bring the tip to a
    target point in the workspace and keep it there. The planar arms
    (``mr/Reach2R-v0``, ``mr/Reach3R-v0``) lie on a table, like MuJoCo's Reacher
    (gravity along their joint axes does no work), with damped joints
    (``mr_gym.envs.TABLE_DAMPING``: left alone, they come to rest); the UR5 works under gravity.

    ## Observation Space
    ``Box(float32)`` of ``cos q`` (n), ``sin q`` (n), ``qd / qd_limits`` (n, in
    [-1, 1] by the speed limiter), the tip position, the target and
    ``target - tip`` (2 values each for planar arms, 3 for the UR5), bounded by
    the arm's reach.

    ## Rewards
    ``-distance_weight * |target - tip| - ctrl_cost * |action|^2`` each step.
    ``info`` has ``distance``, ``reward_dist``, ``reward_ctrl`` and
    ``is_success`` (distance below ``success_threshold``).
"""
        + _DOC_COMMON
    )
    task_class = ReachTask


class ReachVectorEnv(ArmVectorEnv, VectorEnv):  # VectorEnv named: skrl reads direct bases
    """The native batched form of :class:`ReachEnv` (``gymnasium.make_vec`` uses it)."""

    task_class = ReachTask


class GoalEnv:
    """An env whose task is goal-conditioned (mixed in before the env class): its ``compute_reward``, as
    Gymnasium-Robotics' ``GoalEnv`` and SB3's ``HerReplayBuffer`` call it."""

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        return self.task.compute_reward(achieved_goal, desired_goal, info)


class GoalReachEnv(GoalEnv, ArmEnv):
    __doc__ = (
        """The reaching task in goal-conditioned form, for hindsight experience replay (SB3's ``HerReplayBuffer``).

    ## Description
    As :class:`ReachEnv`, with a ``Dict`` observation and a vectorised
    ``compute_reward(achieved_goal, desired_goal, info)``.

    ## Observation Space
    ``Dict(observation=Box(cos q, sin q, qd / qd_limits, tip), achieved_goal=Box(tip), desired_goal=Box(target))``.

    ## Rewards
    ``reward_type="sparse"`` (default): ``-1`` until the tip is within
    ``success_threshold`` of the goal, then ``0``; ``"dense"``: ``-distance``.
    The env's reward is exactly ``compute_reward`` (no control cost), so the
    rewards HER relabels equal the env's own; ``info["reward_ctrl"]`` reports the effort.
"""
        + _DOC_COMMON
    )
    task_class = GoalReachTask


class GoalReachVectorEnv(GoalEnv, ArmVectorEnv, VectorEnv):  # VectorEnv named: skrl reads direct bases
    """The native batched form of :class:`GoalReachEnv`."""

    task_class = GoalReachTask
