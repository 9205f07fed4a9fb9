"""Train, evaluate and render runs; a run folder's layout.

A run folder holds ``config.json`` (the :class:`~.config.RunConfig`), ``state.json`` (how far
it got: training, interrupted or complete, the last checkpoint), ``model.zip``,
``checkpoints/`` (models, and an off-policy run's latest replay buffer), ``tb/`` (TensorBoard), ``curve.json`` and ``learning_curve.png``
(return and success rate against steps), ``results.json`` (the trained policy
beside the model-based baseline and a random policy over seeded episodes) and
``policy.gif``.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import gymnasium as gym

from ..baselines import RandomPolicy, baseline_for, evaluate, table
from .algorithms import ALGORITHMS
from .config import RunConfig, RunError, TrainOptions, count, load_hyperparams

__all__ = [
    "STATE",
    "RunInterrupted",
    "compare",
    "evaluate_run",
    "load_run",
    "make_vec_env",
    "plot_curves",
    "render_run",
    "resume",
    "time_to",
    "train",
    "train_command",
]

#: the run folder's progress: {"status": "training" | "interrupted" | "complete", "timesteps", "checkpoint", ...}
STATE = "state.json"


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
        """Every ``every`` steps: ``episodes`` seeded evaluation episodes at once (a native vector env) ->
        ``curve.json``: success rate and return against steps and against ``seconds``, the wall-clock time of
        training so far (the evaluations themselves not counted)."""

        def __init__(self):
            super().__init__()
            self.points = []
            self.next = 0
            self.seconds_before = 0.0  # training time of earlier sessions of a resumed run
            self.eval_seconds = 0.0
            self.t0 = None

        def _on_training_start(self):
            self.t0 = time.perf_counter()
            self.eval_seconds = 0.0

        def seconds(self) -> float:
            return self.seconds_before + time.perf_counter() - self.t0 - self.eval_seconds

        def record(self, model, timesteps: int):
            """Evaluate ``model`` now and add the point (also the final point, after learning)."""
            seconds = self.seconds() if self.t0 is not None else self.seconds_before
            t = time.perf_counter()
            r = evaluate(config.env, _policy(model), episodes=episodes, seed=config.seed + 10_000, batched=True,
                         **config.env_kwargs)  # fmt: skip
            self.eval_seconds += time.perf_counter() - t
            self.points.append({"timesteps": int(timesteps), "seconds": round(seconds, 2), **r})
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


def time_to(points, success: float = 0.9) -> dict | None:
    """The first curve point at ``success`` or better: ``{"timesteps", "seconds"}``; ``None`` if none is."""
    for p in points:
        if p["success_rate"] >= success:
            return {"timesteps": p["timesteps"], "seconds": p.get("seconds")}
    return None


def _plot_curve(points, path, title):
    plot_curves({title: points}, path, title=title)


def plot_curves(curves: dict, path, success: float = 0.9, title: str | None = None):
    """Success rate and mean return against environment steps and against wall-clock seconds, one line per
    run (``{label: curve points}``), the ``success`` level dashed. Seconds are on a log scale when the runs'
    times differ by more than 30x (an off-policy run beside a batched one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4), sharey="row")
    for label, points in curves.items():
        t = [p["timesteps"] for p in points]
        s = [p.get("seconds", float("nan")) for p in points]
        for col, x in enumerate((t, s)):
            axes[0, col].plot(x, [100 * p["success_rate"] for p in points], marker=".", label=label)
            axes[1, col].plot(x, [p["mean_return"] for p in points], marker=".", label=label)
    for col, xlabel in enumerate(("environment steps", "wall-clock seconds of training")):
        axes[0, col].axhline(100 * success, ls="--", color="grey", lw=0.8)
        axes[0, col].set(ylabel="success rate (%)" if col == 0 else None, ylim=(-5, 105))
        axes[1, col].set(xlabel=xlabel, ylabel="mean return" if col == 0 else None)
    for ax in axes[:, 0]:
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
    ends = [p[-1].get("seconds") or 0 for p in curves.values() if p]
    if len(ends) > 1 and min(ends) > 0 and max(ends) / min(ends) > 30:
        for ax in axes[:, 1]:
            ax.set_xscale("log")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title or (next(iter(curves)) if len(curves) == 1 else "learning curves"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _read_json(path: Path, what: str):
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunError(f"{path} is not a readable {what} ({type(e).__name__}: {e})") from None


def _writable(out: Path):
    """``out`` must be a folder (or not exist yet) under a folder this user can write to."""
    if out.exists() and not out.is_dir():
        raise RunError(f"--out {out} is a file, not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise RunError(f"cannot write to {probe} (permission denied); choose another --out")


def _prepare_folder(out: Path, config: dict, force: bool):
    """Check the run folder before anything is written: empty or new; or, with ``force``, holding this same run
    (then it is cleared completely: no old checkpoint or log is mixed into the new run)."""
    _writable(out)
    if not out.exists() or not any(out.iterdir()):
        return
    old = out / "config.json"
    if not old.exists():
        raise RunError(f"{out} is not empty and holds no mr-gym run; choose another --out")
    prev = _read_json(old, "run config")
    if prev != config:
        diff = sorted(k for k in set(prev) | set(config) if prev.get(k) != config.get(k))
        raise RunError(
            f"{out} already holds a different run (differs in {', '.join(diff)}); choose another --out "
            "(--force only retrains the same run)"
        )
    if not force:
        raise RunError(
            f"{out} already holds this run; pass --force to train it again, or --resume {out} to continue it"
        )
    for child in out.iterdir():
        shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()


def compare(env_id, model, episodes, seed=0, env_kwargs=None) -> list[dict]:
    """The trained policy, the model-based baseline and a random policy on the same seeded episodes."""
    count("--episodes", episodes)
    rows = []
    for name, factory in (("trained", _policy(model)), ("model-based", baseline_for), ("random", RandomPolicy)):
        batched = name == "trained"  # a network takes a batch; the baselines steer one arm at a time
        r = evaluate(env_id, factory, episodes=episodes, seed=seed, batched=batched, **(env_kwargs or {}))
        rows.append({"policy": name, **r})
    return rows


class RunInterrupted(RunError):
    """Training was interrupted (Ctrl-C); the model and a consistent run folder were saved; ``resume`` continues it."""


def _state(out: Path) -> dict:
    path = out / STATE
    return _read_json(path, "run state") if path.exists() else {}


def _write_state(out: Path, **state):
    tmp = out / (STATE + ".tmp")
    tmp.write_text(json.dumps({**_state(out), **state}, indent=1))
    os.replace(tmp, out / STATE)


def _checkpoint_callback(out: Path, every: int, off_policy: bool):
    """Every ``every`` calls: ``checkpoints/model_STEPS_steps.zip``, the replay buffer (off-policy; the latest
    only, it is large) and ``state.json`` naming the checkpoint, each written whole before it is named."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoints(BaseCallback):
        def _on_step(self):
            if self.n_calls % every == 0:
                self.save()
            return True

        def save(self):
            folder = out / "checkpoints"
            folder.mkdir(exist_ok=True)
            steps = int(self.model.num_timesteps)
            if off_policy:
                self.model.save_replay_buffer(folder / "replay_buffer.tmp.pkl")
                os.replace(folder / "replay_buffer.tmp.pkl", folder / "replay_buffer.pkl")
            self.model.save(folder / "model.tmp.zip")
            os.replace(folder / "model.tmp.zip", folder / f"model_{steps}_steps.zip")
            _write_state(out, checkpoint=steps, replay_buffer_steps=steps if off_policy else None)

    return Checkpoints()


def _learn(model, config: RunConfig, out: Path, options: TrainOptions, curve, wall_before: float) -> float:
    """Learn up to ``config.timesteps`` in total; on Ctrl-C save the model (and replay buffer) and raise
    :class:`RunInterrupted`. Returns the wall time of all the run's training so far."""
    from stable_baselines3.common.callbacks import CallbackList

    algo = ALGORITHMS[config.algo]
    every = max(config.timesteps // options.curve_points, 1)
    ckpt = _checkpoint_callback(out, max(every // config.n_envs, 1), algo.off_policy)
    remaining = config.timesteps - model.num_timesteps
    _write_state(out, status="training")
    t0 = time.perf_counter()
    try:
        model.learn(remaining, callback=CallbackList([curve, ckpt]), progress_bar=options.progress,
                    reset_num_timesteps=model.num_timesteps == 0)  # fmt: skip
    except KeyboardInterrupt:
        wall = wall_before + time.perf_counter() - t0
        model.save(out / "model.zip")
        if algo.off_policy:
            model.save_replay_buffer(out / "replay_buffer.pkl")
        _write_state(out, status="interrupted", timesteps=int(model.num_timesteps), wall_seconds=wall,
                     train_seconds=curve.seconds())  # fmt: skip
        raise RunInterrupted(
            f"interrupted at {model.num_timesteps:,} of {config.timesteps:,} steps; the model is saved in "
            f"{out / 'model.zip'}; continue with: mr-gym train --resume {out}"
        ) from None
    return wall_before + time.perf_counter() - t0


def _finish(model, config: RunConfig, out: Path, options: TrainOptions, curve, wall: float) -> Path:
    if not curve.points or curve.points[-1]["timesteps"] != model.num_timesteps:
        curve.record(model, model.num_timesteps)  # the final point
    model.save(out / "model.zip")
    (out / "replay_buffer.pkl").unlink(missing_ok=True)  # an interrupted run's; the run is complete now
    _plot_curve(curve.points, out / "learning_curve.png", f"{config.algo.upper()} on {config.env}")
    rows = compare(config.env, model, options.eval_episodes, env_kwargs=config.env_kwargs)
    results = {"wall_seconds": wall, "train_seconds": curve.points[-1]["seconds"], "to_90": time_to(curve.points),
               "config": config.to_dict(), "evaluation": rows}  # fmt: skip
    (out / "results.json").write_text(json.dumps(results, indent=2))
    _write_state(out, status="complete", timesteps=int(model.num_timesteps), wall_seconds=wall)
    print(
        f"\n{config.algo.upper()} on {config.env}, {config.timesteps} steps, seed {config.seed}: {wall / 60:.1f} min\n"
    )
    print(table(rows))
    _gif(config.env, model, out / "policy.gif", config.env_kwargs)
    print(f"\nrun folder: {out} (model.zip, learning_curve.png, policy.gif, results.json, tb/)")
    return out


def _venv(config: RunConfig):
    try:
        return make_vec_env(config.env, config.n_envs, config.seed, config.env_kwargs)
    except (ValueError, TypeError) as e:  # an env argument the env itself refuses
        raise RunError(f"{config.env} with {config.env_kwargs}: {e}") from None


def train(config: RunConfig, out, options: TrainOptions | None = None) -> Path:
    """Train ``config`` into the run folder ``out``; everything is checked before anything is written.

    Ctrl-C saves the model (and an off-policy algorithm's replay buffer) and raises :class:`RunInterrupted`;
    :func:`resume` continues the run to its total steps.
    """
    import torch

    options = options or TrainOptions()
    out = Path(out)
    _prepare_folder(out, config.to_dict(), options.force)
    torch.set_num_threads(options.threads)  # small networks: one thread is fastest on few cores
    venv = _venv(config)
    model = ALGORITHMS[config.algo].build(venv, config.hyperparams, config.seed, str(out / "tb"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2))
    curve = _curve_callback(config, out, max(config.timesteps // options.curve_points, 1), options.curve_episodes)
    wall = _learn(model, config, out, options, curve, 0.0)
    return _finish(model, config, out, options, curve, wall)


def resume(run, options: TrainOptions | None = None) -> Path:
    """Continue an interrupted or crashed run to its total steps: from the model an interrupt saved, else from
    its last checkpoint, with the replay buffer for off-policy algorithms."""
    import torch

    options = options or TrainOptions()
    out = Path(run)
    if not (out / "config.json").exists():
        raise RunError(f"{out} holds no mr-gym run to resume (no config.json)")
    config = RunConfig.from_dict(_read_json(out / "config.json", "run config"))
    state = _state(out)
    if state.get("status") == "complete":
        raise RunError(f"{out} is complete ({state.get('timesteps')} steps); nothing to resume")
    algo = ALGORITHMS[config.algo]
    if state.get("status") == "interrupted" and (out / "model.zip").exists():
        model_path, buffer_path = out / "model.zip", out / "replay_buffer.pkl"
    elif state.get("checkpoint"):
        model_path = out / "checkpoints" / f"model_{state['checkpoint']}_steps.zip"
        buffer_path = out / "checkpoints" / "replay_buffer.pkl"
        if state.get("replay_buffer_steps") != state["checkpoint"]:
            buffer_path = None
    else:
        raise RunError(f"{out} has no checkpoint to resume from yet; train it again with --force")
    _writable(out)
    torch.set_num_threads(options.threads)
    venv = _venv(config)
    model = _load_model(algo, model_path, venv)
    if algo.off_policy and buffer_path is not None and buffer_path.exists():
        model.load_replay_buffer(buffer_path)
    print(f"resuming {out} at {model.num_timesteps:,} of {config.timesteps:,} steps")
    every = max(config.timesteps // options.curve_points, 1)
    curve = _curve_callback(config, out, every, options.curve_episodes)
    if (out / "curve.json").exists():
        curve.points = [p for p in _read_json(out / "curve.json", "curve") if p["timesteps"] <= model.num_timesteps]
        curve.next = (curve.points[-1]["timesteps"] + every) if curve.points else 0
    curve.seconds_before = float(state.get("train_seconds", curve.points[-1]["seconds"] if curve.points else 0.0))
    wall = _learn(model, config, out, options, curve, float(state.get("wall_seconds", 0.0)))
    return _finish(model, config, out, options, curve, wall)


def _load_model(algo, path: Path, env=None):
    try:
        return algo.load(path, env=env)
    except Exception as e:  # a truncated or foreign file: zipfile, pickle and torch all raise their own
        raise RunError(f"{path} is not a readable {algo.class_name} model ({type(e).__name__}: {e})") from None


def load_run(run, checkpoint: int | None = None):
    """A run folder's config and its trained model (or its checkpoint after ``checkpoint`` steps)."""
    run = Path(run)
    cfg_path = run / "config.json"
    path = run / "model.zip"
    if checkpoint is not None:
        path = run / "checkpoints" / f"model_{checkpoint}_steps.zip"
    if not cfg_path.exists() or (checkpoint is None and not path.exists()):
        raise RunError(f"{run} holds no trained run (config.json and model.zip)")
    if not path.exists():
        have = sorted(int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("model_*_steps.zip"))
        raise RunError(f"{run} has no checkpoint at {checkpoint} steps; it has {have}")
    config = RunConfig.from_dict(_read_json(cfg_path, "run config"))
    her = config.hyperparams.get("her")  # a HER model is loaded with its env (the replay buffer needs one)
    env = make_vec_env(config.env, 1, config.seed, config.env_kwargs) if her else None
    return config, _load_model(ALGORITHMS[config.algo], path, env)


def evaluate_run(run, episodes: int = 100, seed: int = 0, checkpoint: int | None = None) -> list[dict]:
    """A trained run folder's policy (or its checkpoint after ``checkpoint`` steps) beside the model-based
    baseline and a random policy (``episodes`` checked by :func:`compare`, before the model is loaded)."""
    count("--episodes", episodes)
    config, model = load_run(run, checkpoint)
    return compare(config.env, model, episodes, seed, config.env_kwargs)


def render_run(run, gif=None) -> Path:
    """A GIF of one seeded episode of a trained run's policy (default ``RUN/policy.gif``; folders are created)."""
    config, model = load_run(run)
    path = Path(gif or Path(run) / "policy.gif")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _gif(config.env, model, path, config.env_kwargs)
    except OSError as e:
        raise RunError(f"cannot write {path} ({e.strerror or e})") from None
    return path


def _gif(env_id, model, path, env_kwargs=None):
    from ..gifs import episode_frames, write_gif

    frames, dt = episode_frames(env_id, policy_factory=_policy(model), env_kwargs=env_kwargs)
    write_gif(frames, Path(path), dt, 240)
