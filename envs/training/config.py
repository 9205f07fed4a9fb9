"""What a training run is (:class:`RunConfig`, its ``config.json``) and how it runs (:class:`TrainOptions`); the
env arguments and ``key=value`` items of the command line, checked."""

from __future__ import annotations

import datetime
import inspect
import json
import math
import types
import typing
from dataclasses import asdict, dataclass, field
from dataclasses import fields as dataclass_fields

import gymnasium as gym

from .. import ALL_IDS
from ..randomization import Randomization
from .algorithms import ALGORITHMS
from .curriculum import TorqueCurriculum
from .errors import RunError
from .hyperparams import load_hyperparams, toml_loads, tuned_curriculum, tuned_env_kwargs, tuned_run
from .limits import check_hyperparams, check_run_count, check_together

__all__ = ["RunConfig", "TrainOptions", "check_env_kwargs", "env_arguments", "parse_pairs"]


def parse_pairs(items, flag: str) -> dict:
    """``key=value`` command-line items with TOML values (``3e-4``, ``true``, ``[64,64]``, ``{tip_link="tool"}``,
    ``"future"``; a bare word is a string). TOML dates and times are refused: no argument takes one."""
    out = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise RunError(f"{flag} takes key=value, got {item!r}")
        try:
            value = toml_loads(f"x = {text}")["x"]
        except (ValueError, RecursionError):  # a bare word is a string: --hp goal_selection_strategy=future
            value = text
        if _has_date(value):
            raise RunError(f"{flag} {key.strip()} takes no TOML date or time; got {text!r}")
        out[key.strip()] = value
    return out


