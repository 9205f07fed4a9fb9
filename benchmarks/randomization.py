"""The native vector env with domain randomization on beside the same env with it off, in one run.

python -m benchmarks.randomization
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from .rates import steady_rate
from .robustness import PERTURBED
from .timing import table

#: every field drawn: the perturbed arms of the randomized-training experiment, and friction, noise and delay
RANDOMIZE = {
    "payload_mass": [0.0, 3.0],
    "payload_offset": [[-0.05, -0.05, 0.0], [0.05, 0.05, 0.1]],
    "mass_scale": [0.8, 1.2],
    "com_shift": 0.01,
    "damping_scale": [0.5, 2.0],
    "friction": [0.0, 0.02],
    "actuator_scale": [0.9, 1.1],
    "obs_noise": 0.01,
    "action_delay": 0.5,
}


def rate(env_id: str, num_envs: int, randomize=None, seconds: float = 1.5) -> float:
    """Steps per second of ``num_envs`` arms of ``env_id`` (random actions, episodes of 200 steps reset as they
    end: every reset's draws included), with ``randomize`` or without (``None``)."""
    kwargs = {} if randomize is None else {"randomize": randomize}
    venv = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    venv.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-1, 1, (num_envs, venv.single_action_space.shape[0])).astype(np.float32)
    steps = steady_rate(venv, acts, seconds)
    venv.close()
    return steps


#: the perturbed arms the trained policies are evaluated on (issue 21): payload, link masses, damping
DYNAMICS = PERTURBED  # payload, link masses, damping: the robustness experiment's arms


def run(env_id: str = "mr/ReachUR5-v0", num_envs: int = 1024, rounds: int = 3) -> tuple[str, dict]:
    """The table, and the steps per second ``{"off", "dynamics", "every_field"}`` (the best of ``rounds``
    interleaved measurements each) with the ratios to ``off``, ``"ratio_dynamics"`` and ``"ratio"`` (every field;
    target: >= 0.8)."""
    off = dynamics = every = 0.0
    for _ in range(rounds):  # interleaved, the best of each: a shared machine's noise is one-sided
        off = max(off, rate(env_id, num_envs))
        dynamics = max(dynamics, rate(env_id, num_envs, DYNAMICS))
        every = max(every, rate(env_id, num_envs, RANDOMIZE))
    rows = [
        [f"{env_id} x{num_envs}, nominal", f"{off:,.0f}", "1.00", ""],
        [f"{env_id} x{num_envs}, payload, link masses, damping", f"{dynamics:,.0f}", f"{dynamics / off:.2f}", ">= 0.8"],
        [f"{env_id} x{num_envs}, every field", f"{every:,.0f}", f"{every / off:.2f}", ">= 0.8"],
    ]
    text = (
        "Steps per second of the native vector env with and without randomization (random actions, the mean "
        f"over 1.5 s, the best of {rounds} rounds, the three interleaved; payload, link masses, damping: `{DYNAMICS}`; every field: `{RANDOMIZE}`):\n\n"
        + table(["environment", "steps/s", "ratio", "target"], rows)
    )
    ratios = {"ratio_dynamics": dynamics / off, "ratio": every / off}
    return text, {"off": off, "dynamics": dynamics, "every_field": every, **ratios}


if __name__ == "__main__":
    print(run()[0])
