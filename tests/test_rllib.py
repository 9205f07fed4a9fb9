"""Ray RLlib trains PPO on the native vector envs across 2 env runners of a local Ray instance.

Run by ``make test-rllib`` in its own virtual environment (``.venv-rllib``, the ``[rllib]`` extra:
Ray RLlib pins Gymnasium 1.2.2, the main suite runs on the newest Gymnasium). In the main suite,
where Ray is not installed, it is skipped; ``MR_GYM_REQUIRE_RLLIB=1`` (set by ``make test-rllib``)
turns that skip into a failure.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

if os.environ.get("MR_GYM_REQUIRE_RLLIB") != "1":
    pytest.importorskip("ray.rllib", reason="Ray RLlib is not installed here (make test-rllib installs it)")


def test_rllib_ppo_iteration_on_two_env_runners(tmp_path):
    """The README's RLlib script as written: a local Ray instance started, two env runners each stepping 16
    arms in one batched kernel, two PPO iterations, a batched evaluation, a checkpoint; then Ray shut down. With
    ``--anneal-lr`` (the default for an env whose tuned rate decays), so RLlib takes the script's schedule."""
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "PYTHONPATH")}
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "rllib_ppo.py"), "--env", "mr/Reach2R-v0", "--env-runners", "2",
         "--envs-per-runner", "16", "--iterations", "2", "--train-batch", "512", "--minibatch", "128",
         "--epochs", "1", "--eval-episodes", "4", "--out", str(tmp_path / "run"), "--anneal-lr"],
        capture_output=True, text=True, env=env, timeout=900,
    )  # fmt: skip
    out = run.stdout + run.stderr
    assert run.returncode == 0, out[-4000:]
    print(run.stdout)
    lines = [line for line in run.stdout.splitlines() if line.startswith("iteration")]
    assert len(lines) == 2, run.stdout
    steps = [float(line.split("env steps")[1].split()[0].replace(",", "")) for line in lines]
    # RLlib reports the env runners' lifetime count as of the previous iteration's metrics: after the second
    # iteration it holds at least the first one's batch of 512
    assert steps[-1] >= 512, steps
    assert "evaluation:" in run.stdout
    assert (tmp_path / "run" / "results.json").exists() and any((tmp_path / "run" / "checkpoint").iterdir())
    for _ in range(20):  # the local instance's processes are gone (the script shut Ray down)
        left = subprocess.run(["pgrep", "-f", "raylet"], capture_output=True, text=True).stdout.split()
        if not left:
            break
        time.sleep(0.5)
    assert not left, f"Ray processes still running: {left}"