def _has_date(value) -> bool:
    """Whether a TOML value is or holds a date, time or date-time."""
    if isinstance(value, dict):
        return any(_has_date(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_date(v) for v in value)
    return isinstance(value, (datetime.date, datetime.time))


def _env_class(env_id: str):
    """The class an env id's entry point names."""
    module, _, name = gym.spec(env_id).entry_point.partition(":")
    return getattr(__import__(module, fromlist=[name]), name)


def env_arguments(env_id: str) -> dict:
    """The keyword arguments an env id's class takes, each with its declared type (``None``: any value)."""
    env_cls = _env_class(env_id)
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
    case; ``render_mode`` one of the env's modes); returns them with such bools converted. An unknown name or a
    value of the wrong type is a :class:`RunError` that lists what is valid; an argument with no declared type
    is the env's to check (:func:`~.vecenv.run_vec_env`)."""
    if not isinstance(kwargs, dict):
        raise RunError(f"env arguments must be a table of name = value; got {kwargs!r}")
    args = env_arguments(env_id)
    out = {}
    for key, value in kwargs.items():
        if key not in args:
            raise RunError(f"{env_id} takes no argument {key!r}; its arguments are {', '.join(sorted(args))}")
        out[key] = _env_value(env_id, key, value, _accepts(args[key]))
    return out


#: how the command line's error names a plain type an env argument takes
_TYPE_WORDS = {bool: "true or false", float: "a number", int: "a whole number", str: "a string"}


def _randomization(value):
    """``randomize``'s value checked (:meth:`Randomization.from_value`) and kept as plain data (config.json)."""
    try:
        r = Randomization.from_value(value)
    except ValueError as e:
        raise RunError(str(e)) from None
    return r.to_dict() if isinstance(value, Randomization) else value


def _env_value(env_id: str, key: str, value, allowed: set):
    """One env argument checked against the plain types its hint allows (empty: any value); a number must be
    finite, ``render_mode`` one of the env's modes, ``randomize`` a :class:`~mr_gym.envs.Randomization` or a
    table of its fields."""
    if key == "randomize":
        return _randomization(value)
    if not allowed or (value is None and type(None) in allowed):
        return value
    if bool in allowed and isinstance(value, str) and value.lower() in ("true", "false"):
        value = value.lower() == "true"
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if number and float in allowed and not math.isfinite(value):
        raise RunError(f"--env-kwarg {key} must be finite; got {value!r}")
    others = tuple(t for t in allowed if isinstance(t, type) and t not in (*_TYPE_WORDS, type(None)))
    if isinstance(value, str) and str in allowed:
        modes = _env_class(env_id).metadata.get("render_modes", [])
        if key == "render_mode" and value not in modes:
            raise RunError(f"--env-kwarg render_mode takes one of {', '.join(modes)}; got {value!r}")
        return value
    if (
        (isinstance(value, bool) and bool in allowed)
        or (number and float in allowed)
        or (number and isinstance(value, int) and int in allowed)
        or (others and isinstance(value, others))
    ):
        return value
    words = [_TYPE_WORDS[t] for t in _TYPE_WORDS if t in allowed] + [f"a {t.__name__}" for t in others]
    raise RunError(f"--env-kwarg {key} takes {' or '.join(words)}; got {value!r}")


@dataclass(frozen=True)
class RunConfig:
    """What one training run trains; saved as the run folder's ``config.json``, from which it is rebuilt.

    ``hyperparams`` are complete (the tuned defaults with any overrides merged in: :meth:`tuned`). ``curriculum``
    is a :class:`~.curriculum.TorqueCurriculum`'s fields, all of them, or empty (none).
    """

    env: str
    algo: str
    timesteps: int = 50_000
    seed: int = 0
    n_envs: int = 1
    env_kwargs: dict = field(default_factory=dict)
    hyperparams: dict = field(default_factory=dict)
    curriculum: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.env not in ALL_IDS:
            raise RunError(f"unknown env {self.env!r}; choose one of {', '.join(ALL_IDS)}")
        if self.algo not in ALGORITHMS:
            raise RunError(f"unknown algorithm {self.algo!r}; choose one of {', '.join(ALGORITHMS)}")
        for name in ("timesteps", "n_envs", "seed"):
            check_run_count("--" + name.replace("_", "-"), getattr(self, name))
        object.__setattr__(self, "env_kwargs", check_env_kwargs(self.env, self.env_kwargs))
        object.__setattr__(self, "hyperparams", check_hyperparams(self.algo, self.hyperparams))
        check_together(self.algo, self.hyperparams, self.n_envs, gym.spec(self.env).max_episode_steps)
        curriculum = TorqueCurriculum.from_dict(self.curriculum)
        if curriculum is not None and self.env_kwargs.get("control") == "velocity":
            raise RunError("a torque curriculum needs control=torque: under control=velocity no torque is limited")
        object.__setattr__(self, "curriculum", curriculum.to_dict() if curriculum is not None else {})

    @classmethod
    def tuned(cls, env: str, algo: str, *, overrides: dict | None = None, **fields) -> RunConfig:
        """A config with the tuned hyperparameters of ``env`` and ``algo``, and ``overrides`` of them; ``n_envs``
        and ``timesteps`` left out (or ``None``) are the tuned ones, ``env_kwargs`` go over the table's."""
        cls(env=env, algo=algo)  # the env and algorithm checked before the hyperparameter table is read
        for key, value in tuned_run(env, algo).items():
            if fields.get(key) is None:
                fields[key] = value
        fields["env_kwargs"] = {**tuned_env_kwargs(env, algo), **(fields.get("env_kwargs") or {})}
        own = fields.get("curriculum") or {}  # a value that is not a table is TorqueCurriculum.from_dict's to name
        fields["curriculum"] = {**tuned_curriculum(env, algo), **own} if isinstance(own, dict) else own
        return cls(env=env, algo=algo, hyperparams=load_hyperparams(env, algo, overrides), **fields)

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))  # tuples as lists, as config.json holds them

    #: the fields added since the first config.json, and what a config.json without them meant
    LATER_FIELDS = {"curriculum": {}}

    @classmethod
    def with_later_fields(cls, d):
        """A ``config.json``'s object with the fields it may lack (:attr:`LATER_FIELDS`) filled in; anything
        else as it is."""
        if not isinstance(d, dict):
            return d
        d = {**cls.LATER_FIELDS, **d}
        if isinstance(d["curriculum"], dict) and d["curriculum"]:  # and the curriculum's fields added since
            d["curriculum"] = {**TorqueCurriculum.LATER_FIELDS, **d["curriculum"]}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        """The config a ``config.json`` holds: a JSON object with exactly the eight fields, each checked as the
        command line's values are (a run written before ``curriculum`` existed may lack it: none); anything else is
        a :class:`RunError` naming what is wrong."""
        names = [f.name for f in dataclass_fields(cls)]
        d = cls.with_later_fields(d)
        if not isinstance(d, dict):
            raise RunError(f"a run config is a JSON object of {', '.join(names)}; got a {type(d).__name__}")
        missing = [k for k in names if k not in d]
        if missing:
            raise RunError(f"a run config holds {', '.join(names)}; it lacks {', '.join(missing)}")
        unknown = sorted(str(k) for k in d if k not in names)
        if unknown:
            raise RunError(f"a run config holds only {', '.join(names)}; it has {', '.join(unknown)} too")
        return cls(**d)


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
            check_run_count("--" + name.replace("_", "-"), getattr(self, name))
