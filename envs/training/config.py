"""What a training run is (:class:`RunConfig`, its ``config.json``) and how it runs (:class:`TrainOptions`)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

__all__ = ["HYPERPARAMS", "RunConfig", "RunError", "TrainOptions", "load_hyperparams", "parse_pairs"]

HYPERPARAMS = Path(__file__).resolve().parents[1] / "hyperparams.toml"


class RunError(ValueError):
    """A run that cannot be trained, loaded or evaluated as asked; the message says why (the CLI prints it)."""


def _toml(text):
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    return tomllib.loads(text)


def parse_pairs(items, flag: str) -> dict:
    """``key=value`` command-line items with TOML values (``3e-4``, ``true``, ``[64,64]``, ``"future"``; a bare
    word is a string)."""
    out = {}
    for item in items:
        if "=" not in item:
            raise RunError(f"{flag} takes key=value, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = _toml(f"x = {v}")["x"]
        except ValueError:  # a bare word is a string: --hp goal_selection_strategy=future
            out[k.strip()] = v
    return out


def load_hyperparams(env_id: str, algo: str, overrides: dict | None = None) -> dict:
    """The algorithm's defaults, then the env's tuned values (``hyperparams.toml``), then ``overrides``."""
    table = _toml(HYPERPARAMS.read_text())
    hp = dict(table["defaults"][algo])
    hp.update(table.get(env_id, {}).get(algo, {}))
    hp.update(overrides or {})
    return hp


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
        from mr_gym import envs

        from .algorithms import ALGORITHMS

        if self.env not in envs.ENV_IDS:
            raise RunError(f"unknown env {self.env!r}; choose one of {', '.join(envs.ENV_IDS)}")
        if self.algo not in ALGORITHMS:
            raise RunError(f"unknown algorithm {self.algo!r}; choose one of {', '.join(ALGORITHMS)}")

    @classmethod
    def tuned(cls, env: str, algo: str, *, overrides: dict | None = None, **fields) -> RunConfig:
        """A config with the tuned hyperparameters of ``env`` and ``algo``, and ``overrides`` of them."""
        cls(env=env, algo=algo)  # the env and algorithm checked before the hyperparameter table is read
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
    curve_points: int = 10
    curve_episodes: int = 20
    threads: int = 1
    progress: bool = True
    force: bool = False
