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
    "MAX_EPISODE_STEPS",
    "SPECS",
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
}
#: the families for any arm: ``gym.make("mr/Reach-v0", robot=<a Robot, a shipped name or a URDF path>)``;
#: ``robot`` is registered as ``None`` (no arm), so leaving it out is an error that lists the choices
ANY_ARM = {
    "mr/Reach-v0": (*_REACH, {"robot": None}),
    "mr/GoalReach-v0": (*_GOAL, {"robot": None}),
    "mr/TorqueTrack-v0": (*_TRACK, {"robot": None}),
}
#: the registered ids with a fixed arm (every test runs on each)
ENV_IDS = tuple(SPECS)
#: every registered id: those and the any-arm families
ALL_IDS = ENV_IDS + tuple(ANY_ARM)
MAX_EPISODE_STEPS = 200


def register() -> None:
    """Register every id with Gymnasium (those already registered are left as they are)."""
    import gymnasium as gym

    for env_id, (single, vector, kwargs) in {**SPECS, **ANY_ARM}.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=f"mr_gym.envs.tasks.{single}",
                vector_entry_point=f"mr_gym.envs.tasks.{vector}",
                max_episode_steps=MAX_EPISODE_STEPS,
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
