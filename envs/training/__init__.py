"""Training stable-baselines3 agents on mr-gym's environments: the room behind ``mr-gym train / eval / render``.

One module a job, imported one way (each only from those above it in this list):

- :mod:`.errors` — :class:`RunError`, :class:`RunInterrupted`;
- :mod:`.limits` — the hyperparameters a run takes with their ranges, the limits of a run's counts and of
  its buffer's memory (:func:`~.limits.check_hyperparams`, :func:`~.limits.check_run_count`);
- :mod:`.hyperparams` — the tuned values of ``hyperparams.toml``, merged: the algorithm's defaults, the
  env's preset, the env's own values (:func:`load_hyperparams`, :func:`tuned_run`);
- :mod:`.algorithms` — the one registry of algorithms (:data:`ALGORITHMS`) and how each is built and loaded;
- :mod:`.average_reward` — :class:`~.average_reward.AverageRewardPPO`, PPO on the average reward with an entropy
  advantage (AR-EAPO's objective, for the swing-ups; ``mr-gym train --algo ar-eapo``);
- :mod:`.curriculum` — :class:`~.curriculum.TorqueCurriculum`, a run's torque limits started stronger than the
  env's and weakened as the policy succeeds (``mr-gym train --curriculum``), and the live physics it changes;
- :mod:`.config` — :class:`RunConfig` (what a run trains: env, algorithm, steps, seed, env arguments,
  hyperparameters, curriculum; it is the run folder's ``config.json``), :class:`TrainOptions` (how: evaluation
  sizes, threads, progress), env arguments and command-line pairs checked;
- :mod:`.vecenv` — the vector env a run trains on (:func:`make_vec_env`);
- :mod:`.rundir` — the run folder: its layout, ``state.json``, checks before writing (folders, files, JSON
  shapes, a model's spaces), :func:`load_run`;
- :mod:`.evaluation` — :func:`compare` (trained vs model-based vs random), :func:`evaluate_run`,
  :func:`render_run`;
- :mod:`.callbacks` — the learning curve (``curve.json``, :func:`time_to`), checkpoints and the torque
  curriculum's checks (``curriculum.json``);
- :mod:`.plots` — :func:`plot_curves`;
- :mod:`.commands` — :func:`train`, :func:`resume` (an interrupted or crashed run, to its total steps; either
  with ``check=True``: checked and built, nothing written), :func:`train_command`;
- :mod:`.zoo` — rl-zoo3 hyperparameter files from the same table.

The command line (:mod:`mr_gym.envs.cli`) only parses arguments into these types.
"""

from .algorithms import ALGORITHMS, Algorithm, LinearSchedule
from .callbacks import time_to
from .commands import resume, train, train_command
from .config import RunConfig, TrainOptions, check_env_kwargs, env_arguments, parse_pairs
from .errors import RunError, RunInterrupted
from .evaluation import compare, evaluate_run, render_run
from .hyperparams import load_hyperparams, tuned_env_kwargs, tuned_run
from .plots import plot_curves
from .rundir import load_run
from .vecenv import ENV_THREADS, make_vec_env, training_env_kwargs

__all__ = [
    "ALGORITHMS",
    "ENV_THREADS",
    "Algorithm",
    "LinearSchedule",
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
    "training_env_kwargs",
    "tuned_env_kwargs",
    "tuned_run",
]
