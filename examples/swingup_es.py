"""The Acrobot's swing-up learnt by evolution strategies, to where the model's LQR catch holds it.

    python examples/swingup_es.py [--minutes 15] [--seed 0] [--plot PNG] [--gif GIF] [--save NPZ] [--keep-best]
                                  [--no-catch] [--fitness approach|return] [--env ID] [--env-kwarg KEY=VALUE ...]
    python examples/swingup_es.py --load NPZ [--distill ROUNDS] [--gif GIF]

Every policy-gradient run of the Acrobot in docs/training.md ends at 0 %: the arm swings high, through the top,
and is never held. Split in two, the catch a network fits in seconds (``examples/swingup_catch_clone.py``) but the
swing must arrive within a few hundredths of a radian of upright, in four dimensions, for any catch to hold
(``examples/swingup_catch_basin.py``). This example asks whether that swing can be *learnt* when the learner is
told how near it came:

- **The learner**: natural evolution strategies (Salimans et al. 2017, arXiv 1703.03864): a deterministic
  ``tanh`` network of [32, 32] ``tanh`` units, perturbed in antithetic pairs (``theta +- sigma eps``), each
  perturbation flying one arm of the batched physics for a whole 10 s episode, the pair from the same start; the
  fitness ranks (centred) weight the perturbations into a gradient for Adam. No action noise: the arm flies the
  policy it would be evaluated with. Its input: the env's observation and the errors to upright zoomed in
  (``tanh(e / 0.1)``, ``tanh(qd / 1 rad/s)``), standardised by running statistics of the states visited (as ARS
  does, Mania et al. 2018).
- **The fitness** (``--fitness approach``): ``-log10`` of the episode's closest approach to upright measured by
  the LQR catch's own cost-to-go ``x~^T P x~ / P_11`` (``P`` from the Riccati equation of the step linearized at
  upright, :func:`mr_gym.symbolic.control.lqr`; in rad^2 of the shoulder's error that costs as much), plus the
  steps spent within the task's 0.2 rad over 25. Each factor of ten nearer the catch's basin earns as much as
  half a second held, so the learner is paid for precision before it ever succeeds. ``--fitness return`` ranks
  by the env's own return instead.
- **The catch** (``--no-catch`` leaves it out): wherever that cost-to-go is below ``--basin`` (1e-3, about
  0.03 rad of shoulder error) the action is the baseline's LQR catch (``-K x~``, clipped: as
  :func:`mr_gym.envs.baselines.catch_policy`), else the network's. The cost-to-go is the catch's Lyapunov
  function, so where the linearization holds, an arm inside the basin stays inside it.

The policy, network and catch, is evaluated as the training table's runs are
(:func:`mr_gym.envs.baselines.evaluate`: 100 seeded episodes, success at the episode's end: every joint within
0.2 rad of upright for the last 2 s); the learning curve on 100 other seeded episodes every ``--eval-every``
generations, with its progress printed; the curve moves between about 50 and 100 % once up, so ``--keep-best``
ends with its best point's policy (chosen on the curve's episodes, evaluated on the final's) instead of the
last. The result (docs/training.md, "The swing-up learnt by evolution strategies": 95 to 100 % over three
seeds in 15 min) is a hybrid, the swing learnt and the catch the model's,
and a deterministic function of the state, so ``--distill ROUNDS`` then distils it into one network by DAgger
(:func:`distill`; 94 % after 6 rounds, no model at run time). ``--save`` writes the trained policy and ``--load``
reads it instead of training. The training is numpy only; the distillation needs torch (the ``rl`` extra).
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np

import mr_gym  # noqa: F401 - registers the ids
from mr_gym.envs.baselines import SwingUpController, evaluate
from mr_gym.envs.training.config import parse_pairs
from mr_gym.envs.training.errors import RunError

#: the errors to upright zoomed in by these scales (rad, rad/s) in the network's input
ZOOMS = ((0.1, 1.0),)
#: the curve's evaluation seeds (the final evaluation's are 0 .. episodes - 1, as the training table's)
CURVE_SEED = 10_000


class Catch:
    """The baseline's LQR catch and its cost-to-go, as functions of a batch of the env's observations."""

    def __init__(self, env_id: str, env_kwargs: dict):
        env = gym.make(env_id, **env_kwargs)
        controller = SwingUpController(env)
        t = env.unwrapped.task
        self.K, self.P, self.cost = controller.K, controller.P, controller.cost
        self.qd_limits = t.physics.qd_limits.copy()
        self.tau_limit = t.physics.tau_limits[t.physics.actuated]
        self.n = t.physics.n
        env.close()

    def state_error(self, obs):
        """``x - upright`` from ``cos q, sin q, qd / qd_limits``: the baseline's :meth:`StateCost.error` (angles
        wrapped the short way round, speeds in rad/s)."""
        n = self.n
        q = np.arctan2(obs[:, n : 2 * n], obs[:, :n])
        return self.cost.error(np.concatenate([q, obs[:, 2 * n : 3 * n] * self.qd_limits], axis=1))

    def cost_to_go(self, x):
        """The LQR's cost-to-go ``x^T P x`` over ``P_11``: the squared shoulder error (rad^2) that costs as much."""
        return np.einsum("ni,ij,nj->n", x, self.P, x) / self.P[0, 0]

    def features(self, obs, zooms):
        """The observation, then ``tanh(e / a)`` of the angles' errors for each zoom ``(a, w)``, then
        ``tanh(qd / w)`` of the speeds for each."""
        x = self.state_error(obs)
        n = self.n
        angles = [np.tanh(x[:, :n] / a) for a, _ in zooms]
        speeds = [np.tanh(x[:, n:] / w) for _, w in zooms]
        return np.concatenate([obs, *angles, *speeds], axis=1)

    def action(self, x):
        """``-K x`` as a fraction of the motor, clipped (:meth:`SwingUpController.catch_action`, batched)."""
        return np.clip(-(x @ self.K.T) / self.tau_limit, -1.0, 1.0)


