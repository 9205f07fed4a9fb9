"""rl-zoo3 hyperparameter files from ``hyperparams.toml``: RL Baselines3 Zoo trains with our tuned settings.

    mr-gym zoo-config --algo ppo --out ppo.yml
    python -m rl_zoo3.train --algo ppo --env mr/Reach2R-v0 --gym-packages mr_gym -conf ppo.yml

One YAML file per algorithm, one entry per registered env with a fixed arm, in the zoo's own
format: ``n_envs`` and ``n_timesteps`` (our tuned run), ``policy`` (``MultiInputPolicy`` for the
goal envs' ``Dict`` observations), the SB3 keywords as they are, and the three we translate:
``net_arch`` and ``log_std_init`` -> ``policy_kwargs``, ``her`` -> ``replay_buffer_class: HerReplayBuffer`` with its
``replay_buffer_kwargs``, ``action_noise_std`` -> ``noise_type: normal`` / ``noise_std``; the table's ``env_kwargs``
(and ``mr-gym zoo-config --randomize FIELD=VALUE``: ``env_kwargs.randomize``) as the zoo's own
``env_kwargs``, which it passes to ``gym.make``. The
zoo steps its ``n_envs`` single envs in a ``DummyVecEnv``; ``mr-gym train`` steps them as one
batch (:class:`~mr_gym.envs.sb3.SB3VecEnv`), which is what makes hundreds of envs cheap.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from .algorithms import ALGORITHMS
from .config import check_env_kwargs
from .errors import RunError
from .hyperparams import load_hyperparams, tuned_env_kwargs, tuned_run
from .limits import pop_policy_kwargs
from .rundir import check_file

__all__ = ["write_zoo_config", "zoo_config", "zoo_entry"]


def _python(value) -> str:
    return repr(value)


def zoo_entry(env_id: str, algo: str, env_kwargs: dict | None = None) -> dict:
    """One env's rl-zoo3 hyperparameters for ``algo`` (a dict the zoo's YAML loader would give); ``env_kwargs``
    (checked as ``mr-gym train``'s) go over the table's as its ``env_kwargs``."""
    from mr_gym import envs  # noqa: F401 - registers the ids

    hp = load_hyperparams(env_id, algo)
    run = tuned_run(env_id, algo)
    goal = isinstance(gym.make(env_id).observation_space, gym.spaces.Dict)
    entry = {"n_envs": run["n_envs"], "n_timesteps": float(run["timesteps"]),
             "policy": "MultiInputPolicy" if goal else "MlpPolicy"}  # fmt: skip
    policy_kwargs = pop_policy_kwargs(hp)
    if policy_kwargs:
        entry["policy_kwargs"] = f"dict({', '.join(f'{k}={_python(v)}' for k, v in policy_kwargs.items())})"
    if hp.pop("her", False):
        entry["replay_buffer_class"] = "HerReplayBuffer"
        kwargs = ", ".join(
            f"{k}={_python(hp.pop(k))}" for k in ("n_sampled_goal", "goal_selection_strategy") if k in hp
        )
        entry["replay_buffer_kwargs"] = f"dict({kwargs})"
    std = hp.pop("action_noise_std", None)
    if std:
        entry["noise_type"] = "normal"
        entry["noise_std"] = float(std)
    entry.update(hp)
    env_kwargs = check_env_kwargs(env_id, {**tuned_env_kwargs(env_id, algo), **(env_kwargs or {})})
    if env_kwargs:
        entry["env_kwargs"] = env_kwargs
    return entry


def zoo_config(algo: str, env_kwargs: dict | None = None) -> dict:
    """Every registered fixed-arm env's :func:`zoo_entry` for ``algo`` (with ``env_kwargs``), keyed by env id (the
    zoo's ``-conf`` file)."""
    from mr_gym.envs import ENV_IDS

    if algo not in ALGORITHMS:
        raise RunError(f"unknown algorithm {algo!r}; choose one of {', '.join(ALGORITHMS)}")
    if not ALGORITHMS[algo].in_sb3:
        zoo = ", ".join(name for name, a in ALGORITHMS.items() if a.in_sb3)
        raise RunError(f"{algo} is mr-gym's own learner, not one rl-zoo3 knows ({zoo}); train it with mr-gym train")
    return {env_id: zoo_entry(env_id, algo, env_kwargs) for env_id in ENV_IDS}


def write_zoo_config(algo: str, path, env_kwargs: dict | None = None) -> Path:
    """Write :func:`zoo_config` as YAML to ``path`` (folders are created); the algorithm and the path are
    checked, and the file's text made, before anything is written."""
    import yaml

    path = Path(path)
    header = f"# rl-zoo3 hyperparameters for {algo}, written by `mr-gym zoo-config` from mr-gym's hyperparams.toml\n"
    text = header + yaml.safe_dump(zoo_config(algo, env_kwargs), sort_keys=False)
    check_file(path, "--out")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as e:
        raise RunError(f"cannot write {path} ({e.strerror or e})") from None
    return path
