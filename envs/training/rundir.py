"""A run folder's layout and state, checked before anything is written, and read back.

A run folder holds ``config.json`` (the :class:`~.config.RunConfig`), ``state.json`` (how far it got:
training, interrupted or complete, the last checkpoint), ``model.zip``, ``checkpoints/`` (models, and an
off-policy run's latest replay buffer), ``tb/`` (TensorBoard), ``curve.json`` and ``learning_curve.png``
(return and success rate against steps), ``best_model.zip`` and ``best.json`` (the model of the curve's best
point, and the point), ``results.json`` (the trained policy beside the model-based
baseline and a random policy over seeded episodes) and ``policy.gif``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from .algorithms import ALGORITHMS, Algorithm
from .config import RunConfig
from .errors import RunError
from .vecenv import run_vec_env

__all__ = [
    "BEST",
    "STATE",
    "check_file",
    "check_spaces",
    "check_writable",
    "checkpoint_path",
    "load_model",
    "load_run",
    "prepare_folder",
    "read_config",
    "read_json",
    "read_state",
    "write_state",
    "write_whole",
]

#: the run folder's progress: {"status": "training" | "interrupted" | "complete", "timesteps", "checkpoint", ...}
STATE = "state.json"
#: the learning curve's best point so far, whose model is ``best_model.zip``
BEST = "best.json"


def read_json(path: Path, what: str, shape: type = dict):
    """``path``'s JSON, which must be a ``shape`` (an object, or a list); an unreadable file or another shape is
    a :class:`RunError` naming ``what`` it should be."""
    try:
        value = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, RecursionError, json.JSONDecodeError) as e:
        raise RunError(f"{path} is not a readable {what} ({type(e).__name__}: {e})") from None
    if not isinstance(value, shape):
        kind = {dict: "object", list: "list"}[shape]
        raise RunError(f"{path} is not a {what}: it holds a JSON {type(value).__name__}, not an {kind}")
    return value


def read_config(path: Path) -> RunConfig:
    """The :class:`~.config.RunConfig` a ``config.json`` holds; a wrong shape or value is a :class:`RunError`
    naming the file."""
    try:
        return RunConfig.from_dict(read_json(path, "run config"))
    except RunError as e:
        raise RunError(str(e) if str(path) in str(e) else f"{path}: {e}") from None


def check_writable(out: Path, flag: str = "--out"):
    """``out`` must be a folder, or not exist yet, and be creatable: no symlink on the way that leads nowhere
    (dangling, or a loop), no file where a folder should be, and a folder in which this user can really create
    one (tried with a temporary folder, removed at once: it catches /proc, /sys and read-only file systems)."""
    out = Path(out)
    try:
        probe = out
        while not probe.exists():
            if probe.is_symlink():
                raise RunError(f"{flag} {out}: {probe} is a symlink that leads nowhere (dangling, or a loop)")
            probe = probe.parent
        if not probe.is_dir():
            raise RunError(f"{flag} {out}: {probe} is a file, not a folder")
        os.rmdir(tempfile.mkdtemp(prefix=".mr-gym-check-", dir=probe))
    except RunError:
        raise
    except (OSError, ValueError) as e:  # ValueError: a NUL in the path
        raise RunError(
            f"{flag} {out} cannot be written ({getattr(e, 'strerror', None) or e}); choose another"
        ) from None


def check_file(path: Path, flag: str):
    """``path`` must be a file this user can write: not a folder, in a folder :func:`check_writable` accepts."""
    path = Path(path)
    check_writable(path.parent, flag)
    if path.is_dir() or (path.is_symlink() and not path.exists()):
        raise RunError(f"{flag} {path} is a folder or a symlink that leads nowhere; name a file")


def prepare_folder(out: Path, config: dict, force: bool):
    """Check the run folder before anything is written: empty or new; or, with ``force``, holding this same run
    (then it is cleared completely: no old checkpoint or log is mixed into the new run)."""
    check_writable(out)
    try:
        children = list(out.iterdir()) if out.exists() else []
    except OSError as e:
        raise RunError(f"--out {out} cannot be read ({e.strerror or e}); choose another") from None
    if not children:
        return
    old = out / "config.json"
    if not old.exists():
        raise RunError(f"{out} is not empty and holds no mr-gym run; choose another --out")
    prev = RunConfig.with_later_fields(read_json(old, "run config"))
    if prev != config:
        diff = sorted(str(k) for k in set(prev) | set(config) if prev.get(k) != config.get(k))
        raise RunError(
            f"{out} already holds a different run (differs in {', '.join(diff)}); choose another --out "
            "(--force only retrains the same run)"
        )
    if not force:
        raise RunError(
            f"{out} already holds this run; pass --force to train it again, or --resume {out} to continue it"
        )
    for child in children:
        shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()


#: what ``state.json`` may hold: each field's type
_STATE_FIELDS = {"status": str, "timesteps": int, "checkpoint": int, "replay_buffer_steps": int,
                 "wall_seconds": float, "train_seconds": float}  # fmt: skip


def read_state(out: Path) -> dict:
    """The folder's ``state.json`` (empty before training starts)."""
    path = out / STATE
    state = read_json(path, "run state") if path.exists() else {}
    for key, value in state.items():
        if value is None and key != "status":  # a count not reached yet (an on-policy run's replay buffer: never)
            continue
        kind = _STATE_FIELDS.get(key)
        ok = kind is not None and isinstance(value, (int, float) if kind is float else kind)
        if not ok or isinstance(value, bool) or (kind is not str and not 0 <= value < 1e300):
            raise RunError(f"{path} is not a run state: {key} = {value!r}")
    return state


