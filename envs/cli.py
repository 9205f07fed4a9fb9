"""``mr-gym``: train, evaluate and render stable-baselines3 agents on mr-gym's environments.

    mr-gym train --env mr/Reach2R-v0 --algo sac --timesteps 50000 --seed 0 --out runs/reach2r-sac
    mr-gym eval --run runs/reach2r-sac [--episodes 100] [--checkpoint STEPS]
    mr-gym render --run runs/reach2r-sac [--gif runs/reach2r-sac/policy.gif]
    mr-gym demo

A run folder holds ``config.json`` (what was trained), ``model.zip``,
``checkpoints/``, ``tb/`` (TensorBoard), ``curve.json`` and
``learning_curve.png`` (return and success rate against steps),
``results.json`` (the trained policy beside the model-based baseline and a
random policy over seeded episodes) and ``policy.gif``. Tuned defaults per env
and algorithm are in ``envs/hyperparams.toml``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import envs

from .baselines import RandomPolicy, baseline_for, evaluate, table

__all__ = ["ALGOS", "load_hyperparams", "main", "train", "train_command"]

ALGOS = ("sac", "td3", "ppo")
HYPERPARAMS = Path(__file__).with_name("hyperparams.toml")


def _toml(text):
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    return tomllib.loads(text)


def load_hyperparams(env_id: str, algo: str, overrides=()) -> dict:
    """The algorithm's defaults, then the env's tuned values, then ``key=value`` overrides (TOML values)."""
    table = _toml(HYPERPARAMS.read_text())
    hp = dict(table["defaults"][algo])
    hp.update(table.get(env_id, {}).get(algo, {}))
    hp.update(_pairs(overrides, "--hp"))
    return hp


def _pairs(items, flag) -> dict:
    """``key=value`` command-line items with TOML values (``3e-4``, ``true``, ``[64,64]``, ``"future"``; a bare word is a string)."""
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"mr-gym: {flag} takes key=value, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = _toml(f"x = {v}")["x"]
        except ValueError:  # a bare word is a string: --hp goal_selection_strategy=future
            out[k.strip()] = v
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))  # one shell word each


def train_command(config: dict, out) -> str:
    """The ``mr-gym train`` line that reproduces a run's ``config.json`` (overrides of the tuned defaults as ``--hp``)."""
    parts = [f"mr-gym train --env {config['env']} --algo {config['algo']} --timesteps {config['timesteps']}",
             f"--seed {config['seed']} --out {out}"]  # fmt: skip
    if config.get("n_envs", 1) != 1:
        parts.append(f"--n-envs {config['n_envs']}")
    registered = json.loads(json.dumps(gym.spec(config["env"]).kwargs))  # tuples as lists, like config.json
    # an env argument equal to the registered default is left out
    env_kwargs = (config.get("env_kwargs") or {}).items()
    parts += [f"--env-kwarg {k}={_toml_value(v)}" for k, v in env_kwargs if registered.get(k) != v]
    defaults = load_hyperparams(config["env"], config["algo"])
    parts += [f"--hp {k}={_toml_value(v)}" for k, v in config["hyperparams"].items() if defaults.get(k) != v]
    return " ".join(parts)


