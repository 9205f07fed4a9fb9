"""mr-gym's Gymnasium environments, registered on import under the namespace ``mr``.

``gymnasium.make("mr_gym:mr/Reach2R-v0")`` works in any process, without importing
this first (Gymnasium imports the module before the id);
``gymnasium.make_vec("mr_gym:mr/ReachUR5-v0", num_envs=1024)`` builds the native
batched environment.
"""

from __future__ import annotations

import gymnasium as gym

from .core import ArmEnv, ArmTask, ArmVectorEnv
from .layout import ObsLayout
from .reach import GoalReachEnv, GoalReachVectorEnv, ReachEnv, ReachVectorEnv
from .sim import SimSpec
from .track import TorqueTrackEnv, TorqueTrackVectorEnv

__all__ = [
    "ALL_IDS",
    "ENV_IDS",
    "TABLE",
    "TABLE_DAMPING",
    "ArmEnv",
    "ArmTask",
    "ArmVectorEnv",
    "GoalReachEnv",
    "GoalReachVectorEnv",
    "ObsLayout",
    "ReachEnv",
    "ReachVectorEnv",
    "SimSpec",
    "TorqueTrackEnv",
    "TorqueTrackVectorEnv",
]

TABLE = (0.0, 0.0, -9.81)
#: Viscous joint damping of the table-top arms (N m s/rad), as geared motors have (MuJoCo's Reacher damps its
#: joints too): about the inertia each joint moves, stretched out, over 1.3 s (shoulder) to 0.7 s (wrist).
#: Left alone, the arm comes to rest; learned reaching converges sooner (see the README's training section).
TABLE_DAMPING = {"planar_2r": (2.0, 0.5), "planar_3r": (3.0, 0.6, 0.1)}

#: id -> (single env class, vector env class, keyword arguments)
_SPECS = {
    # planar reaching on a table, like MuJoCo's Reacher: gravity along the joint axes does no work
    "mr/Reach2R-v0": (
        "reach:ReachEnv",
        "reach:ReachVectorEnv",
        {"robot": "planar_2r", "robot_kwargs": {"gravity": TABLE}, "damping": TABLE_DAMPING["planar_2r"]},
    ),
    "mr/Reach3R-v0": (
        "reach:ReachEnv",
        "reach:ReachVectorEnv",
        {"robot": "planar_3r", "robot_kwargs": {"gravity": TABLE}, "damping": TABLE_DAMPING["planar_3r"]},
    ),
    "mr/ReachUR5-v0": ("reach:ReachEnv", "reach:ReachVectorEnv", {"robot": "ur5"}),
    "mr/GoalReachUR5-v0": ("reach:GoalReachEnv", "reach:GoalReachVectorEnv", {"robot": "ur5"}),
    "mr/TorqueTrack2R-v0": ("track:TorqueTrackEnv", "track:TorqueTrackVectorEnv", {"robot": "planar_2r"}),
    "mr/TorqueTrackUR5-v0": ("track:TorqueTrackEnv", "track:TorqueTrackVectorEnv", {"robot": "ur5"}),
    # the Franka Panda from its URDF (7 joints with position limits: the envs stop them there)
    "mr/ReachPanda-v0": ("reach:ReachEnv", "reach:ReachVectorEnv", {"robot": "panda"}),
    "mr/GoalReachPanda-v0": ("reach:GoalReachEnv", "reach:GoalReachVectorEnv", {"robot": "panda"}),
    "mr/TorqueTrackPanda-v0": ("track:TorqueTrackEnv", "track:TorqueTrackVectorEnv", {"robot": "panda"}),
}
#: the families for any arm: ``gym.make("mr/Reach-v0", robot=<a Robot, a shipped name or a URDF path>)``
_ANY_ARM = {
    "mr/Reach-v0": ("reach:ReachEnv", "reach:ReachVectorEnv", {"robot": "ur5"}),
    "mr/GoalReach-v0": ("reach:GoalReachEnv", "reach:GoalReachVectorEnv", {"robot": "ur5"}),
    "mr/TorqueTrack-v0": ("track:TorqueTrackEnv", "track:TorqueTrackVectorEnv", {"robot": "ur5"}),
}
#: the registered ids with a fixed arm (every test runs on each)
ENV_IDS = tuple(_SPECS)
#: every registered id: those and the any-arm families
ALL_IDS = ENV_IDS + tuple(_ANY_ARM)
MAX_EPISODE_STEPS = 200

for _id, (_single, _vector, _kwargs) in {**_SPECS, **_ANY_ARM}.items():
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point=f"{__name__}.{_single}",
            vector_entry_point=f"{__name__}.{_vector}",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=_kwargs,
        )