def write_whole(save, path: Path):
    """``save(tmp)`` writes the file beside ``path`` (``NAME.tmp.SUFFIX``), which then replaces ``path``: a
    reader, or a run cut off mid-write, never finds it half written."""
    path = Path(path)
    tmp = path.with_name(f"{path.stem}.tmp{path.suffix}")
    save(tmp)
    os.replace(tmp, path)


def write_json(path: Path, data):
    """``data`` as JSON at ``path``, written whole (:func:`write_whole`)."""
    write_whole(lambda tmp: tmp.write_text(json.dumps(data, indent=1)), path)


def write_state(out: Path, **state):
    """``state.json`` updated with ``state``, written whole before it replaces the old one."""
    write_json(out / STATE, {**read_state(out), **state})


def checkpoint_path(run: Path, steps: int) -> Path:
    """The checkpoint saved after ``steps`` environment steps."""
    return Path(run) / "checkpoints" / f"model_{steps}_steps.zip"


def load_model(algo: Algorithm, path: Path, config: RunConfig, venv, attach: bool = True):
    """A saved model, its spaces checked against ``venv`` (the config's env: :func:`check_spaces`) before it is
    loaded, and loaded onto ``venv`` if ``attach``; a truncated or foreign file is a :class:`RunError`."""
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data = load_from_zip_file(path, device="cpu")[0]
        spaces = {what: data[f"{what}_space"] for what in ("observation", "action")}
    except Exception as e:  # a truncated or foreign file: zipfile, pickle and torch all raise their own
        raise RunError(f"{path} is not a readable {algo.class_name} model ({type(e).__name__}: {e})") from None
    check_spaces(spaces, venv, config, path)
    try:
        return algo.load(path, env=venv if attach else None)
    except Exception as e:  # as above
        raise RunError(f"{path} is not a readable {algo.class_name} model ({type(e).__name__}: {e})") from None


def _checkpoints(run: Path) -> list[int]:
    """The steps of the checkpoints a run folder holds."""
    names = (p.stem.split("_") for p in (run / "checkpoints").glob("model_*_steps.zip"))
    return sorted(int(n[1]) for n in names if len(n) == 3 and n[1].isdigit())


def _shape(space) -> str:
    """A Gymnasium space's type and shape, or a ``Dict`` space's parts', as text to compare and to show."""
    parts = getattr(space, "spaces", None)
    if isinstance(parts, dict):
        return "Dict(" + ", ".join(f"{k}: {_shape(v)}" for k, v in parts.items()) + ")"
    return f"{type(space).__name__}{tuple(getattr(space, 'shape', None) or ())}"


def check_spaces(spaces: dict, venv, config: RunConfig, path: Path):
    """A model's ``{"observation": space, "action": space}`` must have the shapes of its config's env
    (``venv``); else a :class:`RunError` that names both (a model of another env, or a ``config.json`` edited
    since)."""
    for what in ("observation", "action"):
        mine, env = _shape(spaces[what]), _shape(getattr(venv, f"{what}_space"))
        if mine != env:
            raise RunError(
                f"{path} takes {what}s {mine}, but its config's env {config.env} with {config.env_kwargs} gives "
                f"{env}: the model was trained on another env or the config was changed"
            )


def load_run(run, checkpoint: int | None = None, best: bool = False):
    """A run folder's config and its trained model (or its checkpoint after ``checkpoint`` steps, or with
    ``best`` the model of its learning curve's best point), its spaces checked against the config's env
    (:func:`check_spaces`)."""
    run = Path(run)
    cfg_path = run / "config.json"
    if best and checkpoint is not None:
        raise RunError("--best and --checkpoint name two models; give one")
    path = run / "model.zip"
    if best:
        path = run / "best_model.zip"
    elif checkpoint is not None:
        path = checkpoint_path(run, checkpoint)
    try:
        if not cfg_path.is_file() or (checkpoint is None and not best and not path.is_file()):
            raise RunError(f"{run} holds no trained run (config.json and model.zip)")
        if best and not path.is_file():
            raise RunError(f"{run} has no best model yet (best_model.zip: written at the learning curve's first point)")
        if not path.is_file():
            raise RunError(f"{run} has no checkpoint at {checkpoint} steps; it has {_checkpoints(run)}")
    except RunError:
        raise
    except (OSError, ValueError) as e:  # ValueError: a NUL in the path
        raise RunError(f"--run {run} cannot be read ({getattr(e, 'strerror', None) or e})") from None
    config = read_config(cfg_path)
    venv = run_vec_env(config, n_envs=1)
    her = config.hyperparams.get("her")  # a HER model is loaded with its env (the replay buffer needs one)
    return config, load_model(ALGORITHMS[config.algo], path, config, venv, attach=bool(her))
