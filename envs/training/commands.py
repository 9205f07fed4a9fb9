"""``mr-gym train``: :func:`train` a run into its folder, :func:`resume` an interrupted one, and the command line
that reproduces a run (:func:`train_command`)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym

from ..baselines import table
from .algorithms import ALGORITHMS
from .callbacks import checkpoint_callback, curve_callback, time_to
from .config import RunConfig, TrainOptions
from .errors import RunError, RunInterrupted
from .evaluation import compare, policy_gif
from .hyperparams import load_hyperparams
from .plots import plot_curves
from .rundir import check_writable, checkpoint_path, load_model, prepare_folder, read_json, read_state, write_state
from .vecenv import run_vec_env

__all__ = ["resume", "train", "train_command"]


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


def _learn(model, config: RunConfig, out: Path, options: TrainOptions, curve, wall_before: float) -> float:
    """Learn up to ``config.timesteps`` in total; on Ctrl-C save the model (and replay buffer) and raise
    :class:`RunInterrupted`. Returns the wall time of all the run's training so far."""
    from stable_baselines3.common.callbacks import CallbackList

    algo = ALGORITHMS[config.algo]
    every = max(config.timesteps // options.curve_points, 1)
    ckpt = checkpoint_callback(out, max(every // config.n_envs, 1), algo.off_policy)
    remaining = config.timesteps - model.num_timesteps
    write_state(out, status="training")
    t0 = time.perf_counter()
    try:
        model.learn(remaining, callback=CallbackList([curve, ckpt]), progress_bar=options.progress,
                    reset_num_timesteps=model.num_timesteps == 0)  # fmt: skip
    except KeyboardInterrupt:
        wall = wall_before + time.perf_counter() - t0
        model.save(out / "model.zip")
        if algo.off_policy:
            model.save_replay_buffer(out / "replay_buffer.pkl")
        write_state(out, status="interrupted", timesteps=int(model.num_timesteps), wall_seconds=wall,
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
    title = f"{config.algo.upper()} on {config.env}"
    plot_curves({title: curve.points}, out / "learning_curve.png", title=title)
    rows = compare(config.env, model, options.eval_episodes, env_kwargs=config.env_kwargs)
    results = {"wall_seconds": wall, "train_seconds": curve.points[-1]["seconds"], "to_90": time_to(curve.points),
               "config": config.to_dict(), "evaluation": rows}  # fmt: skip
    (out / "results.json").write_text(json.dumps(results, indent=2))
    write_state(out, status="complete", timesteps=int(model.num_timesteps), wall_seconds=wall)
    print(
        f"\n{config.algo.upper()} on {config.env}, {config.timesteps} steps, seed {config.seed}: {wall / 60:.1f} min\n"
    )
    print(table(rows))
    policy_gif(config.env, model, out / "policy.gif", config.env_kwargs)
    print(f"\nrun folder: {out} (model.zip, learning_curve.png, policy.gif, results.json, tb/)")
    return out


def train(config: RunConfig, out, options: TrainOptions | None = None) -> Path:
    """Train ``config`` into the run folder ``out``; everything is checked before anything is written.

    Ctrl-C saves the model (and an off-policy algorithm's replay buffer) and raises :class:`RunInterrupted`;
    :func:`resume` continues the run to its total steps.
    """
    import torch

    options = options or TrainOptions()
    out = Path(out)
    prepare_folder(out, config.to_dict(), options.force)
    torch.set_num_threads(options.threads)  # small networks: one thread is fastest on few cores
    venv = run_vec_env(config)
    model = ALGORITHMS[config.algo].build(venv, config.hyperparams, config.seed, str(out / "tb"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2))
    curve = curve_callback(config, out, max(config.timesteps // options.curve_points, 1), options.curve_episodes)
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
    config = RunConfig.from_dict(read_json(out / "config.json", "run config"))
    state = read_state(out)
    if state.get("status") == "complete":
        raise RunError(f"{out} is complete ({state.get('timesteps')} steps); nothing to resume")
    algo = ALGORITHMS[config.algo]
    if state.get("status") == "interrupted" and (out / "model.zip").exists():
        model_path, buffer_path = out / "model.zip", out / "replay_buffer.pkl"
    elif state.get("checkpoint"):
        model_path = checkpoint_path(out, state["checkpoint"])
        buffer_path = out / "checkpoints" / "replay_buffer.pkl"
        if state.get("replay_buffer_steps") != state["checkpoint"]:
            buffer_path = None
    else:
        raise RunError(f"{out} has no checkpoint to resume from yet; train it again with --force")
    check_writable(out)
    torch.set_num_threads(options.threads)
    venv = run_vec_env(config)
    model = load_model(algo, model_path, venv)
    if algo.off_policy and buffer_path is not None and buffer_path.exists():
        model.load_replay_buffer(buffer_path)
    print(f"resuming {out} at {model.num_timesteps:,} of {config.timesteps:,} steps")
    every = max(config.timesteps // options.curve_points, 1)
    curve = curve_callback(config, out, every, options.curve_episodes)
    if (out / "curve.json").exists():
        curve.points = [p for p in read_json(out / "curve.json", "curve") if p["timesteps"] <= model.num_timesteps]
        curve.next = (curve.points[-1]["timesteps"] + every) if curve.points else 0
    curve.seconds_before = float(state.get("train_seconds", curve.points[-1]["seconds"] if curve.points else 0.0))
    wall = _learn(model, config, out, options, curve, float(state.get("wall_seconds", 0.0)))
    return _finish(model, config, out, options, curve, wall)
