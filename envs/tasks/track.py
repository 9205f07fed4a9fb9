"""Torque control: track a reference joint trajectory with joint torques."""

from __future__ import annotations

import math

import numpy as np
from gymnasium.vector import VectorEnv

from mr_gym.symbolic.checks import check_number

from ..env import ArmEnv, ArmVectorEnv
from ..kernels import track
from ..layout import ObsLayout
from ..task import ArmTask
from ..trajectories import point_to_point
from .sampling import sample_around_home, uniform

__all__ = ["TorqueTrackEnv", "TorqueTrackVectorEnv", "TrackTask"]


class TrackTask(ArmTask):
    """Hold ``q_start`` for ``hold`` seconds, move to ``q_goal`` along a quintic in ``duration`` seconds, hold."""

    name = "track"
    info_keys = ("tracking_error", "reward_track", "reward_ctrl")
    reset_options = {"q_start": "joints", "q_goal": "joints"}

    def __init__(
        self,
        num=1,
        robot="planar_2r",
        *,
        hold: float = 0.5,
        duration: float = 2.0,
        max_move: float = 1.0,
        tracking_weight: float = 1.0,
        success_threshold: float = 0.05,
        episode_seconds: float = 4.0,
        home=None,
        **kwargs,
    ):
        kwargs.setdefault("ctrl_cost", 1e-3)
        super().__init__(num, robot, **kwargs)
        if kwargs.get("control", "torque") != "torque":
            raise ValueError("the tracking task is torque control: control must be 'torque'")
        self.hold = check_number("hold", hold)
        self.duration = check_number("duration", duration, positive=True)
        self.max_move = check_number("max_move", max_move)
        self.tracking_weight = check_number("tracking_weight", tracking_weight)
        self.success_threshold = check_number("success_threshold", success_threshold, positive=True)
        self.episode_seconds = check_number("episode_seconds", episode_seconds, positive=True)
        p = self.physics
        self.home = self.checked_home(home)
        self.q_start = np.zeros((p.num, p.n))
        self.q_goal = np.zeros((p.num, p.n))
        n = p.n
        self.layout = ObsLayout(
            [("cos_q", n), ("sin_q", n), ("qd", n), ("error", n), ("velocity_error", n), ("phase", 1)]
        )
        #: the kernel's ``off`` argument: where each of its fields starts
        self._offsets = self.layout.offsets(("cos_q", "sin_q", "qd", "error", "velocity_error", "phase"))
        self.single_observation_space = self.layout.box(
            {"cos_q": (-1, 1), "sin_q": (-1, 1), "qd": (-1, 1), "error": (-math.pi, math.pi),
             "velocity_error": (-1, 1), "phase": (0, 1)}
        )  # fmt: skip
        self.alloc_obs()

    def sample(self, i, rng, options):
        p = self.physics
        qa = sample_around_home(p, self.home, rng, 0.5)
        qb = p.within_limits(qa + uniform(rng, -self.max_move, self.max_move, p.n))
        self.q_start[i] = options.get("q_start", qa)
        self.q_goal[i] = options.get("q_goal", qb)
        p.q[i] = self.q_start[i]
        p.qd[i] = 0.0

    def reference(self, t=None):
        """``(q_ref, qd_ref, qdd_ref)`` at the tasks' times (or ``t``), each ``(B, n)``."""
        p = self.physics
        return point_to_point(self.q_start, self.q_goal, p.t if t is None else t, self.hold, self.duration)

    def observe_kernels(self):
        return track, track  # one kernel for the batch and for a row

    def observe_args(self, rows=slice(None)):
        p = self.physics
        return (p.q[rows], p.qd[rows], p.a[rows], p.t[rows], self.q_start[rows], self.q_goal[rows], self.hold,
                self.duration, p.qd_limits, self.episode_seconds, self.tracking_weight, self.ctrl_cost,
                self.success_threshold, self._offsets, self.obs[rows], self.out[rows])  # fmt: skip

    def render_targets(self, i):
        return {"reference": self.reference()[0][i]}


class TorqueTrackEnv(ArmEnv):
    """Track a reference joint trajectory with joint torques, under gravity.

    ## Description
    A quintic point-to-point motion (Modern Robotics ch 9): hold the start for
    ``hold`` = 0.5 s, move to a goal up to ``max_move`` = 1 rad away per joint in
    ``duration`` = 2 s, hold it to the end. The arm starts on the reference, at
    rest. The model-based reference is computed-torque control (``mr_gym.envs.baselines``).

    ## Action Space
    ``Box(-1, 1, (n,), float32)``: joint torques as fractions of ``tau_limits``
    (``gravity_compensation=True`` adds ``g(q)``).

    ## Observation Space
    ``Box(float32)``: ``cos q``, ``sin q``, ``qd / qd_limits``, the tracking
    error ``q_ref - q`` wrapped to ``[-pi, pi]``, the velocity error
    ``(qd_ref - qd) / (2 qd_limits)``, and the episode phase ``t / 4 s``.

    ## Rewards
    ``-tracking_weight * |q_ref - q| - ctrl_cost * |action|^2``. ``info`` has
    ``tracking_error`` (the largest joint error, rad), ``reward_track``,
    ``reward_ctrl`` and ``is_success`` (``tracking_error < success_threshold`` = 0.05 rad).

    ## Starting State
    Arms without a ``home`` (the planar ones): start angles uniform within their
    limits; the UR5 (``Robot.home``, or the ``home=`` argument): ``home`` +- 0.5 rad. ``reset(options={"q_start": ..., "q_goal": ...})`` fixes them.

    ## Episode End
    Truncation after 200 steps (4 s); termination only if the integration became unstable.

    ## Arguments
    ``robot``, ``gravity_compensation``, ``sim`` or its fields ``dt``, ``substeps``, ``integrator``,
    ``damping``, ``home``, ``hold``, ``duration``, ``max_move``, ``tracking_weight``, ``ctrl_cost``,
    ``success_threshold``, ``render_mode``.

    ## Version History
    * v0: initial release.
    """

    task_class = TrackTask


class TorqueTrackVectorEnv(ArmVectorEnv, VectorEnv):  # VectorEnv named: skrl reads direct bases
    """The native batched form of :class:`TorqueTrackEnv`."""

    task_class = TrackTask
