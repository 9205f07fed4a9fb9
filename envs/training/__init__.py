"""Training stable-baselines3 agents on mr-gym's environments: the room behind ``mr-gym train / eval / render``.

- :mod:`.config` — :class:`RunConfig` (what a run trains: env, algorithm, steps, seed, env arguments,
  hyperparameters; it is the run folder's ``config.json``), :class:`TrainOptions` (how: evaluation
  sizes, threads, progress), the tuned hyperparameters of ``hyperparams.toml``;
- :mod:`.algorithms` — the one registry of algorithms (:data:`ALGORITHMS`) and how each is built and loaded;
- :mod:`.run` — :func:`train`, :func:`resume` (an interrupted or crashed run, to its total steps),
  :func:`evaluate_run`, :func:`render_run`, the learning curve, checkpoints.

The command line (:mod:`mr_gym.envs.cli`) only parses arguments into these types.
"""

from .algorithms import ALGORITHMS, Algorithm
from .config import (
    RunConfig,
    RunError,
    TrainOptions,
    check_env_kwargs,
    env_arguments,
    load_hyperparams,
    parse_pairs,
    tuned_run,
)
from .run import (
    RunInterrupted,
    compare,
    evaluate_run,
    load_run,
    make_vec_env,
    plot_curves,
    render_run,
    resume,
    time_to,
    train,
    train_command,
)

__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "RunConfig",
    "RunError",
    "RunInterrupted",
    "TrainOptions",
    "check_env_kwargs",
    "compare",
    "env_arguments",
    "evaluate_run",
    "load_hyperparams",
    "load_run",
    "make_vec_env",
    "parse_pairs",
    "plot_curves",
    "render_run",
    "resume",
    "time_to",
    "train",
    "train_command",
    "tuned_run",
]
