"""The vector env a run trains on: the batched physics for many arms, SB3's ``DummyVecEnv`` for one.

A training run gives the batched physics one thread (:data:`ENV_THREADS`) unless its env arguments say
otherwise: a kernel's own timings cannot see what its threads cost the rest of the loop (OpenMP workers left
spinning after each parallel region take the core torch's update needs). The README's PPO command beside one
busy core took 344 s with the env's own choice and 51 s with one thread, and one thread is as fast on a quiet
machine (docs/reliability.md, the training-under-load table of ``make bench``).
"""

from __future__ import annotations

import gymnasium as gym

from .config import RunConfig
from .errors import RunError

__all__ = ["ENV_THREADS", "make_vec_env", "run_vec_env", "training_env_kwargs"]

#: the batched physics' thread count in training, unless ``--env-kwarg threads=...`` (``"auto"``: its own choice)
ENV_THREADS = 1


def training_env_kwargs(env_kwargs=None) -> dict:
    """A run's env arguments as training uses them: ``threads`` is :data:`ENV_THREADS` unless given."""
    return {"threads": ENV_THREADS, **(env_kwargs or {})}


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs=None):
    """``n_envs > 1``: the batched physics through :class:`~mr_gym.envs.sb3.SB3VecEnv`; else one env in a
    ``DummyVecEnv``. Either way under SB3's ``VecMonitor`` (episode returns for the logs)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from ..sb3 import SB3VecEnv

    env_kwargs = env_kwargs or {}
    if n_envs > 1:
        venv = SB3VecEnv(env_id, num_envs=n_envs, seed=seed, **training_env_kwargs(env_kwargs))
    else:
        venv = DummyVecEnv([lambda: gym.make(env_id, **env_kwargs)])
        venv.seed(seed)
    return VecMonitor(venv)


def run_vec_env(config: RunConfig, n_envs: int | None = None):
    """:func:`make_vec_env` of a run's config (``n_envs`` arms, default the config's); an env argument the env
    itself refuses (``ValueError``, ``TypeError``, ``LookupError``) is a :class:`RunError`."""
    try:
        return make_vec_env(config.env, n_envs or config.n_envs, config.seed, config.env_kwargs)
    except (ValueError, TypeError, LookupError) as e:
        raise RunError(f"{config.env} with {config.env_kwargs}: {e}") from None
