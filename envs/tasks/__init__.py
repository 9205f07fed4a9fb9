"""The tasks: reaching a point (and its goal-conditioned form), reaching a full pose (and its goal-conditioned
form), reaching around obstacles, tracking a joint trajectory and swinging an underactuated arm up."""

from .around import ReachAroundEnv, ReachAroundTask, ReachAroundVectorEnv
from .pose import (
    GoalPoseReachEnv,
    GoalPoseReachTask,
    GoalPoseReachVectorEnv,
    PoseReachEnv,
    PoseReachTask,
    PoseReachVectorEnv,
)
from .reach import GoalReachEnv, GoalReachTask, GoalReachVectorEnv, ReachEnv, ReachTask, ReachVectorEnv
from .track import TorqueTrackEnv, TorqueTrackVectorEnv, TrackTask

__all__ = [
    "GoalPoseReachEnv",
    "GoalPoseReachTask",
    "GoalPoseReachVectorEnv",
    "GoalReachEnv",
    "GoalReachTask",
    "GoalReachVectorEnv",
    "PoseReachEnv",
    "PoseReachTask",
    "PoseReachVectorEnv",
    "ReachAroundEnv",
    "ReachAroundTask",
    "ReachAroundVectorEnv",
    "ReachEnv",
    "ReachTask",
    "ReachVectorEnv",
    "TorqueTrackEnv",
    "TorqueTrackVectorEnv",
    "TrackTask",
]