def _check_env_and_algo(env_id, algo):
    if env_id not in envs.ENV_IDS:
        raise SystemExit(f"mr-gym: unknown env {env_id!r}; choose one of {', '.join(envs.ENV_IDS)}")
    if algo not in ALGOS:
        raise SystemExit(f"mr-gym: unknown algorithm {algo!r}; choose one of {', '.join(ALGOS)}")


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs=None):
    """``n_envs > 1``: the batched physics through :class:`envs.sb3.SB3VecEnv`; else one env in a ``DummyVecEnv``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from .sb3 import SB3VecEnv

    env_kwargs = env_kwargs or {}
    if n_envs > 1:
        venv = SB3VecEnv(env_id, num_envs=n_envs, seed=seed, **env_kwargs)
    else:
        venv = DummyVecEnv([lambda: gym.make(env_id, **env_kwargs)])
        venv.seed(seed)
    return VecMonitor(venv)


def _build(algo, venv, hp, seed, tb):
    import stable_baselines3 as sb3
    from stable_baselines3.common.noise import NormalActionNoise

    hp = dict(hp)
    kwargs = {"policy_kwargs": {"net_arch": hp.pop("net_arch")}} if "net_arch" in hp else {}
    if hp.pop("her", False):
        if algo == "ppo":
            raise SystemExit("mr-gym: hindsight experience replay needs an off-policy algorithm (sac or td3)")
        from stable_baselines3 import HerReplayBuffer

        kwargs["replay_buffer_class"] = HerReplayBuffer
        kwargs["replay_buffer_kwargs"] = {
            k: hp.pop(k) for k in ("n_sampled_goal", "goal_selection_strategy") if k in hp
        }
    std = hp.pop("action_noise_std", None)
    if std:
        n = venv.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), std * np.ones(n))
    policy = "MultiInputPolicy" if isinstance(venv.observation_space, gym.spaces.Dict) else "MlpPolicy"
    cls = {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[algo]
    return cls(policy, venv, seed=seed, tensorboard_log=str(tb), verbose=0, **kwargs, **hp)


def _policy(model):
    return lambda env: lambda obs: model.predict(obs, deterministic=True)[0]


def _curve_callback(env_id, out, eval_every, episodes, seed, env_kwargs):
    from stable_baselines3.common.callbacks import BaseCallback

    class Curve(BaseCallback):
        """Every ``eval_every`` steps: seeded evaluation episodes -> curve.json (return and success rate)."""

        def __init__(self):
            super().__init__()
            self.points = []
            self.next = 0

        def _on_step(self):
            if self.num_timesteps >= self.next:
                self.next += eval_every
                r = evaluate(env_id, _policy(self.model), episodes=episodes, seed=seed + 10_000, **env_kwargs)
                self.points.append({"timesteps": int(self.num_timesteps), **r})
                self.logger.record("eval/success_rate", r["success_rate"])
                self.logger.record("eval/mean_return", r["mean_return"])
                (out / "curve.json").write_text(json.dumps(self.points, indent=1))
            return True

    return Curve()


def _plot_curve(points, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    t = [p["timesteps"] for p in points]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    a.plot(t, [p["mean_return"] for p in points], marker="o")
    a.set(xlabel="environment steps", ylabel="mean return", title=title)
    b.plot(t, [100 * p["success_rate"] for p in points], marker="o", color="tab:green")
    b.set(xlabel="environment steps", ylabel="success rate (%)", ylim=(-5, 105), title="evaluation success")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _check_run_folder(out: Path, config: dict, force: bool):
    if not out.exists() or not any(out.iterdir()):
        return
    old = out / "config.json"
    if not old.exists():
        raise SystemExit(f"mr-gym: {out} is not empty and holds no mr-gym run; choose another --out")
    prev = json.loads(old.read_text())
    if prev != config and not force:
        diff = sorted(k for k in set(prev) | set(config) if prev.get(k) != config.get(k))
        raise SystemExit(
            f"mr-gym: {out} already holds a different run (differs in {', '.join(diff)}); choose another --out"
        )
    if not force:
        raise SystemExit(f"mr-gym: {out} already holds this run; pass --force to train it again")


def compare(env_id, model, episodes, seed=0, env_kwargs=None) -> list[dict]:
    """The trained policy, the model-based baseline and a random policy on the same seeded episodes."""
    rows = []
    for name, factory in (("trained", _policy(model)), ("model-based", baseline_for), ("random", RandomPolicy)):
        r = evaluate(env_id, factory, episodes=episodes, seed=seed, **(env_kwargs or {}))
        rows.append({"policy": name, **r})
    return rows


def train(args) -> Path:
    import torch

    _check_env_and_algo(args.env, args.algo)
    torch.set_num_threads(args.threads)  # small networks: one thread is fastest on few cores
    hp = load_hyperparams(args.env, args.algo, args.hp)
    env_kwargs = _pairs(args.env_kwarg, "--env-kwarg")
    out = Path(args.out)
    config = {"env": args.env, "algo": args.algo, "seed": args.seed, "timesteps": args.timesteps,
              "n_envs": args.n_envs, "env_kwargs": env_kwargs, "hyperparams": hp}  # fmt: skip
    _check_run_folder(out, config, args.force)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(config, indent=2))
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    venv = make_vec_env(args.env, args.n_envs, args.seed, env_kwargs)
    model = _build(args.algo, venv, hp, args.seed, out / "tb")
    every = max(args.timesteps // args.curve_points, 1)
    curve = _curve_callback(args.env, out, every, args.curve_episodes, args.seed, env_kwargs)
    ckpt = CheckpointCallback(
        save_freq=max(every // args.n_envs, 1), save_path=str(out / "checkpoints"), name_prefix="model"
    )
    t0 = time.perf_counter()
    model.learn(args.timesteps, callback=CallbackList([curve, ckpt]), progress_bar=not args.no_progress)
    wall = time.perf_counter() - t0
    if not curve.points or curve.points[-1]["timesteps"] != model.num_timesteps:
        curve.num_timesteps = model.num_timesteps
        curve.next = 0
        curve._on_step()  # the final point
    model.save(out / "model.zip")
    _plot_curve(curve.points, out / "learning_curve.png", f"{args.algo.upper()} on {args.env}")
    rows = compare(args.env, model, args.eval_episodes, env_kwargs=env_kwargs)
    (out / "results.json").write_text(
        json.dumps({"wall_seconds": wall, "config": config, "evaluation": rows}, indent=2)
    )
    print(f"\n{args.algo.upper()} on {args.env}, {args.timesteps} steps, seed {args.seed}: {wall / 60:.1f} min\n")
    print(table(rows))
    _gif(args.env, model, out / "policy.gif", env_kwargs)
    print(f"\nrun folder: {out} (model.zip, learning_curve.png, policy.gif, results.json, tb/)")
    return out


def _load(run: Path, checkpoint: int | None = None):
    import stable_baselines3 as sb3

    cfg_path = run / "config.json"
    if not cfg_path.exists() or not (run / "model.zip").exists():
        raise SystemExit(f"mr-gym: {run} holds no trained run (config.json and model.zip)")
    path = run / "model.zip"
    if checkpoint is not None:
        path = run / "checkpoints" / f"model_{checkpoint}_steps.zip"
        if not path.exists():
            have = sorted(int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("model_*_steps.zip"))
            raise SystemExit(f"mr-gym: {run} has no checkpoint at {checkpoint} steps; it has {have}")
    cfg = json.loads(cfg_path.read_text())
    cls = {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[cfg["algo"]]
    env = make_vec_env(cfg["env"], 1, cfg["seed"], cfg.get("env_kwargs")) if cfg["hyperparams"].get("her") else None
    return cfg, cls.load(path, env=env)


def evaluate_run(run, episodes: int = 100, seed: int = 0, checkpoint: int | None = None) -> list[dict]:
    """A trained run folder's policy (or its checkpoint after ``checkpoint`` steps) beside the model-based
    baseline and a random policy."""
    cfg, model = _load(Path(run), checkpoint)
    return compare(cfg["env"], model, episodes, seed, cfg.get("env_kwargs"))


def _gif(env_id, model, path, env_kwargs=None):
    from .gifs import episode_frames, write_gif

    frames, dt = episode_frames(env_id, policy_factory=_policy(model), env_kwargs=env_kwargs)
    write_gif(frames, Path(path), dt, 240)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="mr-gym", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train an agent; writes a run folder")
    t.add_argument("--env", required=True, help=f"one of {', '.join(envs.ENV_IDS)}")
    t.add_argument("--algo", required=True, help=f"one of {', '.join(ALGOS)}")
    t.add_argument("--timesteps", type=int, default=50_000)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", required=True)
    t.add_argument("--n-envs", type=int, default=1, help="> 1 trains on the batched physics (SB3VecEnv)")
    t.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE", help="override a hyperparameter")
    t.add_argument("--env-kwarg", action="append", default=[], metavar="KEY=VALUE",
                   help="an env argument, e.g. gravity_compensation=true")  # fmt: skip
    t.add_argument("--eval-episodes", type=int, default=100)
    t.add_argument("--curve-points", type=int, default=10)
    t.add_argument("--curve-episodes", type=int, default=20)
    t.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest for small networks)")
    t.add_argument("--force", action="store_true", help="overwrite a run folder that holds this same run")
    t.add_argument("--no-progress", action="store_true")
    e = sub.add_parser("eval", help="evaluate a trained run beside the baseline and a random policy")
    e.add_argument("--run", required=True)
    e.add_argument("--episodes", type=int, default=100)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--checkpoint", type=int, metavar="STEPS", help="evaluate checkpoints/model_STEPS_steps.zip")
    r = sub.add_parser("render", help="write a GIF of a trained policy")
    r.add_argument("--run", required=True)
    r.add_argument("--gif")
    sub.add_parser("demo", help="the main job: models, environments, speed")
    args = ap.parse_args(argv)
    if args.cmd == "train":
        train(args)
    elif args.cmd == "eval":
        print(table(evaluate_run(args.run, args.episodes, args.seed, args.checkpoint)))
    elif args.cmd == "render":
        cfg, model = _load(Path(args.run))
        path = Path(args.gif or Path(args.run) / "policy.gif")
        _gif(cfg["env"], model, path, cfg.get("env_kwargs"))
        print(f"wrote {path}")
    else:
        from .demo import main as demo

        demo()
    return 0


if __name__ == "__main__":
    sys.exit(main())