class Networks:
    """A batch of deterministic ``tanh`` networks (one parameter vector a row) on the zoomed, standardised input."""

    def __init__(self, catch: Catch, obs_dim: int, hidden: int, rng):
        self.catch = catch
        d = obs_dim + 2 * catch.n
        self.shapes = [(hidden, d), (hidden,), (hidden, hidden), (hidden,), (1, hidden), (1,)]
        self.sizes = [math.prod(s) for s in self.shapes]
        parts = []
        for s in self.shapes:  # weights ~ 1 / sqrt(fan in), biases 0, the last layer small
            parts.append(rng.standard_normal(math.prod(s)) / math.sqrt(s[1]) if len(s) == 2 else np.zeros(s[0]))
        parts[4] *= 0.1
        self.theta0 = np.concatenate(parts)
        self.mean, self.var, self.count = np.zeros(d), np.ones(d), 1e-4

    def features(self, obs):
        return self.catch.features(obs, ZOOMS)

    def update_statistics(self, f):
        """Fold a batch of features into the running mean and variance (Chan et al.'s parallel update)."""
        n, m, v = len(f), f.mean(0), f.var(0)
        total = self.count + n
        delta = m - self.mean
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total

    def __call__(self, thetas, obs):
        """Each row of ``thetas`` acting on the same row of ``obs``."""
        f = self.features(obs)
        z = np.clip((f - self.mean) / np.sqrt(self.var + 1e-8), -10, 10)
        w, i = [], 0
        for s, k in zip(self.shapes, self.sizes):
            w.append(thetas[:, i : i + k].reshape((len(thetas), *s)))
            i += k
        z = np.tanh(np.einsum("nij,nj->ni", w[0], z) + w[1])
        z = np.tanh(np.einsum("nij,nj->ni", w[2], z) + w[3])
        return np.tanh(np.einsum("nij,nj->ni", w[4], z) + w[5])


