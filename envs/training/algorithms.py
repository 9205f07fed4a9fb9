"""The one registry of training algorithms: what each is, how it is built from hyperparameters and loaded."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from .config import RunError

__all__ = ["ALGORITHMS", "Algorithm"]


@dataclass(frozen=True)
class Algorithm:
    """One stable-baselines3 algorithm: its name on the command line, its class, whether it learns off-policy
    (a replay buffer: hindsight relabelling and action noise need one)."""

    name: str
    class_name: str
    off_policy: bool

    def sb3_class(self):
        import stable_baselines3

        return getattr(stable_baselines3, self.class_name)

    def build(self, venv, hyperparams: dict, seed: int, tensorboard_log=None):
        """The untrained model on ``venv``: ``net_arch``, ``her`` (+ ``n_sampled_goal``, ``goal_selection_strategy``)
        and ``action_noise_std`` are translated; every other hyperparameter is the SB3 constructor's keyword."""
        hp = dict(hyperparams)
        kwargs = {"policy_kwargs": {"net_arch": hp.pop("net_arch")}} if "net_arch" in hp else {}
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
        policy = "MultiInputPolicy" if isinstance(venv.observation_space, gym.spaces.Dict) else "MlpPolicy"
        try:
            return self.sb3_class()(policy, venv, seed=seed, tensorboard_log=tensorboard_log, verbose=0, **kwargs, **hp)
        except TypeError as e:  # an unknown hyperparameter
            raise RunError(f"{self.class_name} does not take these hyperparameters: {e}") from None

    def load(self, path, env=None):
        """A saved model (``model.zip`` or a checkpoint)."""
        return self.sb3_class().load(path, env=env)


#: name -> algorithm, the only list of them
ALGORITHMS = {
    a.name: a for a in (Algorithm("sac", "SAC", True), Algorithm("td3", "TD3", True), Algorithm("ppo", "PPO", False))
}


def off_policy_names():
    return [name for name, a in ALGORITHMS.items() if a.off_policy]
