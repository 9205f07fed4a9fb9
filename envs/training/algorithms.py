"""The one registry of training algorithms: what each is, how it is built from hyperparameters and loaded."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from .errors import RunError
from .limits import check_buffer_memory, pop_policy_kwargs

__all__ = ["ALGORITHMS", "Algorithm", "LinearSchedule"]

#: hyperparameters SB3 takes as a schedule of the remaining progress (1 at the start, 0 at the end)
SCHEDULED = ("learning_rate", "clip_range")


class LinearSchedule:
    """``"lin_3e-4"`` (rl-zoo3's notation): ``initial * progress_remaining``, from ``initial`` down to 0 at the
    end of training. A class rather than a closure, so a saved model pickles it."""

    def __init__(self, initial: float):
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial

    def __repr__(self):
        return f"lin_{self.initial:g}"

    @classmethod
    def parse(cls, name: str, value):
        """A number as it is; ``"lin_X"`` as a schedule; anything else is a :class:`RunError` naming ``name``."""
        if not isinstance(value, str):
            return value
        try:
            kind, initial = value.split("_", 1)
            if kind != "lin":
                raise ValueError
            return cls(float(initial))
        except ValueError:
            raise RunError(f"{name} takes a number or lin_<initial> (linear decay to 0); got {value!r}") from None

    @classmethod
    def initial_and_decay(cls, name: str, value) -> tuple[float, bool]:
        """``value`` (a number or ``"lin_X"``, checked by :meth:`parse`) as its initial value and whether it decays
        linearly to 0: the table's rate for a trainer that anneals with a flag of its own (CleanRL's
        ``--anneal-lr``, an RLlib schedule)."""
        v = cls.parse(name, value)
        return (v.initial, True) if isinstance(v, cls) else (float(v), False)


@dataclass(frozen=True)
class Algorithm:
    """One stable-baselines3 algorithm: its name on the command line, its class, whether it learns off-policy
    (a replay buffer: hindsight relabelling and action noise need one), and the module that holds the class
    (SB3's own, or ours: ``.average_reward`` for ``ar-eapo``, an SB3 subclass)."""

    name: str
    class_name: str
    off_policy: bool
    module: str = "stable_baselines3"

    @property
    def in_sb3(self) -> bool:
        """Whether the class is SB3's own (what rl-zoo3 knows)."""
        return self.module == "stable_baselines3"

    def sb3_class(self):
        import importlib

        return getattr(importlib.import_module(self.module, __package__), self.class_name)

    def build(self, venv, hyperparams: dict, seed: int, tensorboard_log=None):
        """The untrained model on ``venv``: :data:`~.limits.POLICY_KWARGS` (``net_arch``, ``log_std_init``,
        ``state_dependent_std``: the policy's keywords), ``her`` (+
        ``n_sampled_goal``, ``goal_selection_strategy``) and ``action_noise_std`` are translated; every other hyperparameter is the SB3 constructor's keyword.
        The buffer's memory is checked first (:func:`~.limits.check_buffer_memory`)."""
        dict_obs = isinstance(venv.observation_space, gym.spaces.Dict)
        if hyperparams.get("her") and not dict_obs:
            raise RunError("her = true needs a goal env (a Dict observation: mr/GoalReach*)")
        check_buffer_memory(self.off_policy, hyperparams, venv.num_envs, venv.observation_space, venv.action_space)
        hp = dict(hyperparams)
        for key in SCHEDULED:
            if key in hp:
                hp[key] = LinearSchedule.parse(key, hp[key])
        policy_kwargs = pop_policy_kwargs(hp)
        kwargs = {"policy_kwargs": policy_kwargs} if policy_kwargs else {}
        if hp.pop("her", False):
            if not self.off_policy:
                raise RunError(
                    f"hindsight experience replay needs an off-policy algorithm ({', '.join(off_policy_names())})"
                )
            from stable_baselines3 import HerReplayBuffer

            kwargs["replay_buffer_class"] = HerReplayBuffer
            kwargs["replay_buffer_kwargs"] = {
                k: hp.pop(k) for k in ("n_sampled_goal", "goal_selection_strategy") if k in hp
            }
        std = hp.pop("action_noise_std", None)
        if std:
            from stable_baselines3.common.noise import NormalActionNoise

            n = venv.action_space.shape[0]
            kwargs["action_noise"] = NormalActionNoise(np.zeros(n), std * np.ones(n))
        policy = "MultiInputPolicy" if dict_obs else "MlpPolicy"
        try:
            return self.sb3_class()(policy, venv, seed=seed, tensorboard_log=tensorboard_log, verbose=0, **kwargs, **hp)
        except TypeError as e:  # an unknown hyperparameter
            raise RunError(f"{self.class_name} does not take these hyperparameters: {e}") from None

    def load(self, path, env=None):
        """A saved model (``model.zip`` or a checkpoint)."""
        return self.sb3_class().load(path, env=env)


#: name -> algorithm, the only list of them
ALGORITHMS = {
    a.name: a
    for a in (
        Algorithm("sac", "SAC", True),
        Algorithm("td3", "TD3", True),
        Algorithm("ppo", "PPO", False),
        Algorithm("ar-eapo", "AverageRewardPPO", False, ".average_reward"),
    )
}


def off_policy_names():
    return [name for name, a in ALGORITHMS.items() if a.off_policy]
