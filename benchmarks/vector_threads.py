"""Native vector-env throughput, quiet and contended, on one thread, on all, and as the env chooses.

    python benchmarks/vector_threads.py

Three conditions, each measured in this one run beside MuJoCo's Reacher-v5 in the same condition:
*quiet* (nothing else running); *contended* (another process keeps one core busy, as a second training
run or a build does); *torch* (each vector step followed by the forward pass of a [64, 64] policy on the
batch in the same process, as an on-policy rollout does). Columns: ``threads=1`` (the serial build),
``threads=all`` (the parallel build on every usable CPU) and the env's own choice
(:class:`mr_gym.symbolic.threads.ThreadChoice`, the default).
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

from mr_gym import envs  # noqa: F401
from mr_gym.symbolic.threads import usable_cpus

try:
    from benchmarks._timing import table
    from benchmarks.envs_speed import single_steps_per_s
except ImportError:
    from _timing import table
    from envs_speed import single_steps_per_s

CONDITIONS = ("quiet", "contended", "torch")


class Busy:
    """Another process keeping one core busy while the block runs."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.3)
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


def _policy():
    """A [64, 64] policy's forward pass on a batch of observations (one network per observation size)."""
    import torch

    torch.set_num_threads(1)
    nets = {}

    def forward(obs):
        n = obs.shape[1]
        if n not in nets:
            nets[n] = torch.nn.Sequential(
                torch.nn.Linear(n, 64), torch.nn.Tanh(), torch.nn.Linear(64, 64), torch.nn.Tanh()
            )
        with torch.no_grad():
            nets[n](torch.as_tensor(obs))

    return forward


def vector_rate(env_id, num_envs, threads, seconds=1.5, policy=None) -> tuple[float, dict]:
    """Steps per second of a native vector env over ``seconds`` (the mean: what a run gets) and its threads at
    the end; timed after 0.3 s of warm-up and once every kernel's thread choice is made (each build compiled
    and timed once)."""
    kwargs = {} if threads == "auto" else {"threads": threads}
    venv = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    obs, _ = venv.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-1, 1, (num_envs, venv.single_action_space.shape[0])).astype(np.float32)
    choices = venv.unwrapped.task.thread_choices.values()
    t0 = time.perf_counter()  # compilation (the first call of each build), the thread choice's first timings
    while (time.perf_counter() - t0 < 0.3 or not all(c.calibrated for c in choices)) and time.perf_counter() - t0 < 10:
        obs = venv.step(acts)[0]
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        obs = venv.step(acts)[0]
        if policy is not None:
            policy(obs)
        steps += 1
    rate = steps * num_envs / (time.perf_counter() - t0)
    chosen = venv.unwrapped.task.threads
    venv.close()
    return rate, chosen


def run(env_ids=("mr/Reach2R-v0", "mr/ReachUR5-v0"), batches=(64, 256, 1024, 4096)) -> tuple[str, dict]:
    cpus = usable_cpus()
    rows, ratios = [], {}
    policy = _policy()
    for cond in CONDITIONS:
        with Busy() if cond == "contended" else contextlib.nullcontext():
            ref = single_steps_per_s("Reacher-v5", steps=20000, policy=policy if cond == "torch" else None)
            rows.append([cond, "MuJoCo Reacher-v5, `gymnasium.make`", 1, f"{ref:,.0f}", "", "", "1.0 (reference)"])
            for env_id in env_ids:
                for num in batches:
                    pol = policy if cond == "torch" else None
                    one, _ = vector_rate(env_id, num, 1, policy=pol)
                    every, _ = vector_rate(env_id, num, cpus, policy=pol)
                    auto, chosen = vector_rate(env_id, num, "auto", policy=pol)
                    ratios[(cond, env_id, num)] = {"one": one, "all": every, "auto": auto, "ref": ref}
                    print(cond, env_id, num, f"{one:,.0f} {every:,.0f} {auto:,.0f} {chosen}", flush=True)
                    rows.append([cond, env_id, num, f"{one:,.0f}", f"{every:,.0f}",
                                 f"{auto:,.0f} ({chosen['physics']})", f"{auto / ref:.0f}"])  # fmt: skip
    text = (
        f"Native vector env steps per second on {cpus} usable CPUs (random actions, the mean over 1.5 s after 0.3 s of warm-up). "
        "*contended*: another process keeps a core busy; *torch*: each step followed by a [64, 64] policy's "
        "forward pass in the same process. The last column is the env's own choice (its physics threads at the "
        "end in brackets) over Reacher-v5 in the same condition (with the policy's forward pass after each of its "
        "steps too, in the torch condition).\n\n"
        + table(["condition", "environment", "envs", "threads=1", f"threads={cpus}", "chosen", "vs Reacher-v5"], rows)
    )
    return text, ratios


if __name__ == "__main__":
    print(run()[0])
