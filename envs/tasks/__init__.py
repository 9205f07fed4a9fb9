"""The tasks: reaching a point (and its goal-conditioned form) and tracking a joint trajectory."""

from .reach import GoalReachEnv, GoalReachTask, GoalReachVectorEnv, ReachEnv, ReachTask, ReachVectorEnv
from .track import TorqueTrackEnv, TorqueTrackVectorEnv, TrackTask

__all__ = [
    "GoalReachEnv",
    "GoalReachTask",
    "GoalReachVectorEnv",
    "ReachEnv",
    "ReachTask",
    "ReachVectorEnv",
    "TorqueTrackEnv",
    "TorqueTrackVectorEnv",
    "TrackTask",
]
