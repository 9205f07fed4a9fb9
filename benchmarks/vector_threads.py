"""Native vector-env throughput, quiet and contended, on one thread, on all, and as the env chooses.

    python -m benchmarks.vector_threads

Three conditions, each measured in this one run beside MuJoCo's Reacher-v5 in the same condition:
*quiet* (nothing else running); *contended* (another process keeps one core busy, as a second training
run or a build does); *torch* (each vector step followed by the forward pass of a [64, 64] policy on the
batch in the same process, as an on-policy rollout does). Columns: ``threads=1`` (the serial build),
``threads=all`` (the parallel build on every usable CPU) and the env's own choice
(:class:`mr_gym.symbolic.jit.threads.ThreadChoice`, the default).
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
import time

from mr_gym.symbolic.jit.threads import usable_cpus

from . import fresh
from .rates import single_steps_per_s, vector_rate
from .timing import table

CONDITIONS = ("quiet", "contended", "torch")


class Busy:
    """Another process keeping one core busy while the block runs."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, "-m", "benchmarks.fresh.busy"], cwd=fresh.ROOT)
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
