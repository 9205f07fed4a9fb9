"""A native vector env in this fresh process: ``gym.make_vec(id, num_envs)``, ``reset`` and ``steps`` random
steps, timed from before ``make_vec`` (which imports mr-gym: the ``mr_gym:`` id form); the steps per second of
those first steps, and the steady rate after them (:func:`benchmarks.rates.steady_rate`).

    python -m benchmarks.fresh.make_vec mr/Reach2R-v0 [--num-envs 1024] [--steps 100]

Prints ``{"seconds", "make_vec", "reset", "first_rate", "steady_rate"}``.
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("env_id")
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--steady-seconds", type=float, default=1.0)
    args = ap.parse_args()
    n = args.num_envs
    t0 = time.perf_counter()
    venv = gym.make_vec(f"mr_gym:{args.env_id}", num_envs=n)
    t1 = time.perf_counter()
    venv.reset(seed=0)
    t2 = time.perf_counter()
    acts = np.random.default_rng(0).uniform(-1, 1, (args.steps, n, venv.single_action_space.shape[0]))
    acts = acts.astype(np.float32)
    for a in acts:
        venv.step(a)
    t3 = time.perf_counter()
    from benchmarks.rates import steady_rate  # after the timed part: it imports nothing of it

    steady = steady_rate(venv, acts[0], args.steady_seconds)
    venv.close()
    out = {"seconds": t3 - t0, "make_vec": t1 - t0, "reset": t2 - t1, "first_rate": args.steps * n / (t3 - t2),
           "steady_rate": steady}  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
