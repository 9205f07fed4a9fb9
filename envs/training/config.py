"""What a training run is (:class:`RunConfig`, its ``config.json``) and how it runs (:class:`TrainOptions`); the
env arguments and ``key=value`` items of the command line, checked."""

from __future__ import annotations

import inspect
import json
import math
import types
import typing
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym

from .. import ALL_IDS
from .algorithms import ALGORITHMS
from .errors import RunError, count
from .hyperparams import load_hyperparams, toml_loads, tuned_run

__all__ = ["RunConfig", "TrainOptions", "check_env_kwargs", "env_arguments", "parse_pairs"]


def parse_pairs(items, flag: str) -> dict:
    """``key=value`` command-line items with TOML values (``3e-4``, ``true``, ``[64,64]``, ``"future"``; a bare
    word is a string)."""
    out = {}
    for item in items:
        if "=" not in item:
            raise RunError(f"{flag} takes key=value, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = toml_loads(f"x = {v}")["x"]
        except ValueError:  # a bare word is a string: --hp goal_selection_strategy=future
            out[k.strip()] = v
    return out


def env_arguments(env_id: str) -> dict:
    """The keyword arguments an env id's class takes, each with its declared type (``None``: any value)."""
    entry = gym.spec(env_id).entry_point
    module, _, name = entry.partition(":")
    env_cls = getattr(__import__(module, fromlist=[name]), name)
    out = {"render_mode": str | None}
    task = env_cls.task_class
    for klass in [task.physics_class, *reversed(task.__mro__)]:  # the task passes its physics' arguments on
        if "__init__" not in vars(klass) or klass is object:
            continue
        hints = typing.get_type_hints(klass.__init__)
        for p in inspect.signature(klass.__init__).parameters.values():
            if p.name not in ("self", "num") and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                out[p.name] = hints.get(p.name)
    return out


def _accepts(hint) -> set:
    """The plain types a type hint allows (``float | None`` -> {float, NoneType})."""
    if hint is None:
        return set()
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return {t for h in typing.get_args(hint) for t in _accepts(h)}
    return {hint}


def check_env_kwargs(env_id: str, kwargs: dict) -> dict:
    """Env arguments checked against the env's signature and declared types (a bool is ``true``/``false`` in any
    case); returns them with such bools converted. An unknown name or a value of the wrong type is a
    :class:`RunError` that lists what is valid."""
    args = env_arguments(env_id)
    out = {}
    for key, value in kwargs.items():
        if key not in args:
            raise RunError(f"{env_id} takes no argument {key!r}; its arguments are {', '.join(sorted(args))}")
        allowed = _accepts(args[key])
        if bool in allowed and isinstance(value, str) and value.lower() in ("true", "false"):
            value = value.lower() == "true"
        if value is None and type(None) in allowed:
            pass
        elif bool in allowed and not isinstance(value, bool):
            raise RunError(f"--env-kwarg {key} takes true or false; got {value!r}")
        elif float in allowed and not (isinstance(value, (int, float)) and not isinstance(value, bool)):
            raise RunError(f"--env-kwarg {key} takes a number; got {value!r}")
        elif float in allowed and not math.isfinite(value):
            raise RunError(f"--env-kwarg {key} must be finite; got {value!r}")
        elif int in allowed and float not in allowed and not (isinstance(value, int) and not isinstance(value, bool)):
            raise RunError(f"--env-kwarg {key} takes a whole number; got {value!r}")
        elif str in allowed and not isinstance(value, str):
            raise RunError(f"--env-kwarg {key} takes a string; got {value!r}")
        out[key] = value
    return out


@dataclass(frozen=True)
class RunConfig:
    """What one training run trains; saved as the run folder's ``config.json``, from which it is rebuilt.

    ``hyperparams`` are complete (the tuned defaults with any overrides merged in: :meth:`tuned`).
    """

    env: str
    algo: str
    timesteps: int = 50_000
    seed: int = 0
    n_envs: int = 1
    env_kwargs: dict = field(default_factory=dict)
    hyperparams: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.env not in ALL_IDS:
            raise RunError(f"unknown env {self.env!r}; choose one of {', '.join(ALL_IDS)}")
        if self.algo not in ALGORITHMS:
            raise RunError(f"unknown algorithm {self.algo!r}; choose one of {', '.join(ALGORITHMS)}")
        count("--timesteps", self.timesteps)
        count("--n-envs", self.n_envs)
        count("--seed", self.seed, least=0)
        object.__setattr__(self, "env_kwargs", check_env_kwargs(self.env, dict(self.env_kwargs)))

    @classmethod
    def tuned(cls, env: str, algo: str, *, overrides: dict | None = None, **fields) -> RunConfig:
        """A config with the tuned hyperparameters of ``env`` and ``algo``, and ``overrides`` of them; ``n_envs``
        and ``timesteps`` left out (or ``None``) are the tuned ones."""
        cls(env=env, algo=algo)  # the env and algorithm checked before the hyperparameter table is read
        for key, value in tuned_run(env, algo).items():
            if fields.get(key) is None:
                fields[key] = value
        return cls(env=env, algo=algo, hyperparams=load_hyperparams(env, algo, overrides), **fields)

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))  # tuples as lists, as config.json holds them

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        return cls(
            **{k: d[k] for k in ("env", "algo", "timesteps", "seed", "n_envs", "env_kwargs", "hyperparams") if k in d}
        )

    @classmethod
    def load(cls, path: Path) -> RunConfig:
        return cls.from_dict(json.loads(Path(path).read_text()))


@dataclass(frozen=True)
class TrainOptions:
    """How a run is carried out (not part of what it trains): evaluation sizes, torch threads, progress bar,
    and ``force`` (retrain a folder that holds this same run)."""

    eval_episodes: int = 100
    curve_points: int = 20
    curve_episodes: int = 100
    threads: int = 1
    progress: bool = True
    force: bool = False

    def __post_init__(self):
        for name in ("eval_episodes", "curve_points", "curve_episodes", "threads"):
            count("--" + name.replace("_", "-"), getattr(self, name))