def act(nets: Networks, thetas, obs, basin: float):
    """The networks' actions, the catch's wherever the cost-to-go is below ``basin`` (0: no catch)."""
    u = nets(thetas, obs)
    if basin > 0:
        x = nets.catch.state_error(obs)
        u = np.where((nets.catch.cost_to_go(x) < basin)[:, None], nets.catch.action(x), u)
    return u.astype(np.float32)


def rollout(venv, nets: Networks, thetas, seeds, basin: float, fitness: str, statistics: bool = False):
    """One episode per row of ``thetas`` (sub-env ``i`` seeded ``seeds[i]``): the fitness, success and final error."""
    obs, _ = venv.reset(seed=[int(s) for s in seeds])
    m = len(thetas)
    ret, closest, upright = np.zeros(m), np.full(m, np.inf), np.zeros(m)
    success, error, done = np.zeros(m, bool), np.zeros(m), np.zeros(m, bool)
    seen, steps = [], 0
    while not done.all():
        steps += int((~done).sum())
        if statistics:
            seen.append(nets.features(obs[::8]))
        obs, r, term, trunc, info = venv.step(act(nets, thetas, obs, basin))
        live = ~done
        ret += np.where(live, r, 0.0)
        closest = np.where(live, np.minimum(closest, nets.catch.cost_to_go(nets.catch.state_error(obs))), closest)
        upright += live & (info["reward_upright"] > 0)
        end = (term | trunc) & live
        success[end], error[end] = info["is_success"][end], info["upright_error"][end]
        done |= end
    if statistics:
        nets.update_statistics(np.concatenate(seen))
    fit = -np.log10(closest + 1e-6) + upright / 25.0 if fitness == "approach" else ret
    return fit, success, error, steps


def train(args, log=print):
    """Evolution strategies for ``args.minutes`` (or ``args.generations``); the curve as ``(minutes, env steps,
    success)`` points."""
    rng = np.random.default_rng(args.seed)
    kwargs = dict(args.env_kwarg)
    catch = Catch(args.env, kwargs)
    pairs = args.pairs
    venv = gym.make_vec(args.env, num_envs=2 * pairs, vectorization_mode="vector_entry_point", **kwargs)
    curve_env = gym.make_vec(args.env, num_envs=args.episodes, vectorization_mode="vector_entry_point", **kwargs)
    nets = Networks(catch, venv.single_observation_space.shape[0], args.hidden, rng)
    basin = args.basin if args.catch else 0.0
    theta, m, v = nets.theta0.copy(), np.zeros_like(nets.theta0), np.zeros_like(nets.theta0)
    curve_seeds = np.arange(CURVE_SEED, CURVE_SEED + args.episodes)
    curve, steps, start, g = [], 0, time.perf_counter(), 0
    best = None  # (success, generation, parameters, input mean, input variance) of the curve's best point
    while (args.generations is None and time.perf_counter() - start < 60 * args.minutes) or (
        args.generations is not None and g < args.generations
    ):
        g += 1
        eps = rng.standard_normal((pairs, theta.size))
        seeds = rng.integers(1 << 30, size=pairs)
        fit, success, _, n = rollout(venv, nets, np.concatenate([theta + args.sigma * eps, theta - args.sigma * eps]),
                                  np.concatenate([seeds, seeds]), basin, args.fitness, statistics=True)  # fmt: skip
        steps += n
        ranks = np.empty(2 * pairs)
        ranks[np.argsort(fit, kind="stable")] = np.arange(2 * pairs)
        ranks = ranks / (2 * pairs - 1) - 0.5
        grad = -(ranks[:pairs] - ranks[pairs:]) @ eps / (2 * pairs * args.sigma) + args.weight_decay * theta
        m = 0.9 * m + 0.1 * grad
        v = 0.999 * v + 0.001 * grad**2
        theta = theta - args.lr * (m / (1 - 0.9**g)) / (np.sqrt(v / (1 - 0.999**g)) + 1e-8)
        if g % args.eval_every == 0:
            _, held, err, _ = rollout(curve_env, nets, np.repeat(theta[None], args.episodes, 0), curve_seeds, basin,
                                   args.fitness)  # fmt: skip
            minutes = (time.perf_counter() - start) / 60
            curve.append((minutes, steps, float(held.mean())))
            if best is None or held.mean() > best[0]:  # the earliest of equal points
                best = (float(held.mean()), g, theta.copy(), nets.mean.copy(), nets.var.copy())
            log(f"generation {g} ({minutes:.1f} min, {steps / 1e6:.1f} M steps): fitness {fit.mean():.2f} (best {fit.max():.2f}), "
                f"the population's success {100 * success.mean():.0f} %; the policy's {100 * held.mean():.0f} %, "
                f"final error {err.mean():.2f} rad")  # fmt: skip
    if args.keep_best and best is not None:
        _, kept, theta, nets.mean, nets.var = best
        _, held, err, _ = rollout(curve_env, nets, np.repeat(theta[None], args.episodes, 0), curve_seeds, basin,
                                  args.fitness)  # fmt: skip
        log(f"kept the curve's best: generation {kept} of {g}; on the curve's episodes again {100 * held.mean():.0f} %, "
            f"final error {err.mean():.2f} rad")  # fmt: skip
    venv.close()
    curve_env.close()
    return nets, theta, basin, curve, g


