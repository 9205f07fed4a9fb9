"""A trained policy on seeded episodes beside the model-based baseline and a random policy, and as a GIF."""

from __future__ import annotations

from pathlib import Path

from ..baselines import RandomPolicy, baseline_for, evaluate
from .errors import RunError
from .limits import check_run_count
from .rundir import check_file, load_run

__all__ = ["compare", "deterministic_policy", "evaluate_run", "evaluate_trained", "policy_gif", "render_run"]


def deterministic_policy(model):
    """A policy factory (``env -> obs -> action``, as :func:`~mr_gym.envs.baselines.evaluate` takes) of the
    model's deterministic action."""
    return lambda env: lambda obs: model.predict(obs, deterministic=True)[0]


def evaluate_trained(env_id, model, episodes, seed=0, env_kwargs=None) -> dict:
    """The model's deterministic policy on seeded episodes, all at once (a network takes a batch): the row
    ``"trained"`` of :func:`compare`."""
    r = evaluate(env_id, deterministic_policy(model), episodes=episodes, seed=seed, batched=True, **(env_kwargs or {}))
    return {"policy": "trained", **r}


def compare(env_id, model, episodes, seed=0, env_kwargs=None) -> list[dict]:
    """The trained policy, the model-based baseline and a random policy on the same seeded episodes."""
    check_run_count("--episodes", episodes)
    rows = [evaluate_trained(env_id, model, episodes, seed, env_kwargs)]
    for name, factory in (("model-based", baseline_for), ("random", RandomPolicy)):  # one arm at a time
        r = evaluate(env_id, factory, episodes=episodes, seed=seed, **(env_kwargs or {}))
        rows.append({"policy": name, **r})
    return rows


def evaluate_run(
    run, episodes: int = 100, seed: int = 0, checkpoint: int | None = None, best: bool = False
) -> list[dict]:
    """A trained run folder's policy (or its checkpoint after ``checkpoint`` steps, or with ``best`` its learning
    curve's best model) beside the model-based baseline and a random policy (``episodes`` checked by
    :func:`compare`, before the model is loaded)."""
    check_run_count("--episodes", episodes)
    config, model = load_run(run, checkpoint, best)
    return compare(config.env, model, episodes, seed, config.env_kwargs)


def policy_gif(env_id, model, path, env_kwargs=None):
    """A GIF of one seeded episode of ``model``'s deterministic policy at ``path``."""
    from ..gifs import episode_frames, write_gif

    frames, dt = episode_frames(env_id, policy_factory=deterministic_policy(model), env_kwargs=env_kwargs)
    write_gif(frames, Path(path), dt, 240)


def render_run(run, gif=None, best: bool = False) -> Path:
    """A GIF of one seeded episode of a trained run's policy, or with ``best`` of its learning curve's best model
    (default ``RUN/policy.gif``, ``RUN/best_policy.gif``; folders are created; the path is checked before the
    model is loaded)."""
    path = Path(gif or Path(run) / ("best_policy.gif" if best else "policy.gif"))
    check_file(path, "--gif")
    config, model = load_run(run, best=best)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        policy_gif(config.env, model, path, config.env_kwargs)
    except OSError as e:
        raise RunError(f"cannot write {path} ({e.strerror or e})") from None
    return path
