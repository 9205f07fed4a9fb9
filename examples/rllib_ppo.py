"""PPO with Ray RLlib on mr-gym's native vector envs: on this machine, or across a Ray cluster.

    pip install "mr-gym[rllib]"          # Ray RLlib (it pins Gymnasium 1.2.2; mr-gym runs on 1.1 and newer)
    python examples/rllib_ppo.py --env mr/Reach2R-v0 --env-runners 2 --envs-per-runner 256 --iterations 40

Each RLlib env runner (a Ray actor, one CPU) builds its envs with
``gym.make_vec("mr_gym:mr/...", num_envs, vectorization_mode="vector_entry_point")``: one
batched kernel for all its arms, in the ``module:id`` form, so a runner on another machine
imports mr-gym itself. The learner updates on the driver; the env runners sample in parallel.

On a cluster: ``ray start --head`` on the head node, ``ray start --address HEAD:6379`` on each
other node (each with mr-gym installed), then run this script with ``RAY_ADDRESS=HEAD:6379``
(or ``--address``) and as many ``--env-runners`` as the cluster has CPUs to spare. Sampling
scales with the runners; the PPO update does not (it is one learner: RLlib's ``num_learners``
spreads it over GPUs or more processes).

Without ``--address`` / ``RAY_ADDRESS`` a local Ray instance is started and shut down at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np


def parse_args(argv=None):
    """The defaults are ``mr-gym train``'s tuned PPO for ``--env`` (``envs/hyperparams.toml``)."""
    from mr_gym.envs.training import LinearSchedule, load_hyperparams, tuned_run

    first = argparse.ArgumentParser(add_help=False)
    first.add_argument("--env", default="mr/Reach2R-v0")
    env_id = first.parse_known_args(argv)[0].env.split(":")[-1]
    hp, run = load_hyperparams(env_id, "ppo"), tuned_run(env_id, "ppo")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], parents=[first])
    ap.add_argument("--env-runners", type=int, default=2)
    ap.add_argument("--envs-per-runner", type=int, default=run["n_envs"])
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--train-batch", type=int, default=run["n_envs"] * hp["n_steps"],
                    help="samples an iteration, over all runners")  # fmt: skip
    ap.add_argument("--minibatch", type=int, default=hp["batch_size"])
    ap.add_argument("--epochs", type=int, default=hp["n_epochs"])
    rate, decays = LinearSchedule.initial_and_decay("learning_rate", hp["learning_rate"])
    ap.add_argument("--lr", type=float, default=rate, help="the initial rate")
    ap.add_argument("--anneal-lr", action=argparse.BooleanOptionalAction, default=decays,
                    help="decay the rate linearly to 0 over the iterations (the table's lin_<rate>)")  # fmt: skip
    ap.add_argument("--gamma", type=float, default=hp["gamma"])
    ap.add_argument("--gae-lambda", type=float, default=hp["gae_lambda"])
    ap.add_argument("--clip", type=float, default=hp["clip_range"])
    ap.add_argument("--net-arch", type=int, nargs="+", default=hp["net_arch"], help="hidden layer sizes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--address", default=os.environ.get("RAY_ADDRESS"), help="a Ray cluster (default: local)")
    ap.add_argument("--out", type=Path, help="save the checkpoint and results.json here")
    return ap.parse_args(argv)


def build(args):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    env_id = args.env if ":" in args.env else f"mr_gym:{args.env}"  # importable in any process
    fragment = max(1, args.train_batch // (max(args.env_runners, 1) * args.envs_per_runner))
    return (
        PPOConfig()
        .environment(env=env_id)
        .env_runners(
            num_env_runners=args.env_runners,
            num_envs_per_env_runner=args.envs_per_runner,
            gym_env_vectorize_mode="vector_entry_point",  # the native batched env, not N copies
            rollout_fragment_length=fragment,
            num_cpus_per_env_runner=1,
        )
        .training(
            lr=learning_rate(args),
            gamma=args.gamma,
            lambda_=args.gae_lambda,
            train_batch_size_per_learner=args.train_batch,
            minibatch_size=args.minibatch,
            num_epochs=args.epochs,
            clip_param=args.clip,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=list(args.net_arch), fcnet_activation="tanh"))
        .debugging(seed=args.seed)
    )


def learning_rate(args):
    """``--lr``, or with ``--anneal-lr`` RLlib's schedule of it: ``[[timestep, rate], ...]``, interpolated linearly,
    from ``--lr`` at the first step to 0 after ``--iterations`` batches of ``--train-batch``."""
    if not args.anneal_lr:
        return args.lr
    return [[0, args.lr], [args.iterations * args.train_batch, 0.0]]


def deterministic_policy(module):
    """The RLModule's mean action (its Gaussian's first half of ``action_dist_inputs``), clipped to [-1, 1]."""
    import torch

    def act(obs):
        with torch.no_grad():
            out = module.forward_inference({"obs": torch.as_tensor(obs, dtype=torch.float32)})
        inputs = out["action_dist_inputs"].numpy()
        return np.clip(inputs[:, : inputs.shape[1] // 2], -1.0, 1.0)

    return act


def main(argv=None):
    import ray

    from mr_gym.envs.baselines import evaluate

    args = parse_args(argv)
    if args.address:
        ray.init(address=args.address, log_to_driver=False)
    else:  # a local instance: one logical CPU for each env runner and one for the learner (the driver)
        ray.init(num_cpus=args.env_runners + 1, include_dashboard=False, log_to_driver=False)
    try:
        algo = build(args).build_algo()
        t0, result = time.perf_counter(), {}
        for i in range(1, args.iterations + 1):
            result = algo.train()
            runners = result.get("env_runners", {})
            print(f"iteration {i:>3}  {time.perf_counter() - t0:6.1f} s  "
                  f"env steps {runners.get('num_env_steps_sampled_lifetime', 0):>10,.0f}  "
                  f"episode return {runners.get('episode_return_mean', float('nan')):8.2f}", flush=True)  # fmt: skip
        seconds = time.perf_counter() - t0
        module = algo.get_module()
        r = evaluate(args.env.split(":")[-1], lambda env: deterministic_policy(module), episodes=args.eval_episodes,
                     seed=10_000, batched=True)  # fmt: skip
        print(f"evaluation: {100 * r['success_rate']:.0f} % of {args.eval_episodes} seeded episodes, "
              f"mean return {r['mean_return']:.1f}, after {seconds:.0f} s of training")  # fmt: skip
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            algo.save_to_path(str((args.out / "checkpoint").resolve()))
            (args.out / "results.json").write_text(json.dumps({"train_seconds": seconds, "evaluation": r,
                                                                "args": {k: str(v) for k, v in vars(args).items()}},
                                                               indent=2))  # fmt: skip
        algo.stop()
        return r
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