def load(args):
    """A policy ``--save`` wrote: its networks (input statistics included), parameters, basin and curve."""
    with np.load(args.load) as saved:
        args.env, args.hidden = str(saved["env"]), int(saved["hidden"])
        catch = Catch(args.env, dict(args.env_kwarg))
        obs_dim = len(saved["mean"]) - 2 * catch.n  # the input: the observation and the zoomed errors
        nets = Networks(catch, obs_dim, args.hidden, np.random.default_rng(0))
        nets.mean, nets.var = saved["mean"], saved["var"]
        return (
            nets,
            saved["theta"],
            float(saved["basin"]),
            [tuple(c) for c in saved["curve"]],
            int(saved["generations"]),
        )


def single_or_batch(policy):
    """``policy`` (a batch of observations ``(N, d)`` to actions) taking a single env's ``(d,)`` as well."""

    def either(obs):
        obs = np.asarray(obs, dtype=float)
        a = policy(obs.reshape(-1, obs.shape[-1]))
        return a[0] if obs.ndim == 1 else a

    return either


def policy_factory(nets: Networks, theta, basin: float):
    """The trained policy as :func:`~mr_gym.envs.baselines.evaluate` takes it (``env -> obs -> action``)."""
    policy = single_or_batch(lambda obs: act(nets, np.repeat(theta[None], len(obs), 0), obs, basin))
    return lambda env: policy


#: the distilled network's input: the observation and the errors to upright at two zooms (rad, rad/s)
STUDENT_ZOOMS = ((0.1, 1.0), (0.02, 0.2))


