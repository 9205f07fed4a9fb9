"""The environment ids, registered with Gymnasium under the namespace ``mr`` without importing it early.

:func:`register` adds every id to Gymnasium's registry; :func:`register_when_gymnasium_loads` (run by
``import mr_gym``) calls it now if Gymnasium is imported already, else right after Gymnasium's own import
completes (an import hook that removes itself), so ``import mr_gym.symbolic`` costs no RL stack while
``import mr_gym; gym.make("mr/Reach2R-v0")`` still works. The entry points name the task modules; nothing
here imports them.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
import warnings

__all__ = [
    "ALL_IDS",
    "ANY_ARM",
    "ENV_IDS",
    "LONGER_EPISODES",
    "MAX_EPISODE_STEPS",
    "SPECS",
    "SWING_LIMITS",
    "SWING_SPEEDS",
    "TABLE",
    "TABLE_DAMPING",
    "register",
    "register_when_gymnasium_loads",
]

TABLE = (0.0, 0.0, -9.81)
#: Viscous joint damping of the table-top arms (N m s/rad), as geared motors have (MuJoCo's Reacher damps its
#: joints too): about the inertia each joint moves, stretched out, over 1.3 s (shoulder) to 0.7 s (wrist).
#: Left alone, the arm comes to rest; learned reaching converges sooner (docs/training.md).
TABLE_DAMPING = {"planar_2r": (2.0, 0.5), "planar_3r": (3.0, 0.6, 0.1)}

_REACH = ("reach:ReachEnv", "reach:ReachVectorEnv")
_GOAL = ("reach:GoalReachEnv", "reach:GoalReachVectorEnv")
_TRACK = ("track:TorqueTrackEnv", "track:TorqueTrackVectorEnv")
_POSE = ("pose:PoseReachEnv", "pose:PoseReachVectorEnv")
_GOAL_POSE = ("pose:GoalPoseReachEnv", "pose:GoalPoseReachVectorEnv")
_SWING = ("swingup:SwingUpEnv", "swingup:SwingUpVectorEnv")
_AROUND = ("around:ReachAroundEnv", "around:ReachAroundVectorEnv")
#: the underactuated 2R's torque limits (N m): the Pendubot's shoulder, the Acrobot's elbow; too small to lift the
#: arm directly (19.6 N m holds it straight out, 4.9 N m its forearm)
SWING_LIMITS = (8.0, 4.0)
#: and their speed limits (rad/s): a free swing up passes 4 pi, the table-top arms' limit
SWING_SPEEDS = (6 * 3.141592653589793, 6 * 3.141592653589793)

#: id -> (single env, vector env, keyword arguments); the envs are ``mr_gym.envs.tasks.<module>:<class>``
SPECS = {
    # planar reaching on a table, like MuJoCo's Reacher: gravity along the joint axes does no work
    "mr/Reach2R-v0": (
        *_REACH,
        {"robot": "planar_2r", "robot_kwargs": {"gravity": TABLE}, "damping": TABLE_DAMPING["planar_2r"]},
    ),
    "mr/Reach3R-v0": (
        *_REACH,
        {"robot": "planar_3r", "robot_kwargs": {"gravity": TABLE}, "damping": TABLE_DAMPING["planar_3r"]},
    ),
    "mr/ReachUR5-v0": (*_REACH, {"robot": "ur5"}),
    "mr/GoalReachUR5-v0": (*_GOAL, {"robot": "ur5"}),
    "mr/TorqueTrack2R-v0": (*_TRACK, {"robot": "planar_2r"}),
    "mr/TorqueTrackUR5-v0": (*_TRACK, {"robot": "ur5"}),
    # the Franka Panda from its URDF (7 joints with position limits: the envs stop them there)
    "mr/ReachPanda-v0": (*_REACH, {"robot": "panda"}),
    "mr/GoalReachPanda-v0": (*_GOAL, {"robot": "panda"}),
    "mr/TorqueTrackPanda-v0": (*_TRACK, {"robot": "panda"}),
    # full-pose targets (position and orientation, the matrix logarithm's error twist), with goal twins for HER
    "mr/PoseReachUR5-v0": (*_POSE, {"robot": "ur5"}),
    "mr/PoseReachPanda-v0": (*_POSE, {"robot": "panda"}),
    "mr/GoalPoseReachUR5-v0": (*_GOAL_POSE, {"robot": "ur5"}),
    "mr/GoalPoseReachPanda-v0": (*_GOAL_POSE, {"robot": "panda"}),
    # reaching around 1-4 spheres between the start and the target, the links as capsules; a collision ends it
    "mr/ReachAroundPanda-v0": (*_AROUND, {"robot": "panda"}),
    # underactuated swing-up: the planar 2R in a vertical plane with one passive joint
    "mr/AcrobotSwingUp-v0": (
        *_SWING,
        {
            "robot": "planar_2r",
            "robot_kwargs": {"tau_limits": SWING_LIMITS, "qd_limits": SWING_SPEEDS},
            "actuated": (False, True),
            "substeps": 4,
        },
    ),
    "mr/PendubotSwingUp-v0": (
        *_SWING,
        {
            "robot": "planar_2r",
            "robot_kwargs": {"tau_limits": SWING_LIMITS, "qd_limits": SWING_SPEEDS},
            "actuated": (True, False),
            "substeps": 4,
        },
    ),
}
#: the families for any arm: ``gym.make("mr/Reach-v0", robot=<a Robot, a shipped name or a URDF path>)``;
#: ``robot`` is registered as ``None`` (no arm), so leaving it out is an error that lists the choices
ANY_ARM = {
    "mr/Reach-v0": (*_REACH, {"robot": None}),
    "mr/GoalReach-v0": (*_GOAL, {"robot": None}),
    "mr/TorqueTrack-v0": (*_TRACK, {"robot": None}),
    "mr/PoseReach-v0": (*_POSE, {"robot": None}),
    "mr/GoalPoseReach-v0": (*_GOAL_POSE, {"robot": None}),
    "mr/ReachAround-v0": (*_AROUND, {"robot": None}),
}
#: the registered ids with a fixed arm (every test runs on each)
ENV_IDS = tuple(SPECS)
#: every registered id: those and the any-arm families
ALL_IDS = ENV_IDS + tuple(ANY_ARM)
MAX_EPISODE_STEPS = 200
#: the ids whose episodes are longer (steps): a swing-up takes several swings, then 2 s upright
LONGER_EPISODES = {"mr/AcrobotSwingUp-v0": 500, "mr/PendubotSwingUp-v0": 500}


def register() -> None:
    """Register every id with Gymnasium (those already registered are left as they are)."""
    import gymnasium as gym

    for env_id, (single, vector, kwargs) in {**SPECS, **ANY_ARM}.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=f"mr_gym.envs.tasks.{single}",
                vector_entry_point=f"mr_gym.envs.tasks.{vector}",
                max_episode_steps=LONGER_EPISODES.get(env_id, MAX_EPISODE_STEPS),
                kwargs=kwargs,
            )


class _RegisterAfter(importlib.abc.Loader):
    """Gymnasium's own loader, then :func:`register`."""

    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        self.loader.exec_module(module)
        try:
            register()
        except Exception as e:  # never break Gymnasium's import; say why the ids are missing
            warnings.warn(f"mr-gym: the env ids could not be registered ({type(e).__name__}: {e})", stacklevel=2)

    def __getattr__(self, name):
        return getattr(self.loader, name)


class _WhenGymnasiumLoads(importlib.abc.MetaPathFinder):
    """Finds nothing itself: wraps Gymnasium's loader in :class:`_RegisterAfter`, once, then steps aside."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisterAfter(spec.loader)
        return spec


def register_when_gymnasium_loads() -> None:
    """:func:`register` now if Gymnasium is imported, else as soon as its import completes."""
    if "gymnasium" in sys.modules:
        register()
    elif not any(isinstance(f, _WhenGymnasiumLoads) for f in sys.meta_path):
        sys.meta_path.insert(0, _WhenGymnasiumLoads())
