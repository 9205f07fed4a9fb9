"""Environment throughput beside MuJoCo's Reacher-v5, in one run, as ratios.

python benchmarks/envs_speed.py
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from mr_gym import envs  # noqa: F401

try:
    from benchmarks._timing import table
except ImportError:
    from _timing import table


def single_steps_per_s(env_id: str, steps: int = 30000, seed: int = 0, policy=None) -> float:
    """Steps per second of one env (random actions, best of 3), each step followed by ``policy(obs[None])`` if
    given (a network's forward pass, as a rollout makes)."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    acts = rng.uniform(-1, 1, (1000, *env.action_space.shape)).astype(np.float32)
    for i in range(200):  # warm-up (kernels load on first use)
        env.step(acts[i])
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(steps // 3):
            obs, _, term, trunc, _ = env.step(acts[i % 1000])
            if policy is not None:
                policy(np.asarray(obs, np.float32)[None])
            if term or trunc:
                env.reset()
        best = max(best, (steps // 3) / (time.perf_counter() - t0))
    return best


def vector_steps_per_s(env_id: str, num_envs: int = 1024, steps: int = 200, **kwargs) -> float:
    """Steps per second of a Gymnasium vector env (random actions, best of 3 runs of ``steps``): the reference's
    ``make_vec``. Ours are timed by :func:`vector_threads.vector_rate` (the mean over 1.5 s, after the thread
    choice's first timings), the same measurement as the threads table."""
    venv = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    venv.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-1, 1, (num_envs, venv.single_action_space.shape[0])).astype(np.float32)
    for _ in range(5):
        venv.step(acts)
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(steps):
            venv.step(acts)
        best = max(best, steps * num_envs / (time.perf_counter() - t0))
    return best


def run() -> tuple[str, dict]:
    """The throughput table and the measured ratios to Reacher-v5."""
    try:  # here, not at the top: vector_threads imports this module's single_steps_per_s
        from benchmarks.vector_threads import vector_rate
    except ImportError:
        from vector_threads import vector_rate

    ref = single_steps_per_s("Reacher-v5")
    ref_vec = vector_steps_per_s("Reacher-v5", num_envs=8, steps=1000, vectorization_mode="sync")
    rows = [["MuJoCo Reacher-v5, `gymnasium.make`", f"{ref:,.0f}", "1.0", "reference"]]
    rows.append(["MuJoCo Reacher-v5, `make_vec` sync, 8 envs", f"{ref_vec:,.0f}", f"{ref_vec / ref:.1f}", ""])
    ratios = {}
    for env_id, target in (("mr/Reach2R-v0", 3), ("mr/ReachUR5-v0", 2), ("mr/TorqueTrackUR5-v0", None)):
        s = single_steps_per_s(env_id)
        ratios[env_id] = s / ref
        rows.append([f"{env_id}, `gymnasium.make`", f"{s:,.0f}", f"{s / ref:.1f}", f">= {target}" if target else ""])
    for env_id, target in (("mr/Reach2R-v0", 100), ("mr/ReachUR5-v0", 30)):
        s = vector_rate(env_id, 1024, "auto")[0]
        ratios[f"{env_id} x1024"] = s / ref
        rows.append([f"{env_id}, native vector env, 1024 envs", f"{s:,.0f}", f"{s / ref:.0f}", f">= {target}"])
    text = (
        "Environment steps per second (random actions; one env: best of 3; our native vector envs: the mean over 1.5 s):\n\n"
        + table(["environment", "steps/s", "ratio to Reacher-v5", "target"], rows)
    )
    return text, ratios


if __name__ == "__main__":
    print(run()[0])
