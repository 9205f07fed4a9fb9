"""Training beside other work: the README's PPO command on ``mr/Reach2R-v0``, timed whole, quiet and with one
core kept busy by another process, with the training default (one env thread), ``threads=1`` given and the
env's own thread choice (``threads="auto"``, the default before); and two seeds trained at once.

    python -m benchmarks.training_load [--timesteps 1000000]

Each run is a fresh ``mr-gym train`` process (warm model cache), timed from its start to its exit: what a user
waits. The busy core is :mod:`benchmarks.fresh.busy`.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .timing import table

ENV_ID = "mr/Reach2R-v0"
TRAIN = "from mr_gym.envs.cli import main; raise SystemExit(main())"


def _command(out: Path, seed: int, timesteps: int, threads) -> list[str]:
    cmd = [sys.executable, "-c", TRAIN, "train", "--env", ENV_ID, "--algo", "ppo", "--seed", str(seed),
           "--timesteps", str(timesteps), "--out", str(out), "--no-progress"]  # fmt: skip
    if threads is not None:
        cmd += ["--env-kwarg", f'threads="{threads}"' if isinstance(threads, str) else f"threads={threads}"]
    return cmd


@contextlib.contextmanager
def _busy(on: bool):
    """One other process spinning on a core while the block runs (``on``)."""
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.fresh.busy"]) if on else None
    try:
        yield
    finally:
        if proc is not None:
            proc.kill()
            proc.wait()


def _train(seeds, timesteps: int, threads=None, busy: bool = False) -> list[float]:
    """Seconds of each of ``seeds`` trained at once, each a fresh process, beside a busy core (``busy``)."""
    with tempfile.TemporaryDirectory() as runs, _busy(busy):
        t0 = time.perf_counter()
        procs = [subprocess.Popen(_command(Path(runs) / f"s{s}", s, timesteps, threads), stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for s in seeds]  # fmt: skip
        out = []
        for p in procs:
            _, err = p.communicate(timeout=3600)
            if p.returncode != 0:
                raise RuntimeError(f"mr-gym train failed: {err[-2000:]}")
            out.append(time.perf_counter() - t0)
    return out


def run(timesteps: int = 1_000_000) -> tuple[str, dict]:
    """The table and the numbers: seconds per condition."""
    res = {
        "quiet, default": _train([0], timesteps)[0],
        'quiet, threads="auto"': _train([0], timesteps, "auto")[0],
        "one core busy, default": _train([0], timesteps, busy=True)[0],
        "one core busy, threads=1": _train([0], timesteps, 1, busy=True)[0],
        'one core busy, threads="auto"': _train([0], timesteps, "auto", busy=True)[0],
    }
    both = _train([0, 1], timesteps)
    res["two seeds at once (each)"] = max(both)
    alone = res["quiet, default"]
    rows = [[name, f"{sec:.1f} s", f"{sec / alone:.2f}x"] for name, sec in res.items()]
    text = (
        f"`mr-gym train --env {ENV_ID} --algo ppo --seed 0 --timesteps {timesteps:,}` (the README's command at "
        f"{timesteps:,} steps), a fresh process each, timed from start to exit (`python -m benchmarks.training_load`). "
        'Training gives the env one thread unless `--env-kwarg threads=...` says otherwise; `threads="auto"` is '
        "the env's own choice from its kernels' timings, the default before. Busy: another process spinning on one "
        "of the two cores.\n\n" + table(["condition", "training time", "vs quiet default"], rows)
    )
    return text, res


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.training_load", description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=1_000_000)
    args = ap.parse_args(argv)
    print(run(args.timesteps)[0])


if __name__ == "__main__":
    main()