def distill(env_id, teacher, catch: Catch, rounds: int, arms: int = 256, epochs: int = 8, hidden: int = 256, episodes: int = 100,
            env_kwargs=None, log=print):  # fmt: skip
    """DAgger (Ross et al. 2011): the hybrid ``teacher`` (``obs -> action``, a deterministic function of the state;
    ``catch`` its :class:`Catch`, for the errors to upright in the student's input)
    distilled into one ReLU network of ``[hidden, hidden]`` (``tanh`` of its output), no model at run time. Round 0
    records ``arms`` of the teacher's own episodes; round 1 flies the student and the teacher by turns of chance
    (half the steps each), every later round the student alone; every state visited is labelled with the teacher's
    action, and after each round the network is fitted (``epochs`` of Adam, mean squared error) to all the data so
    far, standardised. Returns the student's policy factory and each round's ``(samples, mse, success)``."""
    import torch

    kwargs = dict(env_kwargs or {})

    def features(obs):
        return catch.features(obs, STUDENT_ZOOMS)

    venv = gym.make_vec(env_id, num_envs=arms, vectorization_mode="vector_entry_point", **kwargs)
    d = features(np.zeros((1, venv.single_observation_space.shape[0]))).shape[1]
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(d, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                              torch.nn.ReLU(), torch.nn.Linear(hidden, 1))  # fmt: skip
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    scale = [np.zeros(d), np.ones(d)]

    @single_or_batch
    def student(obs):
        f = (features(obs) - scale[0]) / scale[1]
        with torch.no_grad():
            return torch.tanh(net(torch.as_tensor(f, dtype=torch.float32))).numpy()

    rng = np.random.default_rng(0)
    X, Y, history = [], [], []
    for r in range(rounds + 1):
        obs, _ = venv.reset(seed=[50_000 + 1000 * r + i for i in range(arms)])  # apart from the evaluations' seeds
        for _ in range(gym.spec(env_id).max_episode_steps):  # one whole episode of every arm
            label = teacher(obs)
            X.append(features(obs))
            Y.append(label)
            own = rng.random(arms) < (1.0 if r == 0 else 0.5 if r == 1 else 0.0)
            obs, *_ = venv.step(np.where(own[:, None], label, student(obs)).astype(np.float32))
        data = np.concatenate(X)
        scale[:] = [data.mean(0), data.std(0) + 1e-6]
        inputs = torch.as_tensor((data - scale[0]) / scale[1], dtype=torch.float32)
        targets = torch.as_tensor(np.concatenate(Y), dtype=torch.float32)
        for _ in range(epochs):
            order, total = torch.randperm(len(inputs)), 0.0
            for i in range(0, len(inputs), 2048):
                batch = order[i : i + 2048]
                loss = ((torch.tanh(net(inputs[batch])) - targets[batch]) ** 2).mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                total += loss.item() * len(batch)
        held = evaluate(env_id, lambda env: student, episodes=episodes, seed=CURVE_SEED, batched=True, **kwargs)
        history.append((len(inputs), total / len(inputs), held["success_rate"]))
        log(f"DAgger round {r}: {len(inputs)} samples, mse {total / len(inputs):.4f}; the network alone "
            f"{100 * held['success_rate']:.0f} %, final error {held['final_error']:.2f} rad")  # fmt: skip
    venv.close()
    return (lambda env: student), history


def _count(name, least=1):
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            value = least - 1
        if value < least:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number >= {least}; got {text!r}")
        return value

    return parse


