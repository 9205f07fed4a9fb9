"""Train, evaluate and render runs; a run folder's layout.

A run folder holds ``config.json`` (the :class:`~.config.RunConfig`), ``model.zip``,
``checkpoints/``, ``tb/`` (TensorBoard), ``curve.json`` and ``learning_curve.png``
(return and success rate against steps), ``results.json`` (the trained policy
beside the model-based baseline and a random policy over seeded episodes) and
``policy.gif``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym

from ..baselines import RandomPolicy, baseline_for, evaluate, table
from .algorithms import ALGORITHMS
from .config import RunConfig, RunError, TrainOptions, load_hyperparams

__all__ = ["compare", "evaluate_run", "load_run", "make_vec_env", "render_run", "train", "train_command"]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))  # one shell word each


def train_command(config: RunConfig | dict, out) -> str:
    """The ``mr-gym train`` line that reproduces a run's config (overrides of the tuned defaults as ``--hp``)."""
    config = config.to_dict() if isinstance(config, RunConfig) else config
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


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs=None):
    """``n_envs > 1``: the batched physics through :class:`~mr_gym.envs.sb3.SB3VecEnv`; else one env in a
    ``DummyVecEnv``. Either way under SB3's ``VecMonitor`` (episode returns for the logs)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from ..sb3 import SB3VecEnv

    env_kwargs = env_kwargs or {}
    if n_envs > 1:
        venv = SB3VecEnv(env_id, num_envs=n_envs, seed=seed, **env_kwargs)
    else:
        venv = DummyVecEnv([lambda: gym.make(env_id, **env_kwargs)])
        venv.seed(seed)
    return VecMonitor(venv)


def _policy(model):
    return lambda env: lambda obs: model.predict(obs, deterministic=True)[0]


def _curve_callback(config: RunConfig, out: Path, every: int, episodes: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class LearningCurve(BaseCallback):
        """Every ``every`` steps: seeded evaluation episodes -> ``curve.json`` (return and success rate)."""

        def __init__(self):
            super().__init__()
            self.points = []
            self.next = 0

        def record(self, model, timesteps: int):
            """Evaluate ``model`` now and add the point (also the final point, after learning)."""
            r = evaluate(config.env, _policy(model), episodes=episodes, seed=config.seed + 10_000, **config.env_kwargs)
            self.points.append({"timesteps": int(timesteps), **r})
            (out / "curve.json").write_text(json.dumps(self.points, indent=1))
            return r

        def _on_step(self):
            if self.num_timesteps >= self.next:
                self.next += every
                r = self.record(self.model, self.num_timesteps)
                self.logger.record("eval/success_rate", r["success_rate"])
                self.logger.record("eval/mean_return", r["mean_return"])
            return True

    return LearningCurve()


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
        raise RunError(f"{out} is not empty and holds no mr-gym run; choose another --out")
    prev = json.loads(old.read_text())
    if prev != config and not force:
        diff = sorted(k for k in set(prev) | set(config) if prev.get(k) != config.get(k))
        raise RunError(f"{out} already holds a different run (differs in {', '.join(diff)}); choose another --out")
    if not force:
        raise RunError(f"{out} already holds this run; pass --force to train it again")


def compare(env_id, model, episodes, seed=0, env_kwargs=None) -> list[dict]:
    """The trained policy, the model-based baseline and a random policy on the same seeded episodes."""
    rows = []
    for name, factory in (("trained", _policy(model)), ("model-based", baseline_for), ("random", RandomPolicy)):
        r = evaluate(env_id, factory, episodes=episodes, seed=seed, **(env_kwargs or {}))
        rows.append({"policy": name, **r})
    return rows


def train(config: RunConfig, out, options: TrainOptions | None = None) -> Path:
    """Train ``config`` into the run folder ``out``; everything is checked before anything is written."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    options = options or TrainOptions()
    out = Path(out)
    _check_run_folder(out, config.to_dict(), options.force)
    torch.set_num_threads(options.threads)  # small networks: one thread is fastest on few cores
    venv = make_vec_env(config.env, config.n_envs, config.seed, config.env_kwargs)
    model = ALGORITHMS[config.algo].build(venv, config.hyperparams, config.seed, str(out / "tb"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2))
    every = max(config.timesteps // options.curve_points, 1)
    curve = _curve_callback(config, out, every, options.curve_episodes)
    ckpt = CheckpointCallback(
        save_freq=max(every // config.n_envs, 1), save_path=str(out / "checkpoints"), name_prefix="model"
    )
    t0 = time.perf_counter()
    model.learn(config.timesteps, callback=CallbackList([curve, ckpt]), progress_bar=options.progress)
    wall = time.perf_counter() - t0
    if not curve.points or curve.points[-1]["timesteps"] != model.num_timesteps:
        curve.record(model, model.num_timesteps)  # the final point
    model.save(out / "model.zip")
    _plot_curve(curve.points, out / "learning_curve.png", f"{config.algo.upper()} on {config.env}")
    rows = compare(config.env, model, options.eval_episodes, env_kwargs=config.env_kwargs)
    (out / "results.json").write_text(
        json.dumps({"wall_seconds": wall, "config": config.to_dict(), "evaluation": rows}, indent=2)
    )
    print(
        f"\n{config.algo.upper()} on {config.env}, {config.timesteps} steps, seed {config.seed}: {wall / 60:.1f} min\n"
    )
    print(table(rows))
    _gif(config.env, model, out / "policy.gif", config.env_kwargs)
    print(f"\nrun folder: {out} (model.zip, learning_curve.png, policy.gif, results.json, tb/)")
    return out


def load_run(run, checkpoint: int | None = None):
    """A run folder's config and its trained model (or its checkpoint after ``checkpoint`` steps)."""
    run = Path(run)
    cfg_path = run / "config.json"
    if not cfg_path.exists() or not (run / "model.zip").exists():
        raise RunError(f"{run} holds no trained run (config.json and model.zip)")
    path = run / "model.zip"
    if checkpoint is not None:
        path = run / "checkpoints" / f"model_{checkpoint}_steps.zip"
        if not path.exists():
            have = sorted(int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("model_*_steps.zip"))
            raise RunError(f"{run} has no checkpoint at {checkpoint} steps; it has {have}")
    config = RunConfig.load(cfg_path)
    her = config.hyperparams.get("her")  # a HER model is loaded with its env (the replay buffer needs one)
    env = make_vec_env(config.env, 1, config.seed, config.env_kwargs) if her else None
    return config, ALGORITHMS[config.algo].load(path, env=env)


def evaluate_run(run, episodes: int = 100, seed: int = 0, checkpoint: int | None = None) -> list[dict]:
    """A trained run folder's policy (or its checkpoint after ``checkpoint`` steps) beside the model-based
    baseline and a random policy."""
    config, model = load_run(run, checkpoint)
    return compare(config.env, model, episodes, seed, config.env_kwargs)


def render_run(run, gif=None) -> Path:
    """A GIF of one seeded episode of a trained run's policy (default ``RUN/policy.gif``)."""
    config, model = load_run(run)
    path = Path(gif or Path(run) / "policy.gif")
    _gif(config.env, model, path, config.env_kwargs)
    return path


def _gif(env_id, model, path, env_kwargs=None):
    from ..gifs import episode_frames, write_gif

    frames, dt = episode_frames(env_id, policy_factory=_policy(model), env_kwargs=env_kwargs)
    write_gif(frames, Path(path), dt, 240)
