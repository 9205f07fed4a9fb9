"""PPO in one file, CleanRL style (``ppo_continuous_action.py``), on mr-gym's native vector env, Gymnasium 1.x.

    python examples/cleanrl_ppo.py --env-id mr/Reach2R-v0 --num-envs 256 --total-timesteps 1500000

What differs from CleanRL's script, which targets Gymnasium 0.29:

1. the vector env is ``gym.make_vec(id, num_envs, vectorization_mode="vector_entry_point",
   autoreset_mode=AutoresetMode.SAME_STEP)``: all arms in one batched kernel, and an episode that
   ends is reset in the same step (as in Gymnasium 0.29);
2. the last observation of an episode is ``info["final_obs"][i]`` (0.29: ``info["final_observation"]``),
   and time-outs bootstrap from its value (``truncated`` and ``terminated`` are kept apart);
3. the finished episodes' infos are ``info["final_info"]``, one dict of arrays with ``_key`` masks
   (0.29: a list of dicts): ``final_info["is_success"][ended]``.

No observation or reward normalisation is needed: the observations are bounded and scaled by the env.

The defaults are ``mr-gym train``'s tuned PPO for the chosen env (``envs/hyperparams.toml``, read by
:func:`mr_gym.envs.training.load_hyperparams`): arms, rollout length, learning rate, discount, GAE lambda,
epochs, minibatches (samples a rollout over ``batch_size``), clip range, network and the step budget. A rate
the table decays (``lin_1e-3``) is the initial ``--learning-rate`` with ``--anneal-lr`` on.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode
from torch import nn
from torch.distributions.normal import Normal

from mr_gym.envs.training import LinearSchedule, load_hyperparams, tuned_run  # importing mr_gym registers the ids


def parse_args(argv=None):
    first = argparse.ArgumentParser(add_help=False)
    first.add_argument("--env-id", default="mr/Reach2R-v0")
    env_id = first.parse_known_args(argv)[0].env_id
    hp, run = load_hyperparams(env_id, "ppo"), tuned_run(env_id, "ppo")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], parents=[first])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--total-timesteps", type=int, default=run["timesteps"])
    ap.add_argument("--num-envs", type=int, default=run["n_envs"])
    ap.add_argument("--num-steps", type=int, default=hp["n_steps"], help="steps per env per rollout")
    rate, decays = LinearSchedule.initial_and_decay("learning_rate", hp["learning_rate"])
    ap.add_argument("--learning-rate", type=float, default=rate, help="the initial rate")
    ap.add_argument("--anneal-lr", action=argparse.BooleanOptionalAction, default=decays,
                    help="decay the rate linearly to 0 over the run (the table's lin_<rate>)")  # fmt: skip
    ap.add_argument("--gamma", type=float, default=hp["gamma"])
    ap.add_argument("--gae-lambda", type=float, default=hp["gae_lambda"])
    minibatches = max(1, run["n_envs"] * hp["n_steps"] // hp["batch_size"])
    ap.add_argument("--num-minibatches", type=int, default=minibatches)
    ap.add_argument("--update-epochs", type=int, default=hp["n_epochs"])
    ap.add_argument("--clip-coef", type=float, default=hp["clip_range"])
    ap.add_argument("--net-arch", type=int, nargs="+", default=hp["net_arch"], help="hidden layer sizes")
    ap.add_argument("--vf-coef", type=float, default=0.5)
    ap.add_argument("--max-grad-norm", type=float, default=0.5)
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    return ap.parse_args(argv)


def layer(i, o, std=2**0.5):
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


def mlp(n_in, hidden, n_out, out_std):
    """Tanh layers of the ``hidden`` sizes, then a linear output layer (orthogonal initialisation, as CleanRL)."""
    layers, width = [], n_in
    for h in hidden:
        layers += [layer(width, h), nn.Tanh()]
        width = h
    return nn.Sequential(*layers, layer(width, n_out, out_std))


class Agent(nn.Module):
    def __init__(self, n_obs, n_act, hidden=(64, 64)):
        super().__init__()
        self.critic = mlp(n_obs, hidden, 1, 1.0)
        self.actor_mean = mlp(n_obs, hidden, n_act, 0.01)
        self.actor_logstd = nn.Parameter(torch.zeros(1, n_act))

    def value(self, x):
        return self.critic(x).squeeze(-1)

    def act(self, x, action=None):
        mean = self.actor_mean(x)
        dist = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.value(x)


def evaluate(agent, env_id, episodes, seed):
    """Success rate of the deterministic policy over ``episodes`` seeded episodes, all at once."""
    env = gym.make_vec(env_id, num_envs=episodes, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=seed)
    done = np.zeros(episodes, bool)
    success = np.zeros(episodes, bool)
    while not done.all():
        with torch.no_grad():
            a = agent.actor_mean(torch.as_tensor(obs)).numpy()
        obs, _, term, trunc, info = env.step(np.clip(a, -1, 1))
        end = (term | trunc) & ~done
        success[end] = info["is_success"][end]
        done |= end
    return float(success.mean())


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    envs = gym.make_vec(args.env_id, num_envs=args.num_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP)  # fmt: skip
    n_obs, n_act = envs.single_observation_space.shape[0], envs.single_action_space.shape[0]
    agent = Agent(n_obs, n_act, args.net_arch)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    S, N = args.num_steps, args.num_envs
    batch = S * N
    minibatch = batch // args.num_minibatches
    iterations = max(1, args.total_timesteps // batch)
    obs_buf = torch.zeros((S, N, n_obs))
    act_buf = torch.zeros((S, N, n_act))
    logp_buf, rew_buf, done_buf, val_buf = (torch.zeros((S, N)) for _ in range(4))

    obs, _ = envs.reset(seed=args.seed)
    obs = torch.as_tensor(obs)
    start, returns, successes = time.perf_counter(), [], []
    ep_return = np.zeros(N)
    for it in range(1, iterations + 1):
        if args.anneal_lr:  # CleanRL's linear annealing: from the initial rate towards 0 at the last iteration
            optimizer.param_groups[0]["lr"] = (1.0 - (it - 1.0) / iterations) * args.learning_rate
        for step in range(S):
            obs_buf[step] = obs
            with torch.no_grad():
                action, logp, _, value = agent.act(obs)
            val_buf[step], act_buf[step], logp_buf[step] = value, action, logp
            nxt, reward, term, trunc, info = envs.step(np.clip(action.numpy(), -1, 1))
            ep_return += reward
            ended = term | trunc
            timeout = trunc & ~term
            if timeout.any():  # Gymnasium 1.x, SAME_STEP: a time-out bootstraps from its last observation's value
                final = torch.as_tensor(np.stack(info["final_obs"][timeout]), dtype=torch.float32)
                with torch.no_grad():
                    reward = reward.astype(np.float64)  # a copy
                    reward[timeout] += args.gamma * agent.value(final).numpy()
            if ended.any():  # and the ended episodes' infos, one dict of arrays
                returns += ep_return[ended].tolist()
                successes += info["final_info"]["is_success"][ended].tolist()
                ep_return[ended] = 0.0
            rew_buf[step] = torch.as_tensor(reward, dtype=torch.float32)
            done_buf[step] = torch.as_tensor(ended, dtype=torch.float32)
            obs = torch.as_tensor(nxt)

        with torch.no_grad():  # generalised advantage estimation
            next_value = agent.value(obs)
            adv = torch.zeros_like(rew_buf)
            last = torch.zeros(N)
            for t in reversed(range(S)):
                v_next = next_value if t == S - 1 else val_buf[t + 1]
                nonterminal = 1.0 - done_buf[t]
                delta = rew_buf[t] + args.gamma * v_next * nonterminal - val_buf[t]
                last = delta + args.gamma * args.gae_lambda * nonterminal * last
                adv[t] = last
            ret = adv + val_buf

        b_obs, b_act = obs_buf.reshape(batch, n_obs), act_buf.reshape(batch, n_act)
        b_logp, b_adv, b_ret = logp_buf.reshape(-1), adv.reshape(-1), ret.reshape(-1)
        for _ in range(args.update_epochs):
            for idx in torch.randperm(batch).split(minibatch):
                _, logp, _entropy, value = agent.act(b_obs[idx], b_act[idx])
                ratio = (logp - b_logp[idx]).exp()
                a = b_adv[idx]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio, -a * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((value - b_ret[idx]) ** 2).mean()
                loss = pg_loss + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
        if it % max(1, iterations // 10) == 0 or it == iterations:
            recent = successes[-N:]
            print(f"step {it * batch:>9,}  {time.perf_counter() - start:6.1f} s  "
                  f"rate {optimizer.param_groups[0]['lr']:.2e}  "
                  f"episode return {np.mean(returns[-N:]) if returns else float('nan'):8.2f}  "
                  f"success {100 * np.mean(recent) if recent else 0:5.1f} %", flush=True)  # fmt: skip
    envs.close()
    rate = evaluate(agent, args.env_id, args.eval_episodes, args.seed + 10_000)
    print(f"evaluation: {100 * rate:.0f} % of {args.eval_episodes} seeded episodes reach the target")
    return rate


if __name__ == "__main__":
    main()
