"""``mr-gym train``: :func:`train` a run into its folder, :func:`resume` an interrupted one, and the command line
that reproduces a run (:func:`train_command`)."""

from __future__ import annotations

import json
import re
import shlex
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import gymnasium as gym

from ..baselines import table
from .algorithms import ALGORITHMS
from .callbacks import checkpoint_callback, curriculum_callback, curve_callback, time_to
from .config import RunConfig, TrainOptions
from .curriculum import TorqueCurriculum, resumed_checks
from .errors import RunError, RunInterrupted
from .evaluation import compare, evaluate_trained, policy_gif
from .hyperparams import load_hyperparams, tuned_curriculum
from .limits import UNSET, real_number
from .plots import plot_curves
from .rundir import (
    BEST,
    check_writable,
    checkpoint_path,
    load_model,
    load_run,
    prepare_folder,
    read_config,
    read_json,
    read_state,
    write_state,
)
from .vecenv import run_vec_env

__all__ = ["resume", "train", "train_command"]


def _toml_value(v, top: bool = True) -> str:
    """``v`` as the TOML value ``parse_pairs`` reads back (a string at the top: its bare text)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, dict):
        return "{" + ",".join(f"{k}={_toml_value(x, False)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ",".join(_toml_value(x, False) for x in v) + "]"
    if isinstance(v, str):
        return v if top else json.dumps(v)
    return json.dumps(v)


#: the characters of a plain shell word (a list such as ``[64,64]`` is one, as the printed commands have it)
_PLAIN = re.compile(r"[\w\[\],.+=:/@%-]*")


def _item(flag: str, key: str, value) -> str:
    """``FLAG KEY=VALUE``, quoted for the shell where it holds a space, a quote, a brace or another character the
    shell would change (a TOML table or string)."""
    item = f"{key}={_toml_value(value)}"
    return f"{flag} {item if _PLAIN.fullmatch(item) else shlex.quote(item)}"


def train_command(config: RunConfig | dict, out) -> str:
    """The ``mr-gym train`` line that reproduces a run's config (overrides of the tuned defaults as ``--hp``, the
    randomization as ``--randomize``)."""
    config = config.to_dict() if isinstance(config, RunConfig) else config
    parts = [f"mr-gym train --env {config['env']} --algo {config['algo']} --timesteps {config['timesteps']}",
             f"--seed {config['seed']} --out {out}"]  # fmt: skip
    if config.get("n_envs", 1) != 1:
        parts.append(f"--n-envs {config['n_envs']}")
    registered = json.loads(json.dumps(gym.spec(config["env"]).kwargs))  # tuples as lists, like config.json
    # an env argument equal to the registered default is left out
    env_kwargs = (config.get("env_kwargs") or {}).items()
    for k, v in env_kwargs:
        if k == "randomize" and isinstance(v, dict):
            parts += [_item("--randomize", field, x) for field, x in v.items()]
        elif registered.get(k) != v:
            parts.append(_item("--env-kwarg", k, v))
    defaults = load_hyperparams(config["env"], config["algo"])
    parts += [_item("--hp", k, v) for k, v in config["hyperparams"].items() if defaults.get(k) != v]
    # a table setting the run's config.json does not hold (written before it existed): what it was then
    parts += [_item("--hp", k, UNSET[k]) for k in defaults if k not in config["hyperparams"] and k in UNSET
              and defaults[k] != UNSET[k]]  # fmt: skip
    # the curriculum's fields that differ from the table's (filled in with the defaults; start always, if none)
    table = TorqueCurriculum.from_dict(tuned_curriculum(config["env"], config["algo"]))
    reference = table.to_dict() if table is not None else {**TorqueCurriculum().to_dict(), "start": None}
    own = RunConfig.with_later_fields(config)["curriculum"] or {}  # a field added since: as the run had it
    if table is not None and not own:
        parts.append(_item("--curriculum", "start", 1))  # the table's curriculum turned off
    parts += [_item("--curriculum", k, v) for k, v in own.items() if reference[k] != v]
    return " ".join(parts)


def _learn(model, config: RunConfig, out: Path, options: TrainOptions, curve, wall_before: float,
           checks: list | None = None) -> float:  # fmt: skip
    """Learn up to ``config.timesteps`` in total (with the config's torque curriculum, on from its ``checks`` if
    resumed); on Ctrl-C save the model (and replay buffer) and raise :class:`RunInterrupted`. Returns the wall time
    of all the run's training so far."""
    from stable_baselines3.common.callbacks import CallbackList

    algo = ALGORITHMS[config.algo]
    every = max(config.timesteps // options.curve_points, 1)
    callbacks = [curve, checkpoint_callback(out, max(every // config.n_envs, 1), algo.off_policy)]
    curriculum = TorqueCurriculum.from_dict(config.curriculum)
    if curriculum is not None:
        callbacks.append(curriculum_callback(config, out, curriculum, checks))
    remaining = config.timesteps - model.num_timesteps
    write_state(out, status="training")
    t0 = time.perf_counter()
    try:
        model.learn(remaining, callback=CallbackList(callbacks), progress_bar=options.progress,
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
    recorded = not curve.points or curve.points[-1]["timesteps"] != model.num_timesteps
    if recorded:
        curve.record(model, model.num_timesteps)  # the final point
    # the final model is the best only if its own point (not one of the last rollout, before its update) is
    final_is_best = recorded and curve.best is curve.points[-1]
    model.save(out / "model.zip")
    (out / "replay_buffer.pkl").unlink(missing_ok=True)  # an interrupted run's; the run is complete now
    title = f"{config.algo.upper()} on {config.env}"
    plot_curves({title: curve.points}, out / "learning_curve.png", title=title)
    rows = compare(config.env, model, options.eval_episodes, env_kwargs=config.env_kwargs)
    results = {"wall_seconds": wall, "train_seconds": curve.points[-1]["seconds"], "to_90": time_to(curve.points),
               "config": config.to_dict(), "evaluation": rows,
               "best": _best(config, out, options, curve.best, rows, final_is_best)}  # fmt: skip
    (out / "results.json").write_text(json.dumps(results, indent=2))
    write_state(out, status="complete", timesteps=int(model.num_timesteps), wall_seconds=wall)
    print(
        f"\n{config.algo.upper()} on {config.env}, {config.timesteps} steps, seed {config.seed}: {wall / 60:.1f} min\n"
    )
    print(table(rows))
    policy_gif(config.env, model, out / "policy.gif", config.env_kwargs)
    best = results["best"]
    if best is not None and not best["final"]:
        print(f"\nthe learning curve's best model (best_model.zip, {best['timesteps']:,} steps): "
              f"{best['evaluation']['success_rate']:.0%} success on the same episodes (mr-gym eval --run {out} --best)")  # fmt: skip
    print(f"\nrun folder: {out} (model.zip, best_model.zip, learning_curve.png, policy.gif, results.json, tb/)")
    return out


def _best(config: RunConfig, out: Path, options: TrainOptions, best: dict | None, rows, final: bool) -> dict | None:
    """``best_model.zip`` (the learning curve's ``best`` point) on the final evaluation's episodes: its steps,
    its point's success on the curve, whether it is the ``final`` model, and the row ``"trained"`` it has there
    (the final model's own, ``rows[0]``, if it is the final model)."""
    if best is None:
        return None
    row = rows[0]
    if not final:
        _, model = load_run(out, best=True)
        row = evaluate_trained(config.env, model, options.eval_episodes, env_kwargs=config.env_kwargs)
    return {"timesteps": best["timesteps"], "curve_success_rate": best["success_rate"], "final": final,
            "evaluation": row}  # fmt: skip


@contextmanager
def _warnings_held():
    """Warnings raised while a run is checked and built are shown only once it is built, so that a run refused
    is the one line of its :class:`RunError`."""
    with warnings.catch_warnings(record=True) as caught:
        yield
    for w in caught:
        warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def _write_config(out: Path, config: RunConfig):
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2))
    except OSError as e:
        raise RunError(f"--out {out} cannot be written ({e.strerror or e}); choose another") from None


def train(config: RunConfig, out, options: TrainOptions | None = None, *, check: bool = False) -> Path:
    """Train ``config`` into the run folder ``out``; everything is checked, and the env and model built, before
    anything is written. ``check``: stop there (``mr-gym train --check``), having written nothing.

    Ctrl-C saves the model (and an off-policy algorithm's replay buffer) and raises :class:`RunInterrupted`;
    :func:`resume` continues the run to its total steps.
    """
    import torch

    options = options or TrainOptions()
    out = Path(out)
    with _warnings_held():
        prepare_folder(out, config.to_dict(), options.force)
        torch.set_num_threads(options.threads)  # small networks: one thread is fastest on few cores
        venv = run_vec_env(config)
        model = ALGORITHMS[config.algo].build(venv, config.hyperparams, config.seed, str(out / "tb"))
    if check:
        venv.close()
        return out
    _write_config(out, config)
    curve = curve_callback(config, out, max(config.timesteps // options.curve_points, 1), options.curve_episodes)
    wall = _learn(model, config, out, options, curve, 0.0)
    return _finish(model, config, out, options, curve, wall)


def _curve_points(path: Path, upto: int) -> list[dict]:
    """A run's ``curve.json`` points up to ``upto`` steps; each must hold its steps and seconds."""
    points = read_json(path, "learning curve", shape=list)
    for p in points:
        if not (isinstance(p, dict) and all(real_number(p.get(k)) for k in ("timesteps", "seconds"))):
            raise RunError(f"{path} is not a learning curve: a point {p!r} lacks numeric timesteps and seconds")
    return [p for p in points if p["timesteps"] <= upto]


def _resumed_best(out: Path, upto: int) -> dict | None:
    """The best curve point a resumed run goes on from: ``best.json``'s if it is at or before the model it loads
    (``upto`` steps) and its model is there; else none, and a later ``best_model.zip`` (of training that the
    resume repeats) is removed, as is a damaged ``best.json`` (the run goes on; the next point is the best)."""
    path = out / BEST
    try:
        best = read_json(path, "best curve point") if path.exists() else None
    except RunError:
        best = None
    ok = best is not None and all(real_number(best.get(k)) for k in ("timesteps", "success_rate", "mean_return"))
    if ok and best["timesteps"] <= upto and (out / "best_model.zip").is_file():
        return best
    path.unlink(missing_ok=True)
    (out / "best_model.zip").unlink(missing_ok=True)
    return None


def resume(run, options: TrainOptions | None = None, *, check: bool = False) -> Path:
    """Continue an interrupted or crashed run to its total steps: from the model an interrupt saved, else from
    its last checkpoint, with the replay buffer for off-policy algorithms. ``check``: stop once the model is
    loaded, having written nothing."""
    import torch

    options = options or TrainOptions()
    out = Path(run)
    check_writable(out, "--resume")
    if not (out / "config.json").is_file():
        raise RunError(f"{out} holds no mr-gym run to resume (no config.json)")
    config = read_config(out / "config.json")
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
    if not model_path.is_file():
        raise RunError(f"{out}'s state.json names {model_path}, which is missing; train it again with --force")
    with _warnings_held():
        torch.set_num_threads(options.threads)
        venv = run_vec_env(config)
        model = load_model(algo, model_path, config, venv)
        if algo.off_policy and buffer_path is not None and buffer_path.exists():
            model.load_replay_buffer(buffer_path)
        every = max(config.timesteps // options.curve_points, 1)
        points = _curve_points(out / "curve.json", model.num_timesteps) if (out / "curve.json").exists() else []
        checks = out / "curriculum.json"
        checks = (resumed_checks(read_json(checks, "curriculum", shape=list), model.num_timesteps)
                  if checks.exists() else [])  # fmt: skip
    if check:
        venv.close()
        return out
    print(f"resuming {out} at {model.num_timesteps:,} of {config.timesteps:,} steps")
    curve = curve_callback(config, out, every, options.curve_episodes)
    curve.points = points
    curve.next = (points[-1]["timesteps"] + every) if points else 0
    curve.seconds_before = float(state.get("train_seconds", points[-1]["seconds"] if points else 0.0))
    curve.best = _resumed_best(out, model.num_timesteps)
    wall = _learn(model, config, out, options, curve, float(state.get("wall_seconds", 0.0)), checks)
    return _finish(model, config, out, options, curve, wall)