def _positive(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            value = -1.0
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{name} must be a positive number; got {text!r}")
        return value

    return parse


def _kwarg(text):
    """One ``--env-kwarg KEY=VALUE``, its value read as ``mr-gym train --env-kwarg`` reads it (TOML: ``0.02``,
    ``[false, true]``; a bare word a string)."""
    key, sep, _ = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--env-kwarg must be KEY=VALUE; got {text!r}")
    try:
        return next(iter(parse_pairs([text], "--env-kwarg").items()))
    except RunError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="mr/AcrobotSwingUp-v0")
    p.add_argument("--minutes", type=_positive("--minutes"), default=15.0, help="the training's wall-clock budget")
    p.add_argument(
        "--generations",
        type=_count("--generations", 0),
        help="a number of generations instead (0: the untrained network, with the catch unless --no-catch)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--pairs", type=_count("--pairs"), default=256, help="antithetic pairs a generation (2 arms each)")
    p.add_argument("--hidden", type=_count("--hidden"), default=32)
    p.add_argument("--sigma", type=_positive("--sigma"), default=0.05, help="the perturbations' spread")
    p.add_argument("--lr", type=_positive("--lr"), default=0.02, help="Adam's step")
    p.add_argument("--weight-decay", type=float, default=0.005)
    p.add_argument("--fitness", choices=("approach", "return"), default="approach")
    p.add_argument("--basin", type=_positive("--basin"), default=1e-3, help="the catch's cost-to-go threshold (rad^2)")
    p.add_argument("--no-catch", dest="catch", action="store_false", help="the network alone, no LQR catch")
    p.add_argument("--episodes", type=_count("--episodes"), default=100)
    p.add_argument("--eval-every", type=_count("--eval-every"), default=10, help="generations between curve points")
    p.add_argument("--env-kwarg", type=_kwarg, action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--keep-best", action="store_true",
                   help="end with the policy of the curve's best point (its episodes apart from the final evaluation's), not the last")  # fmt: skip
    p.add_argument("--plot", help="write the learning curve (success against minutes) to this PNG")
    p.add_argument("--gif", help="write one seeded episode of the trained policy to this GIF")
    p.add_argument("--save", help="write the trained policy (parameters, input statistics, basin) to this .npz")
    p.add_argument("--load", help="a policy --save wrote, instead of training one (its env, network and basin)")
    p.add_argument("--distill", type=_count("--distill", 0), default=0, metavar="ROUNDS",
                   help="then distill the hybrid into one network by this many rounds of DAgger (needs torch)")  # fmt: skip
    args = p.parse_args(argv)

    if args.load:
        nets, theta, basin, curve, generations = load(args)
    else:
        nets, theta, basin, curve, generations = train(args)
    factory = policy_factory(nets, theta, basin)
    final = evaluate(args.env, factory, episodes=args.episodes, seed=0, batched=True, **dict(args.env_kwarg))
    best = f"{100 * max(s for _, _, s in curve):.0f} %" if curve else "-"
    reach = {x: next((f"{mins:.1f} min" for mins, _, s in curve if s >= x), "never") for x in (0.8, 0.9)}
    print("\n| env | catch | fitness | generations | final success | curve's best | to 80 % | to 90 % | final error |")
    print("|---|---|---|---|---|---|---|---|---|")
    print(f"| {args.env} | {'LQR' if args.catch else 'none'} | {args.fitness} | {generations} | "
          f"{100 * final['success_rate']:.0f} % | {best} | {reach[0.8]} | {reach[0.9]} | {final['final_error']:.2f} rad |")  # fmt: skip
    if args.save:
        np.savez(args.save, theta=theta, mean=nets.mean, var=nets.var, basin=basin, hidden=args.hidden,
                 env=args.env, curve=np.array(curve).reshape(-1, 3), generations=generations)  # fmt: skip
        print(f"policy: {args.save}")
    if args.plot and curve:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.2))
        ax.plot([c[0] for c in curve], [100 * c[2] for c in curve], marker=".")
        ax.set(xlabel="minutes", ylabel="success (%)", ylim=(-2, 102),
               title=f"{args.env}: ES swing-up, {'LQR' if args.catch else 'no'} catch")  # fmt: skip
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"curve: {args.plot}")
    if args.distill:
        factory, history = distill(args.env, factory(None), nets.catch, args.distill, episodes=args.episodes,
                                   env_kwargs=dict(args.env_kwarg))  # fmt: skip
        alone = evaluate(args.env, factory, episodes=args.episodes, seed=0, batched=True, **dict(args.env_kwarg))
        print("\n| env | one network, distilled (DAgger rounds) | samples | mse | success | final error |")
        print("|---|---|---|---|---|---|")
        print(f"| {args.env} | [256, 256] ReLU ({args.distill}) | {history[-1][0]} | {history[-1][1]:.4f} | "
              f"{100 * alone['success_rate']:.0f} % | {alone['final_error']:.2f} rad |")  # fmt: skip
    if args.gif:
        from pathlib import Path

        from mr_gym.envs.gifs import episode_frames, write_gif

        frames, dt = episode_frames(args.env, policy_factory=factory, env_kwargs=dict(args.env_kwarg))
        write_gif(frames, Path(args.gif), dt, 240)
        print(f"gif: {args.gif}")


if __name__ == "__main__":
    main()
