"""mr-gym's Gymnasium environments (ids in :mod:`mr_gym.registry`, registered by ``import mr_gym``).

``gymnasium.make("mr_gym:mr/Reach2R-v0")`` works in any process, without importing this first (Gymnasium
imports the module before the id); ``gymnasium.make_vec("mr_gym:mr/ReachUR5-v0", num_envs=1024)`` builds
the native batched environment.

The rooms: :mod:`.physics` (a batch of arms: state, integrator, limits, threads), :mod:`.task` (the task
base), :mod:`.tasks` (reaching, full poses, around obstacles, tracking, the swing-up, their shared sampling),
:mod:`.env` (the Gymnasium single and vector classes around a task), :mod:`.randomization` (domain
randomization: ``randomize=``), :mod:`.fused`, :mod:`.fused_random` and :mod:`.kernels` (the numba kernels),
:mod:`.skeleton` (the arm's skeleton, its links as capsules), :mod:`.baselines` (model-based controllers),
:mod:`.training` (SB3 training runs), :mod:`.cli` (the ``mr-gym`` command).
"""

from __future__ import annotations

from mr_gym.registry import ALL_IDS, ENV_IDS, MAX_EPISODE_STEPS, TABLE, TABLE_DAMPING

from .env import ArmEnv, ArmVectorEnv
from .layout import ObsLayout
from .physics import ArmPhysics
from .randomization import Randomization
from .sim import SimSpec
from .task import ArmTask
from .tasks import (
    GoalPoseReachEnv,
    GoalPoseReachVectorEnv,
    GoalReachEnv,
    GoalReachVectorEnv,
    PoseReachEnv,
    PoseReachVectorEnv,
    ReachAroundEnv,
    ReachAroundVectorEnv,
    ReachEnv,
    ReachVectorEnv,
    TorqueTrackEnv,
    TorqueTrackVectorEnv,
)

__all__ = [
    "ALL_IDS",
    "ENV_IDS",
    "MAX_EPISODE_STEPS",
    "TABLE",
    "TABLE_DAMPING",
    "ArmEnv",
    "ArmPhysics",
    "ArmTask",
    "ArmVectorEnv",
    "GoalPoseReachEnv",
    "GoalPoseReachVectorEnv",
    "GoalReachEnv",
    "GoalReachVectorEnv",
    "ObsLayout",
    "PoseReachEnv",
    "PoseReachVectorEnv",
    "Randomization",
    "ReachAroundEnv",
    "ReachAroundVectorEnv",
    "ReachEnv",
    "ReachVectorEnv",
    "SimSpec",
    "TorqueTrackEnv",
    "TorqueTrackVectorEnv",
]
