"""AR-EAPO's objective (average-reward PPO with an entropy advantage) on a swing-up, on the batched physics.

    python examples/swingup_ar_eapo.py --env-id mr/PendubotSwingUp-v0 --total-timesteps 50000000

The learner is :class:`mr_gym.envs.training.average_reward.AverageRewardPPO` with the competition's PPO settings
(:data:`~mr_gym.envs.training.average_reward.AR_EAPO`: 64 envs, rollouts of 128 steps, batches of 1024, 6
epochs, clip 0.05, lambda 0.8, the discount 1) and, by default, its networks (ReLU, [256, 256] for the policy,
[512, 512] for the critics; ``--small`` takes [64, 64] for both, several times faster on a CPU). The reward is the
env's own (``docs/environments.md``). Every ``--eval-every`` steps the deterministic policy runs the same 100
seeded episodes as ``mr-gym eval`` (seeds 0-99; success: upright within 0.2 rad for 2 s) and a line is printed: steps,
minutes, success, the mean longest spell upright, the averages ``rho``. ``--out`` keeps the curve (JSON) and the
final model.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from mr_gym.envs.sb3 import SB3VecEnv  # importing mr_gym registers the ids
from mr_gym.envs.training.average_reward import AR_EAPO_POLICY, AverageRewardPPO


def evaluate(model, env_id: str, episodes: int, seed: int, env_kwargs: dict) -> dict:
    """The deterministic policy on ``episodes`` seeded episodes at once (sub-env ``i`` seeded ``seed + i``):
    success and each arm's longest time upright (``info["held"]``), its mean."""
    venv = gym.make_vec(env_id, num_envs=episodes, vectorization_mode="vector_entry_point", **env_kwargs)
    obs, _ = venv.reset(seed=seed)
    done, success, held = np.zeros(episodes, bool), np.zeros(episodes, bool), np.zeros(episodes)
    while not done.all():
        obs, _, term, trunc, info = venv.step(model.predict(obs, deterministic=True)[0])
        held = np.where(done, held, np.maximum(held, info["held"]))
        end = (term | trunc) & ~done
        success[end] = info["is_success"][end]
        done |= end
    venv.close()
    return {"success_rate": float(success.mean()), "mean_longest_hold_s": float(held.mean())}


class Progress(BaseCallback):
    """Evaluates every ``every`` steps and prints a line (the evaluations' time is not counted as training)."""

    def __init__(self, every: int, evaluate_fn, out: Path | None = None, args: dict | None = None):
        super().__init__()
        self.every, self.evaluate_fn, self.curve, self.out, self.args = every, evaluate_fn, [], out, args
        self._next, self._train_s, self._t0 = every, 0.0, time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            self._train_s += time.perf_counter() - self._t0
            point = {"timesteps": self.num_timesteps, "seconds": round(self._train_s, 1),
                     **self.evaluate_fn(self.model), "rho_reward": self.model.rho_r, "rho_entropy": self.model.rho_e}  # fmt: skip
            self.curve.append(point)
            if self.out is not None:  # kept as it grows: a run stopped early keeps its points
                (self.out / "curve.json").write_text(json.dumps({"args": self.args, "curve": self.curve}, indent=1))
            print(f"{point['timesteps'] / 1e6:6.1f} M steps  {point['seconds'] / 60:5.1f} min  success "
                  f"{100 * point['success_rate']:3.0f} %  longest hold {point['mean_longest_hold_s']:.2f} s  "
                  f"rho {point['rho_reward']:+.3f} / {point['rho_entropy']:+.3f}", flush=True)  # fmt: skip
            self._t0 = time.perf_counter()
        return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env-id", default="mr/PendubotSwingUp-v0")
    ap.add_argument("--total-timesteps", type=int, default=50_000_000)
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--small", action="store_true", help="[64, 64] networks instead of [256, 256] / [512, 512]")
    ap.add_argument("--eval-every", type=int, default=2_000_000)
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--tau-limit", type=float, help="the actuated joint's torque limit (N m; default the env's)")
    ap.add_argument("--out", help="a folder for curve.json and model.zip")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    env_kwargs = {}
    if args.tau_limit is not None:  # the registered limits and speeds, the actuated joint's limit replaced
        spec = gym.spec(args.env_id).kwargs
        rk = dict(spec["robot_kwargs"])
        rk["tau_limits"] = [args.tau_limit if a else t for a, t in zip(spec["actuated"], rk["tau_limits"])]
        env_kwargs["robot_kwargs"] = rk
    venv = SB3VecEnv(args.env_id, num_envs=args.num_envs, seed=args.seed, threads=1, **env_kwargs)
    policy = dict(AR_EAPO_POLICY)
    if args.small:
        policy["net_arch"] = {"pi": [64, 64], "vf": [64, 64]}
    model = AverageRewardPPO("MlpPolicy", venv, policy_kwargs=policy, seed=args.seed)
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    progress = Progress(args.eval_every, lambda m: evaluate(m, args.env_id, args.eval_episodes, 0, env_kwargs), out,
                        vars(args))  # fmt: skip
    model.learn(args.total_timesteps, callback=progress, progress_bar=False)
    if out is not None:
        model.save(out / "model.zip")


if __name__ == "__main__":
    main()
