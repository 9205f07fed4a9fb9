"""A fresh process's start, cold and warm: ``gym.make_vec(id, num_envs=1024)``, ``reset`` and 100 steps, timed
from before ``make_vec`` (:mod:`benchmarks.fresh.make_vec`), and the steps per second of those first 100 steps
beside the steady rate after them.

    python -m benchmarks.warm_start [--env-ids mr/Reach2R-v0 mr/ReachUR5-v0] [--warm-runs 3]

*Cold*: an empty ``MR_GYM_CACHE`` (a new temporary folder) and ``NUMBA_CACHE_DIR`` unset: the model derived,
generated and compiled. *Warm*: later fresh processes on the cache the cold one filled (the median of
``--warm-runs``): what every training run, ``SubprocVecEnv`` worker or RLlib env runner pays.
"""

from __future__ import annotations

import argparse
import tempfile

from . import fresh
from .timing import table

ENV_IDS = ("mr/Reach2R-v0", "mr/ReachUR5-v0")


def measure(env_id: str, num_envs: int = 1024, steps: int = 100, warm_runs: int = 3) -> dict:
    """The cold run and the median warm run (by ``seconds``) of :mod:`benchmarks.fresh.make_vec` for ``env_id``."""
    args = (env_id, "--num-envs", num_envs, "--steps", steps)
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh.run("make_vec", *args, cache=cache)
        warm = sorted((fresh.run("make_vec", *args, cache=cache) for _ in range(warm_runs)), key=lambda r: r["seconds"])
    return {"cold": cold, "warm": warm[len(warm) // 2], "warm_seconds": [r["seconds"] for r in warm]}


def run(env_ids=ENV_IDS, num_envs: int = 1024, steps: int = 100, warm_runs: int = 3) -> tuple[str, dict]:
    """The warm-start table and the measured numbers, keyed by env id."""
    rows, res = [], {}
    for env_id in env_ids:
        m = res[env_id] = measure(env_id, num_envs, steps, warm_runs)
        cold, warm = m["cold"], m["warm"]
        rows.append([f"`{env_id}`", f"{cold['seconds']:.1f} s", f"{warm['seconds']:.2f} s",
                     f"{warm['make_vec']:.2f} s", f"{warm['first_rate']:,.0f}", f"{warm['steady_rate']:,.0f}",
                     f"{warm['first_rate'] / warm['steady_rate']:.2f}"])  # fmt: skip
    header = ["environment", "cold", "warm", "of which `make_vec`", f"first {steps} steps/s", "steady steps/s",
              "first / steady"]  # fmt: skip
    spread = ", ".join(f"{min(m['warm_seconds']):.2f}–{max(m['warm_seconds']):.2f} s" for m in res.values())
    text = (
        f'A fresh process: `gym.make_vec("mr_gym:ID", num_envs={num_envs})`, `reset` and {steps} random steps, '
        "timed from before `make_vec` (`python -m benchmarks.warm_start`). Cold: an empty `MR_GYM_CACHE` and "
        f"`NUMBA_CACHE_DIR` unset; warm: the median of {warm_runs} later processes on that cache ({spread}). "
        f"Steps per second of the first {steps} steps (warm) beside the steady rate after them:\n\n"
        + table(header, rows)
    )
    return text, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env-ids", nargs="+", default=list(ENV_IDS))
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--warm-runs", type=int, default=3)
    args = ap.parse_args(argv)
    print(run(args.env_ids, args.num_envs, args.steps, args.warm_runs)[0])


if __name__ == "__main__":
    main()
