"""The main job (``make demo``): the symbolic and compiled models (``mr_gym.symbolic.demo``), then the
environments on top of them: one episode of each driven by its model-based controller,
the same task with random actions, and the simulation speed.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from mr_gym import envs
from mr_gym.envs.baselines import RandomPolicy, baseline_for, evaluate
from mr_gym.symbolic import demo as symbolic_demo


def main():
    symbolic_demo.main()
    print(f"\n{'=' * 78}\nGymnasium environments (namespace mr): model-based controller vs random actions\n{'=' * 78}")
    print(f"{'env':24s} {'controller':>22s} {'random':>22s}")
    for env_id in envs.ENV_IDS:
        good = evaluate(env_id, baseline_for, episodes=5)
        rnd = evaluate(env_id, RandomPolicy, episodes=5)
        print(
            f"{env_id:24s} {100 * good['success_rate']:4.0f} % return {good['mean_return']:8.1f} "
            f"{100 * rnd['success_rate']:4.0f} % return {rnd['mean_return']:8.1f}"
        )
    venv = gym.make_vec("mr/ReachUR5-v0", num_envs=1024)
    venv.reset(seed=0)
    act = np.zeros((1024, 6), np.float32)
    choices = venv.unwrapped.task.thread_choices.values()
    while not all(c.calibrated for c in choices):  # each build compiled and timed once: the first choice made
        venv.step(act)
    t0 = time.perf_counter()
    for _ in range(100):
        venv.step(act)
    rate = 100 * 1024 / (time.perf_counter() - t0)
    threads = venv.unwrapped.task.threads["physics"]
    print(f"\nmr/ReachUR5-v0 as a native vector env of 1024 arms: {rate:,.0f} steps/s ({threads} thread(s))")
    print("Animations of each env: python -m mr_gym.envs.gifs (written to docs/gifs/)")


if __name__ == "__main__":
    main()
