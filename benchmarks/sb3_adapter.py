"""What stable-baselines3's view of the batched physics costs: each env's 256 arms stepped through
:class:`mr_gym.envs.sb3.SB3VecEnv` (the per-arm info dicts SB3 reads, ``terminal_observation``, the same-step
resets) beside the native vector env itself, one thread each (training's default), in the same run, as a ratio.

    python -m benchmarks.sb3_adapter

``mr-gym train`` steps every PPO run of the training table through the adapter, 256 arms at a time.
"""

from __future__ import annotations

import numpy as np

from .rates import steady_rate, vector_rate
from .timing import table

ENV_IDS = ("mr/Reach2R-v0", "mr/PoseReachPanda-v0", "mr/ReachAroundPanda-v0", "mr/PendubotSwingUp-v0")
NUM_ENVS = 256
#: the adapter keeps at least this share of the native vector env's steps per second
TARGET = 0.5


def adapter_rate(env_id: str, num_envs: int = NUM_ENVS, seconds: float = 1.5) -> float:
    """Steps per second of ``SB3VecEnv(env_id, num_envs, threads=1)`` stepping random actions (fixed, as
    :func:`benchmarks.rates.vector_rate`'s), timed as the native env (:func:`benchmarks.rates.steady_rate`)."""
    from mr_gym.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv(env_id, num_envs=num_envs, seed=0, threads=1)
    venv.reset()
    acts = np.random.default_rng(0).uniform(-1, 1, (num_envs, *venv.action_space.shape)).astype(np.float32)
    rate = steady_rate(venv, acts, seconds, physics=venv.venv.unwrapped.task.physics)
    venv.close()
    return rate


def run() -> tuple[str, dict]:
    """The table, and each env's adapter rate over its native rate."""
    rows, ratios = [], {}
    for env_id in ENV_IDS:
        native = vector_rate(env_id, NUM_ENVS, 1)[0]
        adapter = adapter_rate(env_id)
        ratios[env_id] = adapter / native
        rows.append([f"`{env_id}`", f"{native:,.0f}", f"{adapter:,.0f}", f"{adapter / native:.2f}"])
    text = (
        f"Steps per second of {NUM_ENVS} arms, random actions, one env thread (training's default), the mean over "
        "1.5 s after 0.3 s of warm-up: the native vector env, and the same env through `SB3VecEnv` (the per-arm info dicts, "
        "`terminal_observation`, same-step resets: what `mr-gym train` steps). Target: the adapter keeps "
        f"at least {TARGET:.0%} of the native rate.\n\n"
        + table(["env", "native vector env", "through SB3VecEnv", "share kept"], rows)
    )
    return text, ratios


if __name__ == "__main__":
    print(run()[0])
