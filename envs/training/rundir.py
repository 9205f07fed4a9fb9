"""A run folder's layout and state, checked before anything is written, and read back.

A run folder holds ``config.json`` (the :class:`~.config.RunConfig`), ``state.json`` (how far it got:
training, interrupted or complete, the last checkpoint), ``model.zip``, ``checkpoints/`` (models, and an
off-policy run's latest replay buffer), ``tb/`` (TensorBoard), ``curve.json`` and ``learning_curve.png``
(return and success rate against steps), ``results.json`` (the trained policy beside the model-based
baseline and a random policy over seeded episodes) and ``policy.gif``.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from .algorithms import ALGORITHMS, Algorithm
from .config import RunConfig
from .errors import RunError
from .vecenv import make_vec_env

__all__ = [
    "STATE",
    "check_writable",
    "checkpoint_path",
    "load_model",
    "load_run",
    "prepare_folder",
    "read_json",
    "read_state",
    "write_state",
]

#: the run folder's progress: {"status": "training" | "interrupted" | "complete", "timesteps", "checkpoint", ...}
STATE = "state.json"


def read_json(path: Path, what: str):
    """``path``'s JSON; an unreadable file is a :class:`RunError` naming ``what`` it should be."""
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunError(f"{path} is not a readable {what} ({type(e).__name__}: {e})") from None


def check_writable(out: Path):
    """``out`` must be a folder (or not exist yet) under a folder this user can write to."""
    if out.exists() and not out.is_dir():
        raise RunError(f"--out {out} is a file, not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise RunError(f"cannot write to {probe} (permission denied); choose another --out")


def prepare_folder(out: Path, config: dict, force: bool):
    """Check the run folder before anything is written: empty or new; or, with ``force``, holding this same run
    (then it is cleared completely: no old checkpoint or log is mixed into the new run)."""
    check_writable(out)
    if not out.exists() or not any(out.iterdir()):
        return
    old = out / "config.json"
    if not old.exists():
        raise RunError(f"{out} is not empty and holds no mr-gym run; choose another --out")
    prev = read_json(old, "run config")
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


def read_state(out: Path) -> dict:
    """The folder's ``state.json`` (empty before training starts)."""
    path = out / STATE
    return read_json(path, "run state") if path.exists() else {}


def write_state(out: Path, **state):
    """``state.json`` updated with ``state``, written whole before it replaces the old one."""
    tmp = out / (STATE + ".tmp")
    tmp.write_text(json.dumps({**read_state(out), **state}, indent=1))
    os.replace(tmp, out / STATE)


def checkpoint_path(run: Path, steps: int) -> Path:
    """The checkpoint saved after ``steps`` environment steps."""
    return Path(run) / "checkpoints" / f"model_{steps}_steps.zip"


def load_model(algo: Algorithm, path: Path, env=None):
    """A saved model; a truncated or foreign file is a :class:`RunError`."""
    try:
        return algo.load(path, env=env)
    except Exception as e:  # a truncated or foreign file: zipfile, pickle and torch all raise their own
        raise RunError(f"{path} is not a readable {algo.class_name} model ({type(e).__name__}: {e})") from None


def load_run(run, checkpoint: int | None = None):
    """A run folder's config and its trained model (or its checkpoint after ``checkpoint`` steps)."""
    run = Path(run)
    cfg_path = run / "config.json"
    path = run / "model.zip" if checkpoint is None else checkpoint_path(run, checkpoint)
    if not cfg_path.exists() or (checkpoint is None and not path.exists()):
        raise RunError(f"{run} holds no trained run (config.json and model.zip)")
    if not path.exists():
        have = sorted(int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("model_*_steps.zip"))
        raise RunError(f"{run} has no checkpoint at {checkpoint} steps; it has {have}")
    config = RunConfig.from_dict(read_json(cfg_path, "run config"))
    her = config.hyperparams.get("her")  # a HER model is loaded with its env (the replay buffer needs one)
    env = make_vec_env(config.env, 1, config.seed, config.env_kwargs) if her else None
    return config, load_model(ALGORITHMS[config.algo], path, env)
